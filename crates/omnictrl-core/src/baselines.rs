//! Controllers a user would pick instead of the paper's, with the same step
//! API ([`TrackingController`]) and report, for comparisons:
//!
//! - [`ComputedTorque`]: feedback linearisation with the nominal model and
//!   PD on the pose error;
//! - [`SlidingMode`]: a sliding surface on the pose error with a boundary
//!   layer, inverted through the nominal model;
//! - [`CascadePi`]: a kinematic outer loop (P on the pose → body velocity)
//!   over per-wheel PI velocity loops, the structure of a typical ROS 2
//!   omni-wheel base controller.
//!
//! The model-inverting two share their body-frame demand among the wheels
//! by the same allocation as the paper's law ([`crate::allocation`]); the
//! cascade clips its wheel torques to the limits (6). Their report fills
//! the common terms — `e1 = q - q_r`, `e2 = V - V_r` (`V_r = S^T q_r'`, or
//! the outer loop's `V_cmd`), the margins against the scenario's bounds
//! `b1`, `b2` (which they do not enforce) — and their own terms
//! ([`ComputedTorqueTerms`], [`SlidingModeTerms`], [`CascadePiTerms`]).
//!
//! Each law's gains are one struct ([`ComputedTorqueGains`],
//! [`SlidingModeGains`], [`CascadePiGains`]) whose [`Default`] is the
//! default of the scenario files; with the `serde` feature its field names
//! are the flat `[controller]` keys (`ct_kp`, `smc_phi`, `cascade_ki`, ...).

use crate::allocation::{AllocationMode, Allocator};
use crate::antiwindup::AuxState;
use crate::error::{each3, non_negative, positive, Error};
use crate::linalg::{all_finite, rotate, rotate_t, Vec3};
use crate::plant::{Layout, ParamGroup, Plant, PlantParams};
use crate::real::Real;
use crate::saturation::Saturation;
use crate::tracking::{
    CascadePiTerms, ComputedTorqueTerms, LawTerms, RefPoint, Report, SlidingModeTerms, StepOutput, TrackingController,
};
use crate::wheels::{apply, Wheels, MAX_WHEELS};

/// What every baseline shares: nominal model, torque limits, report bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineCommon<T> {
    model: Plant<T>,
    sat: Saturation<T>,
    allocator: Allocator<T>,
    b1: Vec3<T>,
    b2: Vec3<T>,
}

/// What a baseline is built on besides its gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineSpec<T> {
    /// The nominal model's parameters.
    pub model: PlantParams<T>,
    /// The robot's wheels.
    pub robot: Layout<T>,
    /// Per-wheel torque limits (6), N m.
    pub saturation: Saturation<T>,
    /// How a body-frame demand becomes wheel torques.
    pub allocation: AllocationMode<T>,
    /// Report bound on the pose error `b1` (m, m, rad).
    pub b1: Vec3<T>,
    /// Report bound on the velocity error `b2` (m/s, m/s, rad/s).
    pub b2: Vec3<T>,
}

impl<T: Real> BaselineSpec<T> {
    /// The paper's robot and limits with the given report bounds.
    pub fn paper(b1: Vec3<T>, b2: Vec3<T>) -> Self {
        BaselineSpec {
            model: PlantParams::paper(),
            robot: Layout::default(),
            saturation: Saturation::paper(),
            allocation: AllocationMode::Clip,
            b1,
            b2,
        }
    }
}

impl<T: Real> BaselineCommon<T> {
    /// Validates the shared parameters (field names as for the paper's controller).
    pub fn new(spec: BaselineSpec<T>) -> Result<Self, Error> {
        let model = Plant::with_layout(spec.model, &spec.robot, ParamGroup::Model)?;
        let sat = spec.saturation;
        sat.validate(model.n_wheels())?;
        let allocator = Allocator::new(&model.B, model.n_wheels(), spec.allocation)?;
        each3("controller.b1", &spec.b1, positive)?;
        each3("controller.b2", &spec.b2, positive)?;
        Ok(BaselineCommon { model, sat, allocator, b1: spec.b1, b2: spec.b2 })
    }

