//! The frame step on a floor of value noise under an ideal camera on a straight line: a
//! person teaches 0.3 m, then the step repeats it, its commands moving the camera. Each
//! test checks one rule of the sequence against the camera's true position: registration
//! every 5 cm and the goal at STOP, a search at each registered image and eq. 5 applied to
//! what it finds (on the next frame and ten frames late), a search's turn far from the
//! odometry's left out, the legs' ends and the fresh
//! start at each, and the failsafes' order as the frame's inputs reach them.

use std::num::NonZeroU32;

use groundtrack_control::{Buttons, ControlParams, Drive, Link, Mode, StopReason};
use groundtrack_registry::{
    ExperienceMode, GroundImage, HeadingFrom, PathParams, SearchConfig, Source, TaughtPath,
};
use groundtrack_tracker::{GrayImage, ImagePose, TrackerConfig};

use super::*;
use crate::Searching;

const W: u32 = 256;
const H: u32 = 240;
const MM_PER_PX: f64 = 0.390625;
/// Frames a second: the camera's distance per frame at a speed.
const FPS: f64 = 60.0;
/// Where the camera's centre starts on the floor, floor pixels.
const START: (f64, f64) = (4000.0, 300.0);
/// The taught line's length: images at 0, 5, …, 30 cm.
const TAUGHT_M: f64 = 0.32;
/// The person's speed while teaching, and how fast they get there (from standing to
/// 8.5 px a frame at once, the relative search loses two frames' motion).
const TEACH_MPS: f64 = 0.2;
const TEACH_MPS2: f64 = 0.3;

/// A hashed level at lattice point `(i, j)`.
fn level(i: i64, j: i64) -> f64 {
    let mut x = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    x ^= x >> 29;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    f64::from((x >> 56) as u8)
}

/// The floor at `(x, y)` floor pixels: value noise on a 5 px lattice, interpolated, which
/// repeats nowhere.
fn floor(x: f64, y: f64) -> u8 {
    let (u, v) = (x / 5.0, y / 5.0);
    let (i, j) = (u.floor() as i64, v.floor() as i64);
    let (fx, fy) = (u - u.floor(), v - v.floor());
    let top = level(i, j) * (1.0 - fx) + level(i + 1, j) * fx;
    let bottom = level(i, j + 1) * (1.0 - fx) + level(i + 1, j + 1) * fx;
    (top * (1.0 - fy) + bottom * fy) as u8
}

/// The camera over the floor: its centre, floor pixels (heading along the floor's x).
#[derive(Clone, Copy, Debug)]
struct Camera {
    x: f64,
    y: f64,
}

impl Camera {
    fn at_start() -> Camera {
        Camera {
            x: START.0,
            y: START.1,
        }
    }

    /// The frame it takes as frame `seq`, with a sensor's noise of ±1 level (a camera
    /// whose frames repeat exactly is a frozen one, and lost).
    fn frame(&self, seq: u64) -> Vec<u8> {
        let (ox, oy) = (self.x - f64::from(W) / 2.0, self.y - f64::from(H) / 2.0);
        let noise = |u: u32, v: u32| level(i64::from(u) + (seq as i64) * 977, i64::from(v)) / 128.0;
        (0..H)
            .flat_map(|v| {
                (0..W).map(move |u| {
                    let level = f64::from(floor(ox + f64::from(u), oy + f64::from(v)));
                    (level + noise(u, v) - 1.0).clamp(0.0, 255.0) as u8
                })
            })
            .collect()
    }

    /// Moved `m` metres forward (negative: back). Forward is the floor's −x: the control's
    /// world x is the image's −x (`to_world`).
    fn drive(&mut self, m: f64) {
        self.x -= m * 1000.0 / MM_PER_PX;
    }

    /// Where it is as the estimate should say: in the first teach frame's pixels.
    fn truth(&self) -> ImagePose {
        ImagePose {
            x_px: self.x - START.0,
            y_px: self.y - START.1,
            theta_rad: 0.0,
        }
    }
}

