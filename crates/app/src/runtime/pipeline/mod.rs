//! The threaded pipeline (ARCHITECTURE.md, threads and channels): a camera thread, the real-time thread (relative
//! search, registration or the asking and collecting of absolute searches, and control),
//! a drive thread, the absolute search on a rayon pool of its own, a monitor thread that
//! builds the report, and while teaching with `--save-path` a path-writer thread. All are
//! named and linked by bounded crossbeam channels; nothing on the real-time path waits for
//! the search, the monitor or the disk, and no frame allocates (buffers are recycled).
//!
//! The run's [`Clock`] decides how the threads keep time with one another (live or
//! lock-step) and where time comes from. Live, a search result is applied on whatever
//! frame it arrives by (eq. 5 accounts for the motion since). In lock-step (the simulator,
//! replay) a result is due on the frame after the one searched — the search fits in one
//! frame period — and the real-time thread waits for it before it takes that frame in, so
//! a simulated run is the same from its seed on any machine, however fast; the wait is
//! simulated time passing and stays out of the frame-in → command-out latency.
//!
//! One run of the pipeline is one [`Job`]: teaching (recording from REC to STOP) or
//! repeating a path (from PLAY until its legs are done or a failsafe stops the vehicle).

mod camera;
mod drive;
mod realtime;
mod stall_watch;
mod watching;

use std::collections::HashMap;
use std::num::NonZeroU32;
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, Sender, bounded};
use groundtrack_control::{ControlParams, Mode, StopReason};
use groundtrack_registry::{PathParams, SearchConfig, TaughtPath};

use crate::files::path_store::ExperienceOutput;
use groundtrack_vehicle::{Buttons, Camera, Drive, DriveCommand, Frame, Inputs};

use crate::clock::Clock;
use crate::files::mcap_log::LogSink;
use crate::files::path_store::PathOutput;
use crate::priority::{BACKGROUND_NICE, Priority, lower_current_thread, make_current_thread_fifo};
use crate::record::FrameRecord;
use crate::relative_search::RelativeSearch;
use crate::runtime::watch::{Controls, Watch};

pub use camera::{CameraStats, Captured};
pub use drive::{Command, DriveStats, LiveCounts};
pub use groundtrack_localize::{Collected, Collection, Localizer};
pub use realtime::{Answer, Realtime};
pub use stall_watch::{StallWatch, Stalls};

/// Frame records the monitor may fall behind by before records are dropped (counted).
const MONITOR_QUEUE: usize = 4096;

/// What one run of the pipeline does.
pub enum Job {
    /// Record a path while a person drives, from REC to STOP, keeping each registered
    /// image in `save` (synced) as it is taken, if there is one.
    Teach {
        /// The camera's frame size and scale, for the path.
        params: PathParams,
        /// Where to keep the path as it is taught.
        save: Option<PathOutput>,
    },
    /// Repeat `path` from PLAY for `legs` legs (two per round trip), the estimate put at
    /// the end `from` where the vehicle stands.
    Repeat {
        /// The path taught.
        path: TaughtPath,
        /// Legs to drive.
        legs: NonZeroU32,
        /// Where the vehicle stands when the job begins.
        from: End,
        /// Where to append the experiences kept (the path's file), if anywhere.
        learn: Option<ExperienceOutput>,
    },
}

/// An end of a taught path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Where REC was pressed: PLAY here drives forward.
    Start,
    /// Where STOP was pressed: PLAY here drives in reverse.
    Goal,
}

impl End {
    /// The other end.
    pub fn other(self) -> End {
        match self {
            End::Start => End::Goal,
            End::Goal => End::Start,
        }
    }

    /// `start` or `goal`.
    pub fn name(self) -> &'static str {
        match self {
            End::Start => "start",
            End::Goal => "goal",
        }
    }
}

impl Job {
    /// The path's frame size and scale.
    pub fn params(&self) -> &PathParams {
        match self {
            Job::Teach { params, .. } => params,
            Job::Repeat { path, .. } => path.params(),
        }
    }
}

