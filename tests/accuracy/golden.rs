//! Golden logs: a short repeat of a taught path (0.12 m straight, then 10° of a 0.4 m
//! arc: about 150 frames), logged at a reduced frame size (224 × 216 at 0.78 mm a pixel,
//! the smallest the absolute search's ±25 mm allows; a fifth of the bytes of 512 × 480)
//! and committed under `assets/golden/` (the floor's texture barely compresses: about
//! 34 kB a frame). Each is replayed and every pose, correction and
//! command compared with the logged ones, so a change to any algorithm that moves a result
//! fails here, naming the first frame and topic where it moved. After a change that is
//! meant to move them, write them anew with
//! `cargo test --release --test accuracy -- --ignored golden::write_the_golden_logs` and say why in
//! the commit. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::path::{Path, PathBuf};
use std::sync::Arc;

use groundtrack::commands::replay::{compare, replay};
use groundtrack::files::mcap_log::{TAUGHT_PATH, read_head, read_outputs};
use groundtrack::files::output_file::Overwrite;
use groundtrack::harness::sim_run::{SimRun, simulate, simulate_logged};
use groundtrack_registry::path_file;
use groundtrack_sim::{Route, Scenario, Segment, SimConfig};
use groundtrack_vehicle::Pose2;

/// The golden logs: file name, scenario (its floor), the route's straight (m) and the arc
/// after it (°, radius 0.4 m).
const GOLDEN: [(&str, &str, f64, f64); 1] = [("straight-and-arc.mcap", "indoor", 0.12, 10.0)];

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/golden")
}

fn small_camera() -> SimConfig {
    let mut config = SimConfig::default();
    let cam = &mut config.camera;
    (cam.width, cam.height, cam.mm_per_px) = (224, 216, 2.0 * cam.mm_per_px);
    config
}

fn scenario(name: &str, straight_m: f64, arc_deg: f64) -> Scenario {
    let mut s = Scenario::build(name, 1).unwrap();
    let mut segments = vec![Segment::Straight(straight_m)];
    if arc_deg != 0.0 {
        segments.push(Segment::Arc {
            radius_m: 0.4,
            angle_deg: arc_deg,
        });
    }
    s.route = Route::from_segments(Pose2::default(), &segments);
    s
}

/// Teaches the route, then logs one repeat of the taught path into `file`.
fn write_golden(file: &Path, name: &str, straight_m: f64, arc_deg: f64) {
    let taught = std::env::temp_dir().join(format!("golden-{}.gtpath", std::process::id()));
    simulate(SimRun {
        save_path: Some(taught.clone()),
        ..SimRun::new(scenario(name, straight_m, arc_deg), small_camera())
    })
    .unwrap();
    let path = path_file::load(&taught).unwrap().path;
    let run = SimRun {
        path: Some(path),
        ..SimRun::new(scenario(name, straight_m, arc_deg), small_camera())
    };
    let (outcome, _) = simulate_logged(run, file, Overwrite::Replace, 1, Some(&taught)).unwrap();
    let _ = std::fs::remove_file(&taught);
    println!(
        "{}: {} bytes, {:?}",
        file.display(),
        std::fs::metadata(file).unwrap().len(),
        outcome.report.repeat
    );
}

#[test]
#[ignore = "writes assets/golden/ anew"]
fn write_the_golden_logs() {
    std::fs::create_dir_all(golden_dir()).unwrap();
    for (file, name, straight_m, arc_deg) in GOLDEN {
        write_golden(&golden_dir().join(file), name, straight_m, arc_deg);
    }
}

#[test]
fn the_golden_logs_replay_as_logged() {
    for (file, ..) in GOLDEN {
        let file = golden_dir().join(file);
        let bytes = std::fs::read(&file).unwrap();
        let logged = read_outputs(&bytes).unwrap();
        assert_eq!(logged.stopped, None, "{}", file.display());
        let head = read_head(&bytes).unwrap();
        let path = path_file::parse(&head.attachments[TAUGHT_PATH])
            .unwrap()
            .path;
        let replayed = replay(Arc::new(bytes), &file).unwrap();
        if let Err(e) = compare(&logged.frames, &replayed.outputs, false) {
            panic!("{}: {e}", file.display());
        }
        // What the replay did, in figures: the leg driven to its end, corrections found
        // and small, driven forward and standing when the leg was done.
        let r = &replayed.report;
        assert_eq!(r.repeat.completed_legs, 1, "{}", file.display());
        assert_eq!(r.stopped, None);
        let corrections: Vec<f64> = replayed
            .outputs
            .iter()
            .filter_map(|o| o.absolute.as_ref())
            .filter(|a| a.applied)
            .filter_map(|a| a.error)
            .map(|e| e[0].hypot(e[1]) * small_camera().camera.mm_per_px)
            .collect();
        assert!(
            corrections.len() >= 3,
            "{}: {corrections:?}",
            file.display()
        );
        let largest = corrections.iter().fold(0.0f64, |m, &c| m.max(c));
        assert!(
            largest < 1.0,
            "{}: largest correction {largest:.2} mm",
            file.display()
        );
        // Each image searched where the estimate reached it: within a frame's travel at
        // cruise (3.7 mm) of it, not 25 mm ahead.
        let mm_per_px = small_camera().camera.mm_per_px;
        for a in replayed.outputs.iter().filter_map(|o| o.absolute.as_ref()) {
            let at = path.poses()[a.image_index];
            let mm = (a.before[0] - at.x_px).hypot(a.before[1] - at.y_px) * mm_per_px;
            assert!(
                mm <= 4.0,
                "{}: frame {} searched image {} {mm:.1} mm from it",
                file.display(),
                a.searched_seq,
                a.image_index
            );
        }
        let throttle: Vec<i8> = (replayed.outputs.iter())
            .map(|o| o.command.drive.map_or(0, |d| d[2]))
            .collect();
        let done = replayed.outputs.iter().position(|o| o.command.leg_done);
        let done = done.unwrap();
        let forward = throttle[..done].iter().filter(|&&t| t > 0).count();
        assert!(forward > 100, "{}: {forward} frames driven", file.display());
        assert_eq!(throttle[done], 0, "{}", file.display());
    }
}
