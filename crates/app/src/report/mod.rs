//! The report of a run (ARCHITECTURE.md, `sim` / `replay` report JSON): built frame by frame on
//! the monitor thread from the real-time thread's records, with the truth where the
//! simulator knows it. Lengths in mm, angles in degrees, times in ms.

pub mod trace;
pub mod vehicle;

use groundtrack_control::{Direction, Mode, Pose2, nearest_on};
use groundtrack_geometry::wrap_angle;
use groundtrack_registry::{IMAGE_BYTES, Source, Taken};
use groundtrack_sim::{ChangeFacts, expected_image_motion};
use groundtrack_tracker::ImagePose;
use serde::Serialize;

use crate::record::{FrameRecord, SearchRecord};
use crate::report::trace::{SearchFacts, Stage, Trace};
use crate::report::vehicle::VehicleFacts;
use crate::runtime::pipeline::Monitor;
use crate::stats::{Histogram, MeanMax, MeanP99Max, Stats};
use groundtrack_localize::to_world;

/// An accepted correction that moves the estimate this much farther from the truth is a
/// false acceptance (ARCHITECTURE.md, report JSON).
const FALSE_ACCEPT_MM: f64 = 2.0;

/// The report JSON.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// The floor: "procedural" or the texture files given.
    pub texture: String,
    /// Seed of the simulated world.
    pub seed: u64,
    /// The simulated vehicle (`null` for a real one).
    pub vehicle: Option<VehicleFacts>,
    /// How the simulated floor changed since teaching (`null` where it does not change by
    /// days: every scenario but outdoor, and a real floor).
    pub floor_change: Option<FloorChangeFacts>,
    /// Frames processed.
    pub frames: u64,
    /// Simulated (or logged) seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// `sim_seconds / wall_seconds`.
    pub realtime_factor: f64,
    /// The taught route.
    pub teach: Teach,
    /// The repeat.
    pub repeat: Repeat,
    /// The absolute search.
    pub absolute_search: AbsoluteSearch,
    /// The relative search.
    pub relative_search: RelativeSearch,
    /// Frames whose command went out more than one frame period after the frame came in.
    pub frame_deadline_misses: u64,
    /// Of those, the ones late while the machine had stopped running us (a virtual
    /// machine's host taking the CPU away), which no code of ours can prevent.
    pub frame_deadline_misses_in_machine_stalls: u64,
    /// Times the machine stopped running us for 5 ms or more (at once, or in a burst).
    pub machine_stalls: u64,
    /// Frame in → command out.
    pub latency_ms: MeanP99Max,
    /// Frames the camera dropped because the real-time thread was behind.
    pub frames_dropped: u64,
    /// Of those, the ones dropped while the machine had stopped running us.
    pub frames_dropped_in_machine_stalls: u64,
    /// Frames the camera never delivered (the gaps in its sequence numbers).
    pub frames_missing: u64,
    /// Frame records the monitor missed.
    pub records_dropped: u64,
    /// Images the MCAP log left out because the disk was behind (`null` without a log).
    pub log_images_dropped: Option<u64>,
    /// Why the vehicle stopped on its own, if it did.
    pub stopped: Option<String>,
}

/// The simulated floor's change since teaching (`groundtrack_sim::floor_change`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FloorChangeFacts {
    /// Days since teaching (1: the next day).
    pub day: u32,
    /// Leaves per square metre (mean), and the share of the next day's still there.
    pub leaves_per_m2: f64,
    /// See `leaves_per_m2`.
    pub day_1_leaves_left: f64,
    /// Dirt specks per square metre (mean).
    pub dirt_per_m2: f64,
    /// Scuffed spots per square metre.
    pub scuffs_per_m2: f64,
    /// The light: the floor's levels × this gain, plus `light_offset` DN.
    pub light_gain: f32,
    /// See `light_gain`.
    pub light_offset: f32,
    /// Wet patches along the path, and the share of its length they cover.
    pub wet_patches: usize,
    /// See `wet_patches`.
    pub wet_share: f64,
    /// Stretches of sand, and their total length, metres.
    pub sand_stretches: usize,
    /// See `sand_stretches`.
    pub sand_m: f64,
}

