//! A run's course, kept for the evaluation's figures (`groundtrack eval`, the paper's Figs.
//! 10–13 and 16–18): where each image was registered, on every frame the estimate beside
//! the truth and beside what the estimate would have been without the corrections, and each
//! absolute search with the deviation before it and the correction it found. The report's
//! builder keeps one when asked ([`crate::report::ReportBuilder::with_trace`]); a run
//! without it pays nothing.

use groundtrack_control::{Direction, Pose2};

/// What the vehicle was doing on a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Being taught.
    Teaching,
    /// Repeating a leg (numbered from 0), this way.
    Leg(u32, Direction),
}

/// One frame, in the control's frame (that of the first frame's camera), metres.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// See [`Stage`].
    pub stage: Stage,
    /// The estimate after any correction.
    pub estimate: Pose2,
    /// The estimate with every correction so far taken back: the odometry alone.
    pub uncorrected: Pose2,
    /// Where the camera truly was, in simulation.
    pub truth: Option<Pose2>,
    /// The distance truly travelled since the start, in simulation.
    pub distance_m: Option<f64>,
    /// Whether the frame lies within a leg's measured span (not past its end).
    pub measured: bool,
}

/// One absolute search collected.
#[derive(Clone, Copy, Debug)]
pub struct Searched {
    /// The leg it was on, and which way.
    pub leg: (u32, Direction),
    /// The distance truly travelled since the start, in simulation.
    pub distance_m: Option<f64>,
    /// The deviation from the path as the vehicle measured it just before (L), mm.
    pub measured_mm: Option<f64>,
    /// The true deviation from the taught path there, mm (simulation).
    pub true_mm: Option<f64>,
    /// The correction found, mm, when it was accepted.
    pub found_mm: Option<f64>,
}

/// See the module's paragraph.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Each registered image: the estimate it was registered at and the truth there.
    pub registered: Vec<(Pose2, Option<Pose2>)>,
    /// Every frame.
    pub frames: Vec<Sample>,
    /// Every absolute search collected while repeating.
    pub searches: Vec<Searched>,
    /// The corrections so far, composed: estimate = corrections ∘ odometry.
    corrections: Option<Pose2>,
    /// The last deviation measured while repeating (the controller's L), mm.
    last_measured_mm: Option<f64>,
}

impl Trace {
    /// A frame: its estimate (after any correction), truth, and whether it is measured.
    pub(crate) fn frame(
        &mut self,
        stage: Stage,
        estimate: Pose2,
        truth: Option<(f64, Pose2)>,
        measured: bool,
    ) {
        let undo = self.corrections.unwrap_or(IDENTITY).inverse();
        self.frames.push(Sample {
            stage,
            estimate,
            uncorrected: undo.compose(&estimate),
            truth: truth.map(|t| t.1),
            distance_m: truth.map(|t| t.0),
            measured,
        });
    }

    /// An image registered at `estimate`, truly at `truth`.
    pub(crate) fn registered(&mut self, estimate: Pose2, truth: Option<Pose2>) {
        self.registered.push((estimate, truth));
    }

    /// The deviation the controller measured on a repeating frame.
    pub(crate) fn measured(&mut self, lateral_mm: f64) {
        self.last_measured_mm = Some(lateral_mm);
    }

    /// A search collected on `leg`.
    pub(crate) fn searched(&mut self, leg: (u32, Direction), search: SearchFacts) {
        if let Some((before, after)) = search.applied {
            // The correction as a rigid motion of the map: after = r ∘ before.
            let r = after.compose(&before.inverse());
            self.corrections = Some(r.compose(&self.corrections.unwrap_or(IDENTITY)));
        }
        self.searches.push(Searched {
            leg,
            distance_m: search.distance_m,
            measured_mm: self.last_measured_mm,
            true_mm: search.true_mm,
            found_mm: search.applied.and(search.found_mm),
        });
    }
}

/// What [`Trace::searched`] needs of a search.
pub(crate) struct SearchFacts {
    /// The estimate before and after, when it was applied.
    pub applied: Option<(Pose2, Pose2)>,
    /// The correction found, mm, when the search could run.
    pub found_mm: Option<f64>,
    /// The distance truly travelled, in simulation.
    pub distance_m: Option<f64>,
    /// The true deviation from the taught path, in simulation.
    pub true_mm: Option<f64>,
}

const IDENTITY: Pose2 = Pose2 {
    x_m: 0.0,
    y_m: 0.0,
    theta_rad: 0.0,
};

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x_m: f64, y_m: f64, theta_rad: f64) -> Pose2 {
        Pose2 {
            x_m,
            y_m,
            theta_rad,
        }
    }

    #[test]
    fn the_corrections_are_taken_back_from_the_estimate() {
        let mut t = Trace::default();
        // Odometry says (1, 0); a correction moves it to (1, 0.1) turned 0.1 rad.
        t.frame(
            Stage::Leg(0, Direction::Forward),
            at(1.0, 0.0, 0.0),
            None,
            true,
        );
        t.searched(
            (0, Direction::Forward),
            SearchFacts {
                applied: Some((at(1.0, 0.0, 0.0), at(1.0, 0.1, 0.1))),
                found_mm: Some(100.0),
                distance_m: None,
                true_mm: None,
            },
        );
        // Odometry then moves 1 m ahead in the vehicle's axes: the corrected estimate is
        // that step from the corrected pose; without the correction it is (2, 0).
        let (s, c) = 0.1f64.sin_cos();
        t.frame(
            Stage::Leg(0, Direction::Forward),
            at(1.0 + c, 0.1 + s, 0.1),
            None,
            true,
        );
        let u = t.frames[1].uncorrected;
        assert!((u.x_m - 2.0).abs() < 1e-12 && u.y_m.abs() < 1e-12, "{u:?}");
        assert!(u.theta_rad.abs() < 1e-12);
        assert_eq!(t.searches[0].found_mm, Some(100.0));
    }
}
