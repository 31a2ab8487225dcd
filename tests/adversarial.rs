//! Ordinary mistakes and damaged files, as a new user makes and meets them: an output
//! named over an existing file or over an input (under another name, a symlink, a hard
//! link), a partial file a crash left, a standard output that goes away, logs damaged in
//! every way a disk or a crash damages them, values out of range, paths that are well
//! formed but impossible, messages that would echo a flood or an escape sequence.
//!
//! Every case runs the binary once and asserts its exit status, its time and its peak
//! memory (its own, read from /proc while it runs), that what it says on standard error
//! holds no control character and no line beyond 320 characters, and that every file that
//! was there before is there after with the same bytes and that nothing new was left
//! beside them. The bounds
//! are ≈ 1.5× what was measured here, plus a second for this VM's stalls on the time.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use groundtrack::clock::{Clock, Pace};
use groundtrack::files::mcap_log::{self, FLAT_FIELD, JobMsg, RunInfo, TAUGHT_PATH};
use groundtrack::files::output_file::{Overwrite, partial_of};
use groundtrack::harness::sim_run::{SimRun, simulate_logged};
use groundtrack::relative_search::RelativeSearch;
use groundtrack_registry::{GroundImage, PATCH_PIXELS, PathParams, PathWriter};
use groundtrack_sim::{Route, Scenario, Segment, SimConfig};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::Pose2;

/// What a case does with the binary's standard output and error.
#[derive(Clone, Copy, PartialEq)]
enum Stdout {
    /// Both read to their end.
    Read,
    /// Standard output closed before the command writes (`| head -0`).
    Closed,
    /// Standard error closed (a terminal gone away; what is said there is lost).
    ErrClosed,
}

/// The disk as a case finds it.
#[derive(Clone, Copy, PartialEq)]
enum Disk {
    /// Room for everything.
    Free,
    /// Full: no byte can be written to any file, so every output fails after it is opened
    /// (the command run with `ulimit -f 0`, its SIGXFSZ ignored, as a full disk's ENOSPC
    /// fails a write: here it is EFBIG).
    Full,
}

/// One run of the binary, measured.
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    seconds: f64,
    peak_mb: f64,
}

/// The peak resident memory of process `pid` so far (its `VmHWM`), MB; 0 once it is gone.
fn peak_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Runs `groundtrack ARGS`, killed after `limit`; its peak resident memory read from the
/// kernel every millisecond while it runs (`VmHWM` of its own address space: `wait4`'s
/// figure would carry over the test process's, which `spawn` forked it from).
fn run(args: &[String], stdout: Stdout, disk: Disk, limit: Duration) -> Ran {
    let mut command = match disk {
        Disk::Free => common::binary(),
        Disk::Full => {
            let mut sh = Command::new("sh");
            sh.args([
                "-c",
                "ulimit -f 0; trap '' XFSZ; exec \"$0\" \"$@\"",
                env!("CARGO_BIN_EXE_groundtrack"),
            ]);
            sh
        }
    };
    let mut spawned = common::Spawned::start(
        command
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let started = Instant::now();
    let child = spawned.child();
    let (out, err) = (child.stdout.take(), child.stderr.take());
    let text = |bytes: Vec<u8>| String::from_utf8_lossy(&bytes).into_owned();
    let (out, err) = match stdout {
        Stdout::Read => (Some(common::drain(out)), Some(common::drain(err))),
        Stdout::Closed => {
            drop(out);
            (None, Some(common::drain(err)))
        }
        Stdout::ErrClosed => {
            drop(err);
            (Some(common::drain(out)), None)
        }
    };
    let mut peak = 0.0f64;
    let status = loop {
        let child = spawned.child();
        peak = peak.max(peak_mb(child.id()));
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        // Killed by `Spawned` as the test fails.
        assert!(
            started.elapsed() <= limit,
            "groundtrack {args:?}: still running after {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(1));
    };
    Ran {
        code: status.code(),
        stdout: out.map(|o| text(o.join().unwrap())).unwrap_or_default(),
        stderr: err.map(|e| text(e.join().unwrap())).unwrap_or_default(),
        seconds: started.elapsed().as_secs_f64(),
        peak_mb: peak,
    }
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut dirs = vec![dir.to_owned()];
    while let Some(d) = dirs.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let meta = std::fs::symlink_metadata(&path).unwrap();
            if meta.is_dir() {
                dirs.push(path);
            } else if meta.is_file() {
                files.insert(path.clone(), std::fs::read(&path).unwrap());
            } else {
                files.insert(path.clone(), Vec::new());
            }
        }
    }
    files
}

/// A case: its arguments, what it must do.
struct Case {
    name: &'static str,
    args: Vec<String>,
    stdout: Stdout,
    disk: Disk,
    /// The exit status it must end with.
    code: i32,
    /// What its standard error must say (each), in its last line.
    said: Vec<String>,
    /// The time and peak memory it may take.
    seconds: f64,
    mb: f64,
}

