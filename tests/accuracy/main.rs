//! Accuracy: the algorithms on simulated drives, in lock-step (the same from their seed
//! on any machine, whatever else runs): odometry, acquisition, lost tracking, the
//! absolute search, registration, the control loop, teach and repeat, a path repeated
//! over days as its floor changes, faults, flicker, calibration, the golden log.
//!
//! One test binary of several modules, so that a newcomer's `cargo test` links a few
//! binaries, not one per file; a test that must run alone (real time, load) has a binary
//! of its own (`tests/*.rs`). Each module is one subject, its doc comment saying what
//! it shows.

#[path = "../common/mod.rs"]
mod common;

mod absolute_search;
mod acquisition;
mod calibration;
mod control_loop;
mod faults;
mod flicker;
mod floor_days;
mod golden;
mod lost_tracking;
mod odometry;
mod reference_pixels;
mod registration;
mod teach_repeat;
