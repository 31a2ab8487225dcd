//! Fuzzes `groundtrack::fuzzing::config`: see its documentation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| groundtrack::fuzzing::config(data));
