//! The PC's end of the serial link to the microcontroller (`docs/serial-protocol.md`): a
//! [`Drive`] that sends one Command a camera frame and an [`Inputs`] that reads the buttons
//! and RC channels from the MCU's Status, its heartbeat.
//!
//! [`SerialLink::open`] opens the port, says Hello and waits for the answer. A thread of its
//! own then reads the port: it decodes every Status, counts what it cannot decode, and
//! keeps the PC's watchdog — no valid Status for [`STATUS_TIMEOUT`] and the link is
//! [`LinkState::Lost`]: the inputs say so ([`Link::Lost`]; the run stops the vehicle if it
//! drives) and the drive refuses to send. It keeps trying the port; when the MCU answers again the link
//! [`LinkState::Holds`] the vehicle: commands go out as "stopped" until the operator
//! presses PLAY. Commands are written on the caller's thread (the pipeline's drive thread),
//! so nothing queues between the controller and the wire.

mod reader;
pub mod virtual_mcu;

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use groundtrack_link as link;
use groundtrack_link::wire::{self, MAX_FRAME};
use groundtrack_link::{Frame, Message, Mode, Outputs, Status};
use serialport::SerialPort;
use thiserror::Error;

use crate::drive::{Drive, DriveCommand, DriveError};
use crate::inputs::{Buttons, InputError, InputState, Inputs, Link, RcChannels};

/// The protocol's baud rate.
pub const BAUD: u32 = 115_200;

/// No valid Status for this long and the link counts as lost.
pub const STATUS_TIMEOUT: Duration = Duration::from_millis(200);

/// How long [`SerialLink::open`] waits for the answer to its Hello.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(1);

/// While the link is lost, the port is opened again or the Hello repeated this often.
const RETRY: Duration = Duration::from_millis(100);

/// A read waits at most this long, so that the watchdog and a close are seen in time.
const READ_TIMEOUT: Duration = Duration::from_millis(5);

/// A write that cannot go out in this long fails (the MCU does not read).
const WRITE_TIMEOUT: Duration = Duration::from_millis(50);

/// Where the link stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// The Hello has been sent; no answer yet.
    Connecting,
    /// Statuses arrive; commands drive the vehicle.
    Connected,
    /// Reconnected after a loss: commands go out as "stopped" (pass-through still goes
    /// out, a person is driving) until a Status shows PLAY pressed.
    Holds,
    /// No Status in time, or the port is gone; the link keeps trying.
    Lost(LinkLoss),
}

/// Why the link was lost.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum LinkLoss {
    /// The MCU fell silent.
    #[error("no status from the microcontroller for {} ms", STATUS_TIMEOUT.as_millis())]
    Silent,
    /// Reading or writing the port failed (unplugged, closed at the other end).
    #[error("the port failed: {0}")]
    PortFailed(String),
    /// The MCU speaks another version of the protocol.
    #[error("the microcontroller speaks protocol version {0}, this program version {v}", v = wire::VERSION)]
    Version(u8),
}

/// Why the link could not be opened.
#[derive(Debug, Error)]
pub enum SerialError {
    /// The port could not be opened.
    // The cause is in the message, not a `source`: a chain printed in full would say it
    // twice.
    #[error("serial port {port}: {why}")]
    Open {
        /// The port's path.
        port: String,
        /// What failed.
        why: serialport::Error,
    },
    /// The MCU did not answer the Hello.
    #[error(
        "serial port {port}: no answer to hello in {} ms (is the firmware running, at {BAUD} baud?)",
        CONNECT_TIMEOUT.as_millis()
    )]
    NoAnswer {
        /// The port's path.
        port: String,
    },
    /// The MCU answered in another protocol version.
    #[error("serial port {port}: {loss}")]
    Refused {
        /// The port's path.
        port: String,
        /// Why.
        loss: LinkLoss,
    },
    /// The reader thread could not be started.
    #[error("serial port {port}: {why}")]
    Thread {
        /// The port's path.
        port: String,
        /// What failed.
        why: std::io::Error,
    },
}

/// What the link has counted since it was opened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Valid Status frames received.
    pub statuses: u64,
    /// Commands written.
    pub commands: u64,
    /// Frames received that could not be decoded (garbage, damage, wrong version).
    pub bad_frames: u64,
    /// Statuses that never arrived, from the gaps in the MCU's `seq`.
    pub statuses_missed: u64,
    /// Statuses left out because they came before the answer to the link's Hello (sent
    /// while no PC read the port).
    pub stale_statuses: u64,
    /// Times the link was lost.
    pub losses: u64,
    /// Times it came back.
    pub reconnects: u64,
}

