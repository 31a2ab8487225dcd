//! Teach and repeat in one loop, frame by frame, with every real piece: the virtual pilot
//! teaches the route while the tracker follows and the registrar registers a ground image
//! every 5 cm; then the vehicle, put back at the start with its estimate reset to the
//! path's start, drives the legs by itself, localized by the tracker and corrected by the
//! absolute search whenever it comes within 25 mm of a registered image it has not yet
//! searched on this leg. The threaded pipeline will arrange the same pieces on threads.

use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use groundtrack_control::{
    Direction, Event, Failsafe, Leg, Mode, Modes, Pose, SpeedProfile, SteeringConfig, deviation,
    steer,
};
use groundtrack_registry::{
    Geometry, GroundImage, HalfImage, PathParams, Query, Registrar, SearchConfig, TaughtPath,
    Verdict, corrected, search,
};
use groundtrack_tracker::{GrayImage, ImagePose, Tracker, TrackerConfig};
use groundtrack_vehicle::sim::{
    Phase, PilotStage, Scenario, SimConfig, SimWorld, expected_image_motion,
};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame, Pose2};

/// The absolute search is asked for within this distance of a registered image (SPEC §4).
const SEARCH_RADIUS_MM: f64 = 25.0;

/// A leg of any scenario takes far fewer frames than this (outdoor: 240 m at 0.26 m/s is
/// 65 000); it bounds a vehicle that never arrives.
const LEG_FRAME_LIMIT: u32 = 200_000;

/// What a run measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RepeatReport {
    /// Registered images.
    pub images: usize,
    /// Legs asked for and legs driven to their end.
    pub legs: u32,
    /// See `legs`.
    pub completed_legs: u32,
    /// Absolute searches accepted and rejected.
    pub accepted: u32,
    /// See `accepted`.
    pub rejected: u32,
    /// The pose errors the accepted searches found (mm): mean and max.
    pub found_mm: (f64, f64),
    /// True distance from the taught path while repeating (mm): mean and max, from 0.5 m
    /// into each leg to 5 cm before its end.
    pub deviation_mm: (f64, f64),
    /// Times the body started touching a pole.
    pub pole_contacts: u32,
    /// Frames, simulated and wall-clock seconds.
    pub frames: u64,
    /// See `frames`.
    pub sim_seconds: f64,
    /// See `frames`.
    pub wall_seconds: f64,
    /// Why the vehicle stopped before the end, if it did.
    pub stopped: Option<String>,
}

