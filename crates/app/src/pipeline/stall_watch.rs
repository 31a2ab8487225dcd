//! Threads that notice when the machine itself stops running us: one on each CPU sleeps
//! two milliseconds at a time and records every wake-up that came far too late. On a virtual
//! machine the host takes the CPU away now and then (this one: 15–170 ms, about once a
//! second, with nothing else running); a frame whose command was late while that happened
//! missed its deadline because of the machine, not the pipeline, and the report counts the
//! two apart.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::Result;

use crate::priority::pin_current_thread;

/// A wake-up this much later than asked for counts as a stall.
const STALL: Duration = Duration::from_millis(5);

/// How often it wakes.
const TICK: Duration = Duration::from_millis(2);

/// Stalls kept (the first ones; a run long enough to see more still counts them).
const KEPT: usize = 100_000;

/// The running watch: one thread on each CPU, since the host may stop one CPU alone.
pub struct StallWatch {
    stop: Arc<AtomicBool>,
    handles: Vec<thread::JoinHandle<Stalls>>,
}

/// The stalls seen: the time from the last wake-up before each to the first after it.
#[derive(Clone, Debug, Default)]
pub struct Stalls {
    /// Windows, in order of their start.
    pub windows: Vec<(Instant, Instant)>,
    /// All stalls, also those not kept.
    pub count: u64,
}

impl Stalls {
    /// Whether the interval `from..to` overlaps a stall.
    pub fn overlaps(&self, from: Instant, to: Instant) -> bool {
        self.windows
            .iter()
            .any(|&(start, end)| start <= to && end >= from)
    }
}

impl StallWatch {
    /// Starts watching.
    pub fn start() -> Result<StallWatch> {
        let stop = Arc::new(AtomicBool::new(false));
        let cpus = thread::available_parallelism().map_or(1, |n| n.get());
        let handles = (0..cpus)
            .map(|cpu| {
                let flag = Arc::clone(&stop);
                super::spawn(&format!("stall-watch-{cpu}"), move || watch(cpu, &flag))
            })
            .collect::<Result<_>>()?;
        Ok(StallWatch { stop, handles })
    }

    /// Stops watching; the stalls seen.
    pub fn finish(self) -> Result<Stalls> {
        self.stop.store(true, Ordering::Relaxed);
        let mut all = Stalls::default();
        for handle in self.handles {
            let stalls = super::join(handle, "stall-watch")?;
            all.count += stalls.count;
            all.windows.extend(stalls.windows);
        }
        all.windows.sort_by_key(|&(start, _)| start);
        Ok(all)
    }
}

/// One CPU's watch.
fn watch(cpu: usize, stop: &AtomicBool) -> Stalls {
    pin_current_thread(cpu);
    let mut stalls = Stalls {
        windows: Vec::with_capacity(1024),
        count: 0,
    };
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        thread::sleep(TICK);
        let now = Instant::now();
        if now - last > TICK + STALL {
            stalls.count += 1;
            if stalls.windows.len() < KEPT {
                stalls.windows.push((last, now));
            }
        }
        last = now;
    }
    stalls
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_overlapping_a_stall_are_found() {
        let t = Instant::now();
        let ms = |n| t + Duration::from_millis(n);
        let stalls = Stalls {
            windows: vec![(ms(10), ms(40)), (ms(100), ms(120))],
            count: 2,
        };
        assert!(stalls.overlaps(ms(0), ms(15)));
        assert!(stalls.overlaps(ms(30), ms(50)));
        assert!(!stalls.overlaps(ms(41), ms(99)));
        assert!(stalls.overlaps(ms(110), ms(111)));
        assert!(!stalls.overlaps(ms(121), ms(200)));
    }
}
