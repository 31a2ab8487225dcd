//! `groundtrack run --config FILE.toml`: the app on the vehicle. The camera (or the
//! simulated world, or a directory of frames) and the microcontroller (a serial port, or a
//! `groundtrack mcu-sim` that `run` starts) from the config; then the vehicle's session:
//! standing, the RC passed through, until a button — REC teaches a new path into the
//! paths directory (until STOP), PLAY repeats the selected path from the end where the
//! vehicle stands — and again, until `--jobs` are done or the link or camera fails (the
//! vehicle is then stopped). A line a second says what it is doing.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use groundtrack_control::Mode;
use groundtrack_registry::{ExperienceMode, PathParams, TaughtPath, path_file};
use groundtrack_vehicle::{
    Buttons, Camera, CameraError, Capture, Drive, Frame, InputError, InputState, Inputs, Truth,
};

use crate::cli::RunArgs;
use crate::clock::{Clock, Pace};
use crate::files::config::{RunConfig, TEMPLATE};
use crate::files::input_file::Budget;
use crate::files::mcap_log::{self, FLAT_FIELD, JobMsg, LogSink, Logger, RunInfo, TAUGHT_PATH};
use crate::files::output_file::{self, Overwrite};
use crate::files::path_store::{self, PathStore};
use crate::harness::sim_run::Totals;
use crate::priority::{self, Priority};
use crate::record::FrameRecord;
use crate::relative_search::RelativeSearch;
use crate::report::{ReportBuilder, RunFacts};
use crate::rig::mcu::{Mcu, McuDrive};
use crate::rig::source::{RunSource, flat_field};
use crate::runtime::pipeline::{self, End, Job, LiveCounts, Monitor, Results, Setup};
use crate::runtime::watch::{Controls, Watch};
use crate::ui::scene::Scene;
use crate::ui::window;
use crate::{console, files::input_file};

/// Says what the session does: on standard output for the person at the terminal, and
/// as an info event (on `/log` when logging; on standard error with `-v`).
macro_rules! say {
    ($($arg:tt)*) => {{
        let line = format!($($arg)*);
        // A terminal gone away drops the line; the vehicle goes on.
        outln!("run: {line}");
        tracing::info!("{line}");
    }};
}

/// Teaching may go on this long, seconds, before it counts as stuck.
const LONGEST_TEACH_S: f64 = 3600.0;

/// The slowest a repeat may average before it counts as stuck, m/s.
const SLOWEST_MPS: f64 = 0.026;

/// Threads of the absolute search's pool.
const SEARCH_THREADS: usize = 2;

/// Runs `groundtrack run`.
pub fn run(args: &RunArgs) -> Result<()> {
    if args.print_config {
        outln!("{}", TEMPLATE.trim_end());
        return console::check_stdout();
    }
    let file = args
        .config
        .as_deref()
        .context("run: --config FILE.toml is needed (or --print-config)")?;
    let config = RunConfig::load(file)?;
    let overwrite = Overwrite::from_flag(args.overwrite);
    let outputs = output_file::given(&[
        ("--report", &args.report),
        ("--log", &args.log),
        ("--ui-screenshot", &args.window.ui_screenshot),
    ]);
    // Its inputs: the config, the flat field, and the paths kept (any may be repeated).
    let kept = PathStore::open(&config.paths_dir)?.list()?;
    let mut inputs = vec![file];
    inputs.extend(config.camera.flat_field.as_deref());
    inputs.extend(kept.iter().map(|e| e.file.as_path()));
    output_file::check(&outputs, &inputs, overwrite)?;
    // The vehicle is not stopped by its terminal going away (an SSH session dropped):
    // the session goes on, its lines dropped, until its jobs end or the RC stops it.
    priority::ignore_hangup();
    let mut owned = args.clone();
    owned.window.overwrite = overwrite;
    window::with_window(&owned.window.clone(), Scene::Vehicle, move |watch| {
        serve(&owned, config, watch)
    })
}

