//! What the pipeline shows whoever watches it live (the debug UI), and what the watcher
//! may press. The real-time thread publishes a [`Snapshot`] every few frames into a
//! channel of one, taking a recycled buffer if the watcher has handed one back and
//! skipping the snapshot if not: it never waits for the watcher, however slow. The
//! watcher's buttons, emergency stop, repeat count and keyboard driving are atomics the
//! pipeline reads on each frame ([`Controls`]).
//!
//! This module is built without the `ui` feature too: it is plain channels and atomics,
//! and the benches and tests attach a watcher of their own.

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded};
use groundtrack_registry::{PATCH_PIXELS, SearchResult};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{Buttons, DriveCommand, Frame, RcChannels};

use crate::record::{FrameRecord, SearchRecord};

/// Snapshot buffers in circulation: one being drawn, one waiting, one being filled.
const BUFFERS: usize = 3;

/// Path poses a snapshot buffer has room for before it would allocate (205 m of path).
const POSES_RESERVED: usize = 4096;

/// What one job is, for the watcher's heading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// Recording a path.
    Teach,
    /// Repeating one.
    Repeat,
}

/// The latest absolute search, as the watcher draws it.
#[derive(Clone, Debug)]
pub struct SearchView {
    /// As recorded.
    pub record: SearchRecord,
    /// The quadrants' minima and the rest, when the search ran.
    pub result: Option<SearchResult>,
    /// What was found (44 × 44, half resolution): the registered image as taught, or the
    /// experience of it that matched (the record says which).
    pub registered: Vec<u8>,
    /// Where that was taken.
    pub registered_pose: ImagePose,
    /// The frame it was searched in (full resolution).
    pub searched: Frame,
}

/// One frame as the pipeline saw it, with what the watcher needs to draw it.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Counts the pipeline's jobs: a new number starts a new picture.
    pub job_number: u64,
    /// Teach or repeat.
    pub job: JobKind,
    /// Legs a repeat drives (from PLAY on, as the watcher may have set them).
    pub legs: u32,
    /// The camera's scale, mm per pixel.
    pub mm_per_px: f64,
    /// The frame.
    pub frame: Frame,
    /// What the real-time thread did with it.
    pub record: FrameRecord,
    /// Each tracking area's reference pixels (x, y), full-resolution pixels.
    pub reference: [Vec<(f32, f32)>; 2],
    /// The path's registered poses `path_from..` that earlier snapshots of this job did not
    /// carry (all of them in the job's first).
    pub path_from: usize,
    /// See `path_from`.
    pub path_poses: Vec<ImagePose>,
    /// The latest search collected in this job, if any.
    pub search: Option<SearchView>,
    /// The frame-in → command-out latency of the last command out, ms.
    pub latency_ms: f64,
    /// Commands late so far, in this process.
    pub late: u64,
    /// Frames the camera dropped so far, in this process.
    pub dropped: u64,
    /// Snapshots the watcher was too slow for, so far.
    pub skipped: u64,
}

impl Snapshot {
    fn empty() -> Snapshot {
        Snapshot {
            job_number: 0,
            job: JobKind::Teach,
            legs: 1,
            mm_per_px: 1.0,
            frame: Frame::new(0, 0),
            record: FrameRecord::blank(),
            reference: [Vec::with_capacity(512), Vec::with_capacity(512)],
            path_from: 0,
            path_poses: Vec::with_capacity(POSES_RESERVED),
            search: None,
            latency_ms: 0.0,
            late: 0,
            dropped: 0,
            skipped: 0,
        }
    }
}

/// What the watcher presses. Read by the pipeline on every frame, written by the watcher
/// whenever; nothing waits on either side.
#[derive(Debug)]
pub struct Controls {
    /// REC, STOP, PLAY held: bits 0, 1, 2.
    buttons: AtomicU8,
    /// The emergency stop: latched until released.
    emergency: AtomicBool,
    /// Legs to repeat from the next PLAY (0: as the job was set up).
    legs: AtomicU32,
    /// Keyboard driving (simulation): front, rear, throttle and a valid bit.
    hand: AtomicU32,
    /// The window has closed: sources that can end (simulation, replay) end.
    closed: AtomicBool,
    /// Replay: held between frames.
    paused: AtomicBool,
    /// Replay: frames to take while paused.
    steps: AtomicU32,
    /// Replay: hundredths of real time (0: as fast as it goes).
    speed_percent: AtomicU32,
    /// Why the run ended, when it failed (for the window to say; never on the frame path).
    failed: Mutex<Option<String>>,
}

impl Default for Controls {
    fn default() -> Controls {
        Controls {
            buttons: AtomicU8::new(0),
            emergency: AtomicBool::new(false),
            legs: AtomicU32::new(0),
            hand: AtomicU32::new(0),
            closed: AtomicBool::new(false),
            paused: AtomicBool::new(false),
            steps: AtomicU32::new(0),
            speed_percent: AtomicU32::new(100),
            failed: Mutex::new(None),
        }
    }
}

