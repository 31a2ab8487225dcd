//! `groundtrack replay FILE.mcap [--check] [--report FILE.json]`: runs the pipeline on a
//! log's frames and inputs — no simulator, no hardware — in lock-step, as the simulator
//! ran it: teaching (run 0) if the log taught its path, then the repeat (run 1). With
//! `--check` every frame's pose, correction and command is compared with the logged ones,
//! and the first difference fails the check (exit 1), naming the frame and the topic.
//! A log cut short by a crash replays up to its last complete chunk, with a warning.

use std::fs;
use std::num::NonZeroU32;
use std::path::Path;
use std::sync::Arc;
use std::thread;
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use crossbeam_channel::{Receiver, bounded};
use groundtrack_registry::{PathParams, SearchConfig, TaughtPath, path_file};
use groundtrack_vehicle::Truth;
use groundtrack_vehicle::{DriveCommand, Frame, InputState};

use crate::cli::ReplayArgs;
use crate::clock::Clock;
use crate::mcap_log::{
    AbsoluteMsg, CommandMsg, FLAT_FIELD, LogHead, LoggedFrame, Outputs, RelativeMsg, TAUGHT_PATH,
    read_head, read_outputs, stream_frames,
};
use crate::pipeline::{self, DriveLink, End, FrameSource, Job, Monitor, Setup};
use crate::record::FrameRecord;
use crate::relative_search::RelativeSearch;
use crate::report::{Report, ReportBuilder, RunFacts};
use crate::sim_run::Totals;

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
    /// Every frame's outputs, in order.
    pub outputs: Vec<Outputs>,
    /// Why the log's reading stopped early, if it did.
    pub truncated: Option<String>,
}

/// `groundtrack replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    let file = &args.file;
    let bytes = fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let bytes = Arc::new(bytes);
    let replayed = replay(bytes.clone(), file)?;
    if let Some(why) = &replayed.truncated {
        tracing::warn!(
            "{} is cut short ({why}); replayed the {} frames before",
            file.display(),
            replayed.outputs.len()
        );
    }
    let r = &replayed.report;
    println!(
        "{}: replayed {} frames, {} of {} legs driven, searches {} accepted / {} rejected, in {:.1} s",
        file.display(),
        replayed.outputs.len(),
        r.repeat.completed_legs,
        r.repeat.legs,
        r.absolute_search.accepted,
        r.absolute_search.rejected,
        r.wall_seconds
    );
    if let Some(out) = &args.report {
        let json = serde_json::to_string_pretty(r)?;
        fs::write(out, json + "\n").with_context(|| format!("{}", out.display()))?;
    }
    if args.check {
        let logged = read_outputs(&bytes).with_context(|| file.display().to_string())?;
        let cut = logged.stopped.is_some() || replayed.truncated.is_some();
        compare(&logged.frames, &replayed.outputs, cut)?;
        println!(
            "{}: check passed: {} frames' poses, corrections and commands as logged",
            file.display(),
            replayed.outputs.len()
        );
    }
    Ok(())
}

