//! The simulated world driven through the real serial code, in real time: the world is the
//! camera; the pipeline's commands go out through the serial link to a microcontroller (a
//! `VirtualMcu` on a pseudo-terminal, or `groundtrack mcu-sim`), its buttons and RC come
//! back through [`SerialInputs`]; and the world moves by the outputs the microcontroller
//! reports it applied — what its servos would get. Whoever plays the person at the vehicle
//! (the virtual pilot, in tests) sets the board's pins through `operator`. While the link
//! is lost the board goes on without the PC, as a real one would: its watchdog stops what
//! the PC drove, and the RC it passes through still drives (as its last status read it:
//! nothing newer reaches the PC).

use std::time::Duration;

use groundtrack_link::{Mode, Outputs};
use groundtrack_sim::SimWorld;
use groundtrack_vehicle::serial::{LinkState, SerialInputs};
use groundtrack_vehicle::{
    Camera, CameraError, Capture, Drive, Frame, InputError, InputState, Inputs, Truth,
};

use crate::harness::sim_run::Beat;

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

impl<F: FnMut(&InputState) + Send> Camera for SerialSim<F> {
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
        let missed = self.beat.wait();
        let status = self.inputs.status();
        let applied = match (self.inputs.state(), status) {
            (LinkState::Lost(_), Some(s)) if s.mode == Mode::PassThrough => {
                s.rc.unwrap_or(Outputs::NEUTRAL)
            }
            (LinkState::Lost(_), _) => Outputs::NEUTRAL,
            (_, status) => status.map(|s| s.applied).unwrap_or_default(),
        };
        // The simulated world fails at nothing it is given or asked.
        let _ = self.world.send(&applied.into());
        for _ in 0..missed {
            // Lived through at the outputs last applied, never delivered (the camera's
            // thread stalled): the world keeps the pace of the board's script.
            self.world.advance_frame();
        }
        self.world.capture(frame)?;
        if let Ok(pilot) = self.world.poll() {
            (self.operator)(&pilot);
        }
        Ok(Capture::Taken)
    }

    fn width(&self) -> u32 {
        self.world.width()
    }

    fn height(&self) -> u32 {
        self.world.height()
    }

    fn truth(&self) -> Option<Truth> {
        Some(self.world.truth())
    }

    fn simulated(&self) -> bool {
        true
    }
}

/// The buttons and RC as the microcontroller reports them.
impl<F> Inputs for SerialSim<F> {
    fn poll(&mut self) -> Result<InputState, InputError> {
        self.inputs.poll()
    }
}
