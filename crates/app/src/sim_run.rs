//! Teach and repeat in simulation, on the threaded pipeline: the virtual pilot teaches the
//! route (REC … STOP) while the pipeline records it; the next day — the floor as found
//! then, the vehicle put back at the start — the simulated operator presses PLAY and the
//! pipeline repeats the legs. The simulated world runs in lock-step with the pipeline:
//! the command answering frame k moves the vehicle from frame k + 2 on (one frame in
//! flight, as on the vehicle), so the camera renders one frame while the real-time
//! thread works on the one before, and a run is the same from its seed every time.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result};
use crossbeam_channel::{Receiver, Sender, bounded};
use groundtrack_registry::{PathParams, PathWriter, SearchConfig, TaughtPath};
use groundtrack_vehicle::sim::{Phase, Scenario, SimConfig, SimWorld, Truth};
use groundtrack_vehicle::{Buttons, Camera, Drive, DriveCommand, Frame, InputState, Inputs};

use crate::mcap_log::{self, FLAT_FIELD, LogSink, LogStats, RunInfo, TAUGHT_PATH};
use crate::pipeline::{self, DriveLink, FrameSource, Setup};
use crate::priority::{BACKGROUND_NICE, lower_current_thread};
use crate::report::{Report, ReportBuilder, RunFacts};
use crate::stats::Histogram;

/// Frames between a frame and the first frame its command moves the vehicle for.
const COMMAND_LAG: u64 = 2;

/// How long the operator holds PLAY, frames (0.3 s).
const PLAY_HOLD_FRAMES: u64 = 21;

/// The slowest a run may average before it counts as stuck, m/s (a tenth of cruise).
const SLOWEST_MPS: f64 = 0.026;

/// A simulated teach-and-repeat run.
pub struct SimRun {
    /// The world.
    pub scenario: Scenario,
    /// Camera, vehicle, pilot and seed.
    pub config: SimConfig,
    /// Legs to repeat (two per round trip).
    pub legs: u32,
    /// A path taught before (skip teaching), or `None` to teach one.
    pub path: Option<TaughtPath>,
    /// Keep the taught path in this file.
    pub save_path: Option<PathBuf>,
    /// The absolute search's parameters.
    pub search: SearchConfig,
    /// Threads of the absolute search's pool.
    pub search_threads: usize,
    /// How the floor is described in the report.
    pub texture: String,
    /// Where to log the run, if anywhere (teaching is run 0, the repeat run 1).
    pub log: Option<LogSink>,
}

/// What a run gives.
pub struct SimOutcome {
    /// The report.
    pub report: Report,
    /// The path taught (or repeated).
    pub path: TaughtPath,
}

/// Teaches (unless a path is given) and repeats.
pub fn simulate(run: SimRun) -> Result<SimOutcome> {
    let SimRun {
        scenario,
        config,
        legs,
        path,
        save_path,
        search,
        search_threads,
        texture,
        log,
    } = run;
    let camera = config.camera.clone();
    let (name, seed) = (scenario.name.clone(), config.seed);
    let frames_per_leg =
        (scenario.route.length_m() / SLOWEST_MPS * camera.frame_rate_hz) as u64 + 1000;
    let setup = |path: TaughtPath, legs: u32, save: Option<PathWriter>, run: u32| Setup {
        path,
        flat_field: camera.flat_field(200.0),
        search: search.clone(),
        search_threads,
        lockstep: true,
        frame_period: Duration::from_secs_f64(camera.frame_period_s()),
        legs,
        save,
        frame_limit: frames_per_leg * u64::from(legs.max(1)),
        log: log.as_ref().map(|l| l.for_run(run)),
    };
    let mut world = SimWorld::new(scenario, config);
    let mut monitor = ReportBuilder::new(camera.mm_per_px);
    let mut totals = Totals::default();

    let (path, taught_here) = match path {
        Some(path) => (path, false),
        None => {
            let params = PathParams::new(camera.width, camera.height, camera.mm_per_px);
            let save = match &save_path {
                Some(file) => Some(PathWriter::create(file, &params)?),
                None => None,
            };
            let (source, drive) = link(world);
            let done = pipeline::run(
                setup(TaughtPath::new(params), 0, save, 0),
                source,
                drive,
                monitor,
            )
            .context("teaching")?;
            totals.add(&done);
            (world, monitor) = (done.source.world, done.monitor);
            (done.path, true)
        }
    };
    let images = path.len();

    // The next day: the floor as found now, the vehicle back at the start.
    world.set_phase(Phase::Repeat);
    world.place_vehicle(world.scenario().route.start());
    let (source, drive) = link(world);
    let mut source = source;
    // The pilot has gone home; the operator presses PLAY.
    source.pilot_buttons = false;
    source.press_play = PLAY_HOLD_FRAMES;
    let done =
        pipeline::run(setup(path, legs, None, 1), source, drive, monitor).context("repeating")?;
    totals.add(&done);
    let stopped = done.stopped.map(|r| r.to_string());
    let world = done.source.world;
    let report = done.monitor.report(RunFacts {
        scenario: name,
        texture,
        seed,
        legs,
        images: if taught_here { 0 } else { images },
        gate_collisions: world.pole_contacts(),
        log_images_dropped: log.as_ref().map(LogSink::images_dropped),
        stopped,
        ..totals.facts()
    });
    Ok(SimOutcome {
        report,
        path: done.path,
    })
}

