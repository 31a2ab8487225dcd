//! Where the vehicle is: the relative search on every frame, a ground image registered
//! every 5 cm while recording, and while repeating an absolute search asked for near each
//! registered image, on the searcher's pool, its result applied with eq. 5 on the frame
//! where it is collected, its turn weighed against the relative search's heading
//! ([`HeadingFilter`]); a registered image is searched for with its experiences beside
//! it, and a search accepted with a clear margin keeps what it found as another.

use std::collections::VecDeque;
use std::time::Instant;

use groundtrack_registry::experience::{self, Candidate, Experience, ExperienceMode, Source};
use groundtrack_registry::{
    Corrections, Geometry, GroundImage, HalfImage, HeadingFilter, PathParams, PoseOffset,
    Registrar, SearchConfig, SearchOutcome, SearchRequest, SearchTrigger, Searcher, TaughtPath,
    Verdict,
};
use groundtrack_tracker::{GrayImage, ImagePose, Step, Tracker, TrackerConfig};

use crate::LocalizeError;

/// How the absolute search runs: its parameters, its threads, and what each thread does
/// first (the app lowers their priority below the real-time thread's).
pub struct Searching {
    /// The search's parameters.
    pub config: SearchConfig,
    /// Threads of its own.
    pub threads: usize,
    /// Called on each of them as it starts, with its index.
    pub thread_start: Box<dyn Fn(usize) + Send + Sync>,
}

/// A search asked for and not yet collected.
#[derive(Clone, Copy, Debug)]
struct Pending {
    seq: u64,
    image_index: usize,
}

/// A collected search, for the record.
#[derive(Clone, Debug)]
pub struct Collected {
    /// The search's outcome.
    pub outcome: SearchOutcome,
    /// The estimate at the searched frame after the correction (equal to the estimate
    /// then when it was rejected).
    pub corrected_then: ImagePose,
    /// Whether it was applied.
    pub applied: bool,
    /// Whether the ground it found was kept as an experience of the image.
    pub kept: bool,
}

/// A search accepted with a turn within this many standard deviations of the heading
/// filter's may teach an experience ([`experience::clear_margin`]).
const LEARN_WITHIN_SIGMAS: f64 = 2.0;

/// The relative and absolute search, registration and the taught path.
pub struct Localizer {
    tracker: Tracker,
    half: HalfImage,
    path: TaughtPath,
    registrar: Registrar,
    searcher: Searcher,
    /// Half images the searcher handed back, for the next requests (at most one running,
    /// one waiting and one returned are out at a time).
    spare: Vec<HalfImage>,
    pending: Option<Pending>,
    trigger: SearchTrigger,
    /// The sequence number of the frame tracked last.
    last_seq: Option<u64>,
    /// Replaying a live log, or results made late: results finished and held until the
    /// frame they are taken on, oldest first.
    held: VecDeque<SearchOutcome>,
    /// The corrections applied lately, for results of earlier frames to take back.
    corrections: Corrections,
    /// How much of a search's turn the estimate takes.
    heading: HeadingFilter,
    /// Millimetres per full-resolution pixel, for the distance tracked.
    mm_per_px: f64,
    /// Whether the path learns from this repeat.
    experiences: ExperienceMode,
}

impl Localizer {
    /// A localizer for `path` (empty to record one) whose camera's flat field is
    /// `flat_field`, tracking with `tracker` (made for the path's frame size); the
    /// absolute search runs on `searching.threads` threads of its own.
    pub fn new(
        mut path: TaughtPath,
        flat_field: &GrayImage,
        tracker: TrackerConfig,
        searching: Searching,
    ) -> Result<Localizer, LocalizeError> {
        let PathParams {
            width,
            height,
            mm_per_px,
            ..
        } = *path.params();
        let mut tracker = Tracker::new(tracker)?;
        let geometry =
            Geometry::new(width, height).ok_or(LocalizeError::TooSmall { width, height })?;
        let mut half = HalfImage::new(geometry);
        tracker.set_flat_field(flat_field)?;
        half.set_flat_field(flat_field)?;
        let registrar = Registrar::new(path.params());
        let heading = HeadingFilter::new(searching.config.heading);
        let experiences = searching.config.experiences;
        if experiences == ExperienceMode::Learn {
            path.experiences_mut().begin_session();
        }
        Ok(Localizer {
            tracker,
            half,
            path,
            registrar,
            searcher: Searcher::with_thread_start(
                searching.config,
                searching.threads,
                searching.thread_start,
            )?,
            spare: Vec::with_capacity(4),
            pending: None,
            trigger: SearchTrigger::new(mm_per_px),
            last_seq: None,
            held: VecDeque::new(),
            corrections: Corrections::new(),
            heading,
            mm_per_px,
            experiences,
        })
    }