    /// Valid input, or the zero-torque output the paper's controller also
    /// gives (with the law's terms `law`).
    fn guard(&self, t: T, q: &Vec3<T>, v: &Vec3<T>, r: &RefPoint<T>, dt: T, law: LawTerms<T>) -> Option<StepOutput<T>> {
        let ok = t.is_finite()
            && all_finite(q)
            && all_finite(v)
            && all_finite(&r.q)
            && all_finite(&r.dq)
            && all_finite(&r.ddq)
            && dt.is_finite()
            && dt > T::zero();
        if ok {
            return None;
        }
        let (tau, saturated) = self.sat.apply(&[T::zero(); MAX_WHEELS]);
        let report = Report { input_ok: false, finite_ok: true, saturated, law, ..Report::default() };
        Some(StepOutput { tau_cmd: [T::zero(); MAX_WHEELS], tau, report })
    }

    /// Shares the body-frame demand `u` among the wheels within the limits
    /// and fills the report.
    fn finish_demand(&self, u: Vec3<T>, e1: Vec3<T>, e2: Vec3<T>, law: LawTerms<T>) -> StepOutput<T> {
        let a = self.allocator.allocate(&u, &self.sat.min, &self.sat.max); // tau = B^-1 u, then (6)
        if !a.tau_cmd.iter().chain(&a.unmet).all(|x| x.is_finite()) {
            return self.refused(e1, e2, law);
        }
        self.report(a.tau_cmd, a.tau, a.saturated, a.unmet, true, e1, e2, law)
    }

    /// Clips the wheel torques `tau_cmd` and fills the report.
    fn finish(&self, tau_cmd: Wheels<T>, e1: Vec3<T>, e2: Vec3<T>, law: LawTerms<T>) -> StepOutput<T> {
        let (tau, saturated) = self.sat.apply(&tau_cmd); // (6)
        let n = self.model.n_wheels();
        let lost: Wheels<T> = core::array::from_fn(|i| tau_cmd[i] - tau[i]);
        let unmet = apply(&self.model.B, &lost, n); // B (tau_cmd - sat(tau_cmd))
        if !tau_cmd.iter().chain(&unmet).all(|x| x.is_finite()) {
            return self.refused(e1, e2, law);
        }
        self.report(tau_cmd, tau, saturated, unmet, true, e1, e2, law)
    }

    /// The output of a law whose values were not finite (its command, or the
    /// demand left unmet, overflowed), as the paper's controller gives it:
    /// zero torque clamped into the limits, nothing reported unmet.
    fn refused(&self, e1: Vec3<T>, e2: Vec3<T>, law: LawTerms<T>) -> StepOutput<T> {
        let (tau, saturated) = self.sat.apply(&[T::zero(); MAX_WHEELS]);
        self.report([T::zero(); MAX_WHEELS], tau, saturated, [T::zero(); 3], false, e1, e2, law)
    }

    /// The output with the report's errors, margins and the law's terms.
    #[allow(clippy::too_many_arguments)]
    fn report(
        &self,
        tau_cmd: Wheels<T>,
        tau: Wheels<T>,
        saturated: crate::wheels::WheelFlags,
        unmet: Vec3<T>,
        finite_ok: bool,
        e1: Vec3<T>,
        e2: Vec3<T>,
        law: LawTerms<T>,
    ) -> StepOutput<T> {
        let mut report = Report { e1, e2, input_ok: true, finite_ok, saturated, unmet, law, ..Report::default() };
        let mut inside = true;
        for i in 0..3 {
            report.margin1[i] = self.b1[i] - e1[i].abs();
            report.margin2[i] = self.b2[i] - e2[i].abs();
            inside &= report.margin1[i] > T::zero() && report.margin2[i] > T::zero();
        }
        report.constraint_ok = inside;
        StepOutput { tau_cmd, tau, report }
    }

