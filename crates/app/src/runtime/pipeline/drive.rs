//! The drive thread: hands each command to the drive (the serial link, or the simulated
//! vehicle) and measures frame-in → command-out, counting frames whose command went out
//! after the frame period.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use anyhow::Result;
use crossbeam_channel::Receiver;
use groundtrack_vehicle::{Drive, DriveCommand};

use crate::clock::Clock;
use crate::runtime::watch::Controls;
use crate::stats::Histogram;

/// One frame's command.
#[derive(Clone, Copy, Debug)]
pub struct Command {
    /// The frame it answers.
    pub seq: u64,
    /// When the real-time thread took that frame, by the run's clock.
    pub frame_in: Duration,
    /// The command; `None` while a person drives.
    pub drive: Option<DriveCommand>,
}

/// Latency and deadlines.
#[derive(Clone, Debug, Default)]
pub struct DriveStats {
    /// Frame in → command out, ms.
    pub latency: Histogram,
    /// Commands that went out later than one frame period after their frame came in.
    pub deadline_misses: u64,
    /// When each of the first of them came in and went out, by the run's clock.
    pub late: Vec<(Duration, Duration)>,
}

/// What the drive thread counts as it goes, for whoever watches a run live (`run`'s
/// status line): shared, never waited on.
#[derive(Debug, Default)]
pub struct LiveCounts {
    late: AtomicU64,
    /// The last command's frame-in → command-out, ms, as f64 bits.
    last_latency: AtomicU64,
    dropped: AtomicU64,
}

impl LiveCounts {
    /// Commands later than their frame's deadline so far.
    pub fn late(&self) -> u64 {
        self.late.load(Ordering::Relaxed)
    }

    /// The last command's frame-in → command-out, ms.
    pub fn last_latency_ms(&self) -> f64 {
        f64::from_bits(self.last_latency.load(Ordering::Relaxed))
    }

    /// Frames the camera thread dropped so far (the real-time thread had not taken the
    /// one before).
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// One more frame dropped.
    pub(super) fn drop_one(&self) {
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }
}

/// Late frames whose times are kept (for telling the machine's stalls from ours).
const LATE_KEPT: usize = 4096;

/// Runs the drive until the real-time thread ends; command-out is read from `clock`. A
/// watcher's emergency stop (`controls`) turns every command into STOP while engaged.
pub fn run<D: Drive>(
    drive: &mut D,
    commands: &Receiver<Command>,
    deadline: Duration,
    clock: &Clock,
    live: &LiveCounts,
    controls: Option<&Controls>,
) -> Result<DriveStats> {
    let mut stats = DriveStats {
        late: Vec::with_capacity(LATE_KEPT),
        ..DriveStats::default()
    };
    for command in commands {
        let given = match controls {
            Some(c) => c.guard(command.drive),
            None => command.drive,
        };
        match given {
            Some(command) => drive.send(&command)?,
            None => drive.pass_through()?,
        }
        let out = clock.now();
        let latency = out.saturating_sub(command.frame_in);
        let ms = latency.as_secs_f64() * 1000.0;
        stats.latency.add(ms);
        live.last_latency.store(ms.to_bits(), Ordering::Relaxed);
        if latency > deadline {
            stats.deadline_misses += 1;
            live.late.fetch_add(1, Ordering::Relaxed);
            if stats.late.len() < LATE_KEPT {
                stats.late.push((command.frame_in, out));
            }
        }
    }
    Ok(stats)
}
