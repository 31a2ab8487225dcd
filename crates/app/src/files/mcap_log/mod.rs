//! MCAP logs that the Foxglove app and the `mcap` tools open as they are, and reading them
//! back for replay. The real-time thread hands each frame's record (and, every Nth frame,
//! a copy of its image in a recycled buffer) to the `logger` thread through a [`LogSink`];
//! the logger writes the topics of ARCHITECTURE.md — Foxglove's well-known schemas in protobuf
//! (`/camera/image`, `/pose`, `/tf`, `/path/taught`, `/truth/pose`, `/log`), our own in
//! JSON with their JSON Schemas (`/search/relative`, `/search/absolute`,
//! `/control/command`, `/vehicle/input`) — in zstd chunks flushed about once a second.
//!
//! When the disk falls behind, images go first: live, a frame whose image finds no free
//! buffer is logged without it (counted); records are never dropped (their queue holds
//! two minutes). In lock-step the real-time thread waits for a buffer instead (the
//! clock's `take_buffer`), so a simulator log has every image and replays exactly.
//!
//! The log being written is also where diagnostic messages go (`message`, from the
//! `diagnostics` subscriber), onto `/log` among the frames.

mod messages;
mod reader;
mod records;
mod writer;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, Sender, bounded};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::Frame;

pub use messages::{AbsoluteMsg, CommandMsg, InputMsg, JobMsg, RelativeMsg};
pub use reader::{
    LogHead, LoggedFrame, LoggedOutputs, Outputs, OutputsReader, read_head, read_jobs,
    read_outputs, stream_frames,
};
pub use records::{LogFile, LogSource, Message, messages};
pub use writer::RunInfo;

use crate::clock::Clock;
use crate::files::output_file::{self, Overwrite};
use crate::priority::{BACKGROUND_NICE, lower_current_thread};
use crate::record::FrameRecord;

/// The attachment holding the camera's flat-field image (mono8, the frame's size).
pub const FLAT_FIELD: &str = "flat_field.mono8";
/// The attachment holding the path file repeated (when it was not taught in the run).
pub const TAUGHT_PATH: &str = "path.gtpath";

/// Records the logger may fall behind by: two minutes at 70 frames a second.
const RECORD_QUEUE: usize = 8192;
/// Image buffers: about a second of frames at 70 Hz (3.1 MB at 224×216, 15.7 MB at
/// 512×480), as long as an SD card's write or a slow host can hold the logger up. (A
/// quarter of a second dropped one image in a fresh-clone CI's `run` under the run_log
/// test's load.)
const IMAGE_BUFFERS: usize = 64;

/// What the real-time thread hands the logger.
#[allow(clippy::large_enum_variant)] // by value: the real-time thread must not allocate
pub enum LogItem {
    /// One frame: its record, and a copy of its image on the frames that log one.
    Frame {
        /// Which run of the pipeline (teaching 0, the repeat after it 1).
        run: u32,
        /// The record.
        record: FrameRecord,
        /// The image, in one of the logger's buffers.
        image: Option<Frame>,
    },
    /// The taught path's poses, once known (teaching ended, or a path loaded).
    Path(Vec<ImagePose>),
    /// A job of a `run` session, as it begins (`/run/job`).
    Job(JobMsg),
    /// A diagnostic message for `/log` (Foxglove's level: 1 debug … 4 error), stamped
    /// with the time of the last frame logged.
    Line {
        /// Its level.
        level: i32,
        /// Its text.
        message: String,
    },
}

/// The real-time thread's end of the logger.
#[derive(Clone)]
pub struct LogSink {
    items: Sender<LogItem>,
    buffers: Receiver<Frame>,
    /// Log every `every`th frame's image (0: none).
    every: u64,
    /// Whether to wait for a free image buffer (lock-step) or drop the image (live).
    clock: Clock,
    run: u32,
    images_dropped: Arc<AtomicU64>,
}

impl LogSink {
    /// The same sink for pipeline run `run`.
    pub fn for_run(&self, run: u32) -> LogSink {
        LogSink {
            run,
            ..self.clone()
        }
    }

    /// Logs one frame (and, when due, its image). Never allocates; waits only when the
    /// records are two minutes behind, or for an image buffer in lock-step.
    pub fn frame(&self, record: &FrameRecord, frame: &Frame) -> Result<()> {
        let due = self.every > 0 && frame.seq.is_multiple_of(self.every);
        let image = if !due {
            None
        } else {
            match self.clock.take_buffer(&self.buffers) {
                Some(mut b) => {
                    // The buffers are made for the run's frame size: no allocation.
                    b.data.clear();
                    b.data.extend_from_slice(&frame.data);
                    (b.width, b.height, b.stride) = (frame.width, frame.height, frame.stride);
                    (b.seq, b.timestamp_ns) = (frame.seq, frame.timestamp_ns);
                    Some(b)
                }
                None => {
                    self.images_dropped.fetch_add(1, Ordering::Relaxed);
                    None
                }
            }
        };
        let item = LogItem::Frame {
            run: self.run,
            record: *record,
            image,
        };
        self.items
            .send(item)
            .map_err(|_| anyhow!("the logger stopped"))
    }

    /// Images left out so far because the disk was behind.
    pub fn images_dropped(&self) -> u64 {
        self.images_dropped.load(Ordering::Relaxed)
    }

    /// Logs a job of a session as it begins.
    pub fn job(&self, job: JobMsg) -> Result<()> {
        self.items
            .send(LogItem::Job(job))
            .map_err(|_| anyhow!("the logger stopped"))
    }

    /// Logs the taught path.
    pub fn path(&self, poses: &[ImagePose]) -> Result<()> {
        self.items
            .send(LogItem::Path(poses.to_vec()))
            .map_err(|_| anyhow!("the logger stopped"))
    }
}

