//! Brightness that changes (issue 13, point 5): the simulated camera's signal scaled by
//! ±3 % and shifted by ±5 DN at random from frame to frame, on top of a drift of ±20 % over
//! ten seconds. The relative search is to hold the odometry test's bounds on every floor,
//! with the heading as good as without the flicker. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common::{Odometry, Script, floor_scenario, run_sim, s_curves, straight};
use groundtrack_sim::{CameraConfig, Floor, Material, SimConfig};
use groundtrack_tracker::TrackerConfig;

/// A 10 m run on `material` with the camera's brightness `flickering` or steady (not even
/// the default camera's modest flicker).
fn drive(material: Material, throttle: i8, steer: fn(f64) -> f64, flickering: bool) -> Odometry {
    let floor = Floor::uniform(material.generate(1, 2048).unwrap());
    let camera = if flickering {
        CameraConfig {
            flicker_gain: 0.03,
            flicker_offset_dn: 5.0,
            drift_gain: 0.2,
            drift_period_s: 10.0,
            ..CameraConfig::default()
        }
    } else {
        CameraConfig {
            flicker_gain: 0.0,
            flicker_offset_dn: 0.0,
            drift_gain: 0.0,
            ..CameraConfig::default()
        }
    };
    run_sim(
        floor_scenario(floor),
        &Script {
            throttle,
            steer,
            distance_m: 10.0,
        },
        SimConfig {
            seed: 1,
            camera,
            ..SimConfig::default()
        },
        TrackerConfig::for_frame(512, 480),
    )
}

/// Issue 13's point 5 on `material`: straight at 0.26 m/s and S-curves at 0.9 m/s, 10 m
/// each. Measured on 2026-12-15 (decision 0018), flickering against steady: heading drift
/// within 0.011 °/m of steady light on every floor but wood's S-curves (0.082 against
/// 0.062), length error within 0.002 %, no frame lost. Before the references' levels
/// followed the light, wood drifted 0.262 °/m straight (0.003 steady) and concrete lost 30
/// and 3 frames.
fn holds_in_flicker(material: Material) {
    for (throttle, steer, what) in [
        (26, straight as fn(f64) -> f64, "straight 0.26 m/s"),
        (90, s_curves, "S-curves 0.9 m/s"),
    ] {
        let steady = drive(material, throttle, steer, false);
        let o = drive(material, throttle, steer, true);
        println!(
            "{:8} {what:18} flickering: {:.3} % / {:.3} °/m, lost {}; steady {:.3} % / {:.3} °/m",
            material.name(),
            o.length_error_pct,
            o.heading_drift_deg_per_m,
            o.lost_frames,
            steady.length_error_pct,
            steady.heading_drift_deg_per_m
        );
        let name = format!("{} {what}", material.name());
        assert_eq!(o.lost_frames, 0, "{name}: lost frames");
        assert!(
            o.length_error_pct <= 0.23,
            "{name}: {:.3} %",
            o.length_error_pct
        );
        // The odometry test's bound is far above what either measures (0.10–0.15 %): the
        // flicker moves the length by 0.002 % at most.
        assert!(
            (o.length_error_pct - steady.length_error_pct).abs() <= 0.005,
            "{name}: {:.3} % against {:.3} in steady light",
            o.length_error_pct,
            steady.length_error_pct
        );
        // As good as in steady light, within the spread between floors of a kind.
        assert!(
            o.heading_drift_deg_per_m <= (steady.heading_drift_deg_per_m + 0.03).min(0.16),
            "{name}: {:.3} °/m",
            o.heading_drift_deg_per_m
        );
    }
}

#[test]
fn wood_grain_in_flicker() {
    holds_in_flicker(Material::WoodGrain);
}

#[test]
fn carpet_tile_in_flicker() {
    holds_in_flicker(Material::CarpetTile);
}

#[test]
fn asphalt_in_flicker() {
    holds_in_flicker(Material::Asphalt);
}

#[test]
fn concrete_in_flicker() {
    holds_in_flicker(Material::Concrete);
}

#[test]
fn brick_pavers_in_flicker() {
    holds_in_flicker(Material::BrickPavers);
}

#[test]
fn gravel_in_flicker() {
    holds_in_flicker(Material::Gravel);
}

#[test]
fn grass_soil_in_flicker() {
    holds_in_flicker(Material::GrassSoil);
}
