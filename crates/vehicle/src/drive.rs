//! The drive interface: front and rear steering servos and the throttle (ESC), in the
//! microcontroller's servo units.

use thiserror::Error;

/// Full deflection in servo units: ±100 is the maximum steering angle or full throttle.
pub const SERVO_MAX: i8 = 100;

/// One command to the microcontroller. Positive steering turns that axle's wheels to the
/// left (counter-clockwise seen from above); positive throttle drives forward.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DriveCommand {
    /// Front axle steering, −100..=100.
    pub steer_front: i8,
    /// Rear axle steering, −100..=100.
    pub steer_rear: i8,
    /// Throttle, −100..=100 (negative drives backwards).
    pub throttle: i8,
}

impl DriveCommand {
    /// Wheels straight, throttle off.
    pub const STOP: DriveCommand = DriveCommand {
        steer_front: 0,
        steer_rear: 0,
        throttle: 0,
    };

    /// Rounds and clamps continuous values (servo units) into a command.
    pub fn from_units(steer_front: f64, steer_rear: f64, throttle: f64) -> Self {
        DriveCommand {
            steer_front: clamp_units(steer_front),
            steer_rear: clamp_units(steer_rear),
            throttle: clamp_units(throttle),
        }
    }
}

/// Rounds `value` to the nearest servo unit within ±[`SERVO_MAX`] (NaN gives 0).
pub fn clamp_units(value: f64) -> i8 {
    if value.is_nan() {
        return 0;
    }
    value
        .round()
        .clamp(-f64::from(SERVO_MAX), f64::from(SERVO_MAX)) as i8
}

/// Why a command could not be delivered.
#[derive(Debug, Error)]
pub enum DriveError {
    /// The link to the microcontroller is gone.
    #[error("drive {port}: disconnected")]
    Disconnected {
        /// The serial port or other link name.
        port: String,
    },
    /// Any other I/O failure.
    #[error("drive {port}: {source}")]
    Io {
        /// The serial port or other link name.
        port: String,
        /// What failed.
        source: std::io::Error,
    },
}

/// Something that moves the vehicle, as the pipeline's drive thread gives it commands: the
/// serial microcontroller link or the simulator.
pub trait Drive {
    /// Sends one command; it holds until the next one.
    fn send(&mut self, command: &DriveCommand) -> Result<(), DriveError>;
    /// Gives the wheels to the RC transmitter (a person drives: teaching, or no repeat).
    fn pass_through(&mut self) -> Result<(), DriveError>;
}
