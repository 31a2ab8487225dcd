//! The `run` config: a TOML file parsed into its raw form (`raw`, every key with its
//! default, unknown keys refused), then checked once into the typed [`RunConfig`] that the
//! rest of `run` takes — ripgrep's lowargs/hiargs. Every error is one line naming the file,
//! the key and what was expected. `groundtrack run --print-config` prints [`TEMPLATE`], a
//! complete, commented config of the defaults (a test keeps the two the same).

mod raw;

use std::fmt::Display;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Result, anyhow, bail};
use groundtrack_control::{
    ControlParams, FollowParams, Law, SpeedProfile, ThrottleCurve, ThrottleMap,
};
use groundtrack_registry::{ExperienceMode, HeadingFrom, QuadrantRule, SearchConfig};
use groundtrack_sim::{CameraConfig, Scenario, SimConfig, VehicleModel, VehicleParams};
use groundtrack_vehicle::v4l2::V4l2Settings;

use crate::bounds::{
    self, ACCEL_MPS2, BAUD, Bound, CAMERA_AHEAD_M, CAP_DN, CRUISE_MPS, EXPOSURE_US, FRAME_RATE_HZ,
    FRAME_SIDE, KP, KR, LAG_S, LATERAL_MPS2, MAX_STEER_DEG, MM_PER_PX, PER_M, PREDICT_S, PRIORITY,
    SEARCH_LATE_MS, STEER_LIMIT, WHEELBASE_M, creep,
};
use crate::files::input_file;
use crate::files::output_file::Overwrite;
use raw::{LawKind, RawConfig, SourceKind};

/// The config of the defaults, with a comment on every key.
pub const TEMPLATE: &str = include_str!("../../../../../assets/vehicle.toml");

/// A config file can be at most this big.
const MAX_BYTES: u64 = 1 << 20;

/// Where the frames come from.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraSource {
    /// A V4L2 device: its path or its driver's name for it, the fixed exposure and gain.
    V4l2 {
        /// Path (`/dev/video0`) or name.
        device: String,
        /// Exposure, microseconds.
        exposure_us: u32,
        /// Gain in the driver's units; `None` leaves it.
        gain: Option<i32>,
    },
    /// The simulated world of a scenario, moved by what the microcontroller applies.
    Sim {
        /// The scenario's name.
        scenario: String,
        /// Its seed.
        seed: u64,
        /// The simulated vehicle.
        vehicle: VehicleModel,
    },
    /// PNG frames of a directory, in name order, at the frame rate.
    Frames {
        /// The directory.
        dir: PathBuf,
    },
}

/// The camera's geometry and where its frames come from.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSetup {
    /// The source.
    pub source: CameraSource,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Ground size of a pixel, mm.
    pub mm_per_px: f64,
    /// The flat-field reference image, if there is one.
    pub flat_field: Option<PathBuf>,
}

impl CameraSetup {
    /// The time between frames.
    pub fn frame_period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.frame_rate_hz)
    }

    /// The V4L2 device and what to ask of it, when the camera is one.
    pub fn v4l2(&self) -> Option<(&str, V4l2Settings)> {
        let CameraSource::V4l2 {
            device,
            exposure_us,
            gain,
        } = &self.source
        else {
            return None;
        };
        let settings = V4l2Settings {
            width: self.width,
            height: self.height,
            frame_rate_hz: self.frame_rate_hz,
            exposure_us: *exposure_us,
            gain: *gain,
        };
        Some((device, settings))
    }

    /// The simulated world of this camera's geometry, `seed` and `vehicle` (the rest the
    /// simulator's realistic defaults).
    pub fn simulated(&self, seed: u64, vehicle: VehicleModel) -> SimConfig {
        SimConfig {
            camera: CameraConfig {
                width: self.width,
                height: self.height,
                mm_per_px: self.mm_per_px,
                frame_rate_hz: self.frame_rate_hz,
                ..CameraConfig::default()
            },
            seed,
            vehicle: VehicleParams::of(vehicle),
            ..SimConfig::default()
        }
    }
}

