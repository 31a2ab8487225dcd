//! The pipeline through the real serial code, in real time: the virtual pilot's RC and
//! buttons go onto a virtual microcontroller's pins (the link crate's `Mcu` on a
//! pseudo-terminal, reached through a symlink as udev names a board), its pass-through
//! moves the simulated vehicle, the pipeline's commands go out through `McuDrive` (the serial link). The
//! link goes — the port closing (the board unplugged) or the board hanging — and comes back
//! (plugged in again, a new pseudo-terminal behind the same name; the board waking):
//! teaching goes on through it and keeps every image; a repeat stops the vehicle, and the
//! link comes back holding it stopped until PLAY.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use groundtrack::clock::Clock;
use groundtrack::harness::sim_run::{SimRun, simulate};
use groundtrack::record::FrameRecord;
use groundtrack::relative_search::RelativeSearch;
use groundtrack::rig::mcu::McuDrive;
use groundtrack::rig::serial_sim::SerialSim;
use groundtrack::runtime::pipeline::{self, End, Finished, Job, Monitor, Setup};
use groundtrack_control::{Mode as RunMode, StopReason};
use groundtrack_link::{Mode, Outputs, RawInputs};
use groundtrack_registry::{PathParams, SearchConfig, TaughtPath};
use groundtrack_sim::{Phase, Route, Scenario, Segment, SimConfig, SimWorld};
use groundtrack_vehicle::serial::virtual_mcu::VirtualMcu;
use groundtrack_vehicle::serial::{BAUD, LinkState, SerialLink};
use groundtrack_vehicle::{Buttons, InputState, Link, Pose2};

/// The frames the pipeline took: when each was in, its link and mode.
#[derive(Default)]
struct Frames(Vec<(Instant, Link, RunMode)>);

impl Monitor for Frames {
    fn record(&mut self, r: &FrameRecord) {
        self.0.push((Instant::now(), r.inputs.link, r.mode));
    }
}

/// A board behind a fixed name that can be unplugged and plugged in again.
struct Socket {
    name: PathBuf,
    board: Mutex<Arc<VirtualMcu>>,
}

impl Socket {
    fn new(dir: &Path) -> Arc<Socket> {
        let name = dir.join("mcu");
        let board = Arc::new(VirtualMcu::on_pty(None).unwrap());
        std::os::unix::fs::symlink(board.path(), &name).unwrap();
        Arc::new(Socket {
            name,
            board: Mutex::new(board),
        })
    }

    fn board(&self) -> Arc<VirtualMcu> {
        self.board.lock().unwrap().clone()
    }

    fn port(&self) -> &str {
        self.name.to_str().unwrap()
    }

    /// A new board (a new pseudo-terminal) behind the name.
    fn plug_in(&self) {
        let board = Arc::new(VirtualMcu::on_pty(None).unwrap());
        std::fs::remove_file(&self.name).unwrap();
        std::os::unix::fs::symlink(board.path(), &self.name).unwrap();
        *self.board.lock().unwrap() = board;
    }
}

/// 1.2 m straight on wood (about 5 s at cruise speed).
fn scenario() -> Scenario {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    scenario.route = Route::from_segments(Pose2::default(), &[Segment::Straight(1.2)]);
    scenario
}

fn setup(job: Job, world: &SimWorld) -> Setup {
    let camera = &world.config().camera;
    Setup {
        job,
        clock: Clock::live(),
        flat_field: camera.flat_field(200.0),
        relative: RelativeSearch::Ours,
        search: SearchConfig::default(),
        search_threads: 1,
        frame_period: Duration::from_secs_f64(camera.frame_period_s()),
        frame_limit: 70 * 60,
        log: None,
        control: Default::default(),
        priority: common::closed_loop::as_on_the_vehicle(),
        live: Default::default(),
        results: Default::default(),
        watch: None,
    }
}