/// The session of `run` with its config loaded, watched by a window if `watch` is given.
fn serve(args: &RunArgs, config: RunConfig, watch: Option<Watch>) -> Result<()> {
    let store = PathStore::open(&config.paths_dir)?;
    let priority = realtime_priority(config.priority);
    let mcu = Mcu::connect(&config.serial, priority)?;
    let source = RunSource::open(&config.camera, mcu.link.inputs())?;
    let flat_field = flat_field(&config.camera, &source)?;
    say!(
        "camera {}, {}x{} at {} Hz; microcontroller on {}; paths in {}",
        source.describe(),
        config.camera.width,
        config.camera.height,
        config.camera.frame_rate_hz,
        mcu.describe(),
        store.dir().display()
    );
    let selected = store.selected(config.select.as_deref())?;
    let logger = match &args.log {
        Some(log) => Some(start_log(
            log,
            args,
            &config,
            &flat_field,
            selected.as_ref(),
        )?),
        None => None,
    };
    let session = Session {
        config: &config,
        store: &store,
        flat_field,
        priority,
        live: Arc::default(),
        log: logger.as_ref().map(|(sink, _)| sink.clone()),
        watch,
    };
    let outcome = session.run(source, McuDrive(mcu.link.drive()), selected, args.jobs);
    // Whatever happened, the vehicle stands.
    let _ = mcu.link.drive().stop();
    drop(session);
    // The log is finished whatever became of the session; the session's error first, and a
    // log that could not be written to its end (the disk full) after the report.
    let mut log_failed = None;
    if let (Some((sink, logger)), Some(file)) = (logger, &args.log) {
        drop(sink);
        match logger.finish() {
            Ok(stats) if outcome.is_ok() => say!(
                "log: {} ({} messages, {} images dropped)",
                file.display(),
                stats.messages,
                stats.images_dropped
            ),
            Ok(_) => {}
            Err(e) => log_failed = Some(e),
        }
    }
    let ended = outcome?;
    if let Some(report_file) = &args.report {
        let (scenario, texture, seed, gate_collisions) = match &ended.source {
            RunSource::Sim(sim) => (
                sim.world().scenario().name.clone(),
                "procedural",
                sim.world().config().seed,
                sim.world().pole_contacts(),
            ),
            _ => ("vehicle".into(), "the floor under the camera", 0, 0),
        };
        let report = ended.monitor.report(RunFacts {
            quadrant_rule: config.quadrant_rule.name(),
            heading: config.heading.name(),
            experiences: config.experiences.name(),
            cap_dn: config.search().cap_dn,
            scenario,
            texture: texture.into(),
            seed,
            legs: config.legs.get(),
            // Taught here, the report counts the images itself.
            images: if ended.taught_here {
                0
            } else {
                ended.repeated_images
            },
            gate_collisions,
            ..ended.totals.facts()
        });
        let json = serde_json::to_string_pretty(&report)? + "\n";
        let overwrite = Overwrite::from_flag(args.overwrite);
        output_file::write(report_file, "--report", overwrite, json.as_bytes())?;
    }
    log_failed.map_or(Ok(()), Err)
}

/// Starts the session's log in `file`: the run's description, the flat field and the path
/// PLAY repeats at the start (`selected`, if there is one), every frame's image.
fn start_log(
    file: &Path,
    args: &RunArgs,
    config: &RunConfig,
    flat_field: &Frame,
    selected: Option<&path_store::Entry>,
) -> Result<(LogSink, Logger)> {
    let cam = &config.camera;
    let search = config.search();
    let info = RunInfo {
        width: cam.width,
        height: cam.height,
        mm_per_px: cam.mm_per_px,
        frame_period_s: 1.0 / cam.frame_rate_hz,
        legs: config.legs.get(),
        search_threads: SEARCH_THREADS,
        relative: RelativeSearch::Ours,
        quadrant_rule: search.quadrant_rule,
        heading: search.heading,
        experiences: search.experiences,
        cap_dn: search.cap_dn,
        taught_here: selected.is_none(),
        source: format!("run {}", config.file.display()),
        pace: Pace::Live,
        control: config.control.clone(),
    };
    let mut attachments = vec![(FLAT_FIELD.to_string(), flat_field.data.clone())];
    if let Some(entry) = selected {
        let bytes = input_file::read(&entry.file, path_file::MAX_BYTES, "path")?;
        attachments.push((TAUGHT_PATH.to_string(), bytes));
    }
    let overwrite = Overwrite::from_flag(args.overwrite);
    mcap_log::start(file, overwrite, &info, attachments, 1, &Clock::live())
}

