//! The pipeline's controller in a closed loop on the simulated vehicle, localized by the
//! truth (the pipeline puts the tracker and the absolute search in its place): taught by
//! the virtual pilot on the `indoor` route, one way point every 5 cm, then driven forward
//! and back from a start 8 mm and 2° off. It checks the signs of the steering law in both
//! directions, the way-point selection and the stop at each end.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack::report::path_offset;
use groundtrack::vehicle_terms;
use groundtrack_control::{
    Buttons, ControlParams, Controller, Correction, Direction, Link, Mode, Observation,
    SteeringConfig, Tracking,
};
use groundtrack_sim::{PilotStage, Scenario, SimConfig, SimWorld};
use groundtrack_vehicle::{Drive, Pose2};

#[test]
fn the_steering_law_follows_the_taught_path_both_ways() {
    let mut world = SimWorld::new(Scenario::build("indoor", 1).unwrap(), SimConfig::default());
    // Teach: a way point every 5 cm of the pilot's drive.
    let mut taught: Vec<Pose2> = Vec::new();
    while world.pilot_stage() != PilotStage::Done {
        world.advance_frame();
        let t = world.truth();
        let due = taught
            .last()
            .is_none_or(|last| last.distance(&t.camera) >= 0.05);
        if world.pilot_stage() == PilotStage::Driving && due {
            taught.push(t.camera);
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
    // The controller the pipeline runs, localized by the truth.
    let mm_per_px = SteeringConfig::default().mm_per_px;
    let legs = std::num::NonZeroU32::new(2).unwrap();
    let mut controller =
        Controller::repeat(taught.clone(), legs, mm_per_px, ControlParams::default());
    let play = Buttons {
        play: true,
        ..Buttons::default()
    };
    let here = world.truth().camera;
    assert!(matches!(controller.buttons(play, &here), Some(Ok(_))));
    let mut results = Vec::new();
    let (mut travelled, mut worst, mut last) = (0.0, 0.0f64, here);
    for _ in 0..40_000 {
        let Mode::Repeating { direction, .. } = controller.mode() else {
            break;
        };
        let now = world.truth().camera;
        travelled += now.distance(&last);
        last = now;
        let decision = controller.step(&Observation {
            estimate: now,
            tracking: Tracking::Locked,
            correction: Correction::Applied,
            link: Link::Up,
        });
        // Off the path once the start's offset is steered out, up to the last 5 cm (where
        // the stop is measured instead): the controller's own measured span.
        if decision.measured {
            worst = worst.max(path_offset(&taught, &now).0);
        }
        if decision.leg_done {
            let end = match direction {
                Direction::Forward => taught.last(),
                Direction::Reverse => taught.first(),
            };
            let end_mm = now.distance(end.unwrap()) * 1000.0;
            println!(
                "{direction:?}: {travelled:.2} m, worst off the path {:.2} mm (after 0.5 m), \
                 stopped {end_mm:.1} mm from the end",
                worst * 1000.0
            );
            results.push((worst * 1000.0, end_mm));
            (travelled, worst) = (0.0, 0.0);
        }
        assert_eq!(decision.stopped, None);
        let drive = decision.drive.unwrap();
        world.send(&vehicle_terms::command(drive)).unwrap();
        world.advance_frame();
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
