//! The threaded pipeline of DESIGN.md: a camera thread, the real-time thread (relative
//! search, registration or the asking and collecting of absolute searches, and control),
//! a drive thread, the absolute search on a rayon pool of its own, a monitor thread that
//! builds the report, and while teaching with `--save-path` a path-writer thread. All are
//! named and linked by bounded crossbeam channels; nothing on the real-time path waits for
//! the search, the monitor or the disk, and no frame allocates (buffers are recycled).
//!
//! The clock decides when an absolute search's result is there. Live, it is applied on
//! whatever frame it arrives (eq. 5 accounts for the motion since). In lock-step (the
//! simulator) a result is due on the frame after the one searched — the search fits in
//! one frame period — and the real-time thread waits for it before it takes that frame in,
//! so a simulated run is the same from its seed on any machine, however fast; the wait is
//! simulated time passing and stays out of the frame-in → command-out latency.
//!
//! One run of the pipeline is one job: recording (from REC to STOP) or repeating (from
//! PLAY until the legs are done or a failsafe stops the vehicle).

mod camera;
mod controller;
mod drive;
mod localizer;
mod stall_watch;

use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, Sender, bounded};
use groundtrack_control::{Event, Mode, StopReason};
use groundtrack_registry::{GroundImage, PathWriter, SearchConfig, TaughtPath, Verdict};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::sim::Truth;
use groundtrack_vehicle::{DriveCommand, Frame, InputState};

use crate::mcap_log::LogSink;
use crate::priority::{BACKGROUND_NICE, lower_current_thread};

pub use camera::{CameraStats, Captured, FrameSource};
pub use controller::{Controller, Decision, to_world};
pub use drive::{Command, DriveLink, DriveStats};
pub use localizer::{Collected, Localizer, SEARCH_RADIUS_MM};
pub use stall_watch::{StallWatch, Stalls};

/// Frame records the monitor may fall behind by before records are dropped (counted).
const MONITOR_QUEUE: usize = 4096;

/// Registered images the path writer may fall behind by (51 m of path) before the
/// real-time thread waits for the disk.
const PATH_QUEUE: usize = 1024;

/// How a run is set up.
pub struct Setup {
    /// The path to repeat, or an empty one to record into.
    pub path: TaughtPath,
    /// The camera's flat-field reference image.
    pub flat_field: Frame,
    /// The absolute search's parameters.
    pub search: SearchConfig,
    /// Threads of the absolute search's pool.
    pub search_threads: usize,
    /// Lock-step (simulated clock) or live.
    pub lockstep: bool,
    /// The camera's frame period: the deadline of each frame's command.
    pub frame_period: Duration,
    /// Legs to repeat; 0 to record.
    pub legs: u32,
    /// Where to keep the path being recorded.
    pub save: Option<PathWriter>,
    /// A run that has not ended after this many frames is stopped.
    pub frame_limit: u64,
    /// Where to log each frame, if anywhere.
    pub log: Option<LogSink>,
}

/// One absolute search as it was collected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchRecord {
    /// Which registered image.
    pub image_index: usize,
    /// The frame searched.
    pub searched_seq: u64,
    /// The verdict; `None` when the search could not run.
    pub verdict: Option<Verdict>,
    /// The pose error found, full-resolution pixels and radians.
    pub t_px: (f64, f64),
    /// See `t_px`.
    pub theta_rad: f64,
    /// How long it took.
    pub ms: f64,
    /// Whether it was applied.
    pub applied: bool,
    /// The estimate at the searched frame, before and after the correction.
    pub before: ImagePose,
    /// See `before`.
    pub after: ImagePose,
    /// In simulation: the truth at the searched frame.
    pub truth: Option<Truth>,
}

