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

use groundtrack_tracker::ImagePose;

/// A rigid motion of the plane acting on poses: the position turned by `rotation_rad`
/// about the origin, then shifted by `shift_px`; the heading turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    /// The turn, radians.
    pub rotation_rad: f64,
    /// The shift after the turn, pixels.
    pub shift_px: (f64, f64),
}

impl Rigid {
    /// No motion at all: [`Rigid::apply`] gives the pose back exactly.
    pub const IDENTITY: Rigid = Rigid {
        rotation_rad: 0.0,
        shift_px: (0.0, 0.0),
    };

    /// Eq. 5's motion: about `search`, shifted by `t_px` and turned by `theta_rad`.
    pub fn correction(search: &ImagePose, t_px: (f64, f64), theta_rad: f64) -> Rigid {
        let turned = Rigid {
            rotation_rad: theta_rad,
            shift_px: (0.0, 0.0),
        }
        .apply(search);
        Rigid {
            rotation_rad: theta_rad,
            shift_px: (
                search.x_px + t_px.0 - turned.x_px,
                search.y_px + t_px.1 - turned.y_px,
            ),
        }
    }

    /// `p` moved.
    pub fn apply(&self, p: &ImagePose) -> ImagePose {
        let (s, c) = self.rotation_rad.sin_cos();
        ImagePose {
            x_px: c * p.x_px - s * p.y_px + self.shift_px.0,
            y_px: s * p.x_px + c * p.y_px + self.shift_px.1,
            theta_rad: p.theta_rad + self.rotation_rad,
        }
    }

    /// This motion, then `next`.
    pub fn then(&self, next: &Rigid) -> Rigid {
        let (s, c) = next.rotation_rad.sin_cos();
        let (x, y) = self.shift_px;
        Rigid {
            rotation_rad: self.rotation_rad + next.rotation_rad,
            shift_px: (
                c * x - s * y + next.shift_px.0,
                s * x + c * y + next.shift_px.1,
            ),
        }
    }

    /// The motion that takes this one back.
    pub fn inverse(&self) -> Rigid {
        let (s, c) = (-self.rotation_rad).sin_cos();
        let (x, y) = self.shift_px;
        Rigid {
            rotation_rad: -self.rotation_rad,
            shift_px: (-(c * x - s * y), -(s * x + c * y)),
        }
    }
}

/// The corrected current pose (eq. 5).
pub fn corrected(
    search: &ImagePose,
    found: &ImagePose,
    t_px: (f64, f64),
    theta_rad: f64,
) -> ImagePose {
    let v = (found.x_px - search.x_px, found.y_px - search.y_px);
    let (s, c) = theta_rad.sin_cos();
    ImagePose {
        x_px: search.x_px + t_px.0 + c * v.0 - s * v.1,
        y_px: search.y_px + t_px.1 + s * v.0 + c * v.1,
        theta_rad: found.theta_rad + theta_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle whose estimate had a heading error keeps it while it drives on: the
    /// corrected pose is where it truly is, the motion since the search included.
    #[test]
    fn the_motion_during_the_search_turns_with_the_heading_error() {
        let truth_at_search = ImagePose {
            x_px: 100.0,
            y_px: 50.0,
            theta_rad: 0.3,
        };
        let (t, dtheta) = ((4.0, -3.0), 0.05);
        let search = ImagePose {
            x_px: truth_at_search.x_px - t.0,
            y_px: truth_at_search.y_px - t.1,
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
        let c = corrected(&search, &found, t, dtheta);
        assert!((c.x_px - truth_now.x_px).abs() < 1e-9);
        assert!((c.y_px - truth_now.y_px).abs() < 1e-9);
        assert!((c.theta_rad - truth_now.theta_rad).abs() < 1e-12);
        // Without the rotation of V the position would be off by about Δθ·|V| = 2 px.
        let naive = (
            search.x_px + t.0 + found.x_px - search.x_px,
            search.y_px + t.1 + found.y_px - search.y_px,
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
        let c = Rigid::correction(&search, (4.0, -3.0), 0.05);
        assert!(close(
            &c.apply(&found),
            &corrected(&search, &found, (4.0, -3.0), 0.05)
        ));
        assert!(close(&c.inverse().apply(&c.apply(&found)), &found));
        let d = Rigid::correction(&found, (-1.0, 2.0), -0.02);
        assert!(close(
            &c.then(&d).apply(&search),
            &d.apply(&c.apply(&search))
        ));
        assert_eq!(Rigid::IDENTITY.apply(&found), found);
    }
}
