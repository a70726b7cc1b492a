//! Changing the float type: the whole parameters (each block casts its own,
//! in its own module), states and outputs cast between `f32` and `f64`, and
//! [`Cast`], which runs a controller in one type inside a loop in another:
//! the `f32` controller a microcontroller would run, closed on the `f64`
//! plant of the simulator.

use crate::allocation::AllocationMode;
use crate::antiwindup::AuxState;
use crate::controller::{ControllerParams, State};
use crate::linalg::Vec3;
use crate::rbf::RbfWeights;
use crate::real::Real;
use crate::surface::SurfaceState;
use crate::tracking::{
    CascadePiTerms, ComputedTorqueTerms, LawTerms, PaperTerms, RefPoint, Report, SlidingModeTerms, StepOutput,
    TrackingController,
};

pub use crate::linalg::cast3;
pub use crate::real::cast;

impl<T: Real, const N: usize> ControllerParams<T, N> {
    /// The same parameters in another float type (e.g. the `f32` controller
    /// of an `f64` design): each block's parameters cast by that block.
    pub fn cast<U: Real>(&self) -> ControllerParams<U, N> {
        ControllerParams {
            model: self.model.cast(),
            backstepping: self.backstepping.cast(),
            barrier: self.barrier.cast(),
            surface: self.surface.cast(),
            rbf: self.rbf.cast(),
            aux: self.aux.cast(),
            saturation: self.saturation.cast(),
            robot: self.robot.cast(),
            allocation: cast_allocation(&self.allocation),
            known_fault: self.known_fault.map(|f| f.cast()),
            frontend: self.frontend.cast(),
        }
    }
}

/// An allocation mode in another float type.
pub fn cast_allocation<T: Real, U: Real>(m: &AllocationMode<T>) -> AllocationMode<U> {
    match *m {
        AllocationMode::Clip => AllocationMode::Clip,
        AllocationMode::Optimal { regularisation, max_iterations } => {
            AllocationMode::Optimal { regularisation: cast(regularisation), max_iterations }
        }
    }
}

impl<T: Real> AuxState<T> {
    /// The same state in another float type.
    pub fn cast<U: Real>(&self) -> AuxState<U> {
        AuxState { beta1: cast3(&self.beta1), beta2: cast3(&self.beta2) }
    }
}

impl<T: Real, const N: usize> State<T, N> {
    /// The same controller state in another float type.
    pub fn cast<U: Real>(&self) -> State<U, N> {
        let mut w = [[U::zero(); N]; 3];
        for (dst, src) in w.iter_mut().zip(self.weights.w.iter()) {
            for (d, s) in dst.iter_mut().zip(src.iter()) {
                *d = cast(*s);
            }
        }
        State {
            aux: self.aux.cast(),
            surface: SurfaceState { xi1: cast3(&self.surface.xi1), xi2: cast3(&self.surface.xi2) },
            weights: RbfWeights { w },
        }
    }
}

impl<T: Real> RefPoint<T> {
    /// The same reference point in another float type.
    pub fn cast<U: Real>(&self) -> RefPoint<U> {
        RefPoint { q: cast3(&self.q), dq: cast3(&self.dq), ddq: cast3(&self.ddq) }
    }
}

impl<T: Real> LawTerms<T> {
    /// The same terms in another float type (exact from `f32` to `f64`).
    pub fn cast<U: Real>(&self) -> LawTerms<U> {
        match self {
            LawTerms::None => LawTerms::None,
            LawTerms::Paper(p) => LawTerms::Paper(PaperTerms {
                alpha: cast3(&p.alpha),
                alpha_dot: cast3(&p.alpha_dot),
                lambda1: cast3(&p.lambda1),
                lambda2: cast3(&p.lambda2),
                nn: cast3(&p.nn),
                beta1: cast3(&p.beta1),
                beta2: cast3(&p.beta2),
                dtau: p.dtau.map(cast),
                clipped: p.clipped,
            }),
            LawTerms::ComputedTorque(c) => {
                LawTerms::ComputedTorque(ComputedTorqueTerms { v_r: cast3(&c.v_r), qdd: cast3(&c.qdd) })
            }
            LawTerms::SlidingMode(c) => {
                LawTerms::SlidingMode(SlidingModeTerms { v_r: cast3(&c.v_r), s: cast3(&c.s), qdd: cast3(&c.qdd) })
            }
            LawTerms::CascadePi(c) => LawTerms::CascadePi(CascadePiTerms {
                v_cmd: cast3(&c.v_cmd),
                w_cmd: c.w_cmd.map(cast),
                w_err: c.w_err.map(cast),
            }),
        }
    }
}

impl<T: Real> StepOutput<T> {
    /// The same output in another float type (exact from `f32` to `f64`).
    pub fn cast<U: Real>(&self) -> StepOutput<U> {
        let r = &self.report;
        StepOutput {
            tau_cmd: self.tau_cmd.map(cast),
            tau: self.tau.map(cast),
            report: Report {
                e1: cast3(&r.e1),
                e2: cast3(&r.e2),
                margin1: cast3(&r.margin1),
                margin2: cast3(&r.margin2),
                constraint_ok: r.constraint_ok,
                input_ok: r.input_ok,
                finite_ok: r.finite_ok,
                saturated: r.saturated,
                unmet: cast3(&r.unmet),
                law: r.law.cast(),
            },
        }
    }
}

