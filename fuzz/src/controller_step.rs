//! Target `controller_step`: consecutive steps of the paper's controller
//! (`Controller<T, 16>` from `ControllerParams::paper()`, and a few of its
//! options) and of the baselines, in `f32` and `f64`, from one state, with
//! every input any bit pattern or any value near the closed loop's.
//!
//! Invariants ([`crate::checks::step_checked`]): no panic; every torque
//! finite and within the limits; a non-finite input (or `dt <= 0`) flagged
//! by `input_ok == false`, finite ones accepted; a refused step gives zero
//! torque and leaves the state as it was.

use crate::checks::{step_checked, InputCheck, Snapshot};
use crate::driver::Driver;
use crate::values::{vec3, Frame, F};
use arbitrary::{Arbitrary, Unstructured};
use omnictrl_core::allocation::AllocationMode;
use omnictrl_core::baselines::{
    BaselineCommon, BaselineSpec, CascadePi, CascadePiGains, ComputedTorque, ComputedTorqueGains, SlidingMode,
    SlidingModeGains,
};
use omnictrl_core::precision::Cast;
use omnictrl_core::{
    AuxState, Compensation, Controller, ControllerParams, CrossTerm, Layout, Lyapunov, Preset, Real, Saturation,
    Surface, TrackingController, WheelFault,
};
use std::sync::OnceLock;

/// Most steps one input runs.
pub const MAX_STEPS: usize = 48;

/// RBF capacity of the fuzzed controller.
pub const NODES: usize = 16;

/// Which controller one input drives.
#[derive(Arbitrary, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// `ControllerParams::paper()`.
    Paper,
    /// The paper's with the exact `alpha'` (reads `q_r''`).
    PaperExact,
    /// The paper's with the first-order filter.
    PaperFirstOrder,
    /// The paper's literal cross term.
    PaperCrossTerm,
    /// Limited compensation (7).
    PaperLimited,
    /// Quadratic Lyapunov terms and compensation (21).
    PaperQuadratic,
    /// Four omni wheels, the optimal allocation.
    PaperOmni4Optimal,
    /// Four mecanum wheels, a wheel known to fail from 10 ms.
    PaperMecanum4Fault,
    /// The paper's in `f32`, fed `f64` (as the Python binding's f32 law).
    PaperCastF32,
    /// Computed torque.
    ComputedTorque,
    /// Sliding mode.
    SlidingMode,
    /// Cascade PI.
    CascadePi,
}

/// One input of the target.
#[derive(Arbitrary, Debug, Clone)]
pub struct Case {
    /// The controller.
    pub law: Law,
    /// Whether it computes in `f32` (else `f64`).
    pub f32: bool,
    /// The inputs of `init_state` (its `t` and `dt` unused).
    pub init: Frame,
    /// Initial auxiliary states (nominal 0).
    pub beta1: [F; 3],
    /// See `beta1`.
    pub beta2: [F; 3],
    /// The steps (at most [`MAX_STEPS`]; one nominal step if none).
    pub frames: Vec<Frame>,
}

/// The parameters of a variant of the paper's controller.
pub fn paper_params<T: Real>(law: Law) -> ControllerParams<T, NODES> {
    let p = ControllerParams::<T, NODES>::paper();
    let omni4 = |allocation| ControllerParams {
        robot: Layout::Preset(Preset::Omni4),
        saturation: Saturation::uniform(4, T::lit(-300.0), T::lit(300.0)),
        allocation,
        ..p
    };
    match law {
        Law::PaperExact => ControllerParams { surface: Surface::Exact, ..p },
        Law::PaperFirstOrder => ControllerParams { surface: Surface::FirstOrder { tau_f: T::lit(0.05) }, ..p },
        Law::PaperCrossTerm => ControllerParams {
            backstepping: omnictrl_core::Backstepping {
                cross_term: CrossTerm::Paper { eps: T::lit(1e-6) },
                ..p.backstepping
            },
            ..p
        },
        Law::PaperLimited => ControllerParams {
            aux: omnictrl_core::Auxiliary { compensation: Compensation::limited_default(), ..p.aux },
            ..p
        },
        Law::PaperQuadratic => ControllerParams {
            barrier: omnictrl_core::BarrierParams { lyapunov: Lyapunov::Quadratic, ..p.barrier },
            aux: omnictrl_core::Auxiliary { compensation: Compensation::Eq21, ..p.aux },
            ..p
        },
        Law::PaperOmni4Optimal => omni4(AllocationMode::optimal()),
        Law::PaperMecanum4Fault => ControllerParams {
            robot: Layout::Preset(Preset::Mecanum4),
            known_fault: Some(WheelFault { wheel: 1, effectiveness: T::lit(0.3), start: T::lit(0.01) }),
            ..omni4(AllocationMode::Clip)
        },
        _ => p,
    }
}

