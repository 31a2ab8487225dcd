//! The relative search, frame after frame: both groups searched and refined, combined into
//! the frame's translation and rotation (method.md §2), integrated into a pose; a quality figure
//! per frame and a `lost` state when there is nothing trustworthy to track.

use glam::DVec2;
use thiserror::Error;

use crate::acquire::Acquisition;
use crate::config::{Brightness, ConfigError, SearchWindow, SubPixel, TrackerConfig};
use crate::fixed::Fixed;
use crate::group::{Group, Window};
use crate::image::{GrayImage, PaddedImage};
use crate::kernels::KernelError;
use crate::light::{Levels, Light};
use crate::pose::ImagePose;
use crate::subpixel::{self, Motion};

/// Border around the working copy of a frame: the prediction (±36 px) plus the search
/// (±8) plus rotation at the area's corners stay inside it.
const PAD: u32 = 64;

/// Why a frame gave no motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lost {
    /// The tracking areas show no texture (covered lens, blank floor).
    NoTexture,
    /// The SAD minimum is not distinct: the floor could have moved in several ways.
    Ambiguous,
    /// Even the best match differs too much, or much more than it has been: the floor in
    /// view is not the one selected, or not the part of it the prediction says.
    Mismatch,
    /// The frame is byte for byte the previous one: the camera stalled.
    Frozen,
    /// The best match lies at the edge of the search window: the floor moved farther
    /// than the prediction allowed for, and the match found there is not to be trusted.
    BeyondSearch,
}

/// One group's measured motion in a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroupMotion {
    /// Translation of the group's rotation centre, pixels (the paper's v1, v2).
    pub translation_px: DVec2,
    /// The group's own rotation estimate.
    pub rotation_rad: f64,
    /// Best SAD per pixel, DN.
    pub sad_per_px: f32,
    /// Distinctness of the minimum: 1 − best SAD / mean SAD over the search.
    pub quality: f32,
    /// Pixels that wrapped round and were selected anew.
    pub reselected: usize,
}

/// What one frame gave.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Step {
    /// Frames processed before this one.
    pub frame: u64,
    /// The frame's translation at the image centre (`v`), pixels.
    pub translation_px: DVec2,
    /// The frame's rotation (`ω`), radians.
    pub rotation_rad: f64,
    /// The pose after this frame.
    pub pose: ImagePose,
    /// The lower of the two groups' distinctness (0 on the first frame and when lost).
    pub quality: f32,
    /// The higher of the two groups' best SAD per pixel.
    pub sad_per_px: f32,
    /// Set when this frame gave no motion, with the reason. The pose then carries on at
    /// the last motion measured, for at most [`MAX_CARRIED_FRAMES`] in a row (`carried`).
    pub lost: Option<Lost>,
    /// The pose moved by the last motion measured, not by one measured on this frame.
    pub carried: bool,
    /// Each group's part.
    pub groups: [GroupMotion; 2],
    /// The sub-pixel refinement failed and the frame was taken to move as the last did.
    pub unrefined: bool,
    /// Relative change of the image scale since the last frame (camera height), as the
    /// sub-pixel refinement measured it; 0 without it.
    pub scale_change: f64,
}

/// A frame the tracker cannot take.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum TrackError {
    /// The frame's size differs from the configured one.
    #[error("frame is {got_width}x{got_height}, the tracker expects {width}x{height}")]
    WrongSize {
        /// Configured width.
        width: u32,
        /// Configured height.
        height: u32,
        /// Width given.
        got_width: u32,
        /// Height given.
        got_height: u32,
    },
    /// A kernel refused its arguments (a bug: the tracker keeps them in bounds).
    #[error(transparent)]
    Kernel(#[from] KernelError),
}

/// The displacement of point `p` under `q ↦ origin + (1 + scale)·R(θ)(q − origin) + t`.
fn moved(p: DVec2, origin: DVec2, m: Motion, scale: f64) -> DVec2 {
    let (s, c) = m.theta.sin_cos();
    let DVec2 { x: dx, y: dy } = p - origin;
    let k = 1.0 + scale;
    DVec2::new(
        origin.x + k * (c * dx - s * dy) + m.t.x - p.x,
        origin.y + k * (s * dx + c * dy) + m.t.y - p.y,
    )
}

/// Frames in a row whose motion is taken to be the last one measured (0.6 s at 70 Hz;
/// decision 0015): over a bump, a glossy patch or a covered lens the vehicle keeps about
/// its speed, while after longer it may have stopped (its speed settles in 0.25 s), and
/// the pose then holds.
pub const MAX_CARRIED_FRAMES: u32 = 42;

