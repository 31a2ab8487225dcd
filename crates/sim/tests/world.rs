//! The simulated world: determinism, the vehicle's kinematics, the routes and the pilot,
//! pole contacts, and the floor changes between teach and repeat.

#![allow(clippy::unwrap_used)] // tests may unwrap

use glam::DVec2;
use groundtrack_sim::floor::OverlayKind;
use groundtrack_sim::{Phase, PilotStage, Scenario, SimConfig, SimWorld, Vehicle, VehicleParams};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame, Inputs, Pose2};

fn frames(world: &mut SimWorld, n: usize) -> Vec<Frame> {
    (0..n)
        .map(|_| {
            let mut f = Frame::new(world.width(), world.height());
            world.capture(&mut f).unwrap();
            f
        })
        .collect()
}

#[test]
fn same_seed_gives_byte_identical_frames() {
    let scenario = Scenario::build("straight", 4).unwrap();
    let run = |seed| {
        let mut w = SimWorld::new(
            scenario.clone(),
            SimConfig {
                seed,
                ..SimConfig::default()
            },
        );
        frames(&mut w, 90)
    };
    let (a, b, c) = (run(4), run(4), run(5));
    assert!(
        a.iter().zip(&b).all(|(x, y)| x == y),
        "same seed, same frames"
    );
    // Another seed: other noise and another wobble of the pilot.
    let differing = a.iter().zip(&c).filter(|(x, y)| x.data != y.data).count();
    assert!(differing > 80, "{differing} of 90 frames differ");
    assert_eq!(a[70].seq, 70);
    assert_eq!(a[70].timestamp_ns, 1_000_000_000);
}

/// Drives `vehicle` under `command` for `seconds`, returning the positions every 10 ms.
fn drive(vehicle: &mut Vehicle, command: DriveCommand, seconds: f64) -> Vec<DVec2> {
    let steps = (seconds / 0.001) as usize;
    let mut out = Vec::new();
    for k in 0..steps {
        vehicle.step(&command, 0.001);
        if k % 10 == 0 {
            out.push(vehicle.pose.position());
        }
    }
    out
}

#[test]
fn minimum_turning_radius_is_three_quarters_of_a_metre() {
    let mut v = Vehicle::new(VehicleParams::default(), Pose2::default());
    let full_left = DriveCommand {
        steer_front: 100,
        steer_rear: -100,
        throttle: 26,
    };
    drive(&mut v, full_left, 3.0); // settle speed and steering
    let circle = 2.0 * std::f64::consts::PI * 0.75 / 0.26;
    let points = drive(&mut v, full_left, circle);
    let centre = points.iter().copied().sum::<DVec2>() / points.len() as f64;
    let radius = points.iter().map(|p| p.distance(centre)).sum::<f64>() / points.len() as f64;
    let spread = points
        .iter()
        .map(|p| (p.distance(centre) - radius).abs())
        .fold(0.0, f64::max);
    println!("turning radius {radius:.4} m (±{spread:.4})");
    assert!((radius - 0.75).abs() <= 0.02, "{radius}");
    assert!(spread < 0.01);
    assert!((v.params.min_turning_radius_m() - 0.746).abs() < 0.001);
    // Full left: the centre lies to the left of the direction of travel.
    let heading = DVec2::new(v.pose.theta_rad.cos(), v.pose.theta_rad.sin());
    let to_centre = centre - v.pose.position();
    assert!(heading.perp_dot(to_centre) > 0.7, "centre not to the left");
}

#[test]
fn same_phase_steering_moves_sideways_without_turning() {
    let mut v = Vehicle::new(VehicleParams::default(), Pose2::default());
    let crab = DriveCommand {
        steer_front: 50,
        steer_rear: 50,
        throttle: 26,
    };
    drive(&mut v, crab, 8.0);
    let angle = v.pose.position().y.atan2(v.pose.position().x).to_degrees();
    println!(
        "after {:.2} m: heading {:.5}°, direction of travel {angle:.3}°",
        v.pose.position().length(),
        v.pose.theta_rad.to_degrees()
    );
    assert!(v.pose.theta_rad.abs() < 1e-9, "no turning");
    // Moved left at about the wheel angle (7.5°), the servos' slew aside.
    assert!((angle - 7.5).abs() < 0.3, "{angle}");
    // Backwards with the same steering moves back and to the right.
    let mut b = Vehicle::new(VehicleParams::default(), Pose2::default());
    drive(
        &mut b,
        DriveCommand {
            throttle: -26,
            ..crab
        },
        4.0,
    );
    assert!(b.pose.x_m < -0.5 && b.pose.y_m < -0.05 && b.pose.theta_rad.abs() < 1e-9);
}

#[test]
fn servo_rate_and_speed_response_are_limited() {
    let mut v = Vehicle::new(VehicleParams::default(), Pose2::default());
    let cmd = DriveCommand {
        steer_front: 100,
        steer_rear: 0,
        throttle: 50,
    };
    drive(&mut v, cmd, 0.05);
    // 150 °/s for 50 ms: 7.5° of the 15° asked for.
    assert!((v.steer_front_rad.to_degrees() - 7.5).abs() < 0.2);
    // First order, τ = 0.25 s: 18 % of 0.5 m/s after 50 ms.
    assert!((v.speed_mps - 0.5 * (1.0 - (-0.05f64 / 0.25).exp())).abs() < 0.005);
}

