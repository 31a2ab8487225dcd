//! The relative search says when it cannot see: a covered lens and a frozen camera give
//! `lost` (with the reason), no large false motion, and tracking resumes when texture
//! returns; meanwhile the pose carries on at the last motion. Frames dropped between two
//! it is given do not lose it when it is told.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use crate::common::{
    Odometry, Script, StepErrors, floor_scenario, run_with, straight, tracker_for,
};
use groundtrack_sim::{Floor, Material, SimConfig, SimWorld};
use groundtrack_tracker::{GrayImage, Lost};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame};

/// Drives 3 m straight on wood at cruise speed; `tamper` may change frame k.
fn drive(tamper: impl FnMut(usize, &mut Frame)) -> Odometry {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    drive_on(&floor, 26, 3.0, tamper)
}

/// Drives `distance_m` straight on `floor` at `throttle`; `tamper` may change frame k.
fn drive_on(
    floor: &Floor,
    throttle: i8,
    distance_m: f64,
    tamper: impl FnMut(usize, &mut Frame),
) -> Odometry {
    let mut world = SimWorld::new(floor_scenario(floor.clone()), SimConfig::default());
    let mut tracker = tracker_for(&world);
    run_with(
        &mut world,
        &mut tracker,
        &Script {
            throttle,
            steer: straight,
            distance_m,
        },
        tamper,
    )
}

/// How far (px) the pose at frame `to` is from the truth, beyond how far it was at `from`.
fn drift(o: &Odometry, from: usize, to: usize) -> f64 {
    let off = |k: usize| {
        let (t, e) = (o.truth[k], o.steps[k].pose);
        (e.x_px - t.0, e.y_px - t.1)
    };
    let (a, b) = (off(from), off(to));
    (b.0 - a.0).hypot(b.1 - a.1)
}

/// Frame-to-frame translation errors after `from`, pixels, over `count` frames.
fn motion_errors(o: &Odometry, from: usize, count: usize) -> impl Iterator<Item = f64> + '_ {
    (from..from + count).map(|k| {
        let (t0, t1) = (o.truth[k - 1], o.truth[k]);
        let (e0, e1) = (o.steps[k - 1].pose, o.steps[k].pose);
        let true_step = (t1.0 - t0.0).hypot(t1.1 - t0.1);
        let est_step = (e1.x_px - e0.x_px).hypot(e1.y_px - e0.y_px);
        (true_step - est_step).abs()
    })
}

/// The worst frame-to-frame translation error after `from` over `count` frames, pixels.
fn worst_motion_error(o: &Odometry, from: usize, count: usize) -> f64 {
    motion_errors(o, from, count).fold(0.0, f64::max)
}

/// Asserts that over `carried` frames moved by the last motion measured (on frame
/// `last`) the pose drifted from the truth by no more than that motion's own error would
/// make it, plus 0.1 px for the truth's changes in speed: carry-on adds no error of its own.
/// (The last motion's error is one draw of the tracker's frame-to-frame error, which the
/// caller bounds after the gap; a bound on the drift alone would bound that one draw.)
fn assert_carried_drift(o: &Odometry, drifted: f64, carried: usize, last: usize) {
    let own = carried as f64 * worst_motion_error(o, last, 1);
    println!(
        "drift over {carried} carried frames: {drifted:.2} px ({own:.2} px from the last motion's error)"
    );
    assert!(
        drifted <= own + 0.1,
        "{drifted:.2} px over {carried} frames"
    );
}

#[test]
fn covered_lens_is_lost_carried_over_and_recovers() {
    // 0.5 s under a dark cover: only read noise around 4 DN.
    let (start, frames) = (100, 35);
    let o = drive(|k, f| {
        if (start..start + frames).contains(&k) {
            for (i, p) in f.data.iter_mut().enumerate() {
                *p = 2 + (((i * 2654435761 + k * 97) >> 16) % 5) as u8;
            }
        }
    });
    let lost: Vec<_> = o.steps[start..start + frames]
        .iter()
        .map(|s| s.lost)
        .collect();
    println!("lost while covered: {:?}", &lost[..4]);
    assert!(
        lost.iter()
            .all(|l| matches!(l, Some(Lost::NoTexture | Lost::Mismatch | Lost::Ambiguous)))
    );
    // While covered, and on the frame the groups are selected anew, the pose carries on at
    // the last motion (decision 0015): it is as far from the truth after as before.
    let resume = start + frames;
    assert!(o.steps[start..=resume].iter().all(|s| s.carried));
    let drifted = drift(&o, start - 1, resume);
    assert_carried_drift(&o, drifted, frames + 1, start - 1); // 0.41 px measured
    // Tracking resumes at once and measures the motion again.
    assert!(o.steps[resume].lost.is_none() && o.steps[resume + 1].lost.is_none());
    let err = worst_motion_error(&o, resume + 2, 200);
    println!("worst frame-to-frame error after the cover: {err:.3} px");
    assert!(err <= 0.15, "{err:.3} px"); // 0.09–0.10 px measured
    assert_eq!(o.lost_frames, frames);
}