impl From<&ChangeFacts> for FloorChangeFacts {
    fn from(c: &ChangeFacts) -> Self {
        FloorChangeFacts {
            day: c.day,
            leaves_per_m2: c.leaves_per_m2,
            day_1_leaves_left: c.day_1_leaves_left,
            dirt_per_m2: c.dirt_per_m2,
            scuffs_per_m2: c.scuffs_per_m2,
            light_gain: c.look.0,
            light_offset: c.look.1,
            wet_patches: c.wet_patches,
            wet_share: c.wet_share,
            sand_stretches: c.sand_stretches,
            sand_m: c.sand_m,
        }
    }
}

/// Teaching.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Teach {
    /// True distance driven while recording, metres.
    pub distance_m: f64,
    /// Ground images registered.
    pub images: usize,
    /// Bytes of one registered image.
    pub bytes_per_image: usize,
    /// Odometry's length error over the taught route, percent (`None` without truth).
    pub odometry_distance_error_pct: Option<f64>,
    /// Odometry's heading error at the goal per metre taught.
    pub odometry_heading_drift_deg_per_m: Option<f64>,
}

/// Repeating. Deviations are taken from 0.5 m into each leg to 5 cm before its end.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Repeat {
    /// Legs asked for.
    pub legs: u32,
    /// Legs driven to their end.
    pub completed_legs: u32,
    /// Times the body started touching a gate's pole.
    pub gate_collisions: u32,
    /// True offset from the taught path (`None` when the taught truth is unknown).
    pub deviation_mm: Option<MeanMax>,
    /// The same on the legs driven forward (`None` too when none was).
    pub deviation_forward_mm: Option<MeanMax>,
    /// The same on the legs driven backwards (`None` too when none was).
    pub deviation_reverse_mm: Option<MeanMax>,
    /// Where the deviation was largest (`None` when the taught truth is unknown).
    pub deviation_peak: Option<DeviationPeak>,
    /// L as the robot sees it (paper Fig. 12).
    pub measured_deviation_mm: MeanMax,
    /// True heading difference from the taught path.
    pub heading_deviation_deg: Option<MeanMax>,
    /// The corrections found (paper Fig. 13).
    pub localization_error_mm: MeanMax,
    /// How far each corrected estimate was from the truth, relative to its registered
    /// image.
    pub true_localization_error_mm: Option<MeanMax>,
}

/// Where the vehicle was farthest from the taught path, and how long it had been driving
/// on the odometry alone then.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DeviationPeak {
    /// The deviation there, mm.
    pub mm: f64,
    /// The leg (0: the first repeated).
    pub leg: u32,
    /// "forward" or "reverse".
    pub direction: &'static str,
    /// How far along the taught path from its start, metres (true).
    pub along_taught_m: f64,
    /// Metres driven since the last correction accepted (since the repeat began, when none
    /// was yet).
    pub since_correction_m: f64,
    /// Metres driven between that correction and the one before it: the stretch on the
    /// odometry alone it ended.
    pub gap_before_correction_m: f64,
    /// How far that correction moved the estimate, mm.
    pub correction_mm: f64,
}

