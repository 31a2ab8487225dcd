//! The real-time thread's work on each frame, apart from its channels: the frame step
//! (the localize crate's: the relative search, the buttons, registration or the absolute
//! search's request, control), the command, the path file, the frame's record (and log)
//! and the window. The
//! pipeline's `realtime` thread calls it frame by frame; `benches/frame_path.rs` calls it
//! directly, to measure frame-in → command-out.

use std::collections::VecDeque;
use std::num::NonZeroU32;
use std::sync::Arc;
use std::thread;

use anyhow::{Result, anyhow};
use crossbeam_channel::{Sender, bounded};
use groundtrack_control::{Mode, StopReason};
use groundtrack_localize::{Collected, Collection, FrameStep, Localizer, Searching, Seen, Stepped};
use groundtrack_registry::{Experience, GroundImage, TaughtPath};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{DriveCommand, Truth};

use super::watching::Watching;
use super::{Captured, End, Job, LiveCounts, Setup, join, spawn};
use crate::clock::Clock;
use crate::files::mcap_log::LogSink;
use crate::files::path_store::{ExperienceOutput, PathOutput};
use crate::frame_view::gray;
use crate::priority::{SEARCH_NICE, lower_current_thread};
use crate::record::{Found, FrameRecord, SearchRecord};
use crate::runtime::watch::JobKind;
use crate::vehicle_terms;

/// Registered images the path writer may fall behind by (51 m of path) before the
/// real-time thread waits for the disk.
const PATH_QUEUE: usize = 1024;

/// The state the real-time thread keeps from frame to frame.
pub struct Realtime {
    step: FrameStep,
    writer: Option<PathSaver>,
    log: Option<LogSink>,
    frame_limit: u64,
    frames: u64,
    /// The truth at the frames searched and not yet collected (simulation), oldest
    /// first, for their records.
    searched_truth: VecDeque<(u64, Truth)>,
    stopped: Option<StopReason>,
    /// Who watches, if anyone.
    watching: Option<Watching>,
    live: Arc<LiveCounts>,
}

/// What one frame gave.
pub struct Answer {
    /// Its record.
    pub record: FrameRecord,
    /// The job ended with it.
    pub job_done: bool,
}

impl Realtime {
    /// Ready for the first frame of `setup`'s job.
    pub fn new(setup: Setup) -> Result<Realtime> {
        let Setup {
            job,
            flat_field,
            relative,
            search,
            search_threads,
            frame_limit,
            log,
            control,
            watch,
            live,
            ..
        } = setup;
        let watching = watch.map(|w| {
            let kind = match &job {
                Job::Teach { .. } => JobKind::Teach,
                Job::Repeat { .. } => JobKind::Repeat,
            };
            let p = job.params();
            Watching::new(w, kind, p.width, p.height, p.mm_per_px)
        });
        let (width, height) = (job.params().width, job.params().height);
        let flat_field = gray(&flat_field)?;
        let localizer = |path| {
            Localizer::new(
                path,
                &flat_field,
                relative.tracker_config(width, height),
                Searching {
                    config: search,
                    threads: search_threads,
                    thread_start: Box::new(|_| {
                        lower_current_thread(SEARCH_NICE);
                    }),
                },
            )
        };
        let (step, writer) = match job {
            Job::Teach { params, save } => {
                let step = FrameStep::teach(localizer(TaughtPath::new(params))?, control);
                let writer = match save {
                    Some(writer) => Some(PathSaver::start(PathFile::Taught(writer))?),
                    None => None,
                };
                (step, writer)
            }
            Job::Repeat {
                path,
                legs,
                from,
                learn,
            } => {
                let at = match from {
                    End::Start => path.start(),
                    End::Goal => path.goal(),
                };
                // Standing at that end: the estimate begins there.
                let step = FrameStep::repeat(localizer(path)?, legs, at, control)?;
                if let Some(log) = &log {
                    log.path(step.localizer().path().poses())?;
                }
                let writer = match learn {
                    Some(out) => Some(PathSaver::start(PathFile::Learning(out))?),
                    None => None,
                };
                (step, writer)
            }
        };
        Ok(Realtime {
            step,
            writer,
            log,
            frame_limit,
            frames: 0,
            searched_truth: VecDeque::with_capacity(4),
            stopped: None,
            watching,
            live,
        })
    }

