//! Faults injected into a simulated teach and repeat (`groundtrack::faults`, issue 17): the
//! camera dropping frames at random and in bursts, its exposure jumping, the absolute
//! search's results arriving half a second late — and frames without floor (black,
//! saturated, frozen) while repeating. Each run is a round trip of a 2.1 m route on wood, in
//! lock-step (the same from its seed on any machine); with each fault the vehicle either
//! stays within its bounds, or stops by itself and says why. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::num::NonZeroU32;

use common::closed_loop::wood_curve;
use groundtrack::faults::{Blind, Drops, During, Exposure, Faults, Shows};
use groundtrack::pipeline::Results;
use groundtrack::report::Report;
use groundtrack::sim_run::{SimRun, simulate};
use groundtrack_vehicle::sim::SimConfig;

/// Half a second at 70 Hz.
const HALF_A_SECOND: u64 = 35;

/// A round trip of [`wood_curve`] with `faults`, results taken as `results` says; the report, printed.
fn round_trip(what: &str, faults: Faults, results: Results) -> Report {
    let outcome = simulate(SimRun {
        legs: NonZeroU32::new(2).unwrap(),
        faults,
        results,
        ..SimRun::new(wood_curve(), SimConfig::default())
    })
    .unwrap();
    let r = outcome.report;
    println!("{what}: {}", serde_json::to_string(&r).unwrap());
    r
}

/// The round trip done, within `max_mm` (`mean_mm` on average) of the path, the searches
/// accepted (at least `accepted`), none wrongly. Without faults: 2.40 mm at most, 1.20 on
/// average, all 86 searches accepted; with the faults that keep the lock 2.19–2.48 and
/// 1.11–1.22, all 86.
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
    // Where the corrections put the estimate: 0.027–0.034 mm from the truth on average
    // with every fault here and without.
    let true_error = r.repeat.true_localization_error_mm.unwrap();
    assert!(true_error.mean <= 0.05, "{true_error:?}");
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

/// Bursts as long as the relative search can bridge: it predicts the motion over the
/// periods the gap tells, up to four (38 px at cruise speed; `tests/lost_tracking.rs`),
/// three frames dropped.
#[test]
fn three_frames_dropped_in_a_row_every_two_seconds() {
    let drops = Drops::InBursts {
        length: 3,
        every: 140,
    };
    let r = round_trip(
        "bursts of 3",
        faults(drops, Exposure::Steady),
        Results::default(),
    );
    assert_on_the_path(&r, 3.0, 1.5, 80);
    assert!(r.frames_missing >= 30, "{} missing", r.frames_missing);
}

/// A burst of ten is beyond that: the first frame after it is lost, and the vehicle stops
/// there and says why.
#[test]
fn ten_frames_dropped_in_a_row_stop_the_vehicle() {
    let faults = Faults {
        drops: Drops::InBursts {
            length: 10,
            every: 140,
        },
        during: During::Repeating,
        ..Faults::default()
    };
    let r = round_trip("bursts of 10", faults, Results::default());
    assert_stopped_lost(&r);
    assert_eq!(r.frames_missing, 10);
}

/// Up by 40 % and back, down by 30 % and back: the relative search's light follows (up to
/// ×1.5 from one frame to the next).
#[test]
fn the_exposure_jumping_and_back_every_second() {
    for gain in [1.4, 0.7] {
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
        assert_stopped_lost(&r);
    }
}

/// Stopped in the first leg, where the relative search lost the floor.
fn assert_stopped_lost(r: &Report) {
    assert_eq!(r.stopped.as_deref(), Some("the floor's texture was lost"));
    assert_eq!(r.repeat.completed_legs, 0);
    assert!(r.relative_search.lost_frames >= 1);
}
