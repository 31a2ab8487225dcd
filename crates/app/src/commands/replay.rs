//! `groundtrack replay FILE.mcap [--check] [--report FILE.json]`: runs the pipeline on a
//! log's frames and inputs — no simulator, no hardware — in lock-step: a simulator's log
//! as it ran, teaching (run 0) if the log taught its path, then the repeat (run 1); a
//! `run` session's log job by job as its `/run/job` messages say, each absolute search's
//! result taken on the frame the log took it on live (decision 0022). With
//! `--check` every frame's pose, correction and command is compared with the logged ones,
//! and the first difference fails the check (exit 1), naming the frame and the topic.
//! A log cut short by a crash replays up to its last complete chunk, with a warning.

use std::collections::HashMap;
use std::num::NonZeroU32;
use std::path::Path;
use std::sync::Arc;
use std::thread;
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use crossbeam_channel::{Receiver, bounded};
use groundtrack_control::{ControlParams, FollowParams, Law};
use groundtrack_registry::{
    ExperienceMode, HeadingFrom, PathParams, QuadrantRule, SearchConfig, TaughtPath, path_file,
};
use groundtrack_tracker::kernels;
use groundtrack_vehicle::{
    Camera, CameraError, Capture, Drive, DriveCommand, DriveError, Frame, InputError, InputState,
    Inputs,
};

use crate::bounds;
use crate::cli::{ReplayArgs, WindowArgs};
use crate::clock::Clock;
use crate::files::mcap_log::{
    AbsoluteMsg, CommandMsg, FLAT_FIELD, JobMsg, LogFile, LogHead, LogSource, LoggedFrame, Outputs,
    OutputsReader, RelativeMsg, TAUGHT_PATH, messages, read_head, read_jobs, read_outputs,
    stream_frames,
};
use crate::files::output_file::{self, Overwrite};
use crate::harness::sim_run::Totals;
use crate::record::FrameRecord;
use crate::relative_search::RelativeSearch;
use crate::report::{Report, ReportBuilder, RunFacts};
use crate::runtime::pipeline::{self, End, Job, Monitor, Results, Setup};
use crate::runtime::watch::Watch;
use crate::runtime::watched_source::{Pacing, Watched};
use crate::ui::scene::Scene;
use crate::ui::window;
use crate::{console, files::path_store};

/// The replay differed from the log (exit 1).
#[derive(Debug)]
pub struct CheckFailed(pub String);

impl std::fmt::Display for CheckFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckFailed {}

/// What a replay gives.
pub struct Replayed {
    /// The report (truth-based figures `null`: a log holds no truth the pipeline uses).
    pub report: Report,
    /// Every frame's outputs, in order ([`Kept::All`]; empty when compared as they came).
    pub outputs: Vec<Outputs>,
    /// Frames replayed.
    pub frames: u64,
    /// Why the log's reading stopped early, if it did.
    pub truncated: Option<String>,
    /// With [`Kept::Compared`]: how the replay compared with the log.
    pub compared: Option<Compared>,
}

/// What a replay keeps of the outputs it replays.
pub enum Kept {
    /// Every frame's (tests, the window): memory grows with the log's frames.
    All,
    /// None, only counted (`replay` without `--check`).
    Counted,
    /// None: each is compared with the log's as it comes (`replay --check`), so that a
    /// log of any length replays in the same memory.
    Compared,
}

/// How a replay compared with its log, frame by frame.
#[derive(Debug, Default)]
pub struct Compared {
    /// The first frame on which they differ, said as a failed check says it.
    pub first_difference: Option<String>,
    /// Frames the log holds.
    pub logged_frames: u64,
    /// Why reading the log's outputs stopped early, if it did (damage).
    pub logged_stopped: Option<String>,
}

/// A log can be at most this big (an hour of every image is ≈ 60 GB).
const MAX_LOG_BYTES: u64 = 1 << 37;