/// The real-time thread's scheduling: `SCHED_FIFO` and the memory locked where the
/// process may, said once either way.
fn realtime_priority(asked: Option<u8>) -> Priority {
    let Some(p) = asked else {
        return Priority::Normal;
    };
    match priority::may_use_fifo(p) {
        Ok(()) => {
            match priority::lock_memory() {
                Ok(()) => say!("real-time thread at SCHED_FIFO priority {p}, memory locked"),
                Err(e) => tracing::warn!(
                    "real-time thread at SCHED_FIFO priority {p}, but the memory is not \
                     locked: {e}"
                ),
            }
            Priority::Fifo(p)
        }
        Err(e) => {
            tracing::warn!(
                "the real-time thread runs at normal priority: SCHED_FIFO was refused \
                 ({e}); run as root, or give the binary the capability once: sudo setcap \
                 cap_sys_nice,cap_ipc_lock=ep {}",
                std::env::current_exe()
                    .map_or_else(|_| "groundtrack".into(), |p| p.display().to_string())
            );
            Priority::Normal
        }
    }
}

/// The button that starts a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Press {
    Rec,
    Play,
}

/// What the session keeps between jobs.
struct Session<'a> {
    config: &'a RunConfig,
    store: &'a PathStore,
    flat_field: Frame,
    priority: Priority,
    /// The drive thread's counts, for the status line.
    live: Arc<LiveCounts>,
    /// The session's log, if it is logged.
    log: Option<LogSink>,
    /// The debug window's watch, if there is a window.
    watch: Option<Watch>,
}

/// The report and the status line, fed every frame of every job.
type RunMonitor = (ReportBuilder, StatusLine);

/// What a session hands back.
struct Ended {
    source: RunSource,
    monitor: ReportBuilder,
    totals: Totals,
    taught_here: bool,
    /// Images of the path last repeated.
    repeated_images: usize,
}