/// What the real-time thread did on one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRecord {
    /// The frame's sequence number and timestamp.
    pub seq: u64,
    /// See `seq`.
    pub timestamp_ns: u64,
    /// The buttons and RC with the frame.
    pub inputs: InputState,
    /// The mode after this frame's buttons.
    pub mode: Mode,
    /// The estimate after any correction.
    pub estimate: ImagePose,
    /// In simulation: where the camera truly was.
    pub truth: Option<Truth>,
    /// The relative search's time, ms.
    pub relative_ms: f64,
    /// Whether the tracker lost the floor.
    pub lost: bool,
    /// A ground image registered on this frame.
    pub registered: Option<usize>,
    /// An absolute search asked for on this frame, of this image.
    pub requested: Option<usize>,
    /// An absolute search collected on this frame.
    pub search: Option<SearchRecord>,
    /// What control decided.
    pub decision: Decision,
}

/// Takes every frame record of a run (the report; the MCAP logger).
pub trait Monitor: Send {
    /// One frame.
    fn record(&mut self, record: &FrameRecord);
}

/// Two monitors side by side (the report and a replay's record of outputs).
impl<A: Monitor, B: Monitor> Monitor for (A, B) {
    fn record(&mut self, record: &FrameRecord) {
        self.0.record(record);
        self.1.record(record);
    }
}

/// What a run gives back.
pub struct Finished<S, D, M> {
    /// The frame source, drive and monitor, handed back.
    pub source: S,
    /// See `source`.
    pub drive: D,
    /// See `source`.
    pub monitor: M,
    /// The path (as recorded, or as repeated).
    pub path: TaughtPath,
    /// Frames taken and dropped.
    pub camera: CameraStats,
    /// Latency and deadlines.
    pub drive_stats: DriveStats,
    /// Times the machine stopped running us (see [`StallWatch`]).
    pub machine_stalls: u64,
    /// Deadline misses during such a stall.
    pub deadline_misses_in_stalls: u64,
    /// Frame records the monitor did not get in time.
    pub records_dropped: u64,
    /// Absolute searches replaced by newer ones before they ran.
    pub searches_superseded: u64,
    /// Why the vehicle stopped on its own, if it did.
    pub stopped: Option<StopReason>,
    /// Wall-clock time of the run.
    pub wall: Duration,
}

/// Runs one job on its threads until it ends; gives everything back.
pub fn run<S, D, M>(
    setup: Setup,
    mut source: S,
    mut drive: D,
    mut monitor: M,
) -> Result<Finished<S, D, M>>
where
    S: FrameSource + 'static,
    D: DriveLink + 'static,
    M: Monitor + 'static,
{
    let started = Instant::now();
    let watch = StallWatch::start()?;
    let (frames_tx, frames_rx) = bounded::<Captured>(1);
    let (free_tx, free_rx) = bounded::<Frame>(4);
    let (commands_tx, commands_rx) = bounded::<Command>(4);
    let (records_tx, records_rx) = bounded::<FrameRecord>(MONITOR_QUEUE);
    let lockstep = setup.lockstep;
    let deadline = setup.frame_period;

    let (ended_tx, ended_rx) = bounded::<()>(0);
    let camera_channels = camera::CameraChannels {
        out: frames_tx,
        drain: frames_rx.clone(),
        free: free_rx,
        ended: ended_rx,
    };
    let camera = spawn("camera", move || {
        let stats = camera::run(&mut source, &camera_channels, lockstep);
        (source, stats)
    })?;
    let driver = spawn("drive", move || {
        let stats = drive::run(&mut drive, &commands_rx, deadline);
        (drive, stats)
    })?;
    let monitor_thread = spawn("monitor", move || {
        lower_current_thread(BACKGROUND_NICE);
        for record in records_rx {
            monitor.record(&record);
        }
        monitor
    })?;
    let realtime = spawn("realtime", move || {
        let channels = Channels {
            frames: frames_rx,
            free: free_tx,
            commands: commands_tx,
            records: records_tx,
            _ended: ended_tx,
        };
        realtime(setup, &channels)
    })?;

    let realtime = join(realtime, "realtime")?;
    let (source, camera_stats) = join(camera, "camera")?;
    let (drive, drive_stats) = join(driver, "drive")?;
    let monitor = join(monitor_thread, "monitor")?;
    let stalls = watch.finish()?;
    let run = realtime?;
    let camera = camera_stats.context("camera")?;
    let drive_stats = drive_stats.context("drive")?;
    let in_stalls = drive_stats
        .late
        .iter()
        .filter(|&&(from, to)| stalls.overlaps(from, to))
        .count();
    Ok(Finished {
        source,
        drive,
        monitor,
        path: run.path,
        camera,
        drive_stats,
        machine_stalls: stalls.count,
        deadline_misses_in_stalls: in_stalls as u64,
        records_dropped: run.records_dropped,
        searches_superseded: run.superseded,
        stopped: run.stopped,
        wall: started.elapsed(),
    })
}