/// Runs `job` in `world` over the board in `socket`; the operator's hands are `hands`
/// (the pilot's inputs in, the pins out); `trouble` is done 1.5 s in, on its own thread.
fn run_over_serial(
    socket: &Arc<Socket>,
    world: SimWorld,
    job: Job,
    mut hands: impl FnMut(&InputState) -> RawInputs + Send + 'static,
    trouble: impl FnOnce(&Socket) + Send + 'static,
) -> (Finished<impl Sized, McuDrive, Frames>, SerialLink, Instant) {
    let link = SerialLink::open(socket.port(), BAUD).unwrap();
    let period = Duration::from_secs_f64(world.config().camera.frame_period_s());
    let setup = setup(job, &world);
    let pins = Arc::clone(socket);
    let source = SerialSim::new(
        world,
        link.inputs(),
        move |pilot: &InputState| pins.board().set_inputs(hands(pilot)),
        period,
    );
    let troubled = Arc::clone(socket);
    let troublemaker = thread::spawn(move || {
        thread::sleep(Duration::from_millis(1500));
        let at = Instant::now();
        trouble(&troubled);
        at
    });
    let done = pipeline::run(setup, source, McuDrive(link.drive()), Frames::default()).unwrap();
    let at = troublemaker.join().unwrap();
    (done, link, at)
}

/// Teaches [`scenario`] over the serial link with `trouble` 1.5 s in: the path taught.
/// A stall of this VM's host longer than the link's 200 ms timeout loses the link once
/// more (seen once in a loaded run of the test command); then the teaching is run again,
/// up to three times.
fn teach_through(name: &str, trouble: impl Fn(&Socket) + Send + Sync + 'static) -> TaughtPath {
    let trouble = Arc::new(trouble);
    for attempt in 1..=3 {
        let dir = common::temp_dir(&format!("{name}-{attempt}"));
        let socket = Socket::new(&dir);
        let world = SimWorld::new(scenario(), SimConfig::default());
        let c = &world.config().camera;
        let job = Job::Teach {
            params: PathParams::new(c.width, c.height, c.mm_per_px),
            save: None,
        };
        let once = Arc::clone(&trouble);
        let hands = |p: &InputState| RawInputs::from(*p);
        let (done, link, at) = run_over_serial(&socket, world, job, hands, move |s| once(s));
        let counters = link.counters();
        if counters.losses > 1 && attempt < 3 {
            println!("{name}: the link was lost {} times; again", counters.losses);
            let _ = std::fs::remove_dir_all(&dir);
            continue;
        }
        return checked_teaching(name, &done, &link, at, &dir);
    }
    unreachable!("the third attempt returns")
}

/// The teaching `done` over `link`, with the trouble at `at`, checked; its path.
fn checked_teaching(
    name: &str,
    done: &Finished<impl Sized, McuDrive, Frames>,
    link: &SerialLink,
    at: Instant,
    dir: &Path,
) -> TaughtPath {
    let frames = &done.monitor.0;
    let lost = frames.iter().filter(|f| f.1 == Link::Lost).count();
    let held = frames.iter().filter(|f| f.1 == Link::Held).count();
    let counters = link.counters();
    println!(
        "{name}: {} frames, {lost} with the link lost, {held} held; {} images; {counters:?}",
        frames.len(),
        done.path.len()
    );
    // The link went once and came back once, and teaching went on: recording throughout.
    assert_eq!((counters.losses, counters.reconnects), (1, 1));
    assert!(lost >= 1, "the pipeline never saw the link lost");
    let recording_after = frames
        .iter()
        .filter(|f| f.0 > at && f.2 == RunMode::Recording)
        .count();
    assert!(
        recording_after > 70,
        "{recording_after} frames recorded after the trouble"
    );
    assert!(done.path.goal().is_some(), "STOP did not end the teaching");
    let _ = std::fs::remove_dir_all(dir);
    done.path.clone()
}

/// Every image 5 cm from the last, none missing through the trouble (a missing one leaves
/// 10 cm), and the path as long as the route. An image comes within a frame's motion of
/// 5 cm (3.7 mm at cruise speed: the distance over is carried to the next), or two if a
/// stall of this VM's host made the camera drop the frame between (56 mm seen once in
/// three runs).
fn assert_whole(path: &TaughtPath) {
    let mm = path.params().mm_per_px;
    let poses = path.poses();
    for pair in poses.windows(2) {
        let gap = (pair[1].x_px - pair[0].x_px).hypot(pair[1].y_px - pair[0].y_px) * mm;
        assert!((gap - 50.0).abs() < 9.0, "images {gap:.1} mm apart");
    }
    let m = path.length_px() * mm / 1000.0;
    assert!(m > 1.0, "{m:.2} m taught");
}

