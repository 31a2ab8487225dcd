//! Rendering speed of the simulated camera: one 512×480 frame with the realistic defaults
//! (motion blur at cruise speed, noise, fall-off, distortion, jitter) of wood grain, gravel
//! and a photograph of an odd size (923 × 840, as photos of floors come: its texel indices
//! wrap by a subtraction, not a mask). The frame's bands of rows render on rayon's pool, so
//! on all cores (`RAYON_NUM_THREADS=1` for one). Budget: ≥ 700 frames/s, so the whole
//! pipeline can run ≥ 10× real time.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use groundtrack_sim::{CameraConfig, CameraRenderer, Floor, Material, Phase, Texture};
use groundtrack_vehicle::{Frame, Pose2};

/// The rock photograph of `assets/textures` cropped to 923 × 840 texels of 0.39 mm.
fn odd_sized_photo() -> Texture {
    let png = include_bytes!("../assets/textures/rock_ufoai.png");
    let rock = Texture::from_png("rock_923x840", png, 0.390625).expect("the rock photograph");
    rock.crop(923, 840).expect("the crop")
}

fn render(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_render");
    group.throughput(Throughput::Elements(1));
    let floors = [
        (
            "wood",
            Material::WoodGrain.generate(7, 2048).expect("texture"),
        ),
        (
            "gravel",
            Material::Gravel.generate(7, 2048).expect("texture"),
        ),
        ("photo_923x840", odd_sized_photo()),
    ];
    for (name, texture) in floors {
        let floor = Floor::uniform(texture);
        for speed_mps in [0.26, 0.9] {
            let config = CameraConfig::default();
            let mut renderer = CameraRenderer::new(config.clone(), 3);
            let blur_px = speed_mps * config.exposure_ms / config.mm_per_px;
            let n = (blur_px / config.blur_step_px).ceil().max(1.0) as usize;
            let mut frame = Frame::new(config.width, config.height);
            let mut seq = 0u64;
            group.bench_function(format!("{name}_{speed_mps}mps"), |b| {
                b.iter(|| {
                    seq += 1;
                    let x0 = seq as f64 * speed_mps / 70.0;
                    let exposure: Vec<Pose2> = (0..n)
                        .map(|k| {
                            let dt =
                                ((k as f64 + 0.5) / n as f64 - 0.5) * config.exposure_ms / 1000.0;
                            Pose2::new(x0 + speed_mps * dt, 0.3, 0.2)
                        })
                        .collect();
                    renderer.render(&floor, Phase::Teach, &exposure, 1.002, seq, &mut frame);
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
