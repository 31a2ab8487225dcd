//! Teaching with the real pieces: the virtual pilot drives the `indoor` route (13.37 m,
//! the paper's 268 images), the tracker follows, the registrar registers a ground image
//! every 0.05 m of estimated travel into a path file, and the file reads back whole.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use groundtrack_registry::{
    Geometry, GroundImage, HalfImage, IMAGE_BYTES, PathParams, PathWriter, Registrar, path_file,
};
use groundtrack_sim::{PilotStage, Scenario, SimConfig, SimWorld};
use groundtrack_tracker::GrayImage;
use groundtrack_vehicle::{Camera, Frame};

#[test]
fn teaching_indoor_registers_an_image_every_5_cm() {
    let mut world = SimWorld::new(Scenario::build("indoor", 1).unwrap(), SimConfig::default());
    let camera = world.config().camera.clone();
    let mut tracker = common::tracker_for(&world);
    let mut half = HalfImage::new(Geometry::new(camera.width, camera.height).unwrap());
    let ff = camera.flat_field(200.0);
    half.set_flat_field(
        &GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).unwrap(),
    )
    .unwrap();
    let params = PathParams::new(camera.width, camera.height, camera.mm_per_px);
    let dir = common::temp_dir("registration");
    let file = dir.join("indoor.path");
    let mut writer = PathWriter::create(&file, &params).unwrap();
    writer.set_sync(false);
    let mut registrar = Registrar::new(&params);
    let mut frame = Frame::new(camera.width, camera.height);
    let (mut images, mut last_pose) = (Vec::new(), None);
    while world.pilot_stage() != PilotStage::Done {
        world.capture(&mut frame).unwrap();
        let view = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        )
        .unwrap();
        let step = tracker.process(&view).unwrap();
        assert!(
            step.lost.is_none() || step.frame == 0,
            "lost at frame {}",
            step.frame
        );
        // Registration runs while the pilot drives, between REC and STOP.
        if world.pilot_stage() == PilotStage::Driving && registrar.due(&step.pose) {
            half.load(&view).unwrap();
            let image = GroundImage {
                pose: step.pose,
                pixels: half.patch(),
            };
            writer.append(&image).unwrap();
            images.push(image);
        }
        last_pose = Some(step.pose);
    }
    writer.finish(&last_pose.unwrap()).unwrap();

    let loaded = path_file::load(&file).unwrap();
    assert!(loaded.damage.is_none());
    let path = loaded.path;
    let route_m = world.scenario().route.length_m();
    let taught_m = path.length_px() * camera.mm_per_px / 1000.0;
    println!(
        "indoor: {} images, taught length {taught_m:.3} m (route {route_m:.3} m), file {} bytes",
        path.len(),
        std::fs::metadata(&file).unwrap().len()
    );
    // One image per 5 cm of the estimated travel: the paper's 268 over 13.4 m.
    assert!(
        (path.len() as f64 - route_m / 0.05).abs() <= 2.0,
        "{} images",
        path.len()
    );
    // 0.31 % short measured (the barrel distortion; odometry's 0.14 % and the pilot's
    // corner cutting).
    assert!((taught_m - route_m).abs() / route_m < 0.005, "{taught_m} m");
    for (i, image) in images.iter().enumerate() {
        assert_eq!(path.poses()[i], image.pose);
        assert_eq!(path.pixels(i), &image.pixels);
    }
    // The header (as an empty path file has it), the goal's record (9 of framing, 24 of
    // pose) and per image 1960 bytes of image and pose with 9 of framing: not a byte more.
    let size = |f: &std::path::Path| std::fs::metadata(f).unwrap().len() as usize;
    let empty = dir.join("empty.path");
    drop(PathWriter::create(&empty, &params).unwrap());
    let header = size(&empty);
    assert_eq!(
        size(&file),
        header + (9 + 24) + path.len() * (IMAGE_BYTES + 9)
    );
}
