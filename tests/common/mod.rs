//! Shared by the whole-system tests: runs the relative search on a simulated drive and
//! measures it against the truth, as `peers.py` does (length error, end-point error,
//! heading drift per metre); and every launch of a program, with its time limit
//! ([`process`]).

#![allow(dead_code, clippy::unwrap_used)]

pub mod closed_loop;
pub mod process;

#[allow(unused_imports)] // each test binary uses some
pub use process::{
    LIMIT, Spawned, binary, drain, groundtrack, groundtrack_within, output_within, skipped,
};

#[allow(unused_imports)] // each test binary uses some
pub use groundtrack::harness::open_loop::{Odometry, Script, s_curves, straight};
use groundtrack_sim::{Floor, Scenario, SimConfig, SimWorld, expected_image_motion};
use groundtrack_tracker::{GrayImage, ImagePose, Tracker, TrackerConfig};
use groundtrack_vehicle::{Frame, Pose2};

/// A floor of one texture under a straight route.
pub fn floor_scenario(floor: Floor) -> Scenario {
    groundtrack::harness::open_loop::straight_on(floor)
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
    groundtrack::harness::open_loop::tracker_for(world).unwrap()
}

/// Like [`run`] with a given world and tracker; `tamper` may change each frame before
/// tracking (cover the lens, freeze the camera).
pub fn run_with(
    world: &mut SimWorld,
    tracker: &mut Tracker,
    script: &Script,
    tamper: impl FnMut(usize, &mut Frame),
) -> Odometry {
    groundtrack::harness::open_loop::drive(world, tracker, script, tamper).unwrap()
}

/// The bound on frame-in → command-out at p99 (ms) of a run in real time on the whole
/// pipeline (`tests/live.rs`, `tests/watched.rs`, `tests/loaded.rs`): the frame's deadline
/// at 70 Hz, so that no more than one command in a hundred is late, the machine's stalls
/// included. The p99 is a figure of the machine's speed: 1.16–1.71 ms on a normal day, 3.1–3.7
/// in this VM's slow hours, 5.78 in a CI run (where 5.5 failed); the frame path's own budget
/// (1 ms at p99) is held by `cargo bench --bench frame_path`, not here.
pub const P99_BOUND_MS: f64 = 1000.0 / 70.0;

/// A fresh, empty directory for one test's files.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("groundtrack-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
