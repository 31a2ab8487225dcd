//! Teach and repeat in simulation, on the threaded pipeline: the virtual pilot teaches the
//! route (REC … STOP) while the pipeline records it; the next day — the floor as found
//! then, the vehicle put back at the start — the simulated operator presses PLAY and the
//! pipeline repeats the legs. On the lock-step clock the simulated world keeps step with
//! the pipeline: the command answering frame k moves the vehicle from frame k + 2 on (one
//! frame in flight, as on the vehicle), so the camera renders one frame while the
//! real-time thread works on the one before, and a run is the same from its seed every
//! time. On the live clock the world is paced in real time instead, a frame every frame
//! period, and moved by whatever commands have arrived when it renders the next: the
//! pipeline then runs as it will on the vehicle.

use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded};
use groundtrack_control::{ControlParams, FollowParams, Law, SpeedProfile, ThrottleMap};
use groundtrack_registry::{ExperienceMode, PathParams, SearchConfig, TaughtPath, path_file};
use groundtrack_sim::{Phase, Scenario, SimConfig, SimWorld, VehicleModel};
use groundtrack_vehicle::{
    Buttons, Camera, CameraError, Capture, Drive, DriveCommand, DriveError, Frame, InputError,
    InputState, Inputs, RcChannels, Truth,
};

use crate::clock::{Clock, Pace};
use crate::files::mcap_log::{self, FLAT_FIELD, LogSink, LogStats, RunInfo, TAUGHT_PATH};
use crate::files::output_file::Overwrite;
use crate::files::path_store::{ExperienceOutput, PathOutput};
use crate::harness::faults::{FaultState, Faults};
use crate::harness::open_loop;
use crate::priority::Priority;
use crate::relative_search::RelativeSearch;
use crate::report::trace::Trace;
use crate::report::vehicle::VehicleFacts;
use crate::report::{Report, ReportBuilder, RunFacts, Taught};
use crate::runtime::pipeline::{self, End, Job, Results, Setup};
use crate::runtime::watch::{Controls, Watch};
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
    pub legs: NonZeroU32,
    /// A path taught before (skip teaching), or `None` to teach one.
    pub path: Option<TaughtPath>,
    /// What the run that taught `path` knew of its truth ([`SimOutcome::taught`]), for
    /// the deviation from it.
    pub taught: Option<Taught>,
    /// Keep the taught path in this file (and, learning, the experiences kept).
    pub save_path: Option<PathBuf>,
    /// Where to append the experiences kept while repeating `path`, if anywhere (its
    /// file).
    pub learn: Option<ExperienceOutput>,
    /// Whether the taught path and the log may replace files that are there.
    pub overwrite: Overwrite,
    /// The relative search's method.
    pub relative: RelativeSearch,
    /// The absolute search's parameters.
    pub search: SearchConfig,
    /// Threads of the absolute search's pool.
    pub search_threads: usize,
    /// How the floor is described in the report.
    pub texture: String,
    /// Where to log the run, if anywhere (teaching is run 0, the repeat run 1).
    pub log: Option<LogSink>,
    /// Lock-step (as fast as it goes, reproducible) or live (paced in real time).
    pub clock: Clock,
    /// Who watches (the debug window), if anyone.
    pub watch: Option<Watch>,
    /// Who teaches: the virtual pilot, or a person at the window's keyboard.
    pub teacher: Teacher,
    /// How the real-time thread is scheduled (live, `SCHED_FIFO` as on the vehicle).
    pub priority: Priority,
    /// The camera's faults, injected (none by default).
    pub faults: Faults,
    /// On which frame a search's result is taken (late, to inject that fault).
    pub results: Results,
    /// Whether the run's course is kept for figures (`eval`).
    pub course: Course,
    /// The vehicle's throttle map.
    pub throttle: Throttle,
    /// The steering law (the frame period and the camera's mount are the world's).
    pub law: Law,
    /// The repeat's cruise speed, m/s (the pilot teaches at its own).
    pub cruise_mps: f64,
}

