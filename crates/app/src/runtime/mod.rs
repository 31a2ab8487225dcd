//! What runs while the vehicle drives: the threaded pipeline around the per-frame step,
//! the watch a window reads it through without ever being waited for, and a frame source
//! under a window.

pub mod pipeline;
pub mod watch;
pub mod watched_source;