/// `groundtrack replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    let file = &args.file;
    let overwrite = Overwrite::from_flag(args.overwrite);
    let outputs = output_file::given(&[
        ("--report", &args.report),
        ("--ui-screenshot", &args.window.ui_screenshot),
    ]);
    output_file::check(&outputs, &[file], overwrite)?;
    let window = WindowArgs {
        overwrite,
        ..args.window.clone()
    };
    let log = Arc::new(LogFile::open(file, MAX_LOG_BYTES)?);
    let (shared, name) = (log.clone(), file.clone());
    let kept = match args.check {
        true => Kept::Compared,
        false => Kept::Counted,
    };
    let replayed = window::with_window(&window, Scene::Replay, move |watch| {
        replay_watched(shared, &name, watch, kept)
    })?;
    let frames = replayed.frames;
    // A damaged log is no log to pass: replayed only as far as it goes when asked.
    if let Some(why) = &replayed.truncated {
        let damaged = format!("{}: {why}", file.display());
        if !args.partial {
            bail!("{damaged}; `replay --partial` replays the {frames} frames before it");
        }
        tracing::warn!("{damaged}; replayed the {frames} frames before it (--partial)");
    }
    let r = &replayed.report;
    outln!(
        "{}: replayed {frames} frames, {} of {} legs driven, searches {} accepted / {} rejected, in {:.1} s",
        file.display(),
        r.repeat.completed_legs,
        r.repeat.legs,
        r.absolute_search.accepted,
        r.absolute_search.rejected,
        r.wall_seconds
    );
    if let Some(out) = &args.report {
        let json = serde_json::to_string_pretty(r)? + "\n";
        output_file::write(out, "--report", overwrite, json.as_bytes())?;
    }
    if let Some(compared) = &replayed.compared {
        if let Some(difference) = &compared.first_difference {
            return Err(CheckFailed(difference.clone()).into());
        }
        let cut = compared.logged_stopped.is_some() || replayed.truncated.is_some();
        if !cut && compared.logged_frames != frames {
            return Err(CheckFailed(format!(
                "{}: the log has {} frames, the replay {frames}",
                file.display(),
                compared.logged_frames
            ))
            .into());
        }
        if let Some(why) = replayed
            .truncated
            .as_ref()
            .or(compared.logged_stopped.as_ref())
        {
            return Err(CheckFailed(format!(
                "{}: the {frames} frames before the damage are as logged, but the log is \
                 damaged: {why}",
                file.display()
            ))
            .into());
        }
        if frames == 0 {
            return Err(CheckFailed(format!("{}: no frames to check", file.display())).into());
        }
        outln!(
            "{}: check passed: {frames} frames' poses, corrections and commands as logged",
            file.display(),
        );
    }
    console::check_stdout()
}

/// The first difference between the logged and the replayed outputs, as a failed check.
/// When the log was cut short, only the frames both have are compared.
pub fn compare(logged: &[Outputs], replayed: &[Outputs], cut: bool) -> Result<()> {
    for (a, b) in logged.iter().zip(replayed) {
        if let Some(difference) = difference(a, b) {
            return Err(CheckFailed(difference).into());
        }
    }
    if !cut && logged.len() != replayed.len() {
        let n = logged.len().min(replayed.len());
        let seq = logged
            .get(n)
            .or(replayed.get(n))
            .map_or(0, |o| o.relative.seq);
        return Err(CheckFailed(format!(
            "frame {seq}: /search/relative: the log has {} frames, the replay {}",
            logged.len(),
            replayed.len()
        ))
        .into());
    }
    Ok(())
}

/// How the replayed outputs `b` differ from the logged `a`, if they do.
fn difference(a: &Outputs, b: &Outputs) -> Option<String> {
    let topic = a.differs(b)?;
    Some(format!(
        "frame {}: {topic} differs from the log: logged {}, replayed {}",
        a.relative.seq,
        describe(a, topic),
        describe(b, topic)
    ))
}

fn describe(o: &Outputs, topic: &str) -> String {
    let json = match topic {
        "/search/absolute" => serde_json::to_string(&o.absolute),
        "/control/command" => serde_json::to_string(&o.command),
        _ => serde_json::to_string(&o.relative),
    };
    json.unwrap_or_default()
}

/// Replays a log (a file read as it goes, or bytes; `file` names it in errors).
pub fn replay<L: LogSource + Send + Sync + ?Sized + 'static>(
    log: Arc<L>,
    file: &Path,
) -> Result<Replayed> {
    replay_watched(log, file, None, Kept::All)
}

