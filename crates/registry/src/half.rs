//! The half-resolution image both the registration and the absolute search work on: each
//! pixel the mean of a 2 × 2 block of the frame, flat-field corrected, smoothed with the
//! binomial 3 × 3 kernel and its levels evened out (median and spread), held with a
//! border wide enough for the search's reads.

use groundtrack_tracker::{GrayImage, ImageError, PaddedImage};

use crate::geometry::{Geometry, PATCH_PIXELS, PATCH_SIDE};

/// Border around the half-resolution image: the search reaches ±32 pixels and its
/// rotation ±6.7° at the square's corners from wherever the estimate expects the square,
/// and the kernels read 32 bytes a row.
pub const HALF_PAD: u32 = 128;

/// A half-resolution working image.
#[derive(Clone, Debug)]
pub struct HalfImage {
    geometry: Geometry,
    half: Vec<u8>,
    padded: PaddedImage,
}

impl HalfImage {
    /// An empty working image for frames of `geometry`.
    pub fn new(geometry: Geometry) -> HalfImage {
        let (w, h) = geometry.half_size();
        let mut padded = PaddedImage::new(w, h, HALF_PAD);
        // Smoothed like the tracker's frames: the registered image keeps the noise of the
        // one frame it came from, and on smooth floors (concrete) that noise, not the
        // texture, limited the heading a search finds (0.31° at worst; 0.17° smoothed).
        padded.set_smoothing(true);
        HalfImage {
            geometry,
            half: vec![0; (w * h) as usize],
            padded,
        }
    }

    /// The frame geometry it was made for.
    pub fn geometry(&self) -> Geometry {
        self.geometry
    }

    /// Evens out the lighting with the camera's image of a uniform target (full size).
    pub fn set_flat_field(&mut self, reference: &GrayImage) -> Result<(), ImageError> {
        self.check(reference)?;
        let (w, h) = self.geometry.half_size();
        let mut half = vec![0; (w * h) as usize];
        downsample(reference, w, h, &mut half);
        self.padded
            .set_flat_field(&GrayImage::new(w, h, w as usize, &half)?)
    }

    /// Takes in a full-resolution frame of the configured size.
    pub fn load(&mut self, frame: &GrayImage) -> Result<(), ImageError> {
        self.check(frame)?;
        let (w, h) = self.geometry.half_size();
        downsample(frame, w, h, &mut self.half);
        self.padded
            .load(&GrayImage::new(w, h, w as usize, &self.half)?);
        self.padded
            .map_levels(&even_brightness(&self.padded.histogram()));
        Ok(())
    }

    /// The corrected, padded half-resolution image.
    pub fn padded(&self) -> &PaddedImage {
        &self.padded
    }

    /// The registered square at the centre, row by row.
    pub fn patch(&self) -> [u8; PATCH_PIXELS] {
        let (x0, y0) = self.geometry.patch_origin();
        let mut out = [0u8; PATCH_PIXELS];
        for (b, row) in out.chunks_exact_mut(PATCH_SIDE).enumerate() {
            for (a, v) in row.iter_mut().enumerate() {
                *v = self.padded.get(x0 as i32 + a as i32, y0 as i32 + b as i32);
            }
        }
        out
    }

    fn check(&self, frame: &GrayImage) -> Result<(), ImageError> {
        let (w, h) = (self.geometry.width, self.geometry.height);
        if frame.width() != w || frame.height() != h {
            return Err(ImageError::WrongSize {
                width: frame.width(),
                height: frame.height(),
                expected_width: w,
                expected_height: h,
            });
        }
        Ok(())
    }
}

/// The levels of the image evened out (decision 0005): its median brought to mid-grey and its spread (the
/// mean absolute deviation from the median) to [`SPREAD_DN`]. The next day's light, or a
/// camera's exposure, lifts or dulls the whole floor; the absolute search's sums of
/// absolute differences must not see that as a mismatch everywhere.
fn even_brightness(histogram: &[u32; 256]) -> [u8; 256] {
    let total = histogram.iter().sum::<u32>().max(1);
    let mut seen = 0;
    let median = histogram
        .iter()
        .position(|&n| {
            seen += n;
            seen > total / 2
        })
        .unwrap_or(128) as f32;
    let spread = histogram
        .iter()
        .enumerate()
        .map(|(v, &n)| (v as f32 - median).abs() * n as f32)
        .sum::<f32>()
        / total as f32;
    let scale = (SPREAD_DN / spread.max(0.5)).clamp(MIN_SCALE, MAX_SCALE);
    std::array::from_fn(|v| {
        ((v as f32 - median) * scale + 128.0)
            .round()
            .clamp(0.0, 255.0) as u8
    })
}

/// The spread the image's levels are brought to, DN.
const SPREAD_DN: f32 = 24.0;
/// The least and most the spread is scaled by: an even floor's noise is not blown up to a
/// texture, a contrasty one keeps its levels apart.
const MIN_SCALE: f32 = 0.5;
const MAX_SCALE: f32 = 4.0;

/// The mean of each 2 × 2 block, rounded.
fn downsample(frame: &GrayImage, w: u32, h: u32, out: &mut [u8]) {
    for (y, row) in out
        .chunks_exact_mut(w as usize)
        .take(h as usize)
        .enumerate()
    {
        let (top, bottom) = (frame.row(2 * y as u32), frame.row(2 * y as u32 + 1));
        for (x, v) in row.iter_mut().enumerate() {
            let sum = u16::from(top[2 * x])
                + u16::from(top[2 * x + 1])
                + u16::from(bottom[2 * x])
                + u16::from(bottom[2 * x + 1]);
            *v = ((sum + 2) / 4) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_and_takes_the_central_square() {
        let g = Geometry::new(512, 480).unwrap();
        let frame: Vec<u8> = (0..512 * 480)
            .map(|i| ((i % 512) / 2 % 256) as u8)
            .collect();
        let mut half = HalfImage::new(g);
        half.load(&GrayImage::new(512, 480, 512, &frame).unwrap())
            .unwrap();
        let patch = half.patch();
        // Column X of the half image holds the mean of columns 2X, 2X + 1: X itself here,
        // 0 ..= 255 (median 128, spread 64), evened to 128 + (X − 128) / 2; the square's
        // columns are 106 ..= 149.
        assert_eq!(patch[0], 117);
        assert_eq!(patch[PATCH_SIDE - 1], 139);
        assert_eq!(patch[PATCH_PIXELS - 1], 139);
        // A floor of less contrast (spread 16), and the same in duller light: the same
        // square, to a level or two.
        let floor: Vec<u8> = frame.iter().map(|&v| 96 + v / 4).collect();
        let duller: Vec<u8> = floor
            .iter()
            .map(|&v| (f32::from(v) * 0.85 + 6.0).round() as u8)
            .collect();
        let [then, now] = [&floor, &duller].map(|f| {
            half.load(&GrayImage::new(512, 480, 512, f).unwrap())
                .unwrap();
            half.patch()
        });
        for (a, b) in then.iter().zip(now) {
            assert!(a.abs_diff(b) <= 2, "{a} then, {b} in duller light");
        }
        assert!(then[PATCH_SIDE - 1] - then[0] >= 15, "{then:?}");
        let small = vec![0u8; 100 * 100];
        assert!(
            half.load(&GrayImage::new(100, 100, 100, &small).unwrap())
                .is_err()
        );
    }
}