#[test]
fn frozen_camera_is_lost_carried_over_and_recovers() {
    let (start, frames) = (100, 10);
    let mut held: Option<Frame> = None;
    let o = drive(|k, f| {
        if k == start - 1 {
            held = Some(f.clone());
        } else if (start..start + frames).contains(&k) {
            f.data.copy_from_slice(&held.as_ref().unwrap().data);
        }
    });
    assert!(
        o.steps[start..start + frames]
            .iter()
            .all(|s| s.lost == Some(Lost::Frozen))
    );
    let resume = start + frames;
    let drifted = drift(&o, start - 1, resume);
    assert_carried_drift(&o, drifted, frames, start - 1); // 0.13 px measured
    assert!(o.steps[resume + 1].lost.is_none());
    let err = worst_motion_error(&o, resume + 2, 200);
    println!("worst frame-to-frame error after the freeze: {err:.3} px");
    assert!(err <= 0.15, "{err:.3} px"); // 0.09–0.10 px measured
}

#[test]
fn blank_floor_is_lost_from_the_start() {
    let mut world = SimWorld::new(
        floor_scenario(Floor::uniform(
            groundtrack_sim::Texture::from_texels("blank", 64, 64, 0.39, &[150; 64 * 64]).unwrap(),
        )),
        SimConfig::default(),
    );
    let mut tracker = tracker_for(&world);
    let o = run_with(
        &mut world,
        &mut tracker,
        &Script {
            throttle: 26,
            steer: straight,
            distance_m: 0.3,
        },
        |_, _| {},
    );
    assert_eq!(o.lost_frames, o.frames, "every frame lost");
    assert!(o.steps.iter().all(|s| s.lost == Some(Lost::NoTexture)));
    assert_eq!(o.steps.last().unwrap().pose.x_px, 0.0);
}

/// Drives 2 m of S-curves on wood at cruise speed and hands the tracker every frame but
/// those of `dropped` (first frame, how many), each taken frame with the periods since the
/// last one when `told`. The worst error (px, against the truth's motion between the
/// frames taken) of a step not lost, and the frames lost.
fn with_frames_dropped(dropped: &[(usize, usize)], told: bool) -> (f64, usize) {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    let mut world = SimWorld::new(floor_scenario(floor), SimConfig::default());
    let mut tracker = tracker_for(&world);
    let mm_per_px = world.config().camera.mm_per_px;
    let mut frame = Frame::new(world.width(), world.height());
    let (mut worst, mut lost, mut k, mut elapsed) = (0.0f64, 0, 0, 1);
    let mut steps = StepErrors::default();
    while world.truth().distance_m < 2.0 {
        let steer = common::s_curves(world.truth().distance_m);
        let command = DriveCommand::from_units(steer, -steer, 26.0);
        world.send(&command).unwrap();
        world.capture(&mut frame).unwrap();
        let skip = dropped.iter().any(|&(at, n)| (at..at + n).contains(&k));
        k += 1;
        if skip {
            elapsed += 1;
            continue;
        }
        let view = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        );
        let step = if told {
            tracker.process_after(&view.unwrap(), elapsed).unwrap()
        } else {
            tracker.process(&view.unwrap()).unwrap()
        };
        elapsed = 1;
        lost += usize::from(step.lost.is_some());
        let error = steps.next(world.truth().camera, step.pose, mm_per_px);
        if let (Some(error), None) = (error, step.lost) {
            worst = worst.max(error);
        }
    }
    (worst, lost)
}