/// State shared by the reader thread and the handles.
struct Shared {
    port: String,
    inner: Mutex<Inner>,
    /// Signalled when the state changes.
    changed: Condvar,
}

struct Inner {
    state: LinkState,
    /// The port's writing half; `None` while it is closed.
    writer: Option<Port>,
    status: Option<Status>,
    last_status: Option<Instant>,
    /// The `seq` of the MCU's last frame.
    mcu_seq: Option<u8>,
    /// The next frame's `seq`.
    seq: u8,
    counters: LinkCounters,
    /// Set when the link is dropped: the reader ends.
    closing: bool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panic elsewhere leaves the data as consistent as any single update: go on.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn set_state(&self, inner: &mut Inner, state: LinkState) {
        if inner.state == state {
            return;
        }
        let port = &self.port;
        match (&inner.state, &state) {
            (LinkState::Lost(_), LinkState::Holds) => {
                inner.counters.reconnects += 1;
                tracing::warn!("serial port {port}: back; holding the vehicle until PLAY");
            }
            (LinkState::Holds, LinkState::Connected) => {
                tracing::info!("serial port {port}: PLAY pressed, driving again");
            }
            (_, LinkState::Lost(why)) => {
                tracing::warn!("serial port {port}: lost: {why}");
                inner.counters.losses += 1;
                // What comes after the loss may be a board that started again.
                inner.mcu_seq = None;
            }
            _ => {}
        }
        inner.state = state;
        self.changed.notify_all();
    }
}

impl Inner {
    /// Writes `message` with the next `seq` (a port that fails is found lost by the reader).
    fn send(&mut self, message: Message) -> std::io::Result<()> {
        let frame = Frame {
            version: wire::VERSION,
            seq: self.seq,
            message,
        };
        self.seq = self.seq.wrapping_add(1);
        let mut buf = [0u8; MAX_FRAME];
        let bytes = wire::encode(&frame, &mut buf);
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| std::io::Error::from(std::io::ErrorKind::NotConnected))?;
        writer.write_all(bytes)?;
        if matches!(message, Message::Command { .. }) {
            self.counters.commands += 1;
        }
        Ok(())
    }
}

/// The open link and its reader thread; [`SerialLink::drive`] and [`SerialLink::inputs`]
/// give the handles the pipeline takes. Dropping it closes the port.
pub struct SerialLink {
    shared: Arc<Shared>,
    reader: Option<JoinHandle<()>>,
}

impl SerialLink {
    /// Opens `port` at `baud`, says Hello and waits up to [`CONNECT_TIMEOUT`] for the
    /// answer.
    pub fn open(port: &str, baud: u32) -> Result<SerialLink, SerialError> {
        let (reading, writer) = open_port(port, baud).map_err(|why| SerialError::Open {
            port: port.to_owned(),
            why,
        })?;
        let shared = Arc::new(Shared {
            port: port.to_owned(),
            inner: Mutex::new(Inner {
                state: LinkState::Connecting,
                writer: Some(writer),
                status: None,
                last_status: None,
                mcu_seq: None,
                seq: 0,
                counters: LinkCounters::default(),
                closing: false,
            }),
            changed: Condvar::new(),
        });
        let reader = reader::Reader::new(Arc::clone(&shared), baud, reading);
        let handle = std::thread::Builder::new()
            .name("serial".into())
            .spawn(move || reader.run())
            .map_err(|why| SerialError::Thread {
                port: port.to_owned(),
                why,
            })?;
        let link = SerialLink {
            shared,
            reader: Some(handle),
        };
        let answered = |s: &LinkState| {
            matches!(
                s,
                LinkState::Connected | LinkState::Holds | LinkState::Lost(LinkLoss::Version(_))
            )
        };
        match link.wait_for(CONNECT_TIMEOUT, answered) {
            // Open once a status after the answer has come: the inputs are fresh from the
            // start (none before the answer is taken).
            LinkState::Connected | LinkState::Holds if link.first_status(CONNECT_TIMEOUT) => {
                Ok(link)
            }
            LinkState::Lost(loss @ LinkLoss::Version(_)) => Err(SerialError::Refused {
                port: port.to_owned(),
                loss,
            }),
            _ => Err(SerialError::NoAnswer {
                port: port.to_owned(),
            }),
        }
    }