impl Controls {
    /// Holds (or releases) the buttons.
    pub fn hold(&self, buttons: Buttons) {
        let bits =
            u8::from(buttons.rec) | u8::from(buttons.stop) << 1 | u8::from(buttons.play) << 2;
        self.buttons.store(bits, Ordering::Relaxed);
    }

    /// The buttons held.
    pub fn buttons(&self) -> Buttons {
        let bits = self.buttons.load(Ordering::Relaxed);
        Buttons {
            rec: bits & 1 != 0,
            stop: bits & 2 != 0,
            play: bits & 4 != 0,
        }
    }

    /// Engages (or releases) the emergency stop.
    pub fn set_emergency(&self, on: bool) {
        self.emergency.store(on, Ordering::Relaxed);
    }

    /// Whether the emergency stop is engaged.
    pub fn emergency(&self) -> bool {
        self.emergency.load(Ordering::Relaxed)
    }

    /// Legs the next PLAY repeats.
    pub fn set_legs(&self, legs: u32) {
        self.legs.store(legs, Ordering::Relaxed);
    }

    /// Legs the next PLAY repeats, if the watcher has chosen.
    pub fn legs(&self) -> Option<std::num::NonZeroU32> {
        std::num::NonZeroU32::new(self.legs.load(Ordering::Relaxed))
    }

    /// Drives by hand (`None`: hands off).
    pub fn set_hand(&self, rc: Option<RcChannels>) {
        let packed = rc.map_or(0, |rc| {
            1 << 24
                | u32::from(rc.steer_front as u8) << 16
                | u32::from(rc.steer_rear as u8) << 8
                | u32::from(rc.throttle as u8)
        });
        self.hand.store(packed, Ordering::Relaxed);
    }

    /// The hand's driving, if it drives.
    pub fn hand(&self) -> Option<RcChannels> {
        let packed = self.hand.load(Ordering::Relaxed);
        (packed >> 24 != 0).then_some(RcChannels {
            steer_front: (packed >> 16) as u8 as i8,
            steer_rear: (packed >> 8) as u8 as i8,
            throttle: packed as u8 as i8,
        })
    }

    /// The window has closed.
    pub fn close(&self) {
        self.closed.store(true, Ordering::Relaxed);
    }

    /// Whether the window has closed.
    pub fn closed(&self) -> bool {
        self.closed.load(Ordering::Relaxed)
    }

    /// Replay: holds (or lets go) between frames.
    pub fn set_paused(&self, paused: bool) {
        self.paused.store(paused, Ordering::Relaxed);
    }

    /// Replay: whether it is held.
    pub fn paused(&self) -> bool {
        self.paused.load(Ordering::Relaxed)
    }

    /// Replay: one more frame while paused.
    pub fn step(&self) {
        self.steps.fetch_add(1, Ordering::Relaxed);
    }

    /// Replay: takes one step asked for, if there is one.
    pub fn take_step(&self) -> bool {
        self.steps
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1))
            .is_ok()
    }

    /// Replay: the speed in percent of real time (0: as fast as it goes).
    pub fn set_speed_percent(&self, percent: u32) {
        self.speed_percent.store(percent, Ordering::Relaxed);
    }

    /// See [`Controls::set_speed_percent`].
    pub fn speed_percent(&self) -> u32 {
        self.speed_percent.load(Ordering::Relaxed)
    }

    /// The run failed, and why (said in the window).
    pub fn set_failed(&self, why: String) {
        if let Ok(mut failed) = self.failed.lock() {
            *failed = Some(why);
        }
    }

    /// Why the run failed, if it did.
    pub fn failed(&self) -> Option<String> {
        self.failed.lock().ok().and_then(|f| f.clone())
    }

    /// What the drive is given: the pipeline's command, or STOP while the emergency stop
    /// is engaged (also while a person drives).
    pub fn guard(&self, command: Option<DriveCommand>) -> Option<DriveCommand> {
        if self.emergency() {
            Some(DriveCommand::STOP)
        } else {
            command
        }
    }
}

/// The pipeline's end: cloned into each job's setup.
#[derive(Clone, Debug)]
pub struct Watch {
    /// Publish every this many frames.
    pub every: u64,
    out: Sender<Box<Snapshot>>,
    free: Receiver<Box<Snapshot>>,
    refused: Sender<Box<Snapshot>>,
    /// What the watcher presses.
    pub controls: Arc<Controls>,
    jobs: Arc<AtomicU64>,
    skipped: Arc<AtomicU64>,
}

/// The watcher's end.
pub struct Watcher {
    snapshots: Receiver<Box<Snapshot>>,
    free: Sender<Box<Snapshot>>,
    /// What the watcher presses.
    pub controls: Arc<Controls>,
}

