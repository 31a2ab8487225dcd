//! Shared by the whole-system tests: runs the relative search on a simulated drive and
//! measures it against the truth, as `peers.py` does (length error, end-point error,
//! heading drift per metre).

#![allow(dead_code, clippy::unwrap_used)]

pub mod closed_loop;

/// Runs the `groundtrack` binary with `args`, killed (and the test failed) if it is still
/// running after ten minutes: a command that hangs fails its test instead of holding CI.
pub fn groundtrack(args: &[&str]) -> std::process::Output {
    groundtrack_within(args, std::time::Duration::from_secs(600))
}

/// [`groundtrack`], killed after `limit`.
pub fn groundtrack_within(args: &[&str], limit: std::time::Duration) -> std::process::Output {
    use std::io::Read;
    use std::process::{Command, Stdio};
    use wait_timeout::ChildExt;
    let mut child = Command::new(env!("CARGO_BIN_EXE_groundtrack"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run groundtrack");
    // Read on threads: a child whose output fills a pipe would wait on it for ever.
    let drain = |mut from: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = from.read_to_end(&mut bytes);
            bytes
        })
    };
    let stdout = drain(Box::new(child.stdout.take().unwrap()));
    let stderr = drain(Box::new(child.stderr.take().unwrap()));
    let Some(status) = child.wait_timeout(limit).unwrap() else {
        let _ = child.kill();
        let _ = child.wait();
        panic!("groundtrack {args:?}: still running after {limit:?}, killed");
    };
    std::process::Output {
        status,
        stdout: stdout.join().unwrap(),
        stderr: stderr.join().unwrap(),
    }
}

use groundtrack_tracker::{GrayImage, ImagePose, Step, Tracker, TrackerConfig};
use groundtrack_vehicle::sim::{Floor, Scenario, SimConfig, SimWorld, expected_image_motion};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame, Pose2};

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
    pub frames: usize,
    pub distance_m: f64,
    pub length_error_pct: f64,
    pub end_error_pct: f64,
    pub heading_drift_deg_per_m: f64,
    pub lost_frames: usize,
    pub min_quality: f32,
    pub steps: Vec<Step>,
    pub truth: Vec<(f64, f64, f64)>,
}

/// A floor of one texture under a straight route.
pub fn floor_scenario(floor: Floor) -> Scenario {
    let mut s = Scenario::build("straight", 1).unwrap();
    s.floor = floor;
    s
}

/// Drives `scenario`'s world by `script` and tracks every frame.
pub fn run(scenario: Scenario, script: &Script, seed: u64) -> Odometry {
    run_config(scenario, script, seed, TrackerConfig::for_frame(512, 480))
}

/// [`run`] with a given tracker configuration.
pub fn run_config(
    scenario: Scenario,
    script: &Script,
    seed: u64,
    tracker_config: TrackerConfig,
) -> Odometry {
    run_sim(
        scenario,
        script,
        SimConfig {
            seed,
            ..SimConfig::default()
        },
        tracker_config,
    )
}

/// [`run`] with given simulator and tracker configurations.
pub fn run_sim(
    scenario: Scenario,
    script: &Script,
    config: SimConfig,
    tracker_config: TrackerConfig,
) -> Odometry {
    let camera = config.camera.clone();
    let mut world = SimWorld::new(scenario, config);
    let mut tracker = Tracker::new(tracker_config).unwrap();
    let ff = camera.flat_field(200.0);
    tracker
        .set_flat_field(&GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).unwrap())
        .unwrap();
    run_with(&mut world, &mut tracker, script, |_, _| {})
}

/// A tracker for the simulator's camera, flat-field corrected.
pub fn tracker_for(world: &SimWorld) -> Tracker {
    let camera = &world.config().camera;
    let mut tracker = Tracker::new(TrackerConfig::for_frame(camera.width, camera.height)).unwrap();
    let ff = camera.flat_field(200.0);
    let view = GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).unwrap();
    tracker.set_flat_field(&view).unwrap();
    tracker
}

/// Like [`run`] with a given world and tracker; `tamper` may change each frame before
/// tracking (cover the lens, freeze the camera).
pub fn run_with(
    world: &mut SimWorld,
    tracker: &mut Tracker,
    script: &Script,
    mut tamper: impl FnMut(usize, &mut Frame),
) -> Odometry {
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
            .unwrap();
        world.capture(&mut frame).unwrap();
        tamper(out.frames, &mut frame);
        let camera = world.truth().camera;
        let origin = *first.get_or_insert(camera);
        out.truth
            .push(expected_image_motion(&origin, &camera, mm_per_px));
        let img = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        )
        .unwrap();
        let step = tracker.process(&img).unwrap();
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
    let (e, t) = (est.last().unwrap(), out.truth.last().unwrap());
    out.distance_m = lt * mm_per_px / 1000.0;
    out.length_error_pct = (le - lt).abs() / lt * 100.0;
    out.end_error_pct = (e.0 - t.0).hypot(e.1 - t.1) / lt * 100.0;
    out.heading_drift_deg_per_m = (e.2 - t.2).abs().to_degrees() / out.distance_m;
    out
}

/// A fresh, empty directory for one test's files.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("groundtrack-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Straight ahead.
pub fn straight(_: f64) -> f64 {
    0.0
}

/// S-curves both ways: left and right turns of about 1.5 m radius, 5 m a period.
pub fn s_curves(s: f64) -> f64 {
    40.0 * (std::f64::consts::TAU * s / 5.0).sin()
}

/// Each tracked frame's step measured against the truth's: the camera's true image motion
/// since the first frame given, in the `track` convention, beside the tracker's pose.
#[derive(Default)]
pub struct StepErrors {
    first: Option<Pose2>,
    last: Option<((f64, f64), (f64, f64))>,
}

impl StepErrors {
    /// The frame whose camera truly was at `camera` and whose estimate is `pose`: how far
    /// (px) the estimate's step from the frame before is from the truth's (`None` on the
    /// first frame).
    pub fn next(&mut self, camera: Pose2, pose: ImagePose, mm_per_px: f64) -> Option<f64> {
        let truth = expected_image_motion(self.first.get_or_insert(camera), &camera, mm_per_px);
        let now = ((truth.0, truth.1), (pose.x_px, pose.y_px));
        let error = self.last.map(|(t0, e0)| {
            ((now.1.0 - e0.0) - (now.0.0 - t0.0)).hypot((now.1.1 - e0.1) - (now.0.1 - t0.1))
        });
        self.last = Some(now);
        error
    }
}
