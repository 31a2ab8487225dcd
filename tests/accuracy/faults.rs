//! Faults injected into a simulated teach and repeat (`groundtrack::harness::faults`, issue 17): the
//! camera dropping frames at random and in bursts, its exposure jumping, the absolute
//! search's results arriving half a second late — and frames without floor (black,
//! saturated, frozen) while repeating. Each run is a round trip of a 2.1 m route on wood, in
//! lock-step (the same from its seed on any machine); with each fault the vehicle either
//! stays within its bounds, or stops by itself and says why. And the window's emergency
//! stop pressed and released while the virtual pilot teaches. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;

use crate::common::closed_loop::wood_curve;
use std::thread;
use std::time::Duration;

use groundtrack::harness::faults::{Blind, Drops, During, Exposure, Faults, Shows};
use groundtrack::harness::sim_run::{SimRun, simulate};
use groundtrack::report::Report;
use groundtrack::runtime::pipeline::Results;
use groundtrack::runtime::watch::{self, Latest};
use groundtrack_control::Mode;
use groundtrack_sim::floor::Rect;
use groundtrack_sim::{Route, Scenario, Segment, SimConfig, VehicleModel, VehicleParams};
use groundtrack_vehicle::Pose2;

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
/// accepted (at least `accepted`), none wrongly. Measured with the curve law (the paper's
/// gave 2.19–2.48 and 1.11–1.22 mm with every fault here and without): without faults
/// 0.15 mm at most, 0.04 on average; with the faults that keep the lock 0.15–0.20 and
/// 0.04, and with the searches half a second late 0.35 and 0.09; all 86 accepted.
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
    assert_on_the_path(&r, 0.22, 0.06, 80);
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
    assert_on_the_path(&r, 0.3, 0.07, 80);
    let share = r.frames_missing as f64 / (r.frames + r.frames_missing) as f64;
    assert!(
        (0.09..0.11).contains(&share),
        "{share:.3} of the frames missing"
    );
}

/// Bursts as long as the relative search can bridge: it predicts the motion over the
/// periods the gap tells, up to four (38 px at cruise speed; `tests/accuracy/lost_tracking.rs`),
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
    assert_on_the_path(&r, 0.3, 0.07, 80);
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
        assert_on_the_path(&r, 0.3, 0.07, 80);
    }
}

#[test]
fn the_absolute_search_half_a_second_late() {
    let r = round_trip(
        "results 0.5 s late",
        Faults::default(),
        Results::Late(HALF_A_SECOND),
    );
    assert_on_the_path(&r, 0.55, 0.14, 80);
}

/// The paper's search time (200 ms: 14 frames at 70 Hz) on each of the five imperfect
/// vehicles (issue 31 asks at most 3 mm): measured 0.21–0.44 mm at most, 0.05–0.14 on
/// average either way (taking each search's turn whole, before the heading filter:
/// 0.25–0.72 and 0.08–0.13).
#[test]
fn the_absolute_search_at_the_papers_200_ms_on_five_vehicles() {
    for seed in 1..=5 {
        let config = SimConfig {
            vehicle: VehicleParams::of(VehicleModel::Imperfect { seed }),
            ..SimConfig::default()
        };
        let outcome = simulate(SimRun {
            legs: NonZeroU32::new(2).unwrap(),
            results: Results::Late(14),
            ..SimRun::new(wood_curve(), config)
        })
        .unwrap();
        let r = outcome.report;
        let line = serde_json::to_string(&r).unwrap();
        println!("vehicle {seed}, results 200 ms late: {line}");
        assert_eq!(r.absolute_search.taken_frames_after.max, 14.0);
        assert_on_the_path(&r, 0.66, 0.2, 80);
    }
}

