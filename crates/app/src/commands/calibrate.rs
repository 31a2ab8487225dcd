//! `groundtrack calibrate`: what a new vehicle's camera needs measured once.
//!
//! - `flat-field`: frames of a plain, evenly lit surface (a sheet of paper under the
//!   vehicle) averaged into method.md §1's reference image, which the tracker divides each frame
//!   by to even out the LED fall-off. Written as a PNG for the config's `camera.flat_field`.
//! - `scale`: mm per pixel from a straight drive of a measured length: the tracker follows
//!   the floor from REC to STOP, and the length over the pixels travelled is the scale.
//! - `speed`: the throttle map, from driving straight at a few throttles each way, each
//!   speed measured by the tracker (`speed_drive`).
//!
//! All take the camera from the `run` config (and `scale` and `speed` the microcontroller:
//! `scale` by its buttons and the RC it passes through, `speed` by the commands it takes).
//! With `camera.source = "sim"` the simulated camera stands over a plain gray sheet (flat
//! field), the scenario's pilot drives its route from REC to STOP (scale) or the vehicle
//! drives itself (speed), in lock-step, and the figures are set beside the truth; `speed`
//! with `serial.port = "mcu-sim"` drives the simulated vehicle through the serial link and
//! a virtual microcontroller instead, in real time, as `run` would.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use groundtrack_sim::{Scenario, SimWorld, Texture, VehicleModel};
use groundtrack_tracker::{ImagePose, Tracker};
use groundtrack_vehicle::{Buttons, Camera, Capture, Drive, DriveCommand, Frame, Inputs};
use image::ColorType::L8;

use crate::bounds;
use crate::cli::{CalibrateArgs, CalibrateCommand};
use crate::files::config::{CameraSetup, CameraSource, RunConfig, SerialSetup};
use crate::files::output_file::{self, Named, Overwrite};
use crate::frame_view::gray;
use crate::priority::Priority;
use crate::relative_search::RelativeSearch;
use crate::rig::mcu::{Mcu, McuDrive};
use crate::rig::source::{RunSource, flat_field, load_flat_field};
use crate::speed_drive::{SpeedDrive, THROTTLES, speed_drive};

/// The plain sheet the simulated camera is calibrated over: its texel level (DN at the
/// centre with the default gain).
const SHEET_LEVEL: u8 = 200;

/// Runs `groundtrack calibrate …`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    match &args.command {
        CalibrateCommand::FlatField {
            config,
            frames,
            out,
            overwrite,
        } => flat_field_cmd(
            &RunConfig::load(config)?,
            *frames,
            out.as_deref(),
            Overwrite::from_flag(*overwrite),
        ),
        CalibrateCommand::Scale { config, length_m } => {
            scale_cmd(&RunConfig::load(config)?, *length_m)
        }
        CalibrateCommand::Speed { config } => speed_cmd(&RunConfig::load(config)?),
    }
}

/// At most this many frames are averaged (their sums stay far inside `u32`).
const MOST_FRAMES: u32 = 10_000;

/// The mean of `frames` frames of `camera`, rounded.
pub fn average(camera: &mut impl Camera, frames: u32) -> Result<Frame> {
    if !(1..=MOST_FRAMES).contains(&frames) {
        bail!("--frames: expected 1 to {MOST_FRAMES}, found {frames}");
    }
    let (w, h) = (camera.width(), camera.height());
    let mut sum = vec![0u32; w as usize * h as usize];
    let mut frame = Frame::new(w, h);
    for _ in 0..frames {
        if camera.capture(&mut frame)? == Capture::Ended {
            bail!("the camera ended before {frames} frames");
        }
        for y in 0..h {
            let row = frame.row(y);
            let out = &mut sum[(y * w) as usize..((y + 1) * w) as usize];
            for (s, &p) in out.iter_mut().zip(row) {
                *s += u32::from(p);
            }
        }
    }
    let mut mean = Frame::new(w, h);
    for (m, s) in mean.data.iter_mut().zip(&sum) {
        *m = ((s + frames / 2) / frames).min(255) as u8;
    }
    Ok(mean)
}

/// How even an image is: its darkest and brightest pixel against its mean, after
/// smoothing out the noise over blocks of 16 × 16 pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evenness {
    /// The darkest block over the mean.
    pub min: f64,
    /// The brightest block over the mean.
    pub max: f64,
}

impl Evenness {
    /// The largest departure from the mean, either way, as a fraction.
    pub fn spread(&self) -> f64 {
        (1.0 - self.min).max(self.max - 1.0)
    }
}