    /// The port's path.
    pub fn port(&self) -> &str {
        &self.shared.port
    }

    /// Where the link stands now.
    pub fn state(&self) -> LinkState {
        self.shared.lock().state.clone()
    }

    /// Waits up to `timeout` for the state to satisfy `done`; the state then.
    pub fn wait_for(&self, timeout: Duration, done: impl Fn(&LinkState) -> bool) -> LinkState {
        let deadline = Instant::now() + timeout;
        let mut inner = self.shared.lock();
        while !done(&inner.state) {
            match wait_until(&self.shared.changed, inner, deadline) {
                Ok(more) => inner = more,
                Err(late) => return late.state.clone(),
            }
        }
        inner.state.clone()
    }

    /// Waits up to `timeout` for the first Status; whether it came.
    fn first_status(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        let mut inner = self.shared.lock();
        while inner.status.is_none() {
            match wait_until(&self.shared.changed, inner, deadline) {
                Ok(more) => inner = more,
                Err(_) => return false,
            }
        }
        true
    }

    /// The last valid Status, if one has arrived.
    pub fn status(&self) -> Option<Status> {
        self.shared.lock().status
    }

    /// What the link has counted.
    pub fn counters(&self) -> LinkCounters {
        self.shared.lock().counters
    }

    /// The drive's handle.
    pub fn drive(&self) -> SerialDrive {
        SerialDrive {
            shared: Arc::clone(&self.shared),
        }
    }

    /// The inputs' handle.
    pub fn inputs(&self) -> SerialInputs {
        SerialInputs {
            shared: Arc::clone(&self.shared),
        }
    }
}

impl Drop for SerialLink {
    fn drop(&mut self) {
        {
            let mut inner = self.shared.lock();
            // The last word: stopped (the MCU's watchdog would stop it anyway).
            if matches!(inner.state, LinkState::Connected | LinkState::Holds) {
                let _ = inner.send(Message::Command {
                    mode: Mode::Stopped,
                    outputs: Outputs::NEUTRAL,
                });
            }
            inner.closing = true;
            inner.writer = None;
        }
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

/// Waits on `changed` with `guard` until it is signalled or `deadline` has passed; the
/// guard back, as `Err` when the deadline had passed already.
fn wait_until<'a, T>(
    changed: &Condvar,
    guard: MutexGuard<'a, T>,
    deadline: Instant,
) -> Result<MutexGuard<'a, T>, MutexGuard<'a, T>> {
    let now = Instant::now();
    if now >= deadline {
        return Err(guard);
    }
    Ok(changed
        .wait_timeout(guard, deadline - now)
        .unwrap_or_else(|e| e.into_inner())
        .0)
}

/// An open port, or one half of it.
type Port = Box<dyn SerialPort>;

/// Opens the port for reading and a clone of it for writing.
fn open_port(port: &str, baud: u32) -> Result<(Port, Port), serialport::Error> {
    let reading = serialport::new(port, baud).timeout(READ_TIMEOUT).open()?;
    // What the board sent while nobody read the port is old: left out before the Hello.
    reading.clear(serialport::ClearBuffer::Input)?;
    let mut writer = reading.try_clone()?;
    writer.set_timeout(WRITE_TIMEOUT)?;
    Ok((reading, writer))
}

/// Sends the pipeline's commands: one [`Drive::send`] a frame while repeating,
/// [`SerialDrive::pass_through`] while a person drives, [`SerialDrive::stop`] at the end.
#[derive(Clone)]
pub struct SerialDrive {
    shared: Arc<Shared>,
}

impl SerialDrive {
    /// Asks for `mode` with `outputs`; a link that holds turns autonomous into stopped.
    fn command(&mut self, mode: Mode, outputs: Outputs) -> Result<(), DriveError> {
        let shared = &self.shared;
        let mut inner = shared.lock();
        let mode = match (&inner.state, mode) {
            (LinkState::Connected, mode) => mode,
            (LinkState::Holds, Mode::Autonomous) => Mode::Stopped,
            (LinkState::Holds, mode) => mode,
            (LinkState::Connecting | LinkState::Lost(_), _) => {
                return Err(DriveError::Disconnected {
                    port: shared.port.clone(),
                });
            }
        };
        let outputs = if mode == Mode::Autonomous {
            outputs
        } else {
            Outputs::NEUTRAL
        };
        let sent = inner.send(Message::Command { mode, outputs });
        if let Err(why) = &sent {
            // Commands that cannot go out are a lost link, whatever the reader sees: the
            // inputs say so, and the reader opens the port again.
            let loss = LinkLoss::PortFailed(format!("writing: {why}"));
            shared.set_state(&mut inner, LinkState::Lost(loss));
        }
        sent.map_err(|source| DriveError::Io {
            port: shared.port.clone(),
            source,
        })
    }

