//! The frame's brightness (decision 0018): exposure flicker, LED ripple and slow drifts
//! change every level of a frame by a gain and an offset, and a SAD search that compares
//! absolute levels takes that for a misalignment. The levels of the rectangle over both
//! tracking areas are summed up each frame as their mean and spread; in the next frame the
//! same rectangle moved by the predicted motion shows the same floor, and the two give the
//! change of gain and offset from one frame to the next. Chained from the selection on,
//! the changes are the frame's light against the reference pixels' levels, which stay on
//! the scale of the frame they were selected on. A leaf module: the groups and the tracker
//! use it.

use crate::image::PaddedImage;

/// A level `r` on the references' scale is seen in the frame as `gain·r + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Light {
    pub gain: f32,
    pub offset: f32,
}

impl Light {
    /// The light of the frame the references were selected on.
    pub const SAME: Light = Light {
        gain: 1.0,
        offset: 0.0,
    };

    /// The level reference level `r` is seen at, as a pixel (rounded, clamped).
    pub fn level(self, r: f32) -> u8 {
        (self.gain * r + self.offset + 0.5).clamp(0.0, 255.0) as u8
    }

    /// The reference level of a pixel seen at `level`.
    pub fn reference(self, level: u8) -> f32 {
        (f32::from(level) - self.offset) / self.gain
    }

    /// This light followed by a change of `change`.
    pub fn then(self, change: Light) -> Light {
        Light {
            gain: change.gain * self.gain,
            offset: change.gain * self.offset + change.offset,
        }
    }
}

/// The levels of part of a frame: their mean and standard deviation, DN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Levels {
    mean: f32,
    spread: f32,
}

/// Rows between those the levels are measured on (about 35 000 pixels of the paper's
/// tracking areas).
const ROW_STEP: u32 = 4;

/// Below this spread (DN) two parts of frames are not compared: a blank or covered floor
/// shows its noise, not its light.
const MIN_SPREAD_DN: f32 = 2.0;

/// The most a frame's light is taken to change from one frame to the next: a factor of
/// 1.5 in gain, 40 DN in offset (a larger change is an exposure jump the search cannot
/// follow anyway; the frame is then compared as it is and lost if it does not match).
const MAX_GAIN_CHANGE: f32 = 1.5;
const MAX_OFFSET_CHANGE_DN: f32 = 40.0;

/// The sum of a row's levels and of their squares.
fn row_sums(row: &[u8]) -> (u64, u64) {
    #[cfg(target_arch = "x86_64")]
    if crate::kernels::active_kernel() == crate::kernels::Kernel::Avx2 {
        #[allow(unsafe_code)]
        // SAFETY: the active kernel is AVX2 only on a CPU that has it.
        return unsafe { row_sums_avx2(row) };
    }
    row_sums_lanes(row)
}

/// [`row_sums_lanes`] compiled for AVX2 (integers: the same result).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn row_sums_avx2(row: &[u8]) -> (u64, u64) {
    row_sums_lanes(row)
}

/// The sums, in 32 bits over 1024 levels at a time (which the compiler vectorises).
#[inline(always)]
fn row_sums_lanes(row: &[u8]) -> (u64, u64) {
    let (mut sum, mut squares) = (0u64, 0u64);
    for part in row.chunks(1024) {
        sum += u64::from(part.iter().map(|&v| u32::from(v)).sum::<u32>());
        let square = |&v: &u8| u32::from(v) * u32::from(v);
        squares += u64::from(part.iter().map(square).sum::<u32>());
    }
    (sum, squares)
}

impl Levels {
    /// Measures the levels of `img` over the rectangle `(x0, y0, width, height)` moved by
    /// `shift` (within the frame's border), every [`ROW_STEP`]-th row.
    pub fn measure(
        img: &PaddedImage,
        (x0, y0, w, h): (u32, u32, u32, u32),
        shift: (i32, i32),
    ) -> Levels {
        let (x0, y0) = (x0 as i32 + shift.0, y0 as i32 + shift.1);
        let (mut sum, mut squares, mut count) = (0u64, 0u64, 0u64);
        for y in (y0..y0 + h as i32).step_by(ROW_STEP as usize) {
            let row = img.row(y, x0, w);
            let (s, q) = row_sums(row);
            (sum, squares, count) = (sum + s, squares + q, count + row.len() as u64);
        }
        let n = count.max(1) as f64;
        let mean = sum as f64 / n;
        let variance = (squares as f64 / n - mean * mean).max(0.0);
        Levels {
            mean: mean as f32,
            spread: variance.sqrt() as f32,
        }
    }

