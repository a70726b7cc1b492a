//! libFuzzer entry point of [`omnictrl_fuzz::controller_step`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| omnictrl_fuzz::controller_step::run(data));
