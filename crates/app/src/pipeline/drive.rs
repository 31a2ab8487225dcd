//! The drive thread: hands each command to the drive (the serial link, or the simulated
//! vehicle) and measures frame-in → command-out, counting frames whose command went out
//! after the frame period.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use anyhow::Result;
use crossbeam_channel::Receiver;
use groundtrack_vehicle::DriveCommand;

use crate::clock::Clock;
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

/// Where commands go.
pub trait DriveLink: Send {
    /// Delivers the command for frame `seq` (`None`: leave the wheels to the RC).
    fn deliver(&mut self, seq: u64, command: Option<DriveCommand>) -> Result<()>;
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
}

impl LiveCounts {
    /// Commands later than their frame's deadline so far.
    pub fn late(&self) -> u64 {
        self.late.load(Ordering::Relaxed)
    }
}

/// Late frames whose times are kept (for telling the machine's stalls from ours).
const LATE_KEPT: usize = 4096;

/// Runs the drive until the real-time thread ends; command-out is read from `clock`.
pub fn run<D: DriveLink>(
    drive: &mut D,
    commands: &Receiver<Command>,
    deadline: Duration,
    clock: &Clock,
    live: &LiveCounts,
) -> Result<DriveStats> {
    let mut stats = DriveStats {
        late: Vec::with_capacity(LATE_KEPT),
        ..DriveStats::default()
    };
    for command in commands {
        drive.deliver(command.seq, command.drive)?;
        let out = clock.now();
        let latency = out.saturating_sub(command.frame_in);
        stats.latency.add(latency.as_secs_f64() * 1000.0);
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
