//! Between the vehicle's terms and the controller's, in one place: the buttons and the link
//! as the controller reads them, and its commands (steering in servo units, speed in m/s)
//! as the microcontroller takes them (servo units and throttle). The control crate depends
//! on no hardware crate, so the mapping lives here.

use groundtrack_control::{Buttons, Drive, Link};
use groundtrack_vehicle::{self as vehicle, DriveCommand};

/// Throttle units per m/s: the simulated vehicle's top speed is 1 m/s at full throttle.
/// A real ESC is not calibrated so; a throttle map in the config is issue 31's.
const THROTTLE_PER_MPS: f64 = 100.0;

/// The buttons as the controller reads them.
pub fn buttons(b: vehicle::Buttons) -> Buttons {
    Buttons {
        rec: b.rec,
        stop: b.stop,
        play: b.play,
    }
}

/// The link as the controller reads it: held after a loss, the microcontroller turns
/// the commands into "stopped", as when lost.
pub fn link(link: vehicle::Link) -> Link {
    match link {
        vehicle::Link::Up => Link::Up,
        vehicle::Link::Held | vehicle::Link::Lost => Link::Down,
    }
}

/// The controller's command as the microcontroller takes it.
pub fn command(drive: Drive) -> DriveCommand {
    match drive {
        Drive::Stop => DriveCommand::STOP,
        Drive::Steer {
            front,
            rear,
            speed_mps,
        } => DriveCommand::from_units(front, rear, speed_mps * THROTTLE_PER_MPS),
    }
}