/// [`simulate`] with its log in `file` (every `every`th image; 0: none), with the run's
/// description and the attachments a replay needs: the flat field and, when a saved path
/// is repeated, its file `path_file`. The log is finished whatever became of the run, so
/// what it holds is kept; the run's error comes first.
pub fn simulate_logged(
    mut run: SimRun,
    file: &Path,
    every: u32,
    path_file: Option<&Path>,
) -> Result<(SimOutcome, LogStats)> {
    let cam = &run.config.camera;
    let info = RunInfo {
        width: cam.width,
        height: cam.height,
        mm_per_px: cam.mm_per_px,
        frame_period_s: cam.frame_period_s(),
        legs: run.legs,
        search_threads: run.search_threads,
        quadrant_rule: run.search.quadrant_rule,
        taught_here: run.path.is_none(),
        source: format!(
            "sim {} seed {} texture {}",
            run.scenario.name, run.config.seed, run.texture
        ),
    };
    let mut attachments = vec![(FLAT_FIELD.to_string(), cam.flat_field(200.0).data)];
    if let (Some(saved), false) = (path_file, info.taught_here) {
        let bytes = fs::read(saved).with_context(|| saved.display().to_string())?;
        attachments.push((TAUGHT_PATH.to_string(), bytes));
    }
    let (sink, logger) = mcap_log::start(file, &info, attachments, every, true)?;
    run.log = Some(sink);
    let outcome = simulate(run);
    let stats = logger.finish();
    Ok((outcome?, stats?))
}

/// What the teach and repeat runs add up to.
#[derive(Default)]
pub(crate) struct Totals {
    pub wall: Duration,
    pub superseded: u64,
    pub deadline_misses: u64,
    pub deadline_misses_in_stalls: u64,
    pub machine_stalls: u64,
    pub latency: Histogram,
    pub dropped: u64,
    pub records_dropped: u64,
}

impl Totals {
    pub fn add<S, D, M>(&mut self, done: &pipeline::Finished<S, D, M>) {
        self.wall += done.wall;
        self.superseded += done.searches_superseded;
        self.deadline_misses += done.drive_stats.deadline_misses;
        self.deadline_misses_in_stalls += done.deadline_misses_in_stalls;
        self.machine_stalls += done.machine_stalls;
        self.latency.merge(&done.drive_stats.latency);
        self.dropped += done.camera.dropped;
        self.records_dropped += done.records_dropped;
    }

    /// The report's facts these give; the rest left at their defaults.
    pub fn facts(&self) -> RunFacts {
        RunFacts {
            wall_seconds: self.wall.as_secs_f64(),
            searches_skipped: self.superseded,
            deadline_misses: self.deadline_misses,
            deadline_misses_in_stalls: self.deadline_misses_in_stalls,
            machine_stalls: self.machine_stalls,
            latency_ms: self.latency.summary(),
            frames_dropped: self.dropped,
            records_dropped: self.records_dropped,
            ..RunFacts::default()
        }
    }
}

/// The simulated world as the pipeline's camera, and its drive.
fn link(world: SimWorld) -> (SimSource, SimDrive) {
    let (tx, rx) = bounded(COMMAND_LAG as usize + 2);
    let source = SimSource {
        world,
        commands: rx,
        taken: 0,
        pilot_buttons: true,
        press_play: 0,
    };
    (source, SimDrive { commands: tx })
}

/// The simulated camera: renders the world, moved by the commands of two frames before.
pub struct SimSource {
    world: SimWorld,
    commands: Receiver<Option<DriveCommand>>,
    taken: u64,
    /// Whether the pilot's buttons count (teaching).
    pilot_buttons: bool,
    /// PLAY is held for this many first frames.
    press_play: u64,
}

impl FrameSource for SimSource {
    fn next(&mut self, frame: &mut Frame) -> Result<Option<(InputState, Option<Truth>)>> {
        if self.taken == 0 {
            // The world is not the pipeline: it must not take the real-time thread's core.
            lower_current_thread(BACKGROUND_NICE);
        }
        if self.taken >= COMMAND_LAG {
            // Lock-step: the world waits for the pipeline's answer to an earlier frame.
            match self.commands.recv() {
                Ok(Some(command)) => self.world.send(&command)?,
                Ok(None) => {}
                Err(_) => return Ok(None),
            }
        }
        self.world.capture(frame)?;
        self.taken += 1;
        let mut inputs = self.world.poll()?;
        if !self.pilot_buttons {
            inputs.buttons = Buttons::default();
        }
        inputs.buttons.play |= self.taken <= self.press_play;
        Ok(Some((inputs, Some(self.world.truth()))))
    }

    fn size(&self) -> (u32, u32) {
        (self.world.width(), self.world.height())
    }
}

/// The simulated drive: commands go to the world, which applies them in lock-step.
pub struct SimDrive {
    commands: Sender<Option<DriveCommand>>,
}

impl DriveLink for SimDrive {
    fn deliver(&mut self, _seq: u64, command: Option<DriveCommand>) -> Result<()> {
        // The world has stopped taking frames when the run ends: nothing left to move.
        let _ = self.commands.send(command);
        Ok(())
    }
}
