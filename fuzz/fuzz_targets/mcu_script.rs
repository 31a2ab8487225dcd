//! Fuzzes `groundtrack::fuzzing::mcu_script`: see its documentation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| groundtrack::fuzzing::mcu_script(data));
