//! Procedural floor textures at the camera's 0.390625 mm per texel, made to look like
//! photographs of real floors: their grain, contrast and spectrum, not white noise.
//!
//! Every generator starts from periodic Gaussian fields synthesised in the frequency domain
//! (so their spectrum is what was asked for and the tile repeats without a seam), then
//! shapes them into the material: planks and growth rings, pile loops, stones in binder,
//! trowelled cement with pores, pavers with sand joints, packed pebbles, soil with grass
//! blades. [`Material::design`] states the contrast and spectrum each one was designed to
//! have; [`super::texture_stats`] measures them, and the tests hold the two together.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex32;

use crate::SimError;
use crate::texture::Texture;

/// Texel size of every procedural texture: one camera pixel.
pub const MM_PER_TEXEL: f64 = 0.390625;

/// Default tile side in texels (0.8 m).
pub const TILE_TEXELS: usize = 2048;

/// The floors the simulator can make.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Material {
    /// Wood-grain laminate: 100 mm planks along x, growth rings, pores, joints.
    WoodGrain,
    /// Loop-pile carpet tile: 2.5 mm loops with mixed yarn tones.
    CarpetTile,
    /// Asphalt: 2–8 mm aggregate in dark binder.
    Asphalt,
    /// Trowelled concrete: low contrast, cloudy, with pores.
    Concrete,
    /// Brick pavers: 200 × 100 mm in running bond with 4 mm sand joints.
    BrickPavers,
    /// Gravel: packed 8–15 mm pebbles with dark gaps.
    Gravel,
    /// Grass over soil: dark soil, crumbs, lying blades.
    GrassSoil,
}

/// The contrast and spectrum a procedural texture was designed to have, as measured by
/// [`super::texture_stats`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Design {
    /// RMS contrast (standard deviation / mean), inclusive range.
    pub contrast: (f64, f64),
    /// Slope of the radially averaged power spectrum in log-log, between 1/128 and 1/8
    /// cycles per texel (white noise: 0; the photographs in `assets/textures` measure −0.4
    /// to −1.6, smooth surfaces such as concrete down to about −3).
    pub spectral_slope: (f64, f64),
    /// Power varying along y over power varying along x (wood grain runs along x).
    pub anisotropy: (f64, f64),
    /// A spectral peak (at least twice the fitted power law) expected in this frequency band
    /// (cycles per texel), if any.
    pub peak_band: Option<(f64, f64)>,
}

impl Material {
    /// Every material, in the order the sheet in `docs/` shows them.
    pub const ALL: [Material; 7] = [
        Material::WoodGrain,
        Material::CarpetTile,
        Material::Asphalt,
        Material::Concrete,
        Material::BrickPavers,
        Material::Gravel,
        Material::GrassSoil,
    ];

    /// Its name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Material::WoodGrain => "wood",
            Material::CarpetTile => "carpet",
            Material::Asphalt => "asphalt",
            Material::Concrete => "concrete",
            Material::BrickPavers => "brick",
            Material::Gravel => "gravel",
            Material::GrassSoil => "grass",
        }
    }

    /// The material of a name from [`Material::name`].
    pub fn from_name(name: &str) -> Option<Material> {
        Material::ALL.into_iter().find(|m| m.name() == name)
    }

    /// What it was designed to measure.
    pub fn design(self) -> Design {
        let iso = (0.6, 1.6);
        match self {
            Material::WoodGrain => Design {
                contrast: (0.08, 0.20),
                spectral_slope: (-3.0, -1.2),
                anisotropy: (3.0, 100.0),
                peak_band: None,
            },
            Material::CarpetTile => Design {
                contrast: (0.20, 0.40),
                spectral_slope: (-1.5, 0.0),
                anisotropy: iso,
                peak_band: Some((0.14, 0.17)),
            },
            Material::Asphalt => Design {
                contrast: (0.30, 0.50),
                spectral_slope: (-2.0, -0.5),
                anisotropy: iso,
                peak_band: None,
            },
            Material::Concrete => Design {
                contrast: (0.05, 0.12),
                spectral_slope: (-3.0, -1.5),
                anisotropy: iso,
                peak_band: None,
            },
            Material::BrickPavers => Design {
                contrast: (0.15, 0.35),
                spectral_slope: (-3.5, -1.5),
                anisotropy: (0.5, 3.0),
                peak_band: None,
            },
            Material::Gravel => Design {
                contrast: (0.30, 0.55),
                spectral_slope: (-3.5, -1.5),
                anisotropy: iso,
                peak_band: None,
            },
            Material::GrassSoil => Design {
                contrast: (0.25, 0.55),
                spectral_slope: (-2.5, -0.8),
                anisotropy: iso,
                peak_band: None,
            },
        }
    }

    /// Makes a `size × size` tile (a power of two, at least 256) from `seed`.
    pub fn generate(self, seed: u64, size: usize) -> Result<Texture, SimError> {
        if !size.is_power_of_two() || size < 256 {
            return Err(SimError::Texture {
                name: self.name().into(),
                reason: format!("tile size must be a power of two ≥ 256, got {size}"),
            });
        }
        let mut g = Gen::new(
            size,
            seed ^ (self as u64 + 1).wrapping_mul(0x2545_F491_4F6C_DD1D),
        );
        let values = match self {
            Material::WoodGrain => wood(&mut g),
            Material::CarpetTile => carpet(&mut g),
            Material::Asphalt => asphalt(&mut g),
            Material::Concrete => concrete(&mut g),
            Material::BrickPavers => brick(&mut g),
            Material::Gravel => gravel(&mut g),
            Material::GrassSoil => grass(&mut g),
        };
        let texels: Vec<u8> = values
            .iter()
            .map(|v| v.round().clamp(0.0, 255.0) as u8)
            .collect();
        Texture::from_texels(self.name(), size, size, MM_PER_TEXEL, &texels)
    }
}