/// The absolute search.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AbsoluteSearch {
    /// Asked for.
    pub attempted: u64,
    /// Which quadrants had to agree (`search.quadrant_rule`'s names).
    pub quadrant_rule: &'static str,
    /// How an accepted search's turn was taken (`search.heading`'s names).
    pub heading: &'static str,
    /// Accepted and applied.
    pub accepted: u64,
    /// Of those, accepted from three quadrants, the fourth left out.
    pub accepted_three: u64,
    /// ... and from two, the other two left out.
    pub accepted_two: u64,
    /// Whether the path learnt (`search.experiences`'s names).
    pub experiences: &'static str,
    /// Of the accepted, accepted against an experience (not the image as taught).
    pub accepted_experience: u64,
    /// Experiences kept in this run (appended to the path's file, when it has one).
    pub experiences_kept: u64,
    /// Experiences the path held when the repeat began.
    pub experiences_before: usize,
    /// Looks searched at once per search (the image as taught and its experiences).
    pub looks: MeanMax,
    /// Each pixel's difference counted at most this much, DN (`search.cap_dn`: 255, in
    /// full).
    pub cap_dn: u8,
    /// Rejected (quadrants disagreed, out of range, no texture, failed).
    pub rejected: u64,
    /// Replaced by a newer request before they ran.
    pub skipped: u64,
    /// Accepted corrections that moved the estimate more than 2 mm away from the truth.
    pub false_accepted: u64,
    /// Time of one search.
    pub ms: MeanP99Max,
    /// Frames from the frame searched to the one its result was taken on (1: the next).
    pub taken_frames_after: MeanMax,
}

/// The relative search over the run: its time, and the frames on which it measured no
/// motion (the tracker then carries the pose on at the last motion for a while).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RelativeSearch {
    /// Mean, p99, max.
    pub ms: MeanP99Max,
    /// Frames lost (no texture, ambiguous, a mismatch, a frozen camera).
    pub lost_frames: u64,
}

/// Builds a [`Report`] from frame records (the monitor of a run).
#[derive(Clone, Debug, Default)]
pub struct ReportBuilder {
    mm_per_px: f64,
    origin: Option<Pose2>,
    frames: u64,
    /// The first and the last frame's time of the job under way.
    first_ns: Option<u64>,
    last_ns: u64,
    /// The time the jobs before it spanned ([`ReportBuilder::end_job`]), without the waits
    /// between them.
    earlier_jobs_ns: u64,
    // Teaching.
    teach_start: Option<(f64, Pose2)>,
    teach_end: Option<(f64, Pose2, Pose2)>,
    odometry_m: f64,
    last_estimate: Option<Pose2>,
    // The true camera pose at each registration, and the estimate registered.
    taught_truth: Vec<Pose2>,
    taught_estimate: Vec<Pose2>,
    // Repeating.
    legs_done: u32,
    deviation: Stats,
    /// The deviation on forward legs and on reverse ones.
    deviation_by_direction: [Stats; 2],
    /// The largest deviation while repeating, so far.
    peak: Option<DeviationPeak>,
    /// The true distance driven at the last accepted correction, or when the repeat began.
    corrected_at_m: Option<f64>,
    /// The metres between that correction and the one before it, and how far it moved the
    /// estimate (mm).
    last_correction: (f64, f64),
    measured: Stats,
    heading: Stats,
    found: Stats,
    true_error: Stats,
    attempted: u64,
    accepted: u64,
    accepted_three: u64,
    accepted_two: u64,
    accepted_experience: u64,
    experiences_kept: u64,
    looks: Stats,
    rejected: u64,
    false_accepted: u64,
    search_ms: Histogram,
    taken_after: Stats,
    relative_ms: Histogram,
    lost_frames: u64,
    /// The run's course, when asked for.
    trace: Option<Box<Trace>>,
}

impl ReportBuilder {
    /// The builder, keeping the run's course too (for `eval`'s figures).
    pub fn with_trace(self) -> ReportBuilder {
        ReportBuilder {
            trace: Some(Box::default()),
            ..self
        }
    }

    /// The run's course, when it was kept.
    pub fn take_trace(&mut self) -> Option<Trace> {
        self.trace.take().map(|t| *t)
    }

    /// What the simulator knew of the path taught (none for a real one).
    pub fn taught(&self) -> Option<Taught> {
        Some(Taught {
            origin: self.origin?,
            truth: self.taught_truth.clone(),
            estimate: self.taught_estimate.clone(),
        })
        .filter(|t| !t.truth.is_empty())
    }

