//! Replays every input fuzzing found or started from (`fuzz/corpus/<target>/`) through
//! its target's body (`groundtrack::fuzzing`), on stable Rust: an input that once
//! crashed, hung or ran out of memory is kept in the corpus, so this fails if the bug
//! comes back. The seeds are real files of each kind (a path file, logs, configs, PNGs,
//! serial captures, scripts), so every target starts from inputs its parser takes.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::path::Path;

use groundtrack::fuzzing::TARGETS;
use groundtrack::mcu_script::Script;
use groundtrack::replay_cmd::check_log;

#[test]
fn every_corpus_input_is_taken_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    for (target, body) in TARGETS {
        let dir = root.join(target);
        let mut inputs: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        inputs.sort();
        for input in &inputs {
            body(&std::fs::read(input).unwrap());
        }
        println!("{target}: {} inputs", inputs.len());
        assert!(inputs.len() >= 2, "{target}: {} inputs", inputs.len());
    }
}

/// The seeds are real inputs, written by our own writers, that our readers take whole.
#[test]
fn the_seeds_are_sound_inputs() {
    let seed = |target: &str, name: &str| {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/corpus")
            .join(target);
        std::fs::read(file.join(name)).unwrap()
    };
    for log in ["seed-lock-step.mcap", "seed-live.mcap"] {
        assert_eq!(check_log(&seed("log", log)).unwrap(), 4, "{log}");
    }
    let path =
        groundtrack_registry::path_file::parse(&seed("path_file", "seed-three-images.gtpath"));
    let path = path.unwrap();
    assert_eq!((path.path.len(), path.damage), (3, None));
    let script = String::from_utf8(seed("mcu_script", "seed-short.txt")).unwrap();
    assert_eq!(Script::parse(&script).unwrap().end_s(), 4.0);
}
