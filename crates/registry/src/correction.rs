//! Applying a search's result to the pose (method.md §4, eq. 5). The search ran on a frame
//! taken at P_SEARCH; by the time it ends the estimate has moved on to P_FOUND. The error
//! (T, Δθ) belongs to the older pose, and the motion since, V = P_FOUND − P_SEARCH, was
//! measured with the old heading, so it turns by Δθ too:
//! `P_CORRECTED = P_SEARCH + T + Rot(Δθ)·V`, `θ_CORRECTED = θ_FOUND + Δθ`.
//!
//! That is a rigid motion of the plane about P_SEARCH ([`Rigid::correction`]). A result
//! that arrives after newer corrections were applied (results late by more than the
//! interval between searches) must first take back the motions applied since its frame,
//! or they count twice.

use std::collections::VecDeque;

use glam::DVec2;
use groundtrack_tracker::ImagePose;

/// What a search found: the true pose is the estimate's shifted by `t_px` and turned by
/// `theta_rad` (eq. 5's T and Δθ; full-resolution pixels in frame 0's axes, radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseOffset {
    /// T.
    pub t_px: DVec2,
    /// Δθ.
    pub theta_rad: f64,
}

/// A rigid motion of the plane acting on poses: the position turned by `rotation_rad`
/// about the origin, then shifted by `shift_px`; the heading turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    /// The turn, radians.
    pub rotation_rad: f64,
    /// The shift after the turn, pixels.
    pub shift_px: DVec2,
}

impl Rigid {
    /// No motion at all: [`Rigid::apply`] gives the pose back exactly.
    pub const IDENTITY: Rigid = Rigid {
        rotation_rad: 0.0,
        shift_px: DVec2::ZERO,
    };

    /// Eq. 5's motion: about `search`, shifted by T and turned by Δθ.
    pub fn correction(search: &ImagePose, offset: &PoseOffset) -> Rigid {
        let PoseOffset { t_px, theta_rad } = *offset;
        let turned = Rigid {
            rotation_rad: theta_rad,
            shift_px: DVec2::ZERO,
        }
        .apply(search);
        Rigid {
            rotation_rad: theta_rad,
            shift_px: DVec2::new(
                search.x_px + t_px.x - turned.x_px,
                search.y_px + t_px.y - turned.y_px,
            ),
        }
    }

    /// `p` moved.
    pub fn apply(&self, p: &ImagePose) -> ImagePose {
        let (s, c) = self.rotation_rad.sin_cos();
        ImagePose {
            x_px: c * p.x_px - s * p.y_px + self.shift_px.x,
            y_px: s * p.x_px + c * p.y_px + self.shift_px.y,
            theta_rad: p.theta_rad + self.rotation_rad,
        }
    }

    /// This motion, then `next`.
    pub fn then(&self, next: &Rigid) -> Rigid {
        let (s, c) = next.rotation_rad.sin_cos();
        let DVec2 { x, y } = self.shift_px;
        Rigid {
            rotation_rad: self.rotation_rad + next.rotation_rad,
            shift_px: DVec2::new(
                c * x - s * y + next.shift_px.x,
                s * x + c * y + next.shift_px.y,
            ),
        }
    }

    /// The motion that takes this one back.
    pub fn inverse(&self) -> Rigid {
        let (s, c) = (-self.rotation_rad).sin_cos();
        let DVec2 { x, y } = self.shift_px;
        Rigid {
            rotation_rad: -self.rotation_rad,
            shift_px: DVec2::new(-(c * x - s * y), -(s * x + c * y)),
        }
    }
}

/// The corrected current pose (eq. 5).
pub fn corrected(search: &ImagePose, found: &ImagePose, offset: &PoseOffset) -> ImagePose {
    let PoseOffset { t_px, theta_rad } = *offset;
    let v = DVec2::new(found.x_px - search.x_px, found.y_px - search.y_px);
    let (s, c) = theta_rad.sin_cos();
    ImagePose {
        x_px: search.x_px + t_px.x + c * v.x - s * v.y,
        y_px: search.y_px + t_px.y + s * v.x + c * v.y,
        theta_rad: found.theta_rad + theta_rad,
    }
}

/// The corrections applied to the estimate lately, each with the frame tracked last before
/// it, so that a result of an earlier frame takes them back first: the estimate on its
/// frame did not have them, and its correction replaces them.
#[derive(Clone, Debug, Default)]
pub struct Corrections {
    applied: VecDeque<(u64, Rigid)>,
}

