//! How much of an accepted search's turn the estimate takes (beyond the paper; method.md
//! §4, decision 0034).
//!
//! The paper's eq. 5 takes the search's Δθ whole. But over the 5 cm between two searches
//! the relative search's heading drifts by 0.015° rms, while one search's heading errs by
//! 0.065° rms with four quadrants, more with three, and over leaves that came since
//! teaching now and then by 1–2.6° (outdoors the next day, vehicle 2: 9 of 9384 accepted
//! searches beyond 1°). Taken whole, such a turn is wrong until the next search 5 cm on:
//! the vehicle steers after it and the estimate drifts sideways at its angle (2.6° over
//! 5 cm is 2.3 mm). So the heading is a one-dimensional Kalman filter: its variance grows
//! with the distance tracked (more for a frame the relative search lost), an accepted
//! search's turn is taken in the proportion of that variance to the sum of it and the
//! search's, and a turn beyond three standard deviations of their sum is not taken at all
//! (the search's position still is). The variance starts wide on every leg: on the first
//! the vehicle was put down by hand; on the others, standing where the last one ended, it
//! could be kept, but is not (the first search of a leg takes its turn whole: the largest
//! heading error after a search on vehicle 2's run outdoors, 0.34°, is one).

use crate::taken::Taken;

/// How an accepted search's turn Δθ is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadingFrom {
    /// Whole, as the paper's eq. 5.
    Search,
    /// Weighed against the relative search's heading ([`HeadingFilter`]).
    Filtered,
}

impl HeadingFrom {
    /// Every way, as named in the config and the log.
    pub const ALL: [HeadingFrom; 2] = [HeadingFrom::Search, HeadingFrom::Filtered];

    /// Its name in the config (`search.heading`) and the log.
    pub fn name(self) -> &'static str {
        match self {
            HeadingFrom::Search => "search",
            HeadingFrom::Filtered => "filtered",
        }
    }
}

impl std::str::FromStr for HeadingFrom {
    type Err = String;

    /// The way of that name; the error lists the names.
    fn from_str(name: &str) -> Result<HeadingFrom, String> {
        crate::named::parse(&HeadingFrom::ALL, HeadingFrom::name, name, "heading")
    }
}

/// Degrees squared to radians squared.
const DEG2: f64 = (std::f64::consts::PI / 180.0) * (std::f64::consts::PI / 180.0);
/// The relative search's heading drift, variance per metre tracked: 0.015° rms over 5 cm,
/// measured outdoors the next day.
const DRIFT_PER_M: f64 = 0.0045 * DEG2;
/// ... and per frame it lost (carried on at the last motion): a turn that was not measured.
const LOST_FRAME: f64 = 0.2 * 0.2 * DEG2;
/// A search's heading error with four quadrants outdoors the next day: 0.059° rms without
/// the turns beyond 0.3°, 0.073° with them.
const FOUR_QUADRANTS: f64 = 0.065 * 0.065 * DEG2;
/// ... with three (a quadrant's worth of texture less, over a floor that changed): 0.085°
/// median, 0.43° at the 90th percentile.
const THREE_QUADRANTS: f64 = 0.25 * 0.25 * DEG2;
/// At a start: the vehicle put down by hand within a few degrees.
const AT_START: f64 = 3.0 * 3.0 * DEG2;
/// A turn farther than this many standard deviations from the estimate's is not taken.
const GATE_SIGMAS: f64 = 3.0;

/// ... with two (half the texture): on the accuracy test's dense leaves, capped, two
/// quadrants' turns erred 0.94° rms where three's erred 0.49° (decision 0036), so twice
/// three's.
const TWO_QUADRANTS: f64 = 0.5 * 0.5 * DEG2;

/// A search's heading variance, from the quadrants `taken`.
fn search_variance(taken: Taken) -> f64 {
    match taken {
        Taken::Four => FOUR_QUADRANTS,
        Taken::Three { .. } => THREE_QUADRANTS,
        Taken::Two { .. } => TWO_QUADRANTS,
    }
}

/// The estimate's heading variance, and how an accepted search's turn is taken.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadingFilter {
    from: HeadingFrom,
    variance_rad2: f64,
}

impl HeadingFilter {
    /// A filter at a start.
    pub fn new(from: HeadingFrom) -> HeadingFilter {
        HeadingFilter {
            from,
            variance_rad2: AT_START,
        }
    }

