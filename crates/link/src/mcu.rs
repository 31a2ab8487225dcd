//! The microcontroller's logic, the same in the firmware and in `groundtrack mcu-sim`: it
//! reads frames from the PC, debounces the buttons, passes the RC channels through while
//! teaching, applies the PC's commands while repeating, clamps every output, puts the
//! outputs to neutral when the commands stop (the watchdog) or the RC signal is lost, and
//! sends its status at a fixed rate. Time is the caller's milliseconds (wrapping).

use crate::wire::{self, Buttons, Decoder, Frame, MAX_FRAME, Message, Mode, Outputs, Status};

/// In [`Mode::Autonomous`], no valid command for this long puts the outputs to neutral
/// and the mode to stopped.
pub const COMMAND_TIMEOUT_MS: u32 = 100;

/// The status is sent this often: the PC's heartbeat.
pub const STATUS_PERIOD_MS: u32 = 20;

/// A button's level must hold this long before it counts as changed.
pub const DEBOUNCE_MS: u32 = 20;

/// The inputs as the board reads them, before debouncing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RawInputs {
    /// The buttons' levels now.
    pub buttons: Buttons,
    /// The RC receiver's channels, `None` when its pulses are missing or out of range.
    pub rc: Option<Outputs>,
}

/// One button's debounced state.
#[derive(Clone, Copy, Debug, Default)]
struct Debounced {
    state: bool,
    /// The other level and since when it has been read.
    changing: Option<(bool, u32)>,
}

impl Debounced {
    fn update(&mut self, level: bool, now: u32) -> bool {
        if level == self.state {
            self.changing = None;
        } else {
            match self.changing {
                Some((l, since)) if l == level => {
                    if now.wrapping_sub(since) >= DEBOUNCE_MS {
                        self.state = level;
                        self.changing = None;
                    }
                }
                _ => self.changing = Some((level, now)),
            }
        }
        self.state
    }
}

/// What the board does after a [`Mcu::tick`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    /// The outputs to apply (servo units, clamped).
    pub outputs: Outputs,
    /// Whether the status fell due at this tick ([`Mcu::outgoing`] sends it).
    pub status_due: bool,
}

/// The microcontroller's state.
#[derive(Clone, Debug)]
pub struct Mcu {
    decoder: Decoder,
    mode: Mode,
    command: Outputs,
    /// When the last valid command arrived.
    last_command_ms: Option<u32>,
    command_seq: u8,
    /// Valid commands received (wrapping).
    commands: u32,
    rc: Option<Outputs>,
    applied: Outputs,
    buttons: [Debounced; 3],
    bad_frames: u16,
    watchdog_trips: u16,
    seq: u8,
    next_status_ms: Option<u32>,
    hello_due: bool,
    status_due: bool,
}

impl Default for Mcu {
    fn default() -> Self {
        Mcu {
            decoder: Decoder::default(),
            mode: Mode::Stopped,
            command: Outputs::NEUTRAL,
            last_command_ms: None,
            command_seq: 0,
            commands: 0,
            rc: None,
            applied: Outputs::NEUTRAL,
            buttons: [Debounced::default(); 3],
            bad_frames: 0,
            watchdog_trips: 0,
            seq: 0,
            next_status_ms: None,
            hello_due: false,
            status_due: false,
        }
    }
}

impl Mcu {
    /// Takes one byte from the PC, received at `now_ms`.
    pub fn receive(&mut self, byte: u8, now_ms: u32) {
        match self.decoder.push(byte) {
            None => {}
            Some(Err(_)) => self.bad_frames = self.bad_frames.wrapping_add(1),
            Some(Ok(frame)) => self.take(frame, now_ms),
        }
    }

