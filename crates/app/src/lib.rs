//! The `groundtrack` application, by role: the subcommands ([`commands`], none using
//! another), the threaded pipeline that wires camera, tracker, registry, control and drive
//! together ([`runtime`]), what `run` assembles on the vehicle ([`rig`]), the simulated
//! teach-and-repeat runs ([`harness`]), the files it reads and writes, MCAP logs among them
//! ([`files`]), the report of a run ([`report`]) and the debug window ([`ui`]); the modules
//! at the top are the leaves all of them share.

// First, so that its macros (`outln!`, `errln!`) are in scope in every module after it.
#[macro_use]
pub mod console;
pub mod bounds;
pub mod cli;
pub mod clock;
pub mod commands;
pub mod diagnostics;
pub mod files;
pub mod frame_view;
pub mod fuzzing;
pub mod harness;
pub mod priority;
pub mod record;
pub mod relative_search;
pub mod report;
pub mod rig;
pub mod runtime;
pub mod speed_drive;
pub mod stats;
pub mod ui;
pub mod vehicle_terms;