    /// The shape both model-inverting baselines share: checks the input,
    /// asks `law(e, e', q_r'')` for a world-frame pose acceleration (and a
    /// 3-vector of its own, e.g. a sliding variable), inverts the nominal
    /// model and fills the report; `terms(V_r, q'', own)` makes the law's terms.
    #[allow(clippy::too_many_arguments)]
    fn accelerate(
        &self,
        t: T,
        q: &Vec3<T>,
        v: &Vec3<T>,
        r: &RefPoint<T>,
        dt: T,
        law: impl Fn(&Vec3<T>, &Vec3<T>, &Vec3<T>) -> (Vec3<T>, Vec3<T>),
        terms: impl Fn(Vec3<T>, Vec3<T>, Vec3<T>) -> LawTerms<T>,
    ) -> StepOutput<T> {
        let zero = [T::zero(); 3];
        if let Some(out) = self.guard(t, q, v, r, dt, terms(zero, zero, zero)) {
            return out;
        }
        let (sin, cos) = q[2].sin_cos_fast();
        let (e, de, vr) = self.errors(sin, cos, q, v, r);
        let (qdd, own) = law(&e, &de, &r.ddq);
        let u = self.invert(sin, cos, v, &qdd);
        self.finish_demand(u, e, [v[0] - vr[0], v[1] - vr[1], v[2] - vr[2]], terms(vr, qdd, own))
    }

    /// Pose error `q - q_r`, its rate `S V - q_r'` (world frame), `V_r = S^T q_r'`.
    fn errors(&self, sin: T, cos: T, q: &Vec3<T>, v: &Vec3<T>, r: &RefPoint<T>) -> (Vec3<T>, Vec3<T>, Vec3<T>) {
        let qd = rotate(sin, cos, v); // (1)
        let e = [q[0] - r.q[0], q[1] - r.q[1], q[2] - r.q[2]];
        let de = [qd[0] - r.dq[0], qd[1] - r.dq[1], qd[2] - r.dq[2]];
        (e, de, rotate_t(sin, cos, &r.dq))
    }

    /// The body-frame demand `u = V' - G(V)` that produces the world-frame
    /// pose acceleration `qdd` on the nominal model, `V' = S^T (qdd - S' V)`
    /// (5); the wheels then get `tau = B^-1 u` or its allocation.
    fn invert(&self, sin: T, cos: T, v: &Vec3<T>, qdd: &Vec3<T>) -> Vec3<T> {
        let w = v[2];
        let sdot_v = [w * (-sin * v[0] - cos * v[1]), w * (cos * v[0] - sin * v[1]), T::zero()]; // S' V
        let dv = rotate_t(sin, cos, &[qdd[0] - sdot_v[0], qdd[1] - sdot_v[1], qdd[2]]);
        let g = self.model.drift(v); // A1 V + F(V)
        [dv[0] - g[0], dv[1] - g[1], dv[2] - g[2]]
    }
}

/// The computed-torque gains.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ComputedTorqueGains<T> {
    /// Pose gain `Kp > 0` per axis, 1/s² (`controller.ct_kp`).
    #[cfg_attr(feature = "serde", serde(rename = "ct_kp"))]
    pub kp: Vec3<T>,
    /// Rate gain `Kd > 0` per axis, 1/s (`controller.ct_kd`).
    #[cfg_attr(feature = "serde", serde(rename = "ct_kd"))]
    pub kd: Vec3<T>,
}

impl<T: Real> ComputedTorqueGains<T> {
    /// The defaults: 4 1/s² and 4 1/s per axis (critically damped).
    pub fn paper() -> Self {
        ComputedTorqueGains { kp: [T::lit(4.0); 3], kd: [T::lit(4.0); 3] }
    }