    /// The builder of a repeat of a path taught in another run of the same simulated world,
    /// `taught` what that run knew of it: the deviation from it is measured as when
    /// teaching and repeating in one run.
    pub fn repeating(self, taught: Taught) -> ReportBuilder {
        ReportBuilder {
            origin: Some(taught.origin),
            taught_truth: taught.truth,
            taught_estimate: taught.estimate,
            ..self
        }
    }

    /// A builder for a camera of `mm_per_px`.
    pub fn new(mm_per_px: f64) -> ReportBuilder {
        ReportBuilder {
            mm_per_px,
            ..ReportBuilder::default()
        }
    }

    /// Ends a job: the time until the next job's first frame (`run` waiting for REC or PLAY,
    /// the frames unprocessed) is not counted in `sim_seconds`, as the pipeline's wall
    /// clock does not count it in `wall_seconds`.
    pub fn end_job(&mut self) {
        if let Some(first) = self.first_ns.take() {
            self.earlier_jobs_ns += self.last_ns.saturating_sub(first);
        }
    }

    /// The true pose in the control's frame (that of the first frame's camera).
    fn true_pose(&mut self, camera: &Pose2) -> Pose2 {
        let origin = *self.origin.get_or_insert(*camera);
        let (x_px, y_px, theta_rad) = expected_image_motion(&origin, camera, self.mm_per_px);
        let image = ImagePose {
            x_px,
            y_px,
            theta_rad,
        };
        to_world(&image, self.mm_per_px)
    }

    fn world(&self, p: &ImagePose) -> Pose2 {
        to_world(p, self.mm_per_px)
    }

    fn search(&mut self, s: &SearchRecord, mode: Mode, distance_m: Option<f64>) {
        if let (true, Mode::Repeating { leg, direction }) = (self.trace.is_some(), mode) {
            let truth = s.truth.map(|t| self.true_pose(&t.camera));
            let true_mm = truth
                .filter(|_| !self.taught_truth.is_empty())
                .map(|t| path_offset(&self.taught_truth, &t).0 * 1000.0);
            let facts = SearchFacts {
                applied: s
                    .applied
                    .then(|| (self.world(&s.before), self.world(&s.after))),
                found_mm: (s.found)
                    .and_then(|f| f.offset)
                    .map(|o| o.t_px.x.hypot(o.t_px.y) * self.mm_per_px),
                distance_m,
                true_mm,
            };
            if let Some(trace) = &mut self.trace {
                trace.searched((leg, direction), facts);
            }
        }
        self.looks.add(s.looks as f64);
        self.experiences_kept += u64::from(s.kept);
        if !s.applied {
            self.rejected += 1;
            return;
        }
        if matches!(s.source, Source::Experience { .. }) {
            self.accepted_experience += 1;
        }
        self.accepted += 1;
        match s.found.map(|f| f.taken) {
            Some(Taken::Three { .. }) => self.accepted_three += 1,
            Some(Taken::Two { .. }) => self.accepted_two += 1,
            _ => {}
        }
        if let Some(at_m) = distance_m {
            let gap_m = self.corrected_at_m.map_or(0.0, |before| at_m - before);
            let moved_mm = self.world(&s.before).distance(&self.world(&s.after)) * 1000.0;
            self.last_correction = (gap_m, moved_mm);
            self.corrected_at_m = Some(at_m);
        }
        if let Some(o) = s.found.and_then(|f| f.offset) {
            self.found.add(o.t_px.x.hypot(o.t_px.y) * self.mm_per_px);
        }
        let Some(truth) = s.truth else { return };
        let (Some(&taught), Some(&registered)) = (
            self.taught_truth.get(s.image_index),
            self.taught_estimate.get(s.image_index),
        ) else {
            return;
        };
        let truth = self.true_pose(&truth.camera);
        let true_offset = relative(&taught, &truth);
        let error = |p: &ImagePose| {
            let offset = relative(&registered, &self.world(p));
            (offset.0 - true_offset.0).hypot(offset.1 - true_offset.1) * 1000.0
        };
        let (before, after) = (error(&s.before), error(&s.after));
        self.true_error.add(after);
        if after - before > FALSE_ACCEPT_MM {
            self.false_accepted += 1;
        }
    }

