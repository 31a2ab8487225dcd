//! One frame of teach and repeat as library code, thread-free: the [`FrameStep`] takes a
//! frame, the operator's buttons and the link, and an absolute search's result if one has
//! come, and gives the command for the wheels with what it was decided from.
//!
//! Within it the [`Localizer`] says where the vehicle is: the relative search (the
//! tracker) on every frame; while recording a ground image registered every 5 cm; while
//! repeating an absolute search asked for near each registered image, run on the
//! searcher's pool, and its result applied with eq. 5 on the frame where it is collected,
//! the corrections made since the frame searched taken back first (method.md §3, §4).
//! The controller (the control crate) decides the command from the estimate, which
//! [`to_world`] puts into its frame. The pipeline wires threads and I/O around this.

mod frame_step;
mod localizer;
mod world_frame;

pub use frame_step::{Collection, FrameStep, Seen, Stepped};
pub use localizer::{Collected, Localizer, Searching};
pub use world_frame::to_world;

use groundtrack_tracker::{ConfigError, ImageError, TrackError};

/// Why a localizer could not be made or a frame not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LocalizeError {
    /// The tracker's parameters do not fit the frame.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A frame or the flat field does not fit the camera's size.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// The relative search failed.
    #[error(transparent)]
    Track(#[from] TrackError),
    /// The frames are too small for a registered image and a search around it.
    #[error("a {width}x{height} camera is too small")]
    TooSmall {
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
    },
    /// The absolute search's threads could not be started.
    #[error("the absolute search's threads: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// A repeat needs a path of two registered images or more.
    #[error("the path to repeat holds {0} registered images")]
    PathTooShort(usize),
}
