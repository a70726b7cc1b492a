//! The paper's controller: barrier backstepping (18), dynamic surface (24),
//! RBF network (9)(35), auxiliary system (10) and the torque law (25)(34),
//! composed from the block modules and nothing else.
//!
//! Each block owns its parameters ([`BarrierParams`], [`Surface`],
//! [`RbfParams`], [`Auxiliary`], [`Saturation`], the backstepping gains
//! [`Backstepping`]); [`ControllerParams`] is their composition, and the
//! [`Controller`] stores each of them once, inside the block built from it.
//! Everything that evolves lives in a [`State`] the caller owns.
//! [`Controller::step`] never allocates, never panics and never returns a
//! non-finite torque.

pub(crate) mod law;

use crate::allocation::{AllocationMode, Allocator};
use crate::antiwindup::{AuxState, Auxiliary};
use crate::barrier::{Barrier, BarrierParams, BarrierTerms};
use crate::error::{each3, positive, Error};
use crate::frontend::{FrontEnd, FrontEndParams};
use crate::funnel::{BoundState, BoundsReport};
use crate::linalg::cast3;
use crate::linalg::{all_finite, Vec3};
use crate::plant::{Layout, ParamGroup, Plant, PlantParams, WheelFault};
use crate::rbf::{Rbf, RbfParams, RbfWeights};
use crate::real::cast;
use crate::real::Real;
use crate::saturation::Saturation;
use crate::surface::{Surface, SurfaceState};
pub use crate::tracking::{LawTerms, PaperTerms, RefPoint, Report, StepOutput, TrackingController};
use crate::wheels::MAX_WHEELS;
use law::{FaultAllocation, Law};

/// How the cross term `X` that cancels `sum_i lambda1_i (S e2)_i` is formed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CrossTerm<T> {
    /// `X = cos²(π e2² / (2 b2²)) (S^T lambda1)`: the same cancellation as the
    /// paper's form without dividing by `lambda2`. The default.
    NonSingular,
    /// The paper's `X = (lambda1 / lambda2) (S e2)` (25), regularised as
    /// `lambda1 (S e2) lambda2 / (lambda2² + eps²)`. It explodes whenever an
    /// `e2_i` crosses zero; kept to reproduce that failure.
    Paper {
        /// Regularisation `eps > 0`, in units of `lambda2` (m/s).
        eps: T,
    },
}

impl<T: Real> CrossTerm<T> {
    /// Regularisation of the paper's form when none is chosen, m/s.
    pub const DEFAULT_EPS: f64 = 1e-6;
}

/// The backstepping gains of (18) and (25) and the form of the cross term.
///
/// Keys (`serde`): `k1`, `k2`, `cross_term` (`"nonsingular"` or
/// `"paper"`) and `cross_eps` (needed with `"paper"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backstepping<T> {
    /// Kinematic gains `k1 > 0` of (18), 1/s.
    pub k1: Vec3<T>,
    /// Dynamic gains `k2 > 0` of (25), 1/s.
    pub k2: Vec3<T>,
    /// Form of the cross term of (25).
    pub cross_term: CrossTerm<T>,
}

impl<T: Real> Backstepping<T> {
    /// The paper's gains `k1 = 0.5`, `k2 = 0.1`, with the non-singular cross term.
    pub fn paper() -> Self {
        Backstepping { k1: [T::lit(0.5); 3], k2: [T::lit(0.1); 3], cross_term: CrossTerm::NonSingular }
    }

    /// Checks the gains (`controller.k1`, `controller.k2`) and the
    /// regularisation of the paper's cross term (`controller.cross_eps`).
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.k1", &self.k1, positive)?;
        each3("controller.k2", &self.k2, positive)?;
        if let CrossTerm::Paper { eps } = self.cross_term {
            positive("controller.cross_eps", None, eps.to_f64_lossless())?;
        }
        Ok(())
    }
}

#[cfg(feature = "serde")]
crate::keys::via_keys!(Backstepping, BacksteppingKeys);

/// The keys of [`Backstepping`].
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct BacksteppingKeys<T> {
    k1: Vec3<T>,
    k2: Vec3<T>,
    cross_term: CrossTermKind,
    cross_eps: Option<T>,
}

