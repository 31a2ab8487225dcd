//! The one place where the tracker's image poses (pixels, the `track` convention) become
//! poses in the control's right-handed world frame (REP-103, metres): the controller, the
//! report and the MCAP log all read an estimate through it.

use groundtrack_geometry::Pose2;
use groundtrack_tracker::ImagePose;

/// The tracker's image pose in the control's right-handed frame (the first teach frame's
/// camera): the camera looks down, so image x is the vehicle's −x and image y its +y.
pub fn to_world(p: &ImagePose, mm_per_px: f64) -> Pose2 {
    Pose2 {
        x_m: -p.x_px * mm_per_px / 1000.0,
        y_m: p.y_px * mm_per_px / 1000.0,
        theta_rad: -p.theta_rad,
    }
}
