//! Applying a search's result to the pose (SPEC §4, eq. 5). The search ran on a frame
//! taken at P_SEARCH; by the time it ends the estimate has moved on to P_FOUND. The error
//! (T, Δθ) belongs to the older pose, and the motion since, V = P_FOUND − P_SEARCH, was
//! measured with the old heading, so it turns by Δθ too:
//! `P_CORRECTED = P_SEARCH + T + Rot(Δθ)·V`, `θ_CORRECTED = θ_FOUND + Δθ`.

use groundtrack_tracker::ImagePose;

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
}
