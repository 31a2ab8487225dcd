//! `groundtrack path info` on path files written by the registry: a sound one, one with a
//! flipped byte, one cut short by a crash, and a file that is not a path at all.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::process::Output;

use groundtrack_registry::{GroundImage, IMAGE_BYTES, PATCH_PIXELS, PathParams, PathWriter};
use groundtrack_tracker::ImagePose;

fn path_info(file: &std::path::Path) -> Output {
    common::groundtrack(&["path", "info", file.to_str().unwrap()])
}

/// 268 images 5 cm apart along x (13.35 m), and the goal 2 cm further.
fn write(file: &std::path::Path, finish: bool) {
    let params = PathParams::new(512, 480, 0.390625);
    let mut w = PathWriter::create(file, &params).unwrap();
    w.set_sync(false);
    for i in 0..268 {
        w.append(&GroundImage {
            pose: ImagePose {
                x_px: -128.0 * f64::from(i),
                y_px: 0.0,
                theta_rad: 0.0,
            },
            pixels: [i as u8; PATCH_PIXELS],
        })
        .unwrap();
    }
    if finish {
        w.finish(&ImagePose {
            x_px: -128.0 * 267.0 - 51.2,
            y_px: 0.0,
            theta_rad: 0.0,
        })
        .unwrap();
    }
}

fn field<'a>(out: &'a str, name: &str) -> &'a str {
    out.lines()
        .find_map(|l| l.strip_prefix(name))
        .map(str::trim)
        .unwrap_or_else(|| panic!("no {name} in\n{out}"))
}

#[test]
fn info_reports_a_sound_path() {
    let dir = common::temp_dir("path-info");
    let file = dir.join("indoor.path");
    write(&file, true);
    let o = path_info(&file);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert_eq!(field(&out, "images"), "268");
    assert_eq!(field(&out, "length"), "13.370 m");
    assert_eq!(field(&out, "bytes per image"), IMAGE_BYTES.to_string());
    assert_eq!(field(&out, "bad records"), "none");
    assert!(field(&out, "goal").starts_with("x -13370.0 mm"), "{out}");
}

#[test]
fn info_on_damaged_files_reports_the_damage_and_exits_2() {
    let dir = common::temp_dir("path-damage");
    let file = dir.join("taught.path");
    write(&file, true);
    let sound = std::fs::read(&file).unwrap();
    let record = IMAGE_BYTES + 9;
    let header = sound.len() - 268 * record - (24 + 9);

    // A flipped byte inside image 100.
    let mut flipped = sound.clone();
    flipped[header + 100 * record + 500] ^= 0xff;
    std::fs::write(&file, &flipped).unwrap();
    let o = path_info(&file);
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(field(&out, "images"), "100");
    let offset = (header + 100 * record).to_string();
    assert!(field(&out, "bad records").contains(&offset), "{out}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("taught.path") && err.contains(&offset),
        "{err}"
    );

    // Cut short while writing image 201 (a crash): 200 images kept, no goal.
    std::fs::write(&file, &sound[..header + 200 * record + 1000]).unwrap();
    let o = path_info(&file);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(field(&out, "images"), "200");
    assert!(field(&out, "goal").starts_with("not recorded"), "{out}");

    // Not a path file at all: one line, exit 2.
    std::fs::write(&file, b"\x89PNG\r\n\x1a\n not a path").unwrap();
    let o = path_info(&file);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("taught.path") && err.contains("not a groundtrack path file"),
        "{err}"
    );
    let o = path_info(&dir.join("absent.path"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("absent.path"));
}
