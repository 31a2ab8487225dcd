//! The bodies of the fuzz targets (`fuzz/fuzz_targets/`), one per kind of input the
//! program takes from outside, each reading its bytes as the program reads them. Kept in
//! the library so that the corpora found by fuzzing are replayed by a plain `cargo test`
//! (`tests/fuzz_corpora.rs`) on stable Rust as well as by `cargo +nightly fuzz`. A panic,
//! an abort, a hang or an allocation beyond the input's size in any of them is a bug;
//! an error is the right answer to bad input.

use std::path::Path;

use groundtrack_link::mcu::{Mcu, RawInputs};
use groundtrack_link::wire::{self, Decoder, MAX_FRAME};
use groundtrack_registry::experience::{self, Candidate, Source};
use groundtrack_registry::path_file;
use groundtrack_sim::Texture;
use groundtrack_vehicle::png::decode_gray;

use crate::commands::replay::check_log;
use crate::files::config::RunConfig;
use crate::files::mcu_script::Script;

/// A target's body: takes any bytes.
pub type Body = fn(&[u8]);

/// The targets, by the names of their directories under `fuzz/seeds/` and `fuzz/corpus/`.
pub const TARGETS: [(&str, Body); 6] = [
    ("path_file", path_file),
    ("log", log),
    ("config", config),
    ("png", png),
    ("serial", serial),
    ("mcu_script", mcu_script),
];

/// A path file: loaded, and if it loads, its images looked up near each of its poses.
pub fn path_file(data: &[u8]) {
    let Ok(loaded) = path_file::parse(data) else {
        return;
    };
    let path = &loaded.path;
    let radius = path.params().interval_px() * 2.0;
    for (i, pose) in path.poses().iter().enumerate().take(64) {
        let _ = path.nearest(pose.x_px, pose.y_px, radius);
        let taught = Candidate {
            reference: *path.pixels(i),
            pose: *pose,
            source: Source::Taught,
        };
        let _ = experience::candidates(path.experiences(), taught, i);
    }
    let _ = (path.length_px(), path.experiences().total());
}

/// An MCAP log, read as `replay` reads it.
pub fn log(data: &[u8]) {
    let _ = check_log(data);
}

/// A `run` config file.
pub fn config(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = RunConfig::parse(text, Path::new("fuzz.toml"));
    }
}

/// A PNG, as a frame or flat field and as a texture.
pub fn png(data: &[u8]) {
    if decode_gray(data).is_ok() {
        let _ = Texture::from_png("fuzz.png", data, 0.39);
    }
}

/// Bytes on the serial line, as the PC's decoder and as the microcontroller take them:
/// every frame decoded encodes back to a frame that decodes the same, and whatever
/// arrives, the microcontroller's outputs stay within ±100.
pub fn serial(data: &[u8]) {
    let mut decoder = Decoder::default();
    let mut mcu = Mcu::default();
    let mut out = [0u8; MAX_FRAME];
    for (i, &byte) in data.iter().enumerate() {
        if let Some(Ok(frame)) = decoder.push(byte) {
            let encoded = wire::encode(&frame, &mut out).to_vec();
            let mut again = Decoder::default();
            let back = encoded.iter().find_map(|&b| again.push(b));
            assert_eq!(back, Some(Ok(frame)), "a decoded frame encodes back");
        }
        let now = i as u32;
        mcu.receive(byte, now);
        let tick = mcu.tick(now, RawInputs::default());
        assert_eq!(tick.outputs, tick.outputs.clamped(), "outputs within ±100");
    }
}

/// An `mcu-sim` script.
pub fn mcu_script(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = Script::parse(text);
    }
}
