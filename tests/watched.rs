//! A window that stalls never delays a command: the simulated world in real time, taught
//! and repeated with a watch attached whose watcher took one snapshot and then hung (as a
//! window does while the desktop drags it, or a debugger holds it). Every snapshot after
//! it is skipped, not waited for; the frames' deadlines are kept as without a window.
//! Alone in its binary (its threads keep real time); run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::thread;
use std::time::Duration;

use common::P99_BOUND_MS;
use common::closed_loop::as_on_the_vehicle;
use groundtrack::clock::Clock;
use groundtrack::harness::sim_run::{SimRun, simulate};
use groundtrack::runtime::watch::{self, Latest};
use groundtrack_sim::{Route, Scenario, Segment, SimConfig};
use groundtrack_vehicle::Pose2;

/// The run's timing is this virtual machine's as much as ours: once in a CI run (on
/// 2026-12-22) one of 783 frames was 0.2 ms late outside the stalls the watch counts, with
/// 124 of them in the 12 s run (eight runs alone since, none late; 2–62 stalls in the four
/// that printed them). So a run wrong only in its time runs again, up to three times;
/// every other check fails at once.
#[test]
fn a_stalled_window_never_delays_a_command() {
    let mut late = String::new();
    for _ in 0..3 {
        match run_with_a_stalled_window() {
            Ok(()) => return,
            Err(why) => late = why,
        }
    }
    panic!("three runs late with the machine running; the last: {late}");
}

/// One run with a window that hangs after its first snapshot; `Err` when it was late with
/// the machine running, and only then.
fn run_with_a_stalled_window() -> Result<(), String> {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(1.0)]);
    let (watch, watcher) = watch::pair(3);
    let counts = watch.clone();
    // The window: one snapshot taken, then hung with it for the rest of the run.
    let window = thread::spawn(move || {
        loop {
            match watcher.latest() {
                Latest::New(held) => return (watcher, held),
                _ => thread::sleep(Duration::from_millis(5)),
            }
        }
    });
    let priority = as_on_the_vehicle();
    let outcome = simulate(SimRun {
        clock: Clock::live(),
        priority,
        watch: Some(watch),
        ..SimRun::new(scenario, SimConfig::default())
    })
    .unwrap();
    let (_hung, held) = window.join().unwrap();
    let r = outcome.report;
    let frames = r.frames;
    let skipped = counts.skipped();
    println!(
        "{priority:?}: {frames} frames, {skipped} snapshots skipped (the first held since frame \
         {}), latency {:?}, {} machine stalls, {} frames dropped ({} in them)",
        held.record.seq,
        r.latency_ms,
        r.machine_stalls,
        r.frames_dropped,
        r.frames_dropped_in_machine_stalls
    );
    assert_eq!(r.stopped, None);
    assert_eq!(r.repeat.completed_legs, 1);
    // Nothing waited for the window: every snapshot after the held one was skipped ...
    assert!(
        skipped + 4 >= frames / 3,
        "{skipped} of {frames} frames' snapshots skipped"
    );
    // ... and the frames went as they go without one (tests/live.rs: the same bounds).
    assert_eq!(
        r.frames_dropped - r.frames_dropped_in_machine_stalls,
        0,
        "dropped with the machine running"
    );
    assert_eq!(r.records_dropped, 0);
    let late = r.frame_deadline_misses - r.frame_deadline_misses_in_machine_stalls;
    if late > 0 || r.latency_ms.p99 > P99_BOUND_MS {
        return Err(format!("{late} frames late, latency {:?}", r.latency_ms));
    }
    Ok(())
}
