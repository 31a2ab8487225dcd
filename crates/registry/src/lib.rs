//! Registered ground images, the path file and the absolute search (method.md §3, §4).
//!
//! While teaching, every 0.05 m of estimated travel the [`Registrar`] says to register the
//! 44 × 44 square at the centre of the half-resolution image ([`HalfImage`]) with the
//! pose: a [`GroundImage`] of 1960 bytes. The images make the [`TaughtPath`] (its poses are
//! the way points), written as it grows by a [`PathWriter`] into an append-only file of
//! checked records that [`path_file::load`] reads back, stopping at the first bad record
//! and keeping every good one before it. A spatial index finds the images near a pose.
//!
//! While repeating, the [`SearchTrigger`] says when a registered image is reached, and
//! [`search()`] looks for a registered image in the current frame, ±32
//! half-resolution pixels and ±15 rotation steps around where the estimate expects it,
//! with the tracker's SAD kernels, each pixel's difference capped; the four quadrants'
//! minima must agree (or three, or two, near the estimate: [`Taken`]) before the
//! correction (refined by Gauss–Newton below a pixel and a step) is accepted, and
//! [`corrected`] applies it with the motion made meanwhile (eq. 5); [`Corrections`] does
//! so for results that arrive late, after newer ones; a [`HeadingFilter`] says how much
//! of its turn to take. The [`Searcher`] runs
//! searches on a rayon pool of its own, one at a time, the newest request first; a search
//! looks for a registered image as taught and its [`experience`]s (how the ground there
//! looked on later repeats) at once.

mod correction;
pub mod experience;
mod geometry;
mod half;
mod heading;
mod index;
mod learning;
mod named;
mod path;
pub mod path_file;
mod search;
mod searcher;
mod taken;
mod trigger;

pub use correction::{Corrections, PoseOffset, Rigid, corrected};
pub use experience::{Candidate, Experience, ExperienceMode, Experiences, Source};
pub use geometry::{Geometry, IMAGE_BYTES, PATCH_PIXELS, PATCH_SIDE, QUADRANT_SIDE};
pub use half::{HALF_PAD, HalfImage};
pub use heading::{HeadingFilter, HeadingFrom};
pub use index::SpatialIndex;
pub use path::{
    FRAME_SIDE_PX, GroundImage, MM_PER_PX, POSE_LIMIT_PX, PathParams, Registrar, TaughtPath,
    check_pose,
};
pub use path_file::{Damage, Loaded, PathFileError, PathFileErrorKind, PathWriter};
pub use search::{
    CAP_DN, Minimum, QuadrantRule, Query, SearchConfig, SearchResult, THREE_WITHIN_PX,
    TWO_MIN_DISTINCTNESS, TWO_WITHIN_PX, Verdict, aligned_patch, search, search_among, search_with,
};
pub use searcher::{SearchOutcome, SearchRequest, Searcher};
pub use taken::Taken;
pub use trigger::{SEARCH_RADIUS_MM, SearchTrigger};
