//! The relative search on simulator frames (wood grain, realistic camera, 0.26 m/s): one
//! frame, both groups, on one core. Budget (docs/method.md §8): median ≤ 0.25 ms; goal ≤ 0.1 ms
//! (paper: 3.5 ms mean on a 2011 laptop). Also the SAD kernel alone over the paper's whole
//! window, SIMD against the scalar reference; and the paper's search as published
//! (`--search paper`), to compare.

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use groundtrack_sim::{Floor, Material, Scenario, SimConfig, SimWorld};
use groundtrack_tracker::kernels::{self, Kernel};
use groundtrack_tracker::{GrayImage, Tracker, TrackerConfig};
use groundtrack_vehicle::{Camera, Drive, DriveCommand, Frame};

/// Frames of a straight drive on wood at cruise speed.
fn frames(count: usize) -> (Vec<Frame>, Frame) {
    let mut scenario = Scenario::build("straight", 1).expect("scenario");
    scenario.floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).expect("texture"));
    let config = SimConfig::default();
    let flat = config.camera.flat_field(200.0);
    let mut world = SimWorld::new(scenario, config);
    world
        .send(&DriveCommand {
            steer_front: 0,
            steer_rear: 0,
            throttle: 26,
        })
        .expect("drive");
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let mut f = Frame::new(512, 480);
        world.capture(&mut f).expect("capture");
        out.push(f);
    }
    (out, flat)
}

fn view(f: &Frame) -> GrayImage<'_> {
    GrayImage::new(f.width, f.height, f.stride as usize, &f.data).expect("frame")
}

fn relative_search(c: &mut Criterion) {
    let (frames, flat) = frames(400);
    let mut group = c.benchmark_group("relative_search");
    for (name, config) in [
        ("frame", TrackerConfig::for_frame(512, 480)),
        ("frame_papers_search", TrackerConfig::paper(512, 480)),
    ] {
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                // Frames in order; at the end of the clip start a new tracker (untimed).
                let mut total = Duration::ZERO;
                let mut tracker: Option<Tracker> = None;
                let mut k = 0;
                for _ in 0..iters {
                    if tracker.is_none() || k == frames.len() {
                        let mut t = Tracker::new(config.clone()).expect("tracker");
                        t.set_flat_field(&view(&flat)).expect("flat field");
                        t.process(&view(&frames[0])).expect("first frame");
                        tracker = Some(t);
                        k = 1;
                    }
                    let Some(t) = tracker.as_mut() else { continue };
                    let start = Instant::now();
                    let step = t.process(&view(&frames[k])).expect("frame");
                    total += start.elapsed();
                    assert!(step.lost.is_none());
                    k += 1;
                }
                total
            });
        });
    }
    group.finish();

    // One group's full search (11 rotations × 17 × 17 translations × 768 pixels).
    let mut kernels_group = c.benchmark_group("sad_kernel_one_group");
    let image: Vec<u8> = (0..640 * 608)
        .map(|i| ((i * 2654435761u64 as usize) >> 13) as u8)
        .collect();
    let bases: Vec<u32> = (0..768)
        .map(|i| ((i * 7919) % (500 * 600)) as u32)
        .collect();
    let refs: Vec<u8> = (0..768).map(|i| (i * 31) as u8).collect();
    for kernel in [Kernel::Scalar, kernels::active_kernel()] {
        kernels_group.bench_function(format!("{kernel:?}"), |b| {
            let mut out = vec![0u32; 17 * 17];
            let grid = kernels::Grid {
                image: &image,
                stride: 640,
                bases: &bases,
                refs: &refs,
                nx: 17,
                ny: 17,
                cap: kernels::IN_FULL,
            };
            b.iter(|| {
                for _ in 0..11 {
                    kernels::sad_grid_with(kernel, &grid, &mut out).expect("kernel");
                }
            });
        });
    }
    kernels_group.finish();
}

criterion_group!(benches, relative_search);
criterion_main!(benches);