/// How far `a` is from `b`, pixels.
fn off(a: &ImagePose, b: &ImagePose) -> f64 {
    (a.x_px - b.x_px).hypot(a.y_px - b.y_px)
}

fn localizer(path: TaughtPath) -> Localizer {
    localizer_taking(path, SearchConfig::default().heading)
}

/// [`localizer`] taking the searches' turns `heading`.
fn localizer_taking(path: TaughtPath, heading: HeadingFrom) -> Localizer {
    let flat = vec![128u8; (W * H) as usize];
    Localizer::new(
        path,
        &GrayImage::new(W, H, W as usize, &flat).unwrap(),
        TrackerConfig::for_frame(W, H),
        Searching {
            config: SearchConfig {
                heading,
                experiences: ExperienceMode::Learn,
                ..SearchConfig::default()
            },
            threads: 1,
            thread_start: Box::new(|_| {}),
        },
    )
    .unwrap()
}

/// A frame step driving the camera: its commands move it (ideally: at the speed asked, on
/// the line), lock-step — a search asked for on one frame is taken on the next — unless
/// results are held `late` frames.
struct Run {
    step: FrameStep,
    camera: Camera,
    seq: u64,
    asked: bool,
    late: Option<u64>,
}

impl Run {
    fn new(step: FrameStep, camera: Camera) -> Run {
        Run {
            step,
            camera,
            seq: 0,
            asked: false,
            late: None,
        }
    }

    /// One frame with these buttons and link; the camera moves as commanded.
    fn frame(&mut self, buttons: Buttons, link: Link) -> Stepped {
        self.frame_of(&self.camera.frame(self.seq), buttons, link)
    }

    fn frame_of(&mut self, pixels: &[u8], buttons: Buttons, link: Link) -> Stepped {
        let localizer = self.step.localizer_mut();
        let collected = match self.late {
            None if self.asked => localizer.collect(true),
            None => None,
            Some(late) => {
                if self.asked {
                    localizer.hold_finished(true);
                }
                localizer.collect_late(self.seq, late)
            }
        };
        let seen = Seen {
            seq: self.seq,
            image: GrayImage::new(W, H, W as usize, pixels).unwrap(),
            buttons,
            link,
        };
        let stepped = self
            .step
            .frame(&seen, Collection::Given(collected))
            .unwrap();
        self.seq += 1;
        self.asked = stepped.requested.is_some();
        if let Some(Drive::Steer { speed_mps, .. }) = stepped.decision.drive {
            self.camera.drive(speed_mps / FPS);
        }
        stepped
    }

    /// Frames with no button held until the job is done (at most `most`).
    fn until_done(&mut self, most: usize) -> Vec<Stepped> {
        let mut out = Vec::new();
        while out.len() < most {
            let s = self.frame(Buttons::default(), Link::Up);
            let done = s.job_done;
            out.push(s);
            if done {
                break;
            }
        }
        out
    }
}

const REC: Buttons = Buttons {
    rec: true,
    stop: false,
    play: false,
};
const STOP: Buttons = Buttons {
    rec: false,
    stop: true,
    play: false,
};
const PLAY: Buttons = Buttons {
    rec: false,
    stop: false,
    play: true,
};

/// Teaching: one frame standing, REC, the line driven, STOP. Every frame's step.
fn teach() -> (Vec<Stepped>, Run) {
    let step = FrameStep::teach(
        localizer(TaughtPath::new(PathParams::new(W, H, MM_PER_PX))),
        ControlParams::default(),
    );
    let mut run = Run::new(step, Camera::at_start());
    let mut steps = vec![run.frame(Buttons::default(), Link::Up)];
    steps.push(run.frame(REC, Link::Up));
    let (mut driven, mut speed) = (0.0, 0.0);
    while driven < TAUGHT_M {
        speed = TEACH_MPS.min(speed + TEACH_MPS2 / FPS);
        run.camera.drive(speed / FPS);
        driven += speed / FPS;
        steps.push(run.frame(Buttons::default(), Link::Up));
    }
    // STOP pressed rolling on.
    run.camera.drive(speed / FPS);
    steps.push(run.frame(STOP, Link::Up));
    (steps, run)
}

