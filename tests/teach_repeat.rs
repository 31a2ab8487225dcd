//! Teach and repeat with every real piece in one loop (the threaded pipeline will arrange
//! the same pieces): the virtual pilot teaches the `indoor` route while the tracker
//! follows and ground images are registered every 5 cm; then the vehicle, put back at the
//! start with its estimate reset to the path's start, drives one round trip by itself,
//! localized by the tracker and corrected by the absolute search whenever it comes within
//! 25 mm of a registered image. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use groundtrack_control::{
    Direction, Event, Failsafe, Leg, Mode, Modes, Pose, SpeedProfile, SteeringConfig, deviation,
    steer,
};
use groundtrack_registry::{
    Geometry, GroundImage, HalfImage, PathParams, Query, Registrar, SearchConfig, TaughtPath,
    Verdict, corrected, search,
};
use groundtrack_tracker::{GrayImage, ImagePose};
use groundtrack_vehicle::sim::{Phase, PilotStage, Scenario, SimConfig, SimWorld};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame, Pose2};

const MM_PER_PX: f64 = 0.390625;

/// The tracker's image pose in the control's right-handed frame (the first teach frame's
/// camera): the camera looks down, so image x is the vehicle's −x and image y its +y.
fn to_world(p: &ImagePose) -> Pose {
    Pose {
        x_m: -p.x_px * MM_PER_PX / 1000.0,
        y_m: p.y_px * MM_PER_PX / 1000.0,
        theta_rad: -p.theta_rad,
    }
}

/// The true camera pose in the same frame.
fn truth_in(origin: &Pose2, camera: &Pose2) -> Pose {
    let (s, c) = origin.theta_rad.sin_cos();
    let (dx, dy) = (camera.x_m - origin.x_m, camera.y_m - origin.y_m);
    Pose {
        x_m: c * dx + s * dy,
        y_m: -s * dx + c * dy,
        theta_rad: camera.theta_rad - origin.theta_rad,
    }
}