/// How a run is set up.
pub struct Setup {
    /// Teach or repeat.
    pub job: Job,
    /// Live or lock-step, and the time.
    pub clock: Clock,
    /// The camera's flat-field reference image.
    pub flat_field: Frame,
    /// The relative search's method.
    pub relative: RelativeSearch,
    /// The absolute search's parameters.
    pub search: SearchConfig,
    /// Threads of the absolute search's pool.
    pub search_threads: usize,
    /// The camera's frame period: the deadline of each frame's command.
    pub frame_period: Duration,
    /// A run that has not ended after this many frames is stopped.
    pub frame_limit: u64,
    /// Where to log each frame, if anywhere.
    pub log: Option<LogSink>,
    /// The speed profile and steering gains.
    pub control: ControlParams,
    /// How the real-time thread is scheduled.
    pub priority: Priority,
    /// Counted as the run goes, for a live display.
    pub live: Arc<LiveCounts>,
    /// Where a search's result is taken.
    pub results: Results,
    /// Who watches the run live (the debug UI), if anyone.
    pub watch: Option<Watch>,
}

/// On which frame a search's result is taken.
#[derive(Clone, Debug, Default)]
pub enum Results {
    /// As the clock says: live on whatever frame it has arrived by, in lock-step on the
    /// frame after the one searched.
    #[default]
    AsTheClockSays,
    /// Replaying a live log in lock-step: on the frame the log took it on — frame seq →
    /// the frame searched.
    AsLogged(Arc<HashMap<u64, u64>>),
    /// This many frames after the frame searched, or later if it takes longer live: a
    /// slower computer's search (14 frames: the paper's 200 ms at 70 Hz), a fault injected.
    Late(u64),
}

