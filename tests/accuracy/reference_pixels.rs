//! The relative search's reference pixels over a long drive: each group keeps its 768
//! pixels apart from one another, however often they wrap round and are selected anew. (They
//! used to merge: two pixels of the same kind that wrapped into the same column picked the
//! same extreme and stayed together; 768 became 300 in 2000 frames and 13 by the end of the
//! outdoor route, and the tracker, left with a dozen, took wrong motions unnoticed.) Run in
//! release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use crate::common;

use groundtrack_sim::{Scenario, SimConfig, SimWorld};
use groundtrack_tracker::GrayImage;
use groundtrack_vehicle::{Camera, Frame};

/// Frames driven: the indoor course's first arcs, about 8 m.
const FRAMES: usize = 3000;

/// The nearest two pixels of a group, px.
fn closest_pair(pixels: &[(f64, f64, u8)]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, a) in pixels.iter().enumerate() {
        for b in &pixels[i + 1..] {
            best = best.min((a.0 - b.0).hypot(a.1 - b.1));
        }
    }
    best
}

#[test]
fn the_reference_pixels_stay_apart_over_a_long_drive() {
    let config = SimConfig::default();
    let mut frame = Frame::new(config.camera.width, config.camera.height);
    let mut world = SimWorld::new(Scenario::build("indoor", 1).unwrap(), config);
    let mut tracker = common::tracker_for(&world);
    let mut lost = 0;
    for k in 1..=FRAMES {
        world.capture(&mut frame).unwrap();
        let image = GrayImage::new(
            frame.width,
            frame.height,
            frame.stride as usize,
            &frame.data,
        )
        .unwrap();
        lost += usize::from(tracker.process(&image).unwrap().lost.is_some());
        if k % 1000 == 0 {
            for group in 0..2 {
                let pixels = tracker.reference_pixels(group);
                let closest = closest_pair(&pixels);
                println!("frame {k}, group {group}: closest two pixels {closest:.2} px apart");
                // A pixel is selected on a whole pixel more than one from where any other's
                // position rounds to, so over 1.5 px from it; the motion keeps distances
                // but for the camera height's scale (under 1 %) and the Q9.7 rounding.
                assert!(closest >= 1.45, "frame {k}, group {group}: {closest:.2} px");
            }
        }
    }
    assert!(
        world.truth().distance_m > 5.0,
        "drove {:.2} m",
        world.truth().distance_m
    );
    assert!(lost <= 1, "{lost} frames lost");
}
