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
mod realtime;
mod stall_watch;

use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, Sender, bounded};
use groundtrack_control::{Mode, StopReason};
use groundtrack_registry::{PathWriter, SearchConfig, TaughtPath, Verdict};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::sim::Truth;
use groundtrack_vehicle::{DriveCommand, Frame, InputState};

use crate::mcap_log::LogSink;
use crate::priority::{BACKGROUND_NICE, lower_current_thread};

pub use camera::{CameraStats, Captured, FrameSource};
pub use controller::{Controller, Decision, to_world};
pub use drive::{Command, DriveLink, DriveStats};
pub use localizer::{Collected, Localizer, SEARCH_RADIUS_MM};
pub use realtime::{Answer, Realtime};
pub use stall_watch::{StallWatch, Stalls};

/// Frame records the monitor may fall behind by before records are dropped (counted).
const MONITOR_QUEUE: usize = 4096;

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
    /// The relative search's distinctness and SAD per pixel (see the tracker's `Step`).
    pub quality: f32,
    /// See `quality`.
    pub sad_per_px: f32,
    /// The sub-pixel refinement failed and the frame was taken to move as the last did.
    pub unrefined: bool,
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
    let lockstep = setup.lockstep;
    let deadline = setup.frame_period;
    // Live, the newest frame waits in the channel. In lock-step a frame is handed over
    // only when the real-time thread takes it, so the world renders exactly one frame past
    // the last one taken, however the threads are scheduled: the next job's world (the
    // frame numbers, the noise, the camera-height jitter) is the same on every run.
    let (frames_tx, frames_rx) = bounded::<Captured>(usize::from(!lockstep));
    let (free_tx, free_rx) = bounded::<Frame>(4);
    let (commands_tx, commands_rx) = bounded::<Command>(4);
    let (records_tx, records_rx) = bounded::<FrameRecord>(MONITOR_QUEUE);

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
    let lockstep = setup.lockstep;
    let mut work = Realtime::new(setup)?;
    let mut records_dropped = 0;
    for captured in &channels.frames {
        // Lock-step: the search asked for on the last frame is due now.
        let waited = if lockstep { work.due() } else { None };
        let frame_in = Instant::now();
        let seq = captured.frame.seq;
        let answer = work.frame(&captured, waited, |drive| {
            let command = Command {
                seq,
                frame_in,
                drive,
            };
            channels
                .commands
                .send(command)
                .map_err(|_| anyhow!("the drive thread is gone"))
        })?;
        if channels.records.try_send(answer.record).is_err() {
            records_dropped += 1;
        }
        // The camera may have stopped already; the buffer then goes with this thread.
        let _ = channels.free.try_send(captured.frame);
        if answer.job_done {
            break;
        }
    }
    let (path, superseded, stopped) = work.finish()?;
    Ok(RealtimeRun {
        records_dropped,
        superseded,
        stopped,
        path,
    })
}
