//! Writes `docs/textures.png`: one camera frame of every procedural floor and of every
//! photograph in `assets/textures/`, as the simulated camera sees it (realistic defaults,
//! standing still), at half size, four to a row.
//!
//! `cargo run --release --example texture_sheet [OUT.png]`

use std::path::Path;

use groundtrack_sim::{CameraConfig, CameraRenderer, Floor, Material, Phase, Texture};
use groundtrack_vehicle::{Frame, Pose2};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs/textures.png".into());
    let mut floors: Vec<(String, Floor)> = Vec::new();
    for m in Material::ALL {
        floors.push((m.name().into(), Floor::uniform(m.generate(1, 2048)?)));
    }
    for name in [
        "brick_wall_skimage",
        "grass_skimage",
        "rock_ufoai",
        "dirt_ufoai",
    ] {
        let path = Path::new("assets/textures").join(format!("{name}.png"));
        floors.push((
            name.into(),
            Floor::uniform(Texture::from_png(name, &std::fs::read(&path)?, 0.390625)?),
        ));
    }
    let config = CameraConfig::default();
    let (w, h) = (config.width / 2, config.height / 2);
    let cols = 4u32;
    let rows = (floors.len() as u32).div_ceil(cols);
    let mut sheet =
        image::GrayImage::from_pixel(cols * (w + 4), rows * (h + 4), image::Luma([255]));
    let mut renderer = CameraRenderer::new(config.clone(), 1);
    let mut frame = Frame::new(config.width, config.height);
    for (k, (name, floor)) in floors.iter().enumerate() {
        renderer.render(
            floor,
            Phase::Teach,
            &[Pose2::new(0.3, 0.2, 0.3)],
            1.0,
            k as u64,
            &mut frame,
        );
        let (x0, y0) = (
            (k as u32 % cols) * (w + 4) + 2,
            (k as u32 / cols) * (h + 4) + 2,
        );
        for y in 0..h {
            for x in 0..w {
                let sum: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .iter()
                    .map(|(dx, dy)| {
                        u32::from(frame.data[((2 * y + dy) * config.width + 2 * x + dx) as usize])
                    })
                    .sum();
                sheet.put_pixel(x0 + x, y0 + y, image::Luma([(sum / 4) as u8]));
            }
        }
        println!("{k:2}: {name}");
    }
    sheet.save(&out)?;
    println!("wrote {out}");
    Ok(())
}
