//! What the debug window watches ([`Scene`]: it decides the window's controls) and how the
//! window behaves: plain types that the commands and the window share.

use std::path::PathBuf;
use std::time::Duration;

pub use crate::harness::sim_run::Teacher;

/// The simulated world, when there is one: drawn on the map in its own frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldView {
    /// Centres of the gate poles, metres.
    pub poles: Vec<[f64; 2]>,
    /// The poles' radius.
    pub pole_radius_m: f64,
    /// The body's length and width.
    pub body_m: [f64; 2],
}

/// What is being watched: it decides which controls the window offers.
#[derive(Clone, Debug, PartialEq)]
pub enum Scene {
    /// The simulator, with its world to draw.
    Sim {
        /// Poles and the vehicle's size.
        world: WorldView,
        /// The virtual pilot teaches, or a person at the keyboard.
        teacher: Teacher,
    },
    /// A log replayed.
    Replay,
    /// The vehicle.
    Vehicle,
}

/// How the window behaves besides what it shows.
#[derive(Clone, Debug, Default)]
pub struct WindowOptions {
    /// Close by itself after this long.
    pub close_after: Option<Duration>,
    /// Save a PNG of the window here just before closing by itself.
    pub screenshot: Option<PathBuf>,
    /// Whether the screenshot may replace a file that is there.
    pub overwrite: crate::files::output_file::Overwrite,
}
