//! The disk full while logging: `sim --log` onto a filesystem of 24 MB (a tmpfs mounted
//! here, which takes root — `.ci/run` is; elsewhere the test says so and skips). The run
//! goes on to its end — taught and repeated, its report written — while the log stops at
//! the first write that fails; the command then exits 2 with one line naming the log,
//! and the log reads back up to its last whole chunk.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use std::process::Command;
use std::time::Duration;

use groundtrack::files::mcap_log::{read_head, read_outputs};
use groundtrack::files::output_file::partial_of;

/// Unmounts the filesystem when the test ends, however it ends.
struct Mounted(std::path::PathBuf);

impl Drop for Mounted {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_ends_the_log_not_the_run() {
    let dir = common::temp_dir("disk-full");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=24m", "tmpfs"])
        .arg(&disk)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        assert!(!is_root(), "root, yet a tmpfs could not be mounted");
        common::skipped(
            "disk_full::a_full_disk_ends_the_log_not_the_run",
            "mounting a small filesystem needs root (CI runs as root)",
            "GROUNDTRACK_ROOT",
        );
        return;
    }
    let _unmount = Mounted(disk.clone());
    let (log, report) = (disk.join("run.mcap"), dir.join("report.json"));
    let out = common::groundtrack_within(
        &[
            "sim",
            "--scenario",
            "straight",
            "--trips",
            "0.5",
            "--log",
            log.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
        Duration::from_secs(300),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    // The run went to its end: taught, repeated, reported.
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["repeat"]["completed_legs"], 1, "{r}");
    assert!(r["stopped"].is_null(), "{r}");
    // Then said the log failed, in one line naming it.
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let last = stderr.lines().last().unwrap_or_default();
    assert!(
        last.contains(&format!("the log {} stopped at frame", log.display())),
        "{last}"
    );
    assert!(last.contains("No space left on device"), "{last}");
    // Unfinished, it was kept under its partial name, said in the line; the log's own
    // name was never made.
    let partial = partial_of(&log);
    assert!(last.contains(&partial.display().to_string()), "{last}");
    assert!(!log.exists());
    // And the log reads back: its description, and every frame of its whole chunks.
    let bytes = std::fs::read(&partial).unwrap();
    assert!(bytes.len() > 23 << 20, "{} bytes", bytes.len());
    read_head(&bytes).unwrap();
    let outputs = read_outputs(&bytes).unwrap();
    println!(
        "{} bytes logged; {} frames read back, then: {:?}",
        bytes.len(),
        outputs.frames.len(),
        outputs.stopped
    );
    // 103 measured: chunks end each second or at 8 MB, so at least two of them (≈ 65
    // frames of 120 kB each) are whole on 24 MB.
    assert!(
        outputs.frames.len() >= 60,
        "{} frames",
        outputs.frames.len()
    );
    for (seq, o) in outputs.frames.iter().enumerate() {
        assert_eq!(o.command.seq, seq as u64);
    }
}

/// Whether this process runs as root (its effective user id, from `/proc`).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("Uid:"))
            .and_then(|ids| ids.split_whitespace().nth(1))
            == Some("0")
    })
}
