//! The debug window for real: `groundtrack sim --ui`, `replay --ui` and `run --ui` open an
//! X11 window (eframe, glow) under Xvfb, run a few seconds, take a screenshot of
//! themselves and close by themselves; the screenshot is the window's size and shows
//! something. Needs `xvfb-run`
//! and Mesa's GL, which `.ci/run` installs and then sets `GROUNDTRACK_XVFB=1`, without
//! which a machine lacking them skips the test (saying so). Feature `ui`.

#![cfg(feature = "ui")]
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::collections::HashSet;
use std::process::{Command, Stdio};
use std::time::Duration;

/// Runs `groundtrack ARGS --ui --ui-seconds S --ui-screenshot …` under Xvfb; its standard
/// output, once the screenshot has been checked (`None`: no Xvfb here).
fn in_a_window(args: &[&str], seconds: &str) -> Option<String> {
    let have = Command::new("xvfb-run")
        .arg("--help")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !have {
        common::skipped(
            &format!("ui_window ({})", args[0]),
            "xvfb-run is missing: apt-get install xvfb libgl1-mesa-dri (as .ci/run does)",
            "GROUNDTRACK_XVFB",
        );
        return None;
    }
    let name = format!("groundtrack-ui-{}-{}", args[0], std::process::id());
    let dir = std::env::temp_dir().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("window.png");
    let out = common::output_within(
        Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1600x1000x24"])
            .arg(env!("CARGO_BIN_EXE_groundtrack"))
            .args(args)
            .args(["--ui", "--ui-seconds", seconds, "--ui-screenshot"])
            .arg(&shot)
            .current_dir(env!("CARGO_MANIFEST_DIR")),
        Duration::from_secs(120),
    );
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stdout}\n{stderr}", out.status);
    let image = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (1400, 860));
    // The camera's floor, the map, the plots: many colours, not a blank window.
    let colours: HashSet<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    println!("{args:?}: {} colours in the screenshot", colours.len());
    assert!(colours.len() > 200, "{} colours", colours.len());
    let _ = std::fs::remove_dir_all(&dir);
    Some(stdout)
}

#[test]
fn sim_ui_opens_a_real_window_and_closes_by_itself() {
    let Some(stdout) = in_a_window(&["sim"], "6") else {
        return;
    };
    // The run went on while the window showed it, and ended when the window closed.
    assert!(
        stdout.contains("indoor: teaching with the pilot"),
        "{stdout}"
    );
    assert!(stdout.contains("0 of 4 legs driven"), "{stdout}");
}

#[test]
fn replay_and_run_open_the_same_window() {
    let log = "assets/golden/straight-and-arc.mcap";
    let Some(stdout) = in_a_window(&["replay", log], "3") else {
        return;
    };
    assert!(stdout.contains("replayed"), "{stdout}");
    // REC comes 3 s after the camera, which takes `run` 2–3 s to start (REC came 5.3 s in,
    // on a slow day, while the config check still built the floor): the window stays 9 s.
    let Some(stdout) = in_a_window(&["run", "--config", "assets/sim-serial.toml"], "9") else {
        return;
    };
    // The window closed while teaching: what was taught is kept, and said to have no goal.
    assert!(stdout.contains("run: REC: teaching"), "{stdout}");
    assert!(stdout.contains("the window closed"), "{stdout}");
}
