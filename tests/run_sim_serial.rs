//! The acceptance test of `groundtrack run`, the closest this machine comes to the vehicle:
//! `run --config assets/sim-serial.toml` with the simulated world as the camera, in real
//! time, its drive over a pseudo-terminal to a `groundtrack mcu-sim` that `run` starts, and
//! the simulated vehicle moved by the outputs that microcontroller reports applied. The
//! script (the virtual pilot's drive, `assets/mcu-sim-indoor.txt`) teaches `indoor` by RC
//! and buttons, then presses PLAY: one round trip, from the goal, is repeated.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::fs;

#[test]
fn run_teaches_indoor_over_the_serial_link_and_repeats_a_round_trip() {
    let dir = std::env::temp_dir().join(format!("groundtrack-run-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    // The bench config as it is, but its paths kept in the test's directory.
    let config = fs::read_to_string("assets/sim-serial.toml").unwrap();
    let config = config.replace("dir = \"../target/sim-serial-paths\"", "dir = \"paths\"");
    assert!(config.contains("dir = \"paths\""));
    fs::write(dir.join("sim-serial.toml"), config).unwrap();
    fs::copy("assets/mcu-sim-indoor.txt", dir.join("mcu-sim-indoor.txt")).unwrap();
    let report_file = dir.join("report.json");
    let (config, report) = (dir.join("sim-serial.toml"), report_file.to_str().unwrap());
    let args = [
        "run",
        "--jobs",
        "2",
        "--config",
        config.to_str().unwrap(),
        "--report",
        report,
    ];
    // The script lasts 166 s: killed if it runs twice that.
    let out = common::groundtrack_within(&args, std::time::Duration::from_secs(330));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let said: Vec<&str> = stdout
        .lines()
        .filter(|l| !l.starts_with("run: recording") && !l.starts_with("run: leg"))
        .collect();
    println!("{}", said.join("\n"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("run: REC: teaching path-001"), "{stdout}");
    assert!(
        stdout.contains("run: PLAY: repeating path-001 from its goal"),
        "{stdout}"
    );
    assert!(stdout.contains("run: path-001: 2 legs driven"), "{stdout}");
    // A line a second while it runs (teaching 53 s, repeating 105 s).
    assert!(stdout.matches("run: leg ").count() > 90, "{stdout}");
    assert!(dir.join("paths/path-001.gtpath").is_file());

    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&report_file).unwrap()).unwrap();
    println!("{}", serde_json::to_string_pretty(&report).unwrap());
    let f = |path: &str| report.pointer(path).unwrap().as_f64().unwrap();
    // Taught: the route by RC, 13.3 m, 267 images.
    assert!(f("/teach/images") > 250.0, "{report}");
    assert_eq!(f("/repeat/legs"), 2.0);
    assert_eq!(f("/repeat/completed_legs"), 2.0);
    assert_eq!(f("/repeat/gate_collisions"), 0.0);
    // The indoor bounds (measured 1.40 / 3.39 mm, the lock-step indoor run's 1.42 / 3.39).
    assert!(f("/repeat/deviation_mm/mean") < 2.1, "{report}");
    assert!(f("/repeat/deviation_mm/max") < 5.0, "{report}");
    assert!(f("/repeat/heading_deviation_deg/max") < 1.2, "{report}");
    // Every search answered was right (534 accepted of 534, none wrongly).
    assert!(f("/absolute_search/accepted") > 400.0, "{report}");
    assert_eq!(f("/absolute_search/false_accepted"), 0.0);
    assert!(report["stopped"].is_null(), "{report}");
    // No frame late but while the machine stalled (1 of 11 189 frames, in a stall).
    assert_eq!(
        f("/frame_deadline_misses"),
        f("/frame_deadline_misses_in_machine_stalls"),
        "{report}"
    );
    assert!(f("/frames") > 10_000.0, "{report}");
    assert!(
        f("/realtime_factor") > 0.95 && f("/realtime_factor") < 1.05,
        "{report}"
    );
    fs::remove_dir_all(&dir).unwrap();
}
