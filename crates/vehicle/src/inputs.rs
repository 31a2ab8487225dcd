//! The operator's inputs: the REC / STOP / PLAY buttons on the vehicle and the RC
//! receiver's channels, which the microcontroller passes to the servos while teaching.

use thiserror::Error;

/// The three buttons on the vehicle; `true` while held down.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Buttons {
    /// Start recording a path (held).
    pub rec: bool,
    /// End recording, or stop the vehicle.
    pub stop: bool,
    /// Start repeating the recorded path.
    pub play: bool,
}

/// What the RC receiver reports, in the same servo units as [`crate::DriveCommand`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RcChannels {
    /// Front steering, −100..=100 (positive = left).
    pub steer_front: i8,
    /// Rear steering, −100..=100 (positive = left).
    pub steer_rear: i8,
    /// Throttle, −100..=100 (positive = forward).
    pub throttle: i8,
}

/// One reading of all inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InputState {
    /// Button states.
    pub buttons: Buttons,
    /// RC channels, or `None` when no transmitter signal is received.
    pub rc: Option<RcChannels>,
}

/// Why the inputs could not be read.
#[derive(Debug, Error)]
pub enum InputError {
    /// The link that carries the inputs is gone.
    #[error("inputs {port}: disconnected")]
    Disconnected {
        /// The serial port or other link name.
        port: String,
    },
    /// The link is there but says nothing, or nothing valid.
    #[error("inputs {port}: {why}")]
    Lost {
        /// The serial port or other link name.
        port: String,
        /// What went wrong.
        why: String,
    },
}

/// A source of operator inputs: the microcontroller, the simulator's virtual pilot, a log.
pub trait Inputs {
    /// The inputs as they are now.
    fn poll(&mut self) -> Result<InputState, InputError>;
}