#[test]
fn teaching_goes_on_through_a_port_that_closes_and_comes_back() {
    let path = teach_through("serial-unplugged", |socket| {
        socket.board().close();
        thread::sleep(Duration::from_millis(300));
        socket.plug_in();
    });
    assert_whole(&path);
}

#[test]
fn teaching_goes_on_through_a_board_that_hangs_and_wakes() {
    let path = teach_through("serial-hung", |socket| {
        let board = socket.board();
        board.freeze(true);
        thread::sleep(Duration::from_millis(500));
        board.freeze(false);
    });
    assert_whole(&path);
}

/// Repeating, the port closes: the vehicle stops at once and says why; when a board is
/// back behind the name the link holds it stopped.
#[test]
fn a_repeat_stops_when_the_port_closes_and_is_held_when_it_comes_back() {
    let config = SimConfig::default();
    // Taught in lock-step, as the pilot would over the link.
    let taught = simulate(SimRun::new(scenario(), config.clone()))
        .unwrap()
        .path;
    // Seen in a millisecond or two; the next frame (≤ 14.3 ms) stops the run (19.2 ms
    // measured to the record of that frame). A stall of this VM's host (15–170 ms, about
    // once a second) between the close and that frame makes it late: then the repeat is
    // run again, up to three times; a stop that never comes, or comes late three times,
    // fails.
    let dirs: Vec<_> = (1..=3)
        .map(|k| common::temp_dir(&format!("serial-repeat-{k}")))
        .collect();
    let sockets: Vec<_> = dirs.iter().map(|dir| Socket::new(dir)).collect();
    let mut attempts = 0;
    let (done, link, at, after, socket) = loop {
        let socket = &sockets[attempts];
        attempts += 1;
        let mut world = SimWorld::new(scenario(), config.clone());
        world.set_phase(Phase::Repeat);
        let job = Job::Repeat {
            path: taught.clone(),
            legs: std::num::NonZeroU32::MIN,
            from: End::Start,
            learn: None,
        };
        // The operator holds PLAY for the first 0.3 s; the pilot has gone home.
        let mut frames = 0;
        let play = move |_: &InputState| {
            frames += 1;
            RawInputs {
                buttons: Buttons {
                    play: frames <= 21,
                    ..Buttons::default()
                }
                .into(),
                rc: None,
            }
        };
        let (done, link, at) = run_over_serial(socket, world, job, play, |socket| {
            socket.board().close();
        });
        let ended = done.monitor.0.last().unwrap().0;
        let after = ended.saturating_duration_since(at);
        println!(
            "stopped {after:?} after the port closed: {:?}",
            done.stopped
        );
        assert_eq!(done.stopped, Some(StopReason::LinkLost));
        if after < Duration::from_millis(30) || attempts == 3 {
            break (done, link, at, after, socket);
        }
    };
    assert!(after < Duration::from_millis(30), "{after:?}");
    let repeating = done.monitor.0.iter().filter(|f| f.0 < at);
    assert!(
        repeating
            .filter(|f| matches!(f.2, RunMode::Repeating { .. }))
            .count()
            > 70
    );

    // Plugged in again: the link comes back holding the vehicle; what the PC sends goes out
    // as "stopped" until PLAY is pressed on the vehicle.
    socket.plug_in();
    let state = link.wait_for(Duration::from_millis(500), |s| s == &LinkState::Holds);
    assert_eq!(state, LinkState::Holds);
    let mut drive = done.drive.0;
    groundtrack_vehicle::Drive::send(&mut drive, &groundtrack_vehicle::DriveCommand::STOP).unwrap();
    let (board, _) = socket
        .board()
        .wait_for(Duration::from_millis(100), |b| b.commands >= 1);
    assert_eq!(board.status.mode, Mode::Stopped);
    assert_eq!(board.status.applied, Outputs::NEUTRAL);
    for dir in dirs {
        let _ = std::fs::remove_dir_all(dir);
    }
}
