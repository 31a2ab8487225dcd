//! The wire format (`docs/serial-protocol.md`): each frame is a payload — version, kind,
//! sequence number, body — followed by its CRC-16/IBM-3740, COBS-encoded and ended by a
//! zero byte, so that a receiver finds the next frame after any garbage. Encoding writes
//! into a caller's buffer; [`Decoder`] takes bytes one at a time into a fixed buffer.

use crc::{CRC_16_IBM_3740, Crc};

/// The protocol version this crate speaks.
pub const VERSION: u8 = 1;

/// The longest payload of any message, checksum included.
const MAX_PAYLOAD: usize = 3 + 14 + 2;

/// The longest frame on the wire: the payload COBS-encoded (one byte more) and its zero.
pub const MAX_FRAME: usize = MAX_PAYLOAD + 2;

/// The checksum: CRC-16/IBM-3740 (also called CRC-16/CCITT-FALSE: polynomial 0x1021,
/// initial value 0xFFFF, not reflected, no final XOR; "123456789" gives 0x29B1).
pub const CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// What the microcontroller does with the outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Outputs neutral.
    Stopped,
    /// The RC receiver's channels go to the outputs (teaching).
    PassThrough,
    /// The PC's commands go to the outputs (repeating).
    Autonomous,
}

impl Mode {
    fn byte(self) -> u8 {
        match self {
            Mode::Stopped => 0,
            Mode::PassThrough => 1,
            Mode::Autonomous => 2,
        }
    }

    fn from_byte(b: u8) -> Option<Mode> {
        match b {
            0 => Some(Mode::Stopped),
            1 => Some(Mode::PassThrough),
            2 => Some(Mode::Autonomous),
            _ => None,
        }
    }
}

/// Front and rear steering and throttle, servo units −100..=100.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outputs {
    /// Front axle steering (positive = left).
    pub steer_front: i8,
    /// Rear axle steering (positive = left).
    pub steer_rear: i8,
    /// Throttle (positive = forward).
    pub throttle: i8,
}

impl Outputs {
    /// Wheels straight, throttle off.
    pub const NEUTRAL: Outputs = Outputs {
        steer_front: 0,
        steer_rear: 0,
        throttle: 0,
    };

    /// Each channel within ±100.
    pub fn clamped(self) -> Outputs {
        let c = |v: i8| v.clamp(-100, 100);
        Outputs {
            steer_front: c(self.steer_front),
            steer_rear: c(self.steer_rear),
            throttle: c(self.throttle),
        }
    }

    fn bytes(self) -> [u8; 3] {
        [self.steer_front, self.steer_rear, self.throttle].map(|v| v as u8)
    }

    fn from_bytes(b: &[u8]) -> Outputs {
        Outputs {
            steer_front: b[0] as i8,
            steer_rear: b[1] as i8,
            throttle: b[2] as i8,
        }
    }
}

/// The REC, STOP and PLAY buttons, pressed or not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Buttons {
    /// REC: start recording.
    pub rec: bool,
    /// STOP: end recording, or stop.
    pub stop: bool,
    /// PLAY: repeat the recorded path.
    pub play: bool,
}

impl Buttons {
    fn bits(self) -> u8 {
        u8::from(self.rec) | u8::from(self.stop) << 1 | u8::from(self.play) << 2
    }

    fn from_bits(b: u8) -> Buttons {
        Buttons {
            rec: b & 1 != 0,
            stop: b & 2 != 0,
            play: b & 4 != 0,
        }
    }
}

/// The microcontroller's state, sent at a fixed rate: the heartbeat.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Status {
    /// The mode it is in.
    pub mode: Mode,
    /// The buttons, debounced.
    pub buttons: Buttons,
    /// The RC receiver's channels, `None` without a transmitter signal.
    pub rc: Option<Outputs>,
    /// The outputs it applies.
    pub applied: Outputs,
    /// The sequence number of the last valid command.
    pub command_seq: u8,
    /// Frames received that were not valid (wrapping).
    pub bad_frames: u16,
    /// Times the command watchdog put the outputs to neutral (wrapping).
    pub watchdog_trips: u16,
}

