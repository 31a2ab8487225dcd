//! The `groundtrack` application: the command line, and (in later issues) the threaded
//! pipeline that wires camera, tracker, registry, control and drive together, MCAP
//! logging and replay.

pub mod cli;
pub mod path_cmd;
pub mod sim_cmd;
pub mod teach_repeat;
pub mod track_cmd;