    /// A leg starts.
    pub fn restart(&mut self) {
        self.variance_rad2 = AT_START;
    }

    /// The relative search tracked `metres` more, `lost` frames of them carried on
    /// unmeasured.
    pub fn tracked(&mut self, metres: f64, lost: u32) {
        self.variance_rad2 += DRIFT_PER_M * metres.abs() + LOST_FRAME * f64::from(lost);
    }

    /// The turn to apply of an accepted search's `theta_rad` (from the quadrants `taken`),
    /// the variance updated.
    pub fn take(&mut self, theta_rad: f64, taken: Taken) -> f64 {
        match self.from {
            HeadingFrom::Search => theta_rad,
            HeadingFrom::Filtered => {
                if !self.within(theta_rad, taken, GATE_SIGMAS) {
                    return 0.0;
                }
                let both = self.variance_rad2 + search_variance(taken);
                let gain = self.variance_rad2 / both;
                self.variance_rad2 *= 1.0 - gain;
                gain * theta_rad
            }
        }
    }

    /// Whether a search's turn `theta_rad` (from the quadrants `taken`) lies within
    /// `sigmas` standard deviations of the estimate's heading and the search's together.
    pub fn within(&self, theta_rad: f64, taken: Taken, sigmas: f64) -> bool {
        let both = self.variance_rad2 + search_variance(taken);
        theta_rad * theta_rad <= sigmas * sigmas * both
    }

    /// The heading's standard deviation now, degrees (for the tests).
    #[cfg(test)]
    fn sigma_deg(&self) -> f64 {
        self.variance_rad2.sqrt().to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_way_takes_every_turn_whole() {
        let mut h = HeadingFilter::new(HeadingFrom::Search);
        for theta in [0.001, -0.05, 0.3] {
            assert_eq!(h.take(theta, Taken::Four), theta);
        }
    }

    #[test]
    fn at_a_start_the_first_search_sets_the_heading() {
        let mut h = HeadingFilter::new(HeadingFrom::Filtered);
        // Put down 2° off: the first search takes 99.9 % of it.
        let turn = 2f64.to_radians();
        let taken = h.take(turn, Taken::Four);
        assert!((taken / turn - 1.0).abs() < 1e-3, "{taken}");
        assert!(h.sigma_deg() < 0.07, "{}", h.sigma_deg());
        h.restart();
        assert!((h.sigma_deg() - 3.0).abs() < 1e-9);
    }

    #[test]
    fn every_5_cm_it_takes_a_fifth_of_a_turn_and_none_of_an_outlier() {
        let mut h = HeadingFilter::new(HeadingFrom::Filtered);
        h.take(0.0, Taken::Four);
        // Searches 5 cm apart: the gain settles at P/(P + R) ≈ 0.2 (method.md §4).
        let mut gain = 0.0;
        for _ in 0..200 {
            h.tracked(0.05, 0);
            let small = 0.01f64.to_radians();
            gain = h.take(small, Taken::Four) / small;
        }
        assert!((0.18..0.22).contains(&gain), "{gain}");
        // The heading is known to 0.03°: a 2.6° turn is not taken, a 0.1° one is in part.
        assert!(h.sigma_deg() < 0.035, "{}", h.sigma_deg());
        h.tracked(0.05, 0);
        assert_eq!(h.take(2.6f64.to_radians(), Taken::Four), 0.0);
        let tenth = 0.1f64.to_radians();
        assert!(h.take(tenth, Taken::Four) > 0.1 * tenth);
        // Three quadrants count less; a metre of lost frames lets a turn in again.
        h.tracked(0.05, 0);
        let three = h.take(tenth, Taken::Three { left_out: 0 }) / tenth;
        assert!(three < gain / 3.0, "{three}");
        h.tracked(0.05, 70);
        assert!(h.take(2.6f64.to_radians(), Taken::Four) > 0.0);
    }

    #[test]
    fn the_names_are_the_configs() {
        for h in HeadingFrom::ALL {
            assert_eq!(h.name().parse::<HeadingFrom>(), Ok(h));
        }
        assert_eq!(
            "kalman".parse::<HeadingFrom>(),
            Err("no heading 'kalman' (one of search, filtered)".into())
        );
    }
}