/// A metre of floor changed after teaching — a carpet laid over 1.5–2.5 m of a 4 m
/// straight — where no search can be accepted: the vehicle drives it by odometry alone,
/// on each of the five imperfect vehicles; what it deviates (issue 31). Measured: at most
/// 0.51, 0.53, 1.07, 1.01 and 0.75 mm, on average 0.10, 0.14, 0.12, 0.14 and 0.18; 21–22
/// searches rejected, none wrongly. On vehicles 1, 3 and 4 the peak lies 1 cm after the
/// first correction past the carpet, which moves the estimate 0.4–1.0 mm after 1.10–1.15 m
/// without one. Taking each search's turn whole (before the heading filter) it was 5.51,
/// 3.05, 7.77, 2.83 and 1.26 mm (where the filter made the difference was not looked at
/// frame by frame). Which vehicle drifts most changes with any change to how it
/// drives onto the carpet, so the bounds are on the five together: the worst max, and the
/// mean of their means, 1.5 times the figures (1.07 and 0.14 mm).
#[test]
fn a_metre_without_a_correction_on_five_vehicles() {
    let (mut worst_mm, mut means_mm) = (0.0, 0.0);
    for seed in 1..=5 {
        let mut scenario = Scenario::build("carpet", 1).unwrap();
        scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(4.0)]);
        scenario.floor.regions[0].area = Rect::new(1.5, -0.25, 2.5, 0.25);
        let config = SimConfig {
            vehicle: VehicleParams::of(VehicleModel::Imperfect { seed }),
            ..SimConfig::default()
        };
        let r = simulate(SimRun::new(scenario, config)).unwrap().report;
        let a = &r.absolute_search;
        let dev = r.repeat.deviation_mm.unwrap();
        println!(
            "vehicle {seed}, a metre changed: deviation {dev:?}, searches {} accepted / {} \
             rejected / {} wrongly; peak {:?}",
            a.accepted, a.rejected, a.false_accepted, r.repeat.deviation_peak
        );
        assert_eq!(r.stopped, None);
        assert_eq!(r.repeat.completed_legs, 1);
        assert_eq!(a.false_accepted, 0, "{a:?}");
        assert!(a.rejected >= 20, "{a:?}");
        worst_mm = f64::max(worst_mm, dev.max);
        means_mm += dev.mean / 5.0;
    }
    assert!(
        worst_mm <= 1.6 && means_mm <= 0.21,
        "worst {worst_mm:.2} mm, mean {means_mm:.2} mm"
    );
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

/// The window's emergency stop while the virtual pilot teaches: the wheels held for two
/// seconds (the vehicle brakes from cruise speed in about one), then back to the pilot's
/// RC, and the teaching goes on to the goal.
#[test]
fn an_emergency_stop_released_while_teaching_gives_the_wheels_back() {
    let (watch, watcher) = watch::pair(1);
    let controls = watch.controls.clone();
    let window = thread::spawn(move || {
        let (mut engaged, mut held) = (None, None);
        loop {
            let snapshot = match watcher.latest() {
                Latest::New(snapshot) => snapshot,
                Latest::Nothing => {
                    thread::sleep(Duration::from_millis(1));
                    continue;
                }
                Latest::Ended => return held,
            };
            let (seq, mode) = (snapshot.record.seq, snapshot.record.mode);
            let truth = snapshot.record.truth.unwrap();
            match engaged {
                None if mode == Mode::Recording && truth.distance_m > 0.5 => {
                    controls.set_emergency(true);
                    engaged = Some(seq);
                }
                Some(at) if held.is_none() && seq >= at + 140 => {
                    held = Some(truth.speed_mps.abs());
                    controls.set_emergency(false);
                }
                _ => {}
            }
            watcher.recycle(snapshot);
        }
    });
    let outcome = simulate(SimRun {
        watch: Some(watch),
        ..SimRun::new(wood_curve(), SimConfig::default())
    })
    .unwrap();
    let held = window
        .join()
        .unwrap()
        .expect("the emergency stop was never engaged");
    let r = outcome.report;
    println!(
        "{held:.4} m/s two seconds into the emergency stop; taught {:.2} m",
        r.teach.distance_m
    );
    assert!(
        held < 0.002,
        "{held:.4} m/s with the emergency stop engaged"
    );
    assert!(
        r.teach.distance_m > 2.0,
        "taught {:.2} m of 2.1",
        r.teach.distance_m
    );
    assert_eq!(r.repeat.completed_legs, 1);
}
