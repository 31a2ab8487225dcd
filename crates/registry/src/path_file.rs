//! The path file: written append-only while teaching, one checked record per registered
//! image, so that a crash or a power loss loses at most the record being written.
//!
//! Layout (little-endian):
//!
//! ```text
//! header   "GTPATH\r\n"  u16 version  u32 text length  text  u32 CRC-32 of all before
//!          text: "key=value" lines: width, height, mm_per_px, interval_m, step_rad
//! record   u8 kind  u32 payload length  payload  u32 CRC-32 of kind, length and payload
//!          kind 1 image: x_px, y_px, theta_rad (f64) and 44 × 44 illuminances (1960 bytes)
//!          kind 2 goal:  x_px, y_px, theta_rad (f64), where STOP was pressed
//!          kind 3 named: u8 name length, the name, then the body of that name's kind:
//!            "experience": u32 image, u32 session, x_px, y_px, theta_rad (f64), 44 × 44
//!            illuminances (1979 bytes in all), appended after the goal while repeating
//! ```
//!
//! Loading checks every record and stops at the first bad one, keeping every good record
//! before it and saying where the damage starts. Damage after the goal costs experiences
//! only: the path is still whole ([`Loaded::whole`]), and appending to it cuts the damage
//! off first. A named kind this build does not know refuses the file, by its name: it
//! was written by a newer build, whose records this one must neither use nor cut off. (The
//! builds before named records, path format 1 too, stop at the first experience as at a
//! record after the goal and refuse the path as damaged.)

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use groundtrack_tracker::ImagePose;
use thiserror::Error;

use crate::experience::Experience;
use crate::geometry::{IMAGE_BYTES, PATCH_PIXELS};
use crate::path::{GroundImage, PathParams, TaughtPath, check_pose};

const MAGIC: &[u8; 8] = b"GTPATH\r\n";
/// The format version this build writes and reads.
pub const VERSION: u16 = 1;
const KIND_IMAGE: u8 = 1;
const KIND_GOAL: u8 = 2;
const KIND_NAMED: u8 = 3;
/// The named kinds this build reads.
const EXPERIENCE: &str = "experience";
/// An experience's body after its name: image, session, pose and pixels.
const EXPERIENCE_BODY: usize = 4 + 4 + 24 + PATCH_PIXELS;
/// The most a named record's payload may hold (a newer kind's included).
const MAX_NAMED: usize = 1 << 16;
/// Kind, length and CRC around each record's payload.
const FRAMING: usize = 1 + 4 + 4;

/// A path file that cannot be used at all.
#[derive(Debug, Error)]
#[error("{}: {kind}", file.display())]
pub struct PathFileError {
    /// The file.
    pub file: PathBuf,
    /// What is wrong.
    pub kind: PathFileErrorKind,
}

/// What is wrong with a path file.
#[derive(Debug, Error)]
pub enum PathFileErrorKind {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A device, a directory or a FIFO where a path file belongs.
    #[error("not a regular file")]
    NotAFile,
    /// More than any path file holds.
    #[error("{0} bytes, more than a path file's {MAX_BYTES}")]
    TooBig(u64),
    /// The file does not start as a path file does.
    #[error("not a groundtrack path file")]
    NotAPath,
    /// Written by another version of the format.
    #[error("path file version {0}, this build reads version {VERSION}")]
    Version(u16),
    /// The header is cut short, fails its check or lacks a parameter.
    #[error("bad header: {0}")]
    Header(String),
    /// A record of a kind a newer build writes.
    #[error(
        "record at byte {offset} is a '{name}', a kind this build does not read (it reads \
         image, goal and experience records): a newer groundtrack wrote it"
    )]
    NewerKind {
        /// The kind's name, as the record gives it (lossy UTF-8, at most 64 characters).
        name: String,
        /// Where the record starts.
        offset: u64,
    },
}

/// Where a damaged file stops being readable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset of the first bad record.
    pub offset: u64,
    /// What is wrong with it.
    pub what: String,
}

/// A loaded path, with the damage found, if any (its good records are all in `path`).
#[derive(Debug)]
pub struct Loaded {
    /// Every good record.
    pub path: TaughtPath,
    /// The first bad record, if the file is damaged.
    pub damage: Option<Damage>,
    /// Where the good records end: the file's length, or the damage's offset.
    pub good_bytes: u64,
    /// Experience records read (the path keeps the newest of them).
    pub experience_records: usize,
}

impl Loaded {
    /// Whether the path is all there: sound, or damaged only after its goal (where
    /// experiences are appended: a crash while appending one loses that one).
    pub fn whole(&self) -> bool {
        self.damage.is_none() || self.path.has_goal()
    }

