//! Threads that notice when the machine itself stops running us: one on each CPU sleeps
//! two milliseconds at a time and records the stretches in which its wake-ups came too
//! late by 5 ms in all. On a virtual machine the host takes the CPU away now and then
//! (this one: 15–170 ms, about once a second, with nothing else running, and at times in
//! bursts of a few milliseconds, each shorter than a stall but adding up to one); a frame
//! whose command was late while that happened missed its deadline because of the machine,
//! not the pipeline, and the report counts the two apart. Our own threads cannot delay a
//! watcher that long: it runs at the real-time thread's priority and, waking, preempts them.
//! Why the misses are counted apart: decision 0010.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::Result;

use crate::clock::Clock;
use crate::priority::pin_current_thread;

/// Late wake-ups in a row adding up to this much lateness count as a stall.
const STALL: Duration = Duration::from_millis(5);

/// A wake-up later than this continues a stretch of late ones; one on time ends it.
const LATE: Duration = Duration::from_millis(1);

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
/// Lateness is measured on the machine's own clock (it is the machine that stalls); the
/// windows are stamped with the run's clock, the time the deadlines are measured in.
#[derive(Clone, Debug, Default)]
pub struct Stalls {
    /// Windows, in order of their start.
    pub windows: Vec<(Duration, Duration)>,
    /// All stalls, also those not kept.
    pub count: u64,
}

impl Stalls {
    /// Whether the interval `from..to` overlaps a stall.
    pub fn overlaps(&self, from: Duration, to: Duration) -> bool {
        self.windows
            .iter()
            .any(|&(start, end)| start <= to && end >= from)
    }
}

impl StallWatch {
    /// Starts watching, on `clock`'s time.
    pub fn start(clock: &Clock) -> Result<StallWatch> {
        let stop = Arc::new(AtomicBool::new(false));
        let cpus = thread::available_parallelism().map_or(1, |n| n.get());
        let handles = (0..cpus)
            .map(|cpu| {
                let flag = Arc::clone(&stop);
                let clock = clock.clone();
                super::spawn(&format!("stall-watch-{cpu}"), move || {
                    watch(cpu, &flag, &clock)
                })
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
fn watch(cpu: usize, stop: &AtomicBool, clock: &Clock) -> Stalls {
    pin_current_thread(cpu);
    let mut stalls = Stalls {
        windows: Vec::with_capacity(1024),
        count: 0,
    };
    let mut detector = Detector::default();
    let stamp = || Stamp {
        machine: Instant::now(),
        run: clock.now(),
    };
    let mut last = stamp();
    while !stop.load(Ordering::Relaxed) {
        thread::sleep(TICK);
        let now = stamp();
        if let Some(window) = detector.wake(last, now) {
            stalls.add(window);
        }
        last = now;
    }
    if let Some(window) = detector.end() {
        stalls.add(window);
    }
    stalls
}

impl Stalls {
    fn add(&mut self, window: (Duration, Duration)) {
        self.count += 1;
        if self.windows.len() < KEPT {
            self.windows.push(window);
        }
    }
}

/// A wake-up's time on the machine's clock and on the run's.
#[derive(Clone, Copy)]
struct Stamp {
    machine: Instant,
    run: Duration,
}

/// Sums the lateness of consecutive late wake-ups.
#[derive(Default)]
struct Detector {
    /// The open stretch: when it began and ended (the run's clock), its lateness so far.
    open: Option<(Duration, Duration, Duration)>,
}

impl Detector {
    /// A wake-up at `now` after one at `last`; a stall when it ended one.
    fn wake(&mut self, last: Stamp, now: Stamp) -> Option<(Duration, Duration)> {
        let late = (now.machine - last.machine).saturating_sub(TICK);
        if late > LATE {
            let (_, end, sum) = self.open.get_or_insert((last.run, now.run, Duration::ZERO));
            *end = now.run;
            *sum += late;
            return None;
        }
        self.end()
    }

    /// Ends the open stretch; a stall when its lateness added up to one.
    fn end(&mut self) -> Option<(Duration, Duration)> {
        let (start, end, sum) = self.open.take()?;
        (sum >= STALL).then_some((start, end))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_overlapping_a_stall_are_found() {
        let t = Duration::from_secs(3);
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

    /// Wake-ups at these times (ms) after a start; the stalls found, as (from, to) ms.
    fn stalls_of(wakes: &[u64]) -> Vec<(u64, u64)> {
        let (start, t) = (Instant::now(), Duration::from_secs(3));
        let ms = |n| Stamp {
            machine: start + Duration::from_millis(n),
            run: t + Duration::from_millis(n),
        };
        let mut detector = Detector::default();
        let mut found: Vec<_> = wakes
            .windows(2)
            .filter_map(|w| detector.wake(ms(w[0]), ms(w[1])))
            .collect();
        found.extend(detector.end());
        found
            .iter()
            .map(|&(a, b)| ((a - t).as_millis() as u64, (b - t).as_millis() as u64))
            .collect()
    }

    #[test]
    fn one_long_late_wake_up_or_a_burst_of_short_ones_is_a_stall() {
        // On time, every 2 ms: nothing.
        assert_eq!(stalls_of(&[0, 2, 4, 6, 8]), vec![]);
        // 2 ms late once (the scheduler): nothing.
        assert_eq!(stalls_of(&[0, 2, 6, 8, 10]), vec![]);
        // 18 ms late at once.
        assert_eq!(stalls_of(&[0, 2, 22, 24]), vec![(2, 22)]);
        // Three wake-ups 3.x ms late in a row add up to more than 5 ms.
        assert_eq!(stalls_of(&[0, 2, 7, 12, 17, 19, 21]), vec![(2, 17)]);
        // ... and at the end of the watch too.
        assert_eq!(stalls_of(&[0, 2, 7, 12]), vec![(2, 12)]);
    }
}