impl Session<'_> {
    /// Jobs until `jobs` are done (`None`: until the source ends or fails).
    fn run(
        &self,
        mut source: RunSource,
        mut drive: McuDrive,
        mut selected: Option<path_store::Entry>,
        jobs: Option<u32>,
    ) -> Result<Ended> {
        let cam = &self.config.camera;
        let params = PathParams::new(cam.width, cam.height, cam.mm_per_px);
        // Paths taught in this session, by name: the run that taught them.
        let mut taught_runs: HashMap<String, u32> = HashMap::new();
        let mut at = End::Start;
        match &selected {
            Some(entry) => say!(
                "PLAY repeats {} ({} round trips); REC teaches a new path",
                entry.name,
                f64::from(self.config.legs.get()) / 2.0
            ),
            None => say!("no path kept yet; REC teaches one"),
        }
        let status = StatusLine::new(self.live.clone());
        let mut monitor: RunMonitor = (ReportBuilder::new(cam.mm_per_px), status);
        let mut totals = Totals::default();
        let mut taught_here = false;
        let mut repeated_images = 0;
        let mut done = 0;
        let mut frame = Frame::new(cam.width, cam.height);
        while jobs.is_none_or(|n| done < n) {
            let controls = self.watch.as_ref().map(|w| &*w.controls);
            let Some(press) = wait_for_press(&mut source, &mut drive, &mut frame, controls)? else {
                say!("the camera has no more frames, or the window closed");
                break;
            };
            let run = done;
            let (job, name) = match press {
                Press::Rec => {
                    let teach_as = self.config.teach_as.as_deref();
                    let (name, writer) =
                        match self.store.create(&params, teach_as, self.config.overwrite) {
                            Ok(created) => created,
                            Err(why) => {
                                say!("REC refused: {why:#}");
                                continue;
                            }
                        };
                    say!("REC: teaching {name}");
                    let job = Job::Teach {
                        params: params.clone(),
                        save: Some(writer),
                    };
                    (job, name)
                }
                Press::Play => {
                    let Some(entry) = &selected else {
                        say!("PLAY: no path to repeat yet; REC teaches one");
                        continue;
                    };
                    let kept = path_store::load_for(&entry.file, &params, &mut Budget::default())?;
                    repeated_images = kept.path.len();
                    let learn = match self.config.experiences {
                        ExperienceMode::Learn => Some(kept.learner()?),
                        ExperienceMode::Off => None,
                    };
                    say!("PLAY: repeating {} from its {}", entry.name, at.name());
                    // The window's repeat count, if it has chosen one.
                    let legs = controls
                        .and_then(Controls::legs)
                        .unwrap_or(self.config.legs);
                    let job = Job::Repeat {
                        path: kept.path,
                        legs,
                        from: at,
                        learn,
                    };
                    (job, entry.name.clone())
                }
            };
            if let Some(log) = &self.log {
                log.job(job_msg(run, &job, &name, taught_runs.get(&name).copied()))?;
            }
            let repeated_legs = match &job {
                Job::Repeat { legs, .. } => legs.get(),
                Job::Teach { .. } => 0,
            };
            let setup = self.setup(job, run);
            let pressed = Pressed {
                source,
                press: Some(press),
                controls: self.watch.as_ref().map(|w| w.controls.clone()),
            };
            let finished =
                pipeline::run(setup, pressed, drive, monitor).with_context(|| name.clone())?;
            totals.add(&finished);
            (source, drive, monitor) = (finished.source.source, finished.drive, finished.monitor);
            monitor.0.end_job();
            done += 1;
            #[cfg(target_os = "linux")]
            if let RunSource::V4l2(camera, _) = &source {
                say!(
                    "camera: {} frames dropped by the driver so far",
                    camera.dropped()
                );
            }
            match press {
                Press::Rec => {
                    say_taught(&name, &finished.path, self.store);
                    // A teaching cut short (no STOP) is kept as its partial file, for
                    // inspection, not as a path to repeat: PLAY repeats what it did.
                    if finished.path.has_goal() {
                        taught_here = true;
                        taught_runs.insert(name.clone(), run);
                        selected = self.store.selected(Some(&name))?;
                        at = End::Goal;
                    }
                }
                Press::Play => {
                    if let Some(reason) = finished.stopped {
                        say!("{name}: stopped: {reason}; put the vehicle at the start");
                        at = End::Start;
                    } else {
                        say!("{name}: {} legs driven", repeated_legs);
                        if repeated_legs % 2 == 1 {
                            at = at.other();
                        }
                    }
                }
            }
        }
        Ok(Ended {
            source,
            monitor: monitor.0,
            totals,
            taught_here,
            repeated_images,
        })
    }

    fn setup(&self, job: Job, run: u32) -> Setup {
        let cam = &self.config.camera;
        let frames_per_s = cam.frame_rate_hz;
        let frame_limit = match &job {
            Job::Teach { .. } => LONGEST_TEACH_S * frames_per_s,
            Job::Repeat { path, legs, .. } => {
                let m = path.length_px() * cam.mm_per_px / 1000.0;
                f64::from(legs.get()) * (m / SLOWEST_MPS * frames_per_s + 1000.0)
            }
        } as u64;
        Setup {
            job,
            clock: Clock::live(),
            flat_field: self.flat_field.clone(),
            relative: RelativeSearch::Ours,
            search: self.config.search(),
            search_threads: SEARCH_THREADS,
            frame_period: cam.frame_period(),
            frame_limit,
            log: self.log.as_ref().map(|l| l.for_run(run)),
            control: self.config.control.clone(),
            priority: self.priority,
            live: self.live.clone(),
            results: Results::no_sooner_than(self.config.search_late, cam.frame_period()),
            watch: self.watch.clone(),
        }
    }
}

/// How a job of the session is logged, for replay.
fn job_msg(run: u32, job: &Job, name: &str, taught_in_run: Option<u32>) -> JobMsg {
    let (kind, legs, from) = match job {
        Job::Teach { .. } => ("teach", 0, End::Start),
        Job::Repeat { legs, from, .. } => ("repeat", legs.get(), *from),
    };
    JobMsg {
        run,
        kind: kind.into(),
        legs,
        from: from.name().into(),
        path: name.into(),
        taught_in_run,
    }
}

fn say_taught(name: &str, path: &TaughtPath, store: &PathStore) {
    let m = path.length_px() * path.params().mm_per_px / 1000.0;
    match path.has_goal() {
        true => say!("STOP: {name} taught: {} images, {m:.2} m", path.len()),
        false => say!(
            "{name}: teaching ended before STOP: {} images, {m:.2} m kept in {}, no goal \
             (not a path to repeat)",
            path.len(),
            output_file::partial_of(&store.file(name)).display()
        ),
    }
}

