//! Closed-loop simulation runs for the whole-system tests: one teach-and-repeat on the
//! pipeline, its report printed as one JSON line, and the bounds every indoor run meets.

use std::num::NonZeroU32;

use groundtrack::harness::sim_run::{SimRun, simulate};
use groundtrack::priority::{self, Priority};
use groundtrack::report::Report;
use groundtrack_registry::SearchConfig;
use groundtrack_sim::{Scenario, SimConfig, VehicleModel, VehicleParams};

/// Teaches `scenario` (seed 1) with the imperfect vehicle 1 (docs/vehicle.md), as `sim`
/// does by default, and repeats `legs` legs; prints the report.
pub fn run(scenario: &str, legs: u32, search: SearchConfig) -> Report {
    let config = SimConfig {
        vehicle: VehicleParams::of(VehicleModel::Imperfect { seed: 1 }),
        ..SimConfig::default()
    };
    let outcome = simulate(SimRun {
        legs: NonZeroU32::new(legs).unwrap(),
        search,
        ..SimRun::new(Scenario::build(scenario, 1).unwrap(), config)
    })
    .unwrap();
    let r = outcome.report;
    println!("{}", serde_json::to_string(&r).unwrap());
    r
}

/// The bounds every indoor run must meet: just above what two and 10.5 round trips measure
/// on vehicle 1 with the curve law and the heading filter (deviation 0.05 mean, 0.24 max
/// mm; heading 0.05°; correction found 0.11–0.13 mm mean; true error after it 0.03 mm),
/// inside issue 31's ceilings (0.5 / 2.0 mm, 0.1°) and the paper's 4.4 / 20.3 mm, 0.69°,
/// 0.63 mm. (Taking each search's turn whole: 0.06–0.07 / 0.32–0.35 mm, 0.04°; the paper's
/// law on the ideal vehicle 1.41–1.42 / 3.39–3.44 mm, 0.26°; the curve law before its
/// camera term was mended 0.12 / 0.46–0.52 mm.)
pub fn assert_indoor(r: &Report) {
    let rp = &r.repeat;
    assert_eq!(r.stopped, None);
    assert_eq!(rp.completed_legs, rp.legs);
    assert_eq!(rp.gate_collisions, 0, "a pole was touched");
    let dev = rp.deviation_mm.unwrap();
    assert!(dev.max <= 0.36, "deviation max {:.2} mm", dev.max);
    assert!(dev.mean <= 0.08, "deviation mean {:.3} mm", dev.mean);
    let heading = rp.heading_deviation_deg.unwrap();
    assert!(heading.mean <= 0.07, "heading mean {:.3}°", heading.mean);
    assert!(
        rp.localization_error_mm.mean <= 0.21,
        "correction found, mean {:.2} mm",
        rp.localization_error_mm.mean
    );
    let true_error = rp.true_localization_error_mm.unwrap();
    assert!(
        true_error.mean <= 0.05,
        "true error after a correction, mean {:.3} mm",
        true_error.mean
    );
    // The floor did not change: the searches agree, none wrongly. With the camera's
    // flicker one quadrant in a few thousand searches disagrees (1 of 5607 over 10.5 round
    // trips, where the whole image's error was 0.15 px; none in steady light): rejected, and
    // the vehicle drives on by odometry to the next image.
    let a = &r.absolute_search;
    let searched = u64::from(rp.legs) * r.teach.images as u64;
    assert!(a.rejected <= searched / 2000, "{a:?}");
    assert_eq!(a.false_accepted, 0);
    assert!(
        a.accepted >= searched * 99 / 100,
        "{} of {searched}",
        a.accepted
    );
    assert_eq!(r.frames_dropped, 0);
    assert_eq!(r.records_dropped, 0);
}

/// 2.1 m of wood: a metre straight, 30° of arc to the left (radius 1.2 m), half a metre
/// straight (about 8 s a leg at cruise speed).
pub fn wood_curve() -> Scenario {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = groundtrack::commands::assess::short_curve();
    scenario
}

/// The real-time thread's scheduling as `run` gives it on the vehicle: `SCHED_FIFO` where
/// this process may (root, or the capability; `.ci/run` runs as root), so that the world's
/// renderer and the search do not take its core. At normal priority on a slow machine the
/// relative search's p99 triples (2.86 ms against 1.03 under `SCHED_FIFO`, same run).
pub fn as_on_the_vehicle() -> Priority {
    match priority::may_use_fifo(50) {
        Ok(()) => Priority::Fifo(50),
        Err(_) => Priority::Normal,
    }
}
