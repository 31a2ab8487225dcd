//! The speed profile of a leg: up to cruise speed from the start, down again toward the
//! end so as to stop within 10 mm of it, never so slow near the end that the throttle's
//! resolution cannot move the vehicle.

/// Speeds and limits of a leg (metres, seconds).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    /// Cruise speed (the paper's 0.26 m/s).
    pub cruise_mps: f64,
    /// Acceleration and deceleration.
    pub accel_mps2: f64,
    /// The slowest speed commanded while the end is still ahead.
    pub creep_mps: f64,
    /// Within this distance of the end the vehicle stops.
    pub stop_within_m: f64,
    /// How long the drive takes to follow a change of the speed command (its time
    /// constant): the vehicle runs on that long at its speed, so the ramp down starts
    /// that much earlier.
    pub lag_s: f64,
}

impl Default for SpeedProfile {
    fn default() -> Self {
        SpeedProfile {
            cruise_mps: 0.26,
            accel_mps2: 0.3,
            creep_mps: 0.02,
            stop_within_m: 0.01,
            lag_s: 0.25,
        }
    }
}

impl SpeedProfile {
    /// The speed to drive (≥ 0; the direction is the leg's) after `travelled_m` of the leg
    /// with `remaining_m` still to go; 0 once within `stop_within_m` of the end or past it.
    pub fn speed(&self, travelled_m: f64, remaining_m: f64) -> f64 {
        if remaining_m <= self.stop_within_m {
            return 0.0;
        }
        let up = (2.0 * self.accel_mps2 * travelled_m.max(0.0)).sqrt();
        // The fastest speed from which braking at `accel` after running on for `lag`
        // still stops in the distance left: v²/2a + v·lag = d.
        let (a, lag) = (self.accel_mps2, self.lag_s);
        let d = remaining_m - self.stop_within_m;
        let down = (a * a * lag * lag + 2.0 * a * d).sqrt() - a * lag;
        up.min(down).min(self.cruise_mps).max(self.creep_mps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_up_cruises_ramps_down_and_stops_short_of_the_end() {
        let p = SpeedProfile::default();
        assert_eq!(p.speed(0.0, 5.0), p.creep_mps);
        assert!((p.speed(0.05, 5.0) - (0.03f64).sqrt()).abs() < 1e-12);
        // 10 cm before the end it is slower than braking alone would need: the drive's lag.
        let v = p.speed(3.0, 0.11);
        assert!((v * v / 0.6 + v * 0.25 - 0.1).abs() < 1e-9, "{v}");
        assert_eq!(p.speed(2.0, 3.0), 0.26);
        assert!(p.speed(4.9, 0.05) < 0.26 && p.speed(4.9, 0.05) > p.creep_mps);
        assert_eq!(p.speed(4.995, 0.0105), p.creep_mps);
        assert_eq!(p.speed(5.0, 0.009), 0.0);
        assert_eq!(p.speed(5.1, -0.02), 0.0);
    }
}