/// Frames, the RC passed through, until REC or PLAY is pressed on the vehicle or in the
/// window (`None`: no more frames, or the window closed). The window's emergency stop
/// holds the vehicle stopped.
fn wait_for_press(
    source: &mut RunSource,
    drive: &mut McuDrive,
    frame: &mut Frame,
    controls: Option<&Controls>,
) -> Result<Option<Press>> {
    let mut before = Buttons::default();
    loop {
        if controls.is_some_and(Controls::closed) {
            return Ok(None);
        }
        if source.capture(frame)? == Capture::Ended {
            return Ok(None);
        }
        let inputs = source.poll()?;
        let mut now = inputs.buttons;
        let command = match controls {
            Some(c) => {
                let held = c.buttons();
                now.rec |= held.rec;
                now.play |= held.play;
                c.guard(None)
            }
            None => None,
        };
        match command {
            Some(command) => drive.send(&command)?,
            None => drive.pass_through()?,
        }
        let pressed = |now: bool, before: bool| now && !before;
        if pressed(now.rec, before.rec) {
            return Ok(Some(Press::Rec));
        }
        if pressed(now.play, before.play) {
            return Ok(Some(Press::Play));
        }
        before = now;
    }
}

/// The source of a job that a button started: the button shows pressed on its first
/// frame, so the job's mode machine takes it.
struct Pressed {
    source: RunSource,
    /// The button, until its first frame has shown it.
    press: Option<Press>,
    /// The window's, if there is one: its closing ends the job.
    controls: Option<Arc<Controls>>,
}

impl Camera for Pressed {
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
        if self.controls.as_ref().is_some_and(|c| c.closed()) {
            return Ok(Capture::Ended);
        }
        self.source.capture(frame)
    }

    fn width(&self) -> u32 {
        self.source.width()
    }

    fn height(&self) -> u32 {
        self.source.height()
    }

    fn truth(&self) -> Option<Truth> {
        self.source.truth()
    }

    fn simulated(&self) -> bool {
        self.source.simulated()
    }
}

impl Inputs for Pressed {
    fn poll(&mut self) -> Result<InputState, InputError> {
        let mut inputs = self.source.poll()?;
        match self.press.take() {
            Some(Press::Rec) => inputs.buttons.rec = true,
            Some(Press::Play) => inputs.buttons.play = true,
            None => {}
        }
        Ok(inputs)
    }
}

/// A line a second on standard output: mode, leg, tracking quality, absolute searches
/// accepted of those answered, frames on which the floor was lost in that second; and the
/// frames whose command was late, since the start.
struct StatusLine {
    live: Arc<LiveCounts>,
    next: Instant,
    frames: u64,
    quality: f64,
    accepted: u64,
    answered: u64,
    lost: u64,
}

impl StatusLine {
    fn new(live: Arc<LiveCounts>) -> StatusLine {
        StatusLine {
            live,
            next: Instant::now() + Duration::from_secs(1),
            frames: 0,
            quality: 0.0,
            accepted: 0,
            answered: 0,
            lost: 0,
        }
    }
}

impl Monitor for StatusLine {
    fn record(&mut self, record: &FrameRecord) {
        self.frames += 1;
        self.quality += f64::from(record.quality);
        self.lost += u64::from(record.lost);
        if let Some(search) = &record.search {
            self.answered += 1;
            self.accepted += u64::from(search.applied);
        }
        if Instant::now() < self.next {
            return;
        }
        let mode = match record.mode {
            Mode::Idle => "idle".to_owned(),
            Mode::Recording => "recording".to_owned(),
            Mode::Repeating { leg, direction } => format!("leg {} {direction:?}", leg + 1),
            Mode::Stopped(reason) => format!("stopped: {reason}"),
        };
        outln!(
            "run: {mode:<16} frame {:7}  quality {:.2}  searches accepted {}/{}  lost {}  late {}",
            record.seq,
            self.quality / self.frames.max(1) as f64,
            self.accepted,
            self.answered,
            self.lost,
            self.live.late()
        );
        *self = StatusLine::new(self.live.clone());
    }
}