/// The name of a [`CrossTerm`] in a scenario file.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum CrossTermKind {
    NonSingular,
    Paper,
}

#[cfg(feature = "serde")]
impl<T: Real> BacksteppingKeys<T> {
    fn from_block(b: &Backstepping<T>) -> Self {
        let (cross_term, eps) = match b.cross_term {
            CrossTerm::NonSingular => (CrossTermKind::NonSingular, T::lit(CrossTerm::<T>::DEFAULT_EPS)),
            CrossTerm::Paper { eps } => (CrossTermKind::Paper, eps),
        };
        BacksteppingKeys { k1: b.k1, k2: b.k2, cross_term, cross_eps: Some(eps) }
    }

    fn into_block<E: serde::de::Error>(self) -> Result<Backstepping<T>, E> {
        let cross_term = match self.cross_term {
            CrossTermKind::NonSingular => CrossTerm::NonSingular,
            CrossTermKind::Paper => CrossTerm::Paper { eps: crate::keys::need(self.cross_eps, "cross_eps")? },
        };
        Ok(Backstepping { k1: self.k1, k2: self.k2, cross_term })
    }
}

/// Every option of the controller: the composition of its blocks'
/// parameters, with the paper's values as [`Default`]. No value is held twice.
///
/// Vectors are per axis (x, y, theta) except the torque limits (per wheel).
/// With the `serde` feature each block (but the model, a section of its
/// own) reads and writes its keys of the one flat `[controller]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerParams<T, const N: usize = 64> {
    /// The controller's nominal model (B and B^-1 come from it).
    pub model: PlantParams<T>,
    /// Gains of (18) and (25) and the cross term.
    pub backstepping: Backstepping<T>,
    /// Constraint bounds `b1`, `b2`, the Lyapunov terms and the clip.
    pub barrier: BarrierParams<T>,
    /// How `alpha'` is obtained (the paper: Levant's differentiator (24)).
    pub surface: Surface<T>,
    /// The RBF network (9)(35).
    pub rbf: RbfParams<T, N>,
    /// The auxiliary system (10): `L1`, `L2` and the saturation-error convention.
    pub aux: Auxiliary<T>,
    /// Per-wheel torque limits (6), N m.
    pub saturation: Saturation<T>,
    /// The robot's wheels (the model's B comes from them and `model`).
    pub robot: Layout<T>,
    /// How the body-frame demand of (25) becomes wheel torques within the
    /// limits (the paper: `B^-1`, then each wheel clipped).
    pub allocation: AllocationMode<T>,
    /// A wheel known to have lost torque: from its start time the
    /// allocation uses the weakened wheel's column of B.
    pub known_fault: Option<WheelFault<T>>,
    /// The measurement front end (off: the paper's controller reads its
    /// sensors as they are).
    pub frontend: FrontEndParams<T>,
}

impl<T: Real, const N: usize> ControllerParams<T, N> {
    /// The paper's controller (section "Numerical simulation").
    pub fn paper() -> Self {
        ControllerParams {
            robot: Layout::default(),
            allocation: AllocationMode::Clip,
            known_fault: None,
            frontend: FrontEndParams::off(),
            model: PlantParams::paper(),
            backstepping: Backstepping::paper(),
            barrier: BarrierParams::paper(),
            surface: Surface::paper(),
            rbf: RbfParams::paper(),
            aux: Auxiliary::paper(),
            saturation: Saturation::paper(),
        }
    }
}

impl<T: Real, const N: usize> Default for ControllerParams<T, N> {
    fn default() -> Self {
        Self::paper()
    }
}

/// Everything the controller remembers between steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<T, const N: usize = 64> {
    /// Auxiliary system states `beta1`, `beta2` (10).
    pub aux: AuxState<T>,
    /// Dynamic-surface states `xi1`, `xi2` (24).
    pub surface: SurfaceState<T>,
    /// RBF weights `W` (35).
    pub weights: RbfWeights<T, N>,
    /// The openings of the bounds in force above their nominal shapes
    /// (docs/funnels.md, F11-F14); zero unless a bound re-opened.
    pub bounds: BoundState<T>,
}