    /// Checks the gains; errors name `controller.ct_kp`, `controller.ct_kd`.
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.ct_kp", &self.kp, positive)?;
        each3("controller.ct_kd", &self.kd, positive)
    }
}

impl<T: Real> Default for ComputedTorqueGains<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Computed-torque control: `q'' = q_r'' - Kd (q' - q_r') - Kp (q - q_r)`
/// realised through the nominal model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorque<T> {
    common: BaselineCommon<T>,
    gains: ComputedTorqueGains<T>,
}

impl<T: Real> ComputedTorque<T> {
    /// Validates the gains.
    pub fn new(common: BaselineCommon<T>, gains: ComputedTorqueGains<T>) -> Result<Self, Error> {
        gains.validate()?;
        Ok(ComputedTorque { common, gains })
    }

    /// The gains the law was built with.
    pub fn gains(&self) -> &ComputedTorqueGains<T> {
        &self.gains
    }
}

impl<T: Real> TrackingController<T> for ComputedTorque<T> {
    type State = ();
    fn init_state(&self, _: &Vec3<T>, _: &Vec3<T>, _: &RefPoint<T>, _: &AuxState<T>) {}
    fn step(&self, _: &mut (), t: T, q: &Vec3<T>, v: &Vec3<T>, r: &RefPoint<T>, dt: T) -> StepOutput<T> {
        self.common.accelerate(
            t,
            q,
            v,
            r,
            dt,
            |e, de, ddq| {
                let mut qdd = [T::zero(); 3];
                for i in 0..3 {
                    qdd[i] = ddq[i] - self.gains.kd[i] * de[i] - self.gains.kp[i] * e[i];
                    // PD + feed-forward
                }
                (qdd, [T::zero(); 3])
            },
            |v_r, qdd, _| LawTerms::ComputedTorque(ComputedTorqueTerms { v_r, qdd }),
        )
    }
}

/// Sliding-mode control with a boundary layer: surface
/// `s = (q' - q_r') + Lambda (q - q_r)`,
/// `q'' = q_r'' - Lambda (q' - q_r') - K sat(s / phi)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingMode<T> {
    common: BaselineCommon<T>,
    gains: SlidingModeGains<T>,
}

/// The sliding-mode gains, all positive per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlidingModeGains<T> {
    /// Surface slope `Lambda`, 1/s (`controller.smc_lambda`).
    #[cfg_attr(feature = "serde", serde(rename = "smc_lambda"))]
    pub lambda: Vec3<T>,
    /// Switching gain `K`, m/s², m/s², rad/s² (`controller.smc_k`).
    #[cfg_attr(feature = "serde", serde(rename = "smc_k"))]
    pub k: Vec3<T>,
    /// Boundary-layer width `phi`, m/s, m/s, rad/s (`controller.smc_phi`).
    #[cfg_attr(feature = "serde", serde(rename = "smc_phi"))]
    pub phi: Vec3<T>,
}

impl<T: Real> SlidingModeGains<T> {
    /// The defaults: `lambda = 2` 1/s, `k = 1`, `phi = 0.1` per axis.
    pub fn paper() -> Self {
        SlidingModeGains { lambda: [T::lit(2.0); 3], k: [T::lit(1.0); 3], phi: [T::lit(0.1); 3] }
    }

    /// Checks the gains; errors name `controller.smc_lambda`, `controller.smc_k`, `controller.smc_phi`.
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.smc_lambda", &self.lambda, positive)?;
        each3("controller.smc_k", &self.k, positive)?;
        each3("controller.smc_phi", &self.phi, positive)
    }
}

impl<T: Real> Default for SlidingModeGains<T> {
    fn default() -> Self {
        Self::paper()
    }
}

impl<T: Real> SlidingMode<T> {
    /// Validates the gains.
    pub fn new(common: BaselineCommon<T>, gains: SlidingModeGains<T>) -> Result<Self, Error> {
        gains.validate()?;
        Ok(SlidingMode { common, gains })
    }