/// On the frame after the groups were selected, the reduced frames' translation replaces
/// the prediction when the two differ by more than this (px): a standing start keeps its
/// prediction of no motion as it was.
const ACQUIRED_PX: f64 = 3.0;

/// The largest predicted translation (px) the padded working image leaves room to search
/// around (see [`PAD`]).
const MAX_PREDICTION_PX: f64 = 36.0;

/// A predicted translation, shortened to [`MAX_PREDICTION_PX`] if it is longer.
fn clamp_prediction(t: DVec2) -> DVec2 {
    let length = t.x.hypot(t.y);
    if length <= MAX_PREDICTION_PX {
        t
    } else {
        t * (MAX_PREDICTION_PX / length)
    }
}

/// The window searched first after a measured frame: ±2 px about the predicted
/// translation, which at 70 Hz is off by a fraction of a pixel (by 1 px under the vehicle's
/// hardest braking), and ±1 rotation step about the predicted rotation (decision 0017).
const NEAR_REACH_PX: i32 = 2;
const NEAR_TURNS: i32 = 1;

/// What the prediction for the next frame rests on, which decides the window it is
/// searched with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Basis {
    /// The motion measured on the frame just before.
    LastFrame,
    /// Anything less: a selection, a carried or lost frame, an acquisition.
    Older,
}

/// A frame's best SAD per pixel above this many times the usual since the selection, plus
/// [`UNUSUAL_SAD_MARGIN_DN`], is a mismatch: another part of the floor that looks alike.
const UNUSUAL_SAD_FACTOR: f32 = 2.0;
const UNUSUAL_SAD_MARGIN_DN: f32 = 2.0;

/// Samples compared to detect a frozen camera: every this-many-th byte.
const FROZEN_SAMPLE: usize = 61;

/// The relative search with its state.
pub struct Tracker {
    config: TrackerConfig,
    image: PaddedImage,
    groups: [Group; 2],
    prediction: [DVec2; 2],
    /// The last frame's motion about the image centre.
    last_motion: Motion,
    pose: ImagePose,
    tracking: bool,
    frames: u64,
    samples: Vec<u8>,
    samples_next: Vec<u8>,
    /// Scratch of the sub-pixel refinement.
    refine_scratch: subpixel::FitPixels,
    /// The motion found without a prediction, on the frame after a selection.
    acquisition: Acquisition,
    /// Frames carried on at the last motion since one was measured.
    carried: u32,
    /// What the prediction rests on.
    basis: Basis,
    /// The running mean of the measured frames' best SAD per pixel since the selection (0
    /// for none yet).
    usual_sad: f32,
    /// The rectangle over both tracking areas the frame's light is measured on.
    light_area: (u32, u32, u32, u32),
    /// The current frame's light against the references' scale.
    light: Light,
    /// The last frame's levels over `light_area` (`None` before a frame is measured, or
    /// when the references' levels are kept as selected).
    last_levels: Option<Levels>,
}

impl Tracker {
    /// A tracker for frames of the configured size.
    pub fn new(config: TrackerConfig) -> Result<Tracker, ConfigError> {
        config.validate()?;
        let fixed = Fixed::for_side(config.width.max(config.height));
        let origins = config.area_origins();
        let mut image = PaddedImage::new(config.width, config.height, PAD);
        image.set_smoothing(config.smoothing);
        Ok(Tracker {
            image,
            groups: [
                Group::new(&config, origins[0], fixed),
                Group::new(&config, origins[1], fixed),
            ],
            prediction: [DVec2::ZERO; 2],
            last_motion: Motion::NONE,
            pose: ImagePose::default(),
            tracking: false,
            frames: 0,
            samples: Vec::new(),
            samples_next: Vec::new(),
            refine_scratch: subpixel::FitPixels::default(),
            acquisition: Acquisition::default(),
            carried: 0,
            basis: Basis::Older,
            usual_sad: 0.0,
            light_area: (
                origins[0].0.min(origins[1].0),
                origins[0].1.min(origins[1].1),
                config.area_width + origins[0].0.abs_diff(origins[1].0),
                config.area_height + origins[0].1.abs_diff(origins[1].1),
            ),
            light: Light::SAME,
            last_levels: None,
            config,
        })
    }

