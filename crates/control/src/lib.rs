//! Teach-and-repeat control (SPEC §5): the mode state machine, way-point selection, the
//! steering law and the failsafes.
//!
//! To come with the teach-and-repeat issue; this crate holds its place in the workspace.
