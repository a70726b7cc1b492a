//! The invariants every step must keep, whatever its inputs and state.

use crate::values::Inputs;
use omnictrl_core::baselines::CascadeState;
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{Real, Saturation, State, StepOutput, TrackingController};

/// A controller state as bits, to tell whether a step changed it (NaN
/// compares unequal to itself, its bits do not).
pub trait Snapshot {
    /// Every number of the state, as bits, in a fixed order.
    fn snapshot(&self) -> Vec<u64>;
}

fn bits<T: Real>(out: &mut Vec<u64>, values: &[T]) {
    out.extend(values.iter().map(|x| x.to_f64_lossless().to_bits()));
}

impl<T: Real, const N: usize> Snapshot for State<T, N> {
    fn snapshot(&self) -> Vec<u64> {
        let mut out = Vec::with_capacity(12 + 3 * N);
        bits(&mut out, &self.aux.beta1);
        bits(&mut out, &self.aux.beta2);
        bits(&mut out, &self.surface.xi1);
        bits(&mut out, &self.surface.xi2);
        for row in &self.weights.w {
            bits(&mut out, row);
        }
        out
    }
}

impl Snapshot for () {
    fn snapshot(&self) -> Vec<u64> {
        Vec::new()
    }
}

impl<T: Real> Snapshot for CascadeState<T> {
    fn snapshot(&self) -> Vec<u64> {
        let mut out = Vec::with_capacity(MAX_WHEELS);
        bits(&mut out, &self.integral);
        out
    }
}

/// How strictly `report.input_ok` is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputCheck {
    /// `input_ok` exactly when every input is finite and `dt > 0`.
    Exact,
    /// Only: a non-finite input (or `dt <= 0`) gives `input_ok == false`.
    /// For a controller that computes in a narrower type than its inputs
    /// (a finite `f64` may round to an infinite `f32`).
    RefusesBad,
}

/// One step of `ctrl` with the invariants checked: the torques finite,
/// within the limits `sat` on the first `n` wheels and zero past them; a
/// non-finite input flagged; zero torque and the state unchanged whenever
/// the step refused its input or its own result.
pub fn step_checked<T: Real, C: TrackingController<T>>(
    ctrl: &C,
    state: &mut C::State,
    inp: &Inputs<T>,
    sat: &Saturation<T>,
    n: usize,
    input_check: InputCheck,
) -> StepOutput<T>
where
    C::State: Snapshot,
{
    let before = state.snapshot();
    let out = ctrl.step(state, inp.t, &inp.q, &inp.v, &inp.r, inp.dt);
    let r = &out.report;
    let ctx = || format!("inputs {inp:?}\noutput {out:?}");
    for i in 0..MAX_WHEELS {
        let (tau, cmd) = (out.tau[i], out.tau_cmd[i]);
        if i < n {
            assert!(tau.is_finite() && cmd.is_finite(), "wheel {i}: torque not finite\n{}", ctx());
            assert!(sat.min[i] <= tau && tau <= sat.max[i], "wheel {i}: torque outside the limits\n{}", ctx());
        } else {
            assert!(tau == T::zero() && cmd == T::zero(), "wheel {i} past the robot's {n}: torque\n{}", ctx());
            assert!(!r.saturated[i], "wheel {i} past the robot's {n}: saturated\n{}", ctx());
        }
    }
    assert!(r.unmet.iter().all(|x| x.is_finite()), "unmet demand not finite\n{}", ctx());
    let usable = inp.usable();
    if !usable {
        assert!(!r.input_ok, "a non-finite input (or dt <= 0) not flagged\n{}", ctx());
    }
    if input_check == InputCheck::Exact && usable {
        assert!(r.input_ok, "finite inputs refused\n{}", ctx());
    }
    if !r.input_ok {
        assert!(!r.constraint_ok, "refused input: constraint_ok set\n{}", ctx());
    }
    if !r.input_ok || !r.finite_ok {
        let (zero, _) = sat.apply(&[T::zero(); MAX_WHEELS]);
        assert!(out.tau_cmd == [T::zero(); MAX_WHEELS], "refused step: command not zero\n{}", ctx());
        assert!(out.tau == zero, "refused step: torque not the clamped zero\n{}", ctx());
        assert!(state.snapshot() == before, "refused step: state changed\n{}", ctx());
    }
    out
}