/// One message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Message {
    /// PC → MCU at connect: the version in the frame's header is the PC's.
    Hello,
    /// PC → MCU, once a camera frame: the mode and, when autonomous, the outputs.
    Command {
        /// The mode asked for.
        mode: Mode,
        /// The outputs (used in [`Mode::Autonomous`] only).
        outputs: Outputs,
    },
    /// MCU → PC, the answer to [`Message::Hello`]: the version in the header is the MCU's.
    HelloAck,
    /// MCU → PC, every 20 ms (the microcontroller's `STATUS_PERIOD_MS`).
    Status(Status),
}

impl Message {
    fn kind(&self) -> u8 {
        match self {
            Message::Hello => 0x01,
            Message::Command { .. } => 0x02,
            Message::HelloAck => 0x81,
            Message::Status(_) => 0x82,
        }
    }
}

/// A message with its header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frame {
    /// The sender's protocol version.
    pub version: u8,
    /// The sender's sequence number, one more each frame it sends (wrapping).
    pub seq: u8,
    /// The message.
    pub message: Message,
}

/// Why a frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// More bytes before a zero than any frame has.
    TooLong,
    /// Not valid COBS.
    Cobs,
    /// Shorter than a header and a checksum.
    TooShort,
    /// The checksum does not match.
    Checksum,
    /// Another protocol version (a message other than the hellos).
    Version(u8),
    /// A kind of message this version does not have.
    UnknownKind(u8),
    /// The body's length is not its kind's.
    WrongLength,
    /// A field holds a value it cannot have (a mode beyond the three).
    BadValue,
}

/// Writes `frame` onto the wire into `out`: COBS-encoded, ended by its zero. Returns the
/// bytes to send.
pub fn encode<'a>(frame: &Frame, out: &'a mut [u8; MAX_FRAME]) -> &'a [u8] {
    let mut payload = [0u8; MAX_PAYLOAD];
    payload[..3].copy_from_slice(&[frame.version, frame.message.kind(), frame.seq]);
    let body = &mut payload[3..];
    let len = 3 + match frame.message {
        Message::Hello | Message::HelloAck => 0,
        Message::Command { mode, outputs } => {
            body[0] = mode.byte();
            body[1..4].copy_from_slice(&outputs.bytes());
            4
        }
        Message::Status(s) => {
            body[0] = s.mode.byte();
            body[1] = s.buttons.bits();
            body[2] = u8::from(s.rc.is_some());
            body[3..6].copy_from_slice(&s.rc.unwrap_or_default().bytes());
            body[6..9].copy_from_slice(&s.applied.bytes());
            body[9] = s.command_seq;
            body[10..12].copy_from_slice(&s.bad_frames.to_le_bytes());
            body[12..14].copy_from_slice(&s.watchdog_trips.to_le_bytes());
            14
        }
    };
    let crc = CRC.checksum(&payload[..len]);
    payload[len..len + 2].copy_from_slice(&crc.to_le_bytes());
    // At most MAX_PAYLOAD bytes take MAX_PAYLOAD + 1 encoded: they always fit.
    let n = cobs::encode(&payload[..len + 2], &mut out[..MAX_FRAME - 1]);
    out[n] = 0;
    &out[..=n]
}