/// Runs `cases` one after the other, each against the files of `dir`: none may change,
/// none may be added. A case that is wrong only in its time runs again, up to three times
/// in all, and passes on a run within it: this virtual machine's host stalls it for
/// seconds in a slow hour (a one-trip demo took 130 s instead of 25 once, 4471 stalls), and
/// a command that is slow every time still fails.
fn check_all(dir: &Path, cases: Vec<Case>) {
    let mut failed = Vec::new();
    for case in cases {
        let mut tries = 0;
        let (ran, wrong) = loop {
            tries += 1;
            let (ran, wrong, only_late) = check(dir, &case);
            if !only_late || tries == 3 {
                break (ran, wrong);
            }
        };
        if !wrong.is_empty() {
            failed.push(format!(
                "{} ({tries} runs): {}\n  stdout: {}\n  stderr: {}",
                case.name,
                wrong.join("; "),
                ran.stdout.chars().take(300).collect::<String>(),
                ran.stderr
            ));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// Runs `case` once against the files of `dir`: what it did, what is wrong with it, and
/// whether that is only its time.
fn check(dir: &Path, case: &Case) -> (Ran, Vec<String>, bool) {
    let before = snapshot(dir);
    let ran = run(&case.args, case.stdout, case.disk, Duration::from_secs(120));
    let after = snapshot(dir);
    let last = ran.stderr.lines().last().unwrap_or_default().to_owned();
    println!(
        "{:<44} exit {:?} in {:.2} s, {:.0} MB: {}",
        case.name,
        ran.code,
        ran.seconds,
        ran.peak_mb,
        last.chars().take(160).collect::<String>()
    );
    let mut wrong = Vec::new();
    if ran.code != Some(case.code) {
        wrong.push(format!("exit {:?}, not {}", ran.code, case.code));
    }
    for s in &case.said {
        if !last.contains(s.as_str()) {
            wrong.push(format!("{s:?} not said"));
        }
    }
    if ran.stderr.contains("panicked") || ran.stderr.contains("RUST_BACKTRACE") {
        wrong.push("a panic".into());
    }
    if ran.stderr.chars().any(|c| c.is_control() && c != '\n') {
        wrong.push("a control character on the terminal".into());
    }
    if let Some(line) = ran.stderr.lines().find(|l| l.chars().count() > LINE_CHARS) {
        wrong.push(format!("a line of {} characters", line.chars().count()));
    }
    if ran.peak_mb > case.mb {
        wrong.push(format!("{:.0} MB, more than {}", ran.peak_mb, case.mb));
    }
    if before != after {
        let changed: Vec<_> = after
            .keys()
            .chain(before.keys())
            .filter(|k| before.get(*k) != after.get(*k))
            .collect();
        wrong.push(format!("files changed or added: {changed:?}"));
    }
    let only_late = wrong.is_empty() && ran.seconds > case.seconds;
    if ran.seconds > case.seconds {
        wrong.push(format!("{:.2} s, more than {}", ran.seconds, case.seconds));
    }
    (ran, wrong, only_late)
}

fn s(text: impl AsRef<str>) -> String {
    text.as_ref().to_owned()
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// `sim` teaching the straight scenario and repeating one leg of it (half a round trip),
/// with `rest`.
fn half_trip<T: AsRef<str>>(rest: &[T]) -> Vec<String> {
    let mut args: Vec<String> = ["sim", "--scenario", "straight", "--trips", "0.5"]
        .map(s)
        .into();
    args.extend(rest.iter().map(s));
    args
}

/// A refusal: exit 2, in one line saying each of `said`; quick and small.
fn refused(name: &'static str, args: Vec<String>, said: &[&str]) -> Case {
    Case {
        name,
        args,
        stdout: Stdout::Read,
        disk: Disk::Free,
        code: 2,
        said: said.iter().map(s).collect(),
        seconds: REFUSAL_S,
        mb: REFUSAL_MB,
    }
}

/// A command that ends well (exit 0), saying nothing asked for, within `seconds` and `mb`.
fn ended(name: &'static str, args: Vec<String>, stdout: Stdout, seconds: f64, mb: f64) -> Case {
    Case {
        name,
        args,
        stdout,
        disk: Disk::Free,
        code: 0,
        said: Vec::new(),
        seconds,
        mb,
    }
}

/// The longest line any message may be: 300 characters and the program's name.
const LINE_CHARS: usize = 320;

/// A refusal before any work: measured 0.00–0.04 s and 3–11 MB (a config read, a frame
/// decoded); the time's bound is for this VM's stalls (up to a second seen).
const REFUSAL_S: f64 = 1.0;
const REFUSAL_MB: f64 = 17.0;

/// A case that replays a log before it finds the damage at its end: measured 0.6–0.9 s,
/// 43–46 MB, 67 MB with `--check` (the log read twice at once, a chunk in each reader).
fn replayed(case: Case) -> Case {
    Case {
        seconds: 2.4,
        mb: 100.0,
        ..case
    }
}

/// A path of `n` images 5 cm apart along x, its goal at the last one.
fn write_path(file: &Path, n: u32, edit: impl Fn(u32, &mut ImagePose)) {
    let params = PathParams::new(512, 480, 0.390625);
    let mut w = PathWriter::create(file, &params).unwrap();
    w.set_sync(false);
    let mut pose = ImagePose::default();
    for i in 0..n {
        pose = ImagePose {
            x_px: -128.0 * f64::from(i),
            y_px: 0.0,
            theta_rad: 0.0,
        };
        edit(i, &mut pose);
        w.append(&GroundImage {
            pose,
            pixels: [(i % 200) as u8 + 20; PATCH_PIXELS],
        })
        .unwrap();
    }
    w.finish(&pose).unwrap();
}

/// A short logged teach and repeat (1 m straight at 224 × 216): a real log to damage.
fn write_log(file: &Path) {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(1.0)]);
    let mut config = SimConfig::default();
    let cam = &mut config.camera;
    (cam.width, cam.height, cam.mm_per_px) = (224, 216, 2.0 * cam.mm_per_px);
    let run = SimRun::new(scenario, config);
    let (_, stats) = simulate_logged(run, file, Overwrite::Replace, 1, None).unwrap();
    stats.unwrap();
}

/// The records of an MCAP file at the top level: (opcode, offset, framed length).
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((bytes[at], at, 9 + len));
        at += 9 + len;
    }
    out
}