    /// The gains the law was built with.
    pub fn gains(&self) -> &SlidingModeGains<T> {
        &self.gains
    }
}

impl<T: Real> TrackingController<T> for SlidingMode<T> {
    type State = ();
    fn init_state(&self, _: &Vec3<T>, _: &Vec3<T>, _: &RefPoint<T>, _: &AuxState<T>) {}
    fn step(&self, _: &mut (), t: T, q: &Vec3<T>, v: &Vec3<T>, r: &RefPoint<T>, dt: T) -> StepOutput<T> {
        self.common.accelerate(
            t,
            q,
            v,
            r,
            dt,
            |e, de, ddq| {
                let mut qdd = [T::zero(); 3];
                let mut surface = [T::zero(); 3];
                let g = &self.gains;
                for i in 0..3 {
                    surface[i] = de[i] + g.lambda[i] * e[i]; // s
                    let sat_s = (surface[i] / g.phi[i]).max(-T::one()).min(T::one()); // boundary layer
                    qdd[i] = ddq[i] - g.lambda[i] * de[i] - g.k[i] * sat_s;
                }
                (qdd, surface)
            },
            |v_r, qdd, s| LawTerms::SlidingMode(SlidingModeTerms { v_r, s, qdd }),
        )
    }
}

/// Kinematic outer loop and per-wheel PI velocity loops:
/// `V_cmd = S^T (q_r' + Kp_pose (q_r - q))`, wheel speed commands from the
/// wheel kinematics, `tau_i = Kp e_i + Ki ∫ e_i` with conditional
/// integration (the integrator holds while its wheel saturates outwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadePi<T> {
    common: BaselineCommon<T>,
    gains: CascadePiGains<T>,
}

/// The cascade PI gains.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "T: Real + serde::Serialize", deserialize = "T: Real + serde::Deserialize<'de>"))
)]
pub struct CascadePiGains<T> {
    /// Outer pose gain `> 0` per axis, 1/s (`controller.cascade_kp_pose`).
    #[cfg_attr(feature = "serde", serde(rename = "cascade_kp_pose"))]
    pub kp_pose: Vec3<T>,
    /// Wheel proportional gain `> 0` per wheel, N m s/rad (`controller.cascade_kp`).
    #[cfg_attr(feature = "serde", serde(rename = "cascade_kp", with = "crate::keys::wheels"))]
    pub kp: Wheels<T>,
    /// Wheel integral gain `>= 0` per wheel, N m/rad (`controller.cascade_ki`).
    #[cfg_attr(feature = "serde", serde(rename = "cascade_ki", with = "crate::keys::wheels"))]
    pub ki: Wheels<T>,
}

impl<T: Real> CascadePiGains<T> {
    /// The defaults: `kp_pose = 0.5` 1/s, `kp = 2` N m s/rad, `ki = 4` N m/rad.
    pub fn paper() -> Self {
        Self::uniform(3, [T::lit(0.5); 3], T::lit(2.0), T::lit(4.0))
    }

    /// The same wheel gains `kp`, `ki` on each of `wheels` wheels.
    pub fn uniform(wheels: usize, kp_pose: Vec3<T>, kp: T, ki: T) -> Self {
        let mut g = CascadePiGains { kp_pose, kp: [T::zero(); MAX_WHEELS], ki: [T::zero(); MAX_WHEELS] };
        g.kp[..wheels.min(MAX_WHEELS)].fill(kp);
        g.ki[..wheels.min(MAX_WHEELS)].fill(ki);
        g
    }

    /// Checks the gains of a robot of `n` wheels; errors name
    /// `controller.cascade_kp_pose`, `controller.cascade_kp`, `controller.cascade_ki`.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        each3("controller.cascade_kp_pose", &self.kp_pose, positive)?;
        for i in 0..n.min(MAX_WHEELS) {
            positive("controller.cascade_kp", Some(i), self.kp[i].to_f64_lossless())?;
            non_negative("controller.cascade_ki", Some(i), self.ki[i].to_f64_lossless())?;
        }
        Ok(())
    }
}

