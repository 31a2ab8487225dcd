//! The integrated pose in image pixels, in the `track` convention (ARCHITECTURE.md): a point
//! `p_f` of frame f lies at `R(θ)·(p_f − c) + c + (x, y)` in frame 0.

use glam::DVec2;

/// Position (pixels) and rotation (radians) of the current frame in frame 0's image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImagePose {
    /// x in frame 0's pixels.
    pub x_px: f64,
    /// y in frame 0's pixels.
    pub y_px: f64,
    /// Rotation, positive from +x toward +y.
    pub theta_rad: f64,
}

impl ImagePose {
    /// Adds one frame's motion, negatively (method.md §2: the image moves opposite to the
    /// vehicle). `v` and `omega` map the previous frame onto the current one about the
    /// image centre: `p_cur = R(ω)(p_prev − c) + c + v`. The translation is rotated by the
    /// new heading, which composes the two maps exactly (the paper rotates by the old one;
    /// the difference, ω·|v| a frame, adds up along curves).
    pub fn integrate(&mut self, v: DVec2, omega: f64) {
        self.theta_rad -= omega;
        let (s, c) = self.theta_rad.sin_cos();
        self.x_px -= c * v.x - s * v.y;
        self.y_px -= s * v.x + c * v.y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composing frame-to-frame maps gives the map from the last frame to frame 0.
    #[test]
    fn integration_composes_frame_maps_exactly() {
        let c = (256.0, 240.0);
        let steps = [
            ((3.0, -1.0), 0.01),
            ((-2.5, 4.0), -0.03),
            ((10.0, 0.5), 0.02),
        ];
        let mut pose = ImagePose::default();
        // Follow one point of the last frame back to frame 0 by inverting each map.
        let p_last = (300.0f64, 200.0f64);
        let mut p = p_last;
        for &(v, w) in steps.iter().rev() {
            let (x, y) = (p.0 - c.0 - v.0, p.1 - c.1 - v.1);
            let (s, co) = f64::sin_cos(-w);
            p = (co * x - s * y + c.0, s * x + co * y + c.1);
        }
        for &(v, w) in &steps {
            pose.integrate(DVec2::from(v), w);
        }
        let (s, co) = pose.theta_rad.sin_cos();
        let (x, y) = (p_last.0 - c.0, p_last.1 - c.1);
        let mapped = (
            co * x - s * y + c.0 + pose.x_px,
            s * x + co * y + c.1 + pose.y_px,
        );
        assert!((mapped.0 - p.0).abs() < 1e-9 && (mapped.1 - p.1).abs() < 1e-9);
    }
}
