//! The vehicle's camera over V4L2 (through `linuxvideo`: no system packages). The device
//! is found by path or by the name its driver gives it; exposure is fixed (automatic
//! exposure off: it would fight the flat field) and the gain set if asked; GREY is taken
//! as it comes, YUYV by its luma. Frames the driver dropped are counted from the gaps
//! between arrivals (`linuxvideo` 0.3 does not hand out the buffer's sequence number); a
//! device that goes away is [`CameraError::Disconnected`], and the vehicle stops.
//!
//! The parts that need no device — choosing the format, the conversion, counting drops,
//! reading the errors — are plain functions with tests; what needs a camera has not run
//! on one yet (this machine has none).

use std::io;
use std::time::{Duration, Instant};

use crate::camera::{Camera, CameraError, Capture, Frame};

/// How the device lays out a frame's bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// 8-bit gray, a byte a pixel.
    Grey,
    /// YUV 4:2:2, `Y0 U Y1 V`: two bytes a pixel, the luma every other byte.
    Yuyv,
}

impl Layout {
    /// The layout of a V4L2 four-character code we take, if it is one.
    pub fn of_fourcc(fourcc: [u8; 4]) -> Option<Layout> {
        match &fourcc {
            b"GREY" => Some(Layout::Grey),
            b"YUYV" => Some(Layout::Yuyv),
            _ => None,
        }
    }

    /// Its four-character code.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            Layout::Grey => *b"GREY",
            Layout::Yuyv => *b"YUYV",
        }
    }

    /// Bytes a pixel.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            Layout::Grey => 1,
            Layout::Yuyv => 2,
        }
    }
}

/// The layout to ask for among those a device offers: GREY (no conversion), else YUYV.
pub fn choose_layout(offered: &[[u8; 4]]) -> Option<Layout> {
    [Layout::Grey, Layout::Yuyv]
        .into_iter()
        .find(|l| offered.contains(&l.fourcc()))
}

/// Copies the luma of one frame of `layout`, `bytes_per_line` apart, from `data` into
/// `frame` (already `width` × `height`, tight). Refuses a buffer shorter than the frame.
pub fn luma_into(
    layout: Layout,
    data: &[u8],
    bytes_per_line: usize,
    frame: &mut Frame,
) -> Result<(), String> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let row_bytes = w * layout.bytes_per_pixel();
    if bytes_per_line < row_bytes {
        return Err(format!(
            "{bytes_per_line} bytes a line, {w} pixels need {row_bytes}"
        ));
    }
    if h == 0 {
        return Err("a frame of no rows".into());
    }
    let needed = bytes_per_line * (h - 1) + row_bytes;
    if data.len() < needed {
        return Err(format!(
            "a frame of {} bytes, {w}x{h} needs {needed}",
            data.len()
        ));
    }
    frame.stride = frame.width;
    frame.data.resize(w * h, 0);
    for (y, out) in frame.data.chunks_exact_mut(w).enumerate() {
        let row = &data[y * bytes_per_line..y * bytes_per_line + row_bytes];
        match layout {
            Layout::Grey => out.copy_from_slice(row),
            Layout::Yuyv => {
                for (o, pair) in out.iter_mut().zip(row.chunks_exact(2)) {
                    *o = pair[0];
                }
            }
        }
    }
    Ok(())
}

/// Counts the frames a camera dropped from the time between arrivals: a gap of about k
/// frame periods means k − 1 frames were lost.
#[derive(Clone, Debug)]
pub struct DropCounter {
    period: Duration,
    last: Option<Instant>,
    dropped: u64,
}

impl DropCounter {
    /// For frames every `period`.
    pub fn new(period: Duration) -> DropCounter {
        DropCounter {
            period,
            last: None,
            dropped: 0,
        }
    }

    /// A frame arrived at `at`; returns how many were lost before it.
    pub fn arrived(&mut self, at: Instant) -> u64 {
        let lost = match self.last {
            Some(last) => {
                let periods = at.saturating_duration_since(last).as_secs_f64()
                    / self.period.as_secs_f64().max(1e-9);
                // Half a period of jitter either way is still the next frame.
                (periods.round() as u64).saturating_sub(1)
            }
            None => 0,
        };
        self.last = Some(at);
        self.dropped += lost;
        lost
    }

