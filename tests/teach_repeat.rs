//! Teach and repeat on the threaded pipeline in simulation (`groundtrack::sim_run`): the
//! pilot teaches a route, then the vehicle repeats it by itself, localized by the tracker
//! and the absolute search, and the report is checked against issue 5's bounds (the
//! paper's figures for comparison). Run in release. The two longest runs — indoor for
//! 10.5 round trips and outdoor (240 m taught, 240 m repeated) — are `#[ignore]`d and run
//! by `.ci/run` explicitly.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack::report::Report;
use groundtrack::sim_run::{SimRun, simulate};
use groundtrack_registry::SearchConfig;
use groundtrack_vehicle::sim::{Scenario, SimConfig};

fn run(scenario: &str, legs: u32, search: SearchConfig) -> Report {
    let outcome = simulate(SimRun {
        scenario: Scenario::build(scenario, 1).unwrap(),
        config: SimConfig::default(),
        legs,
        path: None,
        save_path: None,
        search,
        search_threads: 2,
        texture: "procedural".into(),
    })
    .unwrap();
    let r = outcome.report;
    println!("{}", serde_json::to_string(&r).unwrap());
    r
}

/// The bounds every indoor run must meet (issue 5; paper: 20.3 / 4.4 mm, 0.69°, 0.63 mm).
fn assert_indoor(r: &Report) {
    let rp = &r.repeat;
    assert_eq!(r.stopped, None);
    assert_eq!(rp.completed_legs, rp.legs);
    assert_eq!(rp.gate_collisions, 0, "a pole was touched");
    let dev = rp.deviation_mm.unwrap();
    assert!(dev.max <= 10.0, "deviation max {:.2} mm", dev.max);
    assert!(dev.mean <= 2.0, "deviation mean {:.2} mm", dev.mean);
    let heading = rp.heading_deviation_deg.unwrap();
    assert!(heading.mean <= 0.5, "heading mean {:.2}°", heading.mean);
    assert!(
        rp.localization_error_mm.mean <= 0.5,
        "correction found, mean {:.2} mm",
        rp.localization_error_mm.mean
    );
    // The floor did not change: every search agrees, none wrongly.
    let a = &r.absolute_search;
    assert_eq!(a.rejected, 0);
    assert_eq!(a.false_accepted, 0);
    assert!(a.accepted >= u64::from(rp.legs) * r.teach.images as u64 * 9 / 10);
    assert_eq!(r.frames_dropped, 0);
    assert_eq!(r.records_dropped, 0);
}

/// One round trip indoor, and the deadlines: with the absolute search running, every frame
/// whose command was late was late while the machine itself had stopped running us.
#[test]
fn indoor_one_round_trip_within_bounds_and_deadlines() {
    let r = run("indoor", 2, SearchConfig::default());
    assert_indoor(&r);
    assert_eq!(
        r.frame_deadline_misses - r.frame_deadline_misses_in_machine_stalls,
        0,
        "frames late with the machine running: latency {:?}",
        r.latency_ms
    );
    assert!(r.latency_ms.p99 < 14.3);
    // Teaching: the registry's interval and the odometry's figures of issue 3.
    assert!((260..=275).contains(&r.teach.images), "{}", r.teach.images);
    assert!(r.teach.odometry_distance_error_pct.unwrap().abs() < 0.3);
    assert!(r.teach.odometry_heading_drift_deg_per_m.unwrap() < 0.2);
}

/// The paper's experiment: 10.5 round trips (21 legs) of the indoor course.
#[test]
#[ignore = "about two minutes; .ci/run runs it"]
fn indoor_ten_and_a_half_round_trips() {
    let r = run("indoor", 21, SearchConfig::default());
    assert_indoor(&r);
}

/// A carpet tile laid across the path after teaching: its quadrants disagree, so the
/// searches over it are rejected and the vehicle drives on by odometry.
#[test]
fn carpet_with_the_four_quadrant_rule_stays_on_the_path() {
    let r = run("carpet", 1, SearchConfig::default());
    assert_eq!(r.stopped, None);
    assert_eq!(r.repeat.completed_legs, 1);
    assert!(r.absolute_search.rejected >= 5, "{:?}", r.absolute_search);
    assert_eq!(r.absolute_search.false_accepted, 0);
    let dev = r.repeat.deviation_mm.unwrap();
    assert!(dev.max <= 10.0, "deviation max {:.2} mm", dev.max);
}

/// Without the rule, matches on the carpet are accepted and throw the vehicle off.
#[test]
fn carpet_without_the_four_quadrant_rule_does_not() {
    let search = SearchConfig {
        quadrant_rule: false,
        ..SearchConfig::default()
    };
    let r = run("carpet", 1, search);
    assert!(
        r.absolute_search.false_accepted >= 1,
        "{:?}",
        r.absolute_search
    );
    let off = r.repeat.deviation_mm.unwrap().max > 25.0;
    assert!(
        off || r.stopped.is_some(),
        "stayed on the path: {:?}",
        r.repeat.deviation_mm
    );
}

/// Outdoors the next day: duller light, leaves and dirt on the path.
#[test]
#[ignore = "about three minutes; .ci/run runs it"]
fn outdoor_after_a_brightness_change_and_leaves() {
    let r = run("outdoor", 1, SearchConfig::default());
    assert_eq!(r.stopped, None);
    assert_eq!(r.repeat.completed_legs, 1);
    let dev = r.repeat.deviation_mm.unwrap();
    assert!(dev.max <= 15.0, "deviation max {:.2} mm", dev.max);
    assert!(dev.mean <= 3.0, "deviation mean {:.2} mm", dev.mean);
    assert_eq!(r.absolute_search.false_accepted, 0);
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
    assert!(a.absolute_search.accepted > 100);
}
