//! The `groundtrack` application: the command line, the threaded pipeline that wires
//! camera, tracker, registry, control and drive together, the report of a run, and the
//! simulated teach-and-repeat run (also through the serial link), the MCAP logs and their
//! replay.

// First, so that its macros (`outln!`, `errln!`) are in scope in every module after it.
#[macro_use]
pub mod console;
pub mod assess;
pub mod bounds;
pub mod calibrate;
pub mod cli;
pub mod clock;
pub mod config;
pub mod diagnostics;
pub mod eval;
pub mod faults;
pub mod fuzzing;
pub mod input_file;
pub mod mcap_log;
pub mod mcu_script;
pub mod mcu_sim_cmd;
pub mod open_loop;
pub mod output_file;
pub mod path_cmd;
pub mod path_store;
pub mod pilot_script;
pub mod pipeline;
pub mod priority;
pub mod record;
pub mod relative_search;
pub mod replay_cmd;
pub mod report;
pub mod run_cmd;
pub mod scene;
pub mod serial_sim;
pub mod sim_cmd;
pub mod sim_run;
pub mod stats;
pub mod trace;
pub mod track_cmd;
#[cfg(feature = "ui")]
pub mod ui;
pub mod vehicle_terms;
pub mod watch;
pub mod watched_source;
pub mod window;
pub mod world_frame;
