//! The simulated camera: image motion in the `track` convention, noise, fall-off, blur,
//! distortion, and the SIMD renderer against the scalar one.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack_sim::{
    CameraConfig, CameraRenderer, Floor, Material, Phase, Texture, expected_image_motion,
};
use groundtrack_vehicle::{Frame, Pose2};

fn render(floor: &Floor, config: &CameraConfig, exposure: &[Pose2], seq: u64) -> Frame {
    let mut r = CameraRenderer::new(config.clone(), 5);
    let mut f = Frame::new(config.width, config.height);
    r.render(floor, Phase::Teach, exposure, 1.0, seq, &mut f);
    f
}

/// Bilinear read of a frame at real coordinates (pixel `(u, v)` at `(u, v)`).
fn bilinear(f: &Frame, x: f64, y: f64) -> f64 {
    let (ix, iy) = (x.floor() as u32, y.floor() as u32);
    let (ax, ay) = (x - x.floor(), y - y.floor());
    let p = |u, v| f64::from(f.get(u, v).unwrap());
    let top = p(ix, iy) * (1.0 - ax) + p(ix + 1, iy) * ax;
    let bottom = p(ix, iy + 1) * (1.0 - ax) + p(ix + 1, iy + 1) * ax;
    top * (1.0 - ay) + bottom * ay
}

/// Finds the motion `(x, y, θ)` that maps image `f` onto image `f0` in the `track`
/// convention (`p0 = R(θ)(pf − c) + c + t`), by Gauss–Newton on the photometric error over
/// the central pixels, starting from `guess`.
fn measure_motion(f0: &Frame, f: &Frame, guess: (f64, f64, f64)) -> (f64, f64, f64) {
    let (cx, cy) = (f64::from(f.width) / 2.0, f64::from(f.height) / 2.0);
    let (mut tx, mut ty, mut th) = guess;
    for _ in 0..30 {
        let (mut h, mut g) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
        let (s, c) = th.sin_cos();
        for v in (140..340).step_by(2) {
            for u in (156..356).step_by(2) {
                let (qx, qy) = (f64::from(u) - cx, f64::from(v) - cy);
                let x0 = c * qx - s * qy + cx + tx;
                let y0 = s * qx + c * qy + cy + ty;
                let r = bilinear(f0, x0, y0) - f64::from(f.get(u, v).unwrap());
                let gx = (bilinear(f0, x0 + 0.5, y0) - bilinear(f0, x0 - 0.5, y0)) / 1.0;
                let gy = (bilinear(f0, x0, y0 + 0.5) - bilinear(f0, x0, y0 - 0.5)) / 1.0;
                let j = [gx, gy, gx * (-s * qx - c * qy) + gy * (c * qx - s * qy)];
                for a in 0..3 {
                    g[a] += j[a] * r;
                    for b in 0..3 {
                        h[a][b] += j[a] * j[b];
                    }
                }
            }
        }
        let d = solve3(h, g);
        tx -= d[0];
        ty -= d[1];
        th -= d[2];
        if d[0].abs() + d[1].abs() < 1e-5 && d[2].abs() < 1e-8 {
            break;
        }
    }
    (tx, ty, th)
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][k] = b[r];
        }
        *xk = det(m) / d;
    }
    x
}