    /// The damage as a one-line message naming the file, if any.
    pub fn damage_message(&self, file: &Path) -> Option<String> {
        self.damage.as_ref().map(|d| {
            format!(
                "{}: bad record at byte {}: {}; kept the {} good images before it",
                file.display(),
                d.offset,
                d.what,
                self.path.len()
            )
        })
    }
}

/// Writes a path file as the path is taught.
#[derive(Debug)]
pub struct PathWriter {
    file: PathBuf,
    out: BufWriter<File>,
    sync: bool,
    record: Vec<u8>,
}

impl PathWriter {
    /// Creates (or truncates) `file` and writes the header. Each record is then written
    /// and flushed to the disk (`sync_data`) as it comes.
    pub fn create(file: &Path, params: &PathParams) -> Result<PathWriter, PathFileError> {
        PathWriter::open(
            file,
            params,
            File::options().write(true).create(true).truncate(true),
        )
    }

    /// As [`PathWriter::create`], but fails if `file` exists: a path kept is never
    /// overwritten.
    pub fn create_new(file: &Path, params: &PathParams) -> Result<PathWriter, PathFileError> {
        PathWriter::open(file, params, File::options().write(true).create_new(true))
    }

    fn open(
        file: &Path,
        params: &PathParams,
        options: &std::fs::OpenOptions,
    ) -> Result<PathWriter, PathFileError> {
        let opened = options
            .open(file)
            .map_err(|e| error(file, PathFileErrorKind::Io(e)))?;
        PathWriter::new(opened, file, params)
    }

    /// Writes the path into `out`, a file opened for writing by the caller (who may name it
    /// otherwise in the end: `file` is the name its errors give), starting with the header.
    pub fn new(out: File, file: &Path, params: &PathParams) -> Result<PathWriter, PathFileError> {
        let fail = |e: std::io::Error| error(file, PathFileErrorKind::Io(e));
        let mut out = BufWriter::new(out);
        out.write_all(&header_bytes(params)).map_err(fail)?;
        let mut writer = PathWriter {
            file: file.to_path_buf(),
            out,
            sync: true,
            record: Vec::with_capacity(IMAGE_BYTES + FRAMING),
        };
        writer.flush()?;
        Ok(writer)
    }

    /// Whether each record waits for the disk (the default); off for bulk writes, where
    /// only a crash of this process, not of the machine, is survived.
    pub fn set_sync(&mut self, sync: bool) {
        self.sync = sync;
    }

    /// Appends one registered image.
    pub fn append(&mut self, image: &GroundImage) -> Result<(), PathFileError> {
        self.write_record(KIND_IMAGE, &[&pose_bytes(&image.pose), &image.pixels])
    }

    /// Opens the path file `file`, whose good records end at `good_bytes` (see
    /// [`Loaded::good_bytes`]), to append experiences: anything after the good records (a
    /// record cut short by a crash) is cut off first.
    pub fn append_to(file: &Path, good_bytes: u64) -> Result<PathWriter, PathFileError> {
        let fail = |e: std::io::Error| error(file, PathFileErrorKind::Io(e));
        let mut opened = File::options().write(true).open(file).map_err(fail)?;
        if opened.metadata().map_err(fail)?.len() > good_bytes {
            opened.set_len(good_bytes).map_err(fail)?;
        }
        std::io::Seek::seek(&mut opened, std::io::SeekFrom::Start(good_bytes)).map_err(fail)?;
        Ok(PathWriter {
            file: file.to_path_buf(),
            out: BufWriter::new(opened),
            sync: true,
            record: Vec::with_capacity(EXPERIENCE_BODY + 16 + FRAMING),
        })
    }

    /// Sets the file's modified time (a path file keeps its teaching's: learning appends
    /// to it, and the paths are listed and chosen by when they were taught).
    pub fn set_modified(&self, time: std::time::SystemTime) -> Result<(), PathFileError> {
        let file = self.out.get_ref();
        file.set_modified(time)
            .map_err(|e| error(&self.file, PathFileErrorKind::Io(e)))
    }

    /// Appends an experience (after the goal, while repeating).
    pub fn append_experience(&mut self, e: &Experience) -> Result<(), PathFileError> {
        let name = [EXPERIENCE.len() as u8];
        self.write_record(
            KIND_NAMED,
            &[
                &name,
                EXPERIENCE.as_bytes(),
                &e.image.to_le_bytes(),
                &e.session.to_le_bytes(),
                &pose_bytes(&e.pose),
                &e.pixels,
            ],
        )
    }