/// Where a run's throttle map comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Throttle {
    /// The simulated vehicle's own, as `calibrate speed` finds it, from its ESC's model
    /// (`open_loop::known_speeds`).
    Known,
    /// Measured on the simulated vehicle before teaching by a speed drive, as
    /// `calibrate speed` measures a real one's (2–3 s more).
    Measured,
    /// Given.
    Map(ThrottleMap),
}

impl Throttle {
    /// The ideal vehicle's map is 100 units a m/s; an imperfect one's is its own.
    pub fn of(config: &SimConfig) -> Throttle {
        match config.vehicle.model {
            VehicleModel::Ideal => Throttle::Map(ThrottleMap::default()),
            VehicleModel::Imperfect { .. } => Throttle::Known,
        }
    }
}

/// Whether a run keeps its course ([`Trace`]) beside the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Course {
    /// The report alone.
    #[default]
    Forgotten,
    /// Every frame's estimate and truth and every search, for figures.
    Kept,
}

/// Who drives the route to teach it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Teacher {
    /// The virtual pilot, REC … STOP; the next day the operator presses PLAY at the start.
    #[default]
    Pilot,
    /// A person at the window (REC, STOP and the keyboard's driving); the repeat then
    /// waits for PLAY where the vehicle stands, at the goal.
    ByHand,
}

impl SimRun {
    /// One leg of `scenario` taught and repeated in lock-step: the default search on two
    /// threads, nothing saved or logged, the floor described as procedural, the vehicle's
    /// own throttle map ([`Throttle::of`]).
    pub fn new(scenario: Scenario, config: SimConfig) -> SimRun {
        let throttle = Throttle::of(&config);
        SimRun {
            throttle,
            law: ControlParams::default().law,
            cruise_mps: SpeedProfile::default().cruise_mps,
            scenario,
            config,
            legs: NonZeroU32::MIN,
            path: None,
            taught: None,
            save_path: None,
            learn: None,
            overwrite: Overwrite::Refuse,
            relative: RelativeSearch::Ours,
            search: SearchConfig::default(),
            search_threads: 2,
            texture: "procedural".into(),
            log: None,
            clock: Clock::lock_step(),
            watch: None,
            teacher: Teacher::Pilot,
            priority: Priority::Normal,
            faults: Faults::default(),
            results: Results::default(),
            course: Course::Forgotten,
        }
    }
}

/// What a run gives.
pub struct SimOutcome {
    /// The report.
    pub report: Report,
    /// The path taught (or repeated).
    pub path: TaughtPath,
    /// The run's course, when [`SimRun::course`] kept it.
    pub trace: Option<Trace>,
    /// What the simulator knew of the path taught (from the run that taught it).
    pub taught: Option<Taught>,
}

/// The control's parameters for `run`.
fn control_of(run: &SimRun) -> Result<ControlParams> {
    let mut control = control_params(&run.scenario, &run.config, &run.throttle, &run.law)?;
    control.speed.cruise_mps = run.cruise_mps;
    Ok(control)
}

/// The control's parameters for driving `config`'s world: `law`, with the camera's frame
/// period and its mount as a person measures it, and the throttle map (measured now, on
/// the scenario's floor, if it is to be).
pub fn control_params(
    scenario: &Scenario,
    config: &SimConfig,
    throttle: &Throttle,
    law: &Law,
) -> Result<ControlParams> {
    let actuators = &config.vehicle.actuators;
    let (throttle, lag_s) = match throttle {
        Throttle::Map(map) => (map.clone(), actuators.roll_on_s()),
        Throttle::Known => (
            open_loop::known_speeds(&actuators.esc)?,
            actuators.roll_on_s(),
        ),
        Throttle::Measured => {
            let found = open_loop::measure_speeds(scenario.floor.clone(), config.clone())
                .context("measuring the simulated vehicle's throttle map")?;
            (found.map, found.time_constant_s)
        }
    };
    let law = match law {
        Law::Paper => Law::Paper,
        Law::Curve(f) => Law::Curve(FollowParams {
            camera_ahead_m: config.vehicle.camera_offset_m().x,
            ..f.clone()
        }),
    };
    let defaults = ControlParams::default();
    Ok(ControlParams {
        throttle,
        law,
        frame_period_s: config.camera.frame_period_s(),
        speed: SpeedProfile {
            lag_s,
            ..defaults.speed
        },
        ..defaults
    })
}

