//! Frame in → command out: the real-time thread's work on one frame (`pipeline::Realtime`:
//! the relative search, the absolute search's request and collection, control, the
//! frame's record) on 512 × 480 frames of a simulated repeat (1 m straight, wood grain,
//! realistic camera), live — the absolute search running on its own pool beside it, its
//! results collected when they are ready. The frames follow one another without waiting
//! for the frame period, so a search (one every 5 cm) runs beside most frames: harder
//! than on the vehicle, where it runs beside one frame in two. Budget: p99 ≤ 1 ms (docs/method.md §8), goal 0.5 ms. The
//! frames are logged once by a simulated teach and repeat and read back from the log; the
//! bench prints the p99 of the frames it timed beside criterion's median.
//!
//! The second case has the debug window's watch attached (`--ui`): a snapshot every third
//! frame, taken by a consumer thread that holds each for a window's frame (16 ms) — the
//! frame path must give the same figures.

use std::num::NonZeroU32;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use groundtrack::clock::Clock;
use groundtrack::files::mcap_log::stream_frames;
use groundtrack::files::output_file::Overwrite;
use groundtrack::harness::sim_run::{SimRun, simulate_logged};
use groundtrack::relative_search::RelativeSearch;
use groundtrack::runtime::pipeline::{Captured, Collection, End, Job, Realtime, Setup};
use groundtrack::runtime::watch::{Latest, Watch, Watcher, pair};
use groundtrack_registry::{SearchConfig, TaughtPath};
use groundtrack_sim::{Route, Scenario, Segment, SimConfig};
use groundtrack_vehicle::{Frame, Pose2};

/// The taught path and the repeat's frames, from a logged simulated run.
fn repeat_frames() -> (TaughtPath, Frame, Vec<Captured>) {
    let mut scenario = Scenario::build("straight", 1).expect("scenario");
    scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(1.0)]);
    let config = SimConfig::default();
    let flat_field = config.camera.flat_field(200.0);
    let file = std::env::temp_dir().join(format!("frame-path-{}.mcap", std::process::id()));
    let run = SimRun::new(scenario, config);
    let (outcome, _) =
        simulate_logged(run, &file, Overwrite::Replace, 1, None).expect("simulated run");
    let bytes = std::fs::read(&file).expect("log read");
    let _ = std::fs::remove_file(&file);
    let mut frames = Vec::new();
    stream_frames(&bytes, |f| {
        if f.run == 1 {
            frames.push(Captured {
                frame: f.frame,
                inputs: f.inputs,
                truth: None,
            });
        }
        true
    })
    .expect("frames");
    (outcome.path, flat_field, frames)
}

fn setup(path: &TaughtPath, flat_field: &Frame, period: Duration, watch: Option<Watch>) -> Setup {
    Setup {
        job: Job::Repeat {
            path: path.clone(),
            legs: NonZeroU32::MIN,
            from: End::Start,
            learn: None,
        },
        clock: Clock::live(),
        flat_field: flat_field.clone(),
        search: SearchConfig::default(),
        search_threads: 2,
        relative: RelativeSearch::Ours,
        frame_period: period,
        frame_limit: u64::MAX,
        log: None,
        control: Default::default(),
        priority: Default::default(),
        live: Default::default(),
        results: Default::default(),
        watch,
    }
}

/// A window that takes the newest snapshot and draws it for 16 ms, until told to stop.
fn window(watcher: Watcher, stop: Arc<AtomicBool>) -> thread::JoinHandle<u64> {
    thread::spawn(move || {
        let mut shown = 0;
        while !stop.load(Ordering::Relaxed) {
            match watcher.latest() {
                Latest::New(s) => {
                    thread::sleep(Duration::from_millis(16));
                    watcher.recycle(s);
                    shown += 1;
                }
                Latest::Nothing => thread::sleep(Duration::from_millis(1)),
                Latest::Ended => break,
            }
        }
        shown
    })
}

fn frame_path(c: &mut Criterion) {
    let (path, flat_field, frames) = repeat_frames();
    let period = Duration::from_secs_f64(1.0 / 70.0);
    let mut group = c.benchmark_group("frame_path");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10));
    for watched in [false, true] {
        let (watch, stop, consumer) = if watched {
            let (watch, watcher) = pair(3);
            let stop = Arc::new(AtomicBool::new(false));
            let consumer = window(watcher, stop.clone());
            (Some(watch), Some(stop), Some(consumer))
        } else {
            (None, None, None)
        };
        let name = if watched {
            "frame in to command out, search beside it, a window watching"
        } else {
            "frame in to command out, search beside it"
        };
        let mut times: Vec<Duration> = Vec::new();
        let mut whole: Vec<Duration> = Vec::new();
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let new = || Realtime::new(setup(&path, &flat_field, period, watch.clone()));
                let mut total = Duration::ZERO;
                let mut work = new().expect("setup");
                let mut at = 0;
                for _ in 0..iters {
                    if at == frames.len() {
                        // The leg again from its start (not timed).
                        work = new().expect("setup");
                        at = 0;
                    }
                    let started = Instant::now();
                    let mut out = Duration::ZERO;
                    let answer = work
                        .frame(&frames[at], Collection::Ready, |drive| {
                            std::hint::black_box(drive);
                            out = started.elapsed();
                            Ok(())
                        })
                        .expect("frame");
                    std::hint::black_box(answer.record);
                    whole.push(started.elapsed());
                    total += out;
                    times.push(out);
                    at += 1;
                }
                total
            });
        });
        let shown = match (stop, consumer) {
            (Some(stop), Some(consumer)) => {
                stop.store(true, Ordering::Relaxed);
                format!(", {} snapshots shown", consumer.join().expect("window"))
            }
            _ => String::new(),
        };
        let p = |t: &mut Vec<Duration>, q: f64| {
            t.sort();
            t[((t.len() - 1) as f64 * q) as usize].as_secs_f64() * 1e3
        };
        println!(
            "frame_path{}: {} frames timed: median {:.3} ms, p99 {:.3} ms, max {:.3} ms \
             (budget p99 1 ms); the whole frame p99 {:.3} ms{shown}",
            if watched { " (watched)" } else { "" },
            times.len(),
            p(&mut times, 0.5),
            p(&mut times, 0.99),
            p(&mut times, 1.0),
            p(&mut whole, 0.99),
        );
    }
    group.finish();
}

criterion_group!(benches, frame_path);
criterion_main!(benches);