    /// The relative search on frame `seq`, and how long it took (ms). Frames dropped since
    /// the last one (a gap in the sequence numbers, live) lengthen the motion predicted.
    pub fn track(&mut self, seq: u64, frame: &GrayImage) -> Result<(Step, f64), LocalizeError> {
        let started = Instant::now();
        let elapsed = match self.last_seq {
            Some(last) if seq > last => u32::try_from(seq - last).unwrap_or(u32::MAX),
            _ => 1,
        };
        self.last_seq = Some(seq);
        let before = self.tracker.pose();
        let step = self.tracker.process_after(frame, elapsed)?;
        let moved_px = (step.pose.x_px - before.x_px).hypot(step.pose.y_px - before.y_px);
        let lost = if step.lost.is_some() { elapsed } else { 0 };
        self.heading
            .tracked(moved_px * self.mm_per_px / 1000.0, lost);
        Ok((step, started.elapsed().as_secs_f64() * 1000.0))
    }

    /// The relative search's state, for a live display.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The current estimate.
    pub fn pose(&self) -> ImagePose {
        self.tracker.pose()
    }

    /// Starts over at `pose` (the vehicle put at the path's start): the next frame is a
    /// new first frame there.
    pub fn restart(&mut self, pose: ImagePose) {
        self.tracker.restart(pose);
        self.corrections.clear();
        self.heading.restart();
        self.new_leg();
    }

    /// The taught path.
    pub fn path(&self) -> &TaughtPath {
        &self.path
    }

    /// Gives up the taught path.
    pub fn into_path(self) -> TaughtPath {
        self.path
    }

    /// While recording: registers `frame` at the current estimate when 5 cm have passed
    /// since the last; returns the new image's index.
    pub fn register(&mut self, frame: &GrayImage) -> Result<Option<usize>, LocalizeError> {
        let pose = self.tracker.pose();
        if !self.registrar.due(&pose) {
            return Ok(None);
        }
        self.half.load(frame)?;
        self.path.push(&GroundImage {
            pose,
            pixels: self.half.patch(),
        });
        Ok(Some(self.path.len() - 1))
    }

    /// Marks where recording ended.
    pub fn set_goal(&mut self) {
        self.path.set_goal(self.tracker.pose());
    }

    /// Forgets which registered image was searched last (a new leg).
    pub fn new_leg(&mut self) {
        self.trigger.new_leg();
    }

    /// While repeating: asks for a search of `frame` when the trigger says a registered
    /// image is reached ([`SearchTrigger`]); returns its index. Never waits.
    pub fn request_search(
        &mut self,
        seq: u64,
        frame: &GrayImage,
    ) -> Result<Option<usize>, LocalizeError> {
        let estimate = self.tracker.pose();
        let Some(i) = self.trigger.due(&self.path, &estimate) else {
            return Ok(None);
        };
        // A frame a search handed back, loaded anew; a copy of ours only while the first
        // searches are out.
        let mut image = self.spare.pop().unwrap_or_else(|| self.half.clone());
        image.load(frame)?;
        let taught = Candidate {
            reference: *self.path.pixels(i),
            pose: self.path.poses()[i],
            source: Source::Taught,
        };
        let candidates = match self.experiences {
            ExperienceMode::Off => experience::taught_alone(taught),
            ExperienceMode::Learn => experience::candidates(self.path.experiences(), taught, i),
        };
        let replaced = self.searcher.request(SearchRequest {
            frame_seq: seq,
            image_index: i,
            candidates,
            estimate,
            frame: image,
        });
        self.spare.extend(replaced);
        self.pending = Some(Pending {
            seq,
            image_index: i,
        });
        Ok(Some(i))
    }

