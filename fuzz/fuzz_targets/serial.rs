//! Fuzzes `groundtrack::fuzzing::serial`: see its documentation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| groundtrack::fuzzing::serial(data));
