//! The control stage of the real-time path: the operator's buttons into the mode machine,
//! and while repeating, from each estimate the way point, L and dA, the failsafes, the
//! speed profile and the steering law — one drive command a frame.

use groundtrack_control::{
    ControlParams, Direction, Event, Failsafe, Leg, Mode, Modes, Pose, Refusal, SpeedProfile,
    SteeringConfig, StopReason, deviation, steer,
};
use std::num::NonZeroU32;

use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{Buttons, DriveCommand, Link};

use crate::record::Decision;
use crate::world_frame::to_world;

/// PLAY counts as "at the start" (or goal) within this distance of it.
const AT_END_M: f64 = 0.05;

/// The vehicle counts as standing once its estimate moved less than this ...
const STILL_M: f64 = 5e-4;

/// ... over this many frames (3.5 mm/s at 70 frames/s; the estimate's jitter standing is
/// a tenth of a pixel).
const STILL_FRAMES: usize = 10;

/// Deviations are measured from this far into a leg ...
const MEASURE_FROM_M: f64 = 0.5;

/// ... to this far before its end (the paper's figures leave out the ends, where the
/// vehicle speeds up and stops).
const MEASURE_UNTIL_M: f64 = 0.05;

/// The leg being driven.
struct LegState {
    leg: Leg,
    direction: Direction,
    travelled_m: f64,
    uncorrected_m: f64,
    last: Pose,
    /// The last estimates, the oldest at `frames % STILL_FRAMES`.
    recent: [Pose; STILL_FRAMES],
    frames: usize,
}

/// Modes, legs, steering, speed and failsafes.
pub struct Controller {
    modes: Modes,
    way_points: Vec<Pose>,
    mm_per_px: f64,
    steering: SteeringConfig,
    speed: SpeedProfile,
    failsafe: Failsafe,
    buttons: Buttons,
    leg: Option<LegState>,
}

impl Controller {
    /// A controller for teaching: no path yet, so PLAY is refused until REC … STOP.
    pub fn teach(mm_per_px: f64, params: ControlParams) -> Controller {
        // The teach job ends at STOP, before any leg: the count is never reached.
        Controller::new(Vec::new(), NonZeroU32::MIN, mm_per_px, params)
    }

    /// A controller that repeats `legs` legs of the path through `way_points`.
    pub fn repeat(
        way_points: Vec<Pose>,
        legs: NonZeroU32,
        mm_per_px: f64,
        params: ControlParams,
    ) -> Controller {
        Controller::new(way_points, legs, mm_per_px, params)
    }