    /// The change of light from the part of a frame these levels were measured on to the
    /// same floor in a later frame (`after`): the spreads' ratio as the gain, the means'
    /// difference as the offset. `None` when either part shows too little texture to say,
    /// or the change is beyond what a camera's light does between frames.
    pub fn change_to(self, after: Levels) -> Option<Light> {
        if self.spread < MIN_SPREAD_DN || after.spread < MIN_SPREAD_DN {
            return None;
        }
        let gain = after.spread / self.spread;
        let offset = after.mean - gain * self.mean;
        // The offset, not the means' difference: an exposure step of ×1.4 moves a mean of
        // 120 DN by 48 DN with no offset at all.
        let plausible = (1.0 / MAX_GAIN_CHANGE..=MAX_GAIN_CHANGE).contains(&gain)
            && offset.abs() <= MAX_OFFSET_CHANGE_DN;
        plausible.then_some(Light { gain, offset })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::GrayImage;

    #[test]
    fn a_level_goes_to_the_reference_scale_and_back() {
        let light = Light {
            gain: 1.2,
            offset: -7.0,
        };
        for level in [0u8, 9, 100, 200, 255] {
            assert_eq!(light.level(light.reference(level)), level);
        }
        assert_eq!(light.level(1000.0), 255);
        let twice = light.then(light);
        assert!((twice.gain - 1.44).abs() < 1e-6);
        assert!((twice.offset - (-7.0 * 1.2 - 7.0)).abs() < 1e-5);
    }

    #[test]
    fn a_rows_sums_are_exact_in_every_length() {
        let row: Vec<u8> = (0..2500u32).map(|i| (i * 97 % 256) as u8).collect();
        for len in [0, 1, 15, 1024, 1025, 2500] {
            let part = &row[..len];
            let sum = part.iter().map(|&v| u64::from(v)).sum::<u64>();
            let squares = part.iter().map(|&v| u64::from(v).pow(2)).sum::<u64>();
            assert_eq!(row_sums(part), (sum, squares), "{len}");
            assert_eq!(row_sums_lanes(part), (sum, squares), "{len}");
        }
    }

    /// A frame 10 % brighter and 6 DN up, its content moved by (3, −2) px: the change is
    /// found, where the floor moved, to a few tenths of a percent and of a level.
    #[test]
    fn the_change_between_two_frames_is_found_where_the_floor_moved() {
        let (w, h) = (300u32, 260u32);
        let texture = |x: f64, y: f64| 100.0 + 40.0 * (x * 0.37).sin() * (y * 0.23).cos();
        let frame = |gain: f64, offset: f64, shift: (f64, f64)| -> Vec<u8> {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let v = texture(f64::from(x) - shift.0, f64::from(y) - shift.1);
                    (gain * v + offset).round().clamp(0.0, 255.0) as u8
                })
                .collect()
        };
        let load = |data: &[u8]| {
            let mut p = PaddedImage::new(w, h, 4);
            p.load(&GrayImage::new(w, h, w as usize, data).unwrap());
            p
        };
        let (before, after) = (
            load(&frame(1.0, 0.0, (0.0, 0.0))),
            load(&frame(1.1, 6.0, (3.0, -2.0))),
        );
        let area = (10, 10, 280, 240);
        let kept = Levels::measure(&before, area, (0, 0));
        let found = kept
            .change_to(Levels::measure(&after, area, (3, -2)))
            .unwrap();
        assert!((found.gain - 1.1).abs() < 0.003, "{found:?}");
        assert!((found.offset - 6.0).abs() < 0.3, "{found:?}");
        // A blank frame says nothing about the light.
        let blank = Levels::measure(&load(&vec![90; (w * h) as usize]), area, (0, 0));
        assert_eq!(kept.change_to(blank), None);
        assert_eq!(blank.change_to(kept), None);
    }
}
