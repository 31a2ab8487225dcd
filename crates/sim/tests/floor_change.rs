//! The floor days later, wet and under sand (`floor_change`): what stays from one day to
//! the next, and what the camera sees on a wet patch and on sand.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;

use glam::DVec2;
use groundtrack_sim::floor::{Blob, Phase};
use groundtrack_sim::floor_change::{SAND_AT_M, WET_EVERY_M};
use groundtrack_sim::{CameraConfig, CameraRenderer, Cover, FloorChange, Scenario, Weather};
use groundtrack_vehicle::{Frame, Pose2};

fn day(n: u32) -> FloorChange {
    FloorChange {
        day: NonZeroU32::new(n).unwrap(),
        ..FloorChange::default()
    }
}

/// The leaves within 1 m of `at` on the repeat's floor.
fn leaves(scenario: &Scenario, at: DVec2) -> Vec<Blob> {
    let mut out = Vec::new();
    scenario.floor.blobs_near(at, 1.0, Phase::Repeat, &mut out);
    out.retain(|b| b.midrib);
    out
}

fn contains(blobs: &[Blob], b: &Blob) -> bool {
    blobs.iter().any(|x| x.center == b.center)
}

#[test]
fn each_day_half_the_leaves_stay_and_new_ones_come() {
    let mut scenario = Scenario::outdoor(1, 1).unwrap();
    let at = scenario.route.at(15.0).position();
    let next_day = leaves(&scenario, at);
    let facts = scenario.change_floor(&day(1), 1);
    assert_eq!(
        leaves(&scenario, at),
        next_day,
        "day 1 is the scenario's own"
    );
    assert_eq!((facts.day, facts.leaves_per_m2), (1, 12.0));
    let mut before = next_day;
    for n in 2..=5 {
        let facts = scenario.change_floor(&day(n), 1);
        let now = leaves(&scenario, at);
        let stayed = now.iter().filter(|b| contains(&before, b)).count();
        let share = stayed as f64 / before.len() as f64;
        // π m² at 12–14 leaves each: about 40 leaves, of which half stay.
        assert!((0.3..0.7).contains(&share), "day {n}: {share:.2} stayed");
        let density = now.len() as f64 / std::f64::consts::PI;
        assert!(
            (density - facts.leaves_per_m2).abs() < 0.4 * facts.leaves_per_m2,
            "day {n}: {density:.1} leaves per m², expected {:.1}",
            facts.leaves_per_m2
        );
        assert!(facts.scuffs_per_m2 > 0.0);
        before = now;
    }
}

/// Mean and standard deviation of the frame's central 160 × 160 pixels (clear of the
/// glints).
fn level_and_spread(f: &Frame) -> (f64, f64) {
    let values: Vec<f64> = (160..320)
        .flat_map(|v| (176..336).map(move |u| (u, v)))
        .map(|(u, v)| f64::from(f.get(u, v).unwrap()))
        .collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

fn frame_at(scenario: &Scenario, pose: Pose2, phase: Phase) -> Frame {
    let config = CameraConfig::ideal();
    let mut renderer = CameraRenderer::new(config.clone(), 3);
    let mut frame = Frame::new(config.width, config.height);
    renderer.render(&scenario.floor, phase, &[pose], 1.0, 0, &mut frame);
    frame
}

#[test]
fn a_wet_patch_is_darker_and_flatter_and_the_leds_glint_in_it() {
    let mut scenario = Scenario::outdoor(1, 1).unwrap();
    // The first wet patch's centre, without the leaves of the day.
    let pose = scenario.route.at(WET_EVERY_M / 2.0);
    let dry = frame_at(&scenario, pose, Phase::Teach);
    let wet_change = FloorChange {
        weather: Weather::Wet,
        ..FloorChange::default()
    };
    let facts = scenario.change_floor(&wet_change, 1);
    assert_eq!(facts.wet_patches, 4, "one each 8 m of 30.4 m");
    assert!((0.1..0.3).contains(&facts.wet_share), "{}", facts.wet_share);
    scenario.floor.overlays.clear();
    scenario.floor.repeat_look = scenario.floor.teach_look;
    let wet = frame_at(&scenario, pose, Phase::Repeat);
    let ((dry_mean, dry_sd), (wet_mean, wet_sd)) = (level_and_spread(&dry), level_and_spread(&wet));
    assert!(
        wet_mean < 0.8 * dry_mean,
        "{wet_mean:.0} against {dry_mean:.0}"
    );
    assert!(wet_sd < 0.7 * dry_sd, "{wet_sd:.1} against {dry_sd:.1}");
    // The glints: a quarter of the frame from its centre, wherever the camera is.
    for (u, v) in [(128, 120), (384, 120), (128, 360), (384, 360)] {
        let glint = f64::from(wet.get(u, v).unwrap());
        assert!(
            glint > wet_mean + 100.0,
            "({u}, {v}): {glint} on {wet_mean:.0}"
        );
    }
}

#[test]
fn sand_leaves_the_floor_showing_through_a_lighter_film() {
    let mut scenario = Scenario::outdoor(1, 1).unwrap();
    let pose = scenario.route.at(SAND_AT_M);
    let bare = frame_at(&scenario, pose, Phase::Teach);
    let sand_change = FloorChange {
        cover: Cover::Sand,
        ..FloorChange::default()
    };
    let facts = scenario.change_floor(&sand_change, 1);
    assert_eq!((facts.sand_stretches, facts.sand_m), (1, 4.0));
    scenario.floor.repeat_look = scenario.floor.teach_look;
    let sand = frame_at(&scenario, pose, Phase::Repeat);
    let ((bare_mean, bare_sd), (sand_mean, sand_sd)) =
        (level_and_spread(&bare), level_and_spread(&sand));
    assert!(
        sand_mean > bare_mean + 20.0,
        "{sand_mean:.0} against {bare_mean:.0}"
    );
    assert!(
        (0.35..0.9).contains(&(sand_sd / bare_sd)),
        "{sand_sd:.1} against {bare_sd:.1}"
    );
}
