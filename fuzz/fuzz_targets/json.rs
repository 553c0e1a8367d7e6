#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shtool_fuzz::coeff(data, shtool::io::CoeffFormat::Json));