/// Reads one payload (COBS already undone): checks its checksum, version, kind and length.
pub fn parse(payload: &[u8]) -> Result<Frame, FrameError> {
    if payload.len() < 5 {
        return Err(FrameError::TooShort);
    }
    let (data, crc) = payload.split_at(payload.len() - 2);
    if CRC.checksum(data).to_le_bytes() != [crc[0], crc[1]] {
        return Err(FrameError::Checksum);
    }
    let (version, kind, seq, body) = (data[0], data[1], data[2], &data[3..]);
    let expect = |n: usize| {
        if body.len() == n {
            Ok(())
        } else {
            Err(FrameError::WrongLength)
        }
    };
    let message = match kind {
        // The hellos look the same in every version: they say which one each side speaks.
        0x01 => expect(0).map(|()| Message::Hello)?,
        0x81 => expect(0).map(|()| Message::HelloAck)?,
        _ if version != VERSION => return Err(FrameError::Version(version)),
        0x02 => {
            expect(4)?;
            Message::Command {
                mode: Mode::from_byte(body[0]).ok_or(FrameError::BadValue)?,
                outputs: Outputs::from_bytes(&body[1..4]),
            }
        }
        0x82 => {
            expect(14)?;
            let mode = Mode::from_byte(body[0]).ok_or(FrameError::BadValue)?;
            if body[2] > 1 {
                return Err(FrameError::BadValue);
            }
            Message::Status(Status {
                mode,
                buttons: Buttons::from_bits(body[1]),
                rc: (body[2] == 1).then(|| Outputs::from_bytes(&body[3..6])),
                applied: Outputs::from_bytes(&body[6..9]),
                command_seq: body[9],
                bad_frames: u16::from_le_bytes([body[10], body[11]]),
                watchdog_trips: u16::from_le_bytes([body[12], body[13]]),
            })
        }
        other => return Err(FrameError::UnknownKind(other)),
    };
    Ok(Frame {
        version,
        seq,
        message,
    })
}

/// Frames from a stream of bytes, one byte at a time, in a fixed buffer: a zero ends a
/// frame; bytes beyond the longest frame are dropped up to the next zero.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    overflowed: bool,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder {
            buf: [0; MAX_FRAME],
            len: 0,
            overflowed: false,
        }
    }
}

