//! Where the vehicle and its camera truly were at one frame, when something outside the
//! localization knows it: the simulator always, a motion-capture rig or a surveyed track
//! perhaps on the real floor. The pipeline carries it beside each frame only to measure
//! itself against it (deviation from the taught path, the error of a correction); no
//! decision ever reads it.

use groundtrack_geometry::Pose2;

/// The truth at one frame: what a perfect localizer would report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Frame sequence number.
    pub seq: u64,
    /// Time of the frame (middle of its exposure), seconds.
    pub t_s: f64,
    /// Pose of the vehicle (axle midpoint).
    pub vehicle: Pose2,
    /// Pose of the camera.
    pub camera: Pose2,
    /// Signed speed.
    pub speed_mps: f64,
    /// Distance travelled so far (the true odometer).
    pub distance_m: f64,
    /// Relative image scale from camera-height changes.
    pub scale: f64,
}
