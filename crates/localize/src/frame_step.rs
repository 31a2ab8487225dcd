//! One frame of a teach or a repeat, in order: an absolute search's result taken (eq. 5
//! applied by the [`Localizer`]), the relative search, the operator's buttons into the mode
//! machine, a ground image registered while recording or an absolute search asked for
//! while repeating, control, a fresh start at the end of each leg and the goal where
//! recording ends. Thread-free: the pipeline's real-time thread calls it once a frame and
//! does the I/O around it (the drive, the path file, the log, the window).

use std::num::NonZeroU32;

use groundtrack_control::{
    Buttons, ControlParams, Controller, Correction, Decision, Event, Link, Mode, Observation,
    Tracking,
};
use groundtrack_tracker::{GrayImage, ImagePose, Step};

use crate::localizer::{Collected, Localizer};
use crate::{LocalizeError, to_world};

/// How a frame takes an absolute search's result.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // by value: the real-time path must not allocate
pub enum Collection {
    /// Whatever has finished by now (live).
    Ready,
    /// This one, found before the frame came in, or none (lock-step; replaying a live
    /// log, the one the log collected on the frame).
    Given(Option<Collected>),
}

/// What a frame brings besides its image.
#[derive(Clone, Copy, Debug)]
pub struct Seen<'a> {
    /// Its sequence number (a gap: frames dropped).
    pub seq: u64,
    /// The image.
    pub image: GrayImage<'a>,
    /// The operator's buttons as held.
    pub buttons: Buttons,
    /// Whether commands reach the wheels.
    pub link: Link,
}

/// What one frame gave.
#[derive(Debug)]
pub struct Stepped {
    /// The search result taken on this frame, if any.
    pub collected: Option<Collected>,
    /// The relative search's step.
    pub step: Step,
    /// How long the relative search took, ms.
    pub relative_ms: f64,
    /// The mode after the buttons (and before control's failsafes and leg ends, which
    /// show on the next frame).
    pub mode: Mode,
    /// The ground image registered on this frame (recording).
    pub registered: Option<usize>,
    /// The registered image an absolute search was asked for (repeating).
    pub requested: Option<usize>,
    /// Control's decision.
    pub decision: Decision,
    /// The goal, where recording ended on this frame.
    pub goal: Option<ImagePose>,
    /// The estimate after this frame.
    pub estimate: ImagePose,
    /// The job (recording or repeating) had begun, and it ended with this frame's buttons
    /// or by control on the frame before.
    pub job_done: bool,
}

/// The localizer and the controller, from frame to frame.
pub struct FrameStep {
    localizer: Localizer,
    controller: Controller,
    /// Whether the job (recording or repeating) has begun.
    began: bool,
}

impl FrameStep {
    /// Teaching: REC … STOP records the path into `localizer`'s (empty) one.
    pub fn teach(localizer: Localizer, control: ControlParams) -> FrameStep {
        let mm_per_px = localizer.path().params().mm_per_px;
        FrameStep {
            localizer,
            controller: Controller::teach(mm_per_px, control),
            began: false,
        }
    }

    /// Repeating `legs` legs of `localizer`'s path from PLAY, the estimate put at `at`
    /// (where the vehicle stands), if known.
    pub fn repeat(
        mut localizer: Localizer,
        legs: NonZeroU32,
        at: Option<ImagePose>,
        control: ControlParams,
    ) -> Result<FrameStep, LocalizeError> {
        let path = localizer.path();
        if path.len() < 2 {
            return Err(LocalizeError::PathTooShort(path.len()));
        }
        let mm_per_px = path.params().mm_per_px;
        let way_points = path
            .poses()
            .iter()
            .map(|p| to_world(p, mm_per_px))
            .collect();
        if let Some(at) = at {
            localizer.restart(at);
        }
        Ok(FrameStep {
            localizer,
            controller: Controller::repeat(way_points, legs, mm_per_px, control),
            began: false,
        })
    }

    /// The localizer (the estimate, the path, the searches).
    pub fn localizer(&self) -> &Localizer {
        &self.localizer
    }

    /// The localizer, to collect a search's result before the frame it is taken on.
    pub fn localizer_mut(&mut self) -> &mut Localizer {
        &mut self.localizer
    }

    /// The mode after the last frame.
    pub fn mode(&self) -> Mode {
        self.controller.mode()
    }

    /// Legs a repeat drives.
    pub fn legs(&self) -> NonZeroU32 {
        self.controller.legs()
    }

    /// Legs to repeat from the next PLAY.
    pub fn set_legs(&mut self, legs: NonZeroU32) {
        self.controller.set_legs(legs);
    }

    /// Gives up the localizer (the path as taught or as repeated).
    pub fn into_localizer(self) -> Localizer {
        self.localizer
    }

    /// One frame, taking a search's result as `collection` says.
    pub fn frame(&mut self, seen: &Seen, collection: Collection) -> Result<Stepped, LocalizeError> {
        // The camera's scale, for the estimate in the controller's world frame.
        let mm_per_px = self.localizer.path().params().mm_per_px;
        let localizer = &mut self.localizer;
        let controller = &mut self.controller;
        let collected = match collection {
            Collection::Ready => localizer.collect(false),
            Collection::Given(given) => given,
        };
        let (step, relative_ms) = localizer.track(seen.seq, &seen.image)?;
        let before = controller.mode();
        let here = to_world(&localizer.pose(), mm_per_px);
        let event = controller.buttons(seen.buttons, &here);
        let mode = controller.mode();
        if let Some(Ok(Event::Play { .. })) = event {
            localizer.new_leg();
        }
        let registered = match mode {
            Mode::Recording => localizer.register(&seen.image)?,
            _ => None,
        };
        let requested = match mode {
            Mode::Repeating { .. } => localizer.request_search(seen.seq, &seen.image)?,
            _ => None,
        };
        let decision = controller.step(&Observation {
            estimate: to_world(&localizer.pose(), mm_per_px),
            tracking: match step.lost {
                Some(_) => Tracking::Lost,
                None => Tracking::Locked,
            },
            correction: match collected.as_ref().is_some_and(|c| c.applied) {
                true => Correction::Applied,
                false => Correction::None,
            },
            link: seen.link,
        });
        if decision.leg_done {
            // Standing at the end: the next leg starts from fresh reference pixels
            // (they cost nothing standing; decision 0007).
            localizer.restart(localizer.pose());
        }
        self.began |= busy(mode);
        let goal = match (before, mode) {
            (Mode::Recording, Mode::Idle) => {
                localizer.set_goal();
                localizer.path().goal()
            }
            _ => None,
        };
        Ok(Stepped {
            collected,
            step,
            relative_ms,
            mode,
            registered,
            requested,
            decision,
            goal,
            estimate: localizer.pose(),
            job_done: self.began && !busy(mode),
        })
    }
}

/// Whether `mode` is a job's work (recording or repeating).
fn busy(mode: Mode) -> bool {
    matches!(mode, Mode::Recording | Mode::Repeating { .. })
}

#[cfg(test)]
mod tests;
