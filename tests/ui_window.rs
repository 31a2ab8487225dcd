//! The debug window for real: `groundtrack sim --ui` opens an X11 window (eframe, glow)
//! under Xvfb, runs the simulation a few seconds, takes a screenshot of itself and closes
//! by itself; the screenshot is the window's size and shows something. Needs `xvfb-run`
//! and Mesa's GL, which `.ci/run` installs and then sets `GROUNDTRACK_XVFB=1`, without
//! which a machine lacking them skips the test (saying so). Feature `ui`.

#![cfg(feature = "ui")]
#![allow(clippy::unwrap_used)] // tests may unwrap

use std::collections::HashSet;
use std::process::Command;

#[test]
fn sim_ui_opens_a_real_window_and_closes_by_itself() {
    let have = Command::new("xvfb-run")
        .arg("--help")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("GROUNDTRACK_XVFB").is_none(),
            "GROUNDTRACK_XVFB is set but xvfb-run is missing"
        );
        println!("skipped: apt-get install xvfb libgl1-mesa-dri (as .ci/run does) to run it");
        return;
    }
    let dir = std::env::temp_dir().join(format!("groundtrack-ui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("window.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1600x1000x24"])
        .arg(env!("CARGO_BIN_EXE_groundtrack"))
        .args(["sim", "--ui", "--ui-seconds", "6", "--ui-screenshot"])
        .arg(&shot)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stdout}\n{stderr}", out.status);
    // The run went on while the window showed it, and ended when the window closed.
    assert!(stdout.contains("indoor: teaching with the pilot"), "{stdout}");
    assert!(stdout.contains("0 of 4 legs driven"), "{stdout}");
    let image = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (1400, 860));
    // The camera's floor, the map, the plots: many colours, not a blank window.
    let colours: HashSet<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    println!("{} colours in the screenshot", colours.len());
    assert!(colours.len() > 200, "{} colours", colours.len());
    let _ = std::fs::remove_dir_all(&dir);
}
