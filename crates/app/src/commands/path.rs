//! `groundtrack path info FILE`: what a recorded path holds (images, length, bytes per
//! image, start and goal) and whether it is damaged; a damaged file exits 2 after the
//! report, naming the offset of the first bad record. `groundtrack path list [DIR]`: the
//! paths a vehicle keeps, with their length, image count and date.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use groundtrack_registry::{IMAGE_BYTES, path_file};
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
    match &loaded.damage {
        None => {
            outln!("bad records      none");
            console::check_stdout()
        }
        Some(d) => {
            outln!("bad records      at byte {}: {}", d.offset, d.what);
            Err(anyhow!(
                "{}",
                loaded.damage_message(file).unwrap_or_default()
            ))
        }
    }
}