    /// Appends the goal (where STOP was pressed) and flushes; gives back the file, all
    /// written.
    pub fn finish(mut self, goal: &ImagePose) -> Result<File, PathFileError> {
        self.write_record(KIND_GOAL, &[&pose_bytes(goal)])?;
        let file = self.file;
        self.out
            .into_inner()
            .map_err(|e| error(&file, PathFileErrorKind::Io(e.into_error())))
    }

    /// Writes one record whose payload is `parts` one after the other.
    fn write_record(&mut self, kind: u8, parts: &[&[u8]]) -> Result<(), PathFileError> {
        let len: usize = parts.iter().map(|p| p.len()).sum();
        self.record.clear();
        self.record.push(kind);
        self.record.extend_from_slice(&(len as u32).to_le_bytes());
        for part in parts {
            self.record.extend_from_slice(part);
        }
        let crc = crc32fast::hash(&self.record);
        self.record.extend_from_slice(&crc.to_le_bytes());
        let result = self.out.write_all(&self.record);
        result.map_err(|e| error(&self.file, PathFileErrorKind::Io(e)))?;
        self.flush()
    }

    fn flush(&mut self) -> Result<(), PathFileError> {
        let result = self.out.flush().and_then(|()| {
            if self.sync {
                self.out.get_ref().sync_data()
            } else {
                Ok(())
            }
        });
        result.map_err(|e| error(&self.file, PathFileErrorKind::Io(e)))
    }
}

/// Writes all of `path` into `out` (a file opened for writing by the caller; `file` is the
/// name its errors give): the header, the images, the goal and the experiences kept,
/// unsynced (the caller syncs and puts it in place). `path` must have its goal.
pub fn write_whole(out: File, file: &Path, path: &TaughtPath) -> Result<File, PathFileError> {
    let mut writer = PathWriter::new(out, file, path.params())?;
    writer.set_sync(false);
    for i in 0..path.len() {
        writer.append(&GroundImage {
            pose: path.poses()[i],
            pixels: *path.pixels(i),
        })?;
    }
    let goal = path.goal().unwrap_or_default();
    writer.write_record(KIND_GOAL, &[&pose_bytes(&goal)])?;
    for e in path.experiences().all() {
        writer.append_experience(e)?;
    }
    writer.flush()?;
    let file = writer.file;
    writer
        .out
        .into_inner()
        .map_err(|e| error(&file, PathFileErrorKind::Io(e.into_error())))
}

/// A path file can be at most this big: a million images, 50 km.
pub const MAX_BYTES: u64 = 1 << 31;

/// Loads `file`, a regular file of at most [`MAX_BYTES`]: the header must be sound;
/// records are read up to the first bad one.
pub fn load(file: &Path) -> Result<Loaded, PathFileError> {
    let fail = |kind| error(file, kind);
    // Looked at before it is opened: opening a FIFO waits for a writer.
    let kind = std::fs::metadata(file).map_err(|e| fail(PathFileErrorKind::Io(e)))?;
    if !kind.is_file() {
        return Err(fail(PathFileErrorKind::NotAFile));
    }
    let mut opened = File::open(file).map_err(|e| fail(PathFileErrorKind::Io(e)))?;
    let meta = opened
        .metadata()
        .map_err(|e| fail(PathFileErrorKind::Io(e)))?;
    if !meta.is_file() {
        return Err(fail(PathFileErrorKind::NotAFile));
    }
    if meta.len() > MAX_BYTES {
        return Err(fail(PathFileErrorKind::TooBig(meta.len())));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    (&mut opened)
        .take(MAX_BYTES)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(PathFileErrorKind::Io(e)))?;
    parse(&bytes).map_err(fail)
}

