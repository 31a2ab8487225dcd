//! The ranges a run's numbers must lie in, wherever they come from: the config file, a
//! log's metadata (which `replay` trusts no more than a config), the command line, and
//! what a calibration derives (it is printed as a value to set only if the config would
//! take it).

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

    /// [`Bound::check`] as an error that names `what` (a flag, a key, a derived value).
    pub fn check_named(&self, what: &str, value: T) -> anyhow::Result<T> {
        self.check(value)
            .map_err(|e| anyhow::anyhow!("{what}: {e}"))
    }
}

/// The legs of `trips` round trips (two each; a half trip ends at the goal), when it is a
/// whole or half number of them that [`LEGS`] allows.
pub fn legs_of(trips: f64) -> Result<NonZeroU32, String> {
    let legs = (2.0 * trips).round();
    let whole = (2.0 * trips - legs).abs() < 1e-9;
    match NonZeroU32::new(legs.clamp(0.0, f64::from(u32::MAX)) as u32) {
        Some(n) if whole && LEGS.range.contains(&n) => Ok(n),
        _ => Err(format!(
            "expected a whole or half number of round trips from 0.5 to {}, found {trips}",
            LEGS.range.end().get() / 2
        )),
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
/// The camera's exposure time.
pub const EXPOSURE_US: Bound<u32> = bound(1, 1_000_000, "µs");
/// The serial link's rate.
pub const BAUD: Bound<u32> = bound(1200, 4_000_000, "baud");
/// A real-time priority (SCHED_FIFO's; 0 in the config: none asked for).
pub const PRIORITY: Bound<u8> = bound(0, 99, "(0: none)");
/// The absolute search's cap on a pixel's difference (255: in full).
pub const CAP_DN: Bound<u8> = bound(1, 255, "DN (255: in full)");
/// A time given in seconds: how long a tool runs, when a script's event comes (a day).
pub const DURATION_S: Bound<f64> = bound(0.0, 86_400.0, "s");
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
/// The time constant of the vehicle's speed.
pub const LAG_S: Bound<f64> = bound(0.0, 2.0, "s");
/// The curve law's gains: how fast an error decays.
pub const PER_M: Bound<f64> = bound(0.0, 100.0, "per metre");
/// How far ahead in time the curve law predicts the pose.
pub const PREDICT_S: Bound<f64> = bound(0.0, 0.5, "s");
/// The sideways acceleration a curve may ask for.
pub const LATERAL_MPS2: Bound<f64> = bound(0.01, 10.0, "m/s²");
/// The distance between the axles.
pub const WHEELBASE_M: Bound<f64> = bound(0.05, 5.0, "m");
/// The wheel angle at full servo throw.
pub const MAX_STEER_DEG: Bound<f64> = bound(1.0, 60.0, "degrees");
/// How far the camera sits ahead of the axles' midpoint (negative: behind).
pub const CAMERA_AHEAD_M: Bound<f64> = bound(-2.0, 2.0, "m");
/// Legs of a repeat (two per round trip: 0.5 to 5000 trips).
pub const LEGS: Bound<NonZeroU32> =
    bound(NonZeroU32::MIN, NonZeroU32::new(10_000).unwrap(), "legs");
/// The length driven in `calibrate scale`, m.
pub const DRIVEN_M: Bound<f64> = bound(0.1, 1000.0, "m");
/// How late an absolute search's result may be made (`search.late_ms`).
pub const SEARCH_LATE_MS: Bound<f64> = bound(0.0, 2000.0, "ms");
/// Threads of the absolute search's pool.
pub const SEARCH_THREADS: Bound<usize> = bound(1, 64, "threads");

/// A flat field's mean level: darker, its noise is evened out as much as the LEDs are;
/// brighter, its bright part is clipped and its fall-off lost.
pub const FLAT_FIELD_MEAN: Bound<f64> = bound(32.0, 240.0, "DN");
/// Its darkest pixel against its mean (a corner at an eighth of the centre's light is
/// more fall-off than the LEDs give; a pixel near 0 is a dead one, or no light).
pub const FLAT_FIELD_DARKEST: Bound<f64> = bound(0.125, 1.0, "of the mean");
/// The share of its pixels at 255 (clipped: their fall-off unknown).
pub const FLAT_FIELD_CLIPPED: Bound<f64> = bound(0.0, 0.01, "of the pixels");

/// Refuses a flat field (`pixels`, 8-bit) that would not even out the light: all zero,
/// too dark or bright, clipped, or with pixels far darker than the rest. `what` names it.
pub fn check_flat_field(what: &str, pixels: &[u8]) -> anyhow::Result<()> {
    if pixels.is_empty() {
        anyhow::bail!("{what}: no pixels");
    }
    let n = pixels.len() as f64;
    let mean = pixels.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    FLAT_FIELD_MEAN.check_named(&format!("{what}: its mean level"), mean)?;
    let darkest = pixels.iter().copied().min().map_or(0.0, f64::from);
    FLAT_FIELD_DARKEST.check_named(&format!("{what}: its darkest pixel"), darkest / mean)?;
    let clipped = pixels.iter().filter(|&&v| v == 255).count() as f64 / n;
    FLAT_FIELD_CLIPPED.check_named(&format!("{what}: its pixels at 255"), clipped)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_field_that_would_not_even_out_the_light_is_refused() {
        let err = |p: &[u8]| check_flat_field("ff", p).unwrap_err().to_string();
        assert_eq!(
            err(&[0; 64]),
            "ff: its mean level: expected 32 to 240 DN, found 0"
        );
        assert!(err(&[10; 64]).starts_with("ff: its mean level"));
        let mut dead = [200u8; 64];
        dead[5] = 3;
        assert!(err(&dead).starts_with("ff: its darkest pixel: expected 0.125 to 1"));
        let mut clipped = [200u8; 64];
        clipped[..2].fill(255);
        assert!(err(&clipped).starts_with("ff: its pixels at 255"));
        assert!(check_flat_field("ff", &[]).is_err());
        let mut falling = [200u8; 64];
        falling[0] = 60;
        assert!(check_flat_field("ff", &falling).is_ok());
    }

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
