//! The serial link between the PC and the vehicle's microcontroller (issue 14,
//! `docs/serial-protocol.md`): the wire format (`wire`: COBS frames with a CRC-16, a
//! version and a sequence number) and the microcontroller's logic (`mcu`: pass-through of
//! the RC channels, the PC's commands, clamps, the command watchdog, button debouncing and
//! the status heartbeat), and the servo pulses both ways (`servo`: outputs as pulse
//! widths, the RC receiver's pulses measured back into servo units). `no_std` and without
//! allocation, so that the firmware, the PC
//! side and `groundtrack mcu-sim` run the same code, tested here on the host.

#![no_std]

pub mod mcu;
pub mod servo;
pub mod wire;

pub use mcu::{Mcu, RawInputs, Tick};
pub use wire::{Buttons, Decoder, Frame, FrameError, Message, Mode, Outputs, Status};
