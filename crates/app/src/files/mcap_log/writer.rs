//! Writing one log: the run's description (an MCAP metadata record `groundtrack`), the
//! attachments (the flat field, a path repeated), then each frame's messages on their
//! topics, in zstd chunks ended about once a second so a crash loses at most that.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use foxglove::Encode;
use foxglove::bytes::Bytes;
use foxglove::schemas::{
    FrameTransform, FrameTransforms, Log, Pose, PoseInFrame, PosesInFrame, Quaternion, RawImage,
    Timestamp, Vector3,
};
use groundtrack_control::{ControlParams, Law, Mode};
use groundtrack_registry::{ExperienceMode, HeadingFrom, QuadrantRule};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::Frame;
use groundtrack_vehicle::Pose2;
use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;

use super::messages::{AbsoluteMsg, CommandMsg, InputMsg, JobMsg, RelativeMsg, SCHEMAS};
use crate::clock::Pace;
use crate::files::output_file::{self, Overwrite, Pending, Unfinished};
use crate::record::FrameRecord;
use crate::relative_search::RelativeSearch;
use groundtrack_localize::to_world;

/// How often a chunk is ended and written out.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// What a replay needs to know of the run, kept in the log's `groundtrack` metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// Frame width and height.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Ground size of a pixel.
    pub mm_per_px: f64,
    /// Seconds between frames.
    pub frame_period_s: f64,
    /// Legs repeated.
    pub legs: u32,
    /// Threads of the absolute search's pool.
    pub search_threads: usize,
    /// The relative search's method.
    pub relative: RelativeSearch,
    /// Which quadrants had to agree.
    pub quadrant_rule: QuadrantRule,
    /// How an accepted search's turn was taken.
    pub heading: HeadingFrom,
    /// Whether the path learnt from the repeat.
    pub experiences: ExperienceMode,
    /// The absolute search's cap on each pixel's difference, DN (`SearchConfig::cap_dn`).
    pub cap_dn: u8,
    /// Whether the path was taught in this run (else it is attached as `path.gtpath`).
    pub taught_here: bool,
    /// Free text: scenario, seed, texture.
    pub source: String,
    /// Live (a log of `run`: replay takes each search's result on the frame the log took
    /// it on) or lock-step.
    pub pace: Pace,
    /// The speed profile and steering gains.
    pub control: ControlParams,
}

impl RunInfo {
    /// As MCAP metadata.
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("format".into(), "1".into());
        m.insert("width".into(), self.width.to_string());
        m.insert("height".into(), self.height.to_string());
        m.insert("mm_per_px".into(), self.mm_per_px.to_string());
        m.insert("frame_period_s".into(), self.frame_period_s.to_string());
        m.insert("legs".into(), self.legs.to_string());
        m.insert("search_threads".into(), self.search_threads.to_string());
        m.insert("relative_search".into(), self.relative.to_string());
        m.insert("quadrant_rule".into(), self.quadrant_rule.name().into());
        m.insert("heading".into(), self.heading.name().into());
        m.insert("experiences".into(), self.experiences.name().into());
        m.insert("sad_cap_dn".into(), self.cap_dn.to_string());
        m.insert("taught_here".into(), self.taught_here.to_string());
        m.insert("source".into(), self.source.clone());
        let pace = match self.pace {
            Pace::Live => "live",
            Pace::LockStep => "lock-step",
        };
        m.insert("pace".into(), pace.into());
        let c = &self.control;
        for (key, value) in [
            ("kp", c.kp),
            ("kr", c.kr),
            ("steer_limit", c.limit),
            ("cruise_mps", c.speed.cruise_mps),
            ("accel_mps2", c.speed.accel_mps2),
            ("creep_mps", c.speed.creep_mps),
            ("lag_s", c.speed.lag_s),
        ] {
            m.insert(key.into(), value.to_string());
        }
        m.insert("law".into(), c.law.name().into());
        if let Law::Curve(f) = &c.law {
            for (key, value) in [
                ("k_lateral_per_m", f.k_lateral_per_m),
                ("k_heading_per_m", f.k_heading_per_m),
                ("trim_per_m", f.trim_per_m),
                ("predict_s", f.predict_s),
                ("max_lateral_mps2", f.max_lateral_mps2),
                ("wheelbase_m", f.wheelbase_m),
                ("max_steer_deg", f.max_steer_deg),
                ("camera_ahead_m", f.camera_ahead_m),
            ] {
                m.insert(key.into(), value.to_string());
            }
        }
        m.insert("throttle_forward".into(), c.throttle.forward.to_string());
        m.insert("throttle_reverse".into(), c.throttle.reverse.to_string());
        m
    }
}