#[test]
fn routes_have_the_papers_lengths_and_floors() {
    let lengths: Vec<(String, f64)> = ["straight", "indoor", "outdoor", "carpet"]
        .iter()
        .map(|n| {
            (
                n.to_string(),
                Scenario::build(n, 1).unwrap().route.length_m(),
            )
        })
        .collect();
    println!("{lengths:?}");
    assert!((lengths[0].1 - 10.0).abs() < 0.01);
    assert!((lengths[1].1 - 13.4).abs() < 0.1);
    assert!((lengths[2].1 - 240.0).abs() < 5.0);
    assert!((lengths[3].1 - 10.0).abs() < 0.01);

    // Outdoor: at least six textures one after another along the route.
    let out = Scenario::build("outdoor", 1).unwrap();
    let mut seen = Vec::new();
    for k in 0..=240 {
        let p = out.route.at(f64::from(k)).position();
        let t = out.floor.texture_at(p, Phase::Teach);
        if seen.last() != Some(&t) {
            seen.push(t);
        }
    }
    assert!(seen.len() >= 6, "{seen:?}");
    let mut distinct = seen.clone();
    distinct.dedup();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), seen.len(), "in sequence, each once");
    // Outdoor repeat: duller, with leaves and dirt.
    assert!(out.floor.repeat_look.gain < 1.0);
    assert!(
        out.floor
            .overlays
            .iter()
            .any(|o| o.kind == OverlayKind::Leaves)
    );

    // Carpet: a 0.5 m tile on the path while repeating only.
    let carpet = Scenario::build("carpet", 1).unwrap();
    let on_tile = DVec2::new(5.25, 0.0);
    assert_eq!(carpet.floor.texture_at(on_tile, Phase::Teach), 0);
    assert_eq!(carpet.floor.texture_at(on_tile, Phase::Repeat), 1);
    assert_eq!(
        carpet.floor.texture_at(DVec2::new(5.6, 0.0), Phase::Repeat),
        0
    );

    assert!(matches!(Scenario::build("moon", 1), Err(e) if e.to_string().contains("moon")));
}

/// The pilot drives the indoor route once through all four gates without touching a pole,
/// pressing REC at the start and STOP at the goal.
#[test]
fn pilot_drives_indoor_through_the_gates() {
    let scenario = Scenario::build("indoor", 2).unwrap();
    assert_eq!(scenario.poles.len(), 8);
    let route = scenario.route.clone();
    let mut world = SimWorld::new(
        scenario,
        SimConfig {
            seed: 2,
            ..SimConfig::default()
        },
    );
    let (mut rec, mut stop, mut max_offset, mut frames) = (0, 0, 0.0f64, 0);
    let mut hint = 0;
    while world.pilot_stage() != PilotStage::Done && frames < 20_000 {
        world.advance_frame();
        frames += 1;
        let input = world.poll().unwrap();
        rec += usize::from(input.buttons.rec);
        stop += usize::from(input.buttons.stop);
        let (i, _, lateral) = route.project(world.vehicle().pose.position(), hint, 400);
        hint = i;
        max_offset = max_offset.max(lateral.abs());
    }
    let truth = world.truth();
    let goal_local = route
        .end()
        .inverse_transform_point(truth.vehicle.position());
    println!(
        "goal offset along {:.1} mm, across {:.1} mm",
        goal_local.x * 1e3,
        goal_local.y * 1e3
    );
    let goal = goal_local.length();
    println!(
        "{frames} frames, {:.2} m, off the route by at most {:.1} mm, stopped {:.1} mm from the goal",
        truth.distance_m,
        max_offset * 1000.0,
        goal * 1000.0
    );
    assert_eq!(world.pole_contacts(), 0);
    assert!(rec > 0 && stop > 0);
    assert!(max_offset < 0.03, "a person keeps within a few cm");
    assert!(goal < 0.03);
    assert!((truth.distance_m - 13.4).abs() < 0.15);
}

#[test]
fn touching_a_pole_is_reported() {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    // A pole 0.1 m left of the centre line at 1 m: the 0.39 m wide body must touch it.
    scenario.poles = vec![DVec2::new(1.0, 0.1), DVec2::new(2.0, 0.3)];
    let mut world = SimWorld::new(scenario, SimConfig::default());
    world
        .send(&DriveCommand {
            steer_front: 0,
            steer_rear: 0,
            throttle: 26,
        })
        .unwrap();
    for _ in 0..(70.0 * 2.0 / 0.26) as usize {
        world.advance_frame();
    }
    assert!(world.truth().vehicle.x_m > 1.9);
    assert_eq!(
        world.pole_contacts(),
        1,
        "the near pole once; the far one is clear"
    );
}

/// Repeat-phase changes appear in the frames: the carpet tile and the outdoor leaves.
#[test]
fn the_floor_changes_between_teach_and_repeat() {
    let mean_abs_diff = |a: &Frame, b: &Frame| {
        a.data
            .iter()
            .zip(&b.data)
            .map(|(&x, &y)| f64::from(x.abs_diff(y)))
            .sum::<f64>()
            / a.data.len() as f64
    };
    for (name, pose) in [
        ("carpet", Pose2::new(5.25, 0.0, 0.0)),
        ("outdoor", Pose2::new(20.0, 0.0, 0.0)),
    ] {
        let scenario = Scenario::build(name, 3).unwrap();
        let config = SimConfig {
            camera: groundtrack_sim::CameraConfig::ideal(),
            ..SimConfig::default()
        };
        let mut world = SimWorld::new(scenario, config);
        world.place_vehicle(pose);
        let mut teach = Frame::new(512, 480);
        let mut repeat = Frame::new(512, 480);
        world.render(&mut teach);
        world.set_phase(Phase::Repeat);
        world.render(&mut repeat);
        let d = mean_abs_diff(&teach, &repeat);
        println!("{name}: mean |teach − repeat| {d:.1} DN");
        assert!(d > 8.0, "{name}: {d}");
        world.set_phase(Phase::Teach);
        world.render(&mut repeat);
        assert_eq!(mean_abs_diff(&teach, &repeat), 0.0);
    }
}