/// Millimetres to texels.
fn mm(v: f64) -> f64 {
    v / MM_PER_TEXEL
}

/// Generator state: tile size, random numbers and an FFT planner.
struct Gen {
    n: usize,
    rng: Pcg64Mcg,
    fft: Arc<dyn rustfft::Fft<f32>>,
}

impl Gen {
    fn new(n: usize, seed: u64) -> Self {
        let fft = FftPlanner::<f32>::new().plan_fft_inverse(n);
        Gen {
            n,
            rng: Pcg64Mcg::seed_from_u64(seed),
            fft,
        }
    }

    fn unit(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// A periodic Gaussian field, zero mean and unit variance, whose amplitude spectrum is
    /// `amp(fx, fy)` (cycles per texel, −0.5..0.5).
    fn field(&mut self, amp: impl Fn(f64, f64) -> f64) -> Vec<f32> {
        let n = self.n;
        let freq = |i: usize| if i < n / 2 { i as f64 } else { i as f64 - n as f64 } / n as f64;
        let mut data = vec![Complex32::new(0.0, 0.0); n * n];
        for (iy, row) in data.chunks_exact_mut(n).enumerate() {
            for (ix, c) in row.iter_mut().enumerate() {
                let a = if ix == 0 && iy == 0 {
                    0.0
                } else {
                    amp(freq(ix), freq(iy))
                } as f32;
                let re: f32 = self.rng.sample(StandardNormal);
                let im: f32 = self.rng.sample(StandardNormal);
                *c = Complex32::new(re * a, im * a);
            }
        }
        // 2-D inverse FFT: rows, transpose, rows (the field is statistically isotropic in
        // index order, so the final transpose only matters for anisotropic spectra).
        self.fft.process(&mut data);
        let mut t = vec![Complex32::new(0.0, 0.0); n * n];
        transpose(&data, &mut t, n);
        self.fft.process(&mut t);
        transpose(&t, &mut data, n);
        let mut out: Vec<f32> = data.iter().map(|c| c.re).collect();
        standardize(&mut out);
        out
    }

    /// A random point of the tile.
    fn point(&mut self) -> (f64, f64) {
        (self.unit() * self.n as f64, self.unit() * self.n as f64)
    }
}

fn transpose(src: &[Complex32], dst: &mut [Complex32], n: usize) {
    for y in 0..n {
        for x in 0..n {
            dst[x * n + y] = src[y * n + x];
        }
    }
}

/// Shifts and scales to zero mean, unit variance.
fn standardize(v: &mut [f32]) {
    let n = v.len() as f64;
    let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let var = v
        .iter()
        .map(|&x| (f64::from(x) - mean).powi(2))
        .sum::<f64>()
        / n;
    let inv = if var > 0.0 { 1.0 / var.sqrt() } else { 0.0 };
    for x in v.iter_mut() {
        *x = ((f64::from(*x) - mean) * inv) as f32;
    }
}

/// Power-law amplitude `(f² + f0²)^(−exponent/2)`: power slope ≈ −2·exponent above `f0`.
fn power_law(exponent: f64, f0: f64) -> impl Fn(f64, f64) -> f64 {
    move |fx, fy| (fx * fx + fy * fy + f0 * f0).powf(-exponent / 2.0)
}

/// Gaussian low-pass amplitude with cut-off `fc` cycles per texel.
fn low_pass(fc: f64) -> impl Fn(f64, f64) -> f64 {
    move |fx, fy| (-(fx * fx + fy * fy) / (fc * fc)).exp()
}

/// Bilinear read of a periodic `n × n` field.
fn at(f: &[f32], n: usize, x: f64, y: f64) -> f32 {
    let (x, y) = (x.rem_euclid(n as f64), y.rem_euclid(n as f64));
    let (ix, iy) = (x as usize % n, y as usize % n);
    let (ax, ay) = ((x - x.floor()) as f32, (y - y.floor()) as f32);
    let (jx, jy) = ((ix + 1) % n, (iy + 1) % n);
    let top = f[iy * n + ix] * (1.0 - ax) + f[iy * n + jx] * ax;
    let bottom = f[jy * n + ix] * (1.0 - ax) + f[jy * n + jx] * ax;
    top * (1.0 - ay) + bottom * ay
}

/// Splats a soft disc of `radius` texels with value `delta` added at full cover (periodic).
fn dot(img: &mut [f32], n: usize, cx: f64, cy: f64, radius: f64, delta: f32) {
    let r = radius + 1.0;
    for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
        for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            let cover = (radius + 0.5 - d).clamp(0.0, 1.0) as f32;
            if cover > 0.0 {
                let i = (y.rem_euclid(n as i64) as usize) * n + x.rem_euclid(n as i64) as usize;
                img[i] += cover * delta;
            }
        }
    }
}

