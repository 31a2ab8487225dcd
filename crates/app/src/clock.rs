//! The pipeline's clock: how its threads keep time with one another, and where time comes
//! from. Everything that differs between the vehicle and the simulator is decided here.
//!
//! - **Live** (the vehicle, and the simulator paced in real time): the camera channel
//!   keeps only the newest frame (a stale one is taken back and counted as dropped), the
//!   real-time thread collects an absolute search's result on whatever frame it has
//!   arrived by and never waits for one, and the logger's image buffers are taken only
//!   when one is free (an image is left out rather than a frame delayed).
//! - **Lock-step** (the simulator as fast as it goes, replay): a frame is handed over only
//!   when the real-time thread takes it, a search result is due on the frame after the one
//!   searched and is waited for before that frame is taken in, and the logger is waited
//!   for. So a run is the same from its seed on any machine, however fast.
//!
//! The time itself (frame-in, command-out, the machine's stalls) is read from an injected
//! [`TimeSource`], as copper-rs's `RobotClock` does: the machine's monotonic clock, or in a
//! test a [`ManualTime`] that the test moves on itself. Why: decision 0009.

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TrySendError, select};

/// Where time comes from.
pub trait TimeSource: Send + Sync {
    /// Time since the source began; never goes backwards.
    fn now(&self) -> Duration;
}

/// The machine's monotonic clock, from when it was made.
#[derive(Debug)]
pub struct MonotonicTime {
    start: Instant,
}

impl MonotonicTime {
    /// Starts at zero now.
    pub fn new() -> MonotonicTime {
        MonotonicTime {
            start: Instant::now(),
        }
    }
}

impl Default for MonotonicTime {
    fn default() -> MonotonicTime {
        MonotonicTime::new()
    }
}

impl TimeSource for MonotonicTime {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }
}

/// Time that moves only when it is told to (tests).
#[derive(Debug, Default)]
pub struct ManualTime {
    ns: AtomicU64,
}

impl ManualTime {
    /// At zero.
    pub fn new() -> ManualTime {
        ManualTime::default()
    }

    /// Moves time on by `by`.
    pub fn advance(&self, by: Duration) {
        let ns = u64::try_from(by.as_nanos()).unwrap_or(u64::MAX);
        self.ns.fetch_add(ns, Ordering::SeqCst);
    }
}

impl TimeSource for ManualTime {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.ns.load(Ordering::SeqCst))
    }
}

/// How the threads keep time with one another (see the module's text).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// Nothing on the real-time path waits for anything but the next frame.
    Live,
    /// Every frame, search and log buffer in turn: reproducible from a seed.
    LockStep,
}

/// The pace and the time source: one per run, shared by its threads.
#[derive(Clone)]
pub struct Clock {
    pace: Pace,
    time: Arc<dyn TimeSource>,
}

impl fmt::Debug for Clock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Clock")
            .field("pace", &self.pace)
            .field("now", &self.now())
            .finish()
    }
}

/// What became of a frame offered to the real-time thread.
#[derive(Debug)]
pub enum HandOver<T> {
    /// It waits in the channel, or was taken.
    Sent,
    /// It waits in the channel; the stale one it replaced is given back.
    Replaced(T),
    /// The real-time thread has gone: the run is over.
    Ended,
}

impl Clock {
    /// Live, on the machine's monotonic clock.
    pub fn live() -> Clock {
        Clock::new(Pace::Live, Arc::new(MonotonicTime::new()))
    }

    /// Lock-step, on the machine's monotonic clock (for the latency figures only).
    pub fn lock_step() -> Clock {
        Clock::new(Pace::LockStep, Arc::new(MonotonicTime::new()))
    }

    /// `pace` on the time of `time`.
    pub fn new(pace: Pace, time: Arc<dyn TimeSource>) -> Clock {
        Clock { pace, time }
    }

    /// Live or lock-step.
    pub fn pace(&self) -> Pace {
        self.pace
    }

    /// The time now.
    pub fn now(&self) -> Duration {
        self.time.now()
    }

    /// The capacity of the camera's channel to the real-time thread: live the newest
    /// frame waits there; in lock-step a frame is handed over only when it is taken, so
    /// the simulated world renders exactly one frame past a job's last however the
    /// threads are scheduled, and the next job's frame numbers and noise stay the same.
    pub fn frame_queue(&self) -> usize {
        match self.pace {
            Pace::Live => 1,
            Pace::LockStep => 0,
        }
    }