fn spawn<T: Send + 'static>(
    name: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<thread::JoinHandle<T>> {
    thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .with_context(|| format!("starting the {name} thread"))
}

fn join<T>(handle: thread::JoinHandle<T>, name: &str) -> Result<T> {
    handle
        .join()
        .map_err(|_| anyhow!("the {name} thread panicked"))
}

/// The real-time thread's ends of the channels.
struct Channels {
    frames: Receiver<Captured>,
    free: Sender<Frame>,
    commands: Sender<Command>,
    records: Sender<FrameRecord>,
    /// Dropped with the rest when the thread ends: tells the camera.
    _ended: Sender<()>,
}

/// What the real-time thread gives back.
struct RealtimeRun {
    path: TaughtPath,
    records_dropped: u64,
    superseded: u64,
    stopped: Option<StopReason>,
}

/// The real-time thread: on an error it stops the vehicle before it reports it.
fn realtime(setup: Setup, channels: &Channels) -> Result<RealtimeRun> {
    let result = frames(setup, channels);
    if result.is_err() {
        let stop = Command {
            seq: u64::MAX,
            frame_in: Instant::now(),
            drive: Some(DriveCommand::STOP),
        };
        // The drive thread may be gone already; then nothing can be told.
        let _ = channels.commands.send(stop);
    }
    result
}