    /// Frames lost so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// An I/O error of `device` as a camera error: a device gone is `Disconnected`.
pub fn camera_error(device: &str, e: io::Error) -> CameraError {
    match e.raw_os_error() {
        Some(ENODEV) => CameraError::Disconnected {
            device: device.to_owned(),
        },
        _ => CameraError::Io {
            device: device.to_owned(),
            why: e,
        },
    }
}

/// Linux's "no such device", which a V4L2 device that went away answers.
const ENODEV: i32 = 19;

/// What `run` asks of the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct V4l2Settings {
    /// Frame width and height, pixels.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Exposure, microseconds.
    pub exposure_us: u32,
    /// Gain in the driver's units; `None` leaves it as it is.
    pub gain: Option<i32>,
}

#[cfg(target_os = "linux")]
pub use device::V4l2Camera;

#[cfg(target_os = "linux")]
mod device {
    use std::path::Path;
    use std::time::Instant;

    use linuxvideo::format::{PixFormat, PixelFormat};
    use linuxvideo::stream::ReadStream;
    use linuxvideo::{BufType, Device, Fract};

    use super::*;

    /// V4L2's "manual exposure" value of the auto-exposure control.
    const EXPOSURE_MANUAL: i32 = 1;

    /// A V4L2 camera streaming at the configured size, rate and fixed exposure.
    pub struct V4l2Camera {
        name: String,
        stream: ReadStream,
        layout: Layout,
        bytes_per_line: usize,
        width: u32,
        height: u32,
        drops: DropCounter,
        seq: u64,
        started: Instant,
    }

