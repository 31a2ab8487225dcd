//! `--ui` for `sim`, `replay` and `run`: the work of the command with a watch on it and
//! the debug window on the main thread (feature `ui`), or without the feature a one-line
//! error saying how to build it. What is watched ([`Scene`]) decides the window's controls.

use std::time::Duration;

use anyhow::Result;

use crate::cli::WindowArgs;
use crate::runtime::watch::Watch;
use crate::ui::scene::{Scene, WindowOptions};

/// What a build without the feature `ui` says to `--ui`.
const NO_WINDOW: &str = "--ui: this groundtrack was built without the debug window; build it \
    with `cargo build --release --features ui` (or `cargo run --release --features ui -- …`)";

/// Refuses `--ui` at once in a build without the window (before the command says
/// anything of what it would do).
pub fn check(args: &WindowArgs) -> Result<()> {
    if args.ui && !cfg!(feature = "ui") {
        anyhow::bail!(NO_WINDOW);
    }
    options_of(args).map(|_| ())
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
    let options = options_of(args)?;
    open(scene, options, work)
}

/// The window's options from the command line; a duration that is no number of seconds is
/// refused.
fn options_of(args: &WindowArgs) -> Result<WindowOptions> {
    let close_after = match args.ui_seconds {
        Some(s) => Some(Duration::from_secs_f64(
            crate::bounds::DURATION_S.check_named("--ui-seconds", s)?,
        )),
        None => None,
    };
    Ok(WindowOptions {
        close_after,
        screenshot: args.ui_screenshot.clone(),
        overwrite: args.overwrite,
    })
}

#[cfg(feature = "ui")]
fn open<T: Send + 'static>(
    scene: Scene,
    options: WindowOptions,
    work: impl FnOnce(Option<Watch>) -> Result<T> + Send + 'static,
) -> Result<T> {
    crate::ui::app::with_window(scene, options, move |watch| work(Some(watch)))
}

#[cfg(not(feature = "ui"))]
fn open<T: Send + 'static>(
    _scene: Scene,
    _options: WindowOptions,
    _work: impl FnOnce(Option<Watch>) -> Result<T> + Send + 'static,
) -> Result<T> {
    anyhow::bail!(NO_WINDOW)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_that_would_close_at_no_time_is_refused() {
        for bad in [f64::NAN, -1.0, f64::INFINITY, 1e9] {
            let args = WindowArgs {
                ui: true,
                ui_seconds: Some(bad),
                ui_screenshot: None,
                ..WindowArgs::default()
            };
            let e = check(&args).unwrap_err().to_string();
            assert!(e.starts_with("--ui"), "{e}");
        }
    }
}
