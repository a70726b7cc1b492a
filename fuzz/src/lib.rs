//! Fuzz targets of omnictrl.
//!
//! Each target is a plain function of bytes (`<target>::run`), shared by
//! the libFuzzer entry points in `fuzz_targets/` (nightly, `cargo fuzz`)
//! and by the replay tests below (stable, `cargo test`), which run every
//! input of `corpus/<target>/` and `regressions/<target>/` and a few
//! thousand seeded random and mutated inputs.
//!
//! - [`controller_step`]: steps of the paper's controller and the baselines;
//! - [`controller_new`]: `Controller::new` and the baselines' constructors
//!   on any parameters, then steps of what they accept;
//! - [`ffi_init`]: the C interface (`omnictrl_params_paper`,
//!   `omnictrl_controller_init`, `omnictrl_state_init`, `omnictrl_step`).

pub mod checks;
pub mod controller_new;
pub mod controller_step;
pub mod driver;
pub mod ffi_init;
pub mod values;

#[cfg(test)]
mod replay;
