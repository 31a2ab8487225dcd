//! The config file as it is written: one struct a table, every key with its default (the
//! defaults of docs/method.md come from the crates that own them), unknown keys refused. Nothing
//! here is checked beyond its type; [`super::RunConfig`] checks the values.

use std::path::PathBuf;

use groundtrack_control::{ControlParams, FollowParams, SpeedProfile, ThrottleCurve, ThrottleMap};
use groundtrack_registry::SearchConfig;
use serde::{Deserialize, Serialize};

/// The whole file.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawConfig {
    /// `[camera]`.
    pub camera: RawCamera,
    /// `[sim]`.
    pub sim: RawSim,
    /// `[serial]`.
    pub serial: RawSerial,
    /// `[paths]`.
    pub paths: RawPaths,
    /// `[repeat]`.
    pub repeat: RawRepeat,
    /// `[speed]`.
    pub speed: RawSpeed,
    /// `[steering]`.
    pub steering: RawSteering,
    /// `[vehicle]`.
    pub vehicle: RawVehicle,
    /// `[throttle]`.
    pub throttle: RawThrottle,
    /// `[search]`.
    pub search: RawSearch,
    /// `[realtime]`.
    pub realtime: RawRealtime,
}

/// Where frames come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// A V4L2 device.
    #[default]
    V4l2,
    /// The simulated world.
    Sim,
    /// A directory of PNG frames.
    Frames,
}

/// `[camera]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawCamera {
    pub source: SourceKind,
    pub device: String,
    pub frames: Option<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub frame_rate_hz: f64,
    pub exposure_us: u32,
    pub gain: Option<i32>,
    pub mm_per_px: f64,
    pub flat_field: Option<PathBuf>,
}

impl Default for RawCamera {
    fn default() -> Self {
        // method.md §1's camera, as the simulator's default camera has it.
        let sim = groundtrack_sim::CameraConfig::default();
        RawCamera {
            source: SourceKind::V4l2,
            device: "/dev/video0".into(),
            frames: None,
            width: sim.width,
            height: sim.height,
            frame_rate_hz: sim.frame_rate_hz,
            exposure_us: (sim.exposure_ms * 1000.0).round() as u32,
            gain: None,
            mm_per_px: sim.mm_per_px,
            flat_field: None,
        }
    }
}

/// `[sim]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSim {
    pub scenario: String,
    pub seed: u64,
    pub vehicle: String,
}

impl Default for RawSim {
    fn default() -> Self {
        RawSim {
            scenario: "indoor".into(),
            seed: 1,
            vehicle: "ideal".into(),
        }
    }
}

/// `[serial]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSerial {
    pub port: String,
    pub baud: u32,
    pub script: Option<PathBuf>,
}

impl Default for RawSerial {
    fn default() -> Self {
        RawSerial {
            port: "/dev/ttyACM0".into(),
            baud: groundtrack_vehicle::serial::BAUD,
            script: None,
        }
    }
}

/// `[paths]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPaths {
    pub dir: PathBuf,
    pub select: Option<String>,
    pub name: Option<String>,
    pub overwrite: bool,
}

impl Default for RawPaths {
    fn default() -> Self {
        RawPaths {
            dir: "paths".into(),
            select: None,
            name: None,
            overwrite: false,
        }
    }
}

/// `[repeat]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRepeat {
    pub trips: f64,
}

impl Default for RawRepeat {
    fn default() -> Self {
        RawRepeat { trips: 1.0 }
    }
}

/// `[speed]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSpeed {
    pub cruise_mps: f64,
    pub accel_mps2: f64,
    pub creep_mps: f64,
    pub lag_s: f64,
}

impl Default for RawSpeed {
    fn default() -> Self {
        let speed = SpeedProfile::default();
        RawSpeed {
            cruise_mps: speed.cruise_mps,
            accel_mps2: speed.accel_mps2,
            creep_mps: speed.creep_mps,
            lag_s: speed.lag_s,
        }
    }
}

/// `[steering]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSteering {
    pub law: LawKind,
    pub kp: f64,
    pub kr: f64,
    pub limit: f64,
    pub k_lateral_per_m: f64,
    pub k_heading_per_m: f64,
    pub trim_per_m: f64,
    pub predict_s: f64,
    pub max_lateral_mps2: f64,
}

/// `steering.law`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// Along the taught curve.
    #[default]
    Curve,
    /// The paper's.
    Paper,
}

impl Default for RawSteering {
    fn default() -> Self {
        let control = ControlParams::default();
        let curve = FollowParams::default();
        RawSteering {
            law: LawKind::Curve,
            kp: control.kp,
            kr: control.kr,
            limit: control.limit,
            k_lateral_per_m: curve.k_lateral_per_m,
            k_heading_per_m: curve.k_heading_per_m,
            trim_per_m: curve.trim_per_m,
            predict_s: curve.predict_s,
            max_lateral_mps2: curve.max_lateral_mps2,
        }
    }
}

/// `[vehicle]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawVehicle {
    pub wheelbase_m: f64,
    pub max_steer_deg: f64,
    pub camera_ahead_m: f64,
}

impl Default for RawVehicle {
    fn default() -> Self {
        let curve = FollowParams::default();
        RawVehicle {
            wheelbase_m: curve.wheelbase_m,
            max_steer_deg: curve.max_steer_deg,
            camera_ahead_m: curve.camera_ahead_m,
        }
    }
}

/// `[throttle]`: `[throttle units, m/s]` pairs, each way.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawThrottle {
    pub forward: Vec<[f64; 2]>,
    pub reverse: Vec<[f64; 2]>,
}

impl Default for RawThrottle {
    fn default() -> Self {
        let map = ThrottleMap::default();
        let pairs = |c: &ThrottleCurve| c.points().iter().map(|&(u, v)| [u, v]).collect();
        RawThrottle {
            forward: pairs(&map.forward),
            reverse: pairs(&map.reverse),
        }
    }
}

/// `[search]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSearch {
    pub late_ms: f64,
    /// A `groundtrack_registry::QuadrantRule`'s name.
    pub quadrant_rule: String,
    /// A `groundtrack_registry::HeadingFrom`'s name.
    pub heading: String,
    /// A `groundtrack_registry::ExperienceMode`'s name.
    pub experiences: String,
    pub cap_dn: u8,
}

impl Default for RawSearch {
    fn default() -> Self {
        RawSearch {
            late_ms: 0.0,
            quadrant_rule: SearchConfig::default().quadrant_rule.name().into(),
            heading: SearchConfig::default().heading.name().into(),
            experiences: SearchConfig::default().experiences.name().into(),
            cap_dn: SearchConfig::default().cap_dn,
        }
    }
}

/// `[realtime]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRealtime {
    pub priority: u8,
}

impl Default for RawRealtime {
    fn default() -> Self {
        RawRealtime { priority: 50 }
    }
}