impl<T: Real> Default for CascadePiGains<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Integrators of the wheel PI loops, N m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CascadeState<T> {
    /// `Ki ∫ (w_cmd - w) dt` per wheel.
    pub integral: Wheels<T>,
}

impl<T: Real> CascadePi<T> {
    /// Validates the gains.
    pub fn new(common: BaselineCommon<T>, gains: CascadePiGains<T>) -> Result<Self, Error> {
        gains.validate(common.model.n_wheels())?;
        Ok(CascadePi { common, gains })
    }

    /// The gains the law was built with.
    pub fn gains(&self) -> &CascadePiGains<T> {
        &self.gains
    }
}

impl<T: Real> TrackingController<T> for CascadePi<T> {
    type State = CascadeState<T>;
    fn init_state(&self, _: &Vec3<T>, _: &Vec3<T>, _: &RefPoint<T>, _: &AuxState<T>) -> CascadeState<T> {
        CascadeState::default()
    }
    fn step(&self, s: &mut CascadeState<T>, t: T, q: &Vec3<T>, v: &Vec3<T>, r: &RefPoint<T>, dt: T) -> StepOutput<T> {
        let c = &self.common;
        if let Some(out) = c.guard(t, q, v, r, dt, LawTerms::CascadePi(CascadePiTerms::default())) {
            return out;
        }
        let (sin, cos) = q[2].sin_cos_fast();
        let (e, _, _) = c.errors(sin, cos, q, v, r);
        let mut world = [T::zero(); 3];
        for i in 0..3 {
            world[i] = r.dq[i] - self.gains.kp_pose[i] * e[i]; // outer P loop, world frame
        }
        let v_cmd = rotate_t(sin, cos, &world);
        let w_cmd = c.model.wheel_speeds(&v_cmd);
        let w = c.model.wheel_speeds(v);
        let mut tau = [T::zero(); MAX_WHEELS];
        let mut err = [T::zero(); MAX_WHEELS];
        let n = c.model.n_wheels();
        for i in 0..n {
            err[i] = w_cmd[i] - w[i];
            tau[i] = self.gains.kp[i] * err[i] + s.integral[i]; // PI
        }
        let terms = LawTerms::CascadePi(CascadePiTerms { v_cmd, w_cmd, w_err: err });
        let out = c.finish(tau, e, [v[0] - v_cmd[0], v[1] - v_cmd[1], v[2] - v_cmd[2]], terms);
        if !out.report.finite_ok {
            return out; // the integrators stay as they were, as the report says
        }
        for i in 0..n {
            let pushing_out =
                (tau[i] > c.sat.max[i] && err[i] > T::zero()) || (tau[i] < c.sat.min[i] && err[i] < T::zero());
            if !pushing_out {
                s.integral[i] = s.integral[i] + dt * self.gains.ki[i] * err[i]; // conditional integration
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn common() -> BaselineCommon<f64> {
        BaselineCommon::new(BaselineSpec::paper([0.5; 3], [0.5; 3])).unwrap()
    }

    #[test]
    fn inversion_reproduces_the_commanded_acceleration() {
        // On the nominal model without disturbance, the torque from `invert`
        // gives exactly the world-frame acceleration asked for.
        let c = common();
        let q: Vec3<f64> = [0.1, -0.2, 0.7];
        let v = [0.3, -0.1, 0.4];
        let qdd = [0.05, -0.02, 0.3];
        let (s, co) = q[2].sin_cos();
        let u = c.invert(s, co, &v, &qdd);
        let tau = crate::wheels::distribute(&c.model.B_inv, &u, 3);
        let dv = c.model.acceleration(&v, &tau, &[0.0; 3]);
        // q'' = S V' + S' V
        let w = v[2];
        let sv = rotate(s, co, &dv);
        let got = [sv[0] + w * (-s * v[0] - co * v[1]), sv[1] + w * (co * v[0] - s * v[1]), sv[2]];
        for i in 0..3 {
            assert!((got[i] - qdd[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn baselines_reject_bad_gains_and_inputs() {
        assert_eq!(
            ComputedTorque::new(common(), ComputedTorqueGains { kp: [0.0; 3], ..ComputedTorqueGains::paper() })
                .unwrap_err()
                .field(),
            "controller.ct_kp"
        );
        assert_eq!(
            SlidingMode::new(common(), SlidingModeGains { phi: [0.0; 3], ..SlidingModeGains::paper() })
                .unwrap_err()
                .field(),
            "controller.smc_phi"
        );
        assert_eq!(
            CascadePi::new(common(), CascadePiGains { ki: [-1.0; MAX_WHEELS], ..CascadePiGains::paper() })
                .unwrap_err()
                .field(),
            "controller.cascade_ki"
        );
        let ct = ComputedTorque::new(common(), ComputedTorqueGains::paper()).unwrap();
        let out = ct.step(&mut (), 0.0, &[f64::NAN; 3], &[0.0; 3], &RefPoint::default(), 1e-3);
        assert!(!out.report.input_ok && out.tau == [0.0; MAX_WHEELS]);
    }

    #[test]
    fn baselines_report_their_own_terms() {
        let smc = SlidingMode::new(common(), SlidingModeGains::paper()).unwrap();
        let r = RefPoint::<f64> { q: [0.1, 0.0, 0.0], dq: [0.1, 0.0, 0.0], ddq: [0.0; 3] };
        let out = smc.step(&mut (), 0.0, &[0.0; 3], &[0.0; 3], &r, 1e-3);
        let LawTerms::SlidingMode(t) = out.report.law else { panic!("{:?}", out.report.law) };
        // s = (q' - q_r') + lambda (q - q_r) at q = 0, V = 0
        assert_eq!(t.s, [-0.1 - 2.0 * 0.1, 0.0, 0.0]);
        assert_eq!(out.report.law.paper_layout().lambda2, t.s);
        assert_eq!(out.report.law.paper_layout().alpha, t.v_r);
        assert!(out.report.paper().is_none());
        let pi = CascadePi::new(common(), CascadePiGains::uniform(3, [1.0; 3], 1.0, 1.0)).unwrap();
        let mut st = pi.init_state(&[0.0; 3], &[0.0; 3], &r, &AuxState::default());
        let out = pi.step(&mut st, 0.0, &[0.0; 3], &[0.0; 3], &r, 1e-3);
        assert!(matches!(out.report.law, LawTerms::CascadePi(c) if c.w_err == c.w_cmd));
    }

    #[test]
    fn baselines_flag_a_non_finite_time() {
        // Found by fuzzing: the time was not checked.
        let ct = ComputedTorque::new(common(), ComputedTorqueGains::paper()).unwrap();
        let out = ct.step(&mut (), f64::NAN, &[0.0; 3], &[0.0; 3], &RefPoint::default(), 1e-3);
        assert!(!out.report.input_ok && out.tau == [0.0; MAX_WHEELS]);
        let pi = CascadePi::new(common(), CascadePiGains::paper()).unwrap();
        let mut s = CascadeState::<f64>::default();
        let out = pi.step(&mut s, f64::INFINITY, &[0.0; 3], &[0.0; 3], &RefPoint::default(), 1e-3);
        assert!(!out.report.input_ok && out.tau == [0.0; MAX_WHEELS]);
    }

    #[test]
    fn an_overflowing_demand_gives_zero_torque() {
        // Found by fuzzing: when `B^-1 u` overflowed, the report said so and
        // zeroed the command, but the wheels got the allocation of the
        // overflowed demand (here +300 N m on two wheels).
        let smc = SlidingMode::new(common(), SlidingModeGains::paper()).unwrap();
        let r = RefPoint { q: [0.0; 3], dq: [0.15, 0.2, 0.1], ddq: [-f64::MAX, 0.0, 0.0] };
        let out = smc.step(&mut (), 0.0, &[1e45, -0.4, 0.3], &[0.0, 0.1, 0.1], &r, 1e-3);
        assert!(out.report.input_ok && !out.report.finite_ok);
        assert_eq!((out.tau_cmd, out.tau, out.report.unmet), ([0.0; MAX_WHEELS], [0.0; MAX_WHEELS], [0.0; 3]));
    }

    #[test]
    fn a_refused_cascade_step_keeps_the_integrators() {
        // Found by fuzzing: a step whose wheel speeds overflowed reported
        // `finite_ok = false` but still moved the integrators.
        let spec = BaselineSpec {
            robot: Layout::Preset(crate::Preset::Omni4),
            saturation: Saturation::uniform(4, -300.0, 300.0),
            ..BaselineSpec::paper([0.5f32; 3], [0.5; 3])
        };
        let gains = CascadePiGains::uniform(4, [0.5; 3], 2.0, 4.0);
        let pi = CascadePi::new(BaselineCommon::new(spec).unwrap(), gains).unwrap();
        let mut s = CascadeState::<f32> { integral: [0.5; MAX_WHEELS] };
        // The wheel speeds of this pose error overflow to inf - inf = NaN.
        let out = pi.step(&mut s, 0.0, &[1.7e38, -0.4, 0.3], &[0.1; 3], &RefPoint::default(), 1e-3);
        assert!(out.report.input_ok && !out.report.finite_ok);
        assert_eq!(s.integral, [0.5; MAX_WHEELS]);
    }

    #[test]
    fn an_overflowing_unmet_demand_gives_zero_torque() {
        // Found by fuzzing: a finite command near the float range (f32, a
        // reference rate of 1.9e37 rad/s) left B (tau_cmd - sat(tau_cmd))
        // infinite in the report.
        let c = BaselineCommon::new(BaselineSpec::paper([0.5f32; 3], [0.5; 3])).unwrap();
        let pi = CascadePi::new(c, CascadePiGains::paper()).unwrap();
        let mut s = CascadeState::<f32>::default();
        let r = RefPoint { q: [0.0; 3], dq: [0.15, 0.2, 1.89e37], ddq: [0.0; 3] };
        let out = pi.step(&mut s, 0.0, &[0.4, -0.4, 0.3], &[0.1; 3], &r, 1e-3);
        assert!(out.report.input_ok && !out.report.finite_ok);
        assert_eq!((out.tau, out.report.unmet), ([0.0; MAX_WHEELS], [0.0; 3]));
        assert_eq!(s.integral, [0.0; MAX_WHEELS]);
    }

    #[test]
    fn cascade_integrator_holds_under_saturation() {
        let spec =
            BaselineSpec { saturation: Saturation::uniform(3, -0.1, 0.1), ..BaselineSpec::paper([0.5; 3], [0.5; 3]) };
        let c = BaselineCommon::new(spec).unwrap();
        let pi = CascadePi::new(c, CascadePiGains::uniform(3, [1.0; 3], 1.0, 5.0)).unwrap();
        let mut s = CascadeState::<f64>::default();
        let r = RefPoint::<f64> { q: [1.0, 0.0, 0.0], ..RefPoint::default() };
        for _ in 0..1000 {
            let out: StepOutput<f64> = pi.step(&mut s, 0.0, &[0.0; 3], &[0.0; 3], &r, 1e-3);
            assert!(out.tau.iter().all(|t| t.abs() <= 0.1));
        }
        // Wheels 1 and 2 push outwards all the time: their integrators stay small.
        assert!(s.integral.iter().all(|x| x.abs() < 0.2), "{:?}", s.integral);
    }
}
