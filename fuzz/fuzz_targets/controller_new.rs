//! libFuzzer entry point of [`omnictrl_fuzz::controller_new`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| omnictrl_fuzz::controller_new::run(data));
