//! Bad input, as a new user gives it: a device where a file belongs, files damaged or
//! hand-edited, and the inputs fuzzing once crashed on. Each command exits 2 within
//! seconds with one line naming the file and what is wrong — never a panic, an abort, a
//! hang or memory taken for data that is not there.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use groundtrack::clock::{Clock, Pace};
use groundtrack::files::mcap_log::{self, FLAT_FIELD, RunInfo, TAUGHT_PATH};
use groundtrack::files::output_file::Overwrite;
use groundtrack::relative_search::RelativeSearch;
use groundtrack_registry::{PathParams, PathWriter};

/// Runs `groundtrack ARGS`, which must exit 2 within 20 s, saying one line that contains
/// every one of `said`.
fn refused(args: &[&str], said: &[&str]) {
    let started = Instant::now();
    let out = common::groundtrack_within(args, Duration::from_secs(20));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    println!(
        "{args:?} ({:.2} s): {stderr}",
        started.elapsed().as_secs_f64()
    );
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert_eq!(lines.len(), 1, "{args:?}: one line: {stderr}");
    for s in said {
        assert!(lines[0].contains(s), "{args:?}: {s:?} not in: {stderr}");
    }
}

/// `name` in a directory of its own (tests run side by side).
fn temp(name: &str) -> PathBuf {
    common::temp_dir(&format!("bad-input-{name}")).join(name)
}

#[test]
fn a_device_where_a_file_belongs_is_refused_by_name() {
    let not_a_file = ["/dev/zero", "not a regular file"];
    refused(&["path", "info", "/dev/zero"], &not_a_file);
    refused(&["replay", "/dev/zero"], &["log /dev/zero", not_a_file[1]]);
    refused(
        &["run", "--config", "/dev/zero"],
        &["config /dev/zero", not_a_file[1]],
    );
    refused(
        &["sim", "--texture", "/dev/zero"],
        &["texture /dev/zero", not_a_file[1]],
    );
    refused(&["sim", "--path", "/dev/zero"], &not_a_file);
    refused(
        &["mcu-sim", "--script", "/dev/zero"],
        &["script /dev/zero", not_a_file[1]],
    );
    refused(&["path", "info", "/tmp"], &["/tmp", not_a_file[1]]);
}

#[test]
fn what_fuzzing_crashed_on_is_refused_in_a_line() {
    let found = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/found/log");
    for input in std::fs::read_dir(found).unwrap() {
        let input = input.unwrap().path();
        refused(
            &["replay", input.to_str().unwrap()],
            &[input.to_str().unwrap()],
        );
    }
}

#[test]
fn a_path_file_sound_in_form_but_absurd_in_value_is_refused() {
    let file = temp("wide.gtpath");
    // What a hand edit of the header gives: a checksum that holds, a width that does not.
    PathWriter::create(&file, &PathParams::new(100_000, 480, 0.390625)).unwrap();
    let name = file.to_str().unwrap();
    refused(
        &["path", "info", name],
        &[name, "width 100000: expected 64 to 4096 pixels"],
    );
    refused(&["sim", "--path", name], &[name, "width 100000"]);
}

/// A log whose metadata says `info`, with a flat field of `flat` bytes, the path `path`
/// attached if given, and no frames.
fn log_with(name: &str, info: &RunInfo, flat: usize, path: Option<Vec<u8>>) -> String {
    let file = temp(name);
    let mut attachments = vec![(FLAT_FIELD.to_string(), vec![200u8; flat])];
    attachments.extend(path.map(|bytes| (TAUGHT_PATH.to_string(), bytes)));
    let (sink, logger) = mcap_log::start(
        &file,
        Overwrite::Replace,
        info,
        attachments,
        1,
        &Clock::lock_step(),
    )
    .unwrap();
    drop(sink);
    logger.finish().unwrap();
    file.display().to_string()
}

fn log_of(name: &str, info: &RunInfo, flat: usize) -> String {
    log_with(name, info, flat, None)
}

#[test]
fn a_log_whose_metadata_is_out_of_range_is_refused_naming_the_key() {
    let info = RunInfo {
        width: 64,
        height: 64,
        mm_per_px: 0.390625,
        frame_period_s: 1.0 / 70.0,
        legs: 1,
        search_threads: 1,
        relative: RelativeSearch::Ours,
        quadrant_rule: groundtrack_registry::QuadrantRule::ThreeNearby,
        heading: groundtrack_registry::HeadingFrom::Filtered,
        experiences: groundtrack_registry::ExperienceMode::Learn,
        cap_dn: groundtrack_registry::CAP_DN,
        taught_here: true,
        source: "test".into(),
        pace: Pace::LockStep,
        control: Default::default(),
    };
    // 100 000 × 100 000 frames would be 10 GB each.
    let wide = log_of(
        "wide.mcap",
        &RunInfo {
            width: 100_000,
            height: 100_000,
            ..info.clone()
        },
        16,
    );
    refused(
        &["replay", &wide],
        &[&wide, "'width'", "expected 64 to 4096 pixels"],
    );
    // A NaN frame period once panicked in `Duration::from_secs_f64`.
    let nan = log_of(
        "nan.mcap",
        &RunInfo {
            frame_period_s: f64::NAN,
            ..info.clone()
        },
        4096,
    );
    refused(&["replay", &nan], &[&nan, "'frame_period_s'", "found NaN"]);
    let threads = log_of(
        "threads.mcap",
        &RunInfo {
            search_threads: 100_000,
            ..info.clone()
        },
        4096,
    );
    refused(
        &["replay", &threads],
        &["'search_threads'", "expected 1 to 64 threads"],
    );
    let legs = log_of(
        "legs.mcap",
        &RunInfo {
            legs: 4_000_000_000,
            ..info.clone()
        },
        4096,
    );
    refused(&["replay", &legs], &["'legs'", "expected 1 to 10000 legs"]);
    // A path taught with another camera than the log's frames.
    let other = temp("other.gtpath");
    PathWriter::create(&other, &PathParams::new(512, 480, 0.390625)).unwrap();
    let repeated = RunInfo {
        taught_here: false,
        ..info.clone()
    };
    let path = Some(std::fs::read(&other).unwrap());
    let log = log_with("other.mcap", &repeated, 4096, path);
    refused(
        &["replay", &log],
        &["taught with 512x480 frames at 0.390625 mm/px; this camera is 64x64"],
    );
    let flat = log_of("flat.mcap", &info, 17);
    refused(
        &["replay", &flat],
        &[&flat, "flat_field.mono8 holds 17 bytes, not 64x64"],
    );
}