/// Every controller of the target in one float type, built once.
pub struct Laws<T: Real> {
    paper: Vec<(Law, Controller<T, NODES>)>,
    ct: ComputedTorque<T>,
    smc: SlidingMode<T>,
    pi: CascadePi<T>,
}

const PAPER_LAWS: [Law; 8] = [
    Law::Paper,
    Law::PaperExact,
    Law::PaperFirstOrder,
    Law::PaperCrossTerm,
    Law::PaperLimited,
    Law::PaperQuadratic,
    Law::PaperOmni4Optimal,
    Law::PaperMecanum4Fault,
];

fn ok<V, E: core::fmt::Display>(what: &str, r: Result<V, E>) -> V {
    match r {
        Ok(v) => v,
        Err(e) => panic!("{what}: {e}"),
    }
}

impl<T: Real> Laws<T> {
    fn build() -> Self {
        let paper =
            PAPER_LAWS.iter().map(|&l| (l, ok("paper's controller", Controller::new(paper_params(l))))).collect();
        let common = || ok("baseline", BaselineCommon::new(BaselineSpec::paper([T::lit(0.5); 3], [T::lit(0.5); 3])));
        Laws {
            paper,
            ct: ok("computed torque", ComputedTorque::new(common(), ComputedTorqueGains::paper())),
            smc: ok("sliding mode", SlidingMode::new(common(), SlidingModeGains::paper())),
            pi: ok("cascade PI", CascadePi::new(common(), CascadePiGains::paper())),
        }
    }
}

/// The float types the target runs in, each with its controllers.
pub trait Float: Real {
    /// The controllers in this type.
    fn laws() -> &'static Laws<Self>;
}

impl Float for f32 {
    fn laws() -> &'static Laws<f32> {
        static LAWS: OnceLock<Laws<f32>> = OnceLock::new();
        LAWS.get_or_init(Laws::build)
    }
}

impl Float for f64 {
    fn laws() -> &'static Laws<f64> {
        static LAWS: OnceLock<Laws<f64>> = OnceLock::new();
        LAWS.get_or_init(Laws::build)
    }
}

/// Runs the case's steps on `ctrl` (limits `sat` on `n` wheels of `layout`).
pub fn drive<T: Real, C: TrackingController<T>>(
    ctrl: &C,
    sat: &Saturation<T>,
    layout: &Layout<f64>,
    case: &Case,
    check: InputCheck,
) where
    C::State: Snapshot,
{
    let mut driver = Driver::new(layout);
    let n = sat.wheels;
    let init = case.init.inputs::<T>(&driver.nominal());
    let aux = AuxState { beta1: vec3(&case.beta1, &[0.0; 3]), beta2: vec3(&case.beta2, &[0.0; 3]) };
    let mut state = ctrl.init_state(&init.q, &init.v, &init.r, &aux);
    let nominal = [Frame::nominal()];
    let frames = if case.frames.is_empty() { &nominal[..] } else { &case.frames[..case.frames.len().min(MAX_STEPS)] };
    for frame in frames {
        let inp = frame.inputs::<T>(&driver.nominal());
        let out = step_checked(ctrl, &mut state, &inp, sat, n, check);
        driver.advance(&out.tau);
    }
}

fn run_in<T: Float>(case: &Case) {
    let laws = T::laws();
    let sat = Saturation::<T>::paper();
    let kiwi = Layout::default();
    match case.law {
        Law::ComputedTorque => drive(&laws.ct, &sat, &kiwi, case, InputCheck::Exact),
        Law::SlidingMode => drive(&laws.smc, &sat, &kiwi, case, InputCheck::Exact),
        Law::CascadePi => drive(&laws.pi, &sat, &kiwi, case, InputCheck::Exact),
        Law::PaperCastF32 => {}
        law => {
            let Some((_, c)) = laws.paper.iter().find(|(l, _)| *l == law) else { return };
            let p = c.params();
            drive(c, &p.saturation, &p.robot.cast(), case, InputCheck::Exact);
        }
    }
}

/// The target: any bytes, read as a [`Case`].
pub fn run(data: &[u8]) {
    let Ok(case) = Case::arbitrary_take_rest(Unstructured::new(data)) else { return };
    run_case(&case);
}

/// One case, in the float type it asks for.
pub fn run_case(case: &Case) {
    if case.law == Law::PaperCastF32 {
        static CAST: OnceLock<Cast<Controller<f32, NODES>, f32>> = OnceLock::new();
        let cast = CAST.get_or_init(|| Cast::new(ok("f32 controller", Controller::new(paper_params(Law::Paper)))));
        // The f32 limits (±300 N m) are those of f64 exactly.
        drive::<f64, _>(cast, &Saturation::paper(), &Layout::default(), case, InputCheck::RefusesBad);
    } else if case.f32 {
        run_in::<f32>(case);
    } else {
        run_in::<f64>(case);
    }
}