/// [`load`] on bytes in memory.
pub fn parse(bytes: &[u8]) -> Result<Loaded, PathFileErrorKind> {
    let (params, mut at) = parse_header(bytes)?;
    let mut path = TaughtPath::new(params.clone());
    let records = (bytes.len().saturating_sub(at) / (IMAGE_BYTES + FRAMING)) + 1;
    path.reserve(records);
    let mut damage = None;
    let mut experience_records = 0;
    // The pose of the record before (image or goal), for the path's own sense.
    let mut last: Option<(u8, ImagePose)> = None;
    while at < bytes.len() {
        let record = parse_record(&bytes[at..]).and_then(|(kind, payload)| {
            if kind == KIND_NAMED {
                return Ok((kind, payload));
            }
            check_record_pose(kind, payload)
                .and_then(|()| check_step(last.as_ref(), kind, payload, &params))
                .map(|()| (kind, payload))
        });
        let (kind, payload) = match record {
            Ok(record) => record,
            Err(what) => {
                damage = Some(Damage {
                    offset: at as u64,
                    what,
                });
                break;
            }
        };
        let read = match (kind, payload.len()) {
            (KIND_IMAGE, IMAGE_BYTES) => {
                let mut pixels = [0u8; PATCH_PIXELS];
                pixels.copy_from_slice(&payload[24..]);
                path.push(&GroundImage {
                    pose: read_pose(payload),
                    pixels,
                });
                last = Some((kind, read_pose(payload)));
                Ok(())
            }
            (KIND_GOAL, 24) => {
                path.set_goal(read_pose(payload));
                last = Some((kind, read_pose(payload)));
                Ok(())
            }
            (KIND_NAMED, _) => match named(payload) {
                Ok((EXPERIENCE, body)) => {
                    experience_records += 1;
                    read_experience(body, &mut path)
                }
                Ok((name, _)) => {
                    return Err(PathFileErrorKind::NewerKind {
                        name: name.chars().take(64).collect(),
                        offset: at as u64,
                    });
                }
                Err(what) => Err(what),
            },
            (kind, len) => Err(format!(
                "record of kind {kind} and {len} bytes is not one this build writes"
            )),
        };
        if let Err(what) = read {
            damage = Some(Damage {
                offset: at as u64,
                what,
            });
            break;
        }
        at += FRAMING + payload.len();
    }
    let good_bytes = damage.as_ref().map_or(bytes.len() as u64, |d| d.offset);
    Ok(Loaded {
        path,
        damage,
        good_bytes,
        experience_records,
    })
}

/// A named record's name and body.
fn named(payload: &[u8]) -> Result<(&str, &[u8]), String> {
    let (&len, rest) = payload
        .split_first()
        .ok_or("a named record without a name")?;
    let len = usize::from(len);
    if rest.len() < len {
        return Err(format!("a name of {len} bytes in {} bytes", rest.len()));
    }
    let name = std::str::from_utf8(&rest[..len]).map_err(|_| "a name that is not text")?;
    Ok((name, &rest[len..]))
}

/// An experience's body, checked against `path` (it must follow the goal and be of one of
/// its images, near it) and added to it.
fn read_experience(body: &[u8], path: &mut TaughtPath) -> Result<(), String> {
    if body.len() != EXPERIENCE_BODY {
        return Err(format!(
            "an experience of {} bytes, not {EXPERIENCE_BODY}",
            body.len()
        ));
    }
    if !path.has_goal() {
        return Err("an experience before the goal (the path was not all taught)".into());
    }
    let image = u32_at(body, 0);
    let session = u32_at(body, 4);
    let pose = read_pose(&body[8..]);
    check_pose(&pose)?;
    let Some(registered) = path.poses().get(image as usize) else {
        return Err(format!(
            "an experience of image {image}, of a path of {} images",
            path.len()
        ));
    };
    let off_px = (pose.x_px - registered.x_px).hypot(pose.y_px - registered.y_px);
    let limit_px = MAX_STEP_INTERVALS * path.params().interval_px();
    if off_px > limit_px {
        return Err(format!(
            "an experience {:.0} mm from its image {image}, more than {MAX_STEP_INTERVALS} \
             registration intervals",
            off_px * path.params().mm_per_px
        ));
    }
    let mut pixels = [0u8; PATCH_PIXELS];
    pixels.copy_from_slice(&body[32..]);
    path.experiences_mut().add(Experience {
        image,
        session,
        pose,
        pixels,
    });
    Ok(())
}

fn error(file: &Path, kind: PathFileErrorKind) -> PathFileError {
    PathFileError {
        file: file.to_path_buf(),
        kind,
    }
}

