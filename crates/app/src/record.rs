//! What the real-time thread did on each frame — the estimate, the searches, control's
//! decision — as one plain record. A leaf: the pipeline makes these, and the report, the
//! MCAP log and replay read them, without any of them depending on another.

use groundtrack_control::{Decision, Mode};
use groundtrack_registry::{PoseOffset, Source, Taken, Verdict};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{InputState, Truth};

/// What an absolute search that ran found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// Accepted, or why not.
    pub verdict: Verdict,
    /// The pose error at the best match; `None` when the registered image had no texture
    /// to look for.
    pub offset: Option<PoseOffset>,
    /// Which quadrants its pose was taken from.
    pub taken: Taken,
}

/// One absolute search as it was collected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchRecord {
    /// Which registered image.
    pub image_index: usize,
    /// The frame searched.
    pub searched_seq: u64,
    /// What it found; `None` when the search could not run.
    pub found: Option<Found>,
    /// How long it took.
    pub ms: f64,
    /// Whether it was applied.
    pub applied: bool,
    /// What the result is of: the image as taught, or one of its experiences.
    pub source: Source,
    /// How many looks were searched at once (the image as taught and its experiences).
    pub looks: usize,
    /// Whether the frame searched was kept as another experience of the image.
    pub kept: bool,
    /// The estimate at the searched frame, before and after the correction.
    pub before: ImagePose,
    /// See `before`.
    pub after: ImagePose,
    /// In simulation: the truth at the searched frame.
    pub truth: Option<Truth>,
}

/// What the real-time thread did on one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRecord {
    /// The frame's sequence number and timestamp.
    pub seq: u64,
    /// See `seq`.
    pub timestamp_ns: u64,
    /// The buttons and RC with the frame.
    pub inputs: InputState,
    /// The mode after this frame's buttons.
    pub mode: Mode,
    /// The estimate after any correction.
    pub estimate: ImagePose,
    /// In simulation: where the camera truly was.
    pub truth: Option<Truth>,
    /// The relative search's time, ms.
    pub relative_ms: f64,
    /// Whether the tracker lost the floor.
    pub lost: bool,
    /// The relative search's distinctness and SAD per pixel (see the tracker's `Step`).
    pub quality: f32,
    /// See `quality`.
    pub sad_per_px: f32,
    /// The sub-pixel refinement failed and the frame was taken to move as the last did.
    pub unrefined: bool,
    /// A ground image registered on this frame.
    pub registered: Option<usize>,
    /// An absolute search asked for on this frame, of this image.
    pub requested: Option<usize>,
    /// An absolute search collected on this frame.
    pub search: Option<SearchRecord>,
    /// What control decided.
    pub decision: Decision,
}

impl FrameRecord {
    /// A record of nothing: frame 0, idle, at the origin (a buffer not yet filled).
    pub fn blank() -> FrameRecord {
        FrameRecord {
            seq: 0,
            timestamp_ns: 0,
            inputs: InputState::default(),
            mode: Mode::Idle,
            estimate: ImagePose::default(),
            truth: None,
            relative_ms: 0.0,
            lost: false,
            quality: 0.0,
            sad_per_px: 0.0,
            unrefined: false,
            registered: None,
            requested: None,
            search: None,
            decision: Decision::default(),
        }
    }
}