/// The first difference between the logged and the replayed outputs, as a failed check.
/// When the log was cut short, only the frames both have are compared.
pub fn compare(logged: &[Outputs], replayed: &[Outputs], cut: bool) -> Result<()> {
    for (a, b) in logged.iter().zip(replayed) {
        if let Some(topic) = a.differs(b) {
            return Err(CheckFailed(format!(
                "frame {}: {topic} differs from the log: logged {}, replayed {}",
                a.relative.seq,
                describe(a, topic),
                describe(b, topic)
            ))
            .into());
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

fn describe(o: &Outputs, topic: &str) -> String {
    let json = match topic {
        "/search/absolute" => serde_json::to_string(&o.absolute),
        "/control/command" => serde_json::to_string(&o.command),
        _ => serde_json::to_string(&o.relative),
    };
    json.unwrap_or_default()
}

/// Replays a log (its bytes; `file` names it in errors).
pub fn replay(bytes: Arc<Vec<u8>>, file: &Path) -> Result<Replayed> {
    let name = file.display().to_string();
    let head = read_head(&bytes).with_context(|| name.clone())?;
    let config = ReplayConfig::of(&head).with_context(|| name.clone())?;

    // The log-reader thread: the log's frames, in order, to the pipeline's camera.
    let (tx, rx) = bounded::<LoggedFrame>(4);
    let reader_bytes = bytes.clone();
    let reader = thread::Builder::new()
        .name("log-reader".into())
        .spawn(move || stream_frames(&reader_bytes, |f| tx.send(f).is_ok()))
        .context("starting the log reader")?;

    let (width, height) = (config.params.width, config.params.height);
    let mut source = ReplaySource {
        frames: rx,
        run: 0,
        pending: None,
        size: (width, height),
    };
    let mut monitor = (
        ReportBuilder::new(config.params.mm_per_px),
        Collector::default(),
    );
    let mut totals = Totals::default();
    let path = match config.path.clone() {
        Some(path) => path,
        None => {
            let teach = Job::Teach {
                params: config.params.clone(),
                save: None,
            };
            let done = pipeline::run(config.setup(teach), source, NoDrive, monitor)
                .with_context(|| format!("{name}: replaying the teaching"))?;
            totals.add(&done);
            (source, monitor) = (done.source, done.monitor);
            done.path
        }
    };
    let images = path.len();
    source.run = 1;
    let repeat = Job::Repeat {
        path,
        legs: config.legs,
        from: End::Start,
    };
    let done = pipeline::run(config.setup(repeat), source, NoDrive, monitor)
        .with_context(|| format!("{name}: replaying the repeat"))?;
    totals.add(&done);
    // The reader ends once the source is dropped.
    drop(done.source);
    let truncated = reader
        .join()
        .map_err(|_| anyhow!("the log reader panicked"))?
        .with_context(|| name.clone())?;
    let (builder, collector) = done.monitor;
    let report = builder.report(RunFacts {
        scenario: config.source.clone(),
        legs: config.legs.get(),
        images: if config.path.is_some() { images } else { 0 },
        stopped: done.stopped.map(|r| r.to_string()),
        ..totals.facts()
    });
    Ok(Replayed {
        report,
        outputs: collector.outputs,
        truncated,
    })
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
}

impl ReplayConfig {
    fn of(head: &LogHead) -> Result<ReplayConfig> {
        let (width, height): (u32, u32) = (head.get("width")?, head.get("height")?);
        let params = PathParams::new(width, height, head.get("mm_per_px")?);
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
            Some(loaded.path)
        };
        let search = SearchConfig {
            quadrant_rule: head.get("quadrant_rule")?,
            ..SearchConfig::default()
        };
        // Logs written before the key existed ran ours.
        let relative = match head.info.contains_key("relative_search") {
            true => head.get("relative_search")?,
            false => RelativeSearch::Ours,
        };
        Ok(ReplayConfig {
            params,
            frame_period_s: head.get("frame_period_s")?,
            legs: head.get("legs")?,
            relative,
            search,
            search_threads: head.get("search_threads")?,
            flat_field,
            path,
            source: head.info.get("source").cloned().unwrap_or_default(),
        })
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
            control: Default::default(),
            priority: Default::default(),
            live: Default::default(),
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
}

impl FrameSource for ReplaySource {
    fn next(&mut self, frame: &mut Frame) -> Result<Option<(InputState, Option<Truth>)>> {
        let Some(logged) = self.pending.take().or_else(|| self.frames.recv().ok()) else {
            return Ok(None);
        };
        if logged.run != self.run {
            self.pending = Some(logged);
            return Ok(None);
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
        Ok(Some((logged.inputs, None)))
    }

    fn size(&self) -> (u32, u32) {
        self.size
    }
}

/// Commands go nowhere: there is no vehicle.
struct NoDrive;

impl DriveLink for NoDrive {
    fn deliver(&mut self, _seq: u64, _command: Option<DriveCommand>) -> Result<()> {
        Ok(())
    }
}

/// Keeps every frame's outputs.
#[derive(Default)]
struct Collector {
    outputs: Vec<Outputs>,
}

impl Monitor for Collector {
    fn record(&mut self, r: &FrameRecord) {
        self.outputs.push(Outputs {
            relative: RelativeMsg::of(r),
            absolute: AbsoluteMsg::of(r),
            command: CommandMsg::of(r),
        });
    }
}