fn header_bytes(params: &PathParams) -> Vec<u8> {
    let mut text = String::new();
    let _ = writeln!(text, "width={}", params.width);
    let _ = writeln!(text, "height={}", params.height);
    let _ = writeln!(text, "mm_per_px={}", params.mm_per_px);
    let _ = writeln!(text, "interval_m={}", params.interval_m);
    let _ = writeln!(text, "step_rad={}", params.step_rad);
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// The header's parameters and the offset of the first record.
fn parse_header(bytes: &[u8]) -> Result<(PathParams, usize), PathFileErrorKind> {
    let bad = |what: &str| PathFileErrorKind::Header(what.to_string());
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(PathFileErrorKind::NotAPath);
    }
    let fixed = MAGIC.len() + 2 + 4;
    if bytes.len() < fixed {
        return Err(bad("cut short"));
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if version != VERSION {
        return Err(PathFileErrorKind::Version(version));
    }
    let text_len = u32_at(bytes, 10) as usize;
    let end = fixed + text_len;
    if bytes.len() < end + 4 {
        return Err(bad("cut short"));
    }
    if crc32fast::hash(&bytes[..end]) != u32_at(bytes, end) {
        return Err(bad("checksum does not match"));
    }
    let text = std::str::from_utf8(&bytes[fixed..end]).map_err(|_| bad("not text"))?;
    let value = |key: &str| -> Result<&str, PathFileErrorKind> {
        text.lines()
            .find_map(|line| line.strip_prefix(key)?.strip_prefix('='))
            .map(str::trim)
            .ok_or_else(|| PathFileErrorKind::Header(format!("no {key}")))
    };
    let side = |key: &str| -> Result<u32, PathFileErrorKind> {
        let v = value(key)?;
        v.parse()
            .map_err(|_| PathFileErrorKind::Header(format!("{key} '{v}': expected pixels")))
    };
    let real = |key: &str| -> Result<f64, PathFileErrorKind> {
        let v = value(key)?;
        v.parse()
            .map_err(|_| PathFileErrorKind::Header(format!("{key} '{v}': expected a number")))
    };
    let params = PathParams {
        width: side("width")?,
        height: side("height")?,
        mm_per_px: real("mm_per_px")?,
        interval_m: real("interval_m")?,
        step_rad: real("step_rad")?,
    };
    params.check().map_err(PathFileErrorKind::Header)?;
    Ok((params, end + 4))
}

/// One record's kind and payload, checked; the reason when it is not sound.
fn parse_record(bytes: &[u8]) -> Result<(u8, &[u8]), String> {
    if bytes.len() < FRAMING {
        return Err(format!("cut short ({} bytes left)", bytes.len()));
    }
    let len = u32_at(bytes, 1) as usize;
    let most = if bytes[0] == KIND_NAMED {
        MAX_NAMED
    } else {
        IMAGE_BYTES
    };
    if len > most {
        return Err(format!("length {len} is more than any record's"));
    }
    if bytes.len() < FRAMING + len {
        return Err(format!(
            "cut short ({} of {} bytes)",
            bytes.len(),
            FRAMING + len
        ));
    }
    if crc32fast::hash(&bytes[..5 + len]) != u32_at(bytes, 5 + len) {
        return Err("checksum does not match".to_string());
    }
    Ok((bytes[0], &bytes[5..5 + len]))
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn pose_bytes(pose: &ImagePose) -> [u8; 24] {
    let mut out = [0u8; 24];
    for (chunk, v) in out
        .chunks_exact_mut(8)
        .zip([pose.x_px, pose.y_px, pose.theta_rad])
    {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// The pose of a record that holds one, checked.
fn check_record_pose(kind: u8, payload: &[u8]) -> Result<(), String> {
    match kind {
        KIND_IMAGE | KIND_GOAL if payload.len() >= 24 => check_pose(&read_pose(payload)),
        _ => Ok(()),
    }
}

/// Images may be at most this many registration intervals apart (teaching registers one
/// each interval; frames lost and predicted over stretch a step by a few frames' motion).
pub const MAX_STEP_INTERVALS: f64 = 4.0;

/// The most the heading may turn from one image to the next, radians: 0.5 over at most
/// four intervals (20 cm) is a turning radius of 0.4 m, tighter than the vehicles this
/// is for turn.
pub const MAX_TURN_RAD: f64 = 0.5;

/// Whether the record `kind` (its `payload`) may follow `last` in a path taught with
/// `params`: nothing follows the goal, and no image (nor the goal) is further from the one
/// before, or turned more, than a vehicle teaching it can have moved.
fn check_step(
    last: Option<&(u8, ImagePose)>,
    kind: u8,
    payload: &[u8],
    params: &PathParams,
) -> Result<(), String> {
    let Some((last_kind, before)) = last else {
        return Ok(());
    };
    if *last_kind == KIND_GOAL {
        return Err("a record after the goal (the goal ends a path)".into());
    }
    if !matches!(kind, KIND_IMAGE | KIND_GOAL) || payload.len() < 24 {
        return Ok(());
    }
    let pose = read_pose(payload);
    let step_px = (pose.x_px - before.x_px).hypot(pose.y_px - before.y_px);
    let limit_px = MAX_STEP_INTERVALS * params.interval_px();
    if step_px > limit_px {
        return Err(format!(
            "{:.0} mm from the image before, more than {MAX_STEP_INTERVALS} registration \
             intervals ({:.0} mm)",
            step_px * params.mm_per_px,
            limit_px * params.mm_per_px
        ));
    }
    let turn = (pose.theta_rad - before.theta_rad)
        .sin()
        .atan2((pose.theta_rad - before.theta_rad).cos());
    if turn.abs() > MAX_TURN_RAD {
        return Err(format!(
            "turned {:.1}° from the image before, more than the {:.1}° a vehicle can",
            turn.abs().to_degrees(),
            MAX_TURN_RAD.to_degrees()
        ));
    }
    Ok(())
}

fn read_pose(payload: &[u8]) -> ImagePose {
    let f = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&payload[8 * i..8 * i + 8]);
        f64::from_le_bytes(b)
    };
    ImagePose {
        x_px: f(0),
        y_px: f(1),
        theta_rad: f(2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_path(n: usize) -> (PathParams, Vec<GroundImage>, ImagePose) {
        let params = PathParams::new(512, 480, 0.390625);
        let images = (0..n)
            .map(|i| GroundImage {
                pose: ImagePose {
                    x_px: -128.0 * i as f64,
                    y_px: 0.5 * i as f64,
                    theta_rad: 0.001 * i as f64,
                },
                pixels: std::array::from_fn(|k| (k * 7 + i) as u8),
            })
            .collect();
        let goal = ImagePose {
            x_px: -128.0 * n as f64,
            ..ImagePose::default()
        };
        (params, images, goal)
    }

    fn write(file: &Path, n: usize, finish: bool) -> Vec<GroundImage> {
        let (params, images, goal) = sample_path(n);
        let mut w = PathWriter::create(file, &params).unwrap();
        w.set_sync(false);
        for im in &images {
            w.append(im).unwrap();
        }
        if finish {
            w.finish(&goal).unwrap();
        }
        images
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!(
            "groundtrack-pathfile-{name}-{}",
            std::process::id()
        ))
    }

    #[test]
    fn a_well_formed_but_impossible_path_is_damaged_where_it_stops_making_sense() {
        let (params, images, goal) = sample_path(5);
        let record = (IMAGE_BYTES + FRAMING) as u64;
        let header = header_bytes(&params).len() as u64;
        let damaged = |edit: &dyn Fn(&mut Vec<GroundImage>), after_goal: bool| {
            let file = temp("impossible");
            let mut images = images.clone();
            edit(&mut images);
            let mut w = PathWriter::create(&file, &params).unwrap();
            w.set_sync(false);
            for im in &images {
                w.append(im).unwrap();
            }
            let mut out = w.finish(&goal).unwrap();
            if after_goal {
                // One more image after the goal, framed as the writer frames it.
                let mut record = vec![KIND_IMAGE];
                let payload = [&pose_bytes(&goal)[..], &images[0].pixels[..]].concat();
                record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
                record.extend_from_slice(&payload);
                let crc = crc32fast::hash(&record);
                record.extend_from_slice(&crc.to_le_bytes());
                out.write_all(&record).unwrap();
            }
            drop(out);
            let loaded = load(&file).unwrap();
            let _ = std::fs::remove_file(&file);
            loaded.damage.expect("damaged")
        };
        // The third image a kilometre on.
        let jump = damaged(&|im| im[2].pose.x_px -= 2.56e6, false);
        assert_eq!(jump.offset, header + 2 * record);
        assert!(
            jump.what.contains("more than 4 registration intervals"),
            "{}",
            jump.what
        );
        // The fourth turned by 90°.
        let turn = damaged(&|im| im[3].pose.theta_rad += 1.5, false);
        assert_eq!(turn.offset, header + 3 * record);
        assert!(turn.what.starts_with("turned 86.0°"), "{}", turn.what);
        // Headings wrap: -179° follows 179° as a turn of 2°.
        let (mut a, mut b) = (images[0].pose, images[1].clone());
        a.theta_rad = 179f64.to_radians();
        b.pose.theta_rad = -179f64.to_radians();
        let payload = [&pose_bytes(&b.pose)[..], &b.pixels[..]].concat();
        assert!(check_step(Some(&(KIND_IMAGE, a)), KIND_IMAGE, &payload, &params).is_ok());
        // A record after the goal.
        let after = damaged(&|_| {}, true);
        assert_eq!(after.offset, header + 5 * record + (24 + FRAMING) as u64);
        assert!(
            after.what.starts_with("a record after the goal"),
            "{}",
            after.what
        );
    }

    #[test]
    fn round_trip() {
        let file = temp("round");
        let images = write(&file, 20, true);
        let loaded = load(&file).unwrap();
        assert!(loaded.damage.is_none());
        let path = loaded.path;
        assert_eq!(path.len(), 20);
        assert!(path.has_goal());
        assert_eq!(path.params(), &PathParams::new(512, 480, 0.390625));
        for (i, im) in images.iter().enumerate() {
            assert_eq!(path.poses()[i], im.pose);
            assert_eq!(path.pixels(i), &im.pixels);
        }
        let size = std::fs::metadata(&file).unwrap().len() as usize;
        let header = header_bytes(&PathParams::new(512, 480, 0.390625)).len();
        assert_eq!(size, header + 20 * (IMAGE_BYTES + FRAMING) + 24 + FRAMING);
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn damage_keeps_the_good_records_and_says_where() {
        let file = temp("damage");
        write(&file, 10, true);
        let bytes = std::fs::read(&file).unwrap();
        let header = header_bytes(&PathParams::new(512, 480, 0.390625)).len();
        let record = IMAGE_BYTES + FRAMING;
        // A flipped byte in image 6's pixels.
        let mut flipped = bytes.clone();
        flipped[header + 6 * record + 100] ^= 0x40;
        let loaded = parse(&flipped).unwrap();
        assert_eq!(loaded.path.len(), 6);
        assert_eq!(
            loaded.damage.as_ref().unwrap().offset,
            (header + 6 * record) as u64
        );
        let message = loaded.damage_message(Path::new("taught.path")).unwrap();
        assert!(
            message.starts_with("taught.path: bad record at byte"),
            "{message}"
        );
        // Cut in the middle of image 4 (a crash while writing it).
        let cut = parse(&bytes[..header + 4 * record + 700]).unwrap();
        assert_eq!(cut.path.len(), 4);
        assert!(!cut.path.has_goal());
        assert!(cut.damage.unwrap().what.contains("cut short"));
        // Every possible truncation loads without panicking and keeps whole records.
        for end in (0..bytes.len()).step_by(97) {
            if let Ok(l) = parse(&bytes[..end]) {
                assert_eq!(l.path.len(), (end - header) / record);
            }
        }
        // A damaged header is an error, not an empty path.
        let mut bad_header = bytes.clone();
        bad_header[20] ^= 1;
        assert!(matches!(
            parse(&bad_header),
            Err(PathFileErrorKind::Header(_))
        ));
        assert!(matches!(
            parse(b"PNG...."),
            Err(PathFileErrorKind::NotAPath)
        ));
        let mut other_version = bytes;
        other_version[8] = 9;
        assert!(matches!(
            parse(&other_version),
            Err(PathFileErrorKind::Version(9))
        ));
        // A header sound in form but absurd in value: each named, with its range.
        for (params, expected) in [
            (
                PathParams::new(1 << 20, 480, 0.390625),
                "width 1048576: expected 64 to 4096",
            ),
            (
                PathParams::new(512, 0, 0.390625),
                "height 0: expected 64 to 4096",
            ),
            (
                PathParams::new(512, 480, 1e-300),
                "mm_per_px 1e-300: expected 0.01 to 10",
            ),
            (
                PathParams {
                    interval_m: 1e-12,
                    ..PathParams::new(512, 480, 0.390625)
                },
                "interval_m 1e-12: expected 0.001 to 1 m",
            ),
            (
                PathParams {
                    step_rad: f64::NAN,
                    ..PathParams::new(512, 480, 0.390625)
                },
                "step_rad NaN",
            ),
        ] {
            let message = parse(&header_bytes(&params)).unwrap_err().to_string();
            assert!(message.contains(expected), "{message}");
        }
        // A record whose checksum holds but whose pose is a billion kilometres off.
        let (params, mut images, _) = sample_path(3);
        images[2].pose.x_px = 1e15;
        let far = temp("far");
        let mut w = PathWriter::create(&far, &params).unwrap();
        w.set_sync(false);
        for im in &images {
            w.append(im).unwrap();
        }
        drop(w);
        let loaded = load(&far).unwrap();
        assert_eq!(loaded.path.len(), 2);
        assert!(
            loaded
                .damage
                .unwrap()
                .what
                .starts_with("pose (1000000000000000, ")
        );
        let _ = std::fs::remove_file(&far);
        let device = load(Path::new("/dev/zero")).unwrap_err().to_string();
        assert_eq!(device, "/dev/zero: not a regular file");
        let missing = load(Path::new("/nonexistent/x.path"))
            .unwrap_err()
            .to_string();
        assert!(missing.starts_with("/nonexistent/x.path: "), "{missing}");
        let _ = std::fs::remove_file(&file);
    }

    fn experience(image: u32, session: u32, images: &[GroundImage]) -> Experience {
        Experience {
            image,
            session,
            pose: ImagePose {
                y_px: images[image as usize].pose.y_px + 2.0,
                ..images[image as usize].pose
            },
            pixels: std::array::from_fn(|k| (k * 3 + session as usize) as u8),
        }
    }

    #[test]
    fn experiences_follow_the_goal_and_the_newest_are_kept() {
        let file = temp("experiences");
        let images = write(&file, 6, true);
        let taught_bytes = std::fs::metadata(&file).unwrap().len();
        // Four sessions of image 2 (two more than it keeps), one of image 5.
        let mut w = PathWriter::append_to(&file, taught_bytes).unwrap();
        w.set_sync(false);
        for session in 1..=4 {
            w.append_experience(&experience(2, session, &images))
                .unwrap();
        }
        w.append_experience(&experience(5, 1, &images)).unwrap();
        drop(w);
        let size = std::fs::metadata(&file).unwrap().len();
        let record = (1 + EXPERIENCE.len() + EXPERIENCE_BODY + FRAMING) as u64;
        assert_eq!((record, size - taught_bytes), (1988, 5 * record));
        let loaded = load(&file).unwrap();
        assert!(loaded.damage.is_none());
        let path = loaded.path;
        assert_eq!(path.len(), 6);
        let mut sessions: Vec<u32> = path.experiences().of(2).map(|e| e.session).collect();
        sessions.sort();
        assert_eq!(sessions, [3, 4], "the newest two");
        assert_eq!(path.experiences().count(5), 1);
        assert_eq!(path.experiences().total(), 3);
        let e = path.experiences().of(5).next().unwrap();
        assert_eq!(e, &experience(5, 1, &images));
        // The next repeat keeps its experiences as session 5.
        assert_eq!(path.experiences().session(), 5);
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn a_crash_while_appending_loses_that_experience_only_and_the_next_repeat_cuts_it_off() {
        let file = temp("crash");
        let images = write(&file, 4, true);
        let taught_bytes = std::fs::metadata(&file).unwrap().len();
        let mut w = PathWriter::append_to(&file, taught_bytes).unwrap();
        w.append_experience(&experience(1, 1, &images)).unwrap();
        w.append_experience(&experience(2, 1, &images)).unwrap();
        drop(w);
        // Killed 700 bytes into the second.
        let whole = std::fs::metadata(&file).unwrap().len();
        let cut = whole - 1988 + 700;
        std::fs::OpenOptions::new()
            .write(true)
            .open(&file)
            .unwrap()
            .set_len(cut)
            .unwrap();
        let loaded = load(&file).unwrap();
        assert!(loaded.whole(), "{:?}", loaded.damage);
        assert_eq!(loaded.path.experiences().total(), 1);
        assert_eq!(loaded.good_bytes, whole - 1988);
        assert!(loaded.damage.as_ref().unwrap().what.contains("cut short"));
        // The next repeat appends after the good records: the file is sound again.
        let mut w = PathWriter::append_to(&file, loaded.good_bytes).unwrap();
        w.append_experience(&experience(3, 2, &images)).unwrap();
        drop(w);
        let again = load(&file).unwrap();
        assert!(again.damage.is_none(), "{:?}", again.damage);
        assert_eq!(again.path.experiences().total(), 2);
        // Damage before the goal still refuses the path: it is not all there.
        let bytes = std::fs::read(&file).unwrap();
        let mut early = bytes.clone();
        early[header_bytes(&PathParams::new(512, 480, 0.390625)).len() + 50] ^= 1;
        assert!(!parse(&early).unwrap().whole());
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn a_kind_of_a_newer_build_refuses_the_file_by_its_name() {
        let file = temp("newer");
        let images = write(&file, 3, true);
        let taught_bytes = std::fs::metadata(&file).unwrap().len();
        let mut w = PathWriter::append_to(&file, taught_bytes).unwrap();
        w.append_experience(&experience(0, 1, &images)).unwrap();
        let name = b"landmark";
        w.write_record(KIND_NAMED, &[&[name.len() as u8], name, &[0; 40]])
            .unwrap();
        drop(w);
        let message = load(&file).unwrap_err().to_string();
        let at = taught_bytes + 1988;
        assert!(
            message.ends_with(&format!(
                "record at byte {at} is a 'landmark', a kind this build does not read (it \
                 reads image, goal and experience records): a newer groundtrack wrote it"
            )),
            "{message}"
        );
        // An experience of an image the path does not have, or far from its image, is
        // damage (the path itself whole).
        for (bad, expected) in [
            (
                experience(0, 1, &images),
                "of image 7, of a path of 3 images",
            ),
            (experience(1, 1, &images), "mm from its image 1"),
        ] {
            let mut bad = bad;
            if expected.contains("image 7") {
                bad.image = 7;
            } else {
                bad.pose.x_px += 1000.0;
            }
            write(&file, 3, true);
            let mut w = PathWriter::append_to(&file, taught_bytes).unwrap();
            w.append_experience(&bad).unwrap();
            drop(w);
            let loaded = load(&file).unwrap();
            let what = &loaded.damage.as_ref().unwrap().what;
            assert!(what.contains(expected), "{what}");
            assert!(loaded.whole());
        }
        let _ = std::fs::remove_file(&file);
    }
}