/// A controller in the float type `T` seen from a loop in `U`: each step
/// rounds the measurement and the reference to `T`, runs the controller in
/// `T` and returns its output in `U`. `Cast<Controller<f32>>` is the
/// firmware's controller inside the `f64` simulator.
///
/// ```
/// use omnictrl_core::precision::Cast;
/// use omnictrl_core::reference::{Sinusoid, Trajectory};
/// use omnictrl_core::{Controller, ControllerParams, TrackingController};
///
/// let ctrl = Cast::<_, f32>::new(Controller::<f32>::new(ControllerParams::<f64>::paper().cast())?);
/// let r = Sinusoid::<f64>::paper().eval(0.0);
/// let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
/// let mut state = ctrl.inner().init_state(&[0.4f32, -0.4, 0.3], &[0.1; 3], &r.cast(), &Default::default());
/// let out = ctrl.step(&mut state, 0.0_f64, &q, &v, &r, 1e-3);
/// assert!(out.report.constraint_ok && out.tau.iter().all(|t| t.is_finite()));
/// # Ok::<(), omnictrl_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cast<C, T> {
    inner: C,
    _float: core::marker::PhantomData<T>,
}

impl<C, T> Cast<C, T> {
    /// Wraps a controller whose float type is `T`.
    pub fn new(inner: C) -> Self {
        Cast { inner, _float: core::marker::PhantomData }
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }
}

impl<T: Real, U: Real, C: TrackingController<T>> TrackingController<U> for Cast<C, T> {
    type State = C::State;

    /// The inner controller's state from the inputs rounded to `T`.
    fn init_state(&self, q: &Vec3<U>, v: &Vec3<U>, reference: &RefPoint<U>, aux: &AuxState<U>) -> C::State {
        self.inner.init_state(&cast3(q), &cast3(v), &reference.cast(), &aux.cast())
    }

    #[inline]
    fn step(
        &self,
        state: &mut Self::State,
        t: U,
        q: &Vec3<U>,
        v: &Vec3<U>,
        reference: &RefPoint<U>,
        dt: U,
    ) -> StepOutput<U> {
        let out = self.inner.step(state, cast(t), &cast3(q), &cast3(v), &reference.cast(), cast(dt));
        out.cast()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antiwindup::{Auxiliary, Compensation};
    use crate::controller::{Backstepping, Controller, CrossTerm};
    use crate::plant::{ParamGroup, Plant, PlantParams};
    use crate::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
    use crate::sim::{simulate, NoNoise, SimSpec};
    use crate::surface::Surface;

    #[test]
    fn casting_to_f32_and_back_keeps_f32_exact_values() {
        let p = ControllerParams::<f64>::paper();
        let back: ControllerParams<f64> = p.cast::<f32>().cast();
        assert_eq!(back.backstepping.k1, [0.5; 3]);
        assert_eq!(back.rbf.nodes, p.rbf.nodes);
        assert!(matches!(back.surface, Surface::Levant(l) if (l.r1 - 1.1).abs() < 1e-6));
        assert!((back.model.m - 9.0).abs() < 1e-12);
        let limited = ControllerParams::<f64> {
            aux: Auxiliary { compensation: Compensation::limited_default(), ..p.aux },
            surface: Surface::FirstOrder { tau_f: 0.05 },
            backstepping: Backstepping { cross_term: CrossTerm::Paper { eps: 1e-6 }, ..p.backstepping },
            ..p
        };
        let c = limited.cast::<f32>();
        assert!(matches!(c.aux.compensation, Compensation::Limited { .. }));
        assert!(matches!(c.surface, Surface::FirstOrder { tau_f } if (tau_f - 0.05).abs() < 1e-9));
        assert!(matches!(c.backstepping.cross_term, CrossTerm::Paper { .. }));
    }

    #[test]
    fn the_f32_controller_tracks_the_f64_plant_like_the_f64_controller() {
        let plant = Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let p = ControllerParams::<f64>::paper();
        let c64 = Controller::<f64>::new(p).unwrap();
        let c32 = Cast::<_, f32>::new(Controller::<f32>::new(p.cast()).unwrap());
        let reference = Sinusoid::paper();
        let d = SinusoidDisturbance::paper();
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 20_000 };
        let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        let r0 = reference.eval(0.0);
        let mut s64 = c64.init_state(&q0, &v0, &r0, &Default::default());
        let mut s32 = c32.init_state(&q0, &v0, &r0, &Default::default());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let sum64 = simulate(&plant, &c64, &reference, &d, &NoNoise, &spec, &q0, &v0, &mut s64, |r| a.push(r.q));
        let sum32 = simulate(&plant, &c32, &reference, &d, &NoNoise, &spec, &q0, &v0, &mut s32, |r| b.push(r.q));
        assert!(sum64.first_violation.is_none() && sum32.first_violation.is_none());
        let worst = a.iter().zip(&b).flat_map(|(x, y)| (0..3).map(move |i| (x[i] - y[i]).abs())).fold(0.0, f64::max);
        // Rounding to f32 moves the trajectory, by far less than the bounds (0.5).
        assert!(worst > 0.0 && worst < 1e-3, "max |q_f32 - q_f64| = {worst}");
    }
}
