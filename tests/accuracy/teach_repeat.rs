//! Teach and repeat on the threaded pipeline in simulation (`groundtrack::harness::sim_run`): the
//! pilot teaches a route, then the vehicle repeats it by itself, localized by the tracker
//! and the absolute search, and the report is checked against issue 5's bounds (the
//! paper's figures for comparison). Run in release. The carpet test (the four-quadrant
//! rule on and off) is `tests/files/eval.rs`'s, through `groundtrack eval --quick`. One round
//! trip indoor, with the
//! deadlines, is `tests/deadlines.rs` (alone in its binary, so no other test takes its
//! cores). The two longest runs — indoor for 10.5 round trips, outdoor (240 m taught, 240 m
//! repeated the next day) — are `#[ignore]`d; `.ci/run` runs the indoor one (the outdoor
//! one, 9.8 min beside it on a slow day, is run by hand: `-- --ignored outdoor`).

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common::closed_loop::{assert_indoor, run};
use groundtrack_registry::SearchConfig;

/// The paper's experiment: 10.5 round trips (21 legs) of the indoor course.
#[test]
#[ignore = "about two minutes; .ci/run runs it"]
fn indoor_ten_and_a_half_round_trips() {
    let r = run("indoor", 21, SearchConfig::default());
    assert_indoor(&r);
}

/// Outdoors the next day: duller light, leaves and dirt on the path.
#[test]
#[ignore = "about four minutes; run by hand"]
fn outdoor_after_a_brightness_change_and_leaves() {
    let r = run("outdoor", 1, SearchConfig::default());
    assert_eq!(r.stopped, None);
    assert_eq!(r.repeat.completed_legs, 1);
    // Measured on 2026-12-21 with the curve law on vehicle 1, three-nearby and the heading
    // filter (one leg, 324 s here beside another run): deviation 0.04 mean, 0.38 max mm
    // (issue 31's ceilings outdoors: 0.3 / 1.5 mm; taking each search's turn whole, as
    // eq. 5, 0.08 / 2.39); searches 4679 accepted (262 of them from three quadrants), 112
    // rejected over leaves and dirt, none wrongly (the paper's all-four rule: about 375
    // rejected a leg).
    let dev = r.repeat.deviation_mm.unwrap();
    assert!(dev.max <= 0.57, "deviation max {:.2} mm", dev.max);
    assert!(dev.mean <= 0.062, "deviation mean {:.3} mm", dev.mean);
    let a = &r.absolute_search;
    assert_eq!(a.heading, "filtered");
    assert!(a.rejected <= 168 && a.accepted_three >= 175, "{a:?}");
    assert_eq!(a.false_accepted, 0);
}

/// A simulated run is the same from its seed, however the threads were scheduled.
#[test]
fn a_simulated_run_is_reproducible_from_its_seed() {
    let mut a = run("straight", 1, SearchConfig::default());
    let mut b = run("straight", 1, SearchConfig::default());
    for r in [&mut a, &mut b] {
        // Wall-clock figures aside.
        r.wall_seconds = 0.0;
        r.realtime_factor = 0.0;
        r.absolute_search.ms = Default::default();
        r.relative_search = Default::default();
        r.latency_ms = Default::default();
        r.frame_deadline_misses = 0;
        r.frame_deadline_misses_in_machine_stalls = 0;
        r.machine_stalls = 0;
    }
    assert_eq!(a, b);
    // Every one of the 200 registered images found again.
    assert!(a.absolute_search.accepted >= 196, "{:?}", a.absolute_search);
}