impl<T: Real, const N: usize> State<T, N> {
    /// The given auxiliary states, a zero surface state and zero weights.
    pub fn with_aux(aux: AuxState<T>) -> Self {
        State { aux, surface: SurfaceState::default(), weights: RbfWeights::default(), bounds: BoundState::default() }
    }
}

/// `alpha` (18) with what went into it (`M`: one truth value per lane,
/// `bool` for one robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualControl<T, M = bool> {
    /// Virtual control `alpha = S^T world` (18), body frame.
    pub alpha: Vec3<T>,
    /// Pose error `e1 = q - q_r - beta1` (11).
    pub e1: Vec3<T>,
    /// Barrier terms of `e1` per axis (at the clipped error).
    pub terms: [BarrierTerms<T>; 3],
    /// Whether the barrier terms of an axis used a clipped error.
    pub clipped: [M; 3],
    /// The bracket of (18) in the world frame, `-k1 h(e1, b1) + q_r' - L1 beta1`.
    pub world: Vec3<T>,
}

/// The paper's controller, fixed after construction: its blocks, validated
/// once, composed into the one law (`controller::law`), which the batch simulator
/// runs on lanes too.
///
/// ```
/// use omnictrl_core::{Controller, ControllerParams, RefPoint};
/// let ctrl = Controller::<f64>::new(ControllerParams::paper()).unwrap();
/// let q = [0.4, -0.4, 0.3];
/// let v = [0.1, 0.1, 0.1];
/// let r = RefPoint { q: [0.0; 3], dq: [0.15, 0.2, 0.1], ddq: [0.0; 3] };
/// let mut state = ctrl.init_state(&q, &v, &r, &Default::default());
/// let out = ctrl.step(&mut state, 0.0, &q, &v, &r, 1e-3);
/// assert!(out.report.constraint_ok && out.tau.iter().all(|t| t.is_finite()));
/// assert!(out.report.paper().is_some_and(|p| !p.clipped));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<T, const N: usize = 64> {
    model: Plant<T>,
    law: Law<T, N>,
    /// The wheel known to fail, whose allocation `law` holds.
    known_fault: Option<WheelFault<T>>,
    /// The measurement front end the simulator runs before each step.
    frontend: FrontEnd<T>,
}

impl<T: Real, const N: usize> Controller<T, N> {
    /// Validates every parameter once; the error names the field.
    pub fn new(params: ControllerParams<T, N>) -> Result<Self, Error> {
        let p = params;
        let model = Plant::with_layout(p.model, &p.robot, ParamGroup::Model)?;
        let n = model.n_wheels();
        p.backstepping.validate()?;
        let barrier = Barrier::new(p.barrier)?;
        p.aux.validate(n)?;
        p.surface.validate()?;
        let rbf = Rbf::new(p.rbf)?;
        p.saturation.validate(n)?;
        let allocator = Allocator::new(&model.B, n, p.allocation)?;
        let fault = match p.known_fault {
            None => None,
            Some(fault) => {
                fault.validate(n)?;
                let lambda = fault.effectiveness_at(fault.start);
                Some(FaultAllocation { start: fault.start, allocator: allocator.with_effectiveness(&lambda)? })
                // B diag(lambda)
            }
        };
        let law = Law {
            backstepping: p.backstepping,
            barrier,
            surface: p.surface,
            rbf,
            aux: p.aux,
            sat: p.saturation,
            allocator,
            fault,
        };
        let frontend = FrontEnd::new(p.frontend)?;
        Ok(Controller { model, law, known_fault: p.known_fault, frontend })
    }

    /// The parameters the controller was built from (composed from its blocks).
    pub fn params(&self) -> ControllerParams<T, N> {
        let l = &self.law;
        ControllerParams {
            model: *self.model.params(),
            backstepping: l.backstepping,
            barrier: *l.barrier.params(),
            surface: l.surface,
            rbf: *l.rbf.params(),
            aux: l.aux,
            saturation: l.sat,
            robot: match self.model.geometry().preset_kind() {
                Some(preset) => Layout::Preset(preset),
                None => Layout::Custom(*self.model.geometry()),
            },
            allocation: l.allocator.mode(),
            known_fault: self.known_fault,
            frontend: *self.frontend.params(),
        }
    }

    /// The nominal model (coefficients, B, B^-1).
    pub fn model(&self) -> &Plant<T> {
        &self.model
    }

