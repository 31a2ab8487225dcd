//! The one world pose of groundtrack: a planar pose (position and heading) in metres and
//! radians, world frame x forward at the start, y left, θ counter-clockwise (ROS REP-103).
//! The simulator's truth, the controller's estimate and way points, and the report's
//! figures are all this type; the tracker's image poses (pixels, the `track` convention)
//! become it in one place in the app. A leaf crate, so that both the control crate and the
//! vehicle crate may use it while neither depends on the other.

use glam::DVec2;

/// Position in metres and heading in radians.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// x in metres.
    pub x_m: f64,
    /// y in metres.
    pub y_m: f64,
    /// Heading in radians, counter-clockwise from +x.
    pub theta_rad: f64,
}

impl Pose2 {
    /// A pose from its parts.
    pub const fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Pose2 {
            x_m,
            y_m,
            theta_rad,
        }
    }

    /// Distance between the two positions, metres.
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x_m - other.x_m).hypot(self.y_m - other.y_m)
    }

    /// The position as a vector.
    pub fn position(&self) -> DVec2 {
        DVec2::new(self.x_m, self.y_m)
    }

    /// Maps a point given in this pose's frame into the outer frame.
    pub fn transform_point(&self, local: DVec2) -> DVec2 {
        self.position() + DVec2::from_angle(self.theta_rad).rotate(local)
    }

    /// Maps a point of the outer frame into this pose's frame.
    pub fn inverse_transform_point(&self, outer: DVec2) -> DVec2 {
        DVec2::from_angle(-self.theta_rad).rotate(outer - self.position())
    }

    /// `self ⊕ other`: `other` expressed in this pose's frame, mapped to the outer frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let p = self.transform_point(other.position());
        Pose2::new(p.x, p.y, self.theta_rad + other.theta_rad)
    }

    /// `self⁻¹`: the outer frame seen from this pose, so that `self ⊕ self⁻¹` is the
    /// identity.
    pub fn inverse(&self) -> Pose2 {
        let p = DVec2::from_angle(-self.theta_rad).rotate(-self.position());
        Pose2::new(p.x, p.y, -self.theta_rad)
    }

    /// Moves along a constant twist for `dt_s` seconds: body-frame velocity `(vx, vy)` in
    /// m/s and yaw rate `omega` in rad/s, integrated exactly (an arc).
    pub fn advanced(&self, vx: f64, vy: f64, omega: f64, dt_s: f64) -> Pose2 {
        let dtheta = omega * dt_s;
        // Body-frame displacement of a constant twist: V(dθ)·v·dt.
        let (a, b) = if dtheta.abs() < 1e-9 {
            (1.0 - dtheta * dtheta / 6.0, dtheta / 2.0)
        } else {
            (dtheta.sin() / dtheta, (1.0 - dtheta.cos()) / dtheta)
        };
        let local = DVec2::new(a * vx - b * vy, b * vx + a * vy) * dt_s;
        let p = self.transform_point(local);
        Pose2::new(p.x, p.y, self.theta_rad + dtheta)
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let a = angle_rad.rem_euclid(std::f64::consts::TAU);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Pose2, b: &Pose2) -> bool {
        a.distance(b) < 1e-12 && (a.theta_rad - b.theta_rad).abs() < 1e-12
    }

    #[test]
    fn a_pose_composed_with_its_inverse_is_the_identity() {
        let a = Pose2::new(1.5, -0.25, 0.7);
        let b = Pose2::new(-0.3, 2.0, -1.2);
        assert!(close(&a.compose(&a.inverse()), &Pose2::default()));
        assert!(close(&a.inverse().compose(&a), &Pose2::default()));
        // (a ⊕ b)⁻¹ = b⁻¹ ⊕ a⁻¹, and a point goes out and back.
        assert!(close(
            &a.compose(&b).inverse(),
            &b.inverse().compose(&a.inverse())
        ));
        let p = DVec2::new(0.4, -0.9);
        assert!(a.inverse_transform_point(a.transform_point(p)).distance(p) < 1e-12);
        assert_eq!(
            Pose2::new(1.0, 2.0, 0.0).inverse(),
            Pose2::new(-1.0, -2.0, 0.0)
        );
    }
}
