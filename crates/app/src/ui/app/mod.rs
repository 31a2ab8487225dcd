//! The egui debug window (feature `ui`) of `sim`, `replay` and `run --ui`: what the camera
//! sees with the reference pixels of both tracking areas, the absolute search beside the
//! frame it searched, a map of the path, the estimate and (simulated) the truth, live
//! plots, and the vehicle's buttons, an emergency stop, keyboard driving in simulation
//! and pause / step / speed in replay.
//!
//! The window runs on the main thread; the run goes on a thread of its own and publishes
//! snapshots through a [`Watch`] that never waits for the window (see [`crate::runtime::watch`]).
//! [`App::show`] draws one frame from a plain `egui::Context`, so the tests drive it with
//! egui_kittest and no display.

mod panel;
mod seen;
mod views;

use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use eframe::egui;
use image::ColorType;

pub use panel::{Keys, ReplaySpeed};
pub use seen::{Seen, Series};

pub use crate::ui::scene::{Scene, WindowOptions, WorldView};

use crate::files::output_file::{self, Overwrite};
use crate::runtime::watch::{self, Controls, Latest, Watch, Watcher};

/// Frames between snapshots: 70 Hz / 3 ≈ 23 a second, as many as the window draws.
pub const EVERY: u64 = 3;

/// The window's state.
pub struct App {
    watcher: Watcher,
    scene: Scene,
    /// What has been seen of the job.
    pub seen: Seen,
    /// The keyboard's and buttons' state.
    pub keys: Keys,
    /// The pipeline has ended.
    pub ended: bool,
    views: views::Textures,
    options: WindowOptions,
    opened: Instant,
    screenshot_asked: bool,
}

impl App {
    /// A window on `watcher`.
    pub fn new(watcher: Watcher, scene: Scene, options: WindowOptions) -> App {
        App {
            watcher,
            scene,
            seen: Seen::default(),
            keys: Keys::default(),
            ended: false,
            views: views::Textures::default(),
            options,
            opened: Instant::now(),
            screenshot_asked: false,
        }
    }

    /// What the window presses.
    pub fn controls(&self) -> &Arc<Controls> {
        &self.watcher.controls
    }

    /// Takes in the newest snapshot (never waits) and draws the window once.
    pub fn show(&mut self, ctx: &egui::Context) {
        match self.watcher.latest() {
            Latest::New(s) => {
                if let Some(old) = self.seen.take(s) {
                    self.watcher.recycle(old);
                }
            }
            Latest::Nothing => {}
            Latest::Ended => self.ended = true,
        }
        panel::keyboard(ctx, &self.scene, &mut self.keys, &self.watcher.controls);
        egui::TopBottomPanel::top("status").show(ctx, |ui| {
            let failed = self.watcher.controls.failed();
            panel::status(ui, &self.seen, self.ended, failed.as_deref());
        });
        egui::SidePanel::left("controls")
            .resizable(false)
            .show(ctx, |ui| {
                panel::controls(
                    ui,
                    &self.scene,
                    &self.seen,
                    &mut self.keys,
                    &self.watcher.controls,
                );
            });
        egui::SidePanel::right("plots")
            .default_width(360.0)
            .show(ctx, |ui| views::plots(ui, &self.seen));
        egui::CentralPanel::default().show(ctx, |ui| {
            ui.columns(2, |columns| {
                views::camera(&mut columns[0], ctx, &mut self.views, &self.seen);
                views::search(&mut columns[0], ctx, &mut self.views, &self.seen);
                let world = match &self.scene {
                    Scene::Sim { world, .. } => Some(world),
                    _ => None,
                };
                views::map(&mut columns[1], &self.seen, world);
            });
        });
        // Snapshots come at ~23 a second: draw again soon even without input.
        ctx.request_repaint_after(Duration::from_millis(30));
    }

    /// Closing by itself (`--ui-seconds`): a screenshot first, if one is asked for.
    fn close_by_itself(&mut self, ctx: &egui::Context) {
        let Some(after) = self.options.close_after else {
            return;
        };
        if self.opened.elapsed() < after {
            return;
        }
        match &self.options.screenshot {
            Some(file) => {
                if !self.screenshot_asked {
                    self.screenshot_asked = true;
                    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(Default::default()));
                    return;
                }
                let image = ctx.input(|i| {
                    i.raw.events.iter().find_map(|e| match e {
                        egui::Event::Screenshot { image, .. } => Some(image.clone()),
                        _ => None,
                    })
                });
                let Some(image) = image else { return };
                if let Err(e) = save_png(file, self.options.overwrite, &image) {
                    tracing::warn!("{e:#}");
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            None => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }
}

impl eframe::App for App {
    fn update(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.show(ctx);
        self.close_by_itself(ctx);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        // The run's sources that can end (simulation, replay) end; the vehicle stops.
        self.watcher.controls.close();
    }
}

fn save_png(file: &std::path::Path, overwrite: Overwrite, image: &egui::ColorImage) -> Result<()> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let size = (w as u32, h as u32);
    output_file::write_png(
        file,
        "screenshot",
        overwrite,
        size,
        ColorType::Rgba8,
        &bytes,
    )
}

/// Runs `work` on a thread of its own with a watch on it, and the window on this one
/// until it is closed (by the user, or by itself); then waits for `work`, which is told
/// that the window closed through [`Controls::closed`].
pub fn with_window<T: Send + 'static>(
    scene: Scene,
    options: WindowOptions,
    work: impl FnOnce(Watch) -> Result<T> + Send + 'static,
) -> Result<T> {
    let (watch, watcher) = watch::pair(EVERY);
    let controls = watcher.controls.clone();
    let worker = thread::Builder::new()
        .name("session".into())
        .spawn(move || {
            let controls = watch.controls.clone();
            let result = work(watch);
            if let Err(e) = &result {
                controls.set_failed(format!("{e:#}"));
            }
            result
        })
        .context("starting the session thread")?;
    let app = App::new(watcher, scene, options);
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("groundtrack")
            .with_inner_size([1400.0, 860.0]),
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    let shown = eframe::run_native("groundtrack", native, Box::new(|_| Ok(Box::new(app))));
    // However the window ended, the run is told (on_exit may not have run on an error).
    controls.close();
    let result = worker
        .join()
        .map_err(|_| anyhow!("the session thread panicked"))?;
    shown.map_err(|e| anyhow!("the debug window: {e}"))?;
    result
}
