//! `groundtrack track` on frames of known motion: the CSV has ARCHITECTURE.md's columns, frame 0
//! is the identity, and every pose follows the true image motion.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use groundtrack_sim::{Floor, Material, SimConfig, SimWorld, expected_image_motion};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame};

fn save(path: &std::path::Path, f: &Frame) {
    image::save_buffer(path, &f.data, f.width, f.height, image::ColorType::L8).unwrap();
}

#[test]
fn track_follows_frames_of_known_motion() {
    let dir = common::temp_dir("track");
    let floor = Floor::uniform(Material::Asphalt.generate(2, 2048).unwrap());
    let mut world = SimWorld::new(common::floor_scenario(floor), SimConfig::default());
    save(
        &dir.join("flat.png"),
        &world.config().camera.flat_field(200.0),
    );
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir).unwrap();
    // A gentle left turn at cruise speed, 150 frames.
    world
        .send(&DriveCommand {
            steer_front: 20,
            steer_rear: -20,
            throttle: 26,
        })
        .unwrap();
    let mut truth = Vec::new();
    let mut frame = Frame::new(512, 480);
    for k in 0..150 {
        world.capture(&mut frame).unwrap();
        save(&frames_dir.join(format!("f{k:04}.png")), &frame);
        truth.push(world.truth().camera);
    }
    std::fs::write(frames_dir.join("notes.txt"), "not a frame").unwrap();
    let out = dir.join("track.csv");
    let status = common::output_within(
        common::binary()
            .args(["track", "--frames"])
            .arg(&frames_dir)
            .arg("--flat-field")
            .arg(dir.join("flat.png"))
            .arg("--out")
            .arg(&out),
        common::LIMIT,
    )
    .status;
    assert!(status.success());
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("frame,x_px,y_px,theta_deg,x_mm,y_mm,quality,micros")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 150);
    assert_eq!(&rows[0][..6], &[0.0; 6]);
    // Position within 0.3 % of the distance so far and 0.3 px (0.6 of 0.5 % and 0.5 px),
    // heading within 0.03°: the signs and the pose convention are right.
    let mut worst = (0.0f64, 0.0f64);
    for (row, cam) in rows.iter().zip(&truth) {
        let (x, y, th) = expected_image_motion(&truth[0], cam, 0.390625);
        worst.0 = worst
            .0
            .max((row[1] - x).hypot(row[2] - y) / (0.005 * x.hypot(y) + 0.5));
        worst.1 = worst.1.max((row[3] - th.to_degrees()).abs());
        assert!(
            (row[4] - row[1] * 0.390625).abs() < 1e-3,
            "x_mm is x_px in mm"
        );
        assert!(row[7] >= 1.0, "micros measured");
    }
    let last = rows.last().unwrap();
    println!(
        "after {:.1} px: worst position error {:.2} of the bound, heading error {:.4}°",
        last[1].hypot(last[2]),
        worst.0,
        worst.1
    );
    assert!(last[1] < -1000.0, "moved about 1400 px");
    // Measured: 0.37 of the position bound, 0.019° of heading.
    assert!(worst.0 < 0.6 && worst.1 < 0.03, "{worst:?}");
}

#[test]
fn a_frame_of_another_size_is_named() {
    let dir = common::temp_dir("track-bad");
    save(&dir.join("a.png"), &Frame::new(512, 480));
    save(&dir.join("b.png"), &Frame::new(320, 240));
    let o = common::output_within(
        common::binary().args(["track", "--frames"]).arg(&dir),
        common::LIMIT,
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("b.png") && err.contains("320x240"), "{err}");

    let empty = common::temp_dir("track-empty");
    let o = common::output_within(
        common::binary().args(["track", "--frames"]).arg(&empty),
        common::LIMIT,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no PNG frames"));
}

/// A lens covered for three frames mid-drive: `track` names the gap on stderr and what the
/// pose did across it (carried on at the last motion), and the CSV still has every frame.
#[test]
fn a_gap_in_the_floor_is_named() {
    let dir = common::temp_dir("track-gap");
    let floor = Floor::uniform(Material::Concrete.generate(1, 2048).unwrap());
    let mut world = SimWorld::new(common::floor_scenario(floor), SimConfig::default());
    let command = DriveCommand::from_units(0.0, 0.0, 50.0);
    world.send(&command).unwrap();
    let mut frame = Frame::new(512, 480);
    for k in 0..12 {
        world.capture(&mut frame).unwrap();
        if (5..8).contains(&k) {
            // Under a dark cover: read noise only.
            for (i, p) in frame.data.iter_mut().enumerate() {
                *p = 2 + (((i * 2654435761 + k * 97) >> 16) % 5) as u8;
            }
        }
        save(&dir.join(format!("f{k:04}.png")), &frame);
    }
    let out = dir.join("track.csv");
    let o = common::output_within(
        common::binary()
            .args(["track", "--frames"])
            .arg(&dir)
            .arg("--out")
            .arg(&out),
        common::LIMIT,
    );
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("frames 5-7 lost (Ambiguous, NoTexture): the pose carried on at the last"),
        "{err}"
    );
    assert!(err.contains("tracking was lost on 3 of 12 frames"), "{err}");
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().count(), 13);
}
