//! Accuracy of the relative search (visual odometry) on simulator runs with the realistic
//! camera: 10 m straight at 0.26 m/s and at 0.9 m/s, and 10 m of S-curves both ways, on
//! every procedural floor. Bounds just above the worst measured (0.152 %, the barrel
//! distortion; 0.125 °/m, wood of seed 2 at 0.9 m/s, 0.106 before decision 0017's change
//! of rounding moved it), well inside issue 3's 0.5 % and
//! 0.2 °/m (paper: 0.99 %, 0.44 °/m on wood grain). Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use crate::common::{Odometry, Script, floor_scenario, run, run_config, s_curves, straight};
use groundtrack_sim::{Floor, Material};
use groundtrack_tracker::TrackerConfig;

const MAX_LENGTH_ERROR_PCT: f64 = 0.23;
const MAX_HEADING_DRIFT_DEG_PER_M: f64 = 0.16;

fn drive(material: Material, throttle: i8, steer: fn(f64) -> f64, what: &str) -> Odometry {
    drive_seed(material, 1, throttle, steer, what)
}

/// A 10 m run on `material`'s floor made from `seed` (the sensor noise too).
fn drive_seed(
    material: Material,
    seed: u64,
    throttle: i8,
    steer: fn(f64) -> f64,
    what: &str,
) -> Odometry {
    let floor = Floor::uniform(material.generate(seed, 2048).unwrap());
    let o = run(
        floor_scenario(floor),
        &Script {
            throttle,
            steer,
            distance_m: 10.0,
        },
        seed,
    );
    println!(
        "{:8} seed {seed} {what:22} {:.2} m: distance error {:.3} %, end-point error {:.3} %, heading drift {:.3} °/m, \
         lost frames {}, lowest quality {:.2}",
        material.name(),
        o.distance_m,
        o.length_error_pct,
        o.end_error_pct,
        o.heading_drift_deg_per_m,
        o.lost_frames,
        o.min_quality
    );
    o
}

fn check(o: &Odometry, what: &str) {
    assert!(
        (o.distance_m - 10.0).abs() < 0.1,
        "{what}: drove {:.2} m",
        o.distance_m
    );
    check_bounds(o, what);
}

fn check_bounds(o: &Odometry, what: &str) {
    assert_eq!(o.lost_frames, 0, "{what}: lost frames");
    assert!(
        o.length_error_pct <= MAX_LENGTH_ERROR_PCT,
        "{what}: distance error {:.3} %",
        o.length_error_pct
    );
    assert!(
        o.heading_drift_deg_per_m <= MAX_HEADING_DRIFT_DEG_PER_M,
        "{what}: heading drift {:.3} °/m",
        o.heading_drift_deg_per_m
    );
}

fn all_drives(material: Material) {
    let runs = [
        (26, straight as fn(f64) -> f64, "straight 0.26 m/s"),
        (90, straight, "straight 0.9 m/s"),
        (26, s_curves, "S-curves 0.26 m/s"),
        (90, s_curves, "S-curves 0.9 m/s"),
    ];
    for (throttle, steer, what) in runs {
        let o = drive(material, throttle, steer, what);
        check(&o, &format!("{} {what}", material.name()));
    }
}

#[test]
fn wood_grain() {
    all_drives(Material::WoodGrain);
}

#[test]
fn carpet_tile() {
    all_drives(Material::CarpetTile);
}

#[test]
fn asphalt() {
    all_drives(Material::Asphalt);
}

#[test]
fn concrete() {
    all_drives(Material::Concrete);
}

#[test]
fn brick_pavers() {
    all_drives(Material::BrickPavers);
}

#[test]
fn gravel() {
    all_drives(Material::Gravel);
}

#[test]
fn grass_soil() {
    all_drives(Material::GrassSoil);
}

/// The bounds hold on other floors of the same kinds, not just the first: the three with
/// the weakest or most one-sided gradients, another seed, fast, straight and in reverse
/// (before the frames were smoothed, wood grain of seed 2 drifted 0.23 °/m here).
#[test]
fn other_floors_of_the_hardest_kinds() {
    for m in [
        Material::WoodGrain,
        Material::Concrete,
        Material::BrickPavers,
    ] {
        for (throttle, what) in [(90, "straight 0.9 m/s"), (-90, "reverse 0.9 m/s")] {
            let o = drive_seed(m, 2, throttle, straight, what);
            check(&o, &format!("{} seed 2 {what}", m.name()));
        }
    }
}