impl Corrections {
    /// None applied yet (at most a few are out at a time).
    pub fn new() -> Corrections {
        Corrections {
            applied: VecDeque::with_capacity(4),
        }
    }

    /// Forgets them all (the estimate starts over).
    pub fn clear(&mut self) {
        self.applied.clear();
    }

    /// Applies the correction `offset` found on frame `searched`, whose
    /// estimate then was `then`, to the estimate `now`, frame `tracked` being the last one
    /// tracked; the corrections applied since `searched` are taken back first. Gives the
    /// corrected estimate now and then.
    pub fn apply(
        &mut self,
        searched: u64,
        then: &ImagePose,
        now: &ImagePose,
        offset: &PoseOffset,
        tracked: u64,
    ) -> (ImagePose, ImagePose) {
        // Those applied before the frame searched are in its estimate already.
        while self
            .applied
            .front()
            .is_some_and(|&(after, _)| after < searched)
        {
            self.applied.pop_front();
        }
        let back = (self.applied.iter().rev()).fold(Rigid::IDENTITY, |back, (_, moved)| {
            back.then(&moved.inverse())
        });
        let now = corrected(then, &back.apply(now), offset);
        let moved = back.then(&Rigid::correction(then, offset));
        self.applied.push_back((tracked, moved));
        (now, corrected(then, then, offset))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offset(x: f64, y: f64, theta_rad: f64) -> PoseOffset {
        PoseOffset {
            t_px: DVec2::new(x, y),
            theta_rad,
        }
    }

    /// A vehicle whose estimate had a heading error keeps it while it drives on: the
    /// corrected pose is where it truly is, the motion since the search included.
    #[test]
    fn the_motion_during_the_search_turns_with_the_heading_error() {
        let truth_at_search = ImagePose {
            x_px: 100.0,
            y_px: 50.0,
            theta_rad: 0.3,
        };
        let found_offset = offset(4.0, -3.0, 0.05);
        let (t, dtheta) = (found_offset.t_px, found_offset.theta_rad);
        let search = ImagePose {
            x_px: truth_at_search.x_px - t.x,
            y_px: truth_at_search.y_px - t.y,
            theta_rad: truth_at_search.theta_rad - dtheta,
        };
        // The vehicle moves 40 px along its true heading; the estimate sees the same motion
        // along its own (wrong) heading.
        let step = |p: &ImagePose, d: f64| ImagePose {
            x_px: p.x_px + d * p.theta_rad.cos(),
            y_px: p.y_px + d * p.theta_rad.sin(),
            theta_rad: p.theta_rad,
        };
        let truth_now = step(&truth_at_search, 40.0);
        let found = step(&search, 40.0);
        let c = corrected(&search, &found, &found_offset);
        assert!((c.x_px - truth_now.x_px).abs() < 1e-9);
        assert!((c.y_px - truth_now.y_px).abs() < 1e-9);
        assert!((c.theta_rad - truth_now.theta_rad).abs() < 1e-12);
        // Without the rotation of V the position would be off by about Δθ·|V| = 2 px.
        let naive = (
            search.x_px + t.x + found.x_px - search.x_px,
            search.y_px + t.y + found.y_px - search.y_px,
        );
        assert!((naive.0 - truth_now.x_px).hypot(naive.1 - truth_now.y_px) > 1.9);
    }

    #[test]
    fn eq_5_as_a_rigid_motion_composes_and_comes_back() {
        let search = ImagePose {
            x_px: 100.0,
            y_px: 50.0,
            theta_rad: 0.3,
        };
        let found = ImagePose {
            x_px: 160.0,
            y_px: 20.0,
            theta_rad: 0.4,
        };
        let close = |a: &ImagePose, b: &ImagePose| {
            (a.x_px - b.x_px).abs() < 1e-9
                && (a.y_px - b.y_px).abs() < 1e-9
                && (a.theta_rad - b.theta_rad).abs() < 1e-12
        };
        let c = Rigid::correction(&search, &offset(4.0, -3.0, 0.05));
        assert!(close(
            &c.apply(&found),
            &corrected(&search, &found, &offset(4.0, -3.0, 0.05))
        ));
        assert!(close(&c.inverse().apply(&c.apply(&found)), &found));
        let d = Rigid::correction(&found, &offset(-1.0, 2.0, -0.02));
        assert!(close(
            &c.then(&d).apply(&search),
            &d.apply(&c.apply(&search))
        ));
        assert_eq!(Rigid::IDENTITY.apply(&found), found);
    }

    /// A vehicle's true poses, driving a curve at 6 px and 0.01 rad a frame. An estimate
    /// misplaced by a rigid motion of the truth is one whose odometry is exact.
    struct Drive {
        truth: Vec<ImagePose>,
    }

    impl Drive {
        fn new(frames: usize) -> Drive {
            let mut truth = vec![ImagePose {
                x_px: 10.0,
                y_px: -20.0,
                theta_rad: 0.2,
            }];
            for k in 1..frames {
                let p = truth[k - 1];
                truth.push(ImagePose {
                    x_px: p.x_px + 6.0 * p.theta_rad.cos(),
                    y_px: p.y_px + 6.0 * p.theta_rad.sin(),
                    theta_rad: p.theta_rad + 0.01,
                });
            }
            Drive { truth }
        }

        /// What a search on frame `k` finds of `estimate` there: the error against the
        /// truth, as (T, Δθ) about the estimate.
        fn found(&self, k: usize, estimate: &ImagePose) -> PoseOffset {
            let t = self.truth[k];
            offset(
                t.x_px - estimate.x_px,
                t.y_px - estimate.y_px,
                t.theta_rad - estimate.theta_rad,
            )
        }
    }

    fn assert_close(a: &ImagePose, b: &ImagePose, what: &str) {
        let d = (a.x_px - b.x_px).hypot(a.y_px - b.y_px);
        assert!(
            d < 1e-9 && (a.theta_rad - b.theta_rad).abs() < 1e-12,
            "{what}: {a:?} against {b:?}"
        );
    }

    #[test]
    fn a_result_arriving_late_corrects_the_estimate_now() {
        let drive = Drive::new(40);
        let error = Rigid::correction(&drive.truth[0], &offset(7.0, -4.0, 0.03));
        let estimate = |k: usize| error.apply(&drive.truth[k]);
        let mut c = Corrections::new();
        // Searched on frame 10, applied after frame 30 was tracked.
        let then = estimate(10);
        let found = drive.found(10, &then);
        let (now, corrected_then) = c.apply(10, &then, &estimate(30), &found, 30);
        assert_close(&now, &drive.truth[30], "now");
        assert_close(&corrected_then, &drive.truth[10], "then");
    }

    #[test]
    fn overlapping_results_count_once() {
        let drive = Drive::new(40);
        let error = Rigid::correction(&drive.truth[0], &offset(7.0, -4.0, 0.03));
        let mut c = Corrections::new();
        // Frames 10 and 20 searched with the same error; the first result applied after
        // frame 25, the second after frame 30: it must take the first back, not add to it.
        let estimate = |k: usize| error.apply(&drive.truth[k]);
        let first = drive.found(10, &estimate(10));
        let second = drive.found(20, &estimate(20));
        let (at25, _) = c.apply(10, &estimate(10), &estimate(25), &first, 25);
        assert_close(&at25, &drive.truth[25], "after the first");
        // The tracker carries the corrected estimate on to frame 30.
        let carried = Rigid::correction(&estimate(10), &first);
        let at30 = carried.apply(&estimate(30));
        assert_close(&at30, &drive.truth[30], "carried");
        let (now, then) = c.apply(20, &estimate(20), &at30, &second, 30);
        assert_close(&now, &drive.truth[30], "after the second");
        assert_close(&then, &drive.truth[20], "the second's frame");
        // Applied without the roll-back, the second counts the error twice.
        let twice = corrected(&estimate(20), &at30, &second);
        assert!((twice.x_px - drive.truth[30].x_px).hypot(twice.y_px - drive.truth[30].y_px) > 5.0);
    }

    #[test]
    fn a_result_of_a_frame_after_a_correction_keeps_it() {
        let drive = Drive::new(40);
        let first = Rigid::correction(&drive.truth[0], &offset(7.0, -4.0, 0.03));
        let mut c = Corrections::new();
        let e1 = |k: usize| first.apply(&drive.truth[k]);
        let found = drive.found(10, &e1(10));
        let (at12, _) = c.apply(10, &e1(10), &e1(12), &found, 12);
        assert_close(&at12, &drive.truth[12], "after the first");
        // A new error from frame 15 on (drift), searched on frame 20 (after the first
        // was applied), collected after frame 30: the first stays, only the new error goes.
        let second = Rigid::correction(&drive.truth[15], &offset(-3.0, 2.0, -0.02));
        let e2 = |k: usize| second.apply(&drive.truth[k]);
        let found = drive.found(20, &e2(20));
        let (now, _) = c.apply(20, &e2(20), &e2(30), &found, 30);
        assert_close(&now, &drive.truth[30], "after the second");
    }
}