/// [`replay`] with a watcher, who may hold, step and pace it.
pub fn replay_watched<L: LogSource + Send + Sync + ?Sized + 'static>(
    bytes: Arc<L>,
    file: &Path,
    watch: Option<Watch>,
    kept: Kept,
) -> Result<Replayed> {
    let name = file.display().to_string();
    let head = read_head(&*bytes).with_context(|| name.clone())?;
    let config = ReplayConfig::of(&head, &*bytes).with_context(|| name.clone())?;

    // The log-reader thread: the log's frames, in order, to the pipeline's camera.
    let (tx, rx) = bounded::<LoggedFrame>(4);
    let reader_bytes = bytes.clone();
    let reader = thread::Builder::new()
        .name("log-reader".into())
        .spawn(move || stream_frames(&*reader_bytes, |f| tx.send(f).is_ok()))
        .context("starting the log reader")?;

    let (width, height) = (config.params.width, config.params.height);
    let mut source = ReplaySource {
        frames: rx,
        run: 0,
        pending: None,
        size: (width, height),
        inputs: InputState::default(),
    };
    let collector = match kept {
        Kept::All => Collector::All(Vec::new()),
        Kept::Counted => Collector::Counted(0),
        Kept::Compared => Collector::Compared(Comparison::start(bytes.clone())?),
    };
    let mut monitor = (ReportBuilder::new(config.params.mm_per_px), collector);
    let mut totals = Totals::default();
    // A simulated run's log: teaching (unless a saved path was repeated), then the
    // repeat. A `run` session's log: its jobs as it logged them.
    let logged_jobs = read_jobs(&*bytes).with_context(|| name.clone())?;
    let jobs = match logged_jobs.is_empty() {
        true => config.teach_and_repeat(),
        false => logged_jobs
            .iter()
            .map(ReplayJob::of)
            .collect::<Result<Vec<_>>>()
            .with_context(|| name.clone())?,
    };
    let mut taught: HashMap<u32, TaughtPath> = HashMap::new();
    let mut stopped = None;
    let mut images = 0;
    for job in jobs {
        // A job that logged no frame (a REC let go at once) is not run: its pipeline
        // would start and end for nothing, and many of them would take the time.
        if source.next_run() != Some(job.run) {
            continue;
        }
        source.run = job.run;
        let pipeline_job = match job.kind {
            JobKind::Teach => Job::Teach {
                params: config.params.clone(),
                save: None,
            },
            JobKind::Repeat {
                legs,
                from,
                taught_in_run,
            } => {
                let path = match taught_in_run {
                    Some(run) => taught.get(&run).cloned().with_context(|| {
                        format!("{name}: run {}: no teaching in run {run}", job.run)
                    })?,
                    None => config
                        .path
                        .clone()
                        .with_context(|| format!("{name}: no {TAUGHT_PATH} attachment"))?,
                };
                images = path.len();
                // A replay learns in memory only, as the run did: the log's file is
                // the path as the run began.
                Job::Repeat {
                    path,
                    legs,
                    from,
                    learn: None,
                }
            }
        };
        let what = match job.kind {
            JobKind::Teach => "teaching",
            JobKind::Repeat { .. } => "repeat",
        };
        let mut setup = config.setup(pipeline_job);
        setup.watch = watch.clone();
        let period = setup.frame_period;
        let controls = watch.as_ref().map(|w| w.controls.clone());
        let watched = Watched::new(source, controls, Pacing::Replay { period });
        let done = pipeline::run(setup, watched, NoDrive, monitor)
            .with_context(|| format!("{name}: replaying the {what} (run {})", job.run))?;
        totals.add(&done);
        if job.kind == JobKind::Teach {
            taught.insert(job.run, done.path);
        }
        stopped = done.stopped;
        (source, monitor) = (done.source.into_inner(), done.monitor);
        monitor.0.end_job();
    }
    // The reader ends once the source is dropped.
    drop(source);
    let truncated = reader
        .join()
        .map_err(|_| anyhow!("the log reader panicked"))?
        .with_context(|| name.clone())?;
    let (builder, collector) = monitor;
    let report = builder.report(RunFacts {
        scenario: config.source.clone(),
        legs: config.legs.get(),
        images: if taught.is_empty() { images } else { 0 },
        quadrant_rule: config.search.quadrant_rule.name(),
        heading: config.search.heading.name(),
        experiences: config.search.experiences.name(),
        cap_dn: config.search.cap_dn,
        stopped: stopped.map(|r| r.to_string()),
        ..totals.facts()
    });
    let (outputs, frames, compared) = collector.finish();
    Ok(Replayed {
        report,
        outputs,
        frames,
        truncated,
        compared,
    })
}

