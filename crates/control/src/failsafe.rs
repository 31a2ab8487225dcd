//! When the vehicle must stop on its own: the tracker has lost the floor, no absolute
//! search has been accepted for too long (the odometry's drift is no longer bounded), or
//! the vehicle is farther off the path than the absolute search can see.

/// Why the vehicle stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReason {
    /// The relative search reported `lost`.
    TrackingLost,
    /// No correction accepted over this many metres.
    NoCorrection {
        /// Distance driven since the last accepted correction.
        metres: f64,
    },
    /// Farther off the path than the search range.
    OffPath {
        /// The lateral deviation, millimetres.
        mm: f64,
    },
    /// The operator pressed STOP.
    Operator,
    /// The link to the microcontroller was lost: the commands have nowhere to go (its own
    /// watchdog has stopped the wheels).
    LinkLost,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::TrackingLost => write!(f, "the floor's texture was lost"),
            StopReason::NoCorrection { metres } => {
                write!(f, "no correction accepted in {metres:.2} m")
            }
            StopReason::OffPath { mm } => write!(f, "{mm:.1} mm off the path"),
            StopReason::Operator => write!(f, "STOP pressed"),
            StopReason::LinkLost => write!(f, "the link to the microcontroller was lost"),
        }
    }
}

/// The failsafe limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Failsafe {
    /// Stop after this far without an accepted correction (metres). 2 m: the odometry's
    /// drift (≤ 0.15 % and 0.13 °/m) leaves the vehicle a few mm off after that far, well
    /// inside the search's ±25 mm; outdoors, leaves made 20 searches in a row fail (1 m).
    pub max_uncorrected_m: f64,
    /// Stop beyond this lateral deviation (the absolute search's ±25 mm).
    pub max_lateral_mm: f64,
}

impl Default for Failsafe {
    fn default() -> Self {
        Failsafe {
            max_uncorrected_m: 2.0,
            max_lateral_mm: 25.0,
        }
    }
}

impl Failsafe {
    /// The reason to stop now, if any.
    pub fn check(&self, lost: bool, uncorrected_m: f64, lateral_mm: f64) -> Option<StopReason> {
        if lost {
            Some(StopReason::TrackingLost)
        } else if uncorrected_m > self.max_uncorrected_m {
            Some(StopReason::NoCorrection {
                metres: uncorrected_m,
            })
        } else if lateral_mm.abs() > self.max_lateral_mm {
            Some(StopReason::OffPath { mm: lateral_mm })
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_limit_stops_with_its_reason() {
        let f = Failsafe::default();
        assert_eq!(f.check(false, 1.5, 10.0), None);
        assert_eq!(f.check(true, 0.0, 0.0), Some(StopReason::TrackingLost));
        assert_eq!(
            f.check(false, 2.2, 0.0),
            Some(StopReason::NoCorrection { metres: 2.2 })
        );
        assert_eq!(
            f.check(false, 0.0, -30.0),
            Some(StopReason::OffPath { mm: -30.0 })
        );
        assert_eq!(
            StopReason::OffPath { mm: -30.0 }.to_string(),
            "-30.0 mm off the path"
        );
    }
}
