//! The files a person gives and the files the binary writes: reading an input within its
//! size and the memory budget, writing an output without ever losing what was there, the
//! `run` config, the named paths, the MCAP logs, PNG frames and the `mcu-sim` script.

pub mod config;
pub mod frames;
pub mod input_file;
pub mod mcap_log;
pub mod mcu_script;
pub mod output_file;
pub mod path_store;
