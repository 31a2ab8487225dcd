//! What `run` assembles from its config: where the frames come from (the V4L2 camera, the
//! simulated world through the serial link, PNG frames), the microcontroller (a port, or
//! a `mcu-sim` it starts) and the camera's flat field.

pub mod mcu;
pub mod serial_sim;
pub mod source;