/// The evenness of `values` (`width` a row).
pub fn evenness(values: &[f64], width: usize) -> Evenness {
    const BLOCK: usize = 16;
    let height = values.len() / width.max(1);
    let mut blocks = Vec::new();
    for by in 0..height / BLOCK {
        for bx in 0..width / BLOCK {
            let mut s = 0.0;
            for y in by * BLOCK..(by + 1) * BLOCK {
                s += values[y * width + bx * BLOCK..y * width + (bx + 1) * BLOCK]
                    .iter()
                    .sum::<f64>();
            }
            blocks.push(s / (BLOCK * BLOCK) as f64);
        }
    }
    let mean = blocks.iter().sum::<f64>() / blocks.len().max(1) as f64;
    let (lo, hi) = blocks
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &b| (lo.min(b), hi.max(b)));
    Evenness {
        min: lo / mean,
        max: hi / mean,
    }
}

/// `frame` divided by the flat field `ff` (scaled by its mean), as the tracker sees it.
pub fn corrected(frame: &Frame, ff: &Frame) -> Vec<f64> {
    let mean = ff.data.iter().map(|&v| f64::from(v)).sum::<f64>() / ff.data.len() as f64;
    frame
        .data
        .iter()
        .zip(&ff.data)
        .map(|(&p, &f)| f64::from(p) * mean / f64::from(f.max(1)))
        .collect()
}

/// The simulated camera of `camera` over a plain gray sheet, standing.
pub fn sim_over_a_sheet(camera: &CameraSetup, seed: u64) -> Result<SimWorld> {
    let mut scenario = Scenario::build("straight", seed)?;
    let sheet = Texture::from_texels("sheet", 2, 2, 100.0, &[SHEET_LEVEL; 4])?;
    scenario.replace_textures(vec![sheet]);
    // Standing, the vehicle's imperfections do not show.
    let mut world = SimWorld::new(scenario, camera.simulated(seed, VehicleModel::Ideal));
    // Nobody drives: the vehicle stands on the sheet.
    world.send(&DriveCommand::STOP)?;
    Ok(world)
}

fn flat_field_cmd(
    config: &RunConfig,
    frames: u32,
    out: Option<&Path>,
    overwrite: Overwrite,
) -> Result<()> {
    let cam = &config.camera;
    let out: PathBuf = match (out, &cam.flat_field) {
        (Some(out), _) => out.to_owned(),
        (None, Some(configured)) => configured.clone(),
        (None, None) => config
            .file
            .parent()
            .unwrap_or(Path::new(""))
            .join("flat-field.png"),
    };
    let named = Named {
        what: "flat field",
        file: &out,
    };
    output_file::check(&[named], &[&config.file], overwrite)?;
    let ff = match &cam.source {
        CameraSource::Sim { seed, .. } => average(&mut sim_over_a_sheet(cam, *seed)?, frames)?,
        #[cfg(target_os = "linux")]
        CameraSource::V4l2 { .. } => {
            let (device, settings) = cam.v4l2().context("a V4L2 camera")?;
            let mut camera = groundtrack_vehicle::v4l2::V4l2Camera::open(device, &settings)?;
            average(&mut camera, frames)?
        }
        #[cfg(not(target_os = "linux"))]
        CameraSource::V4l2 { device, .. } => bail!("camera {device}: V4L2 is Linux only"),
        CameraSource::Frames { .. } => {
            bail!("calibrate flat-field: needs a camera (camera.source \"v4l2\" or \"sim\")")
        }
    };
    let raw: Vec<f64> = ff.data.iter().map(|&v| f64::from(v)).collect();
    let before = evenness(&raw, ff.width as usize);
    // Measured, it is checked as the one a config names will be: a sheet too dark, a
    // lens covered, a dead pixel are said now, not at the next `run`.
    bounds::check_flat_field(&format!("the flat field of {frames} frames"), &ff.data)
        .context("not written")?;
    let size = (ff.width, ff.height);
    output_file::write_png(&out, "flat field", overwrite, size, L8, &ff.data)?;
    outln!(
        "flat field: {frames} frames averaged; the darkest part at {:.1} % of the mean, \
         the brightest at {:.1} %; written to {}",
        before.min * 100.0,
        before.max * 100.0,
        out.display()
    );
    if config.camera.flat_field.as_deref() != Some(out.as_path()) {
        // Relative paths in the config are found from its directory.
        let base = config.file.parent().unwrap_or(Path::new(""));
        let shown = out.strip_prefix(base).unwrap_or(&out);
        outln!(
            "set camera.flat_field = \"{}\" in {}",
            shown.display(),
            config.file.display()
        );
    }
    Ok(())
}

/// What a scale drive gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleDrive {
    /// From REC to STOP, pixels, in a straight line.
    pub pixels: f64,
    /// The frames (counted from 0) on which REC and STOP were pressed.
    pub rec_frame: u64,
    /// See `rec_frame`.
    pub stop_frame: u64,
    /// Frames on which the floor was lost between them.
    pub lost: u64,
}

