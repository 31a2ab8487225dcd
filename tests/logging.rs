//! MCAP logging: live, a disk that falls behind loses images, never records; ten minutes
//! logged without images stay under 20 MB; and a reader we did not write (Python's `mcap`
//! with `mcap-protobuf-support`) decodes `/camera/image` as a 512 × 480 mono8 RawImage and
//! `/pose` as a PoseInFrame, matching what we logged. That last test needs the Python
//! packages, which `.ci/run` installs; it sets `GROUNDTRACK_INTEROP=1`, without which a
//! machine lacking them skips the test with a note. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use groundtrack::clock::{Clock, Pace};
use groundtrack::files::mcap_log::{self, RunInfo, read_outputs, stream_frames};
use groundtrack::files::output_file::Overwrite;
use groundtrack::record::FrameRecord;
use groundtrack::relative_search::RelativeSearch;
use groundtrack_control::Decision;
use groundtrack_control::Mode;
use groundtrack_localize::to_world;
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{Frame, InputState};
use serde_json::Value;

fn info() -> RunInfo {
    RunInfo {
        width: 512,
        height: 480,
        mm_per_px: 0.390625,
        frame_period_s: 1.0 / 70.0,
        legs: 1,
        search_threads: 2,
        relative: RelativeSearch::Ours,
        quadrant_rule: groundtrack_registry::QuadrantRule::ThreeNearby,
        heading: groundtrack_registry::HeadingFrom::Filtered,
        experiences: groundtrack_registry::ExperienceMode::Learn,
        cap_dn: groundtrack_registry::CAP_DN,
        taught_here: true,
        source: "test".into(),
        pace: Pace::LockStep,
        control: Default::default(),
    }
}

fn record(seq: u64) -> FrameRecord {
    FrameRecord {
        seq,
        timestamp_ns: seq * 14_285_714,
        inputs: InputState::default(),
        mode: Mode::Recording,
        estimate: ImagePose {
            x_px: seq as f64 * 0.1,
            y_px: 0.0,
            theta_rad: 0.0,
        },
        truth: None,
        relative_ms: 0.5,
        lost: false,
        quality: 0.5,
        sad_per_px: 3.0,
        unrefined: false,
        registered: None,
        requested: None,
        search: None,
        decision: Decision::default(),
    }
}

