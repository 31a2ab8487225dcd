//! `groundtrack sim`: builds the simulated world of a scenario and runs it: teach and
//! repeat on the threaded pipeline (or repeat a saved path), or with `--drive-only` just
//! the virtual pilot's drive, optionally writing what the camera sees (`--dump-frames`).

use std::io::{BufWriter, Write};
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, FromArgMatches};
use groundtrack_registry::{ExperienceMode, PathParams, SearchConfig, TaughtPath};
use groundtrack_sim::{
    Cover, FloorChange, POLE_RADIUS_M, PilotStage, Scenario, SimConfig, SimWorld, VehicleParams,
    Weather, expected_image_motion,
};
use groundtrack_vehicle::{Camera, Frame, Truth};
use image::ColorType::L8;

use crate::cli::{SimArgs, WindowArgs};
use crate::clock::Clock;
use crate::files::input_file::Budget;
use crate::files::output_file::{self, Named, Overwrite, Staged, Unfinished};
use crate::files::path_store::ExperienceOutput;
use crate::harness::sim_run::{SimRun, Teacher, simulate, simulate_logged};
use crate::report::Report;
use crate::runtime::pipeline::Results;
use crate::stats::MeanMax;
use crate::ui::scene::{Scene, WorldView};
use crate::ui::window;
use crate::{bounds, files::input_file, files::path_store, harness::pilot_script};

/// What a drive-only run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveSummary {
    /// True distance driven.
    pub distance_m: f64,
    /// Frames rendered.
    pub frames: u64,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Times the body started touching a pole.
    pub pole_contacts: u32,
}

/// `groundtrack` with no arguments: teach `indoor` and repeat it for two round trips.
pub fn run_default() -> Result<()> {
    // `groundtrack sim` with every argument at its default, as the command line gives it.
    let matches = SimArgs::augment_args(clap::Command::new("sim")).try_get_matches_from(["sim"])?;
    let args = SimArgs::from_arg_matches(&matches)?;
    run(&args)
}

/// `groundtrack sim`.
pub fn run(args: &SimArgs) -> Result<()> {
    window::check(&args.window)?;
    check_outputs(args)?;
    // The path to repeat and the textures, summed; the path first, as it is quick to
    // read and to refuse.
    let mut budget = Budget::default();
    let path = match &args.path {
        Some(file) => {
            let cam = SimConfig::default().camera;
            let params = PathParams::new(cam.width, cam.height, cam.mm_per_px);
            Some(path_store::load_for(file, &params, &mut budget)?)
        }
        None => None,
    };
    let (path, learn) = match path {
        Some(kept) if args.experiences == ExperienceMode::Learn && !args.drive_only => {
            let learn = kept.learner()?;
            (Some(kept.path), Some(learn))
        }
        Some(kept) => (Some(kept.path), None),
        None => (None, None),
    };
    let scenario = build_scenario(args, &mut budget)?;
    if !args.drive_only {
        return repeat(scenario, path, learn, args);
    }
    if args.every == 0 {
        bail!("--every must be at least 1");
    }
    let config = sim_config(args);
    let mut world = SimWorld::new(scenario, config);
    if let Some(file) = &args.mcu_script {
        let seconds = pilot_script::write(&mut world, file, overwrite(args))?;
        outln!(
            "{}: the pilot's drive as a {seconds:.1} s script for `groundtrack mcu-sim`: {}",
            world.scenario().name,
            file.display()
        );
        return Ok(());
    }
    let summary = match &args.dump_frames {
        Some(dir) => drive(&mut world, Some((dir, args.every, overwrite(args))))?,
        None => drive(&mut world, None)?,
    };
    outln!(
        "{}: drove {:.2} m in {} frames ({:.1} s simulated), {:.0} frames/s, poles touched: {}",
        world.scenario().name,
        summary.distance_m,
        summary.frames,
        summary.sim_seconds,
        summary.frames as f64 / summary.wall_seconds.max(1e-9),
        summary.pole_contacts
    );
    Ok(())
}

/// The world `args` asks for: its seed and its vehicle.
fn sim_config(args: &SimArgs) -> SimConfig {
    SimConfig {
        seed: args.seed,
        vehicle: (args.without.iter()).fold(VehicleParams::of(args.vehicle), |v, &i| v.without(i)),
        ..SimConfig::default()
    }
}