    /// The barrier block (bounds, clip, Lyapunov terms).
    pub fn barrier(&self) -> &Barrier<T> {
        &self.law.barrier
    }

    /// The RBF network (centres, width, gains, the grid it detected).
    pub fn rbf(&self) -> &Rbf<T, N> {
        &self.law.rbf
    }

    /// The law the controller steps (on lanes, the batch's).
    pub(crate) fn law(&self) -> &Law<T, N> {
        &self.law
    }

    /// The initial state: the given `beta`, `W = 0`, `xi1 = alpha(0)`, `xi2 = 0`.
    ///
    /// Non-finite inputs give `xi1 = 0` (the first valid step then starts the
    /// differentiator from there).
    pub fn init_state(&self, q: &Vec3<T>, v: &Vec3<T>, reference: &RefPoint<T>, aux: &AuxState<T>) -> State<T, N> {
        let mut state = State::with_aux(*aux);
        if all_finite(q) && all_finite(v) && all_finite(&reference.q) && all_finite(&reference.dq) {
            let vc = self.virtual_control(q, reference, &aux.beta1);
            state.surface = SurfaceState::new(&vc.alpha);
        }
        state
    }

    /// `Ok` when `|e1| < b1` and `|e2| < b2` at this state: the barrier is
    /// defined there. Otherwise the first offending axis.
    pub fn check_inside(
        &self,
        state: &State<T, N>,
        q: &Vec3<T>,
        v: &Vec3<T>,
        reference: &RefPoint<T>,
    ) -> Result<(), Error> {
        let t = self.law.terms(state, T::zero(), q, v, reference);
        let [b1, b2] = self.law.barrier.params().initial_bounds();
        for (field, e, (up, lo)) in [("initial.q", &t.e1, &b1), ("initial.V", &t.e2, &b2)] {
            for i in 0..3 {
                let b = if e[i] >= T::zero() { up } else { lo };
                if !(e[i].abs() < b[i]) {
                    return Err(Error::InitialOutsideConstraint {
                        field,
                        axis: i,
                        error: e[i].to_f64_lossless(),
                        bound: b[i].to_f64_lossless(),
                    });
                }
            }
        }
        Ok(())
    }

    /// The virtual control `alpha` (18) at pose `q` (world frame) with the
    /// reference and the auxiliary state `beta1`, and what went into it.
    pub fn virtual_control(&self, q: &Vec3<T>, reference: &RefPoint<T>, beta1: &Vec3<T>) -> VirtualControl<T> {
        let (sin, cos) = q[2].sin_cos_fast();
        self.law.virtual_control_at(sin, cos, q, reference, beta1)
    }

    /// The bounds in force of a step, its re-openings, and whether every
    /// bound is at nominal.
    #[inline(always)]
    fn bounds_report(&self, terms: &law::Terms<T, N, bool>) -> BoundsReport<T> {
        let b = self.law.barrier.params();
        let mut r = BoundsReport::fixed(&b.b1, &b.b2);
        let groups = [
            (&terms.bounds1, &mut r.upper1, &mut r.lower1, &mut r.reopened1, &mut r.before1),
            (&terms.bounds2, &mut r.upper2, &mut r.lower2, &mut r.reopened2, &mut r.before2),
        ];
        let mut nominal = true;
        for (bounds, upper, lower, reopened, before) in groups {
            if let Some(a) = bounds {
                for i in 0..3 {
                    (upper[i], lower[i], reopened[i], before[i]) = (a[i].upper, a[i].lower, a[i].reopened, a[i].before);
                    nominal = nominal && a[i].x_upper == T::zero() && a[i].x_lower == T::zero();
                }
            }
        }
        r.nominal = nominal;
        r
    }

    /// The output for an input the controller cannot use: zero torque
    /// (clamped into the limits), the state left as it was.
    fn safe_output(&self, report: Report<T>) -> StepOutput<T> {
        let (tau, saturated) = self.law.safe_torque(T::zero());
        let unmet = [T::zero(); 3];
        StepOutput {
            tau_cmd: [T::zero(); MAX_WHEELS],
            tau,
            report: Report { saturated, unmet, constraint_ok: false, ..report },
        }
    }