/// A log with no frames: its description, its flat field, the path `path` attached if
/// given, and `jobs` teachings of a session that logged no frame (REC let go at once).
fn frameless_log(file: &Path, path: Option<Vec<u8>>, jobs: u32) {
    let info = RunInfo {
        width: 512,
        height: 480,
        mm_per_px: 0.390625,
        frame_period_s: 1.0 / 70.0,
        legs: 1,
        search_threads: 1,
        relative: RelativeSearch::Ours,
        quadrant_rule: groundtrack_registry::QuadrantRule::ThreeNearby,
        heading: groundtrack_registry::HeadingFrom::Filtered,
        experiences: groundtrack_registry::ExperienceMode::Learn,
        cap_dn: groundtrack_registry::CAP_DN,
        taught_here: path.is_none(),
        source: "test".into(),
        pace: Pace::LockStep,
        control: Default::default(),
    };
    let mut attachments = vec![(FLAT_FIELD.to_string(), vec![200u8; 512 * 480])];
    attachments.extend(path.map(|p| (TAUGHT_PATH.to_string(), p)));
    let clock = Clock::lock_step();
    let (sink, logger) =
        mcap_log::start(file, Overwrite::Replace, &info, attachments, 1, &clock).unwrap();
    for run in 0..jobs {
        sink.job(JobMsg {
            run,
            kind: "teach".into(),
            legs: 0,
            from: "start".into(),
            path: format!("path-{run}"),
            taught_in_run: None,
        })
        .unwrap();
    }
    drop(sink);
    logger.finish().unwrap();
}