    fn take(&mut self, frame: Frame, now_ms: u32) {
        match frame.message {
            Message::Hello => self.hello_due = true,
            Message::Command { mode, outputs } => {
                self.mode = mode;
                self.command = outputs.clamped();
                self.command_seq = frame.seq;
                self.commands = self.commands.wrapping_add(1);
                self.last_command_ms = Some(now_ms);
            }
            // The PC's own messages only; the MCU's are not for it.
            Message::HelloAck | Message::Status(_) => {
                self.bad_frames = self.bad_frames.wrapping_add(1);
            }
        }
    }

    /// Advances to `now_ms` with the inputs as read: the outputs to apply, and whether the
    /// status is due. Call it at least every millisecond or two.
    pub fn tick(&mut self, now_ms: u32, raw: RawInputs) -> Tick {
        let levels = [raw.buttons.rec, raw.buttons.stop, raw.buttons.play];
        for (b, level) in self.buttons.iter_mut().zip(levels) {
            b.update(level, now_ms);
        }
        self.rc = raw.rc.map(Outputs::clamped);
        let silent = self
            .last_command_ms
            .is_none_or(|t| now_ms.wrapping_sub(t) > COMMAND_TIMEOUT_MS);
        self.applied = match self.mode {
            Mode::Stopped => Outputs::NEUTRAL,
            Mode::Autonomous if silent => {
                self.mode = Mode::Stopped;
                self.watchdog_trips = self.watchdog_trips.wrapping_add(1);
                Outputs::NEUTRAL
            }
            Mode::Autonomous => self.command,
            Mode::PassThrough => match self.rc {
                Some(rc) => rc,
                // The transmitter is off or out of range: stop.
                None => {
                    self.mode = Mode::Stopped;
                    Outputs::NEUTRAL
                }
            },
        };
        let due = self
            .next_status_ms
            .is_none_or(|t| now_ms.wrapping_sub(t) < u32::MAX / 2);
        if due {
            self.next_status_ms = Some(now_ms.wrapping_add(STATUS_PERIOD_MS));
            self.status_due = true;
        }
        Tick {
            outputs: self.applied,
            status_due: due,
        }
    }

    /// Valid commands received since power-up (wrapping); not on the wire.
    pub fn commands(&self) -> u32 {
        self.commands
    }

    /// The status as it is now.
    pub fn status(&self) -> Status {
        let [rec, stop, play] = self.buttons.map(|b| b.state);
        Status {
            mode: self.mode,
            buttons: Buttons { rec, stop, play },
            rc: self.rc,
            applied: self.applied,
            command_seq: self.command_seq,
            bad_frames: self.bad_frames,
            watchdog_trips: self.watchdog_trips,
        }
    }

