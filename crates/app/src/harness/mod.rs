//! The simulated runs: teach and repeat on the simulated world with faults injected, the
//! open-loop drives of the odometry tests and the speed calibration, the controller alone
//! localized by the truth, the pilot's drive as a script, and a path repeated over days
//! as its floor changes. The
//! simulator stands in for the physical world only; the pipeline it drives is the real one.

pub mod faults;
pub mod floor_days;
pub mod open_loop;
pub mod pilot_script;
pub mod sim_run;
pub mod truth_loop;