/// The microcontroller.
#[derive(Clone, Debug, PartialEq)]
pub enum SerialSetup {
    /// A serial port.
    Port {
        /// Its path.
        path: String,
        /// Its baud rate.
        baud: u32,
    },
    /// `groundtrack mcu-sim` started by `run`, with this script of buttons and RC.
    McuSim {
        /// The script, if any.
        script: Option<PathBuf>,
    },
}

/// The `run` config, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// The file it came from.
    pub file: PathBuf,
    /// The camera.
    pub camera: CameraSetup,
    /// The microcontroller.
    pub serial: SerialSetup,
    /// Where paths are kept.
    pub paths_dir: PathBuf,
    /// The path PLAY repeats (`None`: the newest).
    pub select: Option<String>,
    /// The name a taught path gets (`None`: `path-NNN`).
    pub teach_as: Option<String>,
    /// Whether teaching may replace a path of that name.
    pub overwrite: Overwrite,
    /// Legs PLAY drives.
    pub legs: NonZeroU32,
    /// Speeds and steering gains.
    pub control: ControlParams,
    /// The real-time thread's SCHED_FIFO priority, if it is to be asked for.
    pub priority: Option<u8>,
    /// Each absolute search's result is taken no sooner than this after its frame.
    pub search_late: Duration,
    /// Which quadrants of an absolute search must agree.
    pub quadrant_rule: QuadrantRule,
    /// How the estimate takes an accepted search's turn.
    pub heading: HeadingFrom,
    /// Whether the path learns from its repeats.
    pub experiences: ExperienceMode,
    /// The absolute search's cap on each pixel's difference, DN.
    pub cap_dn: u8,
}

impl RunConfig {
    /// The absolute search's parameters this config asks for.
    pub fn search(&self) -> SearchConfig {
        SearchConfig {
            quadrant_rule: self.quadrant_rule,
            heading: self.heading,
            experiences: self.experiences,
            cap_dn: self.cap_dn,
            ..SearchConfig::default()
        }
    }

    /// Reads and checks `file`.
    pub fn load(file: &Path) -> Result<RunConfig> {
        let text = input_file::read_text(file, MAX_BYTES, "config")?;
        RunConfig::parse(&text, file)
    }

    /// Parses and checks `text`, the contents of `file` (relative paths in it are taken
    /// from the file's directory).
    pub fn parse(text: &str, file: &Path) -> Result<RunConfig> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| s.start).unwrap_or(0);
            let (line, key) = key_at(text, at);
            let message = e.message().trim_end_matches('\n').replace('\n', " ");
            anyhow::anyhow!("{}:{line}: {key}{message}", file.display())
        })?;
        let base = file.parent().unwrap_or(Path::new(""));
        check(raw, file, base)
    }
}

/// The line (from 1) at byte `offset` of `text`, and the key there as `table.key: ` (empty
/// when there is none, e.g. a syntax error).
fn key_at(text: &str, offset: usize) -> (usize, String) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let table = before
        .lines()
        .map(str::trim)
        .rfind(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_owned());
    if line.starts_with('[') {
        return (
            line_no,
            format!("[{}]: ", line.trim_matches(|c| c == '[' || c == ']')),
        );
    }
    let key = line.split('=').next().unwrap_or("").trim();
    if key.is_empty() || key.starts_with('#') {
        return (line_no, String::new());
    }
    match table {
        Some(t) => (line_no, format!("{t}.{key}: ")),
        None => (line_no, format!("{key}: ")),
    }
}

/// Checks every value of `raw` (from `file`, relative paths from `base`).
/// `value` of `key` in `file`, when it lies within `bound`.
fn checked<T: PartialOrd + Display + Copy>(
    file: &Path,
    key: &str,
    value: T,
    bound: Bound<T>,
) -> Result<T> {
    bound
        .check(value)
        .map_err(|e| anyhow::anyhow!("{}: {key}: {e}", file.display()))
}