/// A watch publishing every `every`th frame, and its watcher. The buffers take their
/// size from the first frames they hold.
pub fn pair(every: u64) -> (Watch, Watcher) {
    let (out, snapshots) = bounded(1);
    let (free_tx, free) = bounded(BUFFERS);
    for _ in 0..BUFFERS {
        // Room for all: cannot fail.
        let _ = free_tx.try_send(Box::new(Snapshot::empty()));
    }
    let controls = Arc::new(Controls::default());
    let watch = Watch {
        every: every.max(1),
        out,
        free,
        refused: free_tx.clone(),
        controls: controls.clone(),
        jobs: Arc::default(),
        skipped: Arc::default(),
    };
    let watcher = Watcher {
        snapshots,
        free: free_tx,
        controls,
    };
    (watch, watcher)
}

impl Watch {
    /// Numbers a new job.
    pub fn next_job(&self) -> u64 {
        self.jobs.fetch_add(1, Ordering::Relaxed) + 1
    }

    /// Snapshots the watcher was too slow for, so far.
    pub fn skipped(&self) -> u64 {
        self.skipped.load(Ordering::Relaxed)
    }

    /// A buffer to fill, if the watcher has handed one back; counts a skip if not.
    pub fn buffer(&self) -> Option<Box<Snapshot>> {
        match self.free.try_recv() {
            Ok(buffer) => Some(buffer),
            Err(_) => {
                self.skipped.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// Hands a filled buffer on: true when the watcher will get it (false: it has not taken
    /// the one before; this one goes back among the free, counted as skipped).
    pub fn publish(&self, mut snapshot: Box<Snapshot>) -> bool {
        snapshot.skipped = self.skipped.load(Ordering::Relaxed);
        match self.out.try_send(snapshot) {
            Ok(()) => true,
            Err(e) => {
                self.skipped.fetch_add(1, Ordering::Relaxed);
                // Back among the free ones (room: it came from there).
                let _ = self.refused.try_send(e.into_inner());
                false
            }
        }
    }
}

/// What the watcher got: the latest snapshot, or why not.
#[derive(Debug)]
pub enum Latest {
    /// A new one.
    New(Box<Snapshot>),
    /// Nothing since the last.
    Nothing,
    /// The pipeline is gone.
    Ended,
}

impl Watcher {
    /// The newest snapshot, without waiting.
    pub fn latest(&self) -> Latest {
        match self.snapshots.try_recv() {
            Ok(s) => Latest::New(s),
            Err(TryRecvError::Empty) => Latest::Nothing,
            Err(TryRecvError::Disconnected) => Latest::Ended,
        }
    }

    /// Hands a drawn snapshot's buffer back for the next.
    pub fn recycle(&self, snapshot: Box<Snapshot>) {
        let _ = self.free.try_send(snapshot);
    }
}

/// Copies `src` into `dst` without allocating when the sizes agree.
pub(crate) fn copy_frame(dst: &mut Frame, src: &Frame) {
    dst.width = src.width;
    dst.height = src.height;
    dst.stride = src.stride;
    dst.seq = src.seq;
    dst.timestamp_ns = src.timestamp_ns;
    dst.data.clear();
    dst.data.extend_from_slice(&src.data);
}

/// A registered image's pixels into `dst`.
pub(crate) fn copy_patch(dst: &mut Vec<u8>, src: &[u8; PATCH_PIXELS]) {
    dst.clear();
    dst.extend_from_slice(src);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offer(watch: &Watch) -> bool {
        match watch.buffer() {
            Some(s) => watch.publish(s),
            None => false,
        }
    }

    #[test]
    fn a_watcher_that_takes_nothing_is_skipped_never_waited_for() {
        let (watch, watcher) = pair(1);
        assert!(offer(&watch), "the first goes through");
        for _ in 0..10_000 {
            assert!(!offer(&watch));
        }
        assert_eq!(watch.skipped(), 10_000);
        // Taken and handed back: the next goes through, and no buffer was lost.
        let Latest::New(s) = watcher.latest() else {
            panic!("the first snapshot")
        };
        watcher.recycle(s);
        assert!(offer(&watch));
        let mut held = Vec::new();
        while let Latest::New(s) = watcher.latest() {
            held.push(s);
            offer(&watch);
        }
        // Held by a watcher that never hands them back: all of them, none made anew.
        assert_eq!(held.len(), BUFFERS);
        assert!(!offer(&watch));
    }

    #[test]
    fn the_controls_read_back_what_was_set() {
        let c = Controls::default();
        let rc = RcChannels {
            steer_front: -60,
            steer_rear: 60,
            throttle: -45,
        };
        c.set_hand(Some(rc));
        assert_eq!(c.hand(), Some(rc));
        c.set_hand(None);
        assert_eq!(c.hand(), None);
        let b = Buttons {
            rec: false,
            stop: true,
            play: true,
        };
        c.hold(b);
        assert_eq!(c.buttons(), b);
        assert_eq!(c.guard(None), None);
        c.set_emergency(true);
        assert_eq!(c.guard(None), Some(DriveCommand::STOP));
        c.step();
        assert!(c.take_step() && !c.take_step());
    }
}
