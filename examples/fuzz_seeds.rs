//! Writes the fuzz targets' seeds (`fuzz/seeds/<target>/`): small, real inputs of each
//! kind, made by our own writers, for the fuzzer to start from (what it finds goes to
//! `fuzz/corpus/<target>/`). Run once from the
//! repository's root: `cargo run --release --example fuzz_seeds`.

use std::path::Path;

use anyhow::Result;
use groundtrack::clock::{Clock, Pace};
use groundtrack::files::mcap_log::{self, FLAT_FIELD, RunInfo, TAUGHT_PATH};
use groundtrack::files::output_file::Overwrite;
use groundtrack::record::FrameRecord;
use groundtrack::relative_search::RelativeSearch;
use groundtrack_control::Decision;
use groundtrack_control::Mode as DriveMode;
use groundtrack_link::wire::{self, Frame as WireFrame, MAX_FRAME, Message, Mode, Outputs};
use groundtrack_registry::{Experience, GroundImage, PathParams, PathWriter};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{Frame, InputState};

const SIDE: u32 = 64;

fn main() -> Result<()> {
    let corpus = Path::new("fuzz/seeds");
    let dir = |t: &str| -> Result<std::path::PathBuf> {
        let d = corpus.join(t);
        std::fs::create_dir_all(&d)?;
        Ok(d)
    };
    // A path of three images and its goal.
    let params = PathParams::new(SIDE, SIDE, 0.390625);
    let path = dir("path_file")?.join("seed-three-images.gtpath");
    let mut w = PathWriter::create(&path, &params)?;
    w.set_sync(false);
    for i in 0..3 {
        w.append(&GroundImage {
            pose: pose(-128.0 * f64::from(i)),
            pixels: std::array::from_fn(|k| (k * 7 + i as usize) as u8),
        })?;
    }
    w.finish(&pose(-384.0))?;
    let path_bytes = std::fs::read(&path)?;
    // The same path with an experience of its second image appended, as a repeat keeps it.
    let learnt = dir("path_file")?.join("seed-experience.gtpath");
    std::fs::write(&learnt, &path_bytes)?;
    let mut w = PathWriter::append_to(&learnt, path_bytes.len() as u64)?;
    w.set_sync(false);
    w.append_experience(&Experience {
        image: 1,
        session: 1,
        pose: pose(-130.0),
        pixels: std::array::from_fn(|k| (k * 5) as u8),
    })?;
    drop(w);
    std::fs::write(
        dir("path_file")?.join("seed-header-only.gtpath"),
        &path_bytes[..60],
    )?;
    // Logs of 64 × 64 frames: lock-step with the path taught in it, and live repeating
    // the path above (attached).
    for (name, pace, taught_here) in [
        ("lock-step", Pace::LockStep, true),
        ("live", Pace::Live, false),
    ] {
        let file = dir("log")?.join(format!("seed-{name}.mcap"));
        let info = RunInfo {
            width: SIDE,
            height: SIDE,
            mm_per_px: 0.390625,
            frame_period_s: 1.0 / 70.0,
            legs: 1,
            search_threads: 1,
            relative: RelativeSearch::Ours,
            quadrant_rule: groundtrack_registry::QuadrantRule::ThreeNearby,
            heading: groundtrack_registry::HeadingFrom::Filtered,
            experiences: groundtrack_registry::ExperienceMode::Learn,
            cap_dn: groundtrack_registry::CAP_DN,
            taught_here,
            source: "fuzz seed".into(),
            pace,
            control: Default::default(),
        };
        let mut attachments = vec![(FLAT_FIELD.to_string(), vec![200u8; (SIDE * SIDE) as usize])];
        if !taught_here {
            attachments.push((TAUGHT_PATH.to_string(), path_bytes.clone()));
        }
        let clock = match pace {
            Pace::Live => Clock::live(),
            Pace::LockStep => Clock::lock_step(),
        };
        let (sink, logger) =
            mcap_log::start(&file, Overwrite::Replace, &info, attachments, 1, &clock)?;
        let mut frame = Frame::new(SIDE, SIDE);
        for seq in 0..4u64 {
            frame.seq = seq;
            for (i, v) in frame.data.iter_mut().enumerate() {
                *v = ((i as u64 * 37 + seq * 3) % 251) as u8;
            }
            sink.frame(&record(seq), &frame)?;
        }
        drop(sink);
        logger.finish()?;
    }
    // Configs: the template and the bench's.
    for file in [
        "assets/vehicle.toml",
        "assets/sim-serial.toml",
        "assets/bench-camera.toml",
    ] {
        let name = Path::new(file).file_name().unwrap_or_default();
        std::fs::copy(
            file,
            dir("config")?.join(format!("seed-{}", name.to_string_lossy())),
        )?;
    }
    // PNGs: a small gray one and a colour one.
    let gray = image::GrayImage::from_fn(16, 12, |x, y| image::Luma([(x * 13 + y * 7) as u8]));
    gray.save(dir("png")?.join("seed-gray.png"))?;
    let rgb = image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([x as u8 * 30, y as u8 * 30, 99]));
    rgb.save(dir("png")?.join("seed-rgb.png"))?;
    // The serial line: a command, a status, a hello and their answers as they are sent.
    let mut line = Vec::new();
    let mut out = [0u8; MAX_FRAME];
    let outputs = Outputs {
        steer_front: 10,
        steer_rear: -10,
        throttle: 30,
    };
    for (seq, message) in [
        (0, Message::Hello),
        (
            1,
            Message::Command {
                mode: Mode::Autonomous,
                outputs,
            },
        ),
        (
            2,
            Message::Command {
                mode: Mode::PassThrough,
                outputs,
            },
        ),
        (3, Message::HelloAck),
    ] {
        line.extend_from_slice(wire::encode(
            &WireFrame {
                version: wire::VERSION,
                seq,
                message,
            },
            &mut out,
        ));
    }
    std::fs::write(dir("serial")?.join("seed-pc-to-mcu.bin"), &line)?;
    std::fs::write(
        dir("serial")?.join("seed-garbage.bin"),
        [0x55u8, 0, 1, 2, 3, 0, 0xff, 0],
    )?;
    // Scripts.
    std::fs::copy(
        "assets/mcu-sim-teach-repeat.txt",
        dir("mcu_script")?.join("seed-teach-repeat.txt"),
    )?;
    std::fs::write(
        dir("mcu_script")?.join("seed-short.txt"),
        "0.5 rc 0 0 0\n1.0 press rec\n1.5 rc 10 -10 20\n3.0 hold stop 0.3\n4.0 rc off\n",
    )?;
    Ok(())
}

fn pose(x_px: f64) -> ImagePose {
    ImagePose {
        x_px,
        y_px: 0.0,
        theta_rad: 0.0,
    }
}

fn record(seq: u64) -> FrameRecord {
    FrameRecord {
        seq,
        timestamp_ns: seq * 14_285_714,
        inputs: InputState::default(),
        mode: DriveMode::Recording,
        estimate: pose(seq as f64 * -0.5),
        truth: None,
        relative_ms: 0.2,
        lost: false,
        quality: 0.5,
        sad_per_px: 3.0,
        unrefined: false,
        registered: None,
        requested: None,
        search: None,
        decision: Decision::default(),
    }
}
