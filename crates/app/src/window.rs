//! `--ui` for `sim`, `replay` and `run`: the work of the command with a watch on it and
//! the debug window on the main thread (feature `ui`), or without the feature a one-line
//! error saying how to build it. What is watched ([`Scene`]) decides the window's controls.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;

use crate::cli::WindowArgs;
use crate::watch::Watch;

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
        /// A person drives with the keyboard (no virtual pilot).
        by_hand: bool,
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
}

impl WindowOptions {
    /// From the command line; a duration that is no number of seconds is refused.
    pub fn of(args: &WindowArgs) -> Result<WindowOptions> {
        let close_after = match args.ui_seconds {
            Some(s) if s.is_finite() && (0.0..=86_400.0).contains(&s) => {
                Some(Duration::from_secs_f64(s))
            }
            Some(s) => anyhow::bail!("--ui-seconds: expected 0 to 86400 seconds, found {s}"),
            None => None,
        };
        Ok(WindowOptions {
            close_after,
            screenshot: args.ui_screenshot.clone(),
        })
    }
}

/// Runs `work` — with a watch and the window when `args.ui`, else as it is.
pub fn with_window<T: Send + 'static>(
    args: &WindowArgs,
    scene: Scene,
    work: impl FnOnce(Option<Watch>) -> Result<T> + Send + 'static,
) -> Result<T> {
    if !args.ui {
        return work(None);
    }
    let options = WindowOptions::of(args)?;
    open(scene, options, work)
}

#[cfg(feature = "ui")]
fn open<T: Send + 'static>(
    scene: Scene,
    options: WindowOptions,
    work: impl FnOnce(Option<Watch>) -> Result<T> + Send + 'static,
) -> Result<T> {
    crate::ui::with_window(scene, options, move |watch| work(Some(watch)))
}

#[cfg(not(feature = "ui"))]
fn open<T: Send + 'static>(
    _scene: Scene,
    _options: WindowOptions,
    _work: impl FnOnce(Option<Watch>) -> Result<T> + Send + 'static,
) -> Result<T> {
    anyhow::bail!(
        "--ui: this groundtrack was built without the debug window; build it with \
         `cargo build --release --features ui` (or `cargo run --release --features ui -- …`)"
    )
}