/// What a log came to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogStats {
    /// Messages written.
    pub messages: u64,
    /// Images not logged because the disk was behind.
    pub images_dropped: u64,
}

/// The logger thread, until it is finished.
pub struct Logger {
    handle: thread::JoinHandle<Result<u64>>,
    images_dropped: Arc<AtomicU64>,
    file: PathBuf,
    /// Its place as the log diagnostics go to.
    ticket: u64,
}

/// Starts a log in `file` (an existing one is replaced only with [`Overwrite::Replace`],
/// once the new one is finished): writes the run's description and the attachments
/// first, then whatever the returned sink is given. `every`: log every Nth frame's image
/// (0: none); `clock`: the run's, which says whether a frame waits for an image buffer.
pub fn start(
    file: &Path,
    overwrite: Overwrite,
    info: &RunInfo,
    attachments: Vec<(String, Vec<u8>)>,
    every: u32,
    clock: &Clock,
) -> Result<(LogSink, Logger)> {
    let mut out = writer::LogWriter::create(file, overwrite, info, &attachments)?;
    let partial = output_file::partial_of(file);
    let (items_tx, items_rx) = bounded::<LogItem>(RECORD_QUEUE);
    let (free_tx, free_rx) = bounded::<Frame>(IMAGE_BUFFERS);
    if every > 0 {
        for _ in 0..IMAGE_BUFFERS {
            let _ = free_tx.send(Frame::new(info.width, info.height));
        }
    }
    let name = file.display().to_string();
    let logged = name.clone();
    let handle = thread::Builder::new()
        .name("logger".into())
        .spawn(move || {
            lower_current_thread(BACKGROUND_NICE);
            // A write that fails (the disk full) ends the writing, not the run: the items
            // are taken still, and the buffers given back, so the pipeline never waits on a
            // dead log; the file keeps every chunk written before.
            let mut failed: Option<anyhow::Error> = None;
            let mut frames = 0u64;
            for item in items_rx {
                let writing = failed.is_none();
                let (written, buffer) = match item {
                    LogItem::Frame { run, record, image } => {
                        frames += 1;
                        let written = match writing {
                            true => out.frame(run, &record, image.as_ref()),
                            false => Ok(()),
                        };
                        (written, image)
                    }
                    _ if !writing => (Ok(()), None),
                    LogItem::Path(poses) => (out.path(&poses), None),
                    LogItem::Job(job) => (out.job(&job), None),
                    LogItem::Line { level, message } => (out.message(level, &message), None),
                };
                if let Err(e) = written {
                    let e = anyhow!(
                        "the log {logged} stopped at frame {frames}, keeping the frames up to \
                         its last whole chunk in {}: {}",
                        partial.display(),
                        e.root_cause()
                    );
                    tracing::error!("{e}; the run goes on without it");
                    failed = Some(e);
                }
                if let Some(buffer) = buffer {
                    let _ = free_tx.try_send(buffer);
                }
            }
            match failed {
                Some(e) => Err(e),
                None => out.finish(),
            }
        })
        .with_context(|| format!("starting the logger for {name}"))?;
    let images_dropped = Arc::new(AtomicU64::new(0));
    let ticket = attach(items_tx.clone());
    let sink = LogSink {
        items: items_tx,
        buffers: free_rx,
        every: u64::from(every),
        clock: clock.clone(),
        run: 0,
        images_dropped: images_dropped.clone(),
    };
    Ok((
        sink,
        Logger {
            handle,
            images_dropped,
            file: file.to_path_buf(),
            ticket,
        },
    ))
}

impl Logger {
    /// Waits for the logger to write everything it was given (every sink dropped) and
    /// finish the file; its error names the file.
    pub fn finish(self) -> Result<LogStats> {
        // Diagnostics hold a sender too: let go of it, or the logger would never end.
        detach(self.ticket);
        let messages = self
            .handle
            .join()
            .map_err(|_| anyhow!("{}: the logger thread panicked", self.file.display()))??;
        Ok(LogStats {
            messages,
            images_dropped: self.images_dropped.load(Ordering::Relaxed),
        })
    }
}

/// The log being written, if any, and which start of a log it was: where diagnostic
/// messages go (`diagnostics`).
static CURRENT_LOG: Mutex<Option<(u64, Sender<LogItem>)>> = Mutex::new(None);

/// Counts the logs started, to tell them apart.
static LOGS: AtomicU64 = AtomicU64::new(0);

/// Whether a log is being written.
pub fn logging() -> bool {
    CURRENT_LOG.lock().is_ok_and(|c| c.is_some())
}

/// Puts a diagnostic message (Foxglove's level) on the current log's `/log`, if a log is
/// being written; if its logger is behind, the message is left out rather than wait.
pub fn message(level: i32, message: String) {
    if let Ok(current) = CURRENT_LOG.lock()
        && let Some((_, log)) = current.as_ref()
    {
        let _ = log.try_send(LogItem::Line { level, message });
    }
}

/// Makes `log` the log that messages go to until [`detach`] with the returned ticket.
fn attach(log: Sender<LogItem>) -> u64 {
    let ticket = LOGS.fetch_add(1, Ordering::Relaxed);
    if let Ok(mut current) = CURRENT_LOG.lock() {
        *current = Some((ticket, log));
    }
    ticket
}

/// Stops sending messages to the log of `ticket`, if it is still the current one (so that
/// its logger can end).
fn detach(ticket: u64) {
    if let Ok(mut current) = CURRENT_LOG.lock()
        && current.as_ref().is_some_and(|(t, _)| *t == ticket)
    {
        *current = None;
    }
}