/// Frames dropped live (the machine stalled the real-time thread while the camera went
/// on): told how many periods passed, the tracker predicts the motion over all of them and
/// keeps its lock; not told, the motion of two frames (19 px at cruise speed) lies outside
/// its ±8 px search around one frame's, and the frame is lost rather than taken to move
/// wrongly (the best match lies at the window's edge; decision 0016). Four periods (38 px)
/// is as far as its padded working image lets it predict. With the default camera's
/// flicker the tracker, not told, once took a match along the grain 19 px from the truth,
/// as distinct as 0.46 but with a SAD of 7.4 DN a pixel where it had been 2: a match that
/// much worse than usual is a mismatch, and lost (0.126 px at worst, 3 lost, measured).
#[test]
fn dropped_frames_keep_the_lock_when_the_gap_is_known() {
    let dropped = [(100, 1), (200, 2), (300, 3)];
    let (worst, lost) = with_frames_dropped(&dropped, true);
    println!("told of the gaps: worst step error {worst:.3} px, {lost} lost");
    assert_eq!(lost, 0);
    assert!(worst <= 0.28, "{worst:.3} px");
    let (worst, lost) = with_frames_dropped(&dropped, false);
    println!("not told: worst step error {worst:.3} px, {lost} lost");
    assert!(lost > 0, "no frame lost");
    assert!(worst <= 0.19, "a step {worst:.3} px off was not lost");
}

/// What covers the floor for a while.
#[derive(Clone, Copy, Debug)]
enum Gap {
    /// The lens covered: read noise only.
    Black,
    /// The camera stalls: the frame before, again and again.
    Frozen,
    /// Glare: every pixel at 255.
    Saturated,
}

/// At 0.9 m/s (33 px a frame) the floor goes for 1, 5 and 30 frames — black, frozen or
/// saturated — on wood, concrete and the rock photograph: the pose carries on across the
/// gap at the last motion, and from the second frame after it every step is within 0.5 px
/// of the truth's again (issue 13, point 2).
#[test]
fn after_frames_without_floor_at_speed_it_locks_again() {
    let rock =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures/rock_ufoai.png");
    let floors = [
        (
            "wood",
            Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap()),
        ),
        (
            "concrete",
            Floor::uniform(Material::Concrete.generate(1, 2048).unwrap()),
        ),
        (
            "rock",
            Floor::uniform(
                groundtrack_sim::Texture::from_png(
                    "rock",
                    &std::fs::read(&rock).unwrap(),
                    0.390625,
                )
                .unwrap(),
            ),
        ),
    ];
    let start = 80;
    let (mut worst_step, mut worst_drift) = (0.0f64, 0.0f64);
    for (name, floor) in &floors {
        for gap in [Gap::Black, Gap::Frozen, Gap::Saturated] {
            for frames in [1, 5, 30] {
                let mut held: Option<Frame> = None;
                let o = drive_on(floor, 90, 1.9, |k, f| {
                    if k == start - 1 {
                        held = Some(f.clone());
                    } else if (start..start + frames).contains(&k) {
                        match gap {
                            Gap::Black => f.data.iter_mut().enumerate().for_each(|(i, p)| {
                                *p = 2 + (((i * 2654435761 + k * 97) >> 16) % 5) as u8;
                            }),
                            Gap::Frozen => f.data.copy_from_slice(&held.as_ref().unwrap().data),
                            Gap::Saturated => f.data.fill(255),
                        }
                    }
                });
                let resume = start + frames;
                // No confident wrong answer (issue 13, point 3): a step off by more than
                // a pixel says it is lost, or carried on without being measured.
                for k in 1..o.steps.len() {
                    let error = worst_motion_error(&o, k, 1);
                    let s = &o.steps[k];
                    assert!(
                        error <= 1.0 || s.lost.is_some() || s.carried,
                        "{name} {gap:?} {frames}: step {k} {error:.2} px off, quality {:.2}",
                        s.quality
                    );
                }
                assert!(
                    o.steps[start..start + frames]
                        .iter()
                        .all(|s| s.lost.is_some() && s.carried),
                    "{name} {gap:?} {frames}: not lost and carried over while covered"
                );
                let steps = worst_motion_error(&o, resume + 1, 20);
                let drifted = drift(&o, start - 1, resume);
                println!(
                    "{name:9} {gap:?} {frames:2} frames: drift {drifted:.2} px, then worst step {steps:.3} px"
                );
                worst_step = worst_step.max(steps);
                worst_drift = worst_drift.max(drifted);
            }
        }
    }
    println!(
        "worst step after a gap {worst_step:.3} px, worst drift across one {worst_drift:.2} px"
    );
    // Measured: 0.30 px, 9.1 px (0.9 % of the 1020 px driven over 30 frames).
    assert!(worst_step <= 0.45, "{worst_step:.3} px");
    assert!(worst_drift <= 14.0, "{worst_drift:.2} px");
}