/// The taught path.
fn taught() -> TaughtPath {
    teach().1.step.into_localizer().into_path()
}

/// A repeat of `legs` legs from the start, the estimate put `offset` px beside the camera.
/// Not yet begun: PLAY is the caller's.
fn repeat(legs: u32, offset: (f64, f64)) -> Run {
    repeat_on(taught(), legs, offset, SearchConfig::default().heading)
}

/// [`repeat`] of `path`, the searches' turns taken `heading`.
fn repeat_on(path: TaughtPath, legs: u32, offset: (f64, f64), heading: HeadingFrom) -> Run {
    let start = path.start().unwrap();
    let at = ImagePose {
        x_px: start.x_px + offset.0,
        y_px: start.y_px + offset.1,
        ..start
    };
    let legs = NonZeroU32::new(legs).unwrap();
    let step = FrameStep::repeat(
        localizer_taking(path, heading),
        legs,
        Some(at),
        ControlParams::default(),
    );
    Run::new(step.unwrap(), Camera::at_start())
}

#[test]
fn recording_registers_an_image_every_5_cm_and_stop_sets_the_goal() {
    let (steps, run) = teach();
    assert_eq!(steps[0].mode, Mode::Idle);
    assert_eq!(steps[0].registered, None);
    assert!(!steps[0].job_done);
    // The image at REC, then one each time 5 cm (128 px) have passed.
    let registered: Vec<(usize, ImagePose)> = (steps.iter())
        .filter_map(|s| s.registered.map(|i| (i, s.estimate)))
        .collect();
    assert_eq!(steps[1].registered, Some(0));
    let indices: Vec<usize> = registered.iter().map(|r| r.0).collect();
    assert_eq!(indices, (0..7).collect::<Vec<_>>());
    // Image k where the estimate has travelled k·128 px, on the first frame past it.
    let per_frame_px = TEACH_MPS / FPS * 1000.0 / MM_PER_PX;
    for (k, pose) in &registered {
        let past = -pose.x_px - 128.0 * *k as f64;
        assert!(
            (-0.05..per_frame_px).contains(&past),
            "image {k} {past:.2} px past its place"
        );
    }
    // Nothing is searched while recording.
    assert!(steps.iter().all(|s| s.requested.is_none()));
    // The odometry on this floor: the estimate's error after 0.32 m, pixels (0.68
    // measured: 0.08 %).
    let last = steps.last().unwrap();
    let error = off(&last.estimate, &run.camera.truth());
    assert!(error < 1.0, "{error:.3} px off after {TAUGHT_M} m");
    // STOP ends the job and marks the goal where the estimate is.
    assert_eq!(last.mode, Mode::Idle);
    assert!(last.job_done);
    assert_eq!(last.goal, Some(last.estimate));
    assert!(steps[..steps.len() - 1].iter().all(|s| s.goal.is_none()));
    let path = run.step.localizer().path();
    assert_eq!(path.len(), 7);
    assert_eq!(path.goal(), last.goal);
}