fn overwrite(args: &SimArgs) -> Overwrite {
    Overwrite::from_flag(args.overwrite)
}

/// The outputs `args` names, refused before the run if they are an input, or exist
/// without `--overwrite` (see `output_file`).
fn check_outputs(args: &SimArgs) -> Result<()> {
    let dump: Vec<PathBuf> = match &args.dump_frames {
        Some(dir) => dump_files(dir).into(),
        None => Vec::new(),
    };
    let mut outputs = output_file::given(&[
        ("--report", &args.report),
        ("--save-path", &args.save_path),
        ("--log", &args.log),
        ("--mcu-script", &args.mcu_script),
        ("--ui-screenshot", &args.window.ui_screenshot),
    ]);
    outputs.extend(dump.iter().map(|file| Named {
        what: "--dump-frames",
        file,
    }));
    let mut inputs: Vec<&Path> = args.textures.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.path.as_deref());
    output_file::check(&outputs, &inputs, overwrite(args))
}

/// The files `--dump-frames DIR` writes besides the frames.
fn dump_files(dir: &Path) -> [PathBuf; 2] {
    [
        dir.join("truth.csv"),
        dir.join("calibration").join("flat_field.png"),
    ]
}

/// Teaches the scenario (or takes `--path`) and repeats it; prints our figures beside the
/// paper's and writes the report.
fn repeat(
    scenario: Scenario,
    path: Option<TaughtPath>,
    learn: Option<ExperienceOutput>,
    args: &SimArgs,
) -> Result<()> {
    let legs = bounds::legs_of(args.trips).map_err(|e| anyhow!("--trips: {e}"))?;
    let config = sim_config(args);
    let name = scenario.name.clone();
    match &path {
        Some(p) => outln!(
            "{name}: repeating the {} images of {} for {} round trips",
            p.len(),
            args.path.as_deref().unwrap_or(Path::new("")).display(),
            args.trips
        ),
        None if args.by_hand => outln!(
            "{name}: REC, drive with the arrow keys, STOP in the window; then PLAY for {} \
             round trips",
            args.trips
        ),
        None => outln!(
            "{name}: teaching with the pilot, then {} round trips",
            args.trips
        ),
    }
    let texture = if args.textures.is_empty() {
        "procedural".to_string()
    } else {
        let names: Vec<String> = args
            .textures
            .iter()
            .map(|t| t.display().to_string())
            .collect();
        names.join(",")
    };
    let teacher = if args.by_hand {
        Teacher::ByHand
    } else {
        Teacher::Pilot
    };
    let run = SimRun {
        legs,
        path,
        learn,
        save_path: args.save_path.clone(),
        overwrite: overwrite(args),
        texture,
        relative: args.search,
        teacher,
        law: args.law.law(),
        cruise_mps: args.cruise_mps,
        search: SearchConfig {
            quadrant_rule: args.quadrant_rule,
            heading: args.heading,
            experiences: args.experiences,
            cap_dn: args.cap_dn,
            ..SearchConfig::default()
        },
        results: Results::no_sooner_than(
            Duration::from_millis(args.search_late_ms.into()),
            Duration::from_secs_f64(config.camera.frame_period_s()),
        ),
        ..SimRun::new(scenario, config)
    };
    let scene = Scene::Sim {
        world: world_view(&run),
        teacher,
    };
    let (log, log_images, path_file) = (args.log.clone(), args.log_images, args.path.clone());
    let overwrite = overwrite(args);
    let window = WindowArgs {
        overwrite,
        ..args.window.clone()
    };
    let outcome = window::with_window(&window, scene, move |watch| {
        let mut run = run;
        if watch.is_some() {
            // Watched, the world goes at the pace of the world.
            run.clock = Clock::live();
        }
        run.watch = watch;
        let Some(file) = &log else {
            return Ok((simulate(run)?, None));
        };
        let (outcome, stats) =
            simulate_logged(run, file, overwrite, log_images, path_file.as_deref())?;
        let stats = match stats {
            Ok(stats) => stats,
            Err(failed) => return Ok((outcome, Some(failed))),
        };
        outln!(
            "log: {} ({} messages, {} images dropped)",
            file.display(),
            stats.messages,
            stats.images_dropped
        );
        Ok((outcome, None))
    })?;
    let (outcome, log_failed) = outcome;
    let r = &outcome.report;
    print_table(r);
    if let Some(file) = &args.report {
        let json = serde_json::to_string_pretty(r)? + "\n";
        output_file::write(file, "--report", overwrite, json.as_bytes())?;
    }
    // The run went on to its end without its log; the log's failure is still one.
    if let Some(failed) = log_failed {
        return Err(failed);
    }
    match &r.stopped {
        Some(reason) => bail!("{name}: the vehicle stopped: {reason}"),
        None => Ok(()),
    }
}

