//! Files and the command line: the binary run as a person runs it (its subcommands,
//! exit codes and one-line errors), logs replayed, damaged inputs, a crash
//! and a full disk, `eval` and `assess`, and the crates' dependency rule. No test here
//! depends on the machine's speed beyond a generous time limit.
//!
//! One test binary of several modules, so that a newcomer's `cargo test` links a few
//! binaries, not one per file; a test that must run alone (real time, load) has a binary
//! of its own (`tests/*.rs`). Each module is one subject, its doc comment saying what
//! it shows.

#[path = "../common/mod.rs"]
mod common;

mod assess;
mod bad_input;
mod cli;
mod crash;
mod dependency_rule;
mod disk_full;
mod eval;
mod path_cli;
mod replay;
mod sim_cli;
mod track_cli;
