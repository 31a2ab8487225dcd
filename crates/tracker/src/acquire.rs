//! Finding the motion when there is no prediction to trust: on the frame after the groups
//! were selected (the first frames of a sequence, after the floor was lost, after a
//! restart) the vehicle may already be moving by up to 37 px a frame, far outside the ±8 px
//! the paper searches around the last motion. Both frames are reduced to 4 × 4 block means
//! and the translation between them is searched over ±10 block pixels (±40 px) with the
//! same SAD kernel; its minimum, refined by a parabola, becomes the prediction the regular
//! search starts from. A minimum that is not distinct — a second one as good elsewhere, as
//! along wood grain or stripes — is no answer.

use glam::DVec2;

use crate::image::PaddedImage;
use crate::kernels::{self, Grid, KernelError, ROW_READ};

/// Block side of the reduced image, pixels.
const BLOCK: usize = 4;

/// Translations searched each way, block pixels (±40 px).
const RANGE: usize = 10;

/// Every this-many-th block pixel of the reference region, in x and in y, is compared.
const SAMPLE: usize = 2;

/// The best SAD must be below this fraction of the best one outside its neighbourhood to
/// count as distinct.
const DISTINCT: f64 = 0.75;

/// Minima within this many block pixels of the best count as the same one.
const NEIGHBOURHOOD: usize = 2;

/// The frame the groups were selected on, reduced, and the scratch of the search: nothing
/// is allocated once the first acquisition has run.
#[derive(Clone, Debug, Default)]
pub(crate) struct Acquisition {
    before: Reduced,
    after: Reduced,
    /// Whether `before` waits for the next frame.
    armed: bool,
    sums: Vec<u32>,
    refs: Vec<u8>,
    bases: Vec<u32>,
    sad: Vec<u32>,
}

impl Acquisition {
    /// Keeps `image` (the groups were just selected on it) for the next frame.
    pub fn remember(&mut self, image: &PaddedImage) {
        self.before.load(image, &mut self.sums);
        self.armed = true;
    }

    /// Forgets the frame kept: the next one has a prediction to trust.
    pub fn disarm(&mut self) {
        self.armed = false;
    }

    /// On the frame after [`Acquisition::remember`]: the translation (full-resolution
    /// pixels) that takes the kept frame's content to `image`'s, if one stands out; `None`
    /// when nothing was kept, the frames are too small, the minimum lies at the edge of the
    /// range (the motion is beyond it) or another minimum is nearly as good.
    pub fn find(&mut self, image: &PaddedImage) -> Result<Option<DVec2>, KernelError> {
        if !std::mem::take(&mut self.armed) {
            return Ok(None);
        }
        self.after.load(image, &mut self.sums);
        translation(
            &self.before,
            &self.after,
            &mut self.refs,
            &mut self.bases,
            &mut self.sad,
        )
    }
}

/// A frame reduced to 4 × 4 block means, with room for the kernel's wide reads.
#[derive(Clone, Debug, Default)]
struct Reduced {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl Reduced {
    /// The block means of `image`'s frame (its border aside).
    fn load(&mut self, image: &PaddedImage, sums: &mut Vec<u32>) {
        let (w, h) = (
            image.width() as usize / BLOCK,
            image.height() as usize / BLOCK,
        );
        let (pad, stride, data) = (image.pad() as usize, image.stride(), image.data());
        self.width = w;
        self.height = h;
        self.data.clear();
        self.data.resize(w * h + ROW_READ, 0);
        sums.resize(w, 0);
        for by in 0..h {
            sums.fill(0);
            for y in by * BLOCK..(by + 1) * BLOCK {
                let row = &data[(y + pad) * stride + pad..][..w * BLOCK];
                for (s, block) in sums.iter_mut().zip(row.chunks_exact(BLOCK)) {
                    *s += block.iter().map(|&v| u32::from(v)).sum::<u32>();
                }
            }
            let n = (BLOCK * BLOCK) as u32;
            for (d, &s) in self.data[by * w..(by + 1) * w].iter_mut().zip(sums.iter()) {
                *d = ((s + n / 2) / n) as u8;
            }
        }
    }

