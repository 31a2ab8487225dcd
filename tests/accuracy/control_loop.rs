//! The control law in a closed loop on the simulated vehicle, localized by the truth (the
//! pipeline will put the tracker and the absolute search in its place): taught by the
//! virtual pilot on the `indoor` route, one way point every 5 cm, then driven forward and
//! back from a start 8 mm and 2° off. It checks the signs of the steering law in both
//! directions, the way-point selection and the stop at each end.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack::report::path_offset;
use groundtrack_control::{
    Direction, Event, Leg, Mode, Modes, Pose, SpeedProfile, SteeringConfig, deviation, steer,
};
use groundtrack_vehicle::sim::{PilotStage, Scenario, SimConfig, SimWorld};
use groundtrack_vehicle::{Drive, DriveCommand, Pose2};

fn pose(p: &Pose2) -> Pose {
    Pose {
        x_m: p.x_m,
        y_m: p.y_m,
        theta_rad: p.theta_rad,
    }
}

#[test]
fn the_steering_law_follows_the_taught_path_both_ways() {
    let mut world = SimWorld::new(Scenario::build("indoor", 1).unwrap(), SimConfig::default());
    // Teach: a way point every 5 cm of the pilot's drive.
    let mut taught: Vec<Pose> = Vec::new();
    while world.pilot_stage() != PilotStage::Done {
        world.advance_frame();
        let t = world.truth();
        let due = taught
            .last()
            .is_none_or(|last| last.distance(&pose(&t.camera)) >= 0.05);
        if world.pilot_stage() == PilotStage::Driving && due {
            taught.push(pose(&t.camera));
        }
    }
    let contacts_taught = world.pole_contacts();
    // Repeat from a start 8 mm to the left and turned 2° left.
    let start = world.scenario().route.start();
    let (s, c) = start.theta_rad.sin_cos();
    world.place_vehicle(Pose2 {
        x_m: start.x_m - 0.008 * s,
        y_m: start.y_m + 0.008 * c,
        theta_rad: start.theta_rad + 2f64.to_radians(),
    });
    let steering = SteeringConfig::default();
    let speed = SpeedProfile::default();
    let mut modes = Modes::new(std::num::NonZeroU32::new(2).unwrap(), true);
    modes
        .handle(Event::Play {
            at_start: true,
            at_goal: false,
        })
        .unwrap();
    let mut results = Vec::new();
    while let Mode::Repeating { direction, .. } = modes.mode() {
        let mut leg = Leg::new(&taught, direction, 0.05).unwrap();
        let (mut travelled, mut worst, mut last) = (0.0, 0.0f64, pose(&world.truth().camera));
        for _ in 0..20_000 {
            let now = pose(&world.truth().camera);
            travelled += now.distance(&last);
            last = now;
            let (prev, target) = leg.segment(&now);
            // Off the path once the start's offset is steered out, up to the last 5 cm
            // (where the stop is measured instead).
            if travelled > 0.5 && leg.remaining_m(&now) > 0.05 {
                worst = worst.max(path_offset(&taught, &now).0);
            }
            let dev = deviation(&prev, &target, &now, steering.mm_per_px);
            let v = speed.speed(travelled, leg.remaining_m(&now));
            if v == 0.0 && world.truth().speed_mps.abs() < 1e-3 {
                break;
            }
            let (front, rear) = steer(&dev, direction, &steering);
            let sign = if direction == Direction::Forward {
                1.0
            } else {
                -1.0
            };
            world
                .send(&DriveCommand::from_units(front, rear, sign * v * 100.0))
                .unwrap();
            world.advance_frame();
        }
        let end_mm = pose(&world.truth().camera).distance(&leg.end()) * 1000.0;
        println!(
            "{direction:?}: {travelled:.2} m, worst off the path {:.2} mm (after 0.5 m), \
             stopped {end_mm:.1} mm from the end",
            worst * 1000.0
        );
        results.push((worst * 1000.0, end_mm));
        modes.handle(Event::LegDone).unwrap();
    }
    assert_eq!(results.len(), 2);
    for (worst_mm, end_mm) in results {
        // With perfect localization the law alone stays within 5 mm (3.2 measured), leaving
        // most of the 10 mm the whole system may use to the localization. With the turn's
        // sign not flipped for reverse legs, the reverse leg leaves the path for good.
        assert!(worst_mm <= 5.0, "{worst_mm:.2} mm off the path");
        assert!(end_mm <= 10.0, "stopped {end_mm:.1} mm from the end");
    }
    assert_eq!(world.pole_contacts(), contacts_taught, "a pole was touched");
}
