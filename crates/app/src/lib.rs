//! The `groundtrack` application: the command line, the threaded pipeline that wires
//! camera, tracker, registry, control and drive together, the report of a run, and the
//! simulated teach-and-repeat run (also through the serial link), the MCAP logs and their
//! replay.

// First, so that its macros (`outln!`, `errln!`) are in scope in every module after it.
#[macro_use]
pub mod console;
pub mod bounds;
pub mod cli;
pub mod clock;
pub mod commands;
pub mod diagnostics;
pub mod files;
pub mod fuzzing;
pub mod harness;
pub mod priority;
pub mod record;
pub mod relative_search;
pub mod report;
pub mod rig;
pub mod runtime;
pub mod stats;
pub mod ui;
pub mod vehicle_terms;
pub mod world_frame;
