//! The absolute search of one registered image over the full range (±32 half-resolution
//! pixels, 31 rotations) on simulator frames (wood grain, realistic camera), on a rayon
//! pool of two threads (this machine's cores) and of one; and once with a flat "leaf" over
//! one quadrant, where the four disagree and three are taken (`three_of_four_2_threads`);
//! and the image searched together with two experiences of it, the most a search takes
//! (`among_three_looks_2_threads`: three looks' surfaces, each quadrant the least; 21.1 ms
//! median against 4.28 for one look, 2026-12-22: learning is off by default).
//! Budget: median ≤ 10 ms on two cores; goal ≤ 5 ms, inside the frame that asked for it
//! (paper: 196 ms mean).

use criterion::{Criterion, criterion_group, criterion_main};
use groundtrack_registry::{
    Geometry, HalfImage, PATCH_SIDE, Query, SearchConfig, Taken, Verdict, search, search_among,
};
use groundtrack_sim::{
    CameraConfig, CameraRenderer, Floor, Material, Phase, expected_image_motion,
};
use groundtrack_tracker::kernels::active_kernel;
use groundtrack_tracker::{GrayImage, ImagePose};
use groundtrack_vehicle::{Frame, Pose2};

/// The half-resolution image of the floor seen from `camera`, `cover` (x0, y0, x1, y1,
/// full-resolution pixels) painted flat.
fn look(
    renderer: &mut CameraRenderer,
    floor: &Floor,
    camera: Pose2,
    seq: u64,
    cover: Option<[usize; 4]>,
) -> HalfImage {
    let config = renderer.config().clone();
    let mut frame = Frame::new(config.width, config.height);
    renderer.render(floor, Phase::Repeat, &[camera], 1.0, seq, &mut frame);
    if let Some([x0, y0, x1, y1]) = cover {
        for y in y0..y1 {
            let row = y * frame.stride as usize;
            frame.data[row + x0..row + x1].fill(90);
        }
    }
    let geometry = Geometry::new(config.width, config.height).expect("geometry");
    let mut half = HalfImage::new(geometry);
    let ff = config.flat_field(200.0);
    half.set_flat_field(
        &GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).expect("ff"),
    )
    .expect("flat field");
    let view = GrayImage::new(
        frame.width,
        frame.height,
        frame.stride as usize,
        &frame.data,
    );
    half.load(&view.expect("frame")).expect("load");
    half
}

fn absolute_search(c: &mut Criterion) {
    let floor = Floor::uniform(Material::WoodGrain.generate(1, 2048).expect("texture"));
    let mut renderer = CameraRenderer::new(CameraConfig::default(), 3);
    let registered_at = Pose2 {
        x_m: 0.4,
        y_m: 0.4,
        theta_rad: 0.5,
    };
    let reference = look(&mut renderer, &floor, registered_at, 1, None).patch();
    // 8 mm and 2° from the registered place, the estimate off by 5 mm and 1.5°.
    let now = Pose2 {
        x_m: 0.406,
        y_m: 0.395,
        theta_rad: 0.5 + 2f64.to_radians(),
    };
    let frame = look(&mut renderer, &floor, now, 2, None);
    // Over the registered image's top-left quadrant, where it now lies.
    let leaf = look(&mut renderer, &floor, now, 2, Some([190, 180, 245, 230]));
    let (x, y, theta) = expected_image_motion(&registered_at, &now, 0.390625);
    let query = Query {
        reference: &reference,
        registered: ImagePose::default(),
        estimate: ImagePose {
            x_px: x + 10.0,
            y_px: y - 7.0,
            theta_rad: theta - 1.5f64.to_radians(),
        },
    };
    let config = SearchConfig::default();
    let mut group = c.benchmark_group("absolute_search");
    for threads in [2, 1] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        group.bench_function(format!("full_range_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| search(&frame, &query, &config).expect("search")))
        });
    }
    let three = search(&leaf, &query, &config).expect("search");
    assert!(
        three.verdict == Verdict::Accepted && matches!(three.taken, Taken::Three { .. }),
        "the leaf must make the search one of three quadrants: {three:?}"
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    group.bench_function("three_of_four_2_threads", |b| {
        b.iter(|| pool.install(|| search(&leaf, &query, &config).expect("search")))
    });
    // Two experiences: the image with a leaf on one quadrant, then on another.
    let with_leaf = |q: usize| {
        let mut look = reference;
        for (i, v) in look.iter_mut().enumerate() {
            if (i / PATCH_SIDE / 22) * 2 + (i % PATCH_SIDE) / 22 == q {
                *v = 90;
            }
        }
        look
    };
    let (first, second) = (with_leaf(1), with_leaf(2));
    let others = [&first, &second];
    group.bench_function("among_three_looks_2_threads", |b| {
        b.iter(|| {
            pool.install(|| {
                search_among(active_kernel(), &frame, &query, &others, &config).expect("search")
            })
        })
    });
    group.finish();
}

criterion_group!(benches, absolute_search);
criterion_main!(benches);