    /// The mode after the last frame.
    pub fn mode(&self) -> Mode {
        self.step.mode()
    }

    /// Legs a repeat drives.
    pub fn legs(&self) -> NonZeroU32 {
        self.step.legs()
    }

    /// Legs to repeat from the next PLAY.
    pub fn set_legs(&mut self, legs: NonZeroU32) {
        self.step.set_legs(legs);
    }

    /// Lock-step: waits for the search asked for on the last frame (due now).
    pub fn due(&mut self) -> Option<Collected> {
        self.step.localizer_mut().collect(true)
    }

    /// Holds the result of the search asked for for a later frame: in lock-step waiting
    /// for it (it is due now), live only if it has finished.
    pub fn hold_due(&mut self, clock: &Clock) {
        self.step
            .localizer_mut()
            .hold_finished(clock.waits_for_search());
    }

    /// Replaying a live log: the held result of the search of frame `searched`.
    pub fn held(&mut self, searched: u64) -> Option<Collected> {
        self.step.localizer_mut().collect_held(searched)
    }

    /// Results late by `late` frames: the oldest held result, if frame `seq` is that
    /// many frames or more after the frame it searched.
    pub fn held_since(&mut self, seq: u64, late: u64) -> Option<Collected> {
        self.step.localizer_mut().collect_late(seq, late)
    }

    /// One frame, taking a search's result as `collection` says; `command` is called with
    /// the drive command as soon as control has decided it.
    pub fn frame(
        &mut self,
        captured: &Captured,
        collection: Collection,
        command: impl FnOnce(Option<DriveCommand>) -> Result<()>,
    ) -> Result<Answer> {
        self.frames += 1;
        if self.frames > self.frame_limit {
            return Err(anyhow!(
                "the run did not end in {} frames",
                self.frame_limit
            ));
        }
        let Captured {
            frame,
            inputs,
            truth,
        } = captured;
        let seen = Seen {
            seq: frame.seq,
            image: gray(frame)?,
            buttons: vehicle_terms::buttons(inputs.buttons),
            link: vehicle_terms::link(inputs.link),
        };
        let Stepped {
            collected,
            step,
            relative_ms,
            mode,
            registered,
            requested,
            decision,
            goal,
            estimate,
            job_done,
        } = self.step.frame(&seen, collection)?;
        if let Some(reason) = decision.stopped {
            tracing::warn!("frame {}: the vehicle stopped: {reason}", frame.seq);
            self.stopped = decision.stopped;
        }
        command(decision.drive.map(vehicle_terms::command))?;
        let path = self.step.localizer().path();
        if let (Some(i), Some(w)) = (registered, &self.writer) {
            let image = GroundImage {
                pose: path.poses()[i],
                pixels: *path.pixels(i),
            };
            w.send(PathMessage::Image(Box::new(image)))?;
        }
        if let (Some(c), Some(w)) = (&collected, &self.writer)
            && c.kept
            && let Some(e) = (path.experiences().of(c.outcome.image_index))
                .find(|e| e.session == path.experiences().session())
        {
            w.send(PathMessage::Experience(Box::new(e.clone())))?;
        }
        if let (Some(_), Some(w)) = (requested, &mut self.watching) {
            // After the command: the copy is not on the way to it.
            w.searching(frame);
        }
        let result = collected
            .as_ref()
            .and_then(|c| c.outcome.result.as_ref().ok().copied());
        let search = collected.map(|c| {
            let truth = truth_searched(&mut self.searched_truth, c.outcome.frame_seq);
            search_record(c, truth)
        });
        if let (Some(_), Some(truth)) = (requested, truth) {
            self.searched_truth.push_back((frame.seq, *truth));
        }
        let record = FrameRecord {
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
            inputs: *inputs,
            mode,
            estimate,
            truth: *truth,
            relative_ms,
            lost: step.lost.is_some(),
            quality: step.quality,
            sad_per_px: step.sad_per_px,
            unrefined: step.unrefined,
            registered,
            requested,
            search,
            decision,
        };
        if let Some(log) = &self.log {
            log.frame(&record, frame)?;
        }
        let localizer = self.step.localizer();
        if let Some(w) = &mut self.watching {
            w.searched(&record, result, localizer);
            w.offer(&record, frame, localizer, self.step.legs(), &self.live);
        }
        if let Some(goal) = goal {
            if let Some(w) = &self.writer {
                w.send(PathMessage::Goal(goal))?;
            }
            if let Some(log) = &self.log {
                log.path(localizer.path().poses())?;
            }
        }
        Ok(Answer { record, job_done })
    }

