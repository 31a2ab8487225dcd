//! `groundtrack path info FILE`: what a recorded path holds (images, length, bytes per
//! image, start and goal, the experiences of its stretches) and whether it is damaged; a
//! damaged file exits 2 after the report, naming the offset of the first bad record.
//! `groundtrack path list [DIR]`: the paths a vehicle keeps, with their length, image
//! count and date.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use groundtrack_registry::experience::MAX_PER_IMAGE;
use groundtrack_registry::{IMAGE_BYTES, TaughtPath, path_file};
use groundtrack_tracker::ImagePose;

use crate::cli::{PathArgs, PathCommand};
use crate::console;
use crate::files::config::RunConfig;
use crate::files::path_store::{PathStore, utc_minute};

/// Runs `groundtrack path …`.
pub fn run(args: &PathArgs) -> Result<()> {
    match &args.command {
        PathCommand::Info { file } => info(file),
        PathCommand::List { dir, config } => {
            let dir = match (dir, config) {
                (Some(dir), _) => dir.clone(),
                (None, Some(config)) => RunConfig::load(config)?.paths_dir,
                (None, None) => PathBuf::from("paths"),
            };
            list(&dir)
        }
    }
}

fn list(dir: &Path) -> Result<()> {
    if !dir.exists() {
        return Err(anyhow!("paths directory {}: not found", dir.display()));
    }
    let entries = PathStore::open(dir)?.list()?;
    if entries.is_empty() {
        outln!("no paths in {}", dir.display());
        return Ok(());
    }
    outln!(
        "{:<24} {:>9} {:>7}  taught (UTC)      state",
        "name",
        "length",
        "images"
    );
    for entry in entries {
        let when = utc_minute(entry.modified);
        match path_file::load(&entry.file) {
            Ok(loaded) => {
                let path = &loaded.path;
                let m = path.length_px() * path.params().mm_per_px / 1000.0;
                let state = match (&loaded.damage, path.has_goal()) {
                    (Some(d), _) => format!("damaged at byte {}", d.offset),
                    (None, false) => "no goal (cut short)".to_owned(),
                    (None, true) => "ok".to_owned(),
                };
                outln!(
                    "{:<24} {m:>7.2} m {:>7}  {when}  {state}",
                    entry.name,
                    path.len()
                );
            }
            Err(e) => outln!(
                "{:<24} {:>9} {:>7}  {when}  unreadable: {e}",
                entry.name,
                "",
                ""
            ),
        };
        // Nobody reads the rest: the other paths are not loaded.
        console::check_stdout()?;
    }
    Ok(())
}

/// Stretches `path info` counts the experiences in: at most this many.
const STRETCHES: f64 = 20.0;

/// How many experiences the path holds, in all and along it: per stretch of whole metres
/// (at most [`STRETCHES`]), its images, their experiences and the images without any.
fn experiences(path: &TaughtPath) {
    let e = path.experiences();
    let total = e.total();
    outln!(
        "experiences      {total} (at most {MAX_PER_IMAGE} an image, the newest; the next \
         repeat's are number {})",
        e.session()
    );
    if total == 0 || path.is_empty() {
        return;
    }
    let mm_per_px = path.params().mm_per_px;
    let length_m = path.length_px() * mm_per_px / 1000.0;
    let stretch_m = (length_m / STRETCHES).ceil().max(1.0);
    outln!("  from      to  images  experiences  images without");
    let poses = path.poses();
    let mut along_m = 0.0;
    let mut row = (0usize, 0usize, 0usize);
    let mut from_m = 0.0;
    for i in 0..path.len() {
        if i > 0 {
            let (a, b) = (&poses[i - 1], &poses[i]);
            along_m += (b.x_px - a.x_px).hypot(b.y_px - a.y_px) * mm_per_px / 1000.0;
        }
        if along_m >= from_m + stretch_m && row.0 > 0 {
            print_stretch(from_m, from_m + stretch_m, row);
            from_m += stretch_m * ((along_m - from_m) / stretch_m).floor();
            row = (0, 0, 0);
        }
        let n = e.count(i);
        row = (row.0 + 1, row.1 + n, row.2 + usize::from(n == 0));
    }
    print_stretch(from_m, along_m.max(from_m), row);
}

fn print_stretch(from_m: f64, to_m: f64, (images, experiences, without): (usize, usize, usize)) {
    outln!("{from_m:>4.0} m {to_m:>5.0} m  {images:>6}  {experiences:>11}  {without:>14}");
}

fn info(file: &std::path::Path) -> Result<()> {
    let loaded = path_file::load(file)?;
    let path = &loaded.path;
    let p = path.params();
    let mm = |px: f64| px * p.mm_per_px;
    let pose = |pose: &ImagePose| {
        format!(
            "x {:.1} mm, y {:.1} mm, heading {:.2}°",
            mm(pose.x_px),
            mm(pose.y_px),
            pose.theta_rad.to_degrees()
        )
    };
    outln!("file             {}", file.display());
    outln!(
        "taught with      {}x{} frames, {} mm/px, an image every {} m",
        p.width,
        p.height,
        p.mm_per_px,
        p.interval_m
    );
    outln!("images           {}", path.len());
    outln!("length           {:.3} m", mm(path.length_px()) / 1000.0);
    outln!("bytes per image  {IMAGE_BYTES}");
    outln!("poses in         the first frame's image axes (x right, y down)");
    if let Some(start) = path.start() {
        outln!("start            {}", pose(&start));
    }
    match (path.has_goal(), path.goal()) {
        (true, Some(goal)) => outln!("goal             {}", pose(&goal)),
        _ => outln!("goal             not recorded (teaching was cut short)"),
    }
    experiences(path);
    match &loaded.damage {
        None => {
            outln!("bad records      none");
            console::check_stdout()
        }
        Some(d) => {
            outln!("bad records      at byte {}: {}", d.offset, d.what);
            if loaded.whole() {
                outln!("                 after the goal: experiences lost, the path whole");
            }
            Err(anyhow!(
                "{}",
                loaded.damage_message(file).unwrap_or_default()
            ))
        }
    }
}
