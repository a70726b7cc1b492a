//! # omnictrl-core
//!
//! A `no_std`, allocation-free implementation of the constrained
//! trajectory-tracking controller for three-wheeled omnidirectional robots of
//! "Dynamic surface control for omnidirectional mobile robot with full state
//! constraints and input saturation": tan-type barrier Lyapunov backstepping,
//! a Levant second-order sliding-mode differentiator as dynamic surface, an
//! RBF network with sigma-modification for the unknown drift, and an
//! auxiliary system that compensates torque saturation. The paper's typos
//! are corrected; see the project's `docs/errata.md`.
//!
//! The [`Controller`] and the [`Plant`] never change after construction;
//! everything that evolves lives in a [`State`] the caller owns. One control
//! loop:
//!
//! ```
//! use omnictrl_core::{Controller, ControllerParams, Plant, PlantParams, ParamGroup};
//! use omnictrl_core::reference::{Sinusoid, Trajectory};
//!
//! let plant = Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant)?;
//! let ctrl = Controller::<f64>::new(ControllerParams::paper())?;
//! let reference = Sinusoid::paper();
//! let (mut q, mut v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
//! let mut state = ctrl.init_state(&q, &v, &reference.eval(0.0), &Default::default());
//! let dt = 1e-3;
//! for k in 0..2000 {
//!     let t = k as f64 * dt;
//!     let out = ctrl.step(&mut state, t, &q, &v, &reference.eval(t), dt);
//!     assert!(out.report.constraint_ok);
//!     // Apply out.tau (N m per wheel) for dt; here a crude Euler plant:
//!     let (dq, dv) = plant.derivative(&q, &v, &out.tau, &[0.0; 3]);
//!     for i in 0..3 { q[i] += dt * dq[i]; v[i] += dt * dv[i]; }
//! }
//! # Ok::<(), omnictrl_core::Error>(())
//! ```
//!
//! Everything is generic over [`Real`] (`f32` or `f64`).
//!
//! ## Inlining
//! The small leaf functions (the lane kernels, the barrier terms, the
//! getters) are `#[inline(always)]`. The large bodies on the hot path (the
//! controller's step, the law's terms, the allocator's active set, the
//! batch's chunk loop, the accumulator's row) are forced inline only in
//! optimised builds without debug assertions (`release`, `bench`, the
//! firmware), where it is measured to pay; with debug assertions (the
//! `test` profile) they are plain `#[inline]`. Forcing them into every
//! instantiation of the test build (each float type, instruction set,
//! reference, disturbance, sink and fault variant) made the unit-test
//! binary take minutes to compile instead of seconds.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

pub mod allocation;
pub mod antiwindup;
pub mod barrier;
pub mod baselines;
pub mod batch;
pub mod controller;
pub mod differentiator;
pub mod error;
pub mod faults;
pub mod frontend;
#[cfg(feature = "serde")]
mod keys;
pub mod lanes;
pub mod linalg;
pub mod log;
pub mod metrics;
pub mod noise;
pub mod plant;
pub mod precision;
pub mod random;
pub mod rbf;
pub mod real;
pub mod reference;
pub mod robot;
pub mod saturation;
pub mod sim;
pub mod surface;
pub mod tracking;
pub mod wheels;

pub use antiwindup::{AuxState, Auxiliary, Compensation};
pub use barrier::{BarrierParams, Lyapunov};
pub use controller::{Backstepping, Controller, ControllerParams, CrossTerm, State};
pub use error::Error;
pub use plant::{Layout, ParamGroup, Plant, PlantParams, WheelFault};
pub use rbf::RbfParams;
pub use real::Real;
pub use robot::{Geometry, Preset, Wheel};
pub use saturation::Saturation;
pub use surface::{Surface, SurfaceState};
pub use tracking::{
    CascadePiTerms, ComputedTorqueTerms, LawTerms, PaperTerms, RefPoint, Report, SlidingModeTerms, StepOutput,
    TrackingController,
};