/// Channel ids of the topics.
struct Topics {
    image: u16,
    pose: u16,
    tf: u16,
    truth: u16,
    path: u16,
    log: u16,
    relative: u16,
    absolute: u16,
    command: u16,
    input: u16,
}

/// An open log.
pub struct LogWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Topics,
    file: PathBuf,
    /// Its partial file, put in its place when the log is finished.
    pending: Pending,
    mm_per_px: f64,
    sequence: u32,
    last_flush: Instant,
    last_mode: Option<Mode>,
    last_time_ns: u64,
    buffer: Vec<u8>,
    /// `/run/job`, added with the first job (only `run` writes them).
    job_channel: Option<u16>,
}

impl LogWriter {
    /// Starts `file` (as its partial file until [`LogWriter::finish`]; see `output_file`)
    /// and writes the run's description and the attachments, ahead of any chunk (so that
    /// a log cut short still has them).
    pub fn create(
        file: &Path,
        overwrite: Overwrite,
        info: &RunInfo,
        attachments: &[(String, Vec<u8>)],
    ) -> Result<LogWriter> {
        let (out, pending) = output_file::create(file, "log", overwrite, Unfinished::Kept)?;
        let name = pending.partial().display().to_string();
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!("groundtrack ", env!("CARGO_PKG_VERSION")))
            // Chunks end on the clock (`FLUSH_EVERY`), or at 8 MB.
            .chunk_size(Some(8 << 20));
        let mut mcap = options
            .create(BufWriter::new(out))
            .with_context(|| format!("starting the log {name}"))?;
        mcap.write_metadata(&Metadata {
            name: "groundtrack".into(),
            metadata: info.to_metadata(),
        })
        .with_context(|| format!("writing the log {name}"))?;
        for (attachment, data) in attachments {
            mcap.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: attachment.clone(),
                media_type: "application/octet-stream".into(),
                data: data.into(),
            })
            .with_context(|| format!("writing the log {name}"))?;
        }
        let topics = Topics::add(&mut mcap).with_context(|| format!("writing the log {name}"))?;
        Ok(LogWriter {
            mcap,
            topics,
            file: file.to_path_buf(),
            pending,
            mm_per_px: info.mm_per_px,
            sequence: 0,
            last_flush: Instant::now(),
            last_mode: None,
            last_time_ns: 0,
            buffer: Vec::new(),
            job_channel: None,
        })
    }

    /// One frame's messages.
    pub fn frame(&mut self, run: u32, r: &FrameRecord, image: Option<&Frame>) -> Result<()> {
        let t = r.timestamp_ns;
        self.last_time_ns = t;
        let stamp = timestamp(t);
        if let Some(f) = image {
            let msg = RawImage {
                timestamp: Some(stamp),
                frame_id: "camera".into(),
                width: f.width,
                height: f.height,
                encoding: "mono8".into(),
                step: f.stride,
                data: Bytes::copy_from_slice(&f.data),
            };
            self.proto(self.topics.image, t, &msg)?;
        }
        self.json(self.topics.input, t, &InputMsg::of(r, run))?;
        self.json(self.topics.relative, t, &RelativeMsg::of(r))?;
        self.json(self.topics.command, t, &CommandMsg::of(r))?;
        if let Some(a) = AbsoluteMsg::of(r) {
            self.json(self.topics.absolute, t, &a)?;
        }
        let world = to_world(&r.estimate, self.mm_per_px);
        let pose = pose_of(world.x_m, world.y_m, world.theta_rad);
        self.proto(
            self.topics.pose,
            t,
            &PoseInFrame {
                timestamp: Some(stamp),
                frame_id: "odom".into(),
                pose: Some(pose),
            },
        )?;
        self.proto(
            self.topics.tf,
            t,
            &FrameTransforms {
                transforms: vec![FrameTransform {
                    timestamp: Some(stamp),
                    parent_frame_id: "odom".into(),
                    child_frame_id: "base_link".into(),
                    translation: pose.position,
                    rotation: pose.orientation,
                }],
            },
        )?;
        if let Some(truth) = &r.truth {
            let Pose2 {
                x_m,
                y_m,
                theta_rad,
            } = truth.camera;
            self.proto(
                self.topics.truth,
                t,
                &PoseInFrame {
                    timestamp: Some(stamp),
                    frame_id: "world".into(),
                    pose: Some(pose_of(x_m, y_m, theta_rad)),
                },
            )?;
        }
        if self.last_mode != Some(r.mode) {
            self.last_mode = Some(r.mode);
            self.line(t, 2, &format!("mode {:?}", r.mode))?;
        }
        if let Some(reason) = r.decision.stopped {
            self.line(t, 3, &format!("stopped: {reason}"))?;
        }
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.last_flush = Instant::now();
            self.mcap
                .flush()
                .with_context(|| format!("writing the log {}", self.file.display()))?;
        }
        Ok(())
    }

    /// The taught path, in the odometry frame.
    pub fn path(&mut self, poses: &[ImagePose]) -> Result<()> {
        let poses = poses
            .iter()
            .map(|p| {
                let w = to_world(p, self.mm_per_px);
                pose_of(w.x_m, w.y_m, w.theta_rad)
            })
            .collect();
        let t = self.last_time_ns;
        let msg = PosesInFrame {
            timestamp: Some(timestamp(t)),
            frame_id: "odom".into(),
            poses,
        };
        self.proto(self.topics.path, t, &msg)
    }

    /// Finishes the file (the summary and its indexes) and puts it in its place; the
    /// messages written.
    pub fn finish(mut self) -> Result<u64> {
        let name = self.file.display().to_string();
        self.mcap
            .finish()
            .with_context(|| format!("finishing the log {name}"))?;
        let out = self
            .mcap
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("finishing the log {name}"))?;
        self.pending.commit(out)?;
        Ok(u64::from(self.sequence))
    }

    /// A job of a session, as it begins (at the time of the last frame logged).
    pub fn job(&mut self, job: &JobMsg) -> Result<()> {
        let channel = match self.job_channel {
            Some(id) => id,
            None => {
                let (name, text) = SCHEMAS[4];
                let add = |mcap: &mut mcap::Writer<BufWriter<File>>| {
                    let id = mcap.add_schema(name, "jsonschema", text.as_bytes())?;
                    mcap.add_channel(id, "/run/job", "json", &BTreeMap::new())
                };
                let id = add(&mut self.mcap)
                    .with_context(|| format!("writing the log {}", self.file.display()))?;
                *self.job_channel.insert(id)
            }
        };
        self.json(channel, self.last_time_ns, job)
    }

    /// A diagnostic message on `/log`, at the time of the last frame logged.
    pub fn message(&mut self, level: i32, message: &str) -> Result<()> {
        self.line(self.last_time_ns, level, message)
    }

    fn line(&mut self, t: u64, level: i32, message: &str) -> Result<()> {
        let msg = Log {
            timestamp: Some(timestamp(t)),
            level,
            message: message.into(),
            name: "groundtrack".into(),
            file: String::new(),
            line: 0,
        };
        self.proto(self.topics.log, t, &msg)
    }

    fn proto<T: Encode>(&mut self, channel: u16, t: u64, msg: &T) -> Result<()>
    where
        T::Error: Send + Sync + 'static,
    {
        self.buffer.clear();
        msg.encode(&mut self.buffer)
            .with_context(|| format!("encoding a message for {}", self.file.display()))?;
        self.write(channel, t)
    }

    fn json<T: Serialize>(&mut self, channel: u16, t: u64, msg: &T) -> Result<()> {
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, msg)?;
        self.write(channel, t)
    }

    fn write(&mut self, channel: u16, t: u64) -> Result<()> {
        self.sequence += 1;
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.mcap
            .write_to_known_channel(&header, &self.buffer)
            .with_context(|| format!("writing the log {}", self.file.display()))
    }
}

