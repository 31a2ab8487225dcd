//! `groundtrack mcu-sim`: a virtual microcontroller — the link crate's logic, as the
//! firmware runs it — on a new pseudo-terminal (it prints the path to connect to) or on a
//! given serial port, with the buttons and RC channels a script gives (`mcu_script`).
//! It prints a line a second — mode, commands received, outputs applied, buttons, RC,
//! counters — or with `--log` every command and every change of mode as it happens.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use groundtrack_link::{Buttons, Mode, Outputs};
use groundtrack_vehicle::serial::virtual_mcu::{McuEvent, McuSnapshot, VirtualMcu};

use crate::bounds::{BAUD, DURATION_S};
use crate::cli::McuSimArgs;
use crate::files::mcu_script::Script;
use crate::priority::make_current_thread_fifo;

/// The script is read this often.
const STEP: Duration = Duration::from_millis(5);

/// Runs `groundtrack mcu-sim`.
pub fn run(args: &McuSimArgs) -> Result<()> {
    let script = match &args.script {
        Some(path) => Script::load(path)?,
        None => Script::default(),
    };
    if let Some(s) = args.for_s {
        DURATION_S.check_named("--for", s)?;
    }
    BAUD.check_named("--baud", args.baud)?;
    if let Some(p) = args.fifo {
        // Before the board's thread starts: it inherits it.
        make_current_thread_fifo(p).with_context(|| format!("--fifo {p}"))?;
    }
    let (log_tx, log_rx) = mpsc::channel();
    let log = args.log.then_some(log_tx);
    let mcu = match &args.port {
        Some(port) => VirtualMcu::on_port(port, args.baud, log)?,
        None => VirtualMcu::on_pty(log).context("opening a pseudo-terminal")?,
    };
    outln!("mcu-sim: connect to {}", mcu.path());
    if args.script.is_none() {
        outln!("mcu-sim: no script: buttons up, transmitter off");
    }
    let start = Instant::now();
    // The script's time counts from the PC's first command (`run` sends one a frame):
    // however long the PC takes to start (a camera opening, a simulated floor being
    // drawn), the script's first press finds it taking frames.
    let mut connected: Option<Instant> = None;
    let mut next_line = 1.0;
    let mut commands_before = 0;
    loop {
        let t = start.elapsed().as_secs_f64();
        if args.for_s.is_some_and(|end| t >= end) {
            return Ok(());
        }
        let script_t = connected.map_or(0.0, |c| c.elapsed().as_secs_f64());
        mcu.set_inputs(script.inputs_at(script_t));
        for event in log_rx.try_iter() {
            outln!("{}", event_line(&event));
        }
        let board = mcu.snapshot();
        if connected.is_none() && board.commands > 0 {
            connected = Some(Instant::now());
        }
        if let Some(why) = board.port_error {
            bail!("serial port {}: {why}", mcu.path());
        }
        if !args.log && t >= next_line {
            outln!(
                "{}",
                status_line(t, &board, board.commands - commands_before)
            );
            commands_before = board.commands;
            next_line += 1.0;
        }
        std::thread::sleep(STEP);
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Stopped => "stopped",
        Mode::PassThrough => "pass-through",
        Mode::Autonomous => "autonomous",
    }
}

/// The buttons pressed, as `R S P` or `-` each.
fn buttons_shown(b: Buttons) -> String {
    [(b.rec, 'R'), (b.stop, 'S'), (b.play, 'P')]
        .iter()
        .map(|&(on, c)| if on { c } else { '-' })
        .collect()
}

fn outputs_shown(o: Outputs) -> String {
    format!("{:+4} {:+4} {:+4}", o.steer_front, o.steer_rear, o.throttle)
}

/// The line a second.
fn status_line(t: f64, board: &McuSnapshot, commands: u64) -> String {
    let s = &board.status;
    let rc = s.rc.map_or_else(|| "off".to_owned(), outputs_shown);
    format!(
        "{t:7.1} s  {:<12}  {commands:3} commands/s  applied {}  buttons {}  rc {rc}  \
         bad frames {}  watchdog trips {}",
        mode_name(s.mode),
        outputs_shown(s.applied),
        buttons_shown(s.buttons),
        s.bad_frames,
        s.watchdog_trips
    )
}

/// A `--log` line.
fn event_line(event: &McuEvent) -> String {
    match *event {
        McuEvent::Command {
            at_ms,
            seq,
            mode,
            applied,
        } => format!(
            "{:9.3} s  command seq {seq:3}  {:<12}  applied {}",
            f64::from(at_ms) / 1000.0,
            mode_name(mode),
            outputs_shown(applied)
        ),
        McuEvent::Mode { at_ms, mode } => {
            format!(
                "{:9.3} s  mode {}",
                f64::from(at_ms) / 1000.0,
                mode_name(mode)
            )
        }
    }
}
