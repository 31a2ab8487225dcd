//! Replays every input fuzzing started from (`fuzz/seeds/<target>/`), found
//! (`fuzz/corpus/<target>/`, minimized) or crashed on before a fix (`fuzz/found/<target>/`:
//! a crash, a hang or an out-of-memory, kept so that this fails if the bug comes back)
//! through its target's body (`groundtrack::fuzzing`), on stable Rust. The seeds are
//! real files of each kind (a path file, logs, configs, PNGs, serial bytes, scripts),
//! written by `examples/fuzz_seeds.rs`, so every target starts from inputs its parser
//! takes.

#![allow(clippy::unwrap_used)] // tests may unwrap
#![allow(unsafe_code)] // a global allocator

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use groundtrack::commands::replay::check_log;
use groundtrack::files::mcu_script::Script;
use groundtrack::fuzzing::TARGETS;

/// The most one allocation may take here, as `scripts/fuzz.sh`'s `-malloc_limit_mb`: more
/// is refused, and the refusal aborts the test binary (what libFuzzer calls out of memory).
const MALLOC_LIMIT: usize = 512 << 20;

/// The system's allocator, refusing any one allocation over [`MALLOC_LIMIT`].
struct Limited;

// SAFETY: every call is passed on to `System` unchanged, or refused with a null pointer,
// which `GlobalAlloc` allows.
unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        match layout.size() > MALLOC_LIMIT {
            true => std::ptr::null_mut(),
            // SAFETY: the caller's contract, passed on.
            false => unsafe { System.alloc(layout) },
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        match new_size > MALLOC_LIMIT {
            true => std::ptr::null_mut(),
            // SAFETY: the caller's contract, passed on.
            false => unsafe { System.realloc(ptr, layout, new_size) },
        }
    }
}

#[global_allocator]
static ALLOCATOR: Limited = Limited;

/// Every input of a target: its seeds, its corpus and what it once crashed on.
fn inputs(target: &str) -> Vec<PathBuf> {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut inputs = Vec::new();
    for kind in ["seeds", "corpus", "found"] {
        // A target on which fuzzing found nothing has no `found` directory.
        let Ok(files) = std::fs::read_dir(fuzz.join(kind).join(target)) else {
            assert_ne!(kind, "seeds", "{target} has no seeds");
            continue;
        };
        inputs.extend(files.map(|e| e.unwrap().path()));
    }
    inputs.sort();
    inputs
}

#[test]
fn every_corpus_input_is_taken_without_a_panic_a_hang_or_a_huge_allocation() {
    for (target, body) in TARGETS {
        let inputs = inputs(target);
        let count = inputs.len();
        // On a thread of its own, so that an input that hangs fails the test (after the
        // libFuzzer's -timeout) instead of holding it for ever.
        let (done, taken) = mpsc::channel();
        std::thread::spawn(move || {
            for input in inputs {
                body(&std::fs::read(&input).unwrap());
                if done.send(input).is_err() {
                    return;
                }
            }
        });
        for n in 0..count {
            match taken.recv_timeout(Duration::from_secs(10)) {
                Ok(_) => {}
                Err(e) => panic!("{target}: input {n} of {count} not taken in 10 s: {e}"),
            }
        }
        println!("{target}: {count} inputs");
        assert!(count >= 2, "{target}: {count} inputs");
    }
}

/// The seeds are real inputs, written by our own writers, that our readers take whole.
#[test]
fn the_seeds_are_sound_inputs() {
    let seed = |target: &str, name: &str| {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/seeds")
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