    fn new(
        way_points: Vec<Pose>,
        legs: NonZeroU32,
        mm_per_px: f64,
        params: ControlParams,
    ) -> Controller {
        Controller {
            modes: Modes::new(legs, way_points.len() >= 2),
            way_points,
            mm_per_px,
            steering: SteeringConfig {
                kp: params.kp,
                kr: params.kr,
                mm_per_px,
                limit: params.limit,
            },
            speed: params.speed,
            failsafe: Failsafe::default(),
            buttons: Buttons::default(),
            leg: None,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }

    /// Legs a repeat drives.
    pub fn legs(&self) -> NonZeroU32 {
        self.modes.legs()
    }

    /// Legs to repeat from the next PLAY.
    pub fn set_legs(&mut self, legs: NonZeroU32) {
        self.modes.set_legs(legs);
    }

    /// Takes the buttons as they are on this frame: a button counts when pressed, not
    /// while held; buttons pressed together count in the order STOP, REC, PLAY. Returns
    /// the last event taken, else why a press was refused.
    pub fn buttons(
        &mut self,
        buttons: Buttons,
        estimate: &ImagePose,
    ) -> Option<Result<Event, Refusal>> {
        let before = std::mem::replace(&mut self.buttons, buttons);
        let here = to_world(estimate, self.mm_per_px);
        let near = |p: Option<&Pose>| p.is_some_and(|p| p.distance(&here) < AT_END_M);
        let play = Event::Play {
            at_start: near(self.way_points.first()),
            at_goal: near(self.way_points.last()),
        };
        let presses = [
            (buttons.stop && !before.stop, Event::Stop),
            (buttons.rec && !before.rec, Event::Rec),
            (buttons.play && !before.play, play),
        ];
        let mut outcome = None;
        for (_, event) in presses.into_iter().filter(|&(pressed, _)| pressed) {
            outcome = match (self.handle(event, &here), outcome) {
                (Ok(()), _) => Some(Ok(event)),
                (Err(refusal), None | Some(Err(_))) => Some(Err(refusal)),
                (Err(_), taken) => taken,
            };
        }
        outcome
    }

    fn handle(&mut self, event: Event, here: &Pose) -> Result<(), Refusal> {
        self.modes.handle(event)?;
        self.leg = match self.modes.mode() {
            Mode::Repeating { direction, .. } => {
                Leg::new(&self.way_points, direction, 0.05).map(|leg| LegState {
                    leg,
                    direction,
                    travelled_m: 0.0,
                    uncorrected_m: 0.0,
                    last: *here,
                    recent: [*here; STILL_FRAMES],
                    frames: 0,
                })
            }
            _ => None,
        };
        Ok(())
    }

    /// One frame: the estimate after any correction (`corrected`: one was applied on
    /// this frame), whether the tracker lost the floor and whether the link to the
    /// microcontroller holds.
    pub fn step(
        &mut self,
        estimate: &ImagePose,
        lost: bool,
        corrected: bool,
        link: Link,
    ) -> Decision {
        let now = to_world(estimate, self.mm_per_px);
        let Some(state) = self.leg.as_mut() else {
            return Decision {
                drive: match self.modes.mode() {
                    Mode::Stopped(_) => Some(DriveCommand::STOP),
                    _ => None,
                },
                ..Decision::default()
            };
        };
        let moved = now.distance(&state.last);
        state.last = now;
        state.travelled_m += moved;
        state.uncorrected_m = if corrected {
            0.0
        } else {
            state.uncorrected_m + moved
        };
        let slot = state.frames % STILL_FRAMES;
        let standing = state.frames >= STILL_FRAMES && state.recent[slot].distance(&now) < STILL_M;
        state.recent[slot] = now;
        state.frames += 1;
        let (prev, target) = state.leg.segment(&now);
        let remaining = state.leg.remaining_m(&now);
        let dev = deviation(&prev, &target, &now, self.mm_per_px);
        let mut decision = Decision {
            deviation: Some(dev),
            measured: state.travelled_m > MEASURE_FROM_M && remaining > MEASURE_UNTIL_M,
            ..Decision::default()
        };
        let lateral_mm = dev.lateral_px * self.mm_per_px;
        let failsafe = match link {
            // Held, the microcontroller turns the commands into "stopped".
            Link::Lost | Link::Held => Some(StopReason::LinkLost),
            Link::Up => self.failsafe.check(lost, state.uncorrected_m, lateral_mm),
        };
        if let Some(reason) = failsafe {
            decision.drive = Some(DriveCommand::STOP);
            decision.stopped = Some(reason);
            // A failsafe is always taken while repeating.
            let _ = self.handle(Event::Failsafe(reason), &now);
            return decision;
        }
        let v = self.speed.speed(state.travelled_m, remaining);
        if v == 0.0 && standing {
            decision.drive = Some(DriveCommand::STOP);
            decision.leg_done = true;
            // LegDone is always taken while repeating.
            let _ = self.handle(Event::LegDone, &now);
            return decision;
        }
        let (front, rear) = steer(&dev, state.direction, &self.steering);
        let sign = match state.direction {
            Direction::Forward => 1.0,
            Direction::Reverse => -1.0,
        };
        decision.drive = Some(DriveCommand::from_units(front, rear, sign * v * 100.0));
        decision
    }
}