/// Smooth step from 0 at `a` to 1 at `b`.
fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn wood(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    // Grain: long correlation along the plank (x), short across (y).
    let grain = g.field(|fx, fy| 1.0 / (1.0 + (fx / 0.004).powi(2) + (fy / 0.05).powi(2)));
    // Fine figure, a little stretched along x.
    let pores = g.field(|fx, fy| 1.0 / (1.0 + (fx / 0.1).powi(2) + (fy / 0.25).powi(2)));
    // Slow meander of the growth rings.
    let warp = g.field(power_law(2.0, 0.002));
    let plank_w = n / 8;
    let rows = n / plank_w;
    let mut out = vec![0.0f32; n * n];
    for row in 0..rows {
        let joint_x = g.unit() * n as f64;
        let tone = [
            140.0 + 30.0 * (g.unit() - 0.5),
            140.0 + 30.0 * (g.unit() - 0.5),
        ];
        let period = [mm(2.5 + 3.5 * g.unit()), mm(2.5 + 3.5 * g.unit())];
        let offset = [g.point(), g.point()];
        for y in row * plank_w..(row + 1) * plank_w {
            for x in 0..n {
                // Left or right of this row's end joint: two different boards.
                let b = usize::from((x as f64) >= joint_x);
                let (ox, oy) = offset[b];
                let (sx, sy) = (x as f64 + ox, y as f64 + oy);
                let ring_phase = (sy + 60.0 * f64::from(at(&warp, n, sx, sy))) / period[b];
                let ring = (ring_phase * std::f64::consts::TAU).sin() as f32;
                let v = tone[b] as f32
                    + 9.0 * at(&grain, n, sx, sy)
                    + 7.0 * ring * ring * ring.signum()
                    + 5.0 * at(&pores, n, sx, sy);
                let edge = y - row * plank_w;
                // Board ends at this row's joint and where the tile wraps (x = 0).
                let on_joint = edge == 0 || x == 0 || (x as f64 - joint_x).abs() < 1.0;
                out[y * n + x] = if on_joint { v * 0.55 } else { v };
            }
        }
    }
    // Pores: short dark dashes 1–3 mm long along the grain, about 4 per cm².
    for _ in 0..n * n / 170 {
        let (x, y) = g.point();
        let length = mm(1.0 + 2.0 * g.unit());
        let depth = (8.0 + 14.0 * g.unit()) as f32;
        let mut t = 0.0;
        while t < length {
            dot(&mut out, n, x + t, y, 0.45, -depth);
            t += 1.0;
        }
    }
    out
}