/// Tracks the frames `next` gives (it fills the frame and says which buttons are down)
/// from the one REC is pressed on to the one STOP is.
pub fn scale_drive(
    tracker: &mut Tracker,
    (width, height): (u32, u32),
    frame_limit: u64,
    mut next: impl FnMut(&mut Frame) -> Result<Buttons>,
) -> Result<ScaleDrive> {
    let mut frame = Frame::new(width, height);
    let mut start: Option<(u64, ImagePose)> = None;
    let mut lost = 0;
    for k in 0..frame_limit {
        let buttons = next(&mut frame)?;
        let view = gray(&frame)?;
        let step = tracker.process(&view)?;
        let Some((rec_frame, from)) = start else {
            if buttons.rec {
                start = Some((k, step.pose));
            }
            continue;
        };
        lost += u64::from(step.lost.is_some());
        if buttons.stop {
            return Ok(ScaleDrive {
                pixels: (step.pose.x_px - from.x_px).hypot(step.pose.y_px - from.y_px),
                rec_frame,
                stop_frame: k,
                lost,
            });
        }
    }
    bail!("no REC … STOP in {frame_limit} frames")
}

/// A tracker for frames of `camera`, evened out by the flat field `ff`.
pub fn tracker_with(camera: &CameraSetup, ff: &Frame) -> Result<Tracker> {
    let mut tracker =
        Tracker::new(RelativeSearch::Ours.tracker_config(camera.width, camera.height))?;
    tracker.set_flat_field(&gray(ff)?)?;
    Ok(tracker)
}

fn scale_cmd(config: &RunConfig, length_m: f64) -> Result<()> {
    bounds::DRIVEN_M.check_named("--length-m", length_m)?;
    let cam = &config.camera;
    // An hour of frames is more than any drive takes.
    let limit = (3600.0 * cam.frame_rate_hz) as u64;
    let size = (cam.width, cam.height);
    let scale = match &cam.source {
        CameraSource::Sim {
            scenario,
            seed,
            vehicle,
        } => {
            let world = SimWorld::new(
                Scenario::build(scenario, *seed)?,
                cam.simulated(*seed, *vehicle),
            );
            let ff = match &cam.flat_field {
                Some(file) => load_flat_field(file, cam)?,
                None => world.config().camera.flat_field(200.0),
            };
            scale_in_simulation(world, &mut tracker_with(cam, &ff)?, length_m, limit)?
        }
        _ => {
            // On the vehicle: the person drives by RC (passed through) from REC to STOP.
            let mcu = Mcu::connect(&config.serial, Priority::Normal)?;
            let mut source = RunSource::open(cam, mcu.link.inputs())?;
            let ff = flat_field(cam, &source)?;
            let mut drive = McuDrive(mcu.link.drive());
            outln!("calibrate scale: REC at the first mark, drive straight, STOP at the second");
            let found = scale_drive(&mut tracker_with(cam, &ff)?, size, limit, |frame| {
                if source.capture(frame)? == Capture::Ended {
                    bail!("the camera has no more frames");
                }
                let inputs = source.poll()?;
                drive.pass_through()?;
                Ok(inputs.buttons)
            });
            let _ = drive.0.stop();
            say_scale(length_m, &found?)
        }
    };
    // A scale the config would not take is no value to set.
    let scale = bounds::MM_PER_PX
        .check_named("the scale measured", scale)
        .context("check the drive's length and that the floor was tracked")?;
    outln!(
        "set camera.mm_per_px = {scale:.6} in {}",
        config.file.display()
    );
    Ok(())
}