/// Frame sizes other than 512×480 work: the tracking areas and groups scale with the frame
/// (here 320×240: areas 240×120, 480 pixels a group, D = 60 px). The heading's precision
/// goes with the lever arms (0.625×) and √N (0.79×), so its bound doubles: 0.4 °/m.
#[test]
fn a_smaller_camera_tracks_too() {
    use groundtrack_sim::{CameraConfig, SimConfig};
    use groundtrack_tracker::TrackerConfig;
    let floor = Floor::uniform(Material::Asphalt.generate(1, 2048).unwrap());
    let camera = CameraConfig {
        width: 320,
        height: 240,
        ..CameraConfig::default()
    };
    let sim = SimConfig {
        camera,
        ..SimConfig::default()
    };
    let script = Script {
        throttle: 26,
        steer: s_curves,
        distance_m: 5.0,
    };
    let o = common::run_sim(
        floor_scenario(floor),
        &script,
        sim,
        TrackerConfig::for_frame(320, 240),
    );
    println!(
        "320x240 S-curves: distance error {:.3} %, heading drift {:.3} °/m, lost frames {}",
        o.length_error_pct, o.heading_drift_deg_per_m, o.lost_frames
    );
    assert_eq!(o.lost_frames, 0);
    assert!(o.length_error_pct <= MAX_LENGTH_ERROR_PCT);
    assert!(o.heading_drift_deg_per_m <= MAX_HEADING_DRIFT_DEG_PER_M);
}

/// The paper's search as published (`--search paper`: the whole window every frame, whole
/// pixels and steps, levels as selected, no smoothing) beside ours on the same drives of
/// every floor, with the default camera's flicker: ours measures the distance better over
/// them all and within 0.005 % on each, and drifts less in heading over them all. Measured
/// (2026-12-15): distance 2.166 % summed against ours 1.914 (the paper's the better on
/// brick straight, 0.101 against 0.104 %); heading 1.906 °/m summed against ours 0.237, 8.0
/// times (5.6 in steady light, before decision 0018), ours the better on every drive;
/// 156 s, so run with `--ignored`.
#[test]
#[ignore = "a comparison for the README, 145 s: run with --ignored"]
fn the_papers_search_beside_ours() {
    let (mut ours_total, mut paper_total) = (0.0, 0.0);
    let (mut ours_length, mut paper_length) = (0.0, 0.0);
    for material in Material::ALL {
        for (throttle, steer, what) in [
            (26, straight as fn(f64) -> f64, "straight 0.26 m/s"),
            (90, s_curves, "S-curves 0.9 m/s"),
        ] {
            let floor = || Floor::uniform(material.generate(1, 2048).unwrap());
            let script = Script {
                throttle,
                steer,
                distance_m: 10.0,
            };
            let ours = run(floor_scenario(floor()), &script, 1);
            let paper = run_config(
                floor_scenario(floor()),
                &script,
                1,
                TrackerConfig::paper(512, 480),
            );
            println!(
                "{:8} {what:18} paper's search {:.3} % / {:.3} °/m, lost {}; ours {:.3} % / {:.3} °/m",
                material.name(),
                paper.length_error_pct,
                paper.heading_drift_deg_per_m,
                paper.lost_frames,
                ours.length_error_pct,
                ours.heading_drift_deg_per_m
            );
            // The barrel distortion both share is most of the distance error (0.14 %).
            assert!(
                ours.length_error_pct <= paper.length_error_pct + 0.005,
                "{} {what}",
                material.name()
            );
            ours_length += ours.length_error_pct;
            paper_length += paper.length_error_pct;
            ours_total += ours.heading_drift_deg_per_m;
            paper_total += paper.heading_drift_deg_per_m;
        }
    }
    println!(
        "heading drift summed over the drives: paper's {paper_total:.3} °/m, ours {ours_total:.3}; \
         distance error summed: paper's {paper_length:.3} %, ours {ours_length:.3}"
    );
    assert!(
        ours_length < paper_length,
        "distance: paper's {paper_length:.3}, ours {ours_length:.3}"
    );
    assert!(
        paper_total >= 5.3 * ours_total,
        "paper's {paper_total:.3}, ours {ours_total:.3}"
    );
}