    /// One control period: reads `q`, `V` (body frame) and the reference at
    /// `t`, returns the torque to hold over `[t, t + dt)`, and advances the
    /// controller states (10), (24), (35) by forward Euler over `dt`, every
    /// derivative taken at `t`.
    ///
    /// Never panics, allocates or returns a non-finite torque: a non-finite
    /// input (`t`, `q`, `V`, any term of the reference, `q_r''` included
    /// even where the surface does not read it, or `dt`), or `dt <= 0`, gives
    /// zero torque with `report.input_ok = false`;
    /// a state outside the constraint set gives a bounded torque (barrier
    /// terms at the clipped error) with `report.constraint_ok = false`.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn step(
        &self,
        state: &mut State<T, N>,
        t: T,
        q: &Vec3<T>,
        v: &Vec3<T>,
        reference: &RefPoint<T>,
        dt: T,
    ) -> StepOutput<T> {
        let valid = t.is_finite()
            && all_finite(q)
            && all_finite(v)
            && all_finite(&reference.q)
            && all_finite(&reference.dq)
            && all_finite(&reference.ddq)
            && dt.is_finite()
            && dt > T::zero();
        if !valid {
            let law = LawTerms::Paper(PaperTerms::default());
            return self.safe_output(Report { input_ok: false, finite_ok: true, law, ..Report::default() });
        }
        // The paper's three wheels as a constant: the loops over the wheels
        // (allocation, saturation error, B dtau, the finiteness test) unroll.
        let mut phi = [T::zero(); N];
        let terms = match self.law.wheels() {
            3 => self.law.terms_wheels(state, t, q, v, reference, 3, &mut phi),
            n => self.law.terms_wheels(state, t, q, v, reference, n, &mut phi),
        };
        let a = &terms.allocated;
        let paper = PaperTerms {
            alpha: terms.alpha,
            alpha_dot: terms.xi1_dot,
            lambda1: terms.lambda1,
            lambda2: terms.lambda2,
            nn: terms.nn,
            beta1: state.aux.beta1,
            beta2: state.aux.beta2,
            dtau: terms.dtau,
            clipped: terms.clipped,
            bounds: self.bounds_report(&terms),
        };
        let report = Report {
            e1: terms.e1,
            e2: terms.e2,
            margin1: terms.margin1,
            margin2: terms.margin2,
            constraint_ok: terms.inside,
            input_ok: true,
            finite_ok: terms.finite,
            saturated: a.saturated,
            unmet: a.unmet,
            law: LawTerms::Paper(paper),
        };
        if !terms.finite {
            return self.safe_output(Report { finite_ok: false, ..report });
        }
        self.law.advance(state, &terms, &phi, dt);
        StepOutput { tau_cmd: a.tau_cmd, tau: a.tau, report }
    }
}

impl<T: Real, const N: usize> TrackingController<T> for Controller<T, N> {
    type State = State<T, N>;
    #[inline(always)]
    fn init_state(&self, q: &Vec3<T>, v: &Vec3<T>, reference: &RefPoint<T>, aux: &AuxState<T>) -> State<T, N> {
        Controller::init_state(self, q, v, reference, aux)
    }
    #[inline(always)]
    fn step(
        &self,
        state: &mut State<T, N>,
        t: T,
        q: &Vec3<T>,
        v: &Vec3<T>,
        reference: &RefPoint<T>,
        dt: T,
    ) -> StepOutput<T> {
        Controller::step(self, state, t, q, v, reference, dt)
    }
    #[inline(always)]
    fn front_end(&self) -> Option<(&FrontEnd<T>, &Plant<T>)> {
        self.frontend.is_on().then_some((&self.frontend, &self.model))
    }
}

impl<T: Real> Backstepping<T> {
    /// The same gains in another float type.
    pub fn cast<U: Real>(&self) -> Backstepping<U> {
        let cross_term = match self.cross_term {
            CrossTerm::NonSingular => CrossTerm::NonSingular,
            CrossTerm::Paper { eps } => CrossTerm::Paper { eps: cast(eps) },
        };
        Backstepping { k1: cast3(&self.k1), k2: cast3(&self.k2), cross_term }
    }
}

#[cfg(test)]
mod tests;