/// Teaches (unless a path is given) and repeats.
pub fn simulate(run: SimRun) -> Result<SimOutcome> {
    let control = control_of(&run)?;
    let SimRun {
        scenario,
        config,
        legs,
        path,
        taught,
        save_path,
        learn,
        overwrite,
        relative,
        search,
        search_threads,
        texture,
        log,
        clock,
        watch,
        teacher,
        priority,
        faults,
        results,
        course,
        throttle: _,
        law: _,
        cruise_mps: _,
    } = run;
    let controls = watch.as_ref().map(|w| w.controls.clone());
    let vehicle = VehicleFacts::of(&config.vehicle, &control.throttle);
    let camera = config.camera.clone();
    let (name, seed) = (scenario.name.clone(), config.seed);
    let floor_change = scenario.change.clone();
    let frames_per_leg =
        (scenario.route.length_m() / SLOWEST_MPS * camera.frame_rate_hz) as u64 + 1000;
    let period = Duration::from_secs_f64(camera.frame_period_s());
    let setup = |job: Job, run: u32| {
        let legs = match &job {
            Job::Teach { .. } => 1,
            Job::Repeat { legs, .. } => u64::from(legs.get()),
        };
        Setup {
            job,
            clock: clock.clone(),
            flat_field: camera.flat_field(200.0),
            relative,
            search: search.clone(),
            search_threads,
            frame_period: period,
            frame_limit: frames_per_leg * legs,
            log: log.as_ref().map(|l| l.for_run(run)),
            control: control.clone(),
            priority,
            live: Default::default(),
            results: results.clone(),
            watch: watch.clone(),
        }
    };
    let mut world = SimWorld::new(scenario, config);
    let mut monitor = match course {
        Course::Forgotten => ReportBuilder::new(camera.mm_per_px),
        Course::Kept => ReportBuilder::new(camera.mm_per_px).with_trace(),
    };
    if let (Some(taught), Some(_)) = (taught, &path) {
        monitor = monitor.repeating(taught);
    }
    let mut totals = Totals::default();

    let (path, taught_here) = match path {
        Some(path) => (path, false),
        None => {
            let params = PathParams::new(camera.width, camera.height, camera.mm_per_px);
            let save = match &save_path {
                Some(file) => Some(PathOutput::create(file, &params, overwrite)?),
                None => None,
            };
            let injected = FaultState::new(faults.in_teaching());
            let (mut source, drive) = link(world, injected, clock.pace(), period);
            source.controls = controls.clone();
            source.pilot_buttons = teacher == Teacher::Pilot;
            let done = pipeline::run(
                setup(Job::Teach { params, save }, 0),
                source,
                drive,
                monitor,
            )
            .context("teaching")?;
            totals.add(&done);
            (world, monitor) = (done.source.world, done.monitor);
            monitor.end_job();
            (done.path, true)
        }
    };
    let images = path.len();
    let experiences_before = path.experiences().total();

    let from = match teacher {
        Teacher::Pilot => {
            // The next day: the floor as found now, the vehicle back at the start.
            world.set_phase(Phase::Repeat);
            world.place_vehicle(world.scenario().route.start());
            End::Start
        }
        // Where the person stopped teaching, PLAY when they press it.
        Teacher::ByHand => End::Goal,
    };
    let (mut source, drive) = link(world, FaultState::new(faults), clock.pace(), period);
    source.controls = controls;
    // The pilot has gone home; the operator presses PLAY.
    source.pilot_buttons = false;
    if teacher == Teacher::Pilot {
        source.press_play = PLAY_HOLD_FRAMES;
    }
    // Learning, the experiences go to the file the path came from or was taught into.
    let learn = match (learn, &save_path, search.experiences) {
        (_, _, ExperienceMode::Off) => None,
        (Some(out), _, ExperienceMode::Learn) => Some(out),
        (None, Some(file), ExperienceMode::Learn) if taught_here => {
            let meta = std::fs::metadata(file).ok();
            let len = meta.as_ref().map_or(0, |m| m.len());
            let taught_at = meta.and_then(|m| m.modified().ok());
            Some(ExperienceOutput::open(file, len, taught_at)?)
        }
        (None, _, ExperienceMode::Learn) => None,
    };
    let repeat = Job::Repeat {
        path,
        legs,
        from,
        learn,
    };
    let done = pipeline::run(setup(repeat, 1), source, drive, monitor).context("repeating")?;
    // As driven: a window may have chosen the count at PLAY.
    let legs = done.legs;
    totals.add(&done);
    let stopped = done.stopped.map(|r| r.to_string());
    let world = done.source.world;
    let mut monitor = done.monitor;
    let report = monitor.report(RunFacts {
        scenario: name,
        texture,
        seed,
        vehicle: Some(vehicle),
        floor_change,
        legs: legs.get(),
        images: if taught_here { 0 } else { images },
        gate_collisions: world.pole_contacts(),
        log_images_dropped: log.as_ref().map(LogSink::images_dropped),
        quadrant_rule: search.quadrant_rule.name(),
        heading: search.heading.name(),
        experiences: search.experiences.name(),
        cap_dn: search.cap_dn,
        experiences_before,
        stopped,
        ..totals.facts()
    });
    Ok(SimOutcome {
        report,
        path: done.path,
        trace: monitor.take_trace(),
        taught: monitor.taught(),
    })
}