    /// After the last frame: the path (as recorded, or as repeated), the searches
    /// superseded before they ran, and why the vehicle stopped on its own, if it did.
    pub fn finish(self) -> Result<(TaughtPath, u64, Option<StopReason>)> {
        if let Some(w) = self.writer {
            w.finish()?;
        }
        let localizer = self.step.into_localizer();
        let superseded = localizer.superseded();
        Ok((localizer.into_path(), superseded, self.stopped))
    }
}

/// The truth at frame `searched`, kept in `kept` since it was searched; those before it are
/// forgotten (their searches were collected, or replaced before they ran).
fn truth_searched(kept: &mut VecDeque<(u64, Truth)>, searched: u64) -> Option<Truth> {
    while let Some((seq, truth)) = kept.pop_front() {
        if seq == searched {
            return Some(truth);
        }
        if seq > searched {
            kept.push_front((seq, truth));
            break;
        }
    }
    None
}

fn search_record(c: Collected, truth: Option<Truth>) -> SearchRecord {
    SearchRecord {
        image_index: c.outcome.image_index,
        searched_seq: c.outcome.frame_seq,
        found: c.outcome.result.as_ref().ok().map(|r| Found {
            verdict: r.verdict,
            offset: r.offset,
            taken: r.taken,
        }),
        ms: c.outcome.ms,
        applied: c.applied,
        source: c.outcome.source,
        looks: c.outcome.looks,
        kept: c.kept,
        before: c.outcome.estimate,
        after: c.corrected_then,
        truth,
    }
}

/// What the path writer is told.
enum PathMessage {
    Image(Box<GroundImage>),
    Goal(ImagePose),
    Experience(Box<Experience>),
}

/// The path file the path-writer thread writes.
enum PathFile {
    /// A path being taught.
    Taught(PathOutput),
    /// A path being repeated, learning.
    Learning(ExperienceOutput),
}

/// The path-writer thread: appends each registered image, or each experience kept, to the
/// path file (synced, so a crash keeps what was taught or learnt) off the real-time path.
struct PathSaver {
    tx: Sender<PathMessage>,
    handle: thread::JoinHandle<Result<()>>,
}

impl PathSaver {
    fn start(mut file: PathFile) -> Result<PathSaver> {
        let (tx, rx) = bounded::<PathMessage>(PATH_QUEUE);
        let handle = spawn("path-writer", move || {
            // Each job sends its own messages only: teaching images and the goal,
            // repeating experiences.
            for message in rx {
                match (message, &mut file) {
                    (PathMessage::Image(image), PathFile::Taught(w)) => w.append(&image)?,
                    (PathMessage::Experience(e), PathFile::Learning(w)) => w.append(&e)?,
                    (PathMessage::Goal(goal), _) => {
                        return match file {
                            PathFile::Taught(w) => w.finish(&goal),
                            PathFile::Learning(_) => Ok(()),
                        };
                    }
                    _ => {}
                }
            }
            Ok(())
        })?;
        Ok(PathSaver { tx, handle })
    }

    fn send(&self, message: PathMessage) -> Result<()> {
        // A full queue (the disk 51 m behind) waits rather than lose a taught image.
        self.tx
            .send(message)
            .map_err(|_| anyhow!("the path writer stopped"))
    }

    fn finish(self) -> Result<()> {
        drop(self.tx);
        join(self.handle, "path-writer")?
    }
}
