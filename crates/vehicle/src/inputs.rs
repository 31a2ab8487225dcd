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
    /// Whether the link that carries them holds.
    pub link: Link,
}

/// The link to the microcontroller, as the inputs see it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Link {
    /// Statuses arrive; commands drive.
    #[default]
    Up,
    /// Back after a loss: statuses arrive, but the microcontroller is held stopped until
    /// PLAY is pressed on the vehicle.
    Held,
    /// No status arrives (the port closed, the board silent): the buttons read as released
    /// and the RC as missing until it comes back; the link says why and keeps trying.
    Lost,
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