/// Reads and checks all that [`replay`] reads of a log — its metadata, attachments, jobs,
/// every frame and every output — without replaying it; the frames it holds. The fuzz
/// target of logs (`fuzz/`) runs this.
pub fn check_log<L: LogSource + ?Sized>(bytes: &L) -> Result<u64> {
    let head = read_head(bytes)?;
    let config = ReplayConfig::of(&head, bytes)?;
    for job in read_jobs(bytes)? {
        ReplayJob::of(&job)?;
    }
    let mut frames = 0;
    let mut wrong = None;
    let size = (config.params.width, config.params.height);
    stream_frames(bytes, |logged| {
        frames += 1;
        let f = &logged.frame;
        if (f.width, f.height) != size {
            wrong = Some(f.seq);
        }
        wrong.is_none()
    })?;
    if let Some(seq) = wrong {
        bail!("frame {seq}: not {}x{}", size.0, size.1);
    }
    read_outputs(bytes)?;
    Ok(frames)
}

/// What the log says of its run.
struct ReplayConfig {
    params: PathParams,
    frame_period_s: f64,
    legs: NonZeroU32,
    relative: RelativeSearch,
    search: SearchConfig,
    search_threads: usize,
    flat_field: Frame,
    /// The path repeated, when it was not taught in the run.
    path: Option<TaughtPath>,
    source: String,
    control: ControlParams,
    /// Live logs: which frame took which search's result.
    results: Results,
}

