//! `groundtrack assess`: the seven procedural floors and the four photographs of
//! `assets/textures` are judged usable (good, or marginal with its reason), a blank and a
//! striped image will not work and say why, a photograph smaller than the absolute search's
//! span is marked as repeating; the command itself writes the camera's view
//! and its figures as JSON. Two floors at a time (each assessment is mostly one thread's
//! rendering and tracking). Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack::commands::assess::{Assessment, Verdict, assess};
use groundtrack_sim::{Material, Texture};

use crate::common::{groundtrack, temp_dir};

/// Assesses every texture on two threads, in order.
fn assess_all(textures: Vec<Texture>) -> Vec<Assessment> {
    let jobs: Vec<(usize, Texture)> = textures.into_iter().enumerate().collect();
    let (even, odd): (Vec<_>, Vec<_>) = jobs.into_iter().partition(|(i, _)| i % 2 == 0);
    let run = |part: Vec<(usize, Texture)>| {
        part.into_iter()
            .map(|(i, t)| (i, assess(t).unwrap().0))
            .collect::<Vec<_>>()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| run(even));
        let b = s.spawn(|| run(odd));
        (a.join().unwrap(), b.join().unwrap())
    });
    let mut all: Vec<_> = a.into_iter().chain(b).collect();
    all.sort_by_key(|(i, _)| *i);
    all.into_iter()
        .map(|(_, a)| {
            println!("{}", groundtrack::commands::assess::summary(&a));
            a
        })
        .collect()
}

fn photo(name: &str) -> Texture {
    let file = format!("{}/assets/textures/{name}", env!("CARGO_MANIFEST_DIR"));
    Texture::from_png(name, &std::fs::read(file).unwrap(), 0.390625).unwrap()
}

#[test]
fn real_floors_are_usable_and_blank_or_striped_ones_are_not() {
    let mut textures: Vec<Texture> = Material::ALL
        .iter()
        .map(|m| m.generate(1, 2048).unwrap())
        .collect();
    for name in [
        "brick_wall_skimage.png",
        "dirt_ufoai.png",
        "grass_skimage.png",
        "rock_ufoai.png",
    ] {
        textures.push(photo(name));
    }
    let (w, h) = (600, 500);
    let blank = Texture::from_texels("blank", w, h, 0.4, &vec![128; w * h]).unwrap();
    // Stripes 4.8 mm apart across the direction of travel, and diagonal ones.
    let stripes = |name: &str, along: fn(usize, usize) -> f64| {
        let texels: Vec<u8> = (0..w * h)
            .map(|i| {
                (128.0 + 80.0 * (along(i % w, i / w) * std::f64::consts::TAU / 12.0).sin()) as u8
            })
            .collect();
        Texture::from_texels(name, w, h, 0.4, &texels).unwrap()
    };
    textures.push(blank);
    textures.push(stripes("stripes", |x, _| x as f64));
    textures.push(stripes("diagonal stripes", |x, y| (x + y) as f64));
    // 39 mm of grass, tiled: the floor repeats within the absolute search's ±25 mm.
    textures.push(photo("grass_skimage.png").crop(100, 100).unwrap());

    let all = assess_all(textures);
    for a in &all[..11] {
        assert_ne!(
            a.verdict,
            Verdict::WillNotWork,
            "{}: {:?}",
            a.floor,
            a.reasons
        );
        assert_eq!(
            a.verdict == Verdict::Good,
            a.reasons.is_empty(),
            "{}",
            a.floor
        );
        // Measured over 2 m: no frame lost, distance errors 0.11–0.15 %, drift at most
        // 0.12 °/m (concrete), every search accepted but on the brick wall's (70 %: its
        // mortar lines repeat), deviation at most 2.5 mm.
        assert_eq!(a.lost_frames, 0, "{}", a.floor);
        let error = a.straight_error_pct.max(a.curves_error_pct);
        let drift = a.straight_drift_deg_per_m.max(a.curves_drift_deg_per_m);
        assert!(error <= 0.23 && drift <= 0.18, "{a:?}");
        let least = if a.floor.starts_with("brick_wall") {
            0.5
        } else {
            0.95
        };
        assert!(a.accepted_share >= least, "{a:?}");
        assert_eq!(a.wrongly_accepted, 0, "{}", a.floor);
        assert!(a.deviation_max_mm.unwrap() <= 3.5, "{a:?}");
    }
    let why = |a: &Assessment, what: &str| a.reasons.iter().any(|r| r.starts_with(what));
    let [blank, stripes, diagonal, small] = &all[11..] else {
        unreachable!()
    };
    assert_eq!(blank.verdict, Verdict::WillNotWork);
    assert!(why(blank, "too little texture"), "{:?}", blank.reasons);
    for s in [stripes, diagonal] {
        assert_eq!(s.verdict, Verdict::WillNotWork);
        assert!(why(s, "texture along one direction"), "{:?}", s.reasons);
        assert!(why(s, "a repeating pattern"), "{:?}", s.reasons);
    }
    assert_ne!(small.verdict, Verdict::Good);
    assert!(
        why(small, "a repeating pattern: the photograph covers 39"),
        "{:?}",
        small.reasons
    );
}

#[test]
fn the_command_writes_the_view_and_the_figures() {
    let dir = temp_dir("assess-cli");
    let (view, json) = (dir.join("view.png"), dir.join("a.json"));
    let floor = format!(
        "{}/assets/textures/grass_skimage.png",
        env!("CARGO_MANIFEST_DIR")
    );
    let o = groundtrack(&[
        "assess",
        &floor,
        "--mm-per-px",
        "0.39",
        "--view",
        view.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.lines().next().unwrap().ends_with(": good"),
        "{stdout}"
    );
    let img = image::open(&view).unwrap();
    assert_eq!((img.width(), img.height()), (512, 480));
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
    assert_eq!(a["verdict"], "good");
    assert!(a["accepted_share"].as_f64().unwrap() > 0.9, "{a}");
}