    /// The peak of `off_m` at `truth`, `distance_m` driven, on `leg`.
    fn peak_at(
        &self,
        off_m: f64,
        leg: u32,
        direction: Direction,
        distance_m: f64,
        truth: &Pose2,
    ) -> DeviationPeak {
        let taught = &self.taught_truth;
        let along_taught_m = nearest_on(taught, truth).map_or(0.0, |(_, on)| {
            let before: f64 = taught
                .windows(2)
                .take(on.segment)
                .map(|w| w[0].distance(&w[1]))
                .sum();
            before + on.along.clamp(0.0, 1.0) * taught[on.segment].distance(&taught[on.segment + 1])
        });
        DeviationPeak {
            mm: off_m * 1000.0,
            leg,
            direction: match direction {
                Direction::Forward => "forward",
                Direction::Reverse => "reverse",
            },
            along_taught_m,
            since_correction_m: distance_m - self.corrected_at_m.unwrap_or(distance_m),
            gap_before_correction_m: self.last_correction.0,
            correction_mm: self.last_correction.1,
        }
    }

    /// The report so far, with what only the caller knows.
    pub fn report(&self, run: RunFacts) -> Report {
        let this_job_ns = self
            .first_ns
            .map_or(0, |first| self.last_ns.saturating_sub(first));
        let sim_seconds = (self.earlier_jobs_ns + this_job_ns) as f64 / 1e9;
        let teach = match (self.teach_start, self.teach_end) {
            (Some((d0, _)), Some((d1, estimate, truth))) => {
                let distance_m = d1 - d0;
                let known = distance_m > 0.0;
                let turn = wrap_angle(estimate.theta_rad - truth.theta_rad).to_degrees();
                Teach {
                    distance_m,
                    images: self.taught_truth.len(),
                    bytes_per_image: IMAGE_BYTES,
                    odometry_distance_error_pct: known
                        .then(|| (self.odometry_m - distance_m) / distance_m * 100.0),
                    odometry_heading_drift_deg_per_m: known.then(|| turn.abs() / distance_m),
                }
            }
            _ => Teach {
                images: run.images,
                bytes_per_image: IMAGE_BYTES,
                ..Teach::default()
            },
        };
        let truth_known = !self.taught_truth.is_empty();
        let if_known = |s: &Stats| truth_known.then(|| s.mean_max());
        let if_driven = |s: &Stats| if_known(s).filter(|_| s.count() > 0);
        Report {
            scenario: run.scenario,
            texture: run.texture,
            seed: run.seed,
            vehicle: run.vehicle,
            floor_change: run.floor_change.as_ref().map(FloorChangeFacts::from),
            frames: self.frames,
            sim_seconds,
            wall_seconds: run.wall_seconds,
            realtime_factor: sim_seconds / run.wall_seconds.max(1e-9),
            teach,
            repeat: Repeat {
                legs: run.legs,
                completed_legs: self.legs_done,
                gate_collisions: run.gate_collisions,
                deviation_mm: if_known(&self.deviation),
                deviation_forward_mm: if_driven(&self.deviation_by_direction[0]),
                deviation_reverse_mm: if_driven(&self.deviation_by_direction[1]),
                deviation_peak: self.peak.clone().filter(|_| truth_known),
                measured_deviation_mm: self.measured.mean_max(),
                heading_deviation_deg: if_known(&self.heading),
                localization_error_mm: self.found.mean_max(),
                true_localization_error_mm: if_known(&self.true_error),
            },
            absolute_search: AbsoluteSearch {
                attempted: self.attempted,
                quadrant_rule: run.quadrant_rule,
                heading: run.heading,
                accepted: self.accepted,
                accepted_three: self.accepted_three,
                accepted_two: self.accepted_two,
                experiences: run.experiences,
                accepted_experience: self.accepted_experience,
                experiences_kept: self.experiences_kept,
                experiences_before: run.experiences_before,
                looks: self.looks.mean_max(),
                cap_dn: run.cap_dn,
                rejected: self.rejected,
                skipped: run.searches_skipped,
                false_accepted: self.false_accepted,
                ms: self.search_ms.summary(),
                taken_frames_after: self.taken_after.mean_max(),
            },
            relative_search: RelativeSearch {
                ms: self.relative_ms.summary(),
                lost_frames: self.lost_frames,
            },
            frame_deadline_misses: run.deadline_misses,
            frame_deadline_misses_in_machine_stalls: run.deadline_misses_in_stalls,
            machine_stalls: run.machine_stalls,
            latency_ms: run.latency_ms,
            frames_dropped: run.frames_dropped,
            frames_dropped_in_machine_stalls: run.frames_dropped_in_stalls,
            frames_missing: run.frames_missing,
            records_dropped: run.records_dropped,
            log_images_dropped: run.log_images_dropped,
            stopped: run.stopped,
        }
    }
}

