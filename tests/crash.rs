//! `kill -9` while teaching: the path file, written record by record as the path is
//! taught (each synced), keeps every image up to the last one written before the kill,
//! and loads — at most the record being written is cut, and said to be.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use groundtrack_registry::{IMAGE_BYTES, path_file};

/// Kind, length and CRC around a record's payload (the path file's framing).
const RECORD: u64 = (IMAGE_BYTES + 9) as u64;

#[test]
fn killed_while_teaching_the_path_keeps_every_image_written() {
    let dir = common::temp_dir("crash");
    let file = dir.join("taught.gtpath");
    let mut child = Command::new(env!("CARGO_BIN_EXE_groundtrack"))
        .args([
            "sim",
            "--scenario",
            "indoor",
            "--trips",
            "0.5",
            "--save-path",
        ])
        .arg(&file)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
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
    child.kill().unwrap();
    let status = child.wait().unwrap();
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
    let _ = std::fs::remove_dir_all(&dir);
}