/// A job to replay.
struct ReplayJob {
    /// Its frames' run number.
    run: u32,
    kind: JobKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum JobKind {
    Teach,
    Repeat {
        legs: NonZeroU32,
        from: End,
        /// The teaching's run, when the path was taught in the log.
        taught_in_run: Option<u32>,
    },
}

impl ReplayJob {
    /// A `/run/job` message, checked.
    fn of(job: &JobMsg) -> Result<ReplayJob> {
        let kind = match job.kind.as_str() {
            "teach" => JobKind::Teach,
            "repeat" => JobKind::Repeat {
                legs: NonZeroU32::new(job.legs)
                    .ok_or_else(|| "legs 0".to_string())
                    .and_then(|legs| bounds::LEGS.check(legs))
                    .map_err(|e| anyhow!("/run/job of run {}: {e}", job.run))?,
                from: match job.from.as_str() {
                    "start" => End::Start,
                    "goal" => End::Goal,
                    other => bail!("/run/job of run {}: from '{other}'", job.run),
                },
                taught_in_run: job.taught_in_run,
            },
            other => bail!("/run/job of run {}: kind '{other}'", job.run),
        };
        Ok(ReplayJob { run: job.run, kind })
    }
}

impl ReplayConfig {
    fn of<L: LogSource + ?Sized>(head: &LogHead, bytes: &L) -> Result<ReplayConfig> {
        let width = head.get_within("width", bounds::FRAME_SIDE)?;
        let height = head.get_within("height", bounds::FRAME_SIDE)?;
        let mm_per_px = head.get_within("mm_per_px", bounds::MM_PER_PX)?;
        let params = PathParams::new(width, height, mm_per_px);
        let mut flat_field = Frame::new(width, height);
        let data = head
            .attachments
            .get(FLAT_FIELD)
            .with_context(|| format!("no {FLAT_FIELD} attachment"))?;
        if data.len() != flat_field.data.len() {
            bail!(
                "its {FLAT_FIELD} holds {} bytes, not {width}x{height}",
                data.len()
            );
        }
        bounds::check_flat_field(&format!("its {FLAT_FIELD} attachment"), data)?;
        flat_field.data.copy_from_slice(data);
        let path = if head.get::<bool>("taught_here")? {
            None
        } else {
            let data = head
                .attachments
                .get(TAUGHT_PATH)
                .with_context(|| format!("no {TAUGHT_PATH} attachment"))?;
            let loaded =
                path_file::parse(data).map_err(|e| anyhow!("its {TAUGHT_PATH} attachment: {e}"))?;
            // Checked as `sim --path` checks a path file.
            let what = format!("its {TAUGHT_PATH} attachment");
            Some(path_store::usable(loaded, &what, &params)?)
        };
        // Logs written before the rule could leave a quadrant out said whether the four had
        // to agree.
        let quadrant_rule = match head.info.get("quadrant_rule").map(String::as_str) {
            Some("true") => QuadrantRule::AllFour,
            Some("false") => QuadrantRule::Off,
            _ => head.get("quadrant_rule")?,
        };
        // Logs written before the filter took every turn whole.
        let heading = match head.info.contains_key("heading") {
            true => head.get("heading")?,
            false => HeadingFrom::Search,
        };
        // Logs written before experiences searched the taught images alone.
        let experiences = match head.info.contains_key("experiences") {
            true => head.get("experiences")?,
            false => ExperienceMode::Off,
        };
        // Logs written before the cap counted every difference in full.
        let cap_dn = match head.info.contains_key("sad_cap_dn") {
            true => head.get("sad_cap_dn")?,
            false => kernels::IN_FULL,
        };
        let search = SearchConfig {
            quadrant_rule,
            heading,
            experiences,
            cap_dn,
            ..SearchConfig::default()
        };
        // Logs written before the key existed ran ours.
        let relative = match head.info.contains_key("relative_search") {
            true => head.get("relative_search")?,
            false => RelativeSearch::Ours,
        };
        // Logs written before these keys existed ran the defaults in lock-step.
        let mut control = ControlParams::default();
        for (key, value, bound) in [
            ("kp", &mut control.kp, bounds::KP),
            ("kr", &mut control.kr, bounds::KR),
            ("steer_limit", &mut control.limit, bounds::STEER_LIMIT),
            (
                "cruise_mps",
                &mut control.speed.cruise_mps,
                bounds::CRUISE_MPS,
            ),
            (
                "accel_mps2",
                &mut control.speed.accel_mps2,
                bounds::ACCEL_MPS2,
            ),
            ("lag_s", &mut control.speed.lag_s, bounds::LAG_S),
        ] {
            if head.info.contains_key(key) {
                *value = head.get_within(key, bound)?;
            }
        }
        // Logs written before the key existed ran the paper's law.
        control.frame_period_s = head.get_within("frame_period_s", bounds::FRAME_PERIOD_S)?;
        control.law = match head.info.get("law").map(String::as_str) {
            None | Some("paper") => Law::Paper,
            Some("curve") => {
                let mut f = FollowParams::default();
                for (key, value, bound) in [
                    ("k_lateral_per_m", &mut f.k_lateral_per_m, bounds::PER_M),
                    ("k_heading_per_m", &mut f.k_heading_per_m, bounds::PER_M),
                    ("trim_per_m", &mut f.trim_per_m, bounds::PER_M),
                    ("predict_s", &mut f.predict_s, bounds::PREDICT_S),
                    (
                        "max_lateral_mps2",
                        &mut f.max_lateral_mps2,
                        bounds::LATERAL_MPS2,
                    ),
                    ("wheelbase_m", &mut f.wheelbase_m, bounds::WHEELBASE_M),
                    ("max_steer_deg", &mut f.max_steer_deg, bounds::MAX_STEER_DEG),
                    (
                        "camera_ahead_m",
                        &mut f.camera_ahead_m,
                        bounds::CAMERA_AHEAD_M,
                    ),
                ] {
                    *value = head.get_within(key, bound)?;
                }
                Law::Curve(f)
            }
            Some(other) => bail!("'law' = '{other}' in its groundtrack metadata"),
        };
        for (key, curve) in [
            ("throttle_forward", &mut control.throttle.forward),
            ("throttle_reverse", &mut control.throttle.reverse),
        ] {
            if head.info.contains_key(key) {
                *curve = head.get(key)?;
            }
        }
        if head.info.contains_key("creep_mps") {
            let creep = bounds::creep(control.speed.cruise_mps);
            control.speed.creep_mps = head.get_within("creep_mps", creep)?;
        }
        let results = match head.info.get("pace").map(String::as_str) {
            None | Some("lock-step") => Results::AsTheClockSays,
            Some("live") => {
                let logged = read_outputs(bytes)?;
                let taken = logged
                    .frames
                    .iter()
                    .filter_map(|o| o.absolute.as_ref())
                    .map(|a| (a.seq, a.searched_seq))
                    .collect();
                Results::AsLogged(Arc::new(taken))
            }
            Some(other) => bail!("'pace' = '{other}' in its groundtrack metadata"),
        };
        Ok(ReplayConfig {
            control,
            results,
            params,
            frame_period_s: head.get_within("frame_period_s", bounds::FRAME_PERIOD_S)?,
            legs: head.get_within("legs", bounds::LEGS)?,
            relative,
            search,
            search_threads: head.get_within("search_threads", bounds::SEARCH_THREADS)?,
            flat_field,
            path,
            source: head.info.get("source").cloned().unwrap_or_default(),
        })
    }