/// [`simulate`] with its log in `file` (every `every`th image; 0: none; an existing file
/// replaced only with [`Overwrite::Replace`], once the log is whole), with the run's
/// description and the attachments a replay needs: the flat field and, when a saved path
/// is repeated, its file `path_file`. The log is finished whatever became of the run, so
/// what it holds is kept; the run's error comes first. A log that could not be written to
/// the end (the disk full) does not end the run: its error is returned beside the outcome.
pub fn simulate_logged(
    mut run: SimRun,
    file: &Path,
    overwrite: Overwrite,
    every: u32,
    path_file: Option<&Path>,
) -> Result<(SimOutcome, Result<LogStats>)> {
    // Measured once, before the log is begun: the log holds the map the run drives by.
    let control = control_of(&run)?;
    run.throttle = Throttle::Map(control.throttle.clone());
    let cam = &run.config.camera;
    let info = RunInfo {
        width: cam.width,
        height: cam.height,
        mm_per_px: cam.mm_per_px,
        frame_period_s: cam.frame_period_s(),
        legs: run.legs.get(),
        search_threads: run.search_threads,
        relative: run.relative,
        quadrant_rule: run.search.quadrant_rule,
        heading: run.search.heading,
        experiences: run.search.experiences,
        cap_dn: run.search.cap_dn,
        taught_here: run.path.is_none(),
        source: format!(
            "sim {} seed {} texture {}",
            run.scenario.name, run.config.seed, run.texture
        ),
        pace: run.clock.pace(),
        control,
    };
    let mut attachments = vec![(FLAT_FIELD.to_string(), cam.flat_field(200.0).data)];
    if let (Some(saved), false) = (path_file, info.taught_here) {
        let bytes = crate::files::input_file::read(saved, path_file::MAX_BYTES, "path")?;
        attachments.push((TAUGHT_PATH.to_string(), bytes));
    }
    let (sink, logger) = mcap_log::start(file, overwrite, &info, attachments, every, &run.clock)?;
    run.log = Some(sink);
    let outcome = simulate(run);
    let stats = logger.finish();
    Ok((outcome?, stats))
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
    pub dropped_in_stalls: u64,
    pub missing: u64,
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
        self.dropped_in_stalls += done.dropped_in_stalls;
        self.missing += done.camera.missing;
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
            frames_dropped_in_stalls: self.dropped_in_stalls,
            frames_missing: self.missing,
            records_dropped: self.records_dropped,
            ..RunFacts::default()
        }
    }
}

