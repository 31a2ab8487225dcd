//! The subcommands, one module each: what a person types after `groundtrack`. Each depends
//! only on the layers below it (the runtime, the rig, the harness, files, the report, the
//! UI and the shared leaves), never on another command (`tests/files/dependency_rule.rs`).

pub mod assess;
pub mod calibrate;
pub mod eval;
pub mod mcu_sim;
pub mod path;
pub mod replay;
pub mod run;
pub mod sim;
pub mod track;
