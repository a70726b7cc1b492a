//! libFuzzer entry point of [`omnictrl_fuzz::ffi_init`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| omnictrl_fuzz::ffi_init::run(data));