fn check(raw: RawConfig, file: &Path, base: &Path) -> Result<RunConfig> {
    let name = file.display();
    let bad = |key: &str, expected: &str, found: &dyn std::fmt::Display| {
        anyhow::anyhow!("{name}: {key}: expected {expected}, found {found}")
    };
    let within = |key: &str, value, bound| checked(file, key, value, bound);
    let from_base = |p: &Path| base.join(p);
    let c = &raw.camera;
    checked(file, "camera.width", c.width, FRAME_SIDE)?;
    checked(file, "camera.height", c.height, FRAME_SIDE)?;
    within("camera.frame_rate_hz", c.frame_rate_hz, FRAME_RATE_HZ)?;
    within("camera.mm_per_px", c.mm_per_px, MM_PER_PX)?;
    checked(file, "camera.exposure_us", c.exposure_us, EXPOSURE_US)?;
    let source = match c.source {
        SourceKind::V4l2 => {
            if c.device.is_empty() {
                return Err(bad("camera.device", "a device path or name", &"\"\""));
            }
            CameraSource::V4l2 {
                device: c.device.clone(),
                exposure_us: c.exposure_us,
                gain: c.gain,
            }
        }
        SourceKind::Sim => {
            let s = &raw.sim;
            if let Err(e) = Scenario::check_name(&s.scenario) {
                bail!("{name}: sim.scenario: {e:#}");
            }
            let vehicle = s
                .vehicle
                .parse()
                .map_err(|e| anyhow!("{name}: sim.vehicle: {e}"))?;
            CameraSource::Sim {
                scenario: s.scenario.clone(),
                seed: s.seed,
                vehicle,
            }
        }
        SourceKind::Frames => match &c.frames {
            Some(dir) => CameraSource::Frames {
                dir: from_base(dir),
            },
            None => bail!("{name}: camera.frames: expected a directory with source = \"frames\""),
        },
    };
    let camera = CameraSetup {
        source,
        width: c.width,
        height: c.height,
        frame_rate_hz: c.frame_rate_hz,
        mm_per_px: c.mm_per_px,
        flat_field: c.flat_field.as_deref().map(from_base),
    };
    let s = &raw.serial;
    let serial = if s.port == "mcu-sim" {
        SerialSetup::McuSim {
            script: s.script.as_deref().map(from_base),
        }
    } else {
        if s.port.is_empty() {
            return Err(bad("serial.port", "a port or \"mcu-sim\"", &"\"\""));
        }
        if s.script.is_some() {
            bail!("{name}: serial.script: only with port = \"mcu-sim\"");
        }
        checked(file, "serial.baud", s.baud, BAUD)?;
        SerialSetup::Port {
            path: s.port.clone(),
            baud: s.baud,
        }
    };
    for (key, name) in [
        ("paths.select", &raw.paths.select),
        ("paths.name", &raw.paths.name),
    ] {
        if let Some(name) = name
            && !crate::files::path_store::valid_name(name)
        {
            return Err(bad(
                key,
                "a path's name (letters, digits, '-', '_', '.')",
                name,
            ));
        }
    }
    let legs =
        bounds::legs_of(raw.repeat.trips).map_err(|e| anyhow!("{name}: repeat.trips: {e}"))?;
    let sp = &raw.speed;
    let cruise_mps = within("speed.cruise_mps", sp.cruise_mps, CRUISE_MPS)?;
    let speed = SpeedProfile {
        cruise_mps,
        accel_mps2: within("speed.accel_mps2", sp.accel_mps2, ACCEL_MPS2)?,
        creep_mps: within("speed.creep_mps", sp.creep_mps, creep(cruise_mps))?,
        lag_s: within("speed.lag_s", sp.lag_s, LAG_S)?,
        ..SpeedProfile::default()
    };
    let st = &raw.steering;
    let curve = |key: &str, pairs: &[[f64; 2]]| {
        ThrottleCurve::new(pairs.iter().map(|&[u, v]| (u, v)).collect())
            .map_err(|e| anyhow!("{name}: {key}: {e}"))
    };
    let control = ControlParams {
        speed,
        frame_period_s: 1.0 / camera.frame_rate_hz,
        kp: within("steering.kp", st.kp, KP)?,
        kr: within("steering.kr", st.kr, KR)?,
        limit: within("steering.limit", st.limit, STEER_LIMIT)?,
        throttle: ThrottleMap {
            forward: curve("throttle.forward", &raw.throttle.forward)?,
            reverse: curve("throttle.reverse", &raw.throttle.reverse)?,
        },
        law: match st.law {
            LawKind::Paper => Law::Paper,
            LawKind::Curve => {
                let v = &raw.vehicle;
                Law::Curve(FollowParams {
                    k_lateral_per_m: within("steering.k_lateral_per_m", st.k_lateral_per_m, PER_M)?,
                    k_heading_per_m: within("steering.k_heading_per_m", st.k_heading_per_m, PER_M)?,
                    trim_per_m: within("steering.trim_per_m", st.trim_per_m, PER_M)?,
                    predict_s: within("steering.predict_s", st.predict_s, PREDICT_S)?,
                    max_lateral_mps2: within(
                        "steering.max_lateral_mps2",
                        st.max_lateral_mps2,
                        LATERAL_MPS2,
                    )?,
                    wheelbase_m: within("vehicle.wheelbase_m", v.wheelbase_m, WHEELBASE_M)?,
                    max_steer_deg: within("vehicle.max_steer_deg", v.max_steer_deg, MAX_STEER_DEG)?,
                    camera_ahead_m: within(
                        "vehicle.camera_ahead_m",
                        v.camera_ahead_m,
                        CAMERA_AHEAD_M,
                    )?,
                })
            }
        },
    };
    let late_ms = within("search.late_ms", raw.search.late_ms, SEARCH_LATE_MS)?;
    let quadrant_rule: QuadrantRule = (raw.search.quadrant_rule.parse())
        .map_err(|e| anyhow::anyhow!("{}: search.quadrant_rule: {e}", file.display()))?;
    let heading: HeadingFrom = (raw.search.heading.parse())
        .map_err(|e| anyhow::anyhow!("{}: search.heading: {e}", file.display()))?;
    let experiences: ExperienceMode = (raw.search.experiences.parse())
        .map_err(|e| anyhow::anyhow!("{}: search.experiences: {e}", file.display()))?;
    let cap_dn = checked(file, "search.cap_dn", raw.search.cap_dn, CAP_DN)?;
    let priority = match checked(file, "realtime.priority", raw.realtime.priority, PRIORITY)? {
        0 => None,
        p => Some(p),
    };
    Ok(RunConfig {
        file: file.to_owned(),
        camera,
        serial,
        paths_dir: from_base(&raw.paths.dir),
        select: raw.paths.select,
        teach_as: raw.paths.name,
        overwrite: Overwrite::from_flag(raw.paths.overwrite),
        legs,
        control,
        priority,
        search_late: Duration::from_secs_f64(late_ms / 1000.0),
        quadrant_rule,
        heading,
        experiences,
        cap_dn,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn parse(text: &str) -> Result<RunConfig> {
        RunConfig::parse(text, Path::new("dir/vehicle.toml"))
    }

    fn error(text: &str) -> String {
        format!("{:#}", parse(text).unwrap_err())
    }

    #[test]
    fn the_template_is_the_defaults_and_names_every_key() {
        let parsed: RawConfig = toml::from_str(TEMPLATE).unwrap();
        assert_eq!(parsed, RawConfig::default());
        // Every key the defaults have is written out (or shown commented, when it has no
        // default value).
        let defaults = toml::Table::try_from(RawConfig::default()).unwrap();
        for (table, keys) in &defaults {
            assert!(TEMPLATE.contains(&format!("[{table}]")), "[{table}]");
            for key in keys.as_table().unwrap().keys() {
                assert!(TEMPLATE.contains(&format!("\n{key} = ")), "{table}.{key}");
            }
        }
        for optional in ["frames", "gain", "flat_field", "script", "select", "name"] {
            assert!(
                TEMPLATE.contains(&format!("\n# {optional} = ")),
                "{optional}"
            );
        }
        let config = parse(TEMPLATE).unwrap();
        assert_eq!(config.control, ControlParams::default());
        assert_eq!(config.legs.get(), 2);
        assert_eq!(config.paths_dir, Path::new("dir/paths"));
    }

    #[test]
    fn an_empty_file_is_the_defaults() {
        assert_eq!(parse("").unwrap(), parse(TEMPLATE).unwrap());
    }

    #[test]
    fn an_unknown_key_is_an_error_naming_it() {
        let e = error("[camera]\nwidth = 512\nwdth = 3\n");
        assert!(
            e.starts_with("dir/vehicle.toml:3: camera.wdth: unknown field `wdth`"),
            "{e}"
        );
        let e = error("[camra]\n");
        assert!(
            e.starts_with("dir/vehicle.toml:1: [camra]: unknown field `camra`"),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn a_value_of_the_wrong_type_names_the_key() {
        let e = error("[camera]\nsource = \"sim\"\n\n[speed]\ncruise_mps = \"fast\"\n");
        assert!(
            e.starts_with("dir/vehicle.toml:5: speed.cruise_mps: invalid type"),
            "{e}"
        );
        let e = error("[camera]\nsource = \"usb\"\n");
        assert!(e.contains("camera.source: unknown variant `usb`"), "{e}");
        let e = error("[camera]\nwidth = -5\n");
        assert!(e.contains("camera.width: "), "{e}");
        let e = error("[camera\n");
        assert!(e.starts_with("dir/vehicle.toml:1: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn values_out_of_range_are_errors_naming_the_key_and_the_range() {
        for (text, expected) in [
            (
                "[camera]\nwidth = 10",
                "camera.width: expected 64 to 4096 pixels, found 10",
            ),
            (
                "[camera]\nmm_per_px = nan",
                "camera.mm_per_px: expected 0.01 to 10 mm, found NaN",
            ),
            (
                "[speed]\ncruise_mps = 5.0",
                "speed.cruise_mps: expected 0.01 to 2 m/s, found 5",
            ),
            (
                "[speed]\ncreep_mps = 0.5",
                "speed.creep_mps: expected 0.001 to 0.26 m/s",
            ),
            (
                "[repeat]\ntrips = 0.3",
                "repeat.trips: expected a whole or half number of round trips",
            ),
            (
                "[search]\nlate_ms = -1.0",
                "search.late_ms: expected 0 to 2000 ms, found -1",
            ),
            (
                "[search]\nquadrant_rule = \"three\"",
                "search.quadrant_rule: no quadrant rule 'three' (one of off, all-four, \
                 three-nearby, two-nearby)",
            ),
            (
                "[search]\nheading = \"kalman\"",
                "search.heading: no heading 'kalman' (one of search, filtered)",
            ),
            (
                "[realtime]\npriority = 120",
                "realtime.priority: expected 0 to 99 (0: none), found 120",
            ),
            (
                "[serial]\nbaud = 7",
                "serial.baud: expected 1200 to 4000000 baud, found 7",
            ),
            (
                "[serial]\nscript = \"a.txt\"",
                "serial.script: only with port = \"mcu-sim\"",
            ),
            (
                "[paths]\nselect = \"../x\"",
                "paths.select: expected a path's name",
            ),
            (
                "[camera]\nsource = \"frames\"",
                "camera.frames: expected a directory",
            ),
            (
                "[camera]\nsource = \"sim\"\n[sim]\nscenario = \"moon\"",
                "sim.scenario: ",
            ),
        ] {
            let e = error(text);
            assert!(e.starts_with("dir/vehicle.toml: "), "{e}");
            assert!(e.contains(expected), "{text}: {e}");
        }
    }

    #[test]
    fn every_example_config_in_assets_reads() {
        let mut read = 0;
        for entry in std::fs::read_dir("assets").unwrap() {
            let file = entry.unwrap().path();
            if file.extension().is_some_and(|e| e == "toml") {
                RunConfig::load(&file).unwrap_or_else(|e| panic!("{e:#}"));
                read += 1;
            }
        }
        // vehicle, sim-serial, bench-board, bench-camera.
        assert_eq!(read, 4);
    }

    #[test]
    fn a_simulated_bench_config_reads() {
        let text = "[camera]\nsource = \"sim\"\n[serial]\nport = \"mcu-sim\"\n\
                    script = \"teach.txt\"\n[repeat]\ntrips = 10.5\n[realtime]\npriority = 0\n";
        let config = parse(text).unwrap();
        assert_eq!(
            config.camera.source,
            CameraSource::Sim {
                scenario: "indoor".into(),
                seed: 1,
                vehicle: VehicleModel::Ideal,
            }
        );
        assert_eq!(
            config.serial,
            SerialSetup::McuSim {
                script: Some("dir/teach.txt".into())
            }
        );
        assert_eq!(config.legs.get(), 21);
        assert_eq!(config.priority, None);
    }
}