    impl V4l2Camera {
        /// Opens `device` (a path, or a driver's name for it) and starts streaming.
        pub fn open(device: &str, settings: &V4l2Settings) -> Result<V4l2Camera, CameraError> {
            let fail = |e: io::Error| camera_error(device, e);
            let mut dev = find(device).map_err(fail)?;
            let offered: Vec<[u8; 4]> = dev
                .formats(BufType::VIDEO_CAPTURE)
                .filter_map(|f| f.ok().map(|f| f.pixel_format().as_fourcc()))
                .collect();
            let layout = choose_layout(&offered).ok_or_else(|| {
                let names: Vec<String> = offered
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).into_owned())
                    .collect();
                fail(io::Error::other(format!(
                    "offers {} but neither GREY nor YUYV",
                    names.join(", ")
                )))
            })?;
            use linuxvideo::controls::Cid;
            dev.write_control_raw(Cid::EXPOSURE_AUTO, EXPOSURE_MANUAL)
                .map_err(|e| fail(io::Error::other(format!("manual exposure: {e}"))))?;
            // EXPOSURE_ABSOLUTE counts 100 µs.
            let exposure = (settings.exposure_us / 100).max(1) as i32;
            dev.write_control_raw(Cid::EXPOSURE_ABSOLUTE, exposure)
                .map_err(|e| fail(io::Error::other(format!("exposure {exposure}: {e}"))))?;
            if let Some(gain) = settings.gain {
                dev.write_control_raw(Cid::GAIN, gain)
                    .map_err(|e| fail(io::Error::other(format!("gain {gain}: {e}"))))?;
            }
            let format = PixFormat::new(
                settings.width,
                settings.height,
                PixelFormat::from_fourcc(layout.fourcc()),
            );
            let capture = dev.video_capture(format).map_err(fail)?;
            let got = capture.format();
            if (got.width(), got.height()) != (settings.width, settings.height)
                || got.pixel_format().as_fourcc() != layout.fourcc()
            {
                return Err(CameraError::WrongSize {
                    device: device.to_owned(),
                    width: settings.width,
                    height: settings.height,
                    got_width: got.width(),
                    got_height: got.height(),
                });
            }
            let bytes_per_line = got.bytes_per_line() as usize;
            let rate = settings.frame_rate_hz.round().max(1.0) as u32;
            capture
                .set_frame_interval(Fract::new(1, rate))
                .map_err(|e| fail(io::Error::other(format!("{rate} frames/s: {e}"))))?;
            let stream = capture.into_stream().map_err(fail)?;
            let period = Duration::from_secs_f64(1.0 / settings.frame_rate_hz);
            Ok(V4l2Camera {
                name: device.to_owned(),
                stream,
                layout,
                bytes_per_line,
                width: settings.width,
                height: settings.height,
                drops: DropCounter::new(period),
                seq: 0,
                started: Instant::now(),
            })
        }

        /// The device as the config named it.
        pub fn name(&self) -> &str {
            &self.name
        }

        /// Frames the driver dropped so far.
        pub fn dropped(&self) -> u64 {
            self.drops.dropped()
        }
    }

    /// The device at a path, or the first V4L2 device whose driver calls it `name`.
    fn find(name: &str) -> io::Result<Device> {
        if name.starts_with('/') {
            return Device::open(Path::new(name));
        }
        for device in linuxvideo::list()? {
            let device = device?;
            if device.capabilities()?.card() == name {
                return Ok(device);
            }
        }
        Err(io::Error::new(
            io::ErrorKind::NotFound,
            "no V4L2 device of that name",
        ))
    }

    impl Camera for V4l2Camera {
        fn width(&self) -> u32 {
            self.width
        }

        fn height(&self) -> u32 {
            self.height
        }

        fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
            let (layout, bytes_per_line) = (self.layout, self.bytes_per_line);
            frame.width = self.width;
            frame.height = self.height;
            let converted = self
                .stream
                .dequeue(|buf| Ok(luma_into(layout, &buf[..], bytes_per_line, frame)))
                .map_err(|e| camera_error(&self.name, e))?;
            converted.map_err(|why| camera_error(&self.name, io::Error::other(why)))?;
            let now = Instant::now();
            self.seq += 1 + self.drops.arrived(now);
            frame.seq = self.seq - 1;
            frame.timestamp_ns = now.duration_since(self.started).as_nanos() as u64;
            Ok(Capture::Taken)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_is_preferred_then_yuyv() {
        assert_eq!(
            choose_layout(&[*b"MJPG", *b"YUYV", *b"GREY"]),
            Some(Layout::Grey)
        );
        assert_eq!(choose_layout(&[*b"MJPG", *b"YUYV"]), Some(Layout::Yuyv));
        assert_eq!(choose_layout(&[*b"MJPG", *b"RGB3"]), None);
        assert_eq!(Layout::of_fourcc(*b"YUYV"), Some(Layout::Yuyv));
        assert_eq!(Layout::of_fourcc(*b"NV12"), None);
    }

    #[test]
    fn yuyv_gives_its_luma_and_grey_its_rows_without_the_padding() {
        let mut frame = Frame::new(4, 2);
        // Two rows of 4 pixels, 10 bytes a line (2 bytes of padding).
        let yuyv = [
            10, 128, 11, 129, 12, 130, 13, 131, 0, 0, //
            20, 128, 21, 129, 22, 130, 23, 131, 0, 0,
        ];
        assert!(luma_into(Layout::Yuyv, &yuyv, 10, &mut frame).is_ok());
        assert_eq!(frame.data, [10, 11, 12, 13, 20, 21, 22, 23]);
        let grey = [1, 2, 3, 4, 9, 5, 6, 7, 8];
        assert!(luma_into(Layout::Grey, &grey, 5, &mut frame).is_ok());
        assert_eq!(frame.data, [1, 2, 3, 4, 5, 6, 7, 8]);
    }

    #[test]
    fn a_short_buffer_or_line_is_refused() {
        let mut frame = Frame::new(4, 2);
        let e = luma_into(Layout::Yuyv, &[0; 15], 8, &mut frame).unwrap_err();
        assert!(e.contains("needs 16"), "{e}");
        let e = luma_into(Layout::Yuyv, &[0; 64], 6, &mut frame).unwrap_err();
        assert!(e.contains("need 8"), "{e}");
    }

    #[test]
    fn drops_are_counted_from_the_gaps() {
        let period = Duration::from_micros(14_286);
        let mut drops = DropCounter::new(period);
        let t0 = Instant::now();
        let at = |frames: f64| t0 + period.mul_f64(frames);
        assert_eq!(drops.arrived(at(0.0)), 0);
        assert_eq!(drops.arrived(at(1.2)), 0); // late, not lost
        assert_eq!(drops.arrived(at(1.9)), 0); // early
        assert_eq!(drops.arrived(at(4.9)), 2); // three periods: two lost
        assert_eq!(drops.arrived(at(15.0)), 9);
        assert_eq!(drops.dropped(), 11);
    }

    #[test]
    fn a_vanished_device_is_disconnected() {
        let gone = camera_error("/dev/video0", io::Error::from_raw_os_error(ENODEV));
        assert!(matches!(gone, CameraError::Disconnected { .. }));
        assert_eq!(gone.to_string(), "camera /dev/video0: disconnected");
        let other = camera_error("/dev/video0", io::Error::from_raw_os_error(2));
        assert!(
            other
                .to_string()
                .starts_with("camera /dev/video0: No such file")
        );
    }
}