impl Results {
    /// Each result no sooner than `late` after its frame (as many frame periods as that
    /// takes, rounded up); none: as the clock says.
    pub fn no_sooner_than(late: Duration, frame_period: Duration) -> Results {
        if late.is_zero() {
            return Results::AsTheClockSays;
        }
        // A whole number of periods to within their rounding to nanoseconds (200 ms at
        // 70 Hz is 14 periods, not 14.0000007) is that number.
        let periods = late.as_secs_f64() / frame_period.as_secs_f64();
        Results::Late((periods - 1e-6).ceil() as u64)
    }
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
    /// Frames dropped while waiting through such a stall.
    pub dropped_in_stalls: u64,
    /// Frame records the monitor did not get in time.
    pub records_dropped: u64,
    /// Absolute searches replaced by newer ones before they ran.
    pub searches_superseded: u64,
    /// Why the vehicle stopped on its own, if it did.
    pub stopped: Option<StopReason>,
    /// Legs the repeat was to drive (a watcher may have changed them at PLAY).
    pub legs: NonZeroU32,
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
    S: Camera + Inputs + Send + 'static,
    D: Drive + Send + 'static,
    M: Monitor + 'static,
{
    let started = Instant::now();
    let clock = setup.clock.clone();
    let watch = StallWatch::start(&clock)?;
    let deadline = setup.frame_period;
    let (frames_tx, frames_rx) = bounded::<Captured>(clock.frame_queue());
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
    let camera_clock = clock.clone();
    let camera_live = setup.live.clone();
    let camera = spawn("camera", move || {
        let stats = camera::run(&mut source, &camera_channels, &camera_clock, &camera_live);
        (source, stats)
    })?;
    let drive_clock = clock.clone();
    let live = setup.live.clone();
    let controls = setup.watch.as_ref().map(|w| w.controls.clone());
    let driver = spawn("drive", move || {
        let stats = drive::run(
            &mut drive,
            &commands_rx,
            deadline,
            &drive_clock,
            &live,
            controls.as_deref(),
        );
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
    // The drive's own error first: the real-time thread's is then only that it was gone.
    let drive_stats = drive_stats.context("drive")?;
    let run = realtime?;
    let camera = camera_stats.context("camera")?;
    let in_stalls = |times: &[(Duration, Duration)]| {
        let overlapping = times
            .iter()
            .filter(|&&(from, to)| stalls.overlaps(from, to));
        overlapping.count() as u64
    };
    let deadline_misses_in_stalls = in_stalls(&drive_stats.late);
    let dropped_in_stalls = in_stalls(&camera.dropped_waiting);
    Ok(Finished {
        source,
        drive,
        monitor,
        path: run.path,
        camera,
        drive_stats,
        machine_stalls: stalls.count,
        deadline_misses_in_stalls,
        dropped_in_stalls,
        records_dropped: run.records_dropped,
        searches_superseded: run.superseded,
        stopped: run.stopped,
        legs: run.legs,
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
    legs: NonZeroU32,
}

/// The real-time thread: on an error it stops the vehicle before it reports it.
fn realtime(setup: Setup, channels: &Channels) -> Result<RealtimeRun> {
    let clock = setup.clock.clone();
    let result = frames(setup, channels);
    if result.is_err() {
        let stop = Command {
            seq: u64::MAX,
            frame_in: clock.now(),
            drive: Some(DriveCommand::STOP),
        };
        // The drive thread may be gone already; then nothing can be told.
        let _ = channels.commands.send(stop);
    }
    result
}

/// Frame by frame until the job ends.
fn frames(setup: Setup, channels: &Channels) -> Result<RealtimeRun> {
    let clock = setup.clock.clone();
    let priority = setup.priority;
    let results = setup.results.clone();
    let watch = setup.watch.clone();
    let job = match &setup.job {
        Job::Teach { .. } => "teaching: waiting for REC".to_owned(),
        Job::Repeat {
            path, legs, from, ..
        } => format!(
            "repeating {legs} legs of a path of {} images, from its {}: waiting for PLAY",
            path.len(),
            from.name()
        ),
    };
    let mut work = Realtime::new(setup)?;
    // On this thread, so that it takes its place among the frames in a log.
    tracing::info!("{job}");
    if let Priority::Fifo(p) = priority {
        // Only now, with the search's pool and the path writer started: they must not
        // inherit it. `run` has made sure it may (and said so when it may not).
        make_current_thread_fifo(p).context("SCHED_FIFO for the real-time thread")?;
    }
    let controls = watch.map(|w| w.controls);
    let mut records_dropped = 0;
    for mut captured in &channels.frames {
        if let Some(c) = &controls {
            press(c, &mut captured.inputs.buttons, &mut work);
        }
        let seq = captured.frame.seq;
        let collection = match &results {
            // Lock-step: the search asked for on the last frame is due now.
            Results::AsTheClockSays if clock.waits_for_search() => Collection::Given(work.due()),
            Results::AsTheClockSays => Collection::Ready,
            Results::AsLogged(taken) => {
                work.hold_due(&clock);
                Collection::Given(taken.get(&seq).and_then(|&searched| work.held(searched)))
            }
            Results::Late(frames) => {
                work.hold_due(&clock);
                Collection::Given(work.held_since(seq, *frames))
            }
        };
        let frame_in = clock.now();
        let answer = work.frame(&captured, collection, |drive| {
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
    let legs = work.legs();
    let (path, superseded, stopped) = work.finish()?;
    Ok(RealtimeRun {
        records_dropped,
        superseded,
        stopped,
        legs,
        path,
    })
}

/// A watcher's buttons held with the vehicle's; the emergency stop holds STOP while
/// repeating (while teaching it only holds the wheels, so the goal is not put where it
/// was pressed); PLAY takes the watcher's repeat count.
fn press(controls: &Controls, buttons: &mut Buttons, work: &mut Realtime) {
    let held = controls.buttons();
    let repeating = matches!(work.mode(), Mode::Repeating { .. });
    buttons.rec |= held.rec;
    buttons.stop |= held.stop || (controls.emergency() && repeating);
    buttons.play |= held.play;
    if buttons.play
        && let Some(legs) = controls.legs()
    {
        work.set_legs(legs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_search_is_a_whole_number_of_frames_rounded_up() {
        let at_70_hz = Duration::from_secs_f64(1.0 / 70.0);
        let frames = |ms| match Results::no_sooner_than(Duration::from_millis(ms), at_70_hz) {
            Results::Late(n) => Some(n),
            _ => None,
        };
        // The paper's 200 ms is 14 frames (the period rounded to whole nanoseconds makes
        // it 14.0000007); 50 ms is 3.5, so 4; none is none.
        assert_eq!(frames(200), Some(14));
        assert_eq!(frames(50), Some(4));
        assert_eq!(frames(0), None);
    }
}