    fn is_searchable(&self) -> bool {
        self.width > 2 * RANGE + SAMPLE && self.height > 2 * RANGE + SAMPLE
    }
}

/// See [`Acquisition::find`]; `refs`, `bases` and `sad` are scratch.
fn translation(
    before: &Reduced,
    after: &Reduced,
    refs: &mut Vec<u8>,
    bases: &mut Vec<u32>,
    sad: &mut Vec<u32>,
) -> Result<Option<DVec2>, KernelError> {
    if !before.is_searchable() || (before.width, before.height) != (after.width, after.height) {
        return Ok(None);
    }
    let (w, h) = (before.width, before.height);
    let n = 2 * RANGE + 1;
    refs.clear();
    bases.clear();
    for y in (RANGE..h - RANGE).step_by(SAMPLE) {
        for x in (RANGE..w - RANGE).step_by(SAMPLE) {
            refs.push(before.data[y * w + x]);
            // Translation (i, j) of the grid is (i − RANGE, j − RANGE).
            bases.push(((y - RANGE) * w + x - RANGE) as u32);
        }
    }
    sad.clear();
    sad.resize(n * n, 0);
    kernels::sad_grid(
        &Grid {
            image: &after.data,
            stride: w,
            bases,
            refs,
            nx: n,
            ny: n,
            cap: kernels::IN_FULL,
        },
        sad,
    )?;
    let (best, &best_sad) = sad
        .iter()
        .enumerate()
        .min_by_key(|&(_, &s)| s)
        .unwrap_or((0, &0));
    let (bi, bj) = (best % n, best / n);
    if bi == 0 || bj == 0 || bi == n - 1 || bj == n - 1 {
        return Ok(None);
    }
    let rival = sad
        .iter()
        .enumerate()
        .filter(|&(k, _)| {
            (k % n).abs_diff(bi) > NEIGHBOURHOOD || (k / n).abs_diff(bj) > NEIGHBOURHOOD
        })
        .map(|(_, &s)| s)
        .min()
        .unwrap_or(u32::MAX);
    if f64::from(best_sad) > DISTINCT * f64::from(rival) {
        return Ok(None);
    }
    let at = |i: usize, j: usize| f64::from(sad[j * n + i]);
    let vertex = |a: f64, b: f64, c: f64| {
        let curvature = a - 2.0 * b + c;
        if curvature > 0.0 {
            (0.5 * (a - c) / curvature).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let dx = bi as f64 - RANGE as f64 + vertex(at(bi - 1, bj), at(bi, bj), at(bi + 1, bj));
    let dy = bj as f64 - RANGE as f64 + vertex(at(bi, bj - 1), at(bi, bj), at(bi, bj + 1));
    let block = BLOCK as f64;
    Ok(Some(DVec2::new(dx * block, dy * block)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::GrayImage;

    /// A textured frame, `shift` px moved: value noise (hashed levels on a 6 px lattice,
    /// interpolated), which repeats nowhere.
    fn texture(w: usize, h: usize, shift: (i32, i32)) -> Vec<u8> {
        let level = |i: i64, j: i64| {
            let mut x = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
                ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
            x ^= x >> 29;
            x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
            f64::from((x >> 56) as u8)
        };
        let mut out = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (
                    (x as f64 - f64::from(shift.0)) / 6.0,
                    (y as f64 - f64::from(shift.1)) / 6.0,
                );
                let (i, j) = (u.floor() as i64, v.floor() as i64);
                let (fx, fy) = (u - u.floor(), v - v.floor());
                let top = level(i, j) * (1.0 - fx) + level(i + 1, j) * fx;
                let bottom = level(i, j + 1) * (1.0 - fx) + level(i + 1, j + 1) * fx;
                out[y * w + x] = (top * (1.0 - fy) + bottom * fy) as u8;
            }
        }
        out
    }

    fn padded(w: usize, h: usize, data: &[u8]) -> PaddedImage {
        let mut image = PaddedImage::new(w as u32, h as u32, 8);
        image.load(&GrayImage::new(w as u32, h as u32, w, data).unwrap());
        image
    }

    /// What an acquisition between `a` and `b` (both 256 × 240) finds.
    fn found(a: &[u8], b: &[u8]) -> Option<DVec2> {
        let mut acquisition = Acquisition::default();
        acquisition.remember(&padded(256, 240, a));
        acquisition.find(&padded(256, 240, b)).unwrap()
    }

    #[test]
    fn a_shift_within_the_range_is_found_to_a_pixel_or_two() {
        let before = texture(256, 240, (0, 0));
        for shift in [(0, 0), (13, -5), (-37, 2), (30, 21), (-3, -36)] {
            let DVec2 { x, y } = found(&before, &texture(256, 240, shift)).unwrap();
            let err = (x - f64::from(shift.0)).hypot(y - f64::from(shift.1));
            assert!(err < 2.0, "{shift:?}: found ({x:.1}, {y:.1})");
        }
    }

    #[test]
    fn a_shift_beyond_it_or_stripes_give_no_answer() {
        let before = texture(256, 240, (0, 0));
        assert_eq!(found(&before, &texture(256, 240, (60, 0))), None);
        // Stripes along x: any shift along them matches as well.
        let stripes = |shift: i32| -> Vec<u8> {
            (0..256 * 240)
                .map(|k| {
                    let y = (k / 256) as f64 - f64::from(shift);
                    (128.0 + 60.0 * (y * 0.3).sin()) as u8
                })
                .collect()
        };
        assert_eq!(found(&stripes(0), &stripes(3)), None);
    }

    #[test]
    fn only_the_frame_after_the_one_kept_is_searched() {
        let a = texture(256, 240, (0, 0));
        let mut acquisition = Acquisition::default();
        assert_eq!(acquisition.find(&padded(256, 240, &a)).unwrap(), None);
        acquisition.remember(&padded(256, 240, &a));
        assert!(acquisition.find(&padded(256, 240, &a)).unwrap().is_some());
        assert_eq!(acquisition.find(&padded(256, 240, &a)).unwrap(), None);
    }
}
