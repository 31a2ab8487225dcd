//! `groundtrack mcu-sim` as a person uses it: started with the example script, it prints
//! the pseudo-terminal to connect to; the serial link connects, sends a command a frame,
//! and reads the script's REC press and RC channels back; the line a second shows what
//! arrived and was applied. A bad script is refused in one line.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::time::{Duration, Instant};

use groundtrack_vehicle::serial::{BAUD, SerialLink};
use groundtrack_vehicle::{Drive, Inputs};

#[test]
fn the_example_script_reaches_the_serial_link() {
    let mut child = common::Spawned::start(
        common::binary()
            .args([
                "mcu-sim",
                "--script",
                "assets/mcu-sim-teach-repeat.txt",
                "--for",
                "2.6",
            ])
            .stdout(Stdio::piped()),
    );
    let mut lines = BufReader::new(child.child().stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let path = first.strip_prefix("mcu-sim: connect to ").unwrap();
    let link = SerialLink::open(path, BAUD).unwrap();
    let (mut drive, mut inputs) = (link.drive(), link.inputs());
    let start = Instant::now();
    let (mut rec_seen, mut rc_seen) = (false, None);
    while start.elapsed() < Duration::from_millis(2200) {
        drive.pass_through().unwrap();
        let state = inputs.poll().unwrap();
        rec_seen |= state.buttons.rec;
        if rc_seen.is_none() && state.rc.is_some_and(|rc| rc.throttle == 26) {
            rc_seen = Some(start.elapsed());
        }
        std::thread::sleep(Duration::from_millis(14));
    }
    // The script: REC pressed at 1.0 s, the throttle at 26 from 1.5 s.
    assert!(rec_seen);
    let rc_at = rc_seen.unwrap();
    assert!(rc_at > Duration::from_millis(1300), "{rc_at:?}");
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    assert!(child.wait_within(Duration::from_secs(60)).success());
    println!("{first}\n{}", rest.join("\n"));
    // "  2.0 s  pass-through   68 commands/s  applied   +0   +0  +26  buttons ---  rc …"
    let second = rest
        .iter()
        .find(|l| l.trim_start().starts_with("2.0 s"))
        .unwrap();
    assert!(second.contains("pass-through"), "{second}");
    assert!(second.contains("applied   +0   +0  +26"), "{second}");
    let per_second: u32 = second
        .split("commands/s")
        .next()
        .unwrap()
        .split_whitespace()
        .last()
        .unwrap()
        .parse()
        .unwrap();
    assert!((55..=72).contains(&per_second), "{second}");
    assert!(
        second.contains("bad frames 0  watchdog trips 0"),
        "{second}"
    );
}

#[test]
fn a_bad_script_is_refused_naming_the_line() {
    let dir = std::env::temp_dir().join(format!("groundtrack-mcu-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("bad.txt");
    std::fs::write(&script, "0.5 rc 0 0 0\n1.0 press record\n").unwrap();
    let out = common::groundtrack(&["mcu-sim", "--script", script.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.txt: line 2: expected a button (rec, stop or play), found `record`"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
