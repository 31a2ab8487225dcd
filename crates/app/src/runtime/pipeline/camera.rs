//! The camera thread: takes frames from a [`Camera`], and the [`Inputs`] seen with each from
//! the same source, into recycled buffers and hands them to the real-time thread as the
//! clock says (`Clock::hand_over`): live, the channel keeps only the newest frame (an old
//! one is dropped and counted); in lock-step every frame is delivered. The gaps in the
//! source's sequence numbers are counted too: frames the camera itself dropped.

use std::time::Duration;

use anyhow::Result;
use crossbeam_channel::{Receiver, Sender};
use groundtrack_vehicle::Truth;
use groundtrack_vehicle::{Camera, Capture, Frame, InputState, Inputs};

use super::LiveCounts;
use crate::clock::{Clock, HandOver};
use crate::priority::{BACKGROUND_NICE, lower_current_thread};

/// A frame with what was seen with it.
#[derive(Debug)]
pub struct Captured {
    /// The image, its sequence number and timestamp.
    pub frame: Frame,
    /// The buttons and RC at the same moment.
    pub inputs: InputState,
    /// In simulation: where the camera truly was.
    pub truth: Option<Truth>,
}

/// Frames handed on and frames dropped because the real-time thread had not taken the
/// one before.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CameraStats {
    /// Frames taken.
    pub frames: u64,
    /// Frames replaced by a newer one before they were processed.
    pub dropped: u64,
    /// For the first of them: from when each was handed over to when it was replaced, by
    /// the run's clock (for telling the machine's stalls from ours, as for late commands).
    pub dropped_waiting: Vec<(Duration, Duration)>,
    /// Frames the source never gave: the gaps in its sequence numbers (a camera that
    /// dropped them before they reached us).
    pub missing: u64,
}

/// Dropped frames whose times are kept.
const DROPS_KEPT: usize = 4096;

/// The camera thread's ends of its channels.
pub struct CameraChannels {
    /// Frames out, of the clock's `frame_queue` capacity.
    pub out: Sender<Captured>,
    /// The receiving end of `out`, for dropping the stale frame live.
    pub drain: Receiver<Captured>,
    /// Buffers back from the real-time thread.
    pub free: Receiver<Frame>,
    /// Never sent on: disconnected when the real-time thread ends.
    pub ended: Receiver<()>,
}

/// Runs the camera until the source ends or the real-time thread goes away; `clock` says
/// how each frame is handed over.
pub fn run<S: Camera + Inputs + Send>(
    source: &mut S,
    channels: &CameraChannels,
    clock: &Clock,
    live: &LiveCounts,
) -> Result<CameraStats> {
    if !source.simulated() {
        return take_frames(source, channels, clock, live);
    }
    lower_current_thread(BACKGROUND_NICE);
    // The simulated camera renders each frame's rows in parallel on the current rayon pool:
    // a pool of the world's own (a thread a core, as rayon counts them), below the
    // real-time thread like this one.
    let pool = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("world-{i}"))
        .start_handler(|_| {
            lower_current_thread(BACKGROUND_NICE);
        })
        .build();
    match pool {
        Ok(pool) => pool.install(|| take_frames(source, channels, clock, live)),
        // Without threads to spare the world renders on this one.
        Err(_) => take_frames(source, channels, clock, live),
    }
}

/// [`run`]'s loop.
fn take_frames<S: Camera + Inputs + Send>(
    source: &mut S,
    channels: &CameraChannels,
    clock: &Clock,
    live: &LiveCounts,
) -> Result<CameraStats> {
    let CameraChannels {
        out,
        drain,
        free,
        ended,
    } = channels;
    let (width, height) = (source.width(), source.height());
    let mut stats = CameraStats::default();
    let mut spare: Option<Frame> = None;
    let mut last_seq: Option<u64> = None;
    let mut handed_over = clock.now();
    loop {
        // Buffers come back from the real-time thread (or from a dropped frame): a new
        // one is made only while the pipeline fills.
        let mut frame = spare
            .take()
            .or_else(|| free.try_recv().ok())
            .unwrap_or_else(|| Frame::new(width, height));
        if source.capture(&mut frame)? == Capture::Ended {
            return Ok(stats);
        }
        // The buttons and RC of the frame's moment, and in simulation its truth.
        let inputs = source.poll()?;
        let truth = source.truth();
        stats.frames += 1;
        if let Some(last) = last_seq {
            stats.missing += frame.seq.saturating_sub(last).saturating_sub(1);
        }
        last_seq = Some(frame.seq);
        let captured = Captured {
            frame,
            inputs,
            truth,
        };
        let outcome = clock.hand_over(captured, out, drain, ended);
        let now = clock.now();
        match outcome {
            HandOver::Sent => {}
            HandOver::Replaced(stale) => {
                stats.dropped += 1;
                if stats.dropped_waiting.len() < DROPS_KEPT {
                    stats.dropped_waiting.push((handed_over, now));
                }
                live.drop_one();
                spare = Some(stale.frame);
            }
            HandOver::Ended => return Ok(stats),
        }
        handed_over = now;
    }
}