fn off_path(points: &[Pose], p: &Pose) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (ux, uy) = (b.x_m - a.x_m, b.y_m - a.y_m);
            let t = (((p.x_m - a.x_m) * ux + (p.y_m - a.y_m) * uy) / (ux * ux + uy * uy))
                .clamp(0.0, 1.0);
            (p.x_m - a.x_m - t * ux).hypot(p.y_m - a.y_m - t * uy)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn indoor_one_round_trip() {
    let mut world = SimWorld::new(Scenario::build("indoor", 1).unwrap(), SimConfig::default());
    let camera = world.config().camera.clone();
    let mut tracker = common::tracker_for(&world);
    let geometry = Geometry::new(camera.width, camera.height).unwrap();
    let mut half = HalfImage::new(geometry);
    let ff = camera.flat_field(200.0);
    half.set_flat_field(
        &GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).unwrap(),
    )
    .unwrap();
    let params = PathParams::new(camera.width, camera.height, camera.mm_per_px);
    let mut path = TaughtPath::new(params.clone());
    let mut registrar = Registrar::new(&params);
    let mut frame = Frame::new(camera.width, camera.height);
    let mut origin = None;
    let mut taught_truth = Vec::new();

    // Teach.
    while world.pilot_stage() != PilotStage::Done {
        world.capture(&mut frame).unwrap();
        let view = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        )
        .unwrap();
        let step = tracker.process(&view).unwrap();
        let o = *origin.get_or_insert(world.truth().camera);
        if world.pilot_stage() == PilotStage::Driving && registrar.due(&step.pose) {
            half.load(&view).unwrap();
            path.push(&GroundImage {
                pose: step.pose,
                pixels: half.patch(),
            });
            taught_truth.push(truth_in(&o, &world.truth().camera));
        }
    }
    let origin = origin.unwrap();
    let way_points: Vec<Pose> = path.poses().iter().map(to_world).collect();
    println!("taught {} images", path.len());

    // Repeat: back at the start, the estimate set to the path's start.
    world.set_phase(Phase::Repeat);
    world.place_vehicle(world.scenario().route.start());
    tracker.restart(path.poses()[0]);
    let steering = SteeringConfig::default();
    let speed = SpeedProfile::default();
    let failsafe = Failsafe::default();
    let config = SearchConfig::default();
    let radius_px = 25.0 / MM_PER_PX;
    let mut modes = Modes::new(2, true);
    modes
        .handle(Event::Play {
            at_start: true,
            at_goal: false,
        })
        .unwrap();
    let (mut accepted, mut rejected, mut worst_mm, mut sum_mm, mut samples) =
        (0, 0, 0.0f64, 0.0, 0);
    let (mut found_sum, mut found_max) = (0.0, 0.0f64);
    while let Mode::Repeating { direction, .. } = modes.mode() {
        let mut leg = Leg::new(&way_points, direction, 0.05).unwrap();
        let mut searched: Option<usize> = None;
        let (mut travelled, mut since_correction) = (0.0, 0.0);
        let mut last = to_world(&tracker.pose());
        for _ in 0..20_000 {
            world.capture(&mut frame).unwrap();
            let view = GrayImage::new(
                frame.width,
                frame.height,
                frame.stride as usize,
                &frame.data,
            )
            .unwrap();
            let step = tracker.process(&view).unwrap();
            let mut estimate = step.pose;
            // The absolute search, when near a registered image not yet searched.
            if let Some(&(i, _)) = path.near(estimate.x_px, estimate.y_px, radius_px).first() {
                if searched != Some(i) {
                    searched = Some(i);
                    half.load(&view).unwrap();
                    let query = Query {
                        reference: path.pixels(i),
                        registered: path.poses()[i],
                        estimate,
                    };
                    let result = search(&half, &query, &config).unwrap();
                    if result.verdict == Verdict::Accepted {
                        let found_mm = result.t_px.0.hypot(result.t_px.1) * MM_PER_PX;
                        (found_sum, found_max) = (found_sum + found_mm, found_max.max(found_mm));
                        estimate = corrected(&estimate, &estimate, result.t_px, result.theta_rad);
                        tracker.set_pose(estimate);
                        accepted += 1;
                        since_correction = 0.0;
                    } else {
                        rejected += 1;
                    }
                }
            }
            let now = to_world(&estimate);
            travelled += now.distance(&last);
            since_correction += now.distance(&last);
            last = now;
            let truth = truth_in(&origin, &world.truth().camera);
            if travelled > 0.5 && leg.remaining_m(&now) > 0.05 {
                let mm = off_path(&taught_truth, &truth) * 1000.0;
                worst_mm = worst_mm.max(mm);
                sum_mm += mm;
                samples += 1;
            }
            let (prev, target) = leg.segment(&now);
            let dev = deviation(&prev, &target, &now, steering.mm_per_px);
            if let Some(reason) = failsafe.check(
                step.lost.is_some(),
                since_correction,
                dev.lateral_px * MM_PER_PX,
            ) {
                panic!("failsafe: {reason}");
            }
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
        }
        modes.handle(Event::LegDone).unwrap();
    }
    println!(
        "repeat: corrections accepted {accepted}, rejected {rejected}, localization error found \
         mean {:.2} mm max {found_max:.2} mm; true deviation max {worst_mm:.2} mm, mean {:.2} mm; \
         poles touched {}",
        found_sum / f64::from(accepted.max(1)),
        sum_mm / f64::from(samples.max(1)),
        world.pole_contacts()
    );
    // Issue 5's bounds for the whole system on this route (max 10 mm, mean 2 mm; the
    // paper: 20.3 and 4.4 mm), here over one round trip.
    assert_eq!(world.pole_contacts(), 0);
    assert_eq!(
        rejected, 0,
        "the floor did not change: every search should agree"
    );
    assert!(worst_mm <= 10.0, "{worst_mm:.2} mm");
    assert!(sum_mm / f64::from(samples.max(1)) <= 2.0);
}