    /// Corrects the lighting with a flat-field reference image of the configured size.
    pub fn set_flat_field(
        &mut self,
        reference: &GrayImage,
    ) -> Result<(), crate::image::ImageError> {
        self.image.set_flat_field(reference)
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The pose so far.
    pub fn pose(&self) -> ImagePose {
        self.pose
    }

    /// Replaces the pose (a correction from the absolute search); the motion of the next
    /// frames adds to it.
    pub fn set_pose(&mut self, pose: ImagePose) {
        self.pose = pose;
    }

    /// Starts afresh at `pose`, standing: the next frame selects new reference pixels (the
    /// vehicle was carried elsewhere, as to the start of a repeat).
    pub fn restart(&mut self, pose: ImagePose) {
        self.pose = pose;
        self.tracking = false;
        self.acquisition.disarm();
        self.carried = 0;
        self.prediction = [DVec2::ZERO; 2];
        self.last_motion = Motion::NONE;
    }

    /// Each group's reference pixels as `(x, y, illuminance)`, for display and tests.
    pub fn reference_pixels(&self, group: usize) -> Vec<(f64, f64, u8)> {
        let g = &self.groups[group.min(1)];
        (0..g.len())
            .map(|n| (g.position(n).x, g.position(n).y, g.intensity[n]))
            .collect()
    }

    /// Each group's reference pixels' positions into `out` (cleared first), for a live
    /// display: allocates only if `out` has too little room.
    pub fn reference_positions_into(&self, group: usize, out: &mut Vec<(f32, f32)>) {
        let g = &self.groups[group.min(1)];
        out.clear();
        out.extend((0..g.len()).map(|n| {
            let p = g.position(n);
            (p.x as f32, p.y as f32)
        }));
    }

    /// Takes the next frame: measures its motion, or says why it could not.
    pub fn process(&mut self, frame: &GrayImage) -> Result<Step, TrackError> {
        self.process_after(frame, 1)
    }

    /// Takes a frame `elapsed` frame periods after the last one taken (more than 1 when
    /// frames were dropped between them, as live when the machine stalls): the motion is
    /// predicted as the last frame's times `elapsed` (the vehicle keeps its speed over a
    /// few periods), and the motion found is divided by it again for the next prediction
    /// (decision 0013).
    pub fn process_after(&mut self, frame: &GrayImage, elapsed: u32) -> Result<Step, TrackError> {
        if frame.width() != self.config.width || frame.height() != self.config.height {
            return Err(TrackError::WrongSize {
                width: self.config.width,
                height: self.config.height,
                got_width: frame.width(),
                got_height: frame.height(),
            });
        }
        self.image.load(frame);
        // Sampled once the copy has brought the frame into the cache (20 µs before).
        let frozen = self.frozen(frame);
        let k = f64::from(elapsed.max(1));
        // Only a measured frame makes the prediction for the next one.
        let basis = std::mem::replace(&mut self.basis, Basis::Older);
        let index = self.frames;
        self.frames += 1;
        let mut step = Step {
            frame: index,
            pose: self.pose,
            ..Step::default()
        };
        if frozen {
            self.tracking = false;
            step.lost = Some(Lost::Frozen);
            self.carry_on(&mut step, elapsed);
            return Ok(step);
        }
        if !self.tracking {
            for g in &mut self.groups {
                g.select(&self.image);
            }
            self.light = Light::SAME;
            self.last_levels = self.levels((0, 0));
            self.usual_sad = 0.0;
            let texture = self
                .groups
                .iter()
                .map(Group::texture_dn)
                .fold(f32::MAX, f32::min);
            if texture < self.config.min_texture_dn {
                step.lost = Some(Lost::NoTexture);
                self.carry_on(&mut step, elapsed);
                return Ok(step);
            }
            // The prediction is kept from before a loss: the vehicle is likely still moving
            // as it was. The next frame is compared with this one as well, in case it is
            // not (decision 0014).
            self.acquisition.remember(&self.image);
            self.tracking = true;
            // Nothing to measure this frame's motion against.
            self.carry_on(&mut step, elapsed);
            return Ok(step);
        }

        let mut prediction = self.prediction.map(|t| clamp_prediction(t * k));
        let mut last_motion = Motion {
            t: clamp_prediction(self.last_motion.t * k),
            theta: self.last_motion.theta * k,
        };
        if let Some(found) = self.acquisition.find(&self.image)? {
            // The groups were selected on the last frame: nothing says the motion kept
            // from before is still the vehicle's (decision 0014).
            let kept = (prediction[0] + prediction[1]) / 2.0;
            let off = found - kept;
            if off.x.hypot(off.y) > ACQUIRED_PX {
                let found = clamp_prediction(found);
                prediction = [found; 2];
                last_motion.t = found;
            }
        }

        if let Some(last) = self.last_levels {
            // The same floor as the last frame's levels were measured on, where it moved to.
            let shift = (
                last_motion.t.x.round() as i32,
                last_motion.t.y.round() as i32,
            );
            if let Some(change) = self.levels(shift).and_then(|now| last.change_to(now)) {
                self.light = self.light.then(change);
            }
            self.last_levels = self.levels((0, 0));
            for g in &mut self.groups {
                g.set_light(self.light);
            }
        }

        // The paper: an integer search per group, each group's own motion. After a measured
        // frame the prediction is off by a fraction of a pixel and of a rotation step, so a
        // small window about it is searched first, and the paper's whole window only when its
        // minimum is not inside and distinct (decision 0017).
        let full = Window::full(&self.config);
        let near = (self.config.window == SearchWindow::NearFirst
            && basis == Basis::LastFrame
            && elapsed == 1)
            .then_some(Window {
                // No wider than the configured window.
                reach: NEAR_REACH_PX.min(full.reach),
                turns: NEAR_TURNS.min(full.turns),
                centre_rad: last_motion.theta,
            });
        let mut joint_motion = None;
        let mut motions = [Motion::NONE; 2];
        let mut at_edge = false;
        let (step_rad, min_quality) = (self.config.step_rad, self.config.min_quality);
        for (g, group) in self.groups.iter_mut().enumerate() {
            let mut window = near.unwrap_or(full);
            let mut found = group.search(&self.image, prediction[g], &window, step_rad)?;
            if window != full && !(found.inside(&window) && found.quality() >= min_quality) {
                window = full;
                found = group.search(&self.image, prediction[g], &window, step_rad)?;
            }
            at_edge |= found.at_translation_edge(&window);
            let start = subpixel::integer(&found, prediction[g], &window, step_rad);
            motions[g] = match self.config.subpixel {
                SubPixel::Parabola => {
                    subpixel::parabola(group, &found, start, self.config.step_rad)
                }
                SubPixel::None | SubPixel::Gradient => start,
            };
            let n = group.len() as f32;
            step.groups[g] = GroupMotion {
                translation_px: motions[g].t,
                rotation_rad: motions[g].theta,
                sad_per_px: found.best as f32 / n,
                quality: found.quality(),
                reselected: 0,
            };
        }
        step.quality = step.groups[0].quality.min(step.groups[1].quality);
        step.sad_per_px = step.groups[0].sad_per_px.max(step.groups[1].sad_per_px);
        // The floor matches its references about as well from frame to frame; a match
        // several times worse than usual is another part of the floor that looks alike
        // (along wood grain, 19 px from the truth with frames dropped unseen: 7.4 DN a
        // pixel against 2).
        let unusual = self.usual_sad > 0.0
            && step.sad_per_px > UNUSUAL_SAD_FACTOR * self.usual_sad + UNUSUAL_SAD_MARGIN_DN;
        let lost = if step.quality < self.config.min_quality {
            Some(Lost::Ambiguous)
        } else if step.sad_per_px > self.config.max_sad_per_px || unusual {
            Some(Lost::Mismatch)
        } else if at_edge {
            // A distinct match at the window's edge would be a confident wrong answer: the
            // floor moved farther than the prediction allowed for (decision 0016).
            Some(Lost::BeyondSearch)
        } else {
            None
        };
        if let Some(reason) = lost {
            // Start afresh on the next frame that has texture (a covered lens shows up
            // there as `NoTexture`).
            self.tracking = false;
            step.lost = Some(reason);
            self.carry_on(&mut step, elapsed);
            return Ok(step);
        }
        if self.config.subpixel == SubPixel::Gradient {
            // Beyond the paper: refine both groups together as one rigid motion about the
            // image centre, from the last frame's motion (the floor rarely accelerates by a
            // pixel a frame) or, should that fail, from the paper's combination of the
            // integer results.
            let (v, _) = self.combine(motions[0].t, motions[1].t);
            let predicted = last_motion;
            // The searched translation with the predicted rotation: the groups' integer
            // translations are too coarse to give a rotation (1 px over D is 0.5°).
            let searched = Motion {
                t: v,
                theta: predicted.theta,
            };
            let prior = subpixel::Prior::around(predicted);
            let centre = self.centre();
            let scratch = &mut self.refine_scratch;
            let mut refine = |start| {
                subpixel::gradient(
                    &self.groups,
                    centre,
                    &self.image,
                    start,
                    &prior,
                    self.config.step_rad,
                    scratch,
                )
            };
            let best = refine(predicted).or_else(|| refine(searched));
            let (joint, scale) = match best {
                Some((joint, scale, _)) => (joint, scale),
                None => {
                    // Keep going at the last frame's motion rather than trust the coarse
                    // result; the next frame measures from there.
                    step.unrefined = true;
                    (predicted, 0.0)
                }
            };
            step.scale_change = scale;
            joint_motion = Some(joint);
        }
        let centre = self.centre();
        for (g, &own) in motions.iter().enumerate() {
            // Where the group's centre went: the paper's v1, v2.
            let (origin, motion, scale) = match joint_motion {
                Some(joint) => (centre, joint, step.scale_change),
                None => (self.groups[g].centre, own, 0.0),
            };
            let t_g = moved(self.groups[g].centre, origin, motion, scale);
            let group = &mut self.groups[g];
            let (rounding, reselected) =
                group.apply(&self.image, origin, motion.t, motion.theta, scale);
            // Report the motion the stored coordinates actually made, so that their Q9.7
            // rounding does not add up over frames.
            let t = t_g + rounding;
            step.groups[g].translation_px = t;
            step.groups[g].rotation_rad = motion.theta;
            step.groups[g].reselected = reselected;
            self.prediction[g] = t / k;
        }
        let (v, omega) = self.combine(step.groups[0].translation_px, step.groups[1].translation_px);
        self.pose.integrate(v, omega);
        self.last_motion = Motion {
            t: v / k,
            theta: omega / k,
        };
        self.carried = 0;
        self.basis = Basis::LastFrame;
        self.usual_sad = if self.usual_sad == 0.0 {
            step.sad_per_px
        } else {
            0.9 * self.usual_sad + 0.1 * step.sad_per_px
        };
        step.translation_px = v;
        step.rotation_rad = omega;
        step.pose = self.pose;
        Ok(step)
    }

    /// A frame whose motion is not measured: the pose moves on at the last motion measured
    /// (times the periods elapsed), unless it has done so for [`MAX_CARRIED_FRAMES`] already.
    fn carry_on(&mut self, step: &mut Step, elapsed: u32) {
        let elapsed = elapsed.max(1);
        if self.carried.saturating_add(elapsed) > MAX_CARRIED_FRAMES {
            return;
        }
        if self.last_motion == Motion::NONE {
            return; // standing, or nothing measured yet
        }
        self.carried += elapsed;
        let k = f64::from(elapsed);
        let (v, omega) = (self.last_motion.t * k, self.last_motion.theta * k);
        self.pose.integrate(v, omega);
        step.translation_px = v;
        step.rotation_rad = omega;
        step.pose = self.pose;
        step.carried = true;
    }

    /// The current frame's levels over the tracking areas moved by `shift`, when the
    /// references' levels follow the light.
    fn levels(&self, shift: (i32, i32)) -> Option<Levels> {
        (self.config.brightness == Brightness::Followed)
            .then(|| Levels::measure(&self.image, self.light_area, shift))
    }

    /// The image centre, about which the frame's motion is expressed.
    fn centre(&self) -> DVec2 {
        DVec2::new(
            f64::from(self.config.width) / 2.0,
            f64::from(self.config.height) / 2.0,
        )
    }

    /// The paper's combination of the groups' translations `v1`, `v2` (at their rotation
    /// centres) into the frame's translation at the image centre and its rotation.
    fn combine(&self, v1: DVec2, v2: DVec2) -> (DVec2, f64) {
        let d = self.groups[1].centre.y - self.groups[0].centre.y;
        // The line from centre 1 to centre 2 turns from (0, D) to (0, D) + v2 − v1.
        let omega = (v1.x - v2.x).atan2(d + v2.y - v1.y);
        // The midpoint of the centres is the image centre, unless the areas are uneven.
        let (c, o) = (
            self.centre(),
            (self.groups[0].centre + self.groups[1].centre) / 2.0,
        );
        let v = (v1 + v2) / 2.0;
        let (s, co) = omega.sin_cos();
        let DVec2 { x: dx, y: dy } = c - o;
        // Move the translation from the midpoint to the image centre.
        (
            DVec2::new(v.x + co * dx - s * dy - dx, v.y + s * dx + co * dy - dy),
            omega,
        )
    }

    /// Whether `frame` repeats the previous frame exactly (sampled), remembering it.
    fn frozen(&mut self, frame: &GrayImage) -> bool {
        self.samples_next.clear();
        let w = frame.width() as usize;
        let mut k = 0usize;
        for y in 0..frame.height() {
            let row = frame.row(y);
            while k < w {
                self.samples_next.push(row[k]);
                k += FROZEN_SAMPLE;
            }
            k -= w;
        }
        let same = self.samples == self.samples_next;
        std::mem::swap(&mut self.samples, &mut self.samples_next);
        same
    }
}
