//! `groundtrack path info FILE`: what a recorded path holds (images, length, bytes per
//! image, start and goal) and whether it is damaged; a damaged file exits 2 after the
//! report, naming the offset of the first bad record.

use anyhow::{Result, anyhow};
use groundtrack_registry::{IMAGE_BYTES, path_file};
use groundtrack_tracker::ImagePose;

use crate::cli::{PathArgs, PathCommand};

/// Runs `groundtrack path …`.
pub fn run(args: &PathArgs) -> Result<()> {
    match &args.command {
        PathCommand::Info { file } => info(file),
    }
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
    println!("file             {}", file.display());
    println!(
        "taught with      {}x{} frames, {} mm/px, an image every {} m",
        p.width, p.height, p.mm_per_px, p.interval_m
    );
    println!("images           {}", path.len());
    println!("length           {:.3} m", mm(path.length_px()) / 1000.0);
    println!("bytes per image  {IMAGE_BYTES}");
    println!("poses in         the first frame's image axes (x right, y down)");
    if let Some(start) = path.start() {
        println!("start            {}", pose(&start));
    }
    match (path.has_goal(), path.goal()) {
        (true, Some(goal)) => println!("goal             {}", pose(&goal)),
        _ => println!("goal             not recorded (teaching was cut short)"),
    }
    match &loaded.damage {
        None => {
            println!("bad records      none");
            Ok(())
        }
        Some(d) => {
            println!("bad records      at byte {}: {}", d.offset, d.what);
            Err(anyhow!(
                "{}",
                loaded.damage_message(file).unwrap_or_default()
            ))
        }
    }
}