impl Decoder {
    /// Takes the next byte: at a frame's end, the frame or why it was dropped.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, FrameError>> {
        if byte != 0 {
            // The longest frame is 20 bytes before its zero (19 and COBS's one byte).
            if self.len < MAX_FRAME - 1 {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.overflowed = true;
            }
            return None;
        }
        let (len, overflowed) = (self.len, self.overflowed);
        (self.len, self.overflowed) = (0, false);
        if overflowed {
            return Some(Err(FrameError::TooLong));
        }
        if len == 0 {
            return None; // zeros between frames
        }
        let mut decoded = [0u8; MAX_FRAME];
        let Ok(n) = cobs::decode(&self.buf[..len], &mut decoded).map(|r| r.frame_size()) else {
            return Some(Err(FrameError::Cobs));
        };
        Some(parse(&decoded[..n]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames() -> [Frame; 4] {
        let outputs = Outputs {
            steer_front: -37,
            steer_rear: 37,
            throttle: 26,
        };
        [
            Frame {
                version: VERSION,
                seq: 0,
                message: Message::Hello,
            },
            Frame {
                version: VERSION,
                seq: 7,
                message: Message::Command {
                    mode: Mode::Autonomous,
                    outputs,
                },
            },
            Frame {
                version: VERSION,
                seq: 255,
                message: Message::HelloAck,
            },
            Frame {
                version: VERSION,
                seq: 42,
                message: Message::Status(Status {
                    mode: Mode::PassThrough,
                    buttons: Buttons {
                        rec: true,
                        stop: false,
                        play: true,
                    },
                    rc: Some(outputs),
                    applied: outputs,
                    command_seq: 6,
                    bad_frames: 300,
                    watchdog_trips: 2,
                }),
            },
        ]
    }

    fn decode_all(bytes: &[u8]) -> ([Option<Frame>; 8], usize, usize) {
        let mut d = Decoder::default();
        let mut out = [None; 8];
        let (mut good, mut bad) = (0, 0);
        for &b in bytes {
            match d.push(b) {
                Some(Ok(f)) => {
                    out[good.min(7)] = Some(f);
                    good += 1;
                }
                Some(Err(_)) => bad += 1,
                None => {}
            }
        }
        (out, good, bad)
    }

    #[test]
    fn the_checksum_is_the_named_variant() {
        assert_eq!(CRC.checksum(b"123456789"), 0x29B1);
    }

    #[test]
    fn every_message_goes_over_the_wire_and_back() {
        for f in frames() {
            let mut out = [0u8; MAX_FRAME];
            let bytes = encode(&f, &mut out);
            assert_eq!(*bytes.last().unwrap(), 0);
            assert!(bytes[..bytes.len() - 1].iter().all(|&b| b != 0));
            let (got, good, bad) = decode_all(bytes);
            assert_eq!((good, bad), (1, 0));
            assert_eq!(got[0], Some(f));
        }
    }

    /// The examples in `docs/serial-protocol.md`.
    #[test]
    fn the_documented_frames() {
        let mut out = [0u8; MAX_FRAME];
        let command = [
            0x0A, 0x01, 0x02, 0x07, 0x02, 0xDB, 0x25, 0x1A, 0x5E, 0x97, 0x00,
        ];
        assert_eq!(encode(&frames()[1], &mut out), &command);
        // seq 0: the zero in the payload is stuffed.
        let hello = [0x03, 0x01, 0x01, 0x03, 0x9D, 0xC8, 0x00];
        assert_eq!(encode(&frames()[0], &mut out), &hello);
    }

    #[test]
    fn garbage_is_counted_and_the_next_frame_read() {
        let mut stream = [0u8; 96];
        // Noise with a zero in it, a frame cut short, then a whole frame.
        for (i, b) in stream[..40].iter_mut().enumerate() {
            *b = (i as u8).wrapping_mul(37).wrapping_add(1);
        }
        stream[20] = 0;
        let mut out = [0u8; MAX_FRAME];
        let f = frames()[3];
        let whole = encode(&f, &mut out);
        stream[40..40 + 5].copy_from_slice(&whole[..5]);
        stream[45] = 0;
        stream[46..46 + whole.len()].copy_from_slice(whole);
        let (got, good, bad) = decode_all(&stream[..46 + whole.len()]);
        assert_eq!(good, 1);
        assert!(bad >= 2, "{bad}");
        assert_eq!(got[0], Some(f));
    }

    #[test]
    fn a_damaged_payload_is_refused_for_what_it_is() {
        let mut out = [0u8; MAX_FRAME];
        let mut payload = [0u8; MAX_PAYLOAD];
        let bytes = encode(&frames()[1], &mut out);
        let n = cobs::decode(&bytes[..bytes.len() - 1], &mut payload)
            .unwrap()
            .frame_size();
        let mut flipped = payload;
        flipped[4] ^= 0x10;
        assert_eq!(parse(&flipped[..n]), Err(FrameError::Checksum));
        assert_eq!(parse(&payload[..4]), Err(FrameError::TooShort));
        let with = |edit: fn(&mut [u8])| {
            let mut p = payload;
            edit(&mut p[..n - 2]);
            let crc = CRC.checksum(&p[..n - 2]).to_le_bytes();
            p[n - 2..n].copy_from_slice(&crc);
            parse(&p[..n])
        };
        assert_eq!(with(|p| p[0] = 2), Err(FrameError::Version(2)));
        assert_eq!(with(|p| p[1] = 0x7F), Err(FrameError::UnknownKind(0x7F)));
        assert_eq!(with(|p| p[3] = 9), Err(FrameError::BadValue));
        assert_eq!(with(|p| p[1] = 0x82), Err(FrameError::WrongLength));
        // A hello of another version still says which it is.
        let hello = Frame {
            version: 9,
            seq: 1,
            message: Message::Hello,
        };
        let bytes = encode(&hello, &mut out);
        assert_eq!(decode_all(bytes).0[0], Some(hello));
    }
}