fn carpet(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    let loops = n * 10 / 64; // 2.5 mm loops: 6.4 texels
    let pitch = n as f64 / loops as f64;
    let tone: Vec<f32> = (0..loops * loops)
        .map(|_| {
            let u = g.unit();
            // Mixed yarn: mostly mid gray, some dark and some light fibres.
            (if u < 0.15 {
                70.0
            } else if u > 0.88 {
                190.0
            } else {
                130.0 + 20.0 * (u - 0.5)
            }) as f32
        })
        .collect();
    let mottle = g.field(power_law(1.5, 0.004));
    let fuzz = g.field(low_pass(0.3));
    let mut out = vec![0.0f32; n * n];
    for y in 0..n {
        for x in 0..n {
            let (lx, ly) = (x as f64 / pitch, y as f64 / pitch);
            let (cx, cy) = (lx as usize % loops, ly as usize % loops);
            let bump = ((lx.fract() - 0.5) * std::f64::consts::PI).cos()
                * ((ly.fract() - 0.5) * std::f64::consts::PI).cos();
            let i = y * n + x;
            out[i] = tone[cy * loops + cx] * (0.55 + 0.45 * bump as f32)
                + 6.0 * mottle[i]
                + 8.0 * fuzz[i];
        }
    }
    out
}

fn asphalt(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    // Coarse aggregate (≈ 5 mm cells) over fine chips (≈ 2 mm), both angular, in dark binder.
    let coarse = Voronoi::new(g, n / 13);
    let fine = Voronoi::new(g, n / 5);
    let coarse_tone: Vec<f32> = (0..coarse.seeds.len())
        .map(|_| stone_tone(g, 0.75))
        .collect();
    let fine_tone: Vec<f32> = (0..fine.seeds.len()).map(|_| stone_tone(g, 0.6)).collect();
    let grit = g.field(low_pass(0.35));
    let binder = g.field(power_law(1.0, 0.01));
    let mut out = vec![0.0f32; n * n];
    for y in 0..n {
        for x in 0..n {
            let i = y * n + x;
            let mut v = 50.0 + 6.0 * binder[i];
            for (cells, tones, gap) in [(&fine, &fine_tone, 0.9), (&coarse, &coarse_tone, 1.2)] {
                let c = cells.at(x, y);
                let tone = tones[c.cell];
                if tone > 0.0 {
                    let edge = ((c.d2 - c.d1) / 2.0) as f32;
                    let stone = smoothstep(gap * 0.6, gap * 1.6, edge);
                    v += stone * (tone - v);
                }
            }
            out[i] = v + 9.0 * grit[i];
        }
    }
    out
}

/// A stone's gray level, or 0 for no stone (binder shows) with probability `1 − fill`.
fn stone_tone(g: &mut Gen, fill: f64) -> f32 {
    if g.unit() < fill {
        (95.0 + 100.0 * g.unit()) as f32
    } else {
        0.0
    }
}

/// A periodic Voronoi diagram on a jittered grid of `cells × cells` seeds.
struct Voronoi {
    cells: usize,
    size: f64,
    seeds: Vec<(f64, f64)>,
}

/// The nearest seeds of a texel.
struct Nearest {
    /// Index of the nearest seed's cell.
    cell: usize,
    /// Distance to the nearest seed, texels.
    d1: f64,
    /// Distance to the second nearest seed.
    d2: f64,
}

impl Voronoi {
    fn new(g: &mut Gen, cells: usize) -> Self {
        let size = g.n as f64 / cells as f64;
        let seeds = (0..cells * cells)
            .map(|i| {
                let (cx, cy) = ((i % cells) as f64, (i / cells) as f64);
                (
                    (cx + 0.1 + 0.8 * g.unit()) * size,
                    (cy + 0.1 + 0.8 * g.unit()) * size,
                )
            })
            .collect();
        Voronoi { cells, size, seeds }
    }

    fn at(&self, x: usize, y: usize) -> Nearest {
        let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
        let (cx, cy) = ((px / self.size) as i64, (py / self.size) as i64);
        let cells = self.cells as i64;
        let mut best = Nearest {
            cell: 0,
            d1: f64::MAX,
            d2: f64::MAX,
        };
        for oy in -1..=1 {
            for ox in -1..=1 {
                let (gx, gy) = (cx + ox, cy + oy);
                let (wx, wy) = (gx.rem_euclid(cells), gy.rem_euclid(cells));
                let k = wy as usize * self.cells + wx as usize;
                let (sx, sy) = self.seeds[k];
                // Seeds of wrapped cells sit one tile away.
                let sx = sx + (gx - wx) as f64 * self.size;
                let sy = sy + (gy - wy) as f64 * self.size;
                let d = (px - sx).hypot(py - sy);
                if d < best.d1 {
                    best = Nearest {
                        cell: k,
                        d1: d,
                        d2: best.d1,
                    };
                } else if d < best.d2 {
                    best.d2 = d;
                }
            }
        }
        best
    }
}