/// The simulated world as the pipeline's camera, and its drive, kept in step (lock-step)
/// or paced a frame every `period` (live).
fn link(
    world: SimWorld,
    faults: FaultState,
    pace: Pace,
    period: Duration,
) -> (SimSource, SimDrive) {
    // Live, the drive must never wait for the world: room for two seconds of commands.
    let (queue, pacing) = match pace {
        Pace::LockStep => (COMMAND_LAG as usize + 2, Pacing::LockStep),
        Pace::Live => (128, Pacing::RealTime(Beat::new(period))),
    };
    let (tx, rx) = bounded(queue);
    let source = SimSource {
        world,
        faults,
        commands: rx,
        pacing,
        taken: 0,
        pilot_buttons: true,
        press_play: 0,
        controls: None,
        person_drives: true,
        hand: None,
    };
    (source, SimDrive { commands: tx })
}

/// When the simulated camera takes its next frame.
enum Pacing {
    /// Once the pipeline has answered the frame `COMMAND_LAG` before.
    LockStep,
    /// Every frame period of real time, moved by the commands arrived by then.
    RealTime(Beat),
}

/// A frame every `period` of real time.
pub(crate) struct Beat {
    period: Duration,
    /// When the next frame is due.
    next: Option<Instant>,
}

impl Beat {
    /// The first frame at once, the next `period` later.
    pub fn new(period: Duration) -> Beat {
        Beat { period, next: None }
    }

    /// Waits until the next frame is due; says how many frame periods went by wholly
    /// before it, unseen (the machine stalled the camera's thread). A world driven by
    /// something that keeps the wall clock's time (the board's scripted RC) lives through
    /// them, as a vehicle does while its camera drops frames. At most
    /// [`Beat::MOST_MISSED`] are said; the beat then starts anew.
    pub fn wait(&mut self) -> u32 {
        let now = Instant::now();
        let due = self.next.unwrap_or(now);
        if due > now {
            thread::sleep(due - now);
        }
        let late = Instant::now().saturating_duration_since(due);
        let missed =
            (late.as_nanos() / self.period.as_nanos().max(1)).min(Beat::MOST_MISSED.into());
        self.next = Some(if missed == u128::from(Beat::MOST_MISSED) {
            Instant::now() + self.period
        } else {
            due + self.period * (missed as u32 + 1)
        });
        missed as u32
    }

    /// Frame periods a stall may skip at once (ten seconds at 70 Hz): beyond, the world
    /// waits for the machine, as it did for every stall before.
    pub const MOST_MISSED: u32 = 700;
}

/// The simulated camera: renders the world, moved by the commands of two frames before
/// (lock-step) or by those that have arrived (live).
pub struct SimSource {
    world: SimWorld,
    /// The camera's faults.
    faults: FaultState,
    commands: Receiver<Option<DriveCommand>>,
    pacing: Pacing,
    taken: u64,
    /// Whether the pilot's buttons count (teaching).
    pilot_buttons: bool,
    /// PLAY is held for this many first frames.
    press_play: u64,
    /// A window's controls: its closing ends the run; with the pilot's buttons off its
    /// keyboard drives while the pipeline leaves the wheels to the person.
    controls: Option<Arc<Controls>>,
    /// The pipeline's last command was `None`: the RC (here, the keyboard) drives.
    person_drives: bool,
    /// The keyboard's driving at the last frame taken, if it drove.
    hand: Option<RcChannels>,
}

