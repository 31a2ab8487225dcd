//! `groundtrack calibrate` on the simulated camera: the flat field averaged from frames of
//! a plain sheet evens out the LED fall-off, and tracking through it is as good as with a
//! camera that has none; the scale found from a straight drive is the camera's. Run in
//! release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::path::Path;

use crate::common::{Odometry, Script, floor_scenario, run_with, s_curves};
use groundtrack::commands::calibrate::{
    average, corrected, evenness, sim_over_a_sheet, tracker_with,
};
use groundtrack::files::config::RunConfig;
use groundtrack_sim::{CameraConfig, Floor, Material, SimConfig, SimWorld};
use groundtrack_tracker::Tracker;
use groundtrack_vehicle::{Camera, Frame};

fn sim_config(text: &str) -> RunConfig {
    RunConfig::parse(text, Path::new("vehicle.toml")).unwrap()
}

#[test]
fn the_flat_field_evens_out_the_led_fall_off() {
    let config = sim_config("[camera]\nsource = \"sim\"\n");
    let mut sheet = sim_over_a_sheet(&config.camera, 1).unwrap();
    let ff = average(&mut sheet, 70).unwrap();
    let mut frame = Frame::new(ff.width, ff.height);
    sheet.capture(&mut frame).unwrap();
    let raw: Vec<f64> = frame.data.iter().map(|&v| f64::from(v)).collect();
    let before = evenness(&raw, frame.width as usize);
    let after = evenness(&corrected(&frame, &ff), frame.width as usize);
    println!(
        "the sheet as seen: {:.1} % to {:.1} % of its mean; flat-field corrected: {:.2} % to {:.2} %",
        before.min * 100.0,
        before.max * 100.0,
        after.min * 100.0,
        after.max * 100.0
    );
    // The default camera loses a quarter of the light at the corners.
    assert!(before.spread() > 0.15, "{before:?}");
    // Measured 0.5 %: what is left is the frame's own noise and flicker.
    assert!(after.spread() < 0.008, "{after:?}");
}

/// S-curves on wood grain, tracked with `tracker`, by a camera of `camera`.
fn drive(camera: CameraConfig, tracker: &mut Tracker) -> Odometry {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    let config = SimConfig {
        camera,
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(floor_scenario(floor), config);
    let script = Script {
        throttle: 26,
        steer: s_curves,
        distance_m: 5.0,
    };
    run_with(&mut world, tracker, &script, |_, _| {})
}

#[test]
fn tracking_through_the_calibrated_flat_field_matches_a_camera_without_fall_off() {
    let config = sim_config("[camera]\nsource = \"sim\"\n");
    let ff = average(&mut sim_over_a_sheet(&config.camera, 1).unwrap(), 70).unwrap();
    let vignetted = drive(
        CameraConfig::default(),
        &mut tracker_with(&config.camera, &ff).unwrap(),
    );
    let even_camera = CameraConfig {
        led_falloff: 0.0,
        ..CameraConfig::default()
    };
    let mut even = Frame::new(ff.width, ff.height);
    even.data.fill(200);
    let clean = drive(
        even_camera,
        &mut tracker_with(&config.camera, &even).unwrap(),
    );
    for (what, o) in [
        ("fall-off + flat field", &vignetted),
        ("no fall-off", &clean),
    ] {
        println!(
            "{what:22} end-point error {:.3} %, distance error {:.3} %, heading drift {:.3} °/m",
            o.end_error_pct, o.length_error_pct, o.heading_drift_deg_per_m
        );
    }
    assert_eq!(vignetted.lost_frames, 0);
    // Within 10 % asked; measured 1.6 % apart (0.192 against 0.189 %) and the same
    // distance error.
    let within = |a: f64, b: f64| (a - b).abs() <= 0.025 * b;
    assert!(within(vignetted.end_error_pct, clean.end_error_pct));
    assert!(within(vignetted.length_error_pct, clean.length_error_pct));
}

#[test]
fn calibrate_writes_the_flat_field_and_finds_the_scale_within_0_2_percent() {
    let dir = common::temp_dir("calibrate");
    let config = dir.join("sim.toml");
    std::fs::write(
        &config,
        "[camera]\nsource = \"sim\"\n[sim]\nscenario = \"straight\"\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let o = common::groundtrack(&["calibrate", "flat-field", "--config", config]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = image::open(dir.join("flat-field.png"))
        .unwrap()
        .into_luma8();
    assert_eq!(png.dimensions(), (512, 480));
    // The centre is brighter than the corners by the LED fall-off.
    assert!(png.get_pixel(256, 240)[0] > png.get_pixel(2, 2)[0] + 30);

    let o = common::groundtrack(&["calibrate", "scale", "--config", config, "--length-m", "10"]);
    let out = String::from_utf8_lossy(&o.stdout);
    println!("{out}");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let off: f64 = out
        .split("which gives ")
        .nth(1)
        .and_then(|s| s.split(": ").nth(1))
        .and_then(|s| s.split(" %").next())
        .unwrap()
        .parse()
        .unwrap();
    // Measured +0.136 %: the barrel distortion, which the scale takes in.
    assert!(off.abs() < 0.2, "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}