    /// Offers `item` on `out` (made with [`Clock::frame_queue`]). Live, a frame still
    /// waiting there is taken back out through `drain` and replaced; in lock-step this
    /// waits until the real-time thread takes it, or until `ended` disconnects.
    pub fn hand_over<T>(
        &self,
        item: T,
        out: &Sender<T>,
        drain: &Receiver<T>,
        ended: &Receiver<()>,
    ) -> HandOver<T> {
        match self.pace {
            Pace::LockStep => select! {
                send(out, item) -> sent => match sent {
                    Ok(()) => HandOver::Sent,
                    Err(_) => HandOver::Ended,
                },
                recv(ended) -> _ => HandOver::Ended,
            },
            Pace::Live => {
                if ended.try_recv() == Err(crossbeam_channel::TryRecvError::Disconnected) {
                    return HandOver::Ended;
                }
                let item = match out.try_send(item) {
                    Ok(()) => return HandOver::Sent,
                    Err(TrySendError::Disconnected(_)) => return HandOver::Ended,
                    Err(TrySendError::Full(item)) => item,
                };
                // The real-time thread is behind: the newest frame replaces the old one.
                let stale = drain.try_recv().ok();
                match (out.try_send(item), stale) {
                    (Err(TrySendError::Disconnected(_)), _) => HandOver::Ended,
                    (_, Some(stale)) => HandOver::Replaced(stale),
                    // Taken meanwhile, or (it cannot be full: only this thread sends)
                    // sent now.
                    (_, None) => HandOver::Sent,
                }
            }
        }
    }

    /// Whether the real-time thread waits, before it takes a frame in, for the search
    /// asked for on the frame before (due then in lock-step); live it never waits and
    /// takes a result on the frame it has arrived by.
    pub fn waits_for_search(&self) -> bool {
        self.pace == Pace::LockStep
    }

    /// A buffer from `free`: in lock-step it waits for one (`None` only when no more will
    /// come), live it takes one only if one is there.
    pub fn take_buffer<T>(&self, free: &Receiver<T>) -> Option<T> {
        match self.pace {
            Pace::LockStep => free.recv().ok(),
            Pace::Live => free.try_recv().ok(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crossbeam_channel::bounded;

    #[test]
    fn manual_time_moves_only_when_told() {
        let time = Arc::new(ManualTime::new());
        let clock = Clock::new(Pace::Live, time.clone());
        assert_eq!(clock.now(), Duration::ZERO);
        time.advance(Duration::from_millis(20));
        assert_eq!(clock.now(), Duration::from_millis(20));
    }

    #[test]
    fn live_the_newest_frame_replaces_a_waiting_one() {
        let clock = Clock::live();
        let (out, drain) = bounded::<u32>(clock.frame_queue());
        let (ended_tx, ended) = bounded::<()>(0);
        assert!(matches!(
            clock.hand_over(1, &out, &drain, &ended),
            HandOver::Sent
        ));
        assert!(matches!(
            clock.hand_over(2, &out, &drain, &ended),
            HandOver::Replaced(1)
        ));
        assert_eq!(drain.try_recv(), Ok(2));
        drop(ended_tx);
        assert!(matches!(
            clock.hand_over(3, &out, &drain, &ended),
            HandOver::Ended
        ));
    }

    #[test]
    fn lock_step_waits_for_the_taker_or_the_end() {
        let clock = Clock::lock_step();
        let (out, drain) = bounded::<u32>(clock.frame_queue());
        let (ended_tx, ended) = bounded::<()>(0);
        let taker = std::thread::spawn(move || {
            let got = drain.recv().ok();
            drop(ended_tx);
            got
        });
        assert!(matches!(
            clock.hand_over(7, &out, &out_drain_dummy(), &ended),
            HandOver::Sent
        ));
        assert_eq!(taker.join().ok().flatten(), Some(7));
        assert!(matches!(
            clock.hand_over(8, &out, &out_drain_dummy(), &ended),
            HandOver::Ended
        ));
        let (free_tx, free) = bounded::<u32>(1);
        drop(free_tx);
        assert_eq!(clock.take_buffer(&free), None, "no more will come: no wait");
    }

    /// A drain that lock-step never reads.
    fn out_drain_dummy() -> Receiver<u32> {
        bounded(0).1
    }
}
