#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shtool_fuzz::directions(data));