impl Monitor for ReportBuilder {
    fn record(&mut self, r: &FrameRecord) {
        self.frames += 1;
        self.first_ns.get_or_insert(r.timestamp_ns);
        self.last_ns = r.timestamp_ns;
        self.relative_ms.add(r.relative_ms);
        self.lost_frames += u64::from(r.lost);
        let estimate = self.world(&r.estimate);
        let truth = r.truth.map(|t| (t.distance_m, self.true_pose(&t.camera)));
        let moved = self
            .last_estimate
            .replace(estimate)
            .map_or(0.0, |p| p.distance(&estimate));
        if r.mode == Mode::Recording {
            self.odometry_m += moved;
            if let Some((distance, truth)) = truth {
                self.teach_start.get_or_insert((distance, truth));
                self.teach_end = Some((distance, estimate, truth));
                if r.registered.is_some() {
                    self.taught_truth.push(truth);
                    self.taught_estimate.push(estimate);
                    if let Some(trace) = &mut self.trace {
                        trace.registered(estimate, Some(truth));
                    }
                }
            }
        }
        if r.requested.is_some() {
            self.attempted += 1;
        }
        if let Some(s) = &r.search {
            self.search_ms.add(s.ms);
            self.taken_after
                .add(r.seq.saturating_sub(s.searched_seq) as f64);
            self.search(s, r.mode, truth.map(|t| t.0));
        }
        if r.decision.leg_done {
            self.legs_done += 1;
        }
        if let Some(trace) = &mut self.trace {
            let stage = match r.mode {
                Mode::Recording => Some(Stage::Teaching),
                Mode::Repeating { leg, direction } => Some(Stage::Leg(leg, direction)),
                Mode::Idle | Mode::Stopped(_) => None,
            };
            if let Some(stage) = stage {
                trace.frame(stage, estimate, truth, r.decision.measured);
            }
            if let Some(dev) = r.decision.deviation {
                trace.measured(dev.lateral_px * self.mm_per_px);
            }
        }
        if let (Mode::Repeating { .. }, Some((distance, _))) = (r.mode, truth) {
            self.corrected_at_m.get_or_insert(distance);
        }
        if let (true, Some(dev)) = (r.decision.measured, r.decision.deviation) {
            self.measured.add(dev.lateral_px.abs() * self.mm_per_px);
            if let (Some((distance, truth)), false) = (truth, self.taught_truth.is_empty()) {
                let (off_m, heading_rad) = path_offset(&self.taught_truth, &truth);
                self.deviation.add(off_m * 1000.0);
                if let Mode::Repeating { leg, direction } = r.mode {
                    self.deviation_by_direction[usize::from(direction == Direction::Reverse)]
                        .add(off_m * 1000.0);
                    if self.peak.as_ref().is_none_or(|p| off_m * 1000.0 > p.mm) {
                        self.peak = Some(self.peak_at(off_m, leg, direction, distance, &truth));
                    }
                }
                self.heading.add(heading_rad.abs().to_degrees());
            }
        }
    }
}