/// The poles and the vehicle's size, for the window's map.
fn world_view(run: &SimRun) -> WorldView {
    let body = &run.config.vehicle;
    WorldView {
        poles: run.scenario.poles.iter().map(|p| [p.x, p.y]).collect(),
        pole_radius_m: POLE_RADIUS_M,
        body_m: [body.length_m, body.width_m],
    }
}

/// The short table: our figures beside the paper's.
fn print_table(r: &Report) {
    let rp = &r.repeat;
    outln!(
        "{}: {} images taught; {} of {} legs driven; {:.0} s simulated in {:.1} s ({:.1}x real time)",
        r.scenario,
        r.teach.images,
        rp.completed_legs,
        rp.legs,
        r.sim_seconds,
        r.wall_seconds,
        r.realtime_factor
    );
    let mm = |v: Option<MeanMax>, f: fn(&MeanMax) -> f64| match v {
        Some(v) => format!("{:8.2}", f(&v)),
        None => "       -".to_string(),
    };
    let a = &r.absolute_search;
    outln!("                               groundtrack   paper (indoor, 10.5 round trips)");
    outln!(
        "deviation from the path, mean  {} mm   4.4 mm",
        mm(rp.deviation_mm, |v| v.mean)
    );
    outln!(
        "deviation from the path, max   {} mm  20.3 mm",
        mm(rp.deviation_mm, |v| v.max)
    );
    outln!(
        "heading deviation, mean        {} °    0.69 °",
        mm(rp.heading_deviation_deg, |v| v.mean)
    );
    outln!(
        "correction found, mean         {} mm   0.63 mm",
        mm(Some(rp.localization_error_mm), |v| v.mean)
    );
    outln!(
        "correction found, max          {} mm   4.6 mm",
        mm(Some(rp.localization_error_mm), |v| v.max)
    );
    outln!(
        "true error after correction    {} mm",
        mm(rp.true_localization_error_mm, |v| v.mean)
    );
    // Wrong acceptances are known only against a path taught in this run (its truth).
    let wrongly = match rp.true_localization_error_mm {
        Some(_) => a.false_accepted.to_string(),
        None => "-".into(),
    };
    outln!(
        "searches accepted / rejected   {:>5} / {} ({} of three quadrants, {} of two, {wrongly} \
         wrongly)",
        a.accepted,
        a.rejected,
        a.accepted_three,
        a.accepted_two,
    );
    if a.experiences == ExperienceMode::Learn.name() {
        outln!(
            "of experiences / kept          {:>5} / {} ({} held before, {:.2} looks a search)",
            a.accepted_experience,
            a.experiences_kept,
            a.experiences_before,
            a.looks.mean
        );
    }
    outln!(
        "search time, mean / p99        {:8.2} / {:.2} ms",
        a.ms.mean,
        a.ms.p99
    );
    outln!(
        "frame in -> command, p99       {:8.2} ms ({} frames late, {} of them while the machine stalled {} times)",
        r.latency_ms.p99,
        r.frame_deadline_misses,
        r.frame_deadline_misses_in_machine_stalls,
        r.machine_stalls
    );
    outln!(
        "poles touched                  {:8}      0",
        rp.gate_collisions
    );
}

/// The scenario of `args` with any `--texture` files in place of its floor.
pub fn build_scenario(args: &SimArgs, budget: &mut Budget) -> Result<Scenario> {
    if !args.textures.is_empty() {
        bounds::MM_PER_PX.check_named("--texture-mm-per-px", args.texture_mm_per_px)?;
    }
    for p in &args.textures {
        input_file::reserve_texture(p, "texture", budget)?;
    }
    let textures = args
        .textures
        .iter()
        .map(|p| input_file::texture(p, "texture", args.texture_mm_per_px))
        .collect::<Result<Vec<_>>>()?;
    let mut scenario = Scenario::build(&args.scenario, args.seed)?;
    if !textures.is_empty() {
        scenario.replace_textures(textures);
    }
    if args.day.is_some() || args.wet || args.sand {
        let change = FloorChange {
            day: args.day.unwrap_or(NonZeroU32::MIN),
            weather: if args.wet { Weather::Wet } else { Weather::Dry },
            cover: if args.sand { Cover::Sand } else { Cover::Bare },
        };
        scenario.change_floor(&change, args.seed);
    }
    Ok(scenario)
}

