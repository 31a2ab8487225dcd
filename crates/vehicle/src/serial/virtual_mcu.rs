//! A virtual microcontroller: the link crate's [`Mcu`] — the same logic the firmware runs —
//! on a serial port or on a pseudo-terminal, its inputs (buttons, RC) set by whoever drives
//! it: a script in `groundtrack mcu-sim`, a test. It ticks every millisecond or as bytes
//! arrive, applies what the PC asks for as the board would, and sends its status every
//! 20 ms.

use std::io::{ErrorKind, Read, Write};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use groundtrack_link::wire::MAX_FRAME;
use groundtrack_link::{Mcu, Mode, Outputs, RawInputs, Status};
use serialport::{SerialPort, TTYPort};

use super::wait_until;

/// A read waits at most this long: the MCU's tick.
const TICK: Duration = Duration::from_millis(1);

/// What happened on the virtual board, for a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McuEvent {
    /// A valid Command arrived (`seq`) and was applied: the mode and outputs after it.
    Command {
        /// Milliseconds since the board started.
        at_ms: u32,
        /// The command's `seq`.
        seq: u8,
        /// The mode the MCU is in after it.
        mode: Mode,
        /// The outputs it applies.
        applied: Outputs,
    },
    /// The mode changed without a command (the watchdog, the RC lost).
    Mode {
        /// Milliseconds since the board started.
        at_ms: u32,
        /// The mode now.
        mode: Mode,
    },
}

/// The board as it is now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct McuSnapshot {
    /// Its status (what it last sent, or would send now).
    pub status: Status,
    /// Valid commands received (the MCU logic's own count).
    pub commands: u64,
    /// When the last of them arrived.
    pub last_command: Option<Instant>,
    /// Frames sent: statuses and answers to hellos.
    pub frames_sent: u64,
    /// Frames dropped because nobody read the port (its buffer full), as a UART with
    /// nobody listening loses them.
    pub frames_dropped: u64,
    /// Why the port failed, if it did (the board then stops).
    pub port_error: Option<&'static str>,
}

struct Board {
    raw: RawInputs,
    snapshot: McuSnapshot,
    /// Bytes to put on the wire before the next frame (line noise, in tests).
    noise: Vec<u8>,
    /// Hung: it neither reads nor sends, as firmware stuck in a loop.
    frozen: bool,
    closing: bool,
}

