//! The relative search says when it cannot see: a covered lens and a frozen camera give
//! `lost` (with the reason), no large false motion, and tracking resumes when texture
//! returns. Frames dropped between two it is given do not lose it when it is told.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::{Odometry, Script, floor_scenario, run_with, straight, tracker_for};
use groundtrack_tracker::{GrayImage, Lost};
use groundtrack_vehicle::sim::{Floor, Material, SimConfig, SimWorld, expected_image_motion};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame};

/// Drives 3 m straight on wood at cruise speed; `tamper` may change frame k.
fn drive(tamper: impl FnMut(usize, &mut Frame)) -> Odometry {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    let mut world = SimWorld::new(floor_scenario(floor), SimConfig::default());
    let mut tracker = tracker_for(&world);
    run_with(
        &mut world,
        &mut tracker,
        &Script {
            throttle: 26,
            steer: straight,
            distance_m: 3.0,
        },
        tamper,
    )
}

/// Frame-to-frame translation error after `from`, pixels: the worst over `count` frames.
fn worst_motion_error(o: &Odometry, from: usize, count: usize) -> f64 {
    (from..from + count)
        .map(|k| {
            let (t0, t1) = (o.truth[k - 1], o.truth[k]);
            let (e0, e1) = (o.steps[k - 1].pose, o.steps[k].pose);
            let true_step = (t1.0 - t0.0).hypot(t1.1 - t0.1);
            let est_step = (e1.x_px - e0.x_px).hypot(e1.y_px - e0.y_px);
            (true_step - est_step).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn covered_lens_is_lost_without_false_motion_and_recovers() {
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
    // No motion is made up while covered: the pose holds.
    let (before, after) = (o.steps[start - 1].pose, o.steps[start + frames - 1].pose);
    assert!((after.x_px - before.x_px).hypot(after.y_px - before.y_px) < 1.0);
    // Tracking resumes at once and measures the motion again.
    let resume = start + frames;
    assert!(o.steps[resume].lost.is_none() && o.steps[resume + 1].lost.is_none());
    let err = worst_motion_error(&o, resume + 2, 200);
    println!("worst frame-to-frame error after the cover: {err:.3} px");
    assert!(err <= 0.15, "{err:.3} px"); // 0.09–0.10 px measured
    assert_eq!(o.lost_frames, frames);
}

#[test]
fn frozen_camera_is_lost_without_false_motion_and_recovers() {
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
    let (before, after) = (o.steps[start - 1].pose, o.steps[start + frames - 1].pose);
    assert!((after.x_px - before.x_px).hypot(after.y_px - before.y_px) < 1e-9);
    let resume = start + frames;
    assert!(o.steps[resume + 1].lost.is_none());
    let err = worst_motion_error(&o, resume + 2, 200);
    println!("worst frame-to-frame error after the freeze: {err:.3} px");
    assert!(err <= 0.15, "{err:.3} px"); // 0.09–0.10 px measured
}

#[test]
fn blank_floor_is_lost_from_the_start() {
    let mut world = SimWorld::new(
        floor_scenario(Floor::uniform(
            groundtrack_vehicle::sim::Texture::from_texels("blank", 64, 64, 0.39, &[150; 64 * 64])
                .unwrap(),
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
/// last one when `told`. The worst step error (px, against the truth's motion between the
/// frames taken) and the frames lost.
fn with_frames_dropped(dropped: &[(usize, usize)], told: bool) -> (f64, usize) {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    let mut world = SimWorld::new(floor_scenario(floor), SimConfig::default());
    let mut tracker = tracker_for(&world);
    let mm_per_px = world.config().camera.mm_per_px;
    let mut frame = Frame::new(world.width(), world.height());
    let (mut worst, mut lost, mut k, mut elapsed) = (0.0f64, 0, 0, 1);
    let mut first = None;
    let mut last: Option<((f64, f64), (f64, f64))> = None;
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
        let camera = world.truth().camera;
        let truth = expected_image_motion(first.get_or_insert(camera), &camera, mm_per_px);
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
        let now = ((truth.0, truth.1), (step.pose.x_px, step.pose.y_px));
        if let Some((t0, e0)) = last {
            let error =
                ((now.1.0 - e0.0) - (now.0.0 - t0.0)).hypot((now.1.1 - e0.1) - (now.0.1 - t0.1));
            worst = worst.max(error);
        }
        last = Some(now);
    }
    (worst, lost)
}

/// Frames dropped live (the machine stalled the real-time thread while the camera went
/// on): told how many periods passed, the tracker predicts the motion over all of them and
/// keeps its lock; not told, the motion of two frames (19 px at cruise speed) lies outside
/// its ±8 px search around one frame's. Four periods (38 px) is as far as its padded
/// working image lets it predict.
#[test]
fn dropped_frames_keep_the_lock_when_the_gap_is_known() {
    let dropped = [(100, 1), (200, 2), (300, 3)];
    let (worst, lost) = with_frames_dropped(&dropped, true);
    println!("told of the gaps: worst step error {worst:.3} px, {lost} lost");
    assert_eq!(lost, 0);
    assert!(worst <= 0.28, "{worst:.3} px");
    let (worst, lost) = with_frames_dropped(&dropped, false);
    println!("not told: worst step error {worst:.3} px, {lost} lost");
    assert!(lost > 0 || worst > 1.0, "{worst:.3} px, {lost} lost");
}