    /// A simulated run's jobs: teaching as run 0 unless a saved path was repeated, then
    /// the repeat as run 1.
    fn teach_and_repeat(&self) -> Vec<ReplayJob> {
        let repeat = ReplayJob {
            run: 1,
            kind: JobKind::Repeat {
                legs: self.legs,
                from: End::Start,
                taught_in_run: self.path.is_none().then_some(0),
            },
        };
        match self.path {
            Some(_) => vec![repeat],
            None => vec![
                ReplayJob {
                    run: 0,
                    kind: JobKind::Teach,
                },
                repeat,
            ],
        }
    }

    fn setup(&self, job: Job) -> Setup {
        Setup {
            job,
            clock: Clock::lock_step(),
            flat_field: self.flat_field.clone(),
            relative: self.relative,
            search: self.search.clone(),
            search_threads: self.search_threads,
            frame_period: Duration::from_secs_f64(self.frame_period_s),
            frame_limit: u64::MAX,
            log: None,
            control: self.control.clone(),
            priority: Default::default(),
            live: Default::default(),
            results: self.results.clone(),
            watch: None,
        }
    }
}

/// The log's frames of one run as the pipeline's camera.
struct ReplaySource {
    frames: Receiver<LoggedFrame>,
    run: u32,
    /// The first frame of the next run, read ahead.
    pending: Option<LoggedFrame>,
    size: (u32, u32),
    /// The buttons and RC logged with the last frame taken.
    inputs: InputState,
}

impl ReplaySource {
    /// The run of the next frame, read ahead; `None` after the last.
    fn next_run(&mut self) -> Option<u32> {
        if self.pending.is_none() {
            self.pending = self.frames.recv().ok();
        }
        self.pending.as_ref().map(|f| f.run)
    }
}

impl ReplaySource {
    /// The log's next frame of this run into `frame`, its inputs kept for [`Inputs::poll`].
    fn take(&mut self, frame: &mut Frame) -> Result<Capture> {
        let Some(logged) = self.pending.take().or_else(|| self.frames.recv().ok()) else {
            return Ok(Capture::Ended);
        };
        if logged.run != self.run {
            self.pending = Some(logged);
            return Ok(Capture::Ended);
        }
        let f = &logged.frame;
        if (f.width, f.height) != self.size || f.data.len() != frame.data.len() {
            bail!(
                "frame {}: {}x{} in a log of {}x{} frames",
                f.seq,
                f.width,
                f.height,
                self.size.0,
                self.size.1
            );
        }
        frame.data.copy_from_slice(&f.data);
        (frame.seq, frame.timestamp_ns) = (f.seq, f.timestamp_ns);
        self.inputs = logged.inputs;
        Ok(Capture::Taken)
    }
}

impl Camera for ReplaySource {
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
        self.take(frame).map_err(|e| CameraError::Source(e.into()))
    }

    fn width(&self) -> u32 {
        self.size.0
    }

