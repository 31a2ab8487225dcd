//! The simulated world driven through the real serial code, in real time: the world is the
//! camera; the pipeline's commands go out through [`SerialDrive`] to a microcontroller (a
//! `VirtualMcu` on a pseudo-terminal, or `groundtrack mcu-sim`), its buttons and RC come
//! back through [`SerialInputs`]; and the world moves by the outputs the microcontroller
//! reports it applied — what its servos would get. Whoever plays the person at the vehicle
//! (the virtual pilot, in tests) sets the board's pins through `operator`. While the link
//! is lost the board goes on without the PC, as a real one would: its watchdog stops what
//! the PC drove, and the RC it passes through still drives (as its last status read it:
//! nothing newer reaches the PC).

use std::time::Duration;

use anyhow::Result;
use groundtrack_link::{Mode, Outputs};
use groundtrack_sim::SimWorld;
use groundtrack_vehicle::serial::{LinkState, SerialDrive, SerialInputs};
use groundtrack_vehicle::{
    Camera, Drive, DriveCommand, DriveError, Frame, InputState, Inputs, Truth,
};

use crate::harness::sim_run::Beat;
use crate::runtime::pipeline::{DriveLink, FrameSource};

/// The world as the camera, moved by what the microcontroller applies.
pub struct SerialSim<F> {
    world: SimWorld,
    inputs: SerialInputs,
    operator: F,
    beat: Beat,
}

impl<F: FnMut(&InputState) + Send> SerialSim<F> {
    /// `world` at a frame every `period`, its inputs from `inputs`; `operator` is given the
    /// world's pilot's inputs each frame, to put on the board's pins.
    pub fn new(world: SimWorld, inputs: SerialInputs, operator: F, period: Duration) -> Self {
        SerialSim {
            world,
            inputs,
            operator,
            beat: Beat::new(period),
        }
    }

    /// The world.
    pub fn world(&self) -> &SimWorld {
        &self.world
    }
}

impl<F: FnMut(&InputState) + Send> FrameSource for SerialSim<F> {
    fn next(&mut self, frame: &mut Frame) -> Result<Option<(InputState, Option<Truth>)>> {
        self.beat.wait();
        let status = self.inputs.status();
        let applied = match (self.inputs.state(), status) {
            (LinkState::Lost(_), Some(s)) if s.mode == Mode::PassThrough => {
                s.rc.unwrap_or(Outputs::NEUTRAL)
            }
            (LinkState::Lost(_), _) => Outputs::NEUTRAL,
            (_, status) => status.map(|s| s.applied).unwrap_or_default(),
        };
        self.world.send(&applied.into())?;
        self.world.capture(frame)?;
        (self.operator)(&self.world.poll()?);
        let inputs = self.inputs.poll()?;
        Ok(Some((inputs, Some(self.world.truth()))))
    }

    fn size(&self) -> (u32, u32) {
        (self.world.width(), self.world.height())
    }

    fn simulated(&self) -> bool {
        true
    }
}

/// The pipeline's commands over the serial link: none while a person drives (the
/// microcontroller passes the RC through), the controller's while repeating.
impl DriveLink for SerialDrive {
    fn deliver(&mut self, _seq: u64, command: Option<DriveCommand>) -> Result<()> {
        let sent = match command {
            None => self.pass_through(),
            Some(command) => self.send(&command),
        };
        match sent {
            // The link is lost: the inputs say so, and the vehicle is stopped (the
            // microcontroller's watchdog has stopped it already); the command has nowhere
            // to go meanwhile. The link says why, and keeps trying.
            Ok(()) | Err(DriveError::Disconnected { .. } | DriveError::Io { .. }) => Ok(()),
        }
    }
}