    /// Outputs neutral.
    pub fn stop(&mut self) -> Result<(), DriveError> {
        self.command(Mode::Stopped, Outputs::NEUTRAL)
    }
}

impl Drive for SerialDrive {
    fn send(&mut self, command: &DriveCommand) -> Result<(), DriveError> {
        self.command(Mode::Autonomous, (*command).into())
    }

    /// RC pass-through: the person's transmitter drives (teaching).
    fn pass_through(&mut self) -> Result<(), DriveError> {
        self.command(Mode::PassThrough, Outputs::NEUTRAL)
    }
}

/// Reads the buttons and RC channels from the last Status.
#[derive(Clone)]
pub struct SerialInputs {
    shared: Arc<Shared>,
}

impl SerialInputs {
    /// The last valid Status, if one has arrived: among the rest, the outputs the MCU
    /// applies.
    pub fn status(&self) -> Option<Status> {
        self.shared.lock().status
    }

    /// Where the link stands.
    pub fn state(&self) -> LinkState {
        self.shared.lock().state.clone()
    }
}

impl Inputs for SerialInputs {
    fn poll(&mut self) -> Result<InputState, InputError> {
        let inner = self.shared.lock();
        let lost = |why: String| InputError::Lost {
            port: self.shared.port.clone(),
            why,
        };
        match (&inner.state, inner.status) {
            // Another protocol does not come back by itself.
            (LinkState::Lost(loss @ LinkLoss::Version(_)), _) => Err(lost(loss.to_string())),
            // The port may come back (plugged in again), the board wake: the run goes on
            // without its inputs meanwhile, and stops the vehicle if it drives.
            (LinkState::Lost(_), _) => Ok(InputState {
                link: Link::Lost,
                ..InputState::default()
            }),
            (_, None) => Err(lost("no status yet".into())),
            (LinkState::Holds, Some(status)) => Ok(input_state(&status, Link::Held)),
            (_, Some(status)) => Ok(input_state(&status, Link::Up)),
        }
    }
}

/// The inputs a Status reports, over a link in state `link`.
fn input_state(status: &Status, link: Link) -> InputState {
    InputState {
        buttons: status.buttons.into(),
        rc: status.rc.map(RcChannels::from),
        link,
    }
}

impl From<link::Buttons> for Buttons {
    fn from(b: link::Buttons) -> Buttons {
        Buttons {
            rec: b.rec,
            stop: b.stop,
            play: b.play,
        }
    }
}

impl From<Buttons> for link::Buttons {
    fn from(b: Buttons) -> link::Buttons {
        link::Buttons {
            rec: b.rec,
            stop: b.stop,
            play: b.play,
        }
    }
}

impl From<Outputs> for RcChannels {
    fn from(o: Outputs) -> RcChannels {
        RcChannels {
            steer_front: o.steer_front,
            steer_rear: o.steer_rear,
            throttle: o.throttle,
        }
    }
}

impl From<RcChannels> for Outputs {
    fn from(rc: RcChannels) -> Outputs {
        Outputs {
            steer_front: rc.steer_front,
            steer_rear: rc.steer_rear,
            throttle: rc.throttle,
        }
    }
}

impl From<DriveCommand> for Outputs {
    fn from(c: DriveCommand) -> Outputs {
        Outputs {
            steer_front: c.steer_front,
            steer_rear: c.steer_rear,
            throttle: c.throttle,
        }
    }
}

impl From<Outputs> for DriveCommand {
    fn from(o: Outputs) -> DriveCommand {
        DriveCommand {
            steer_front: o.steer_front,
            steer_rear: o.steer_rear,
            throttle: o.throttle,
        }
    }
}

/// The board's pins as a person's hands set them: the buttons held and the RC channels.
impl From<InputState> for link::RawInputs {
    fn from(inputs: InputState) -> link::RawInputs {
        link::RawInputs {
            buttons: inputs.buttons.into(),
            rc: inputs.rc.map(Outputs::from),
        }
    }
}