/// Teaches `scenario` and repeats it for `legs` legs (two per round trip).
pub fn teach_and_repeat(scenario: Scenario, config: SimConfig, legs: u32) -> Result<RepeatReport> {
    let started = Instant::now();
    let mut world = SimWorld::new(scenario, config);
    let camera = world.config().camera.clone();
    let mm_per_px = camera.mm_per_px;
    let mut tracker = Tracker::new(TrackerConfig::for_frame(camera.width, camera.height))?;
    let geometry = Geometry::new(camera.width, camera.height)
        .ok_or_else(|| anyhow!("a {}x{} camera is too small", camera.width, camera.height))?;
    let mut half = HalfImage::new(geometry);
    let ff = camera.flat_field(200.0);
    let ff = gray(&ff)?;
    tracker.set_flat_field(&ff)?;
    half.set_flat_field(&ff)?;
    let params = PathParams::new(camera.width, camera.height, mm_per_px);
    let mut path = TaughtPath::new(params.clone());
    let mut registrar = Registrar::new(&params);
    let mut frame = Frame::new(camera.width, camera.height);
    let mut report = RepeatReport {
        legs,
        ..RepeatReport::default()
    };

    // Teach: the pilot drives from REC to STOP.
    let mut origin = None;
    let mut taught_truth = Vec::new();
    while world.pilot_stage() != PilotStage::Done {
        world.capture(&mut frame).context("camera")?;
        let view = gray(&frame)?;
        let step = tracker.process(&view)?;
        let o = *origin.get_or_insert(world.truth().camera);
        if world.pilot_stage() == PilotStage::Driving && registrar.due(&step.pose) {
            half.load(&view)?;
            path.push(&GroundImage {
                pose: step.pose,
                pixels: half.patch(),
            });
            taught_truth.push(truth_in(&o, &world.truth().camera, mm_per_px));
        }
    }
    let origin = origin.ok_or_else(|| anyhow!("the pilot never drove"))?;
    report.images = path.len();
    let way_points: Vec<Pose> = path
        .poses()
        .iter()
        .map(|p| to_world(p, mm_per_px))
        .collect();

    // Repeat: back at the start, the estimate reset to the path's start.
    world.set_phase(Phase::Repeat);
    world.place_vehicle(world.scenario().route.start());
    tracker.restart(path.poses()[0]);
    let steering = SteeringConfig {
        mm_per_px,
        ..SteeringConfig::default()
    };
    let (speed, failsafe, search_config) = (
        SpeedProfile::default(),
        Failsafe::default(),
        SearchConfig::default(),
    );
    let radius_px = SEARCH_RADIUS_MM / mm_per_px;
    let mut modes = Modes::new(legs, true);
    let play = Event::Play {
        at_start: true,
        at_goal: false,
    };
    modes
        .handle(play)
        .map_err(|r| anyhow!("PLAY refused: {r:?}"))?;
    let (mut found, mut off) = (Stats::default(), Stats::default());
    while let Mode::Repeating { direction, .. } = modes.mode() {
        let mut leg = Leg::new(&way_points, direction, 0.05)
            .ok_or_else(|| anyhow!("the taught path has fewer than two images"))?;
        let mut searched: Option<usize> = None;
        let (mut travelled, mut uncorrected) = (0.0, 0.0);
        let mut last = to_world(&tracker.pose(), mm_per_px);
        let mut finished = false;
        for _ in 0..LEG_FRAME_LIMIT {
            world.capture(&mut frame).context("camera")?;
            report.frames += 1;
            let view = gray(&frame)?;
            let step = tracker.process(&view)?;
            let mut estimate = step.pose;
            let nearest = path.nearest(estimate.x_px, estimate.y_px, radius_px);
            if let Some((i, _)) = nearest.filter(|&(i, _)| searched != Some(i)) {
                searched = Some(i);
                half.load(&view)?;
                let query = Query {
                    reference: path.pixels(i),
                    registered: path.poses()[i],
                    estimate,
                };
                let result = search(&half, &query, &search_config)?;
                if result.verdict == Verdict::Accepted {
                    found.add(result.t_px.0.hypot(result.t_px.1) * mm_per_px);
                    // The search ran on this very frame: no motion since (V = 0 in eq. 5).
                    estimate = corrected(&estimate, &estimate, result.t_px, result.theta_rad);
                    tracker.set_pose(estimate);
                    report.accepted += 1;
                    uncorrected = 0.0;
                } else {
                    report.rejected += 1;
                }
            }
            let now = to_world(&estimate, mm_per_px);
            travelled += now.distance(&last);
            uncorrected += now.distance(&last);
            last = now;
            let (prev, target) = leg.segment(&now);
            let remaining = leg.remaining_m(&now);
            if travelled > 0.5 && remaining > 0.05 {
                let truth = truth_in(&origin, &world.truth().camera, mm_per_px);
                off.add(off_path(&taught_truth, &truth) * 1000.0);
            }
            let dev = deviation(&prev, &target, &now, mm_per_px);
            let lateral_mm = dev.lateral_px * mm_per_px;
            if let Some(reason) = failsafe.check(step.lost.is_some(), uncorrected, lateral_mm) {
                world.send(&DriveCommand::default()).context("drive")?;
                report.stopped = Some(reason.to_string());
                modes
                    .handle(Event::Failsafe(reason))
                    .map_err(|r| anyhow!("failsafe refused: {r:?}"))?;
                break;
            }
            let v = speed.speed(travelled, remaining);
            if v == 0.0 && world.truth().speed_mps.abs() < 1e-3 {
                finished = true;
                break;
            }
            let (front, rear) = steer(&dev, direction, &steering);
            let sign = match direction {
                Direction::Forward => 1.0,
                Direction::Reverse => -1.0,
            };
            world
                .send(&DriveCommand::from_units(front, rear, sign * v * 100.0))
                .context("drive")?;
        }
        if !finished {
            if report.stopped.is_none() {
                report.stopped = Some(format!("a leg did not end in {LEG_FRAME_LIMIT} frames"));
            }
            break;
        }
        report.completed_legs += 1;
        modes
            .handle(Event::LegDone)
            .map_err(|r| anyhow!("leg end refused: {r:?}"))?;
    }
    report.found_mm = found.mean_max();
    report.deviation_mm = off.mean_max();
    report.pole_contacts = world.pole_contacts();
    report.sim_seconds = world.truth().t_s;
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// A view of a camera frame for the tracker and the registry.
fn gray(frame: &Frame) -> Result<GrayImage<'_>> {
    Ok(GrayImage::new(
        frame.width,
        frame.height,
        frame.stride as usize,
        &frame.data,
    )?)
}