    fn height(&self) -> u32 {
        self.size.1
    }
}

impl Inputs for ReplaySource {
    fn poll(&mut self) -> Result<InputState, InputError> {
        Ok(self.inputs)
    }
}

/// Commands go nowhere: there is no vehicle.
struct NoDrive;

impl Drive for NoDrive {
    fn send(&mut self, _command: &DriveCommand) -> Result<(), DriveError> {
        Ok(())
    }

    fn pass_through(&mut self) -> Result<(), DriveError> {
        Ok(())
    }
}

/// What the replay does with each frame's outputs ([`Kept`]).
enum Collector {
    /// Every frame's outputs, kept.
    All(Vec<Outputs>),
    /// The frames, counted.
    Counted(u64),
    /// Each frame's compared with the log's as it comes.
    Compared(Comparison),
}

impl Monitor for Collector {
    fn record(&mut self, r: &FrameRecord) {
        if let Collector::Counted(n) = self {
            *n += 1;
            return;
        }
        let outputs = Outputs {
            relative: RelativeMsg::of(r),
            absolute: AbsoluteMsg::of(r),
            command: CommandMsg::of(r),
        };
        match self {
            Collector::All(all) => all.push(outputs),
            Collector::Counted(_) => {}
            Collector::Compared(c) => c.next(&outputs),
        }
    }
}

impl Collector {
    /// The outputs kept, the frames replayed, and the comparison if there was one.
    fn finish(self) -> (Vec<Outputs>, u64, Option<Compared>) {
        match self {
            Collector::All(all) => {
                let n = all.len() as u64;
                (all, n, None)
            }
            Collector::Counted(n) => (Vec::new(), n, None),
            Collector::Compared(c) => {
                let frames = c.frames;
                (Vec::new(), frames, Some(c.finish()))
            }
        }
    }
}

/// One of the log's frames as its outputs' reader gives them.
// Every item but the last is a frame: boxing it would allocate once a frame for nothing.
#[allow(clippy::large_enum_variant)]
enum Logged {
    Frame(Outputs),
    /// The reading ended early: why.
    Stopped(String),
}

/// The log's outputs, read on a thread of their own a few frames ahead, compared with the
/// replay's one frame at a time.
struct Comparison {
    logged: Receiver<Logged>,
    frames: u64,
    compared: Compared,
}

impl Comparison {
    fn start<L: LogSource + Send + Sync + ?Sized + 'static>(log: Arc<L>) -> Result<Comparison> {
        let (tx, rx) = bounded(64);
        thread::Builder::new()
            .name("log-outputs".into())
            .spawn(move || {
                let mut reader = OutputsReader::new(messages(&*log));
                for outputs in reader.by_ref() {
                    let item = match outputs {
                        Ok(o) => Logged::Frame(o),
                        Err(e) => Logged::Stopped(format!("{e:#}")),
                    };
                    if tx.send(item).is_err() {
                        return;
                    }
                }
                if let Some(why) = reader.stopped {
                    let _ = tx.send(Logged::Stopped(why));
                }
            })
            .context("starting the log's outputs reader")?;
        Ok(Comparison {
            logged: rx,
            frames: 0,
            compared: Compared::default(),
        })
    }

    /// The replay's outputs of its next frame.
    fn next(&mut self, replayed: &Outputs) {
        self.frames += 1;
        if self.compared.first_difference.is_some() || self.compared.logged_stopped.is_some() {
            return;
        }
        match self.logged.recv() {
            Ok(Logged::Frame(logged)) => {
                self.compared.logged_frames += 1;
                self.compared.first_difference = difference(&logged, replayed);
            }
            Ok(Logged::Stopped(why)) => self.compared.logged_stopped = Some(why),
            // The log has no more frames: counted at the end.
            Err(_) => {}
        }
    }

    /// The comparison, the log's frames beyond the replay's counted.
    fn finish(mut self) -> Compared {
        if self.compared.first_difference.is_none() {
            for item in self.logged.iter() {
                match item {
                    Logged::Frame(_) => self.compared.logged_frames += 1,
                    Logged::Stopped(why) => self.compared.logged_stopped = Some(why),
                }
            }
        }
        self.compared
    }
}