#[test]
fn outputs_never_destroy_what_is_there() {
    let dir = common::temp_dir("adversarial-outputs");
    let existing = dir.join("existing.json");
    std::fs::write(
        &existing,
        b"{\"a report\": \"that took a drive to make\"}\n",
    )
    .unwrap();
    let path = dir.join("taught.gtpath");
    write_path(&path, 10, |_, _| {});
    let hard = dir.join("hard.gtpath");
    std::fs::hard_link(&path, &hard).unwrap();
    let link = dir.join("link.gtpath");
    std::os::unix::fs::symlink(&path, &link).unwrap();
    let texture = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures/rock_ufoai.png");
    let floor = dir.join("floor.png");
    std::fs::copy(&texture, &floor).unwrap();
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    for k in 0..3 {
        std::fs::copy(&floor, frames.join(format!("frame_{k}.png"))).unwrap();
    }
    let dump = dir.join("dump");
    std::fs::create_dir(&dump).unwrap();
    std::fs::write(dump.join("truth.csv"), b"frame,t_s\n0,0\n").unwrap();
    let config = dir.join("vehicle.toml");
    std::fs::write(
        &config,
        "[camera]\nsource = \"sim\"\n[serial]\nport = \"mcu-sim\"\n[paths]\ndir = \"paths\"\n",
    )
    .unwrap();
    std::fs::create_dir(dir.join("paths")).unwrap();
    let frames_config = dir.join("frames.toml");
    std::fs::write(
        &frames_config,
        "[camera]\nsource = \"frames\"\nframes = \"frames\"\n[serial]\nport = \"mcu-sim\"\n",
    )
    .unwrap();
    let eval_out = dir.join("eval");
    std::fs::create_dir(&eval_out).unwrap();
    std::fs::write(eval_out.join("report.md"), b"# last week's report\n").unwrap();
    let crashed = dir.join("crashed.gtpath");
    std::fs::write(partial_of(&crashed), b"GTPATH and sixty images of a drive").unwrap();
    let log = dir.join("run.mcap");
    frameless_log(&log, None, 0);

    let sim = half_trip::<String>;
    let exists = "exists; --overwrite replaces it";
    let same = "the same file as the input";
    let (e, pth) = (p(&existing), p(&path));
    let cases = vec![
        refused(
            "sim --report over a file",
            sim(&[s("--report"), e.clone()]),
            &[&e, exists],
        ),
        refused(
            "sim --save-path over a path",
            sim(&[s("--save-path"), pth.clone()]),
            &[exists],
        ),
        refused(
            "sim --log over a file",
            sim(&[s("--log"), e.clone()]),
            &["--log", exists],
        ),
        refused(
            "sim --mcu-script over a file",
            sim(&[s("--drive-only"), s("--mcu-script"), e.clone()]),
            &["--mcu-script", exists],
        ),
        refused(
            "sim --dump-frames over a truth.csv",
            sim(&[s("--drive-only"), s("--dump-frames"), p(&dump)]),
            &["truth.csv", exists],
        ),
        refused(
            "sim --report over its --texture",
            sim(&[
                s("--texture"),
                p(&floor),
                s("--report"),
                p(&floor),
                s("--overwrite"),
            ]),
            &[same],
        ),
        refused(
            "sim --report over --path by a hard link",
            sim(&[
                s("--path"),
                pth.clone(),
                s("--report"),
                p(&hard),
                s("--overwrite"),
            ]),
            &[same, &pth],
        ),
        refused(
            "sim --log over --path by a symlink",
            sim(&[
                s("--path"),
                pth.clone(),
                s("--log"),
                p(&link),
                s("--overwrite"),
            ]),
            &[same],
        ),
        refused(
            "sim --report and --log the same file",
            sim(&[
                s("--report"),
                p(&dir.join("x")),
                s("--log"),
                p(&dir.join("./x")),
            ]),
            &["also given as the --report"],
        ),
        refused(
            "sim --save-path where a crash left its partial",
            sim(&[s("--save-path"), p(&crashed), s("--overwrite")]),
            &["left by a write that did not finish"],
        ),
        refused(
            "sim --report over a device",
            sim(&[s("--report"), s("/dev/null"), s("--overwrite")]),
            &["/dev/null", "not a regular file"],
        ),
        refused(
            "sim --report under a file",
            sim(&[s("--report"), p(&existing.join("r.json"))]),
            &["existing.json/r.json", "cannot create"],
        ),
        refused(
            "track --out over a file",
            vec![s("track"), s("--frames"), p(&frames), s("--out"), e.clone()],
            &["--out", exists],
        ),
        refused(
            "track --out over one of its frames",
            vec![
                s("track"),
                s("--frames"),
                p(&frames),
                s("--out"),
                p(&frames.join("frame_1.png")),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "track --out over its --flat-field",
            vec![
                s("track"),
                s("--frames"),
                p(&frames),
                s("--flat-field"),
                p(&floor),
                s("--out"),
                p(&floor),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "replay --report over the log itself",
            vec![
                s("replay"),
                p(&log),
                s("--report"),
                p(&log),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "replay --report over a file",
            vec![s("replay"), p(&log), s("--report"), e.clone()],
            &[exists],
        ),
        refused(
            "assess --json over a file",
            vec![
                s("assess"),
                p(&floor),
                s("--mm-per-px"),
                s("0.4"),
                s("--json"),
                e.clone(),
            ],
            &["--json", exists],
        ),
        refused(
            "assess --view over the photograph",
            vec![
                s("assess"),
                p(&floor),
                s("--mm-per-px"),
                s("0.4"),
                s("--view"),
                p(&floor),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "calibrate flat-field --out over a file",
            vec![
                s("calibrate"),
                s("flat-field"),
                s("--config"),
                p(&config),
                s("--out"),
                e.clone(),
            ],
            &["flat field", exists],
        ),
        refused(
            "calibrate flat-field --out --overwrite, no camera to average",
            vec![
                s("calibrate"),
                s("flat-field"),
                s("--config"),
                p(&frames_config),
                s("--out"),
                e.clone(),
                s("--overwrite"),
            ],
            &["needs a camera"],
        ),
        refused(
            "calibrate flat-field --out over its config",
            vec![
                s("calibrate"),
                s("flat-field"),
                s("--config"),
                p(&config),
                s("--out"),
                p(&config),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "run --report over its config",
            vec![
                s("run"),
                s("--config"),
                p(&config),
                s("--report"),
                p(&config),
                s("--overwrite"),
            ],
            &[same],
        ),
        refused(
            "run --log over a file",
            vec![s("run"), s("--config"), p(&config), s("--log"), e.clone()],
            &["--log", exists],
        ),
        refused(
            "eval --out over last week's report",
            vec![s("eval"), s("--quick"), s("--out"), p(&eval_out)],
            &["report.md", exists],
        ),
        // A job that fails after its output is open: the old file stays whole, and no
        // partial file is left.
        refused(
            "track --out --overwrite, a frame damaged mid-way",
            {
                std::fs::write(frames.join("frame_2.png"), b"\x89PNG but no more").unwrap();
                vec![
                    s("track"),
                    s("--frames"),
                    p(&frames),
                    s("--out"),
                    e.clone(),
                    s("--overwrite"),
                ]
            },
            &["frame_2.png"],
        ),
    ];
    check_all(&dir, cases);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A case on a full disk: it fails at its first write, after the output is opened, in one
/// line naming the output; within `seconds` (the work before the write) and `mb`.
fn on_a_full_disk(
    name: &'static str,
    args: Vec<String>,
    said: &str,
    seconds: f64,
    mb: f64,
) -> Case {
    Case {
        disk: Disk::Full,
        seconds,
        mb,
        ..refused(name, args, &[said, "File too large"])
    }
}

/// Every command that writes, told to replace an existing file, fails after its output is
/// open (the disk full): the file that was there keeps its bytes, and nothing is left
/// beside it. Measured 1.5–1.9 s and 117–127 MB for `sim`, `calibrate` and `run` (the
/// world built before the first write), 0.7 s 41 MB `replay`, 5.1 s 49 MB `assess` (8.6 s beside this
/// file's other tests, on two cores). `eval` writes through the same `Staged` outputs as `assess` (its report and
/// figures all, or none): its own run takes minutes, so it is shown by the unit test of
/// `output_file::Staged` instead.
#[test]
fn a_job_that_fails_after_opening_its_output_changes_nothing() {
    let dir = common::temp_dir("adversarial-full");
    let existing = |name: &str| {
        let file = dir.join(name);
        std::fs::write(&file, format!("the {name} a drive made\n")).unwrap();
        p(&file)
    };
    let (report, path, log, script) = (
        existing("report.json"),
        existing("taught.gtpath"),
        existing("run.mcap"),
        existing("script.txt"),
    );
    let (view, json, flat) = (existing("view.png"), existing("a.json"), existing("ff.png"));
    let dump = dir.join("dump");
    std::fs::create_dir(&dump).unwrap();
    std::fs::write(dump.join("truth.csv"), b"frame,t_s\n0,0\n").unwrap();
    let texture = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures/rock_ufoai.png");
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    for k in 0..3 {
        std::fs::copy(&texture, frames.join(format!("frame_{k}.png"))).unwrap();
    }
    let logged = dir.join("logged.mcap");
    write_log(&logged);
    let config = dir.join("vehicle.toml");
    std::fs::write(
        &config,
        "[camera]\nsource = \"sim\"\n[serial]\nport = \"mcu-sim\"\n[paths]\ndir = \"paths\"\n",
    )
    .unwrap();
    let sim = |rest: &[&str]| {
        let mut a = half_trip(rest);
        a.push(s("--overwrite"));
        a
    };
    let cases = vec![
        on_a_full_disk(
            "sim --save-path, teaching",
            sim(&["--save-path", &path]),
            "path",
            3.0,
            180.0,
        ),
        on_a_full_disk(
            "sim --log, starting",
            sim(&["--log", &log]),
            "log",
            3.0,
            180.0,
        ),
        on_a_full_disk(
            "sim --mcu-script, after the drive",
            sim(&["--drive-only", "--mcu-script", &script]),
            "--mcu-script",
            3.0,
            180.0,
        ),
        on_a_full_disk(
            "sim --dump-frames, its flat field",
            sim(&["--drive-only", "--dump-frames", &p(&dump)]),
            "flat field",
            3.0,
            180.0,
        ),
        on_a_full_disk(
            "track --out, its first row",
            vec![
                s("track"),
                s("--frames"),
                p(&frames),
                s("--out"),
                report.clone(),
                s("--overwrite"),
            ],
            "--out",
            REFUSAL_S,
            REFUSAL_MB,
        ),
        on_a_full_disk(
            "replay --report, after the replay",
            vec![
                s("replay"),
                p(&logged),
                s("--report"),
                report.clone(),
                s("--overwrite"),
            ],
            "--report",
            2.4,
            64.0,
        ),
        on_a_full_disk(
            "assess --view --json, the view",
            vec![
                s("assess"),
                p(&texture),
                s("--mm-per-px"),
                s("0.4"),
                s("--view"),
                view,
                s("--json"),
                json,
                s("--overwrite"),
            ],
            "--view",
            13.0,
            75.0,
        ),
        on_a_full_disk(
            "calibrate flat-field --out",
            vec![
                s("calibrate"),
                s("flat-field"),
                s("--config"),
                p(&config),
                s("--out"),
                flat,
                s("--overwrite"),
            ],
            "flat field",
            3.0,
            180.0,
        ),
        on_a_full_disk(
            "run --log, starting",
            vec![
                s("run"),
                s("--config"),
                p(&config),
                s("--log"),
                log.clone(),
                s("--overwrite"),
            ],
            "log",
            3.0,
            190.0,
        ),
    ];
    check_all(&dir, cases);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_standard_output_that_goes_away_ends_quietly() {
    let dir = common::temp_dir("adversarial-stdout");
    let path = dir.join("taught.gtpath");
    write_path(&path, 10, |_, _| {});
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    let texture = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures/rock_ufoai.png");
    for k in 0..3 {
        std::fs::copy(&texture, frames.join(format!("frame_{k}.png"))).unwrap();
    }
    let quiet = |name, args, seconds, mb| ended(name, args, Stdout::Closed, seconds, mb);
    let cases = vec![
        quiet(
            "path info | closed",
            vec![s("path"), s("info"), p(&path)],
            REFUSAL_S,
            20.0,
        ),
        quiet(
            "path list | closed",
            vec![s("path"), s("list"), p(&dir)],
            REFUSAL_S,
            20.0,
        ),
        quiet(
            "run --print-config | closed",
            vec![s("run"), s("--print-config")],
            REFUSAL_S,
            20.0,
        ),
        // Measured 0.3 s, 60 MB: it stops at the header's failed write.
        quiet(
            "track (CSV on stdout) | closed",
            vec![s("track"), s("--frames"), p(&frames)],
            1.5,
            REFUSAL_MB,
        ),
        // Measured 3.8–4.4 s, 118 MB: the drive goes to its end, its line dropped. It
        // renders on both cores: with the machine loaded (the other tests, another
        // process) it took 10 s, so its time bound is a hang's, not a speed's.
        quiet(
            "sim --drive-only | closed",
            vec![s("sim"), s("--scenario"), s("straight"), s("--drive-only")],
            20.0,
            180.0,
        ),
        // Standard error closed: a refusal still exits 2, a command that says much there
        // (-vv) still ends, neither panics.
        Case {
            stdout: Stdout::ErrClosed,
            code: 2,
            ..quiet(
                "path info of nothing, 2> closed",
                vec![s("path"), s("info"), p(&dir.join("nothing.gtpath"))],
                REFUSAL_S,
                REFUSAL_MB,
            )
        },
        Case {
            stdout: Stdout::ErrClosed,
            ..quiet(
                "-vv path info, 2> closed",
                vec![s("-vv"), s("path"), s("info"), p(&path)],
                REFUSAL_S,
                REFUSAL_MB,
            )
        },
        quiet(
            "mcu-sim --for 0.5 | closed",
            vec![s("mcu-sim"), s("--for"), s("0.5")],
            1.8,
            20.0,
        ),
    ];
    check_all(&dir, cases);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_damaged_log_passes() {
    let dir = common::temp_dir("adversarial-logs");
    let whole = dir.join("whole.mcap");
    write_log(&whole);
    let bytes = std::fs::read(&whole).unwrap();
    let recs = records(&bytes);
    let chunks: Vec<_> = recs.iter().filter(|r| r.0 == 0x06).collect();
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    let (first, last) = (chunks[0], chunks[chunks.len() - 1]);
    let attachment = recs.iter().find(|r| r.0 == 0x09).unwrap();
    let damaged = |name: &str, edit: &dyn Fn(&mut Vec<u8>)| {
        let mut b = bytes.clone();
        edit(&mut b);
        let file = dir.join(name);
        std::fs::write(&file, b).unwrap();
        p(&file)
    };
    let in_first = damaged("cut-in-first-chunk.mcap", &|b| {
        b.truncate(first.1 + first.2 / 2)
    });
    let flipped = damaged("flipped.mcap", &|b| b[first.1 + first.2 / 2] ^= 0x40);
    let claims = damaged("claims-too-much.mcap", &|b| {
        b[first.1 + 1..first.1 + 9].copy_from_slice(&(1u64 << 40).to_le_bytes())
    });
    let no_footer = damaged("no-footer.mcap", &|b| b.truncate(last.1 + last.2));
    let attached = damaged("attachment-flipped.mcap", &|b| {
        b[attachment.1 + attachment.2 - 40] ^= 1
    });
    let empty = dir.join("empty.mcap");
    frameless_log(&empty, None, 0);
    // A log whose attached path is cut short (its goal missing, its last image cut).
    let taught = dir.join("taught.gtpath");
    write_path(&taught, 10, |_, _| {});
    let mut cut_path = std::fs::read(&taught).unwrap();
    cut_path.truncate(cut_path.len() - 100);
    std::fs::remove_file(&taught).unwrap();
    let bad_path = dir.join("bad-path.mcap");
    frameless_log(&bad_path, Some(cut_path), 0);
    let jobs = dir.join("jobs.mcap");
    frameless_log(&jobs, None, 10_000);
    let report = dir.join("report.json");
    std::fs::write(&report, b"{\"the report of\": \"yesterday\"}\n").unwrap();

    let replay = |file: &str, more: &[&str]| {
        let mut a = vec![s("replay"), s(file)];
        a.extend(more.iter().map(s));
        a
    };
    let cases = vec![
        refused(
            "replay --check, cut in its first chunk",
            replay(&in_first, &["--check"]),
            &[&in_first, "damaged", &format!("at byte {}", first.1)],
        ),
        // Measured 24 MB: the chunk read and decompressed before its CRC fails.
        Case {
            mb: 36.0,
            ..refused(
                "replay --check, a flipped byte",
                replay(&flipped, &["--check"]),
                &["damaged", &format!("at byte {}", first.1), "CRC"],
            )
        },
        refused(
            "replay --check, a record past the file",
            replay(&claims, &["--check"]),
            &["past the end of the file"],
        ),
        replayed(refused(
            "replay, a log without its footer",
            replay(&no_footer, &[]),
            &["cut short at byte", "without its footer", "--partial"],
        )),
        replayed(refused(
            "replay --check --partial, no footer",
            replay(&no_footer, &["--check", "--partial"]),
            &["check failed", "are as logged, but the log is damaged"],
        ))
        .exit(1),
        replayed(refused(
            "replay --partial, no footer",
            replay(&no_footer, &["--partial"]),
            &["damaged: cut short", "frames before it (--partial)"],
        ))
        .exit(0),
        refused(
            "replay, a flipped byte in an attachment",
            replay(&attached, &[]),
            &["an attachment whose CRC does not match"],
        ),
        refused(
            "replay --check, no frames",
            replay(&p(&empty), &["--check"]),
            &["check failed", "no frames to check"],
        )
        .exit(1),
        // Ten thousand jobs without frames: none is run (each would start a pipeline).
        // Measured 0.1 s.
        Case {
            seconds: 1.5,
            ..refused(
                "replay, 10 000 jobs without frames",
                replay(&p(&jobs), &[]),
                &[],
            )
        }
        .exit(0),
        // A failure after the replay: the report asked for is not written, the old one
        // stays whole.
        replayed(refused(
            "replay --report --overwrite of a damaged log",
            replay(&no_footer, &["--report", &p(&report), "--overwrite"]),
            &["cut short at byte"],
        )),
        refused(
            "replay, its attached path cut short",
            replay(&p(&bad_path), &[]),
            &["path.gtpath attachment", "not repeating a damaged path"],
        ),
    ];
    check_all(&dir, cases);
    let _ = std::fs::remove_dir_all(&dir);
}

impl Case {
    /// The case, ending with exit status `code`.
    fn exit(self, code: i32) -> Case {
        Case { code, ..self }
    }
}

#[test]
fn values_paths_and_messages_are_checked_and_bounded() {
    let dir = common::temp_dir("adversarial-values");
    let texture = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures/rock_ufoai.png");
    let tex = p(&texture);
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    std::fs::copy(&texture, frames.join("frame_0.png")).unwrap();
    let black = dir.join("black.png");
    image::GrayImage::new(512, 480).save(&black).unwrap();
    let after_goal = dir.join("after-goal.gtpath");
    write_path(&after_goal, 10, |_, _| {});
    {
        // One more image after the goal, framed as the writer frames it.
        let mut record = vec![1u8];
        let payload = [vec![0u8; 24], vec![100u8; PATCH_PIXELS]].concat();
        record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        record.extend_from_slice(&payload);
        let crc = crc32fast::hash(&record);
        record.extend_from_slice(&crc.to_le_bytes());
        use std::io::Write;
        let mut f = std::fs::File::options()
            .append(true)
            .open(&after_goal)
            .unwrap();
        f.write_all(&record).unwrap();
    }
    let jump = dir.join("jump.gtpath");
    write_path(&jump, 10, |i, pose| {
        if i >= 5 {
            pose.x_px -= 2.56e6; // a kilometre on
        }
    });
    let turn = dir.join("turn.gtpath");
    write_path(&turn, 10, |i, pose| {
        pose.theta_rad = if i == 4 { 1.2 } else { 0.0 }
    });
    let bom_config = dir.join("bom.toml");
    std::fs::write(&bom_config, "\u{feff}[paths]\ndir = \"paths\"\n").unwrap();
    std::fs::create_dir(dir.join("paths")).unwrap();
    let bom_script = dir.join("bom.txt");
    std::fs::write(&bom_script, "\u{feff}0.1 rc 0 0 0\n").unwrap();
    let escape = dir.join("a\u{1b}[31mred");
    let sim = |rest: &[&str]| {
        let mut a = vec![s("sim"), s("--scenario"), s("straight")];
        a.extend(rest.iter().map(s));
        a
    };
    let ok = |name, args, seconds, mb| ended(name, args, Stdout::Read, seconds, mb);
    let long_scenario = "x".repeat(100_000);
    // A PNG's signature and header claiming 8192 × 8192 (the largest side taken): two of
    // them are more than the memory budget, refused from their headers before a pixel.
    let huge = dir.join("huge.png");
    {
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&8192u32.to_be_bytes());
        ihdr.extend_from_slice(&8192u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        png.extend_from_slice(&13u32.to_be_bytes());
        png.extend_from_slice(&ihdr);
        png.extend_from_slice(&crc32fast::hash(&ihdr).to_be_bytes());
        std::fs::write(&huge, png).unwrap();
    }
    let huge = p(&huge);
    let cases = vec![
        refused(
            "sim --texture-mm-per-px 0",
            sim(&["--texture", &tex, "--texture-mm-per-px", "0"]),
            &["--texture-mm-per-px: expected 0.01 to 10 mm, found 0"],
        ),
        refused(
            "sim --texture-mm-per-px NaN",
            sim(&["--texture", &tex, "--texture-mm-per-px", "NaN"]),
            &["found NaN"],
        ),
        refused(
            "sim, two textures beyond the memory budget",
            sim(&["--drive-only", "--texture", &huge, "--texture", &huge]),
            &[
                "would take 320 MiB",
                "640 MiB with the inputs before it",
                "512 MiB",
            ],
        ),
        refused(
            "track --mm-per-px 1e9",
            vec![
                s("track"),
                s("--frames"),
                p(&frames),
                s("--mm-per-px"),
                s("1e9"),
            ],
            &["--mm-per-px: expected 0.01 to 10 mm"],
        ),
        refused(
            "assess --mm-per-px inf",
            vec![s("assess"), tex.clone(), s("--mm-per-px"), s("inf")],
            &["--mm-per-px: expected 0.01 to 10 mm, found inf"],
        ),
        refused(
            "track --flat-field all black",
            vec![
                s("track"),
                s("--frames"),
                p(&frames),
                s("--flat-field"),
                p(&black),
            ],
            &[
                "black.png",
                "its mean level: expected 32 to 240 DN, found 0",
            ],
        ),
        refused(
            "path info, a record after the goal",
            vec![s("path"), s("info"), p(&after_goal)],
            &["after-goal.gtpath", "a record after the goal"],
        ),
        refused(
            "path info, a kilometre between images",
            vec![s("path"), s("info"), p(&jump)],
            &[
                "jump.gtpath: bad record at byte",
                "more than 4 registration intervals",
            ],
        ),
        refused(
            "sim --path, a kilometre between images",
            sim(&["--path", &p(&jump)]),
            &["jump.gtpath", "not repeating a damaged path"],
        ),
        refused(
            "path info, a turn of 69°",
            vec![s("path"), s("info"), p(&turn)],
            &["turned 68.8°"],
        ),
        refused(
            "sim --scenario of 100 kB",
            vec![s("sim"), s("--scenario"), long_scenario],
            &["characters left out"],
        ),
        refused(
            "sim --trips of 100 kB (a value the parser refuses)",
            vec![s("sim"), s("--trips"), "7".repeat(100_000) + "x"],
            &["--help"],
        ),
        refused(
            "sim --trips with a carriage return and a bell",
            vec![s("sim"), s("--trips"), s("\r\u{7}\u{8}")],
            &["--help"],
        ),
        refused(
            "mcu-sim --baud 0 (checked as serial.baud is)",
            vec![s("mcu-sim"), s("--baud"), s("0"), s("--for"), s("0.1")],
            &["--baud: expected 1200 to 4000000 baud, found 0"],
        ),
        refused(
            "path list of a file, not a directory",
            vec![s("path"), s("list"), p(&after_goal)],
            &["after-goal.gtpath: not a directory"],
        ),
        refused(
            "sim --drive-only --report (a report it would not write)",
            sim(&["--drive-only", "--report", &p(&dir.join("r.json"))]),
            &["--help"],
        ),
        refused(
            "a subcommand of 100 kB",
            vec!["y".repeat(100_000)],
            &["--help"],
        ),
        refused(
            "sim --path with an escape sequence in its name",
            sim(&["--path", &p(&escape)]),
            &["\\u{1b}[31mred"],
        ),
        refused(
            "sim --report where nothing can be made",
            sim(&["--trips", "0.5", "--report", "/proc/self/r.json"]),
            &["/proc/self/r.json"],
        ),
        ok(
            "path list --config with a byte-order mark",
            vec![s("path"), s("list"), s("--config"), p(&bom_config)],
            REFUSAL_S,
            20.0,
        ),
        ok(
            "mcu-sim --script with a byte-order mark",
            vec![
                s("mcu-sim"),
                s("--script"),
                p(&bom_script),
                s("--for"),
                s("0.3"),
            ],
            1.5,
            20.0,
        ),
    ];
    check_all(&dir, cases);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `run` with its standard output closed (the terminal of an SSH session gone): the
/// session goes on, teaches and repeats by the script of its virtual microcontroller,
/// and writes its report; only its lines are lost.
#[test]
fn run_drives_on_when_its_terminal_goes_away() {
    let dir = common::temp_dir("adversarial-run");
    // A metre ahead by RC between REC and STOP, then PLAY (as tests/run_log.rs).
    let script = "0.5 rc 0 0 0\n1.0 hold rec 0.3\n1.5 rc 0 0 26\n5.3 rc 0 0 0\n\
                  6.5 hold stop 0.3\n8.0 press play\n";
    std::fs::write(dir.join("script.txt"), script).unwrap();
    let config = dir.join("bench.toml");
    std::fs::write(
        &config,
        "[camera]\nsource = \"sim\"\nwidth = 224\nheight = 216\nmm_per_px = 0.78125\n\
         [sim]\nscenario = \"straight\"\n[serial]\nport = \"mcu-sim\"\nscript = \"script.txt\"\n\
         [paths]\ndir = \"paths\"\n[repeat]\ntrips = 0.5\n",
    )
    .unwrap();
    let report = dir.join("report.json");
    let args = [
        s("run"),
        s("--jobs"),
        s("2"),
        s("--config"),
        p(&config),
        s("--report"),
        p(&report),
    ];
    let ran = run(&args, Stdout::Closed, Disk::Free, Duration::from_secs(120));
    println!(
        "run, stdout closed: exit {:?} in {:.1} s, {:.0} MB: {}",
        ran.code, ran.seconds, ran.peak_mb, ran.stderr
    );
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    assert!(!ran.stderr.contains("panicked"), "{}", ran.stderr);
    // Measured 15.2 s (the script's pace: real time) and 137 MB.
    assert!(ran.seconds < 23.0, "{:.1} s", ran.seconds);
    assert!(ran.peak_mb < 206.0, "{:.0} MB", ran.peak_mb);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["repeat"]["completed_legs"], 1, "{r}");
    assert!(dir.join("paths/path-001.gtpath").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}