    /// Collects a finished search, waiting for it when `wait` (the simulated clock says
    /// it has arrived), and applies an accepted one to the current estimate (eq. 5).
    pub fn collect(&mut self, wait: bool) -> Option<Collected> {
        let outcome = self.finished(wait)?;
        Some(self.apply(outcome))
    }

    /// Holds the result of the search asked for (if one is out and, unless `wait`, has
    /// finished), to be applied on a later frame: the frame a log says
    /// ([`Localizer::collect_held`]), or one some frames on ([`Localizer::collect_late`]).
    pub fn hold_finished(&mut self, wait: bool) {
        if let Some(outcome) = self.finished(wait) {
            self.held.push_back(outcome);
        }
    }

    /// Replaying a live log: applies the held result of the search of frame `searched`,
    /// as it was collected live; those held before it are dropped (live, they were
    /// replaced by a newer request before they ran).
    pub fn collect_held(&mut self, searched: u64) -> Option<Collected> {
        while let Some(mut outcome) = self.held.pop_front() {
            if outcome.frame_seq == searched {
                return Some(self.apply(outcome));
            }
            self.spare.extend(outcome.frame.take());
        }
        None
    }

    /// Results late by `late` frames: applies the oldest held result if frame `seq` is
    /// `late` frames or more after the frame it searched (one a frame; searches are 5 cm
    /// apart, many frames).
    pub fn collect_late(&mut self, seq: u64, late: u64) -> Option<Collected> {
        let due = self.held.front()?.frame_seq.saturating_add(late) <= seq;
        let outcome = if due { self.held.pop_front() } else { None }?;
        Some(self.apply(outcome))
    }

    /// The next finished search, waiting for it when `wait`; `None` when none is out.
    fn finished(&mut self, wait: bool) -> Option<SearchOutcome> {
        self.pending?;
        let mut outcome = if wait {
            self.searcher.wait_result()
        } else {
            self.searcher.try_result()
        }?;
        self.spare.extend(outcome.frame.take());
        if self
            .pending
            .is_some_and(|p| p.seq == outcome.frame_seq && p.image_index == outcome.image_index)
        {
            self.pending = None;
        }
        Some(outcome)
    }

    /// Applies a finished search: an accepted one corrects the current estimate (eq. 5),
    /// the corrections applied since the frame searched taken back first: the result
    /// replaces them.
    fn apply(&mut self, outcome: SearchOutcome) -> Collected {
        let then = outcome.estimate;
        let searched = outcome.frame_seq;
        let mut collected = Collected {
            corrected_then: then,
            applied: false,
            kept: false,
            outcome,
        };
        if let Ok(result) = &collected.outcome.result
            && result.verdict == Verdict::Accepted
            && let Some(found) = &result.offset
        {
            let clear = experience::clear_margin(
                result,
                self.mm_per_px,
                self.heading
                    .within(found.theta_rad, result.taken, LEARN_WITHIN_SIGMAS),
            );
            let offset = PoseOffset {
                theta_rad: self.heading.take(found.theta_rad, result.taken),
                ..*found
            };
            let (now, then_corrected) = self.corrections.apply(
                searched,
                &then,
                &self.tracker.pose(),
                &offset,
                self.last_seq.unwrap_or(0),
            );
            self.tracker.set_pose(now);
            collected.corrected_then = then_corrected;
            collected.applied = true;
            if clear && self.experiences == ExperienceMode::Learn {
                let i = collected.outcome.image_index;
                // The ground at the image's own pose, as the frame shows it now.
                let pose = self.path.poses()[i];
                collected.kept = self.path.experiences_mut().keep(Experience {
                    image: i as u32,
                    session: 0,
                    pose,
                    pixels: collected.outcome.seen,
                });
            }
        }
        collected
    }

    /// Searches asked for and replaced by a newer one before they ran.
    pub fn superseded(&self) -> u64 {
        self.searcher.superseded()
    }
}