/// The truth of a path taught in simulation: where its images truly were and where the
/// estimate had them, in the frame of the first frame's camera (`origin`, world).
#[derive(Clone, Debug, PartialEq)]
pub struct Taught {
    /// The camera's true pose on the first frame.
    pub origin: Pose2,
    /// Each registered image's true pose.
    pub truth: Vec<Pose2>,
    /// ... and its estimated pose.
    pub estimate: Vec<Pose2>,
}

/// What the report needs from outside the frame records.
#[derive(Clone, Debug, Default)]
pub struct RunFacts {
    /// Scenario name.
    pub scenario: String,
    /// "procedural" or the texture files.
    pub texture: String,
    /// Seed.
    pub seed: u64,
    /// The simulated vehicle.
    pub vehicle: Option<VehicleFacts>,
    /// How the simulated floor changed since teaching.
    pub floor_change: Option<ChangeFacts>,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Legs asked for.
    pub legs: u32,
    /// Images of the path repeated (when it was not taught in this run).
    pub images: usize,
    /// Pole contacts.
    pub gate_collisions: u32,
    /// Searches replaced before they ran.
    pub searches_skipped: u64,
    /// The absolute search's quadrant rule, by name.
    pub quadrant_rule: &'static str,
    /// How an accepted search's turn was taken, by name.
    pub heading: &'static str,
    /// Whether the path learnt, by name.
    pub experiences: &'static str,
    /// Experiences the path held when the repeat began.
    pub experiences_before: usize,
    /// The absolute search's cap on a pixel's difference, DN.
    pub cap_dn: u8,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Deadline misses during machine stalls.
    pub deadline_misses_in_stalls: u64,
    /// Machine stalls.
    pub machine_stalls: u64,
    /// Frame in → command out.
    pub latency_ms: MeanP99Max,
    /// Frames dropped by the camera.
    pub frames_dropped: u64,
    /// Of those, the ones dropped in machine stalls.
    pub frames_dropped_in_stalls: u64,
    /// Frames the camera never delivered.
    pub frames_missing: u64,
    /// Records the monitor missed.
    pub records_dropped: u64,
    /// Images the log left out, when there is a log.
    pub log_images_dropped: Option<u64>,
    /// Why the vehicle stopped on its own.
    pub stopped: Option<String>,
}

/// `b` seen from `a`: the displacement in `a`'s axes, metres.
fn relative(a: &Pose2, b: &Pose2) -> (f64, f64) {
    let (s, c) = a.theta_rad.sin_cos();
    let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
    (c * dx + s * dy, -s * dx + c * dy)
}

