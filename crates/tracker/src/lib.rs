//! Relative search (method.md §2): visual odometry from the floor's texture.
//!
//! Two groups of 768 reference pixels, chosen by column maximum and minimum in two
//! overlapping tracking areas, are followed from frame to frame by a SAD search over
//! translation (±8 px around a prediction) and rotation (±5 steps of atan(1/128)); each
//! group moves rigidly, pixels that leave their area wrap around to the other side and are
//! selected anew. The two groups' motions give the frame's translation and rotation, which
//! are integrated (negatively: the image moves opposite to the vehicle) into a pose in the
//! `track` convention (ARCHITECTURE.md).
//!
//! Beyond the paper: a sub-pixel refinement of each group's motion (carried in the Q9.7
//! coordinates), a quality figure per frame and a `lost` state instead of a silent wrong
//! motion, flat-field correction, smoothing of each frame against the sensor noise (the
//! reference pixels are extremes, and unsmoothed their noise turns the heading), finding the
//! motion without a prediction on reduced frames, a small window (±2 px, ±1 step) about a
//! measured prediction searched before the paper's whole one, the reference pixels' levels
//! following the frame's light, and SIMD (AVX2, NEON) checked against the scalar
//! reference: about 0.25 ms a frame on one core.
//!
//! ```
//! use groundtrack_tracker::{Tracker, TrackerConfig, GrayImage};
//! let config = TrackerConfig::for_frame(512, 480);
//! let mut tracker = Tracker::new(config).unwrap();
//! let frame = vec![0u8; 512 * 480];
//! let step = tracker.process(&GrayImage::new(512, 480, 512, &frame).unwrap()).unwrap();
//! assert!(step.lost.is_some()); // a black frame has no texture to track
//! ```

mod acquire;
mod area;
mod config;
mod fixed;
mod group;
mod image;
pub mod kernels;
mod light;
mod occupancy;
mod pose;
mod subpixel;
mod tracker;

pub use config::{Brightness, ConfigError, SearchWindow, SubPixel, TrackerConfig};
pub use fixed::Fixed;
pub use image::{GrayImage, ImageError, PaddedImage};
pub use pose::ImagePose;
pub use tracker::{GroupMotion, Lost, MAX_CARRIED_FRAMES, Step, TrackError, Tracker};