/// Frame by frame until the job ends.
fn frames(setup: Setup, channels: &Channels) -> Result<RealtimeRun> {
    let Setup {
        path,
        flat_field,
        search,
        search_threads,
        lockstep,
        legs,
        save,
        frame_limit,
        log,
        ..
    } = setup;
    let mm_per_px = path.params().mm_per_px;
    let way_points: Vec<_> = path
        .poses()
        .iter()
        .map(|p| to_world(p, mm_per_px))
        .collect();
    let start = path.start();
    let mut localizer = Localizer::new(path, &flat_field, search, search_threads)?;
    if let Some(start) = start {
        // Put back at the start: the estimate begins there.
        localizer.restart(start);
    }
    let mut controller = Controller::new(way_points, legs, mm_per_px);
    if let Some(log) = &log {
        if !localizer.path().is_empty() {
            log.path(localizer.path().poses())?;
        }
    }
    let writer = match save {
        Some(writer) => Some(PathSaver::start(writer)?),
        None => None,
    };
    let (mut records_dropped, mut stopped) = (0, None);
    let mut searched_truth: Option<Truth> = None;
    let mut began = false;
    let mut frames = 0u64;
    for captured in &channels.frames {
        frames += 1;
        if frames > frame_limit {
            return Err(anyhow!("the run did not end in {frame_limit} frames"));
        }
        // Lock-step: the search asked for on the last frame is due now.
        let waited = if lockstep {
            localizer.collect(true)
        } else {
            None
        };
        let frame_in = Instant::now();
        let collected = waited.or_else(|| localizer.collect(false));
        let Captured {
            frame,
            inputs,
            truth,
        } = captured;
        let (step, relative_ms) = localizer.track(&frame)?;
        let before = controller.mode();
        let event = controller.buttons(inputs.buttons, &localizer.pose());
        let mode = controller.mode();
        if let Some(Ok(Event::Play { .. })) = event {
            localizer.new_leg();
        }
        let registered = match mode {
            Mode::Recording => localizer.register(&frame)?,
            _ => None,
        };
        if let (Some(i), Some(w)) = (registered, &writer) {
            let image = GroundImage {
                pose: localizer.path().poses()[i],
                pixels: *localizer.path().pixels(i),
            };
            w.send(PathMessage::Image(Box::new(image)))?;
        }
        let requested = match mode {
            Mode::Repeating { .. } => localizer.request_search(frame.seq, &frame)?,
            _ => None,
        };
        let corrected = collected.as_ref().is_some_and(|c| c.applied);
        let decision = controller.step(&localizer.pose(), step.lost.is_some(), corrected);
        if decision.leg_done {
            // Standing at the end: the next leg starts from fresh reference pixels.
            localizer.restart(localizer.pose());
        }
        if decision.stopped.is_some() {
            stopped = decision.stopped;
        }
        let command = Command {
            seq: frame.seq,
            frame_in,
            drive: decision.drive,
        };
        channels
            .commands
            .send(command)
            .map_err(|_| anyhow!("the drive thread is gone"))?;
        let search = collected.map(|c| search_record(c, searched_truth));
        if requested.is_some() {
            searched_truth = truth;
        }
        let record = FrameRecord {
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
            inputs,
            mode,
            estimate: localizer.pose(),
            truth,
            relative_ms,
            lost: step.lost.is_some(),
            registered,
            requested,
            search,
            decision,
        };
        if channels.records.try_send(record).is_err() {
            records_dropped += 1;
        }
        if let Some(log) = &log {
            log.frame(&record, &frame)?;
        }
        // The camera may have stopped already; the buffer then goes with this thread.
        let _ = channels.free.try_send(frame);
        let busy = |m: Mode| matches!(m, Mode::Recording | Mode::Repeating { .. });
        began |= busy(mode);
        if before == Mode::Recording && mode == Mode::Idle {
            localizer.set_goal();
            if let (Some(goal), Some(w)) = (localizer.path().goal(), &writer) {
                w.send(PathMessage::Goal(goal))?;
            }
            if let Some(log) = &log {
                log.path(localizer.path().poses())?;
            }
        }
        if began && !busy(mode) {
            break;
        }
    }
    if let Some(w) = writer {
        w.finish()?;
    }
    Ok(RealtimeRun {
        records_dropped,
        superseded: localizer.superseded(),
        stopped,
        path: localizer.into_path(),
    })
}

fn search_record(c: Collected, truth: Option<Truth>) -> SearchRecord {
    let result = c.outcome.result.as_ref().ok();
    SearchRecord {
        image_index: c.outcome.image_index,
        searched_seq: c.outcome.frame_seq,
        verdict: result.map(|r| r.verdict),
        t_px: result.map_or((0.0, 0.0), |r| r.t_px),
        theta_rad: result.map_or(0.0, |r| r.theta_rad),
        ms: c.outcome.ms,
        applied: c.applied,
        before: c.outcome.estimate,
        after: c.corrected_then,
        truth,
    }
}

/// What the path writer is told.
enum PathMessage {
    Image(Box<GroundImage>),
    Goal(ImagePose),
}

/// The path-writer thread: appends each registered image to the path file (synced, so a
/// crash keeps what was taught) off the real-time path.
struct PathSaver {
    tx: Sender<PathMessage>,
    handle: thread::JoinHandle<Result<()>>,
}

impl PathSaver {
    fn start(mut writer: PathWriter) -> Result<PathSaver> {
        let (tx, rx) = bounded::<PathMessage>(PATH_QUEUE);
        let handle = spawn("path-writer", move || {
            for message in rx {
                match message {
                    PathMessage::Image(image) => writer.append(&image)?,
                    PathMessage::Goal(goal) => return Ok(writer.finish(&goal)?),
                }
            }
            Ok(())
        })?;
        Ok(PathSaver { tx, handle })
    }

    fn send(&self, message: PathMessage) -> Result<()> {
        // A full queue (the disk 51 m behind) waits rather than lose a taught image.
        self.tx
            .send(message)
            .map_err(|_| anyhow!("the path writer stopped"))
    }

    fn finish(self) -> Result<()> {
        drop(self.tx);
        join(self.handle, "path-writer")?
    }
}
