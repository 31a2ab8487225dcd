//! Fuzzes `groundtrack::fuzzing::path_file`: see its documentation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| groundtrack::fuzzing::path_file(data));