impl Topics {
    fn add(mcap: &mut mcap::Writer<BufWriter<File>>) -> mcap::McapResult<Topics> {
        let none = BTreeMap::new();
        let mut proto = |topic: &str, schema: Option<foxglove::Schema>| -> mcap::McapResult<u16> {
            let id = match schema {
                Some(s) => mcap.add_schema(&s.name, &s.encoding, &s.data)?,
                None => 0,
            };
            mcap.add_channel(id, topic, "protobuf", &none)
        };
        let image = proto("/camera/image", RawImage::get_schema())?;
        let pose = proto("/pose", PoseInFrame::get_schema())?;
        let tf = proto("/tf", FrameTransforms::get_schema())?;
        let truth = proto("/truth/pose", PoseInFrame::get_schema())?;
        let path = proto("/path/taught", PosesInFrame::get_schema())?;
        let log = proto("/log", Log::get_schema())?;
        let mut json = |topic: &str, schema: usize| -> mcap::McapResult<u16> {
            let (name, text) = SCHEMAS[schema];
            let id = mcap.add_schema(name, "jsonschema", text.as_bytes())?;
            mcap.add_channel(id, topic, "json", &none)
        };
        Ok(Topics {
            image,
            pose,
            tf,
            truth,
            path,
            log,
            relative: json("/search/relative", 0)?,
            absolute: json("/search/absolute", 1)?,
            command: json("/control/command", 2)?,
            input: json("/vehicle/input", 3)?,
        })
    }
}

fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn pose_of(x_m: f64, y_m: f64, theta_rad: f64) -> Pose {
    let (s, c) = (theta_rad / 2.0).sin_cos();
    Pose {
        position: Some(Vector3 {
            x: x_m,
            y: y_m,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }),
    }
}