fn concrete(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    let cloud = g.field(power_law(1.4, 0.002));
    let sand = g.field(low_pass(0.2));
    let mut out: Vec<f32> = (0..n * n)
        .map(|i| 150.0 + 9.0 * cloud[i] + 5.0 * sand[i])
        .collect();
    // Air pores: small dark pits, about 3 per cm².
    for _ in 0..(n * n) as f64 as usize / 2200 {
        let (x, y) = g.point();
        let r = mm(0.2 + 0.6 * g.unit() * g.unit());
        dot(&mut out, n, x, y, r, -45.0);
    }
    out
}

fn brick(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    let (len, hgt) = (n / 4, n / 8); // 200 × 100 mm
    let joint = mm(4.0);
    let surface = g.field(power_law(1.3, 0.003));
    let grit = g.field(low_pass(0.3));
    let sand = g.field(low_pass(0.45));
    let bricks_x = n / len;
    let tones: Vec<f32> = (0..bricks_x * (n / hgt))
        .map(|_| (105.0 + 45.0 * g.unit()) as f32)
        .collect();
    let mut out = vec![0.0f32; n * n];
    for y in 0..n {
        let row = y / hgt;
        let shift = if row % 2 == 1 { len / 2 } else { 0 };
        for x in 0..n {
            let xs = (x + shift) % n;
            let col = xs / len;
            // Distance to the nearest joint centre line.
            let dx = (xs % len) as f64 + 0.5;
            let dy = (y % hgt) as f64 + 0.5;
            let d = dx.min(len as f64 - dx).min(dy).min(hgt as f64 - dy);
            let i = y * n + x;
            let brick = tones[row * bricks_x + col] + 10.0 * surface[i] + 6.0 * grit[i];
            let bevel = smoothstep(0.0, 1.0, ((d - joint / 2.0) / mm(3.0)) as f32);
            let mortar = 80.0 + 22.0 * sand[i];
            out[i] = if d < joint / 2.0 {
                mortar
            } else {
                brick * (0.7 + 0.3 * bevel)
            };
        }
    }
    out
}

fn gravel(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    let stones = Voronoi::new(g, n / 32); // 12.5 mm cells
    let tones: Vec<f32> = (0..stones.seeds.len())
        .map(|_| (90.0 + 110.0 * g.unit()) as f32)
        .collect();
    let speckle = g.field(low_pass(0.25));
    let mottle = g.field(power_law(1.0, 0.02));
    let gap = mm(1.6) as f32;
    let mut out = vec![0.0f32; n * n];
    for y in 0..n {
        for x in 0..n {
            let c = stones.at(x, y);
            let i = y * n + x;
            // Rounded pebbles: lit from above, darker toward their edge, shadow between.
            let edge = ((c.d2 - c.d1) / 2.0) as f32;
            let dome = (edge / mm(5.0) as f32).min(1.0).sqrt();
            let stone = smoothstep(gap * 0.5, gap * 1.5, edge);
            let surface =
                tones[c.cell] * (0.45 + 0.55 * dome) + 12.0 * mottle[i] + 8.0 * speckle[i];
            out[i] = 50.0 + stone * (surface - 50.0);
        }
    }
    out
}

fn grass(g: &mut Gen) -> Vec<f32> {
    let n = g.n;
    let soil = g.field(power_law(1.2, 0.003));
    let crumbs = g.field(low_pass(0.2));
    let mut out: Vec<f32> = (0..n * n)
        .map(|i| 75.0 + 16.0 * soil[i] + 10.0 * crumbs[i])
        .collect();
    // Grass blades: thin curved strokes 15–60 mm long, 1–2.4 mm wide, mostly lying flat.
    let blades = n * n / 1000;
    for _ in 0..blades {
        let (mut x, mut y) = g.point();
        let mut angle = g.unit() * std::f64::consts::TAU;
        let bend = (g.unit() - 0.5) * 0.02;
        let length = mm(15.0 + 45.0 * g.unit());
        let width = mm(0.5 + 0.7 * g.unit());
        let brightness = (40.0 + 90.0 * g.unit()) as f32;
        // Overlapping discs along the stroke: about 2·width of them cover each texel.
        let per_disc = brightness / (2.0 * width as f32 + 1.0);
        let mut s = 0.0;
        while s < length {
            let fade = 1.0 - 0.4 * (s / length) as f32;
            dot(&mut out, n, x, y, width, per_disc * fade);
            x += angle.cos();
            y += angle.sin();
            angle += bend;
            s += 1.0;
        }
    }
    for v in &mut out {
        *v = v.min(235.0);
    }
    out
}
