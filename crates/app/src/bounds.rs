//! The ranges a run's numbers must lie in, wherever they are read from: the config file
//! and a log's metadata (which `replay` trusts no more than a config).

use std::fmt::Display;
use std::num::NonZeroU32;
use std::ops::RangeInclusive;

use groundtrack_registry::{FRAME_SIDE_PX, MM_PER_PX as PATH_MM_PER_PX};

/// A closed range of a number with its unit, for checking one value.
#[derive(Clone, Debug)]
pub struct Bound<T> {
    /// The values allowed.
    pub range: RangeInclusive<T>,
    /// What they are counted in ("m/s").
    pub unit: &'static str,
}

impl<T: PartialOrd + Display + Copy> Bound<T> {
    /// `value` when it lies in the range (so never NaN); else what was expected.
    pub fn check(&self, value: T) -> Result<T, String> {
        match self.range.contains(&value) {
            true => Ok(value),
            false => Err(format!(
                "expected {} to {} {}, found {value}",
                self.range.start(),
                self.range.end(),
                self.unit
            )),
        }
    }
}

const fn bound<T>(lo: T, hi: T, unit: &'static str) -> Bound<T> {
    Bound {
        range: lo..=hi,
        unit,
    }
}

/// A frame's width or height (a path file's header holds the same).
pub const FRAME_SIDE: Bound<u32> = bound(*FRAME_SIDE_PX.start(), *FRAME_SIDE_PX.end(), "pixels");
/// The camera's frame rate.
pub const FRAME_RATE_HZ: Bound<f64> = bound(1.0, 1000.0, "frames/s");
/// The time between frames (the frame rate's range, inverted).
pub const FRAME_PERIOD_S: Bound<f64> = bound(0.001, 1.0, "s");
/// The ground size of a pixel (as a path file's).
pub const MM_PER_PX: Bound<f64> = bound(*PATH_MM_PER_PX.start(), *PATH_MM_PER_PX.end(), "mm");
/// The repeat's cruising speed.
pub const CRUISE_MPS: Bound<f64> = bound(0.01, 2.0, "m/s");
/// Its acceleration.
pub const ACCEL_MPS2: Bound<f64> = bound(0.01, 10.0, "m/s²");
/// The creeping speed: up to the cruising speed.
pub fn creep(cruise_mps: f64) -> Bound<f64> {
    bound(0.001, cruise_mps, "m/s")
}
/// The lateral gain.
pub const KP: Bound<f64> = bound(0.0, 100.0, "servo units per pixel");
/// The heading gain.
pub const KR: Bound<f64> = bound(0.0, 1000.0, "servo units per degree");
/// The steering limit.
pub const STEER_LIMIT: Bound<f64> = bound(1.0, 100.0, "servo units");
/// Legs of a repeat (two per round trip: 0.5 to 5000 trips).
pub const LEGS: Bound<NonZeroU32> =
    bound(NonZeroU32::MIN, NonZeroU32::new(10_000).unwrap(), "legs");
/// Threads of the absolute search's pool.
pub const SEARCH_THREADS: Bound<usize> = bound(1, 64, "threads");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_and_the_ends() {
        assert_eq!(CRUISE_MPS.check(2.0), Ok(2.0));
        assert_eq!(
            CRUISE_MPS.check(f64::NAN),
            Err("expected 0.01 to 2 m/s, found NaN".to_string())
        );
        assert!(FRAME_SIDE.check(63).is_err());
        assert_eq!(FRAME_SIDE.check(4096), Ok(4096));
    }
}