/// A known camera translation and rotation moves the image content by the pixels that
/// `expected_image_motion` says, in the `track` convention, within 0.05 px.
#[test]
fn camera_motion_moves_image_content_as_the_track_convention_says() {
    // A smooth floor keeps the Gauss–Newton estimate unbiased.
    let floor = Floor::uniform(Material::Concrete.generate(3, 2048).unwrap());
    let config = CameraConfig::ideal();
    let base = Pose2::new(1.234, -0.567, 0.5);
    let moves = [
        ("forward 10 mm", Pose2::new(0.010, 0.0, 0.0)),
        ("left 4 mm", Pose2::new(0.0, 0.004, 0.0)),
        ("turn left 2°", Pose2::new(0.0, 0.0, 2f64.to_radians())),
        (
            "back, right, turn right",
            Pose2::new(-0.006, -0.003, -1.5f64.to_radians()),
        ),
    ];
    let f0 = render(&floor, &config, &[base], 0);
    for (name, m) in moves {
        let moved = base.compose(&m);
        let f = render(&floor, &config, &[moved], 1);
        let (ex, ey, et) = expected_image_motion(&base, &moved, config.mm_per_px);
        // Start half a pixel and a quarter degree away from the answer.
        let (mx, my, mt) = measure_motion(&f0, &f, (ex + 0.5, ey - 0.5, et + 0.004));
        println!(
            "{name:24} expected ({ex:8.3}, {ey:8.3}, {:7.3}°) measured ({mx:8.3}, {my:8.3}, {:7.3}°)",
            et.to_degrees(),
            mt.to_degrees()
        );
        assert!(
            (mx - ex).abs() < 0.05 && (my - ey).abs() < 0.05,
            "{name}: translation"
        );
        // 0.05 px at 200 px from the centre.
        assert!((mt - et).abs() < 0.05 / 200.0, "{name}: rotation");
    }
    // Signs: forward motion moves content toward +x (x_px < 0 in the convention means the
    // image moved opposite to the vehicle), and a left turn gives a negative θ.
    let (fx, _, _) = expected_image_motion(&base, &base.compose(&moves[0].1), config.mm_per_px);
    assert!((fx + 25.6).abs() < 1e-9);
    let (_, _, lt) = expected_image_motion(&base, &base.compose(&moves[2].1), config.mm_per_px);
    assert!(lt < 0.0);
}

fn flat_floor(value: u8) -> Floor {
    Floor::uniform(Texture::from_texels("flat", 64, 64, 0.39, &[value; 64 * 64]).unwrap())
}

fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    (
        mean,
        (values.map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Read noise σ = 2 DN plus shot noise, and the LED fall-off of 25 % to the corners, with
/// the flat-field reference image that undoes it.
#[test]
fn sensor_noise_and_led_falloff_are_as_configured() {
    // The default camera, its flicker aside (tested below).
    let config = CameraConfig {
        flicker_gain: 0.0,
        flicker_offset_dn: 0.0,
        drift_gain: 0.0,
        ..CameraConfig::default()
    };
    let f = render(&flat_floor(128), &config, &[Pose2::default()], 0);
    let patch = |u0: u32, v0: u32| {
        let f = &f;
        (v0..v0 + 32).flat_map(move |v| (u0..u0 + 32).map(move |u| f64::from(f.get(u, v).unwrap())))
    };
    let (centre, sigma) = mean_std(patch(240, 224));
    let (corner, _) = mean_std(patch(0, 0));
    let expected_sigma = (4.0f64 + 0.05 * 128.0).sqrt();
    println!(
        "centre {centre:.1} DN σ {sigma:.2} (expected {expected_sigma:.2}), corner {corner:.1}"
    );
    assert!((centre - 128.0).abs() < 1.0);
    assert!((sigma - expected_sigma).abs() < 0.15 * expected_sigma);
    // The corner patch's centre is ~16 px in from the corner: fall-off a little under 25 %.
    assert!(
        (0.74..0.80).contains(&(corner / centre)),
        "fall-off {:.3}",
        corner / centre
    );
    let ff = config.flat_field(200.0);
    assert_eq!(ff.get(256, 240), Some(200));
    assert_eq!(ff.get(0, 0), Some(150));
}

/// Brightness that changes: every frame's level moves within the configured flicker (±3 %,
/// ±5 DN) about a drift of ±20 % over ten seconds, and the same frame always gets the
/// same draw; with both off every frame of a flat floor has the same level.
#[test]
fn flicker_and_drift_change_each_frames_brightness_as_configured() {
    let config = CameraConfig {
        read_noise_dn: 0.0,
        shot_noise_dn2_per_dn: 0.0,
        led_falloff: 0.0,
        flicker_gain: 0.03,
        flicker_offset_dn: 5.0,
        drift_gain: 0.2,
        drift_period_s: 10.0,
        ..CameraConfig::default()
    };
    let floor = flat_floor(100);
    let level = |config: &CameraConfig, seq: u64| {
        f64::from(
            render(&floor, config, &[Pose2::default()], seq)
                .get(256, 240)
                .unwrap(),
        )
    };
    let (mut lowest, mut highest, mut jumps) = (f64::MAX, 0.0f64, 0.0f64);
    let mut last = level(&config, 0);
    for seq in 0..700 {
        let t = seq as f64 / 70.0;
        let drift = 100.0 * (1.0 + 0.2 * (std::f64::consts::TAU * t / 10.0).sin());
        let v = level(&config, seq);
        // Within ±3 % and ±5 DN (and a level's rounding) of the drift.
        assert!(
            (v - drift).abs() <= 0.03 * drift + 5.5,
            "frame {seq}: {v} about {drift:.1}"
        );
        lowest = lowest.min(v);
        highest = highest.max(v);
        jumps = jumps.max((v - last).abs());
        last = v;
    }
    println!("levels {lowest}..{highest}, largest jump between frames {jumps} DN");
    assert!(lowest < 80.0 && highest > 120.0, "the drift spans ±20 %");
    assert!(jumps > 8.0, "the flicker moves frames apart");
    assert_eq!(level(&config, 123), level(&config, 123));
    let steady = CameraConfig {
        read_noise_dn: 0.0,
        shot_noise_dn2_per_dn: 0.0,
        led_falloff: 0.0,
        flicker_gain: 0.0,
        flicker_offset_dn: 0.0,
        drift_gain: 0.0,
        ..CameraConfig::default()
    };
    assert!((0..50).all(|seq| level(&steady, seq) == 100.0));
}

/// Motion blur spreads a sharp edge over the distance moved during the exposure (4.6 px at
/// 0.9 m/s with 2 ms), and the exposure's sub-steps are what the world passes in.
#[test]
fn motion_blur_spreads_an_edge_over_the_exposure_travel() {
    let mut texels = vec![40u8; 2048 * 4];
    for row in texels.chunks_mut(2048) {
        row[1024..].fill(200);
    }
    let floor = Floor::uniform(Texture::from_texels("edge", 2048, 4, 0.390625, &texels).unwrap());
    let config = CameraConfig::ideal();
    // Edge at world x = 0.4 m; the camera centred on it.
    let width_at = |travel_m: f64| {
        let n = 24;
        let exposure: Vec<Pose2> = (0..n)
            .map(|k| {
                Pose2::new(
                    0.4 + travel_m * ((k as f64 + 0.5) / n as f64 - 0.5),
                    0.0,
                    0.0,
                )
            })
            .collect();
        let f = render(&floor, &config, &exposure, 0);
        f.row(240).iter().filter(|&&v| v > 56 && v < 184).count()
    };
    let sharp = width_at(0.0);
    let blurred = width_at(0.9 * 0.002);
    println!("10–90 % edge width: still {sharp} px, 0.9 m/s {blurred} px");
    assert!(sharp <= 2);
    // A box of 4.6 px convolved with the bilinear tent: 10–90 % over about 3.7–4.6 px.
    assert!((3..=5).contains(&blurred), "{blurred}");
}

/// Barrel distortion: a point 0.5 % farther out at the corners than without it.
#[test]
fn barrel_distortion_is_half_a_percent_at_the_corners() {
    // A floor of vertical stripes 1 texel wide every 64: find where the stripe nearest the
    // corner lands with and without distortion.
    let mut texels = vec![0u8; 2048 * 4];
    for row in texels.chunks_mut(2048) {
        for x in (0..2048).step_by(64) {
            row[x] = 255;
        }
    }
    let floor =
        Floor::uniform(Texture::from_texels("stripes", 2048, 4, 0.390625, &texels).unwrap());
    let ideal = CameraConfig::ideal();
    let distorted = CameraConfig {
        barrel_distortion: 0.005,
        ..CameraConfig::ideal()
    };
    let centroid = |f: &Frame, v: u32| {
        let row = f.row(v);
        let (mut sw, mut s) = (0.0, 0.0);
        for (u, &p) in row.iter().enumerate().take(40) {
            sw += f64::from(p);
            s += f64::from(p) * u as f64;
        }
        s / sw
    };
    // Puts a stripe about 20 px from the left edge, in the top row (near the corner).
    let pose = Pose2::new(0.408, 0.0, 0.0);
    let a = centroid(&render(&floor, &ideal, &[pose], 0), 0);
    let b = centroid(&render(&floor, &distorted, &[pose], 0), 0);
    // The stripe moves toward the centre by k·r² of its distance from it.
    let r = ((a - 256.0).powi(2) + 240.0f64.powi(2)).sqrt();
    let stretch = (b - a) / (256.0 - a);
    let expected = 0.005 * (r / (256.0f64.hypot(240.0))).powi(2);
    println!("stripe at x {a:.2} → {b:.2}: relative shift {stretch:.4}, expected ≈ {expected:.4}");
    assert!((stretch - expected).abs() < 0.0015);
}

/// The AVX2 kernel and the scalar reference render the same bytes (image edges and
/// non-multiple-of-8 widths included), on a power-of-two tile (masked) and odd-sized ones
/// (folded once where the frame spans less than half the tile, else a remainder), at places
/// where the frame crosses the tile's edges; CI runs all tests again with the scalar path
/// forced.
#[test]
fn simd_and_scalar_renderers_agree_exactly() {
    let tile = Material::Gravel.generate(9, 2048).unwrap();
    let (w, h) = (923, 841);
    let texels = tile.texels();
    let crop: Vec<u8> = (0..h)
        .flat_map(|y| texels[y * 2048..][..w].to_vec())
        .collect();
    // At 0.15 mm a texel the 512-wide frame spans more than half the tile; at 0.6 less.
    let odd = |mm| Floor::uniform(Texture::from_texels("odd", w, h, mm, &crop).unwrap());
    let floors = [Floor::uniform(tile.clone()), odd(0.15), odd(0.6)];
    let places = [
        (3.1, -2.2),
        (0.0, 0.0),
        (w as f64 * 0.15e-3, h as f64 * 0.6e-3),
    ];
    for (floor, width, (x, y)) in floors
        .iter()
        .flat_map(|f| [(f, 512), (f, 203)])
        .flat_map(|(f, width)| places.map(|p| (f, width, p)))
    {
        let config = CameraConfig {
            width,
            height: 97,
            ..CameraConfig::default()
        };
        let exposure = [
            Pose2::new(x, y, 0.7),
            Pose2::new(x + 0.0004, y - 0.0001, 0.7001),
        ];
        let simd = render(floor, &config, &exposure, 4);
        let scalar =
            groundtrack_sim::render_simd::with_scalar_only(|| render(floor, &config, &exposure, 4));
        assert_eq!(simd.data.len(), scalar.data.len());
        let differing = simd
            .data
            .iter()
            .zip(&scalar.data)
            .filter(|(a, b)| a != b)
            .count();
        let tile = &floor.textures[0];
        let (tw, th) = (tile.width(), tile.height());
        let mm = tile.mm_per_texel();
        assert_eq!(
            differing, 0,
            "{tw}x{th} at {mm} mm, width {width}, at ({x}, {y}): {differing} pixels differ"
        );
    }
}

/// The frames of a floor with everything on it — a region's edge across the frame, leaves,
/// dirt, a changed look, noise, blur — are pinned by their CRC-32, so that a change to how
/// the renderer splits its work (bands of rows on several threads, each with the noise
/// stream advanced to its first row) cannot change a byte: the figures are those of the
/// renderer that drew the whole frame in one pass on one thread.
#[test]
fn frames_are_the_same_bytes_however_the_work_is_split() {
    use groundtrack_sim::floor::{Overlay, OverlayKind, Rect, Region, When};
    let mut floor = Floor::uniform(Material::WoodGrain.generate(3, 1024).unwrap());
    floor
        .textures
        .push(Material::CarpetTile.generate(4, 512).unwrap());
    floor.regions.push(Region {
        area: Rect::new(0.1, -1.0, 2.0, 0.05),
        texture: 1,
        when: When::Always,
    });
    for (kind, per_m2, seed) in [
        (OverlayKind::Leaves, 60.0, 1),
        (OverlayKind::Dirt, 900.0, 2),
    ] {
        floor.overlays.push(Overlay {
            kind,
            area: None,
            per_m2,
            when: When::Always,
            seed,
            keep: 1.0,
        });
    }
    floor.teach_look.gain = 0.9;
    let config = CameraConfig::default();
    let crcs: Vec<u32> = [(0.1, 0.0, 0.3), (0.5, 0.2, -0.4), (-0.6, 0.3, 1.0)]
        .into_iter()
        .enumerate()
        .map(|(seq, (x, y, theta))| {
            let exposure = [
                Pose2::new(x, y, theta),
                Pose2::new(x + 0.0003, y, theta),
                Pose2::new(x + 0.0006, y, theta + 0.0002),
            ];
            crc32fast::hash(&render(&floor, &config, &exposure, seq as u64).data)
        })
        .collect();
    assert_eq!(crcs, [0xc6e7accd, 0xe77a1cdf, 0x4cbd2a99], "{crcs:x?}");
}
