//! Each procedural floor has the contrast and spectrum it was designed to have, and none
//! of them is white noise; textures load from PNG with clear errors.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack_sim::{Material, Texture, texture_stats};

#[test]
fn procedural_textures_match_their_design() {
    let mut failures = Vec::new();
    for m in Material::ALL {
        let t = m.generate(11, 2048).unwrap();
        let s = texture_stats(&t);
        let d = m.design();
        println!(
            "{:8} mean {:6.1} contrast {:.3} slope {:6.2} anisotropy {:6.2} peak {:.3} c/t x{:.1}",
            m.name(),
            s.mean,
            s.contrast,
            s.spectral_slope,
            s.anisotropy,
            s.peak_freq,
            s.peak_prominence
        );
        let within = |v: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&v);
        if !within(s.contrast, d.contrast) {
            failures.push(format!(
                "{}: contrast {:.3} outside {:?}",
                m.name(),
                s.contrast,
                d.contrast
            ));
        }
        if !within(s.spectral_slope, d.spectral_slope) {
            failures.push(format!(
                "{}: slope {:.2} outside {:?}",
                m.name(),
                s.spectral_slope,
                d.spectral_slope
            ));
        }
        if !within(s.anisotropy, d.anisotropy) {
            failures.push(format!(
                "{}: anisotropy {:.2} outside {:?}",
                m.name(),
                s.anisotropy,
                d.anisotropy
            ));
        }
        if let Some(band) = d.peak_band
            && (!within(s.peak_freq, band) || s.peak_prominence < 2.0)
        {
            failures.push(format!(
                "{}: peak {:.3} c/t (x{:.1}) not in {:?}",
                m.name(),
                s.peak_freq,
                s.peak_prominence,
                band
            ));
        }
        // Not white noise: power falls with frequency.
        if s.spectral_slope > -0.5 && d.peak_band.is_none() {
            failures.push(format!(
                "{}: spectrum too flat ({:.2})",
                m.name(),
                s.spectral_slope
            ));
        }
        // A usable exposure: neither crushed nor clipped.
        if !(60.0..=180.0).contains(&s.mean) {
            failures.push(format!("{}: mean {:.1} outside 60..180", m.name(), s.mean));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The photographs shipped in `assets/textures` load at their size and have the texture a
/// tracker needs (they are used beside the procedural floors).
#[test]
fn photographs_load_and_have_texture() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/textures");
    for (name, side) in [
        ("brick_wall_skimage", 512),
        ("grass_skimage", 512),
        ("rock_ufoai", 1024),
        ("dirt_ufoai", 512),
    ] {
        let file = dir.join(format!("{name}.png"));
        let t = Texture::from_png(name, &std::fs::read(file).unwrap(), 0.390625).unwrap();
        assert_eq!((t.width(), t.height()), (side, side), "{name}");
        let s = texture_stats(&t);
        println!(
            "{name:20} mean {:6.1} contrast {:.3} slope {:6.2}",
            s.mean, s.contrast, s.spectral_slope
        );
        assert!(s.contrast > 0.2, "{name}: contrast {:.3}", s.contrast);
        assert!(
            s.spectral_slope < -0.3,
            "{name}: slope {:.2}",
            s.spectral_slope
        );
    }
}

#[test]
fn a_file_that_is_not_an_image_is_named_in_the_error() {
    let dir = std::env::temp_dir().join(format!("gt-tex-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("notes.png");
    std::fs::write(&path, b"this is not a PNG").unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let err = Texture::from_png(path.display().to_string(), &bytes, 0.39)
        .unwrap_err()
        .to_string();
    assert!(err.contains("notes.png"), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");
    assert!(
        Texture::from_texels("t", 4, 4, 0.0, &[0; 16]).is_err(),
        "zero scale"
    );
    assert!(
        Texture::from_texels("t", 4, 4, 0.39, &[0; 15]).is_err(),
        "wrong texel count"
    );
}

/// Bilinear sampling reproduces texel values at texel centres and wraps around the tile.
#[test]
fn texture_sampling_is_bilinear_and_periodic() {
    let texels: Vec<u8> = (0..16).map(|i| (i * 10) as u8).collect();
    let t = Texture::from_texels("ramp", 4, 4, 1.0, &texels).unwrap();
    assert_eq!(t.sample(1.5, 2.5), 90.0);
    assert_eq!(t.sample(1.5 + 4.0, 2.5 - 8.0), 90.0);
    assert!((t.sample(2.0, 2.5) - 95.0).abs() < 1e-4);
    assert!((t.sample(1.5, 3.0) - 110.0).abs() < 1e-4);
}
