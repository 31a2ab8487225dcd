//! Everything that touches the vehicle's hardware, behind one set of small traits: the
//! ones the app's pipeline runs on.
//!
//! The algorithm crates (tracker, registry, control) never depend on this crate; the app
//! wires a [`Camera`], a [`Drive`] and an [`Inputs`] to them: its camera thread takes a
//! frame and then the inputs seen with it, its drive thread sends each command. On the
//! robot these are a V4L2 camera ([`v4l2`]) and [`serial`], the link to the
//! microcontroller; the app adds PNG frames and a log's frames; in simulation they are the
//! `groundtrack-sim` crate's `SimWorld`, which renders the floor under a simulated camera,
//! moves a four-wheel-steering vehicle and plays the person holding the RC transmitter.

pub mod camera;
pub mod drive;
pub mod inputs;
pub mod png;
pub mod serial;
pub mod truth;
pub mod v4l2;

pub use camera::{Camera, CameraError, Capture, Frame};
pub use drive::{Drive, DriveCommand, DriveError, SERVO_MAX};
pub use groundtrack_geometry::Pose2;
pub use inputs::{Buttons, InputError, InputState, Inputs, Link, RcChannels};
pub use truth::Truth;