/// Lets the pilot drive the route once, rendering every frame; with `dump`, writes every
/// Nth frame as PNG and the true poses as `truth.csv` into the directory (replacing files
/// there only with [`Overwrite::Replace`]).
pub fn drive(world: &mut SimWorld, dump: Option<(&Path, u32, Overwrite)>) -> Result<DriveSummary> {
    // The frames, their truth and the flat field are one result: all written, or none.
    let mut staged = Staged::default();
    let mut csv = match dump {
        Some((dir, _, overwrite)) => {
            let [truth, flat_field] = dump_files(dir);
            if let Some(calibration) = flat_field.parent() {
                std::fs::create_dir_all(calibration)
                    .with_context(|| format!("frame directory {}", calibration.display()))?;
            }
            let ff = world.config().camera.flat_field(200.0);
            let size = (ff.width, ff.height);
            staged.write_png(&flat_field, "flat field", overwrite, size, L8, &ff.data)?;
            let (file, pending) =
                output_file::create(&truth, "--dump-frames", overwrite, Unfinished::Removed)?;
            let mut w = BufWriter::new(file);
            writeln!(
                w,
                "frame,t_s,x_px,y_px,theta_deg,camera_x_m,camera_y_m,camera_theta_deg,\
                 vehicle_x_m,vehicle_y_m,vehicle_theta_deg,speed_mps,scale"
            )
            .with_context(|| pending.writing())?;
            Some((w, pending))
        }
        None => None,
    };
    let mm_per_px = world.config().camera.mm_per_px;
    // A generous limit: the route at a tenth of cruise speed.
    let limit_frames = (world.scenario().route.length_m() / 0.026
        * world.config().camera.frame_rate_hz) as u64
        + 1000;
    let mut frame = Frame::new(world.width(), world.height());
    let mut first: Option<Truth> = None;
    let start = Instant::now();
    let mut frames = 0;
    while world.pilot_stage() != PilotStage::Done && frames < limit_frames {
        world.capture(&mut frame)?;
        frames += 1;
        let (Some((dir, every, overwrite)), Some((w, pending))) = (dump, csv.as_mut()) else {
            continue;
        };
        if !frame.seq.is_multiple_of(u64::from(every)) {
            continue;
        }
        let truth = world.truth();
        let origin = *first.get_or_insert(truth);
        let (x_px, y_px, theta) = expected_image_motion(&origin.camera, &truth.camera, mm_per_px);
        writeln!(
            w,
            "{},{:.6},{:.4},{:.4},{:.5},{:.6},{:.6},{:.5},{:.6},{:.6},{:.5},{:.4},{:.6}",
            frame.seq,
            truth.t_s,
            x_px,
            y_px,
            theta.to_degrees(),
            truth.camera.x_m,
            truth.camera.y_m,
            truth.camera.theta_rad.to_degrees(),
            truth.vehicle.x_m,
            truth.vehicle.y_m,
            truth.vehicle.theta_rad.to_degrees(),
            truth.speed_mps,
            truth.scale
        )
        .with_context(|| pending.writing())?;
        let path = dir.join(format!("frame_{:06}.png", frame.seq));
        let size = (frame.width, frame.height);
        staged.write_png(&path, "frame", overwrite, size, L8, &frame.data)?;
    }
    if let Some((w, pending)) = csv {
        let name = pending.writing();
        let file = w.into_inner().map_err(|e| e.into_error()).context(name)?;
        staged.add(pending, file)?;
    }
    staged.commit()?;
    let truth = world.truth();
    Ok(DriveSummary {
        distance_m: truth.distance_m,
        frames,
        sim_seconds: truth.t_s,
        wall_seconds: start.elapsed().as_secs_f64(),
        pole_contacts: world.pole_contacts(),
    })
}