#[test]
fn a_repeat_searches_each_registered_image_once_and_eq_5_corrects_the_estimate() {
    // The estimate starts 2 px (0.8 mm) beside the camera: the first accepted search
    // takes it back.
    let mut run = repeat(1, (0.0, 2.0));
    let mut steps = vec![run.frame(PLAY, Link::Up)];
    assert!(matches!(steps[0].mode, Mode::Repeating { .. }));
    steps.extend(run.until_done(2000));
    let requested: Vec<usize> = steps.iter().filter_map(|s| s.requested).collect();
    // The leg ends 10 mm short of the last image (the speed profile's stop), so that one
    // is never reached.
    assert_eq!(requested, (0..6).collect::<Vec<_>>());
    // Each result is taken on the frame after its request, and accepted.
    let collected: Vec<&Collected> = steps.iter().filter_map(|s| s.collected.as_ref()).collect();
    assert_eq!(collected.len(), 6);
    assert!(collected.iter().all(|c| c.applied));
    // Before the first correction the estimate is 2 px off; after it, within a hundredth
    // (0.004 measured), and it stays within the odometry's drift between images (0.11).
    let at = steps.iter().position(|s| s.collected.is_some()).unwrap();
    let lateral = |s: &Stepped| s.estimate.y_px;
    assert!((lateral(&steps[at - 1]) - 2.0).abs() < 0.01);
    assert!(
        lateral(&steps[at]).abs() < 0.01,
        "{:.3} px",
        lateral(&steps[at])
    );
    let worst = steps[at..]
        .iter()
        .map(|s| lateral(s).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.17, "{worst:.3} px off after the first correction");
}

#[test]
fn a_search_that_turns_far_from_the_odometry_turns_the_estimate_only_the_papers_way() {
    // Image 3 registered as if turned 2° (a search over leaves that moved since teaching
    // errs so, now and then): its search finds the estimate 2° off where the relative
    // search has it within a hundredth.
    let honest = taught();
    let mut path = TaughtPath::new(honest.params().clone());
    for (i, pose) in honest.poses().iter().enumerate() {
        let turned = ImagePose {
            theta_rad: pose.theta_rad + if i == 3 { 2f64.to_radians() } else { 0.0 },
            ..*pose
        };
        path.push(&GroundImage {
            pose: turned,
            pixels: *honest.pixels(i),
        });
    }
    path.set_goal(honest.goal().unwrap());
    let worst_heading = |heading| {
        let mut run = repeat_on(path.clone(), 1, (0.0, 0.0), heading);
        let mut steps = vec![run.frame(PLAY, Link::Up)];
        steps.extend(run.until_done(2000));
        let third = (steps.iter().filter_map(|s| s.collected.as_ref()))
            .find(|c| c.outcome.image_index == 3)
            .map(|c| c.applied);
        assert_eq!(third, Some(true), "{heading:?}");
        (steps
            .iter()
            .map(|s| s.estimate.theta_rad.to_degrees().abs()))
        .fold(0.0, f64::max)
    };
    // The paper's eq. 5 takes the turn whole (2.02° measured); the filter leaves it out
    // (beyond 3 σ), the estimate's heading at most the odometry's 0.018° off.
    let whole = worst_heading(HeadingFrom::Search);
    assert!((1.9..2.1).contains(&whole), "{whole:.3}°");
    let filtered = worst_heading(HeadingFrom::Filtered);
    assert!(filtered < 0.027, "{filtered:.4}°");
}

#[test]
fn results_ten_frames_late_are_applied_with_the_motion_since() {
    let mut run = repeat(1, (0.0, 2.0));
    run.late = Some(10);
    run.frame(PLAY, Link::Up);
    let steps = run.until_done(2000);
    // The frame after PLAY's is frame 1.
    let taken: Vec<(u64, &Stepped)> = (steps.iter().enumerate())
        .filter(|(_, s)| s.collected.is_some())
        .map(|(i, s)| (i as u64 + 1, s))
        .collect();
    assert!(taken.len() >= 6, "{} results taken", taken.len());
    for (seq, s) in &taken {
        let c = s.collected.as_ref().unwrap();
        assert!(c.applied);
        assert_eq!(c.outcome.frame_seq + 10, *seq);
    }
    let taken: Vec<&Stepped> = taken.into_iter().map(|(_, s)| s).collect();
    // The first took the 2 px back, though the vehicle had moved 10 frames on (0.004
    // measured), and each later one held it (0.09).
    let y = taken[0].estimate.y_px;
    assert!(y.abs() < 0.01, "{y:.3} px off after a late correction");
    let worst = taken
        .iter()
        .map(|s| s.estimate.y_px.abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.14, "{worst:.3} px off after a late correction");
}