/// Frames of noise handed over as fast as they come, without waiting (live): zstd cannot
/// keep up, so images are left out — counted — while every frame's record is in the file.
#[test]
fn live_a_slow_disk_loses_images_not_records() {
    let dir = common::temp_dir("logging-live");
    let file = dir.join("live.mcap");
    let (sink, logger) = mcap_log::start(
        &file,
        Overwrite::Replace,
        &info(),
        Vec::new(),
        1,
        &Clock::live(),
    )
    .unwrap();
    let mut frame = Frame::new(512, 480);
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for v in &mut frame.data {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *v = x as u8;
    }
    let frames = 2000;
    for seq in 0..frames {
        frame.seq = seq;
        frame.data[seq as usize] ^= 0xff;
        sink.frame(&record(seq), &frame).unwrap();
    }
    let dropped = sink.images_dropped();
    drop(sink);
    logger.finish().unwrap();
    assert!(dropped > 0, "no image dropped");
    let bytes = std::fs::read(&file).unwrap();
    let logged = read_outputs(&bytes).unwrap();
    assert_eq!(logged.stopped, None);
    assert_eq!(logged.frames.len(), frames as usize);
    for (seq, o) in logged.frames.iter().enumerate() {
        assert_eq!(o.relative.seq, seq as u64);
        assert_eq!(o.relative.pose[0], seq as f64 * 0.1);
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let image_channel = summary
        .channels
        .values()
        .find(|c| c.topic == "/camera/image")
        .unwrap()
        .id;
    let counts = summary.stats.unwrap().channel_message_counts;
    assert_eq!(counts[&image_channel], frames - dropped);
    println!("{dropped} of {frames} images dropped, every record kept");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `sim --scenario straight --trips 0.5` logged with `--log-images N`; the log's
/// bytes and the report.
fn logged_sim(dir: &Path, images: &str) -> (PathBuf, Value) {
    let (log, report) = (dir.join("run.mcap"), dir.join("report.json"));
    let out = common::groundtrack(&[
        "sim",
        "--scenario",
        "straight",
        "--trips",
        "0.5",
        "--log",
        log.to_str().unwrap(),
        "--log-images",
        images,
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    (log, report)
}

#[test]
fn ten_minutes_without_images_stay_under_20_mb() {
    let dir = common::temp_dir("logging-size");
    let (log, report) = logged_sim(&dir, "0");
    let bytes = std::fs::read(&log).unwrap();
    let seconds = report["sim_seconds"].as_f64().unwrap();
    let per_ten_minutes = bytes.len() as f64 * 600.0 / seconds;
    println!(
        "{} bytes for {seconds:.0} s: {:.1} MB per ten minutes",
        bytes.len(),
        per_ten_minutes / 1e6
    );
    assert!(per_ten_minutes < 20e6, "{per_ten_minutes:.0} bytes");
    assert_eq!(report["log_images_dropped"], 0);
    // No images, and every frame's outputs.
    let frames = report["frames"].as_u64().unwrap();
    let logged = read_outputs(&bytes).unwrap();
    assert_eq!(logged.frames.len() as u64, frames);
    let err = stream_frames(&bytes, |_| true).unwrap_err().to_string();
    assert!(err.contains("--log-images 1"), "{err}");
    // The run's messages are on /log: the jobs as they begin.
    let lines: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/log")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(
        lines
            .iter()
            .any(|l| l.contains("teaching: waiting for REC")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.contains("repeating 1 legs")),
        "{lines:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_reader_we_did_not_write_decodes_the_image_and_the_pose() {
    let have = Command::new("python3")
        .args(["-c", "import mcap, mcap_protobuf"])
        .status()
        .is_ok_and(|s| s.success());
    if !have {
        common::skipped(
            "a_reader_we_did_not_write_decodes_the_image_and_the_pose",
            "Python's mcap and mcap-protobuf-support are missing: pip install mcap \
             mcap-protobuf-support (as .ci/run does)",
            "GROUNDTRACK_INTEROP",
        );
        return;
    }
    let dir = common::temp_dir("logging-interop");
    let (log, _) = logged_sim(&dir, "100");
    let bytes = std::fs::read(&log).unwrap();
    let pose_index = 3000;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/interop/read_log.py");
    let out = common::output_within(
        Command::new("python3").args([script, log.to_str().unwrap(), &pose_index.to_string()]),
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let found: Value = serde_json::from_slice(&out.stdout).unwrap();

    let image = &found["image"];
    assert_eq!(image["type"], "foxglove.RawImage");
    assert_eq!(
        (image["width"].as_u64(), image["height"].as_u64()),
        (Some(512), Some(480))
    );
    assert_eq!(image["encoding"], "mono8");
    assert_eq!(image["bytes"], 512 * 480);
    let mut first: Option<u64> = None;
    let _ = stream_frames(&bytes, |f| {
        first.get_or_insert(f.frame.data.iter().map(|&v| u64::from(v)).sum());
        false
    });
    assert_eq!(image["sum"].as_u64(), first);

    let pose = &found["pose"];
    assert_eq!(pose["type"], "foxglove.PoseInFrame");
    assert_eq!(pose["frame_id"], "odom");
    let logged = read_outputs(&bytes).unwrap();
    let ours = &logged.frames[pose_index].relative;
    let p = ImagePose {
        x_px: ours.pose[0],
        y_px: ours.pose[1],
        theta_rad: ours.pose[2],
    };
    let world = to_world(&p, 0.390625);
    assert_eq!(pose["x"].as_f64(), Some(world.x_m));
    assert_eq!(pose["y"].as_f64(), Some(world.y_m));
    let heading = 2.0
        * pose["qz"]
            .as_f64()
            .unwrap()
            .atan2(pose["qw"].as_f64().unwrap());
    assert!((heading - world.theta_rad).abs() < 1e-12);
    assert_eq!(found["poses"].as_u64(), Some(logged.frames.len() as u64));
    for (topic, schema) in [
        ("/camera/image", "foxglove.RawImage"),
        ("/pose", "foxglove.PoseInFrame"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/path/taught", "foxglove.PosesInFrame"),
        ("/log", "foxglove.Log"),
        ("/search/absolute", "groundtrack.AbsoluteSearch"),
        ("/control/command", "groundtrack.Command"),
        ("/vehicle/input", "groundtrack.Input"),
    ] {
        assert_eq!(found["topics"][topic][0], schema, "{topic}");
    }
    println!("{}", found["topics"]);
    let _ = std::fs::remove_dir_all(&dir);
}
