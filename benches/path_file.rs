//! The path file at 10 km: loading 200 000 registered images (budget ≤ 1 s), and finding
//! the images near a pose with the spatial index on paths of 2 000, 20 000 and 200 000
//! images (O(1) for a fixed radius: the cost must not grow with the length).

use criterion::{Criterion, criterion_group, criterion_main};
use groundtrack_registry::{
    GroundImage, PATCH_PIXELS, PathParams, PathWriter, TaughtPath, path_file,
};
use groundtrack_tracker::ImagePose;

/// A meandering path of `n` images 128 px (5 cm) apart, written to a temporary file.
fn write_path(n: usize) -> std::path::PathBuf {
    let file =
        std::env::temp_dir().join(format!("groundtrack-bench-{n}-{}.path", std::process::id()));
    let params = PathParams::new(512, 480, 0.390625);
    let mut writer = PathWriter::create(&file, &params).expect("create");
    writer.set_sync(false);
    let (mut x, mut y) = (0.0f64, 0.0f64);
    for i in 0..n {
        // A meander that never crosses itself: every cell holds a few images.
        let heading = 0.8 * (i as f64 * 0.003).sin();
        x += 128.0 * heading.cos();
        y += 128.0 * heading.sin();
        let image = GroundImage {
            pose: ImagePose {
                x_px: x,
                y_px: y,
                theta_rad: heading,
            },
            pixels: [(i % 251) as u8; PATCH_PIXELS],
        };
        writer.append(&image).expect("append");
    }
    // The goal where the last image is (a goal far from it would be a damaged path).
    writer
        .finish(&ImagePose {
            x_px: x,
            y_px: y,
            theta_rad: 0.8 * ((n - 1) as f64 * 0.003).sin(),
        })
        .expect("finish");
    file
}

fn load(path: &std::path::Path) -> TaughtPath {
    path_file::load(path).expect("load").path
}

fn path_file(c: &mut Criterion) {
    let files: Vec<(usize, std::path::PathBuf)> = [2_000, 20_000, 200_000]
        .into_iter()
        .map(|n| (n, write_path(n)))
        .collect();
    let mut group = c.benchmark_group("path_file");
    group.sample_size(10);
    let long = &files[2].1;
    group.bench_function("load_200000_images", |b| b.iter(|| load(long)));
    // From 20 000 images on the index and the poses no longer fit the caches: the cost
    // then stays flat, whatever the length.
    for (n, file) in &files {
        let path = load(file);
        let poses = path.poses().to_vec();
        let mut k = 0usize;
        group.bench_function(format!("near_in_{n}"), |b| {
            b.iter(|| {
                k = (k + 7919) % poses.len();
                let p = &poses[k];
                path.near(p.x_px + 20.0, p.y_px - 10.0, 64.0).len()
            })
        });
    }
    group.finish();
    for (_, file) in files {
        let _ = std::fs::remove_file(file);
    }
}

criterion_group!(benches, path_file);
criterion_main!(benches);