    /// The next frame to send, if any: the answer to a hello first, then the status once it
    /// is due. Writes it into `out` and returns its bytes; call it until it returns `None`.
    pub fn outgoing<'a>(&mut self, out: &'a mut [u8; MAX_FRAME]) -> Option<&'a [u8]> {
        let message = if self.hello_due {
            self.hello_due = false;
            Message::HelloAck
        } else if self.status_due {
            self.status_due = false;
            Message::Status(self.status())
        } else {
            return None;
        };
        let frame = Frame {
            version: wire::VERSION,
            seq: self.seq,
            message,
        };
        self.seq = self.seq.wrapping_add(1);
        Some(wire::encode(&frame, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::encode;

    fn send(mcu: &mut Mcu, message: Message, seq: u8, now: u32) {
        let mut out = [0u8; MAX_FRAME];
        let frame = Frame {
            version: wire::VERSION,
            seq,
            message,
        };
        for &b in encode(&frame, &mut out) {
            mcu.receive(b, now);
        }
    }

    const DRIVE: Outputs = Outputs {
        steer_front: 20,
        steer_rear: -20,
        throttle: 26,
    };

    #[test]
    fn commands_drive_until_they_stop_coming() {
        let mut mcu = Mcu::default();
        let raw = RawInputs::default();
        assert_eq!(mcu.tick(0, raw).outputs, Outputs::NEUTRAL);
        // Every 14 ms, as at 70 Hz.
        for k in 0..10u32 {
            let mode = Mode::Autonomous;
            send(
                &mut mcu,
                Message::Command {
                    mode,
                    outputs: DRIVE,
                },
                k as u8,
                k * 14,
            );
            assert_eq!(mcu.tick(k * 14 + 1, raw).outputs, DRIVE);
        }
        let last = 9 * 14;
        assert_eq!(mcu.tick(last + COMMAND_TIMEOUT_MS, raw).outputs, DRIVE);
        let tripped = mcu.tick(last + COMMAND_TIMEOUT_MS + 1, raw);
        assert_eq!(tripped.outputs, Outputs::NEUTRAL);
        let s = mcu.status();
        assert_eq!(
            (s.mode, s.watchdog_trips, s.command_seq),
            (Mode::Stopped, 1, 9)
        );
        // It stays stopped: only a new command moves it again.
        assert_eq!(mcu.tick(last + 500, raw).outputs, Outputs::NEUTRAL);
        assert_eq!(mcu.status().watchdog_trips, 1);
    }

    #[test]
    fn outputs_are_clamped_and_rc_passes_through_until_its_signal_is_lost() {
        let mut mcu = Mcu::default();
        let wild = Outputs {
            steer_front: 127,
            steer_rear: -128,
            throttle: 101,
        };
        send(
            &mut mcu,
            Message::Command {
                mode: Mode::Autonomous,
                outputs: wild,
            },
            0,
            0,
        );
        let t = mcu.tick(1, RawInputs::default());
        assert_eq!(
            (
                t.outputs.steer_front,
                t.outputs.steer_rear,
                t.outputs.throttle
            ),
            (100, -100, 100)
        );
        send(
            &mut mcu,
            Message::Command {
                mode: Mode::PassThrough,
                outputs: Outputs::NEUTRAL,
            },
            1,
            10,
        );
        let rc = RawInputs {
            rc: Some(DRIVE),
            ..RawInputs::default()
        };
        assert_eq!(mcu.tick(11, rc).outputs, DRIVE);
        // No watchdog while a person drives (the RC is the link that matters then).
        assert_eq!(mcu.tick(500, rc).outputs, DRIVE);
        assert_eq!(
            mcu.tick(501, RawInputs::default()).outputs,
            Outputs::NEUTRAL
        );
        assert_eq!(mcu.status().mode, Mode::Stopped);
        assert_eq!(mcu.tick(502, rc).outputs, Outputs::NEUTRAL);
        // The PC goes on asking for pass-through each frame: the vehicle stands while the
        // signal is lost, and the transmitter drives again once it is back.
        let pass = Message::Command {
            mode: Mode::PassThrough,
            outputs: Outputs::NEUTRAL,
        };
        send(&mut mcu, pass, 2, 503);
        assert_eq!(
            mcu.tick(504, RawInputs::default()).outputs,
            Outputs::NEUTRAL
        );
        send(&mut mcu, pass, 3, 517);
        assert_eq!(mcu.tick(518, rc).outputs, DRIVE);
        assert_eq!(mcu.status().mode, Mode::PassThrough);
    }

    #[test]
    fn a_button_counts_once_it_holds_for_the_debounce_time() {
        let mut mcu = Mcu::default();
        let pressed = RawInputs {
            buttons: Buttons {
                play: true,
                ..Buttons::default()
            },
            rc: None,
        };
        let released = RawInputs::default();
        // A bounce of 5 ms is nothing.
        mcu.tick(0, pressed);
        mcu.tick(5, released);
        mcu.tick(10, pressed);
        assert!(!mcu.status().buttons.play);
        mcu.tick(29, pressed);
        assert!(!mcu.status().buttons.play);
        mcu.tick(30, pressed);
        assert!(mcu.status().buttons.play);
    }

    #[test]
    fn status_every_period_and_a_hello_answered() {
        let mut mcu = Mcu::default();
        let mut out = [0u8; MAX_FRAME];
        let due: usize = (0..100u32)
            .filter(|&t| mcu.tick(t, RawInputs::default()).status_due)
            .count();
        assert_eq!(due, 5);
        send(&mut mcu, Message::Hello, 0, 100);
        assert!(mcu.tick(100, RawInputs::default()).status_due);
        // The answer first, then the status that fell due with it, then nothing.
        let mut d = Decoder::default();
        let mut read = |mcu: &mut Mcu| {
            let bytes = mcu.outgoing(&mut out)?;
            bytes.iter().find_map(|&b| d.push(b)).and_then(Result::ok)
        };
        let hello = read(&mut mcu).unwrap();
        assert_eq!(
            (hello.version, hello.message),
            (wire::VERSION, Message::HelloAck)
        );
        assert!(matches!(
            read(&mut mcu).unwrap().message,
            Message::Status(_)
        ));
        assert!(read(&mut mcu).is_none());
        // Garbage is counted, never acted on.
        for b in [0x13u8, 0x37, 0x00, 0xFF, 0x00] {
            mcu.receive(b, 101);
        }
        assert_eq!(mcu.status().bad_frames, 2);
        assert_eq!(mcu.status().mode, Mode::Stopped);
    }

    /// What docs/serial-protocol.md settles: the longest run of nonzero bytes, what
    /// `command_seq` holds, a kind sent the wrong way, an empty frame, a Hello of another
    /// version.
    #[test]
    fn the_edges_the_protocol_settles() {
        let mut mcu = Mcu::default();
        // Before any command, command_seq is 0.
        assert_eq!(mcu.status().command_seq, 0);
        // A Command is taken, and its seq reported, whatever mode it asks for (here one
        // that applies nothing).
        let stop = Message::Command {
            mode: Mode::Stopped,
            outputs: DRIVE,
        };
        send(&mut mcu, stop, 42, 0);
        assert_eq!(
            (mcu.status().command_seq, mcu.status().applied),
            (42, Outputs::NEUTRAL)
        );
        // The longest frame, a Status, is 20 nonzero bytes: read. 21 are too long.
        let status = Frame {
            version: wire::VERSION,
            seq: 1,
            message: Message::Status(mcu.status()),
        };
        let mut out = [0u8; MAX_FRAME];
        let wire_bytes = encode(&status, &mut out).to_vec();
        assert_eq!(wire_bytes.len(), 21, "20 bytes and the zero");
        let mut d = Decoder::default();
        let read = wire_bytes.iter().find_map(|&b| d.push(b));
        assert!(matches!(read, Some(Ok(_))), "{read:?}");
        let long = [&[0x15u8; 21][..], &[0]].concat();
        let read = long.iter().find_map(|&b| d.push(b));
        assert_eq!(read, Some(Err(wire::FrameError::TooLong)));
        // A Status (the MCU's own kind) sent to the MCU: a bad frame, not acted on.
        let before = mcu.status().bad_frames;
        let own = Message::Status(mcu.status());
        send(&mut mcu, own, 2, 1);
        assert_eq!(mcu.status().bad_frames, before + 1);
        // An empty frame (a zero after a zero) is nothing: not counted.
        for b in [0u8, 0, 0] {
            mcu.receive(b, 2);
        }
        assert_eq!(mcu.status().bad_frames, before + 1);
        // A Hello of another version is answered, with the MCU's own version: the PC
        // then says both and does not drive.
        let hello = Frame {
            version: 9,
            seq: 0,
            message: Message::Hello,
        };
        for &b in encode(&hello, &mut out) {
            mcu.receive(b, 3);
        }
        mcu.tick(3, RawInputs::default());
        let answer = mcu.outgoing(&mut out).unwrap().to_vec();
        let answer = answer.iter().find_map(|&b| d.push(b)).unwrap().unwrap();
        assert_eq!(
            (answer.version, answer.message),
            (wire::VERSION, Message::HelloAck)
        );
    }
}
