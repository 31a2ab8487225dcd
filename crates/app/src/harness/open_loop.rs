//! An open-loop drive, the paper's fundamental test: the simulated world driven by a script
//! of throttle and steering, every frame tracked by the relative search alone (no pipeline,
//! no correction), and the odometry measured against the truth as `peers.py` does — the
//! length error, the end-point error and the heading drift per metre.

use anyhow::{Context, Result, bail};
use groundtrack_control::{ThrottleCurve, ThrottleMap};
use groundtrack_sim::{
    EscParams, Floor, Route, Scenario, Segment, SimConfig, SimWorld, expected_image_motion,
};
use groundtrack_tracker::{Step, Tracker, TrackerConfig};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame, Pose2};

use crate::frame_view::gray;
use crate::speed_drive::{SpeedDrive, THROTTLES, speed_drive};

/// How the vehicle is driven: throttle and steering as functions of the distance so far.
pub struct Script {
    /// Throttle in servo units (1 unit = 0.01 m/s).
    pub throttle: i8,
    /// Opposite-phase steering in servo units at distance `s` metres.
    pub steer: fn(f64) -> f64,
    /// Stop after this distance.
    pub distance_m: f64,
}

/// Figures of one run.
#[derive(Clone, Debug, Default)]
pub struct Odometry {
    /// Frames tracked.
    pub frames: usize,
    /// The distance truly driven, metres.
    pub distance_m: f64,
    /// The estimated path's length against the true one's, percent.
    pub length_error_pct: f64,
    /// The end point's error over the distance driven, percent.
    pub end_error_pct: f64,
    /// The end heading's error over the distance driven, degrees per metre.
    pub heading_drift_deg_per_m: f64,
    /// Frames on which the tracker lost the floor.
    pub lost_frames: usize,
    /// The lowest match quality of a frame not lost.
    pub min_quality: f32,
    /// The tracker's step on every frame.
    pub steps: Vec<Step>,
    /// The true image motion since the first frame, in the `track` convention (px, px, rad).
    pub truth: Vec<(f64, f64, f64)>,
}

/// `floor` under a straight route of 10 m (a scenario without gates; the floor is not
/// made again, as building a named scenario would).
pub fn straight_on(floor: Floor) -> Scenario {
    Scenario {
        name: "straight".into(),
        route: Route::from_segments(Pose2::default(), &[Segment::Straight(10.0)]),
        floor,
        route_textures: 1,
        poles: Vec::new(),
        change: None,
    }
}

/// A tracker for the simulator's camera, flat-field corrected.
pub fn tracker_for(world: &SimWorld) -> Result<Tracker> {
    let camera = &world.config().camera;
    let mut tracker = Tracker::new(TrackerConfig::for_frame(camera.width, camera.height))?;
    let ff = camera.flat_field(200.0);
    let view = gray(&ff)?;
    tracker.set_flat_field(&view)?;
    Ok(tracker)
}

/// The throttle map of `config`'s vehicle, measured on `floor` as `calibrate speed`
/// measures a real one's: a speed drive followed by the relative search.
pub fn measure_speeds(floor: Floor, config: SimConfig) -> Result<SpeedDrive> {
    let mut world = SimWorld::new(straight_on(floor), config);
    let mut tracker = tracker_for(&world)?;
    let cam = world.config().camera.clone();
    let size = (cam.width, cam.height);
    speed_drive(
        &mut tracker,
        size,
        cam.frame_period_s(),
        cam.mm_per_px,
        |command, frame| {
            world.send(&command).context("the simulated drive")?;
            world.capture(frame).context("the simulated camera")?;
            Ok(())
        },
    )
}

/// The throttle map `calibrate speed` finds for the simulated ESC `esc`, taken from its
/// model instead of driving: its speeds at the calibration's throttles, from the edge of its
/// dead zone on. A speed drive measures each within 0.5 % of these
/// (`tests/accuracy/calibration.rs`); a run takes them so as not to spend 2–3 s driving.
pub fn known_speeds(esc: &EscParams) -> Result<ThrottleMap> {
    let curve = |sign: f64, way: usize| {
        let dead = esc.dead_zone_units[way];
        let mut points = vec![(dead, 0.0)];
        for u in THROTTLES.map(f64::from).into_iter().filter(|&u| u > dead) {
            points.push((u, esc.speed_mps(sign * u, 0.0).abs()));
        }
        ThrottleCurve::new(points).context("the simulated ESC's throttle map")
    };
    Ok(ThrottleMap {
        forward: curve(1.0, 0)?,
        reverse: curve(-1.0, 1)?,
    })
}

/// Drives `world` by `script` and tracks every frame with `tracker`; `tamper` may change
/// each frame before tracking (cover the lens, freeze the camera).
pub fn drive(
    world: &mut SimWorld,
    tracker: &mut Tracker,
    script: &Script,
    mut tamper: impl FnMut(usize, &mut Frame),
) -> Result<Odometry> {
    let mm_per_px = world.config().camera.mm_per_px;
    let mut frame = Frame::new(world.width(), world.height());
    let mut out = Odometry {
        min_quality: 1.0,
        ..Odometry::default()
    };
    let mut first: Option<Pose2> = None;
    loop {
        let s = world.truth().distance_m;
        if s >= script.distance_m {
            break;
        }
        let steer = (script.steer)(s);
        world
            .send(&DriveCommand::from_units(
                steer,
                -steer,
                f64::from(script.throttle),
            ))
            .context("the simulated drive")?;
        world.capture(&mut frame).context("the simulated camera")?;
        tamper(out.frames, &mut frame);
        let camera = world.truth().camera;
        let origin = *first.get_or_insert(camera);
        out.truth
            .push(expected_image_motion(&origin, &camera, mm_per_px));
        let img = gray(&frame)?;
        let step = tracker.process(&img)?;
        if step.lost.is_some() {
            out.lost_frames += 1;
        } else if out.frames > 0 {
            out.min_quality = out.min_quality.min(step.quality);
        }
        out.steps.push(step);
        out.frames += 1;
    }
    let est: Vec<(f64, f64, f64)> = out
        .steps
        .iter()
        .map(|s| (s.pose.x_px, s.pose.y_px, s.pose.theta_rad))
        .collect();
    let length = |t: &[(f64, f64, f64)]| {
        t.windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum::<f64>()
    };
    let (le, lt) = (length(&est), length(&out.truth));
    let (Some(e), Some(t), true) = (est.last(), out.truth.last(), lt > 0.0) else {
        bail!("the drive of {} m moved nowhere", script.distance_m);
    };
    out.distance_m = lt * mm_per_px / 1000.0;
    out.length_error_pct = (le - lt).abs() / lt * 100.0;
    out.end_error_pct = (e.0 - t.0).hypot(e.1 - t.1) / lt * 100.0;
    out.heading_drift_deg_per_m = (e.2 - t.2).abs().to_degrees() / out.distance_m;
    Ok(out)
}

/// Straight ahead.
pub fn straight(_: f64) -> f64 {
    0.0
}

/// S-curves both ways: left and right turns of about 1.5 m radius, 5 m a period.
pub fn s_curves(s: f64) -> f64 {
    40.0 * (std::f64::consts::TAU * s / 5.0).sin()
}