/// The scale from the world's pilot driving its route from REC to STOP, set beside the
/// truth.
fn scale_in_simulation(
    mut world: SimWorld,
    tracker: &mut Tracker,
    length_m: f64,
    limit: u64,
) -> Result<f64> {
    let size = (world.width(), world.height());
    // Where the camera truly was, each frame.
    let mut truth = Vec::new();
    let drive = scale_drive(tracker, size, limit, |frame| {
        world.capture(frame)?;
        truth.push(world.truth().camera);
        Ok(world.poll()?.buttons)
    })?;
    let scale = say_scale(length_m, &drive);
    let (a, b) = (
        truth[drive.rec_frame as usize],
        truth[drive.stop_frame as usize],
    );
    let true_m = (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
    let found = true_m * 1000.0 / drive.pixels;
    let camera = world.config().camera.mm_per_px;
    outln!(
        "simulation: REC to STOP was truly {true_m:.4} m, which gives {found:.6} mm/px: \
         {:+.3} % from the camera's {camera} mm/px",
        (found - camera) / camera * 100.0,
    );
    Ok(scale)
}

/// The scale `drive` gives for `length_m`, printed.
fn say_scale(length_m: f64, drive: &ScaleDrive) -> f64 {
    let scale = length_m * 1000.0 / drive.pixels;
    outln!(
        "scale: {scale:.6} mm/px: {length_m} m over {:.1} px ({} frames, {} lost)",
        drive.pixels,
        drive.stop_frame - drive.rec_frame,
        drive.lost
    );
    scale
}

fn speed_cmd(config: &RunConfig) -> Result<()> {
    let cam = &config.camera;
    let size = (cam.width, cam.height);
    let period_s = cam.frame_period().as_secs_f64();
    let found = match (&cam.source, &config.serial) {
        // The simulated vehicle driven directly, in lock-step (a port is not used).
        (
            CameraSource::Sim {
                scenario,
                seed,
                vehicle,
            },
            SerialSetup::Port { .. },
        ) => {
            let mut world = SimWorld::new(
                Scenario::build(scenario, *seed)?,
                cam.simulated(*seed, *vehicle),
            );
            let ff = match &cam.flat_field {
                Some(file) => load_flat_field(file, cam)?,
                None => world.config().camera.flat_field(200.0),
            };
            let mut tracker = tracker_with(cam, &ff)?;
            let found = speed_drive(&mut tracker, size, period_s, cam.mm_per_px, |c, frame| {
                world.send(&c)?;
                world.capture(frame)?;
                Ok(())
            })?;
            say_truth(&world, &found);
            found
        }
        // A vehicle through its microcontroller — or the simulated one through `mcu-sim`,
        // in real time, as `run` drives it.
        _ => {
            let mcu = Mcu::connect(&config.serial, Priority::Normal)?;
            let mut source = RunSource::open(cam, mcu.link.inputs())?;
            let ff = flat_field(cam, &source)?;
            let mut drive = McuDrive(mcu.link.drive());
            outln!(
                "calibrate speed: the vehicle drives straight at throttles {THROTTLES:?}, \
                 forward then back, 2 m either way; STOP ends it"
            );
            let mut tracker = tracker_with(cam, &ff)?;
            let found = speed_drive(&mut tracker, size, period_s, cam.mm_per_px, |c, frame| {
                drive.send(&c)?;
                if source.capture(frame)? == Capture::Ended {
                    bail!("the camera has no more frames");
                }
                if source.poll()?.buttons.stop {
                    bail!("STOP pressed: the speed calibration ended");
                }
                Ok(())
            });
            let _ = drive.0.stop();
            let found = found?;
            if let RunSource::Sim(sim) = &source {
                say_truth(sim.world(), &found);
            }
            found
        }
    };
    say_speeds(&found, config)
}

/// The simulated vehicle's truth beside what the speed drive `found` on it.
fn say_truth(world: &SimWorld, found: &SpeedDrive) {
    let actuators = world.config().vehicle.actuators;
    let esc = actuators.esc;
    outln!(
        "simulation: the vehicle rolls on truly {:.3} s (its speed's time constant {:.3} s, \
         the cut {:.0} ms late), measured {:.3}",
        actuators.roll_on_s(),
        esc.time_constant_s,
        (actuators.roll_on_s() - esc.time_constant_s) * 1000.0,
        found.time_constant_s
    );
    for m in &found.measured {
        let truth = esc.speed_mps(f64::from(m.throttle), 0.0).abs();
        outln!(
            "simulation: throttle {:+4}: truly {truth:.3} m/s, measured {:.3} ({:+.1} %)",
            m.throttle,
            m.mps,
            (m.mps - truth) / truth.max(1e-9) * 100.0
        );
    }
}

/// Prints the speeds `found` and the `[throttle]` table they make, for the config.
fn say_speeds(found: &SpeedDrive, config: &RunConfig) -> Result<()> {
    for m in &found.measured {
        outln!(
            "speed: throttle {:+4}: {:.3} m/s ({} frames lost)",
            m.throttle,
            m.mps,
            m.lost
        );
    }
    let pairs = |c: &groundtrack_control::ThrottleCurve| {
        let each: Vec<String> = (c.points().iter())
            .map(|(u, v)| format!("[{u:.1}, {v:.4}]"))
            .collect();
        format!("[{}]", each.join(", "))
    };
    outln!("set in {}:", config.file.display());
    outln!("[throttle]");
    outln!("forward = {}", pairs(&found.map.forward));
    outln!("reverse = {}", pairs(&found.map.reverse));
    outln!("[speed]");
    outln!("lag_s = {:.3}", found.time_constant_s);
    Ok(())
}
