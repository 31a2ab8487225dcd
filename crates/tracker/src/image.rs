//! Image types: a borrowed view of an 8-bit frame, and the tracker's own padded copy of it
//! (flat-field corrected, edges replicated into a border) that every search reads, so that
//! no candidate position near the frame's edge can read outside memory.

use thiserror::Error;

/// A borrowed 8-bit grayscale image.
#[derive(Clone, Copy, Debug)]
pub struct GrayImage<'a> {
    width: u32,
    height: u32,
    stride: usize,
    data: &'a [u8],
}

/// An image whose buffer does not match its geometry, or whose size is not the one
/// expected.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ImageError {
    /// The image is not of the size this working image was made for.
    #[error("image is {width}x{height}, expected {expected_width}x{expected_height}")]
    WrongSize {
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The width expected.
        expected_width: u32,
        /// The height expected.
        expected_height: u32,
    },
    /// Fewer bytes than `stride × (height − 1) + width`, or a stride below the width.
    #[error("image {width}x{height} with stride {stride} needs {needed} bytes, got {got}")]
    TooSmall {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Stride.
        stride: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
}

impl<'a> GrayImage<'a> {
    /// A view of `data`, rows `stride` bytes apart.
    pub fn new(width: u32, height: u32, stride: usize, data: &'a [u8]) -> Result<Self, ImageError> {
        let needed = if height == 0 {
            0
        } else {
            stride * (height as usize - 1) + width as usize
        };
        if stride < width as usize || data.len() < needed {
            return Err(ImageError::TooSmall {
                width,
                height,
                stride,
                needed,
                got: data.len(),
            });
        }
        Ok(GrayImage {
            width,
            height,
            stride,
            data,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Row `y` (without padding).
    ///
    /// # Panics
    /// If `y >= height`.
    pub fn row(&self, y: u32) -> &'a [u8] {
        let start = y as usize * self.stride;
        &self.data[start..start + self.width as usize]
    }
}

/// The tracker's working copy of a frame: a border of `pad` pixels on every side filled by
/// replicating the edge, and an optional flat-field correction applied while copying.
#[derive(Clone, Debug)]
pub struct PaddedImage {
    width: u32,
    height: u32,
    pad: u32,
    stride: usize,
    data: Vec<u8>,
    /// Flat-field gain per pixel, 4.12 fixed point (4096 = unity, at most 16); empty for
    /// none.
    gain: Vec<u16>,
    /// Whether frames are smoothed as they are loaded.
    smooth: bool,
    /// Scratch: three rows of the smoothing's horizontal pass, used in turn.
    rows: Vec<u16>,
    /// Scratch: a corrected row with its ends repeated, in quarter levels.
    corrected: Vec<u16>,
}

impl PaddedImage {
    /// An empty (black) working image for frames of `width × height`, with a border of
    /// `pad` pixels.
    pub fn new(width: u32, height: u32, pad: u32) -> Self {
        let stride = (width + 2 * pad) as usize;
        PaddedImage {
            width,
            height,
            pad,
            stride,
            data: vec![0; stride * (height + 2 * pad) as usize],
            gain: Vec::new(),
            smooth: false,
            rows: Vec::new(),
            corrected: Vec::new(),
        }
    }

    /// Smooths every frame loaded from now on with the binomial 3×3 kernel
    /// `[1 2 1]ᵀ[1 2 1] / 16`: sensor noise drops to 0.375 of itself, the floor's texture
    /// hardly changes (it is coarser than a pixel once the motion blur is in).
    pub fn set_smoothing(&mut self, on: bool) {
        self.smooth = on;
        self.rows
            .resize(if on { 3 * self.width as usize } else { 0 }, 0);
        self.corrected
            .resize(if on { self.width as usize + 2 } else { 0 }, 0);
    }

    /// Uses `reference` (the camera's image of a uniform target) to even out the lighting:
    /// every pixel is scaled by `mean(reference) / reference(x, y)`.
    pub fn set_flat_field(&mut self, reference: &GrayImage) -> Result<(), ImageError> {
        if reference.width() != self.width || reference.height() != self.height {
            return Err(ImageError::WrongSize {
                width: reference.width(),
                height: reference.height(),
                expected_width: self.width,
                expected_height: self.height,
            });
        }
        let sum: u64 = (0..self.height)
            .flat_map(|y| reference.row(y))
            .map(|&v| u64::from(v))
            .sum();
        let mean = sum as f64 / f64::from(self.width * self.height);
        self.gain = (0..self.height)
            .flat_map(|y| reference.row(y))
            .map(|&v| {
                (mean / f64::from(v.max(1)) * 4096.0)
                    .round()
                    .clamp(0.0, 65535.0) as u16
            })
            .collect();
        Ok(())
    }

    /// Copies `frame` in (same size as configured), correcting and padding it.
    pub fn load(&mut self, frame: &GrayImage) {
        if self.width == 0 || self.height == 0 {
            return;
        }
        if self.smooth {
            #[cfg(target_arch = "x86_64")]
            if crate::kernels::active_kernel() == crate::kernels::Kernel::Avx2 {
                #[allow(unsafe_code)]
                // SAFETY: the active kernel is AVX2 only on a CPU that has it.
                unsafe {
                    self.load_smoothed_avx2(frame)
                };
                self.pad_rows();
                return;
            }
            self.load_smoothed(frame);
        } else {
            self.load_plain(frame);
        }
        self.pad_rows();
    }

    /// Each pixel corrected by its gain, rounded.
    fn load_plain(&mut self, frame: &GrayImage) {
        let (w, pad, stride) = (self.width as usize, self.pad as usize, self.stride);
        for y in 0..self.height as usize {
            let src = frame.row(y as u32);
            let mid = &mut self.data[(y + pad) * stride + pad..][..w];
            if self.gain.is_empty() {
                mid.copy_from_slice(&src[..w]);
            } else {
                let gains = &self.gain[y * w..(y + 1) * w];
                for ((d, &s), &g) in mid.iter_mut().zip(src).zip(gains) {
                    *d = ((u32::from(s) * u32::from(g) + 2048) >> 12).min(255) as u8;
                }
            }
            self.fill_row_ends(y);
        }
    }

    /// [`PaddedImage::load_smoothed`] compiled for AVX2: sixteen lanes instead of eight,
    /// the same integers.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn load_smoothed_avx2(&mut self, frame: &GrayImage) {
        self.load_smoothed(frame);
    }

    /// The binomial 3×3 filter over the corrected frame, whose edges repeat beyond it. The
    /// correction keeps a quarter level (rounded down) into the filter, which rounds once at
    /// the end: in 16-bit lanes, the gain is the high half of a 16 × 16-bit product, which
    /// SIMD takes eight or sixteen at a time. The horizontal pass goes through three rows
    /// kept in turn, so that its sums stay in the cache.
    #[inline(always)]
    fn load_smoothed(&mut self, frame: &GrayImage) {
        let (w, h, pad, stride) = (
            self.width as usize,
            self.height as usize,
            self.pad as usize,
            self.stride,
        );
        // Rows −1 ..= h of the horizontal pass (the edge rows repeated), in quarter levels:
        // at most 4·4·255, which fits u16 with the vertical pass's 4 on top.
        for r in 0..h + 2 {
            let y = r.saturating_sub(1).min(h - 1);
            let src = &frame.row(y as u32)[..w];
            if y + PREFETCH_ROWS < h {
                prefetch(&frame.row((y + PREFETCH_ROWS) as u32)[..w]);
            }
            let corrected = &mut self.corrected[1..=w];
            if self.gain.is_empty() {
                for (c, &s) in corrected.iter_mut().zip(src) {
                    *c = u16::from(s) * 4;
                }
            } else {
                let gains = &self.gain[y * w..(y + 1) * w];
                for ((c, &s), &g) in corrected.iter_mut().zip(src).zip(gains) {
                    let product = u32::from(u16::from(s) * 64) * u32::from(g);
                    *c = ((product >> 16) as u16).min(4 * 255);
                }
            }
            let corrected = &mut self.corrected;
            (corrected[0], corrected[w + 1]) = (corrected[1], corrected[w]);
            let out = &mut self.rows[(r % 3) * w..(r % 3 + 1) * w];
            for (o, t) in out.iter_mut().zip(corrected.windows(3)) {
                *o = t[0] + 2 * t[1] + t[2];
            }
            if r < 2 {
                continue;
            }
            // Frame row r − 2 from the horizontal sums of rows r − 3, r − 2 and r − 1.
            let y = r - 2;
            let at = |k: usize| &self.rows[(k % 3) * w..(k % 3 + 1) * w];
            let (above, here, below) = (at(r - 2), at(r - 1), at(r));
            let row = &mut self.data[(y + pad) * stride + pad..][..w];
            for (((d, &a), &b), &c) in row.iter_mut().zip(above).zip(here).zip(below) {
                *d = ((a + 2 * b + c + 32) >> 6) as u8;
            }
            self.fill_row_ends(y);
        }
    }

    /// Fills the border left and right of frame row `y` with its first and last pixel.
    fn fill_row_ends(&mut self, y: usize) {
        let (w, pad, stride) = (self.width as usize, self.pad as usize, self.stride);
        let full = &mut self.data[(y + pad) * stride..(y + pad + 1) * stride];
        let (first, last) = (full[pad], full[pad + w - 1]);
        full[..pad].fill(first);
        full[pad + w..].fill(last);
    }

    /// Fills the border above and below the frame with copies of its first and last row.
    fn pad_rows(&mut self) {
        let (pad, stride) = (self.pad as usize, self.stride);
        let (top, bottom) = (pad * stride, (pad + self.height as usize - 1) * stride);
        for y in 0..pad {
            self.data.copy_within(top..top + stride, y * stride);
            let dst = (pad + self.height as usize + y) * stride;
            self.data.copy_within(bottom..bottom + stride, dst);
        }
    }

    /// Row `y` from column `x0`, `w` levels, clipped to the frame and its border.
    pub fn row(&self, y: i32, x0: i32, w: u32) -> &[u8] {
        let pad = self.pad as i32;
        let rows = (self.height + 2 * self.pad) as i32;
        let y = y + pad;
        if !(0..rows).contains(&y) {
            return &[];
        }
        let start = (x0 + pad).clamp(0, self.stride as i32) as usize;
        let end = (x0 + pad + w as i32).clamp(0, self.stride as i32) as usize;
        let row = y as usize * self.stride;
        &self.data[row + start..row + end.max(start)]
    }

    /// The frame's histogram of levels (the border not counted).
    pub fn histogram(&self) -> [u32; 256] {
        let (w, pad, stride) = (self.width as usize, self.pad as usize, self.stride);
        let mut counts = [0u32; 256];
        for y in 0..self.height as usize {
            for &v in &self.data[(y + pad) * stride + pad..][..w] {
                counts[usize::from(v)] += 1;
            }
        }
        counts
    }

    /// Replaces every level `v`, border included, by `levels[v]`.
    pub fn map_levels(&mut self, levels: &[u8; 256]) {
        for v in &mut self.data {
            *v = levels[usize::from(*v)];
        }
    }

    /// Width of the frames it holds (without the border).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height of the frames it holds (without the border).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Border width.
    pub fn pad(&self) -> u32 {
        self.pad
    }

    /// Row stride of [`PaddedImage::data`].
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The padded pixels; image pixel `(x, y)` is at `(y + pad)·stride + x + pad`.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The pixel at image coordinates `(x, y)`, which may lie in the border.
    pub fn get(&self, x: i32, y: i32) -> u8 {
        let p = self.pad as i32;
        let xx = (x + p).clamp(0, self.stride as i32 - 1) as usize;
        let yy = (y + p).clamp(0, (self.height + 2 * self.pad) as i32 - 1) as usize;
        self.data[yy * self.stride + xx]
    }

    /// Bilinear value at real image coordinates (pixel `(x, y)` at `(x, y)`); coordinates
    /// beyond the border read the border.
    #[inline]
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        let pad = self.pad as f32;
        // Shifted into the padded buffer and kept inside it, so that truncation floors.
        let px = (x + pad).clamp(0.0, (self.stride - 2) as f32);
        let py = (y + pad).clamp(0.0, (self.height + 2 * self.pad - 2) as f32);
        let (ix, iy) = (px as usize, py as usize);
        let (ax, ay) = (px - ix as f32, py - iy as f32);
        let i = iy * self.stride + ix;
        let (c00, c10) = (f32::from(self.data[i]), f32::from(self.data[i + 1]));
        let (c01, c11) = (
            f32::from(self.data[i + self.stride]),
            f32::from(self.data[i + self.stride + 1]),
        );
        let top = c00 + ax * (c10 - c00);
        let bottom = c01 + ax * (c11 - c01);
        top + ay * (bottom - top)
    }