struct Shared {
    board: Mutex<Board>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Board> {
        self.board.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The virtual board on its thread. Dropping it closes the port (and the pseudo-terminal).
pub struct VirtualMcu {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    path: String,
    /// The pseudo-terminal's PC end, kept open so that the PC can close and open it again.
    _pty_end: Option<TTYPort>,
}

impl VirtualMcu {
    /// A board on a new pseudo-terminal; the PC connects to [`VirtualMcu::path`].
    pub fn on_pty(log: Option<Sender<McuEvent>>) -> std::io::Result<VirtualMcu> {
        let (master, pc_end) = TTYPort::pair().map_err(std::io::Error::other)?;
        let path = pc_end
            .name()
            .ok_or_else(|| std::io::Error::other("the pseudo-terminal has no name"))?;
        VirtualMcu::start(Box::new(master), path, Some(pc_end), log)
    }

    /// A board on the serial port `path` (e.g. one end of a null-modem cable).
    pub fn on_port(
        path: &str,
        baud: u32,
        log: Option<Sender<McuEvent>>,
    ) -> std::io::Result<VirtualMcu> {
        let port = serialport::new(path, baud)
            .open()
            .map_err(|e| std::io::Error::other(format!("serial port {path}: {e}")))?;
        VirtualMcu::start(port, path.to_owned(), None, log)
    }

    fn start(
        mut port: Box<dyn SerialPort>,
        path: String,
        pty_end: Option<TTYPort>,
        log: Option<Sender<McuEvent>>,
    ) -> std::io::Result<VirtualMcu> {
        port.set_timeout(TICK).map_err(std::io::Error::other)?;
        let mcu = Mcu::default();
        let shared = Arc::new(Shared {
            board: Mutex::new(Board {
                raw: RawInputs::default(),
                snapshot: McuSnapshot {
                    status: mcu.status(),
                    commands: 0,
                    last_command: None,
                    frames_sent: 0,
                    frames_dropped: 0,
                    port_error: None,
                },
                noise: Vec::new(),
                frozen: false,
                closing: false,
            }),
            changed: Condvar::new(),
        });
        let board = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("mcu".into())
            .spawn(move || run(mcu, port, &board, log))?;
        Ok(VirtualMcu {
            shared,
            thread: Some(thread),
            path,
            _pty_end: pty_end,
        })
    }

    /// The port the PC connects to.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Sets the buttons' levels and the RC channels as the board reads them.
    pub fn set_inputs(&self, raw: RawInputs) {
        self.shared.lock().raw = raw;
    }

    /// Puts `bytes` on the wire to the PC before the next frame.
    pub fn inject(&self, bytes: &[u8]) {
        self.shared.lock().noise.extend_from_slice(bytes);
    }

    /// Hangs the board (`true`: it neither reads nor sends, the port stays open) or lets
    /// it go on.
    pub fn freeze(&self, frozen: bool) {
        self.shared.lock().frozen = frozen;
    }

    /// Closes the port, as a board that is unplugged: its thread ends, and on a
    /// pseudo-terminal the PC's end sees the hangup.
    pub fn close(&self) {
        self.shared.lock().closing = true;
    }

    /// The board now.
    pub fn snapshot(&self) -> McuSnapshot {
        self.shared.lock().snapshot
    }

    /// Waits up to `timeout` for the board to satisfy `done`; the board then, and when
    /// `done` first held (`None`: it did not).
    pub fn wait_for(
        &self,
        timeout: Duration,
        done: impl Fn(&McuSnapshot) -> bool,
    ) -> (McuSnapshot, Option<Instant>) {
        let deadline = Instant::now() + timeout;
        let mut board = self.shared.lock();
        loop {
            if done(&board.snapshot) {
                return (board.snapshot, Some(Instant::now()));
            }
            match wait_until(&self.shared.changed, board, deadline) {
                Ok(more) => board = more,
                Err(late) => return (late.snapshot, None),
            }
        }
    }
}

impl Drop for VirtualMcu {
    fn drop(&mut self) {
        self.shared.lock().closing = true;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The board's loop: read what arrived, tick, send what is due.
fn run(
    mut mcu: Mcu,
    mut port: Box<dyn SerialPort>,
    shared: &Shared,
    log: Option<Sender<McuEvent>>,
) {
    let started = Instant::now();
    let mut buf = [0u8; 256];
    let mut out = [0u8; MAX_FRAME];
    let mut before = mcu.status();
    let mut commands_before = mcu.commands();
    loop {
        let frozen = shared.lock().frozen;
        if frozen {
            std::thread::sleep(TICK);
            if shared.lock().closing {
                return;
            }
            continue;
        }
        let now_ms = started.elapsed().as_millis() as u32;
        let received = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => 0,
            Err(_) => {
                fail(shared, "reading the port failed");
                return;
            }
        };
        for &byte in &buf[..received] {
            mcu.receive(byte, now_ms);
        }
        let (raw, noise) = {
            let mut board = shared.lock();
            if board.closing {
                return;
            }
            (board.raw, std::mem::take(&mut board.noise))
        };
        mcu.tick(now_ms, raw);
        let status = mcu.status();
        let new_commands = u64::from(mcu.commands().wrapping_sub(commands_before));
        commands_before = mcu.commands();
        let (mut sent, mut dropped) = (0, 0);
        // A UART with nobody listening drops what it sends: a write that cannot go out
        // within a tick (the port's buffer full, no PC reading) is dropped, not an error.
        let mut write = |bytes: &[u8]| match port.write_all(bytes) {
            Ok(()) => Ok(true),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(false),
            Err(e) => Err(e),
        };
        let mut written = match noise.is_empty() {
            true => Ok(true),
            false => write(&noise),
        };
        while written.is_ok()
            && let Some(frame) = mcu.outgoing(&mut out)
        {
            written = write(frame);
            match written {
                Ok(true) => sent += 1,
                Ok(false) => dropped += 1,
                Err(_) => {}
            }
        }
        if written.is_err() {
            fail(shared, "writing the port failed");
            return;
        }
        if let Some(log) = &log {
            let event = if new_commands > 0 {
                Some(McuEvent::Command {
                    at_ms: now_ms,
                    seq: status.command_seq,
                    mode: status.mode,
                    applied: status.applied,
                })
            } else if status.mode != before.mode {
                Some(McuEvent::Mode {
                    at_ms: now_ms,
                    mode: status.mode,
                })
            } else {
                None
            };
            if let Some(event) = event {
                let _ = log.send(event);
            }
        }
        let mut board = shared.lock();
        let snapshot = &mut board.snapshot;
        snapshot.status = status;
        snapshot.frames_sent += sent;
        snapshot.frames_dropped += dropped;
        if new_commands > 0 {
            snapshot.commands += new_commands;
            snapshot.last_command = Some(Instant::now());
        }
        if new_commands > 0 || sent > 0 || dropped > 0 || status != before {
            shared.changed.notify_all();
        }
        before = status;
    }
}

fn fail(shared: &Shared, why: &'static str) {
    let mut board = shared.lock();
    board.snapshot.port_error = Some(why);
    shared.changed.notify_all();
}