/// A running mean and maximum.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    sum: f64,
    max: f64,
    count: u64,
}

impl Stats {
    fn add(&mut self, v: f64) {
        self.sum += v;
        self.max = self.max.max(v);
        self.count += 1;
    }

    fn mean_max(&self) -> (f64, f64) {
        (self.sum / self.count.max(1) as f64, self.max)
    }
}

/// The tracker's image pose in the control's right-handed frame (the first teach frame's
/// camera): the camera looks down, so image x is the vehicle's −x and image y its +y.
pub fn to_world(p: &ImagePose, mm_per_px: f64) -> Pose {
    Pose {
        x_m: -p.x_px * mm_per_px / 1000.0,
        y_m: p.y_px * mm_per_px / 1000.0,
        theta_rad: -p.theta_rad,
    }
}

/// A true camera pose in the control's frame (that of the camera pose `origin`): the
/// simulator's image motion between the two, reflected as the tracker's poses are.
fn truth_in(origin: &Pose2, camera: &Pose2, mm_per_px: f64) -> Pose {
    let (x_px, y_px, theta_rad) = expected_image_motion(origin, camera, mm_per_px);
    to_world(
        &ImagePose {
            x_px,
            y_px,
            theta_rad,
        },
        mm_per_px,
    )
}

/// Distance from `p` to the polyline through `points`, metres.
pub fn off_path(points: &[Pose], p: &Pose) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (ux, uy) = (b.x_m - a.x_m, b.y_m - a.y_m);
            let t = (((p.x_m - a.x_m) * ux + (p.y_m - a.y_m) * uy)
                / (ux * ux + uy * uy).max(1e-18))
            .clamp(0.0, 1.0);
            (p.x_m - a.x_m - t * ux).hypot(p.y_m - a.y_m - t * uy)
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reflected into the control's frame, the simulator's image motion is the camera's
    /// displacement and turn seen from the first camera pose (right-handed, metres).
    #[test]
    fn image_poses_map_onto_the_true_frame() {
        let origin = Pose2 {
            x_m: 1.0,
            y_m: 2.0,
            theta_rad: 0.7,
        };
        let camera = Pose2 {
            x_m: 1.3,
            y_m: 1.8,
            theta_rad: 0.4,
        };
        let (s, c) = origin.theta_rad.sin_cos();
        let (dx, dy) = (camera.x_m - origin.x_m, camera.y_m - origin.y_m);
        let expected = Pose {
            x_m: c * dx + s * dy,
            y_m: -s * dx + c * dy,
            theta_rad: camera.theta_rad - origin.theta_rad,
        };
        let got = truth_in(&origin, &camera, 0.390625);
        assert!(got.distance(&expected) < 1e-12);
        assert!((got.theta_rad - expected.theta_rad).abs() < 1e-12);
    }
}