    /// Catmull–Rom (bicubic) value and gradient at real image coordinates. Unlike the
    /// bilinear surface, whose slope jumps at every pixel boundary, this one is smooth, so a
    /// Gauss–Newton fit on it converges instead of rocking across the boundary, and it is
    /// not drawn toward whole-pixel shifts.
    #[inline]
    pub fn sample_with_gradient(&self, x: f32, y: f32) -> (f32, f32, f32) {
        let pad = self.pad as f32;
        let px = (x + pad).clamp(1.0, (self.stride - 3) as f32);
        let py = (y + pad).clamp(1.0, (self.height + 2 * self.pad - 3) as f32);
        let (ix, iy) = (px as usize, py as usize);
        let (wx, dwx) = catmull_rom(px - ix as f32);
        let (wy, dwy) = catmull_rom(py - iy as f32);
        let (mut v, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for (row, (&w, &dw)) in wy.iter().zip(&dwy).enumerate() {
            let start = (iy + row - 1) * self.stride + ix - 1;
            let c = &self.data[start..start + 4];
            let (mut value, mut slope) = (0.0, 0.0);
            for ((&p, &a), &da) in c.iter().zip(&wx).zip(&dwx) {
                value += a * f32::from(p);
                slope += da * f32::from(p);
            }
            v += w * value;
            gx += w * slope;
            gy += dw * value;
        }
        (v, gx, gy)
    }
}

/// Points sampled at once by [`PaddedImage::sample_lanes_with_gradient`].
pub const LANES: usize = 8;

impl PaddedImage {
    /// [`PaddedImage::sample_with_gradient`] at [`LANES`] points at once, with the same
    /// result bit for bit at each: written lane by lane, so that the compiler keeps the
    /// arithmetic in SIMD registers (three times faster than point by point). Returns the
    /// values and the gradients in x and y.
    #[inline(always)]
    pub fn sample_lanes_with_gradient(
        &self,
        x: &[f32; LANES],
        y: &[f32; LANES],
    ) -> [[f32; LANES]; 3] {
        let pad = self.pad as f32;
        let max_x = (self.stride - 3) as f32;
        let max_y = (self.height + 2 * self.pad - 3) as f32;
        let (mut fx, mut fy, mut start) = ([0.0f32; LANES], [0.0f32; LANES], [0usize; LANES]);
        for l in 0..LANES {
            let px = (x[l] + pad).clamp(1.0, max_x);
            let py = (y[l] + pad).clamp(1.0, max_y);
            let (ix, iy) = (px as usize, py as usize);
            fx[l] = px - ix as f32;
            fy[l] = py - iy as f32;
            start[l] = (iy - 1) * self.stride + ix - 1;
        }
        // The 4 × 4 neighbourhood of every point, a row of four bytes in one word.
        let mut words = [[0u32; LANES]; 4];
        for (l, &at) in start.iter().enumerate() {
            for (r, row) in words.iter_mut().enumerate() {
                let b = &self.data[at + r * self.stride..][..4];
                row[l] = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
        }
        let (mut wx, mut dwx) = ([[0.0f32; LANES]; 4], [[0.0f32; LANES]; 4]);
        let (mut wy, mut dwy) = ([[0.0f32; LANES]; 4], [[0.0f32; LANES]; 4]);
        for l in 0..LANES {
            let ((ax, dax), (ay, day)) = (catmull_rom(fx[l]), catmull_rom(fy[l]));
            for c in 0..4 {
                (wx[c][l], dwx[c][l], wy[c][l], dwy[c][l]) = (ax[c], dax[c], ay[c], day[c]);
            }
        }
        let mut out = [[0.0f32; LANES]; 3];
        for (r, row) in words.iter().enumerate() {
            let (mut value, mut slope) = ([0.0f32; LANES], [0.0f32; LANES]);
            for c in 0..4 {
                for l in 0..LANES {
                    let p = ((row[l] >> (8 * c)) & 0xff) as i32 as f32;
                    value[l] += wx[c][l] * p;
                    slope[l] += dwx[c][l] * p;
                }
            }
            for l in 0..LANES {
                out[0][l] += wy[r][l] * value[l];
                out[1][l] += wy[r][l] * slope[l];
                out[2][l] += dwy[r][l] * value[l];
            }
        }
        out
    }
}

/// Rows the smoothing asks for ahead of the one it reads: the frame comes from memory the
/// camera wrote, not from the cache; loading it was a quarter of the relative search's
/// time, much of it waiting for memory (decision 0019).
const PREFETCH_ROWS: usize = 4;

/// Asks the CPU to bring `bytes` into the cache (nothing where there is no such hint).
#[inline(always)]
fn prefetch(bytes: &[u8]) {
    #[cfg(target_arch = "x86_64")]
    for line in bytes.chunks(64) {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        #[allow(unsafe_code)]
        // SAFETY: a prefetch only hints; the address is inside `bytes`.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(line.as_ptr().cast())
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = bytes;
}

/// Catmull–Rom weights of the four samples around a fraction `t` and their derivatives.
#[inline(always)]
fn catmull_rom(t: f32) -> ([f32; 4], [f32; 4]) {
    let (t2, t3) = (t * t, t * t * t);
    (
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ],
        [
            0.5 * (-3.0 * t2 + 4.0 * t - 1.0),
            0.5 * (9.0 * t2 - 10.0 * t),
            0.5 * (-9.0 * t2 + 8.0 * t + 1.0),
            0.5 * (3.0 * t2 - 2.0 * t),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_replicates_edges_and_flat_field_evens_out() {
        let data: Vec<u8> = (0..12).map(|i| (i * 20) as u8).collect();
        let img = GrayImage::new(4, 3, 4, &data).unwrap();
        let mut p = PaddedImage::new(4, 3, 2);
        p.load(&img);
        assert_eq!(p.get(0, 0), 0);
        assert_eq!(p.get(-2, -2), 0);
        assert_eq!(p.get(5, 1), 140);
        assert_eq!(p.get(3, 4), 220);
        // A linear ramp (20 per column, 80 per row) is reproduced exactly inside.
        let (v, gx, gy) = p.sample_with_gradient(1.5, 1.0);
        assert!((v - 110.0).abs() < 1e-4 && (gx - 20.0).abs() < 1e-4 && (gy - 80.0).abs() < 1e-4);
        assert_eq!(p.sample(1.25, 0.5), 65.0);

        let reference = GrayImage::new(
            4,
            3,
            4,
            &[100, 200, 100, 200, 100, 200, 100, 200, 100, 200, 100, 200],
        )
        .unwrap();
        p.set_flat_field(&reference).unwrap();
        let flat = GrayImage::new(
            4,
            3,
            4,
            &[80, 160, 80, 160, 80, 160, 80, 160, 80, 160, 80, 160],
        )
        .unwrap();
        p.load(&flat);
        assert_eq!((p.get(0, 0), p.get(1, 0)), (120, 120));
        assert!(GrayImage::new(4, 3, 4, &data[..10]).is_err());
    }

    /// The lanes give every point's [`PaddedImage::sample_with_gradient`] bit for bit, at
    /// the border's clamps too.
    #[test]
    fn lanes_sample_as_points_do() {
        let data: Vec<u8> = (0..40 * 30u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 11) as u8)
            .collect();
        let mut p = PaddedImage::new(40, 30, 4);
        p.load(&GrayImage::new(40, 30, 40, &data).unwrap());
        for seed in 0..50u32 {
            let at = |l: usize, scale: f32| {
                let h = (seed * 31 + l as u32 * 7919).wrapping_mul(2654435761);
                (h >> 8) as f32 / (1u32 << 24) as f32 * scale - 6.0
            };
            let x: [f32; LANES] = std::array::from_fn(|l| at(l, 52.0));
            let y: [f32; LANES] = std::array::from_fn(|l| at(l + 8, 42.0));
            let lanes = p.sample_lanes_with_gradient(&x, &y);
            for l in 0..LANES {
                let (v, gx, gy) = p.sample_with_gradient(x[l], y[l]);
                assert_eq!(
                    [v, gx, gy].map(f32::to_bits),
                    [lanes[0][l], lanes[1][l], lanes[2][l]].map(f32::to_bits),
                    "at ({}, {})",
                    x[l],
                    y[l]
                );
            }
        }
    }

    /// The smoothed, corrected frame is the same byte for byte with AVX2 as without.
    #[test]
    fn smoothing_does_not_depend_on_the_lanes() {
        let (w, h) = (77, 41);
        let data: Vec<u8> = (0..w * h)
            .map(|i: u32| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        let frame = GrayImage::new(w, h, w as usize, &data).unwrap();
        let reference: Vec<u8> = (0..w * h).map(|i| 120 + (i % 97) as u8).collect();
        let mut loaded = Vec::new();
        for avx2 in [false, true] {
            let mut p = PaddedImage::new(w, h, 5);
            p.set_smoothing(true);
            p.set_flat_field(&GrayImage::new(w, h, w as usize, &reference).unwrap())
                .unwrap();
            #[cfg(target_arch = "x86_64")]
            if avx2 && is_x86_feature_detected!("avx2") {
                #[allow(unsafe_code)]
                // SAFETY: the CPU has AVX2.
                unsafe {
                    p.load_smoothed_avx2(&frame)
                };
                loaded.push(p.data().to_vec());
                continue;
            }
            p.load_smoothed(&frame);
            loaded.push(p.data().to_vec());
        }
        assert_eq!(loaded[0], loaded[1]);
    }

    #[test]
    fn smoothing_is_the_binomial_kernel_and_keeps_edges_replicated() {
        // A single bright pixel spreads as [1 2 1]ᵀ[1 2 1]/16; a ramp stays a ramp.
        let mut data = vec![0u8; 6 * 5];
        data[2 * 6 + 3] = 160;
        let mut p = PaddedImage::new(6, 5, 2);
        p.set_smoothing(true);
        p.load(&GrayImage::new(6, 5, 6, &data).unwrap());
        let got: Vec<u8> = (1..4)
            .flat_map(|y| (2..5).map(move |x| (x, y)))
            .map(|(x, y)| p.get(x, y))
            .collect();
        assert_eq!(got, [10, 20, 10, 20, 40, 20, 10, 20, 10]);
        assert_eq!(p.get(0, 0), 0);
        let ramp: Vec<u8> = (0..30).map(|i| ((i % 6) * 30) as u8).collect();
        p.load(&GrayImage::new(6, 5, 6, &ramp).unwrap());
        // Inside unchanged; at the edges the border repeats the edge pixel, so the ramp
        // bends by a quarter step there, and the border copies the smoothed edge.
        assert_eq!(
            (1..5).map(|x| p.get(x, 2)).collect::<Vec<_>>(),
            [30, 60, 90, 120]
        );
        assert_eq!(
            (p.get(0, 2), p.get(5, 2), p.get(-2, 2), p.get(7, 4)),
            (8, 143, 8, 143)
        );
        p.set_smoothing(false);
        p.load(&GrayImage::new(6, 5, 6, &ramp).unwrap());
        assert_eq!((p.get(0, 2), p.get(5, 2)), (0, 150));
    }
}