#[test]
fn legs_end_standing_at_each_end_and_the_next_starts_afresh() {
    let mut run = repeat(2, (0.0, 0.0));
    run.frame(PLAY, Link::Up);
    let steps = run.until_done(4000);
    let ends: Vec<usize> = (steps.iter().enumerate())
        .filter(|(_, s)| s.decision.leg_done)
        .map(|(i, _)| i)
        .collect();
    assert_eq!(ends.len(), 2, "legs ended at frames {ends:?}");
    // The first leg ends 10 mm short of the last image, the second 10 mm short of the
    // first, each standing: this camera follows the speed asked at once, so the vehicle
    // creeps (0.29 mm a frame) to the profile's stop 10 mm short (9.70 and 9.91 mm
    // measured), where a lagging one would roll on to the end.
    let x_mm = |p: &ImagePose| -p.x_px * MM_PER_PX;
    let poses = run.step.localizer().path().poses();
    let short = |i: usize, image: usize| (x_mm(&steps[i].estimate) - x_mm(&poses[image])).abs();
    for (end, image) in [(ends[0], 6), (ends[1], 0)] {
        let short = short(end, image);
        println!("{short:.2} mm short");
        assert!((9.6..=10.05).contains(&short), "{short:.2} mm");
    }
    assert_eq!(steps[ends[0]].decision.drive, Some(Drive::Stop));
    // The frame after a leg's end is a new first frame: no motion measured, no quality.
    assert_eq!(steps[ends[0] + 1].step.quality, 0.0);
    assert_eq!(
        steps[ends[0] + 1].step.translation_px.to_array(),
        [0.0, 0.0]
    );
    // The way back searches the images in reverse, from the one before the last: standing
    // 10 mm short of the last, the vehicle leaves it behind unreached.
    let back: Vec<usize> = steps[ends[0]..]
        .iter()
        .filter_map(|s| s.requested)
        .collect();
    assert_eq!(back, (1..6).rev().collect::<Vec<_>>());
    let last = steps.last().unwrap();
    assert!(last.job_done);
    assert_eq!(last.mode, Mode::Idle);
}

#[test]
fn the_link_and_the_tracking_stop_the_vehicle_the_link_first() {
    let blank = vec![128u8; (W * H) as usize];
    // A link lost while repeating stops it, and the wheels stay stopped.
    let mut run = repeat(1, (0.0, 0.0));
    run.frame(PLAY, Link::Up);
    for _ in 0..30 {
        assert!(
            run.frame(Buttons::default(), Link::Up)
                .decision
                .stopped
                .is_none()
        );
    }
    let s = run.frame(Buttons::default(), Link::Down);
    assert_eq!(s.decision.stopped, Some(StopReason::LinkLost));
    assert_eq!(s.decision.drive, Some(Drive::Stop));
    let next = run.frame(Buttons::default(), Link::Up);
    assert!(matches!(next.mode, Mode::Stopped(StopReason::LinkLost)));
    assert_eq!(next.decision.drive, Some(Drive::Stop));
    assert!(next.job_done);
    // A floor without texture: the tracking is lost, and so is the link: the link's.
    let mut run = repeat(1, (0.0, 0.0));
    run.frame(PLAY, Link::Up);
    for _ in 0..30 {
        run.frame(Buttons::default(), Link::Up);
    }
    let both = run.frame_of(&blank, Buttons::default(), Link::Down);
    assert!(both.step.lost.is_some());
    assert_eq!(both.decision.stopped, Some(StopReason::LinkLost));
    // The tracking alone.
    let mut run = repeat(1, (0.0, 0.0));
    run.frame(PLAY, Link::Up);
    for _ in 0..30 {
        run.frame(Buttons::default(), Link::Up);
    }
    let lost = run.frame_of(&blank, Buttons::default(), Link::Up);
    assert_eq!(lost.decision.stopped, Some(StopReason::TrackingLost));
}

