//! What every control law shares: the reference point it tracks, the
//! [`TrackingController`] trait, and the step output, a [`Report`] of the
//! terms common to every law plus each law's own ([`LawTerms`]).
//!
//! The report is a fixed-size `Copy` value (no heap, `no_std`): the
//! simulator, the log writer, the Python binding and the C interface all take
//! it as it is, whatever the law.

use crate::antiwindup::AuxState;
use crate::frontend::FrontEnd;
use crate::linalg::Vec3;
use crate::plant::Plant;
use crate::real::Real;
use crate::wheels::{WheelFlags, Wheels};

/// The reference at one instant: pose `q_r` and its time derivatives
/// (world frame; m, m, rad; m/s, m/s, rad/s; m/s², m/s², rad/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint<T> {
    /// `q_r`.
    pub q: Vec3<T>,
    /// `q_r'`.
    pub dq: Vec3<T>,
    /// `q_r''`: used only by the exact-derivative surface and the
    /// model-based baselines; the paper's controller does not need it.
    pub ddq: Vec3<T>,
}

/// A trajectory-tracking controller: fixed after construction, its evolving
/// state apart, one [`StepOutput`] per period. The simulator and the
/// comparison tools take any of them.
pub trait TrackingController<T: Real> {
    /// Everything the controller remembers between steps.
    type State: Copy;

    /// The state to start from at pose `q`, body velocity `v` and the
    /// reference at the start time. `aux` gives the initial auxiliary states
    /// `beta1`, `beta2` of (10) to a law that has them; the others ignore it.
    fn init_state(&self, q: &Vec3<T>, v: &Vec3<T>, reference: &RefPoint<T>, aux: &AuxState<T>) -> Self::State;

    /// One control period at time `t`: reads `q` (world frame) and `v` (body
    /// frame), returns the torque to hold over `[t, t + dt)` and advances
    /// `state`. Never panics and never returns a non-finite torque.
    fn step(
        &self,
        state: &mut Self::State,
        t: T,
        q: &Vec3<T>,
        v: &Vec3<T>,
        reference: &RefPoint<T>,
        dt: T,
    ) -> StepOutput<T>;

    /// The measurement front end that cleans what this controller reads,
    /// with the nominal model it predicts with, when one is on
    /// ([`crate::frontend`]); the simulator runs it before each step.
    fn front_end(&self) -> Option<(&FrontEnd<T>, &Plant<T>)> {
        None
    }
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepOutput<T> {
    /// Commanded torque per wheel, N m, before the limits: `B^-1 u` (25)(34)
    /// for three wheels, the right inverse's `B^+ u` for more. Always finite;
    /// zero past the robot's wheel count.
    pub tau_cmd: Wheels<T>,
    /// Applied torque per wheel, N m: `sat(tau)` (6), or the allocation's
    /// torques. Always within the limits.
    pub tau: Wheels<T>,
    /// The terms of this step.
    pub report: Report<T>,
}

/// What one step computed: the terms every law has, then the law's own.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Report<T> {
    /// Pose error (world frame): `q - q_r - beta1` (11) for the paper's law,
    /// `q - q_r` for the baselines.
    pub e1: Vec3<T>,
    /// Velocity error (body frame): `V - alpha - beta2` (12) for the paper's
    /// law, `V` minus the law's velocity target for the baselines.
    pub e2: Vec3<T>,
    /// Barrier margins `b1 - |e1|` (positive inside the constraint set).
    pub margin1: Vec3<T>,
    /// Barrier margins `b2 - |e2|`.
    pub margin2: Vec3<T>,
    /// `|e1| < b1` and `|e2| < b2` on every axis.
    pub constraint_ok: bool,
    /// The time, measurement, reference (`q_r''` included) and `dt` were
    /// finite (and `dt > 0`). When false the step output zero torque and
    /// left the state unchanged.
    pub input_ok: bool,
    /// The law produced finite values. When false (a corrupted state) the
    /// step output zero torque and left the state unchanged.
    pub finite_ok: bool,
    /// Which wheels were clamped by the saturation (6) or held at a limit by
    /// the allocation.
    pub saturated: WheelFlags,
    /// The demand the wheels could not deliver, `u - B tau` (body frame;
    /// m/s², m/s², rad/s²): zero (to rounding) while no wheel saturates.
    pub unmet: Vec3<T>,
    /// The law's own terms.
    pub law: LawTerms<T>,
}