/// Distance (metres) from `p` to the taught path through `points` (an arc between each two,
/// as the curve law takes it: `groundtrack_control::TaughtCurve`), and `p`'s heading
/// against the path's there (radians); infinite for fewer than two points.
pub fn path_offset(points: &[Pose2], p: &Pose2) -> (f64, f64) {
    nearest_on(points, p).map_or((f64::INFINITY, 0.0), |(d, on)| (d, on.heading_rad))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_measured_across_the_nearest_segment() {
        let at = |x_m, y_m, theta_rad| Pose2 {
            x_m,
            y_m,
            theta_rad,
        };
        let path = [at(0.0, 0.0, 0.0), at(1.0, 0.0, 0.0), at(2.0, 1.0, 0.5)];
        let (d, h) = path_offset(
            &path,
            &Pose2 {
                x_m: 0.5,
                y_m: -0.004,
                theta_rad: 0.01,
            },
        );
        assert!((d - 0.004).abs() < 1e-12 && (h - 0.01).abs() < 1e-12);
        assert!((wrap_angle(3.1 - -3.1) - (6.2 - std::f64::consts::TAU)).abs() < 1e-12);
        let (x, y) = relative(
            &Pose2 {
                x_m: 1.0,
                y_m: 1.0,
                theta_rad: std::f64::consts::FRAC_PI_2,
            },
            &Pose2 {
                x_m: 1.0,
                y_m: 2.0,
                theta_rad: 0.0,
            },
        );
        assert!((x - 1.0).abs() < 1e-12 && y.abs() < 1e-12);
    }

    #[test]
    fn the_peak_says_where_it_was_and_how_far_from_the_last_correction() {
        use groundtrack_control::{Decision, Deviation};
        use groundtrack_vehicle::Truth;
        let mut b = ReportBuilder::new(0.4);
        let at = |x_m: f64, y_m: f64, distance_m: f64| Truth {
            seq: 0,
            t_s: 0.0,
            vehicle: Pose2::default(),
            camera: Pose2 {
                x_m,
                y_m,
                theta_rad: 0.0,
            },
            speed_mps: 0.0,
            distance_m,
            scale: 1.0,
        };
        // Taught: half a metre along x, an image every 5 cm.
        for i in 0..=10 {
            let x_m = f64::from(i) * 0.05;
            b.record(&FrameRecord {
                mode: Mode::Recording,
                truth: Some(at(x_m, 0.0, x_m)),
                registered: Some(i as usize),
                ..FrameRecord::blank()
            });
        }
        // Repeated 1, 3 and 2 mm to the side at 0.1, 0.4 and 0.45 m, a correction of 1 mm
        // at 0.2.
        let leg = Mode::Repeating {
            leg: 0,
            direction: Direction::Forward,
        };
        let measured = Decision {
            measured: true,
            deviation: Some(Deviation {
                lateral_px: 0.0,
                heading_deg: 0.0,
            }),
            ..Decision::default()
        };
        for (x_m, y_m) in [(0.1, 0.001), (0.2, 0.0), (0.4, 0.003), (0.45, 0.002)] {
            let search = (x_m == 0.2).then(|| SearchRecord {
                image_index: 4,
                searched_seq: 0,
                found: None,
                ms: 1.0,
                applied: true,
                source: Source::Taught,
                looks: 1,
                kept: false,
                before: ImagePose::default(),
                after: ImagePose {
                    y_px: 2.5,
                    ..ImagePose::default()
                },
                truth: None,
            });
            b.record(&FrameRecord {
                mode: leg,
                truth: Some(at(x_m, y_m, 1.0 + x_m)),
                search,
                decision: measured,
                ..FrameRecord::blank()
            });
        }
        let peak = b.report(RunFacts::default()).repeat.deviation_peak.unwrap();
        assert!((peak.mm - 3.0).abs() < 1e-6, "{peak:?}");
        assert_eq!((peak.leg, peak.direction), (0, "forward"));
        assert!((peak.along_taught_m - 0.4).abs() < 1e-6, "{peak:?}");
        assert!((peak.since_correction_m - 0.2).abs() < 1e-9, "{peak:?}");
        // The repeat began at 1.1 m driven, the correction came at 1.2.
        assert!(
            (peak.gap_before_correction_m - 0.1).abs() < 1e-9,
            "{peak:?}"
        );
        assert!((peak.correction_mm - 1.0).abs() < 1e-9, "{peak:?}");
    }

    #[test]
    fn the_wait_between_jobs_is_not_simulated_time() {
        let mut b = ReportBuilder::new(0.4);
        let frame = |t_s: f64| FrameRecord {
            timestamp_ns: (t_s * 1e9) as u64,
            ..FrameRecord::blank()
        };
        for t_s in [1.0, 1.5, 3.0] {
            b.record(&frame(t_s));
        }
        b.end_job();
        // PLAY pressed ten seconds later.
        for t_s in [13.0, 14.0] {
            b.record(&frame(t_s));
        }
        let r = b.report(RunFacts {
            wall_seconds: 3.0,
            ..RunFacts::default()
        });
        assert_eq!(r.sim_seconds, 3.0);
        assert_eq!(r.realtime_factor, 1.0);
    }
}
