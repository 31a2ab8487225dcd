//! A teaching run of the pipeline through the real serial code, in real time: the virtual
//! pilot's RC and buttons go onto a virtual microcontroller's pins (the link crate's `Mcu`
//! on a pseudo-terminal), its pass-through moves the simulated vehicle, the pipeline's
//! commands go out through `SerialDrive` — and the run stops, saying why, within the PC's
//! watchdog time when the link goes: the port closing, the board hanging.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use groundtrack::clock::Clock;
use groundtrack::pipeline::{self, Job, Monitor, Setup};
use groundtrack::record::FrameRecord;
use groundtrack::relative_search::RelativeSearch;
use groundtrack::serial_sim::SerialSim;
use groundtrack_link::{Mode, RawInputs};
use groundtrack_registry::{PathParams, SearchConfig};
use groundtrack_vehicle::InputState;
use groundtrack_vehicle::serial::virtual_mcu::{McuSnapshot, VirtualMcu};
use groundtrack_vehicle::serial::{BAUD, STATUS_TIMEOUT, SerialLink};
use groundtrack_vehicle::sim::{Scenario, SimConfig, SimWorld};

/// Counts the frames the pipeline took.
struct Frames(u64);

impl Monitor for Frames {
    fn record(&mut self, _: &FrameRecord) {
        self.0 += 1;
    }
}

/// Teaches `straight` over the serial link; 1.5 s in, `trouble` is done to the board.
/// The board just before it, the run's error and how long after it the run ended.
fn teach_until(trouble: fn(&VirtualMcu)) -> (McuSnapshot, String, Duration) {
    let mcu = Arc::new(VirtualMcu::on_pty(None).unwrap());
    let link = SerialLink::open(mcu.path(), BAUD).unwrap();
    let config = SimConfig::default();
    let camera = config.camera.clone();
    let period = Duration::from_secs_f64(camera.frame_period_s());
    let world = SimWorld::new(Scenario::build("straight", 1).unwrap(), config);
    let board = Arc::clone(&mcu);
    let source = SerialSim::new(
        world,
        link.inputs(),
        move |pilot: &InputState| board.set_inputs(RawInputs::from(*pilot)),
        period,
    );
    let setup = Setup {
        job: Job::Teach {
            params: PathParams::new(camera.width, camera.height, camera.mm_per_px),
            save: None,
        },
        clock: Clock::live(),
        flat_field: camera.flat_field(200.0),
        relative: RelativeSearch::Ours,
        search: SearchConfig::default(),
        search_threads: 1,
        frame_period: period,
        frame_limit: 70 * 60,
        log: None,
        control: Default::default(),
        priority: Default::default(),
        live: Default::default(),
        results: Default::default(),
        watch: None,
    };
    let board = Arc::clone(&mcu);
    let troublemaker = thread::spawn(move || {
        thread::sleep(Duration::from_millis(1500));
        let before = board.snapshot();
        trouble(&board);
        (before, Instant::now())
    });
    let result = pipeline::run(setup, source, link.drive(), Frames(0));
    let ended = Instant::now();
    let (before, at) = troublemaker.join().unwrap();
    let Err(error) = result else {
        panic!("the run went on without the microcontroller")
    };
    let error = format!("{error:#}");
    assert!(error.contains(mcu.path()), "{error}");
    (before, error, ended.saturating_duration_since(at))
}

/// Before the trouble the board passed the pilot's RC through and the vehicle drove.
fn drove(before: &McuSnapshot) {
    assert_eq!(before.status.mode, Mode::PassThrough, "{before:?}");
    assert!(before.status.applied.throttle > 0, "{before:?}");
    // A command a frame for 1.5 s.
    assert!(before.commands >= 95, "{before:?}");
    assert_eq!(before.status.bad_frames, 0);
}

#[test]
fn a_port_that_closes_stops_the_run_at_once() {
    let (before, error, after) = teach_until(VirtualMcu::close);
    println!("{error}: {after:?} after the port closed");
    drove(&before);
    assert!(error.contains("the port failed"), "{error}");
    // The loss is seen in a millisecond or two; the next frame (≤ 14.3 ms) ends the run.
    assert!(after < Duration::from_millis(20), "{after:?}");
}

#[test]
fn a_board_that_hangs_stops_the_run_within_the_watchdog_time() {
    let (before, error, after) = teach_until(|board| board.freeze(true));
    println!("{error}: {after:?} after the board hung");
    drove(&before);
    assert!(
        error.contains("no status from the microcontroller for 200 ms"),
        "{error}"
    );
    // The last status came up to 20 ms before the board hung, the watchdog takes 200 ms,
    // the next frame ends the run.
    assert!(
        after > STATUS_TIMEOUT - Duration::from_millis(25),
        "{after:?}"
    );
    assert!(
        after < STATUS_TIMEOUT + Duration::from_millis(25),
        "{after:?}"
    );
}