#[test]
fn an_image_found_clearly_is_kept_at_its_pose_and_searched_with_it_the_next_time() {
    let mut run = repeat(2, (0.0, 0.0));
    run.frame(PLAY, Link::Up);
    let steps = run.until_done(4000);
    let end = (steps.iter()).position(|s| s.decision.leg_done).unwrap();
    let legs: [Vec<&Collected>; 2] = [&steps[..=end], &steps[end + 1..]]
        .map(|leg| leg.iter().filter_map(|s| s.collected.as_ref()).collect());
    // The first leg: the taught images alone, each found clearly kept.
    assert!(legs[0].len() >= 6, "{} searches", legs[0].len());
    for c in &legs[0] {
        assert_eq!((c.outcome.source, c.outcome.looks), (Source::Taught, 1));
        assert!(c.applied && c.kept, "image {}", c.outcome.image_index);
    }
    // The way back: each image searched with its experience beside it; none kept again
    // (one an image a repeat).
    for c in &legs[1] {
        assert_eq!(c.outcome.looks, 2);
        assert!(c.applied && !c.kept, "image {}", c.outcome.image_index);
    }
    let path = run.step.into_localizer().into_path();
    assert_eq!(path.experiences().total(), legs[0].len());
    assert_eq!(path.experiences().fresh().count(), legs[0].len());
    // Each is the ground at its image's pose: the floor has not changed, so it is the
    // registered image again, within the resampling's blur (0.76 DN a pixel at most, measured).
    let mut worst: f64 = 0.0;
    for e in path.experiences().all() {
        let i = e.image as usize;
        assert_eq!(e.pose, path.poses()[i]);
        let taught = path.pixels(i);
        let diff: u32 = (e.pixels.iter().zip(taught))
            .map(|(&a, &b)| u32::from(a.abs_diff(b)))
            .sum();
        worst = worst.max(f64::from(diff) / e.pixels.len() as f64);
    }
    println!("experiences off their images by {worst:.2} DN a pixel at most");
    assert!(worst < 1.2, "{worst:.2} DN a pixel");
}

#[test]
fn a_search_that_moves_the_estimate_far_from_the_odometry_teaches_nothing() {
    // Image 3 registered 3 mm beside where its pixels were taken: a floor that only looks
    // alike there. Its search is accepted (nothing in the images says it is wrong) and
    // moves the estimate 3 mm; kept, it would teach every later repeat the wrong place.
    let honest = taught();
    let aside_px = 3.0 / honest.params().mm_per_px;
    let mut path = TaughtPath::new(honest.params().clone());
    for (i, pose) in honest.poses().iter().enumerate() {
        let moved = ImagePose {
            y_px: pose.y_px + if i == 3 { aside_px } else { 0.0 },
            ..*pose
        };
        path.push(&GroundImage {
            pose: moved,
            pixels: *honest.pixels(i),
        });
    }
    path.set_goal(honest.goal().unwrap());
    let mut run = repeat_on(path, 1, (0.0, 0.0), HeadingFrom::Filtered);
    run.frame(PLAY, Link::Up);
    let steps = run.until_done(2000);
    let collected: Vec<&Collected> = steps.iter().filter_map(|s| s.collected.as_ref()).collect();
    let wrong = collected
        .iter()
        .find(|c| c.outcome.image_index == 3)
        .unwrap();
    let moved_px = off(&wrong.outcome.estimate, &wrong.corrected_then);
    assert!(
        wrong.applied && moved_px > 0.9 * aside_px,
        "moved {moved_px:.1} px"
    );
    assert!(!wrong.kept);
    // The others, found where the odometry has them, are kept; image 4's search (the
    // estimate put back 3 mm by it) is not.
    let kept: Vec<usize> = (collected.iter())
        .filter(|c| c.kept)
        .map(|c| c.outcome.image_index)
        .collect();
    assert!(!kept.contains(&3) && !kept.contains(&4), "{kept:?}");
    assert!(
        kept.len() + 2 >= collected.len(),
        "{kept:?} of {}",
        collected.len()
    );
    let path = run.step.into_localizer().into_path();
    assert_eq!(path.experiences().count(3), 0);
}
