//! Measurements of a texture that say whether it looks like a floor to the tracker: mean,
//! RMS contrast, the slope of its power spectrum, its anisotropy and any spectral peak.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex32;

use crate::texture::Texture;

/// What [`texture_stats`] measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureStats {
    /// Mean texel value.
    pub mean: f64,
    /// Standard deviation over mean.
    pub contrast: f64,
    /// Slope of log power against log frequency between 1/128 and 1/8 cycles per texel.
    pub spectral_slope: f64,
    /// Power varying along y over power varying along x, same band.
    pub anisotropy: f64,
    /// Frequency (cycles per texel) where power stands highest above the fitted power law,
    /// between 1/32 and 1/3.
    pub peak_freq: f64,
    /// How far it stands above the power law there (ratio).
    pub peak_prominence: f64,
}

/// Measures a texture on its largest square power-of-two crop (the whole tile of a
/// periodic procedural texture; a Hann-windowed crop of a photograph).
pub fn texture_stats(texture: &Texture) -> TextureStats {
    let side = texture.width().min(texture.height());
    let n = if side.is_power_of_two() {
        side
    } else {
        side.next_power_of_two() / 2
    };
    let texels = texture.texels();
    let w = texture.width();
    let periodic = n == texture.width() && n == texture.height();
    let values: Vec<f64> = (0..n * n)
        .map(|i| f64::from(texels[(i / n) * w + i % n]))
        .collect();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64;

    let hann = |i: usize| {
        if periodic {
            1.0
        } else {
            0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos()
        }
    };
    let mut data: Vec<Complex32> = values
        .iter()
        .enumerate()
        .map(|(i, v)| Complex32::new(((v - mean) * hann(i % n) * hann(i / n)) as f32, 0.0))
        .collect();
    let fft = FftPlanner::<f32>::new().plan_fft_forward(n);
    fft.process(&mut data);
    let mut t = vec![Complex32::new(0.0, 0.0); n * n];
    for y in 0..n {
        for x in 0..n {
            t[x * n + y] = data[y * n + x];
        }
    }
    fft.process(&mut t);

    // Radial power in log-spaced bins; t is indexed [fx][fy].
    const BINS: usize = 48;
    let (f_lo, f_hi) = (1.0 / 256.0, 0.5);
    let bin_of = |f: f64| ((f / f_lo).ln() / (f_hi / f_lo).ln() * BINS as f64) as usize;
    let mut power = [0.0f64; BINS];
    let mut count = [0usize; BINS];
    let (mut along_y, mut along_x) = (0.0, 0.0);
    let freq = |i: usize| if i < n / 2 { i as f64 } else { i as f64 - n as f64 } / n as f64;
    for ix in 0..n {
        for iy in 0..n {
            let (fx, fy) = (freq(ix), freq(iy));
            let f = (fx * fx + fy * fy).sqrt();
            if !(f_lo..f_hi).contains(&f) {
                continue;
            }
            let p = f64::from(t[ix * n + iy].norm_sqr());
            let b = bin_of(f).min(BINS - 1);
            power[b] += p;
            count[b] += 1;
            if (1.0 / 128.0..1.0 / 8.0).contains(&f) {
                if fy.abs() > 2.0 * fx.abs() {
                    along_y += p;
                } else if fx.abs() > 2.0 * fy.abs() {
                    along_x += p;
                }
            }
        }
    }
    let centre = |b: usize| f_lo * (f_hi / f_lo).powf((b as f64 + 0.5) / BINS as f64);
    let points: Vec<(f64, f64)> = (0..BINS)
        .filter(|&b| count[b] > 0 && power[b] > 0.0)
        .map(|b| (centre(b).ln(), (power[b] / count[b] as f64).ln()))
        .collect();
    let fit: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(lf, _)| ((1.0f64 / 128.0).ln()..(1.0f64 / 8.0).ln()).contains(lf))
        .collect();
    let (slope, intercept) = line_fit(&fit);
    let (mut peak_freq, mut peak_prominence) = (0.0, 0.0);
    for &(lf, lp) in &points {
        let f = lf.exp();
        if (1.0 / 32.0..1.0 / 3.0).contains(&f) {
            let prominence = (lp - (intercept + slope * lf)).exp();
            if prominence > peak_prominence {
                (peak_freq, peak_prominence) = (f, prominence);
            }
        }
    }
    TextureStats {
        mean,
        contrast: if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
        spectral_slope: slope,
        anisotropy: if along_x > 0.0 {
            along_y / along_x
        } else {
            f64::INFINITY
        },
        peak_freq,
        peak_prominence,
    }
}

/// Least-squares line through points: (slope, intercept).
fn line_fit(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    if n < 2.0 {
        return (0.0, 0.0);
    }
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|&(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (slope, my - slope * mx)
}
