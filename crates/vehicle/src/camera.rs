//! The camera interface: 8-bit gray frames with their geometry, sequence number and
//! timestamp, delivered into a caller-owned buffer so that capturing allocates nothing.

use thiserror::Error;

use crate::Truth;

/// One 8-bit monochrome image from the downward camera.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Bytes from the start of one row to the start of the next (≥ `width`).
    pub stride: u32,
    /// Frame sequence number, counting from 0 at the first capture.
    pub seq: u64,
    /// Time of the middle of the exposure, in nanoseconds of the camera's clock.
    pub timestamp_ns: u64,
    /// `stride × height` bytes, row after row.
    pub data: Vec<u8>,
}

impl Frame {
    /// A black frame of the given size with a tight stride.
    pub fn new(width: u32, height: u32) -> Self {
        Frame {
            width,
            height,
            stride: width,
            seq: 0,
            timestamp_ns: 0,
            data: vec![0; width as usize * height as usize],
        }
    }

    /// The pixels of row `y` (without the stride's padding).
    ///
    /// # Panics
    /// If `y >= height`.
    pub fn row(&self, y: u32) -> &[u8] {
        let start = y as usize * self.stride as usize;
        &self.data[start..start + self.width as usize]
    }

    /// The pixel at column `x`, row `y`, or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.data
            .get(y as usize * self.stride as usize + x as usize)
            .copied()
    }
}

/// Why a camera could not deliver a frame.
#[derive(Debug, Error)]
pub enum CameraError {
    /// The device went away (unplugged, driver reset).
    #[error("camera {device}: disconnected")]
    Disconnected {
        /// The device's name or path.
        device: String,
    },
    /// The device delivered an image of another size than configured.
    #[error("camera {device}: frame is {got_width}x{got_height}, expected {width}x{height}")]
    WrongSize {
        /// The device's name or path.
        device: String,
        /// Configured width.
        width: u32,
        /// Configured height.
        height: u32,
        /// Width delivered.
        got_width: u32,
        /// Height delivered.
        got_height: u32,
    },
    /// A source that is no device failed: a log damaged, a PNG frame unreadable or of
    /// another size. Its own message and chain.
    #[error(transparent)]
    Source(Box<dyn std::error::Error + Send + Sync>),
    /// Any other I/O failure. (Its cause is in the message, not a `source`: a chain
    /// printed in full would say it twice.)
    #[error("camera {device}: {why}")]
    Io {
        /// The device's name or path.
        device: String,
        /// What failed.
        why: std::io::Error,
    },
}

/// Whether a capture took a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Capture {
    /// The frame was written.
    Taken,
    /// There are no more (a log or a directory of frames at its end, a window closed):
    /// the frame is left as it was.
    Ended,
}

/// A source of frames, as the pipeline's camera thread takes them: the V4L2 camera on the
/// vehicle, PNG frames, a log, the simulated world. What is seen with each frame (the
/// buttons and RC) comes from the same source's [`Inputs`](crate::Inputs), read right
/// after it.
pub trait Camera {
    /// Width of every frame this camera delivers.
    fn width(&self) -> u32;
    /// Height of every frame this camera delivers.
    fn height(&self) -> u32;
    /// Waits for the next frame and writes it into `frame`, reusing its buffer.
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError>;
    /// Where the camera truly was for the last frame: known in simulation only.
    fn truth(&self) -> Option<Truth> {
        None
    }
    /// Whether taking a frame renders a simulated world: the camera thread then runs
    /// below the real-time thread (a nice value), so that the world does not take its
    /// core. A real camera's thread is the start of the real-time path and stays as it is.
    fn simulated(&self) -> bool {
        false
    }
}
