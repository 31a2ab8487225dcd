//! MCAP logs and their replay, on a short simulated teach and repeat (1 m straight, about
//! 900 frames with every image, at 224 × 216 like the golden log to keep the files small): the same seed gives the same log (wall-clock times
//! aside), replaying a log reproduces every pose, correction and command in it, a log cut
//! short replays up to its last complete chunk, and a file that is not a log is refused
//! with one line and exit 2. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::path::Path;
use std::sync::Arc;

use groundtrack::commands::replay::{compare, replay};
use groundtrack::files::mcap_log::{read_outputs, stream_frames};
use groundtrack::files::output_file::Overwrite;
use groundtrack::harness::sim_run::{SimRun, simulate_logged};
use groundtrack::relative_search::RelativeSearch;
use groundtrack_sim::{Route, Scenario, Segment, SimConfig};
use groundtrack_vehicle::Pose2;

/// Teaches 1 m of the straight scenario and repeats it once, logging to `file`.
fn logged_run(file: &Path) {
    logged_run_with(file, RelativeSearch::Ours);
}

/// [`logged_run`] with the relative search `relative`.
fn logged_run_with(file: &Path, relative: RelativeSearch) {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(1.0)]);
    let mut config = SimConfig::default();
    let cam = &mut config.camera;
    (cam.width, cam.height, cam.mm_per_px) = (224, 216, 2.0 * cam.mm_per_px);
    let run = SimRun {
        relative,
        ..SimRun::new(scenario, config)
    };
    let (outcome, stats) = simulate_logged(run, file, Overwrite::Replace, 1, None).unwrap();
    let stats = stats.unwrap();
    assert_eq!(stats.images_dropped, 0);
    assert_eq!(outcome.report.repeat.completed_legs, 1);
    assert!(outcome.report.absolute_search.accepted >= 15);
}

/// A run with the paper's relative search (`--search paper`) says so in its log, and its
/// replay runs the paper's search again: every output the same.
#[test]
fn a_run_with_the_papers_search_replays_with_it() {
    let dir = common::temp_dir("replay-paper");
    let file = dir.join("paper.mcap");
    logged_run_with(&file, RelativeSearch::Paper);
    let bytes = std::fs::read(&file).unwrap();
    let head = groundtrack::files::mcap_log::read_head(&bytes).unwrap();
    assert_eq!(
        head.info.get("relative_search").map(String::as_str),
        Some("paper")
    );
    let logged = read_outputs(&bytes).unwrap();
    let replayed = replay(Arc::new(bytes), &file).unwrap();
    compare(&logged.frames, &replayed.outputs, false).unwrap();
    assert_eq!(replayed.report.repeat.completed_legs, 1);
}

/// Every frame's image (its bytes), inputs and sequence number, in order.
fn frames_of(bytes: &[u8]) -> Vec<(u64, u32, Vec<u8>, String)> {
    let mut out = Vec::new();
    let stopped = stream_frames(bytes, |f| {
        out.push((f.frame.seq, f.run, f.frame.data, format!("{:?}", f.inputs)));
        true
    })
    .unwrap();
    assert_eq!(stopped, None);
    out
}

#[test]
fn the_same_seed_gives_the_same_log_and_replay_reproduces_it() {
    let dir = common::temp_dir("replay-same");
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    logged_run(&a);
    logged_run(&b);
    let (bytes_a, bytes_b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());

    // The same log: frames, inputs and every output, wall-clock times aside.
    let (frames_a, frames_b) = (frames_of(&bytes_a), frames_of(&bytes_b));
    assert!(frames_a.len() > 500, "{} frames", frames_a.len());
    assert!(frames_a == frames_b, "the frames differ");
    let (out_a, out_b) = (
        read_outputs(&bytes_a).unwrap(),
        read_outputs(&bytes_b).unwrap(),
    );
    assert_eq!(out_a.stopped, None);
    assert_eq!(out_a.frames.len(), frames_a.len());
    compare(&out_a.frames, &out_b.frames, false).unwrap();
    let corrections = out_a.frames.iter().filter(|o| o.absolute.is_some()).count();
    assert!(corrections >= 15, "{corrections} corrections");

    // Replayed: the same again.
    let replayed = replay(Arc::new(bytes_a), &a).unwrap();
    assert_eq!(replayed.truncated, None);
    compare(&out_a.frames, &replayed.outputs, false).unwrap();
    assert_eq!(replayed.report.repeat.completed_legs, 1);

    // One pose moved by a millionth of a pixel is found, with its frame and topic.
    let mut moved = replayed.outputs.clone();
    moved[300].relative.pose[0] += 1e-6;
    let err = compare(&out_a.frames, &moved, false)
        .unwrap_err()
        .to_string();
    let seq = out_a.frames[300].relative.seq;
    assert!(
        err.starts_with(&format!("frame {seq}: /search/relative differs")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_cut_short_replays_up_to_its_last_complete_chunk() {
    let dir = common::temp_dir("replay-cut");
    let file = dir.join("run.mcap");
    logged_run(&file);
    let bytes = std::fs::read(&file).unwrap();
    let whole = frames_of(&bytes).len();
    let cut: Vec<u8> = bytes[..bytes.len() * 2 / 3].to_vec();
    let logged = read_outputs(&cut).unwrap();
    assert!(logged.stopped.is_some());
    let replayed = replay(Arc::new(cut), &file).unwrap();
    assert!(replayed.truncated.is_some());
    let n = replayed.outputs.len();
    assert!(n > whole / 2 && n < whole, "{n} of {whole} frames replayed");
    compare(&logged.frames, &replayed.outputs, true).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_that_is_not_a_log_is_refused() {
    let dir = common::temp_dir("replay-not");
    let file = dir.join("notes.mcap");
    std::fs::write(&file, b"these are not the frames you are looking for\n").unwrap();
    let out = common::groundtrack(&["replay", file.to_str().unwrap(), "--check"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("notes.mcap") && stderr.contains("not an MCAP file"),
        "{stderr}"
    );
    let missing = dir.join("missing.mcap");
    let out = common::groundtrack(&["replay", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("missing.mcap"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