impl SimSource {
    /// A command from the pipeline (`None`: the person drives). The simulated world fails
    /// at nothing it is given, here and below.
    fn apply(&mut self, command: Option<DriveCommand>) {
        self.person_drives = command.is_none();
        match command {
            Some(command) => {
                let _ = self.world.send(&command);
            }
            // While the pilot teaches, the wheels go back to the RC (a window's emergency
            // stop released).
            None if self.pilot_buttons => {
                let _ = self.world.pass_through();
            }
            None => {}
        }
    }

    /// The keyboard's driving, while the person drives and the window has a hand on it.
    fn hand(&self) -> Option<RcChannels> {
        let controls = self.controls.as_ref()?;
        if self.pilot_buttons || !self.person_drives {
            return None;
        }
        controls.hand()
    }
}

impl Camera for SimSource {
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
        if self.controls.as_ref().is_some_and(|c| c.closed()) {
            return Ok(Capture::Ended);
        }
        match &mut self.pacing {
            Pacing::LockStep if self.taken >= COMMAND_LAG => {
                // The world waits for the pipeline's answer to an earlier frame.
                match self.commands.recv() {
                    Ok(command) => self.apply(command),
                    Err(_) => return Ok(Capture::Ended),
                }
            }
            Pacing::LockStep => {}
            Pacing::RealTime(beat) => {
                // The pilot and the controller both live in the world's time: through a
                // stall of this thread the world waits, rather than drop the frames.
                let _ = beat.wait();
                loop {
                    match self.commands.try_recv() {
                        Ok(command) => self.apply(command),
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => return Ok(Capture::Ended),
                    }
                }
            }
        }
        self.hand = self.hand();
        if let Some(rc) = self.hand {
            // The microcontroller passes the RC through to the servos.
            let _ = self.world.send(&DriveCommand {
                steer_front: rc.steer_front,
                steer_rear: rc.steer_rear,
                throttle: rc.throttle,
            });
        }
        for _ in 0..self.faults.drop_next() {
            // Lived through, never delivered.
            self.world.advance_frame();
        }
        self.world.capture(frame)?;
        self.faults.expose(&mut frame.data);
        self.taken += 1;
        Ok(Capture::Taken)
    }

    fn width(&self) -> u32 {
        self.world.width()
    }

    fn height(&self) -> u32 {
        self.world.height()
    }

    fn truth(&self) -> Option<Truth> {
        Some(self.world.truth())
    }

    fn simulated(&self) -> bool {
        true
    }
}

/// The pilot's buttons and RC as the frame just taken saw them: the pilot's buttons only
/// while they count, the keyboard's driving as the RC, PLAY held on the first frames.
impl Inputs for SimSource {
    fn poll(&mut self) -> Result<InputState, InputError> {
        let mut inputs = self.world.poll()?;
        if !self.pilot_buttons {
            inputs.buttons = Buttons::default();
        }
        if self.hand.is_some() {
            inputs.rc = self.hand;
        }
        inputs.buttons.play |= self.taken <= self.press_play;
        Ok(inputs)
    }
}

/// The simulated drive: commands go to the world, which applies them in lock-step.
pub struct SimDrive {
    commands: Sender<Option<DriveCommand>>,
}

impl Drive for SimDrive {
    fn send(&mut self, command: &DriveCommand) -> Result<(), DriveError> {
        // The world has stopped taking frames when the run ends: nothing left to move.
        let _ = self.commands.send(Some(*command));
        Ok(())
    }

    fn pass_through(&mut self) -> Result<(), DriveError> {
        let _ = self.commands.send(None);
        Ok(())
    }
}