impl<T> Report<T> {
    /// The paper's law's terms, if this report is the paper's law's.
    pub fn paper(&self) -> Option<&PaperTerms<T>> {
        match &self.law {
            LawTerms::Paper(p) => Some(p),
            _ => None,
        }
    }
}

/// The terms only one law has.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LawTerms<T> {
    /// A law without terms of its own.
    #[default]
    None,
    /// The paper's law ([`crate::Controller`]).
    Paper(PaperTerms<T>),
    /// [`crate::baselines::ComputedTorque`].
    ComputedTorque(ComputedTorqueTerms<T>),
    /// [`crate::baselines::SlidingMode`].
    SlidingMode(SlidingModeTerms<T>),
    /// [`crate::baselines::CascadePi`].
    CascadePi(CascadePiTerms<T>),
}

impl<T: Real> LawTerms<T> {
    /// The terms in the paper's layout, the one the flat log (`crate::log`)
    /// and the front ends' step dictionaries share: the paper's law as it
    /// is; a baseline's body-velocity target (the `V_r` or `V_cmd` its `e2`
    /// is measured from) where the paper has `alpha`, the sliding variable
    /// where the paper has `lambda2`, and zero for the terms it lacks.
    pub fn paper_layout(&self) -> PaperTerms<T> {
        let zero = PaperTerms::default();
        match *self {
            LawTerms::None => zero,
            LawTerms::Paper(p) => p,
            LawTerms::ComputedTorque(c) => PaperTerms { alpha: c.v_r, ..zero },
            LawTerms::SlidingMode(s) => PaperTerms { alpha: s.v_r, lambda2: s.s, ..zero },
            LawTerms::CascadePi(c) => PaperTerms { alpha: c.v_cmd, ..zero },
        }
    }
}

/// The paper's law's own terms of one step (what plots, metrics and tests read).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PaperTerms<T> {
    /// Virtual control `alpha` (18).
    pub alpha: Vec3<T>,
    /// `xi1'` of (24): the dynamic surface's estimate of `alpha'`.
    pub alpha_dot: Vec3<T>,
    /// `lambda1` (16).
    pub lambda1: Vec3<T>,
    /// `lambda2` (16).
    pub lambda2: Vec3<T>,
    /// RBF network output `W^T phi` (9).
    pub nn: Vec3<T>,
    /// `beta1` at the start of the step.
    pub beta1: Vec3<T>,
    /// `beta2` at the start of the step.
    pub beta2: Vec3<T>,
    /// Saturation error `dtau` per wheel (7) or (21); `B dtau` drives (10).
    pub dtau: Wheels<T>,
    /// Some barrier term was evaluated at a clipped error (see
    /// [`crate::barrier::BarrierParams::clip`]).
    pub clipped: bool,
}

/// The computed-torque law's own terms of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComputedTorqueTerms<T> {
    /// Reference body velocity `V_r = S^T q_r'` (m/s, m/s, rad/s); `e2 = V - V_r`.
    pub v_r: Vec3<T>,
    /// Commanded world-frame pose acceleration `q''` (m/s², m/s², rad/s²).
    pub qdd: Vec3<T>,
}

/// The sliding-mode law's own terms of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlidingModeTerms<T> {
    /// Reference body velocity `V_r = S^T q_r'`; `e2 = V - V_r`.
    pub v_r: Vec3<T>,
    /// Sliding variable `s = (q' - q_r') + Lambda (q - q_r)` (m/s, m/s, rad/s).
    pub s: Vec3<T>,
    /// Commanded world-frame pose acceleration `q''`.
    pub qdd: Vec3<T>,
}

/// The cascade PI law's own terms of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CascadePiTerms<T> {
    /// Body velocity command of the outer loop `V_cmd`; `e2 = V - V_cmd`.
    pub v_cmd: Vec3<T>,
    /// Wheel speed commands (rad/s).
    pub w_cmd: Wheels<T>,
    /// Wheel speed errors `w_cmd - w` fed to the PI loops (rad/s).
    pub w_err: Wheels<T>,
}
