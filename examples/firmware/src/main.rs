//! The paper's closed loop with the `f32` controller.
//!
//! Built for `thumbv7em-none-eabihf` (the default here) it is firmware for a
//! Cortex-M4F: it runs the loop, prints through semihosting and exits with
//! the loop's verdict; `cargo run --release` runs it under QEMU. Built for
//! the host (`--target x86_64-unknown-linux-gnu`) it runs the same loop of
//! the library and prints the same `tau`, `q_end`, `fnv1a`, `noise` and
//! `noisy_tau` lines, which
//! the Makefile's `firmware-test` compares.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod target;

#[cfg(not(target_os = "none"))]
fn main() -> std::process::ExitCode {
    use omnictrl_firmware::{control, noise_check, run, write_sizes, PaperLoop};

    let mut lp = match PaperLoop::new() {
        Ok(lp) => lp,
        Err(e) => {
            eprintln!("the paper's parameters were refused: {e:?}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let rec = run(&mut lp, control);
    let noise = match noise_check() {
        Ok(n) => n,
        Err(e) => {
            eprintln!("the noisy scenario's noise was refused: {e:?}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let mut text = String::new();
    if write_sizes(&mut text).and_then(|()| rec.write(&mut text)).and_then(|()| noise.write(&mut text)).is_err() {
        return std::process::ExitCode::FAILURE;
    }
    print!("{text}");
    if rec.violations == 0 && rec.non_finite == 0 {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    }
}
