//! The relative search finds the motion by itself when it has no prediction to trust: on
//! sequences already moving at their first frame — 0.26, 0.5 and 0.9 m/s, straight and on
//! an arc (about 1.5 m radius), forward and in reverse — on every procedural floor and the
//! four photographs of `assets/textures`, it is locked from the first step on: every step
//! within 0.45 px of the truth's (0.30 px measured at worst; issue 13 asks for 0.5 px from
//! the third frame on). Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::path::Path;

use crate::common::{StepErrors, floor_scenario, tracker_for};
use groundtrack_sim::{Floor, Material, Scenario, SimConfig, SimWorld, Texture};
use groundtrack_tracker::GrayImage;
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame};

/// Frames driven (not rendered) before the tracker sees the first one: the speed settles
/// (τ = 0.25 s).
const WARM_UP: usize = 70;

/// Frames tracked.
const TRACKED: usize = 30;

/// From this step on every step must be within [`LOCKED_PX`] of the truth's: step 1 is
/// the frame after the first, the one with no prediction.
const LOCKED_FROM: usize = 1;

/// Locked at the highest speed (issue 13: 0.5 px; 0.30 px measured at worst).
const LOCKED_PX: f64 = 0.45;

/// The worst step error from [`LOCKED_FROM`] on, the frames lost and every step's error, for `floor` driven at
/// `throttle` (servo units: 1 = 0.01 m/s; negative: reverse) with opposite-phase steering
/// `steer`.
fn moving_start(scenario: &Scenario, throttle: i8, steer: i8) -> (f64, usize, Vec<f64>) {
    let mut world = SimWorld::new(scenario.clone(), SimConfig::default());
    let mut tracker = tracker_for(&world);
    let mm_per_px = world.config().camera.mm_per_px;
    let mut frame = Frame::new(world.width(), world.height());
    let command =
        DriveCommand::from_units(f64::from(steer), -f64::from(steer), f64::from(throttle));
    world.send(&command).unwrap();
    for _ in 0..WARM_UP {
        world.advance_frame();
    }
    let (mut lost, mut errors) = (0, Vec::new());
    let mut steps = StepErrors::default();
    for _ in 0..TRACKED {
        world.capture(&mut frame).unwrap();
        let view = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        );
        let step = tracker.process(&view.unwrap()).unwrap();
        lost += usize::from(step.lost.is_some());
        if let Some(error) = steps.next(world.truth().camera, step.pose, mm_per_px) {
            // No confident wrong answer (issue 13, point 3): a step off by more than a
            // pixel must say it is lost.
            assert!(
                error <= 1.0 || step.lost.is_some(),
                "a step {error:.2} px off with quality {:.2}",
                step.quality
            );
            errors.push(error);
        }
    }
    // errors[k - 1] is step k's.
    let worst = errors[LOCKED_FROM - 1..]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    (worst, lost, errors)
}

/// Each floor under the straight scenario (built once: its own wood grain takes a while).
fn floors() -> Vec<(String, Scenario)> {
    let mut floors: Vec<(String, Floor)> = Material::ALL
        .iter()
        .map(|m| {
            (
                m.name().to_string(),
                Floor::uniform(m.generate(1, 2048).unwrap()),
            )
        })
        .collect();
    for name in [
        "brick_wall_skimage",
        "grass_skimage",
        "rock_ufoai",
        "dirt_ufoai",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/textures")
            .join(format!("{name}.png"));
        floors.push((
            name.into(),
            Floor::uniform(
                Texture::from_png(name, &std::fs::read(&path).unwrap(), 0.390625).unwrap(),
            ),
        ));
    }
    let base = floor_scenario(floors[0].1.clone());
    floors
        .into_iter()
        .map(|(name, floor)| {
            let mut scenario = base.clone();
            scenario.floor = floor;
            (name, scenario)
        })
        .collect()
}

/// Every floor, straight and on the arc, forward and in reverse, at `throttle`: every
/// step from [`LOCKED_FROM`] on within `bound` px of the truth's.
fn locked_at(throttle: i8, bound: f64) {
    let mut failures = Vec::new();
    let mut overall = 0.0f64;
    for (name, scenario) in floors() {
        {
            for (steer, way) in [(0i8, "straight"), (40, "arc")] {
                for sign in [1i8, -1] {
                    let (worst, lost, errors) = moving_start(&scenario, sign * throttle, steer);
                    let what = format!(
                        "{name} {:.2} m/s {way} {}",
                        f64::from(throttle) / 100.0,
                        if sign > 0 { "forward" } else { "reverse" }
                    );
                    let first: Vec<String> =
                        errors[..3].iter().map(|e| format!("{e:.2}")).collect();
                    println!(
                        "{what:40} first steps {first:?} px, then worst {worst:.3} px, {lost} lost"
                    );
                    overall = overall.max(worst);
                    if worst > bound || lost > 0 {
                        failures.push(what);
                    }
                }
            }
        }
    }
    println!("worst step error from step {LOCKED_FROM} on: {overall:.3} px");
    assert!(failures.is_empty(), "not locked: {failures:?}");
}

// Bounds 1.5 times the worst measured: 0.09, 0.18 and 0.30 px.

#[test]
fn already_moving_at_0_26_m_s_it_is_locked_from_the_next_frame() {
    locked_at(26, 0.14);
}

#[test]
fn already_moving_at_0_5_m_s_it_is_locked_from_the_next_frame() {
    locked_at(50, 0.27);
}

#[test]
fn already_moving_at_0_9_m_s_it_is_locked_from_the_next_frame() {
    locked_at(90, LOCKED_PX);
}
