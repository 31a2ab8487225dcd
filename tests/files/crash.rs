//! `kill -9` while teaching: the path file, written record by record as the path is
//! taught (each synced) into `FILE.partial`, keeps every image up to the last one written
//! before the kill, and loads — at most the record being written is cut, and said to be;
//! `FILE` itself was never made, and the partial file is never written over by the next
//! teaching.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use groundtrack::files::output_file::partial_of;
use groundtrack_registry::{IMAGE_BYTES, path_file};

/// Kind, length and CRC around a record's payload (the path file's framing).
const RECORD: u64 = (IMAGE_BYTES + 9) as u64;

#[test]
fn killed_while_teaching_the_path_keeps_every_image_written() {
    let dir = common::temp_dir("crash");
    let target = dir.join("taught.gtpath");
    let file = partial_of(&target);
    let mut child = common::Spawned::start(
        common::binary()
            .args([
                "sim",
                "--scenario",
                "indoor",
                "--trips",
                "0.5",
                "--save-path",
            ])
            .arg(&target)
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    // Killed once 60 images are on disk: well into the 267 of the route.
    let started = Instant::now();
    let size = loop {
        let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
        if size > 60 * RECORD {
            break size;
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "teaching stalled"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let status = child.kill().unwrap();
    assert_eq!(status.code(), None, "killed by a signal, not ended");
    let on_disk = std::fs::metadata(&file).unwrap().len();
    let loaded = path_file::load(&file).unwrap();
    let images = loaded.path.len();
    println!(
        "killed at {size} bytes ({on_disk} on disk): {images} images loaded, damage {:?}",
        loaded.damage
    );
    // Every whole record on disk is loaded: the header and the images account for all
    // but at most one record cut in the middle.
    assert!(images >= 60, "{images} images");
    let header = on_disk - images as u64 * RECORD;
    assert!(header < 200 + RECORD, "{header} bytes not in a whole image");
    match &loaded.damage {
        None => assert!(header < 200),
        Some(d) => assert!(d.what.contains("cut short"), "{d:?}"),
    }
    assert!(!loaded.path.has_goal(), "killed before STOP");
    // The images are the route's: 5 cm apart.
    let interval = loaded.path.params().interval_px();
    for pair in loaded.path.poses().windows(2) {
        let step = (pair[1].x_px - pair[0].x_px).hypot(pair[1].y_px - pair[0].y_px);
        assert!((step - interval).abs() < 0.1 * interval, "{step} px apart");
    }
    // And `path info` reads it, saying where the cut is if there is one.
    let out = common::groundtrack(&["path", "info", file.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&out.stdout);
    let counted = said
        .lines()
        .find_map(|l| l.strip_prefix("images"))
        .map(str::trim);
    assert_eq!(counted, Some(images.to_string().as_str()), "{said}");
    // Only renamed into place at STOP: the name taught to was never made.
    assert!(!target.exists());
    // Teaching to the same name again, overwrite or not, leaves the drive cut short alone.
    let before = std::fs::read(&file).unwrap();
    for overwrite in [false, true] {
        let mut args = vec![
            "sim",
            "--scenario",
            "straight",
            "--trips",
            "0.5",
            "--save-path",
        ];
        args.push(target.to_str().unwrap());
        if overwrite {
            args.push("--overwrite");
        }
        let out = common::groundtrack(&args);
        let said = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{said}");
        assert!(
            said.contains("left by a write that did not finish"),
            "{said}"
        );
        assert_eq!(std::fs::read(&file).unwrap(), before);
        assert!(!target.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
