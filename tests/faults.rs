//! Faults injected into a simulated teach and repeat (`groundtrack::faults`, issue 17): the
//! camera dropping frames at random and in bursts, its exposure jumping, the absolute
//! search's results arriving half a second late — and frames without floor (black,
//! saturated, frozen) while repeating. Each run is a round trip of a 2.1 m route on wood, in
//! lock-step (the same from its seed on any machine); with each fault the vehicle either
//! stays within its bounds, or stops by itself and says why. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;

use groundtrack::faults::{Blind, Drops, During, Exposure, Faults, Shows};
use groundtrack::pipeline::Results;
use groundtrack::report::Report;
use groundtrack::sim_run::{SimRun, simulate};
use groundtrack_vehicle::Pose2;
use groundtrack_vehicle::sim::{Route, Scenario, Segment, SimConfig};

/// Half a second at 70 Hz.
const HALF_A_SECOND: u64 = 35;

/// A round trip of 2.1 m of wood (a metre straight, 30° of arc to the left, half a metre
/// straight) with `faults`, results taken as `results` says; the report, printed.
fn round_trip(what: &str, faults: Faults, results: Results) -> Report {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = Route::from_segments(
        Pose2::default(),
        &[
            Segment::Straight(1.0),
            Segment::Arc {
                radius_m: 1.2,
                angle_deg: 30.0,
            },
            Segment::Straight(0.5),
        ],
    );
    let outcome = simulate(SimRun {
        legs: NonZeroU32::new(2).unwrap(),
        faults,
        results,
        ..SimRun::new(scenario, SimConfig::default())
    })
    .unwrap();
    let r = outcome.report;
    println!("{what}: {}", serde_json::to_string(&r).unwrap());
    r
}

/// The round trip done, within `max_mm` (`mean_mm` on average) of the path, the searches
/// accepted (at least `accepted`), none wrongly.
fn assert_on_the_path(r: &Report, max_mm: f64, mean_mm: f64, accepted: u64) {
    assert_eq!(r.stopped, None);
    assert_eq!(r.repeat.completed_legs, 2);
    let dev = r.repeat.deviation_mm.unwrap();
    assert!(dev.max <= max_mm, "deviation max {:.2} mm", dev.max);
    assert!(dev.mean <= mean_mm, "deviation mean {:.2} mm", dev.mean);
    let a = &r.absolute_search;
    assert!(a.accepted >= accepted, "{a:?}");
    assert_eq!(a.false_accepted, 0, "{a:?}");
    assert_eq!(r.relative_search.lost_frames, 0);
}

fn faults(drops: Drops, exposure: Exposure) -> Faults {
    Faults {
        drops,
        exposure,
        ..Faults::default()
    }
}

#[test]
fn without_faults() {
    let r = round_trip("no faults", Faults::default(), Results::default());
    assert_on_the_path(&r, 3.0, 1.5, 80);
    assert_eq!(r.frames_missing, 0);
}

#[test]
fn a_tenth_of_the_frames_dropped_at_random() {
    let drops = Drops::AtRandom {
        share: 0.1,
        seed: 3,
    };
    let r = round_trip(
        "10 % dropped",
        faults(drops, Exposure::Steady),
        Results::default(),
    );
    assert_on_the_path(&r, 3.0, 1.5, 80);
    let share = r.frames_missing as f64 / (r.frames + r.frames_missing) as f64;
    assert!(
        (0.09..0.11).contains(&share),
        "{share:.3} of the frames missing"
    );
}

#[test]
fn ten_frames_dropped_in_a_row_every_two_seconds() {
    let drops = Drops::InBursts {
        length: 10,
        every: 140,
    };
    let r = round_trip(
        "bursts of 10",
        faults(drops, Exposure::Steady),
        Results::default(),
    );
    assert_on_the_path(&r, 3.0, 1.5, 80);
    assert!(r.frames_missing >= 100, "{} missing", r.frames_missing);
}

#[test]
fn the_exposure_jumping_up_and_down_by_half_every_second() {
    for gain in [1.5, 0.6] {
        let exposure = Exposure::Jumps { gain, every: 70 };
        let r = round_trip(
            &format!("exposure ×{gain}"),
            faults(Drops::None, exposure),
            Results::default(),
        );
        assert_on_the_path(&r, 3.0, 1.5, 80);
    }
}

#[test]
fn the_absolute_search_half_a_second_late() {
    let r = round_trip(
        "results 0.5 s late",
        Faults::default(),
        Results::Late(HALF_A_SECOND),
    );
    assert_on_the_path(&r, 3.0, 1.5, 80);
}

/// Frames without floor while repeating: the relative search says it is lost on the first,
/// and the vehicle stops there.
#[test]
fn frames_without_floor_stop_the_vehicle() {
    for shows in [Shows::Black, Shows::Saturated, Shows::Frozen] {
        let blind = Blind {
            from: 200,
            frames: 5,
            shows,
        };
        let faults = Faults {
            blind: Some(blind),
            during: During::Repeating,
            ..Faults::default()
        };
        let r = round_trip(&format!("{shows:?} frames"), faults, Results::default());
        assert_eq!(
            r.stopped.as_deref(),
            Some("the floor's texture was lost"),
            "{shows:?}"
        );
        assert_eq!(r.repeat.completed_legs, 0);
        assert!(r.relative_search.lost_frames >= 1);
    }
}
