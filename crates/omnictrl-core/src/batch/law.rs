//! The paper's controller on lanes: every run of a batch is one lane, with
//! its own gains, bounds, model and state; the law's variants (surface,
//! cross term, compensation, Lyapunov function, network layout, allocation)
//! are shared.
//!
//! This is a driver, not a second transcription: it gathers the runs'
//! controllers into the one law of [`crate::controller::law`] on lanes
//! ([`Law::gather`]), calls it, and keeps per lane what
//! [`crate::Controller::step`] keeps with its early returns (a lane whose
//! input or law is not usable outputs zero torque clamped into the limits
//! and keeps its state). A lane computes what the scalar controller
//! computes from the same inputs, up to the transcendental kernels of the
//! vector types.

use crate::allocation::AllocationMode;
use crate::antiwindup::{AuxState, Compensation};
use crate::controller::law::Law;
use crate::controller::{Controller, CrossTerm, RefPoint, State};
use crate::differentiator::SurfaceState;
use crate::error::Error;
use crate::funnel::{BoundState, Opening};
use crate::lanes::{gather3, gather_rows, select_mask, select_masks, select_n, select_rows, Lane, LaneMask, V3};
use crate::rbf::RbfWeights;
use crate::real::Real;
use crate::surface::Surface;
use crate::wheels::{Wheels, MAX_WHEELS};

use super::MAX_WIDTH;

/// Whether every component is finite, per lane.
#[inline(always)]
fn finite3<L: Lane>(x: &V3<L>) -> L::Mask {
    x[0].is_finite() & x[1].is_finite() & x[2].is_finite()
}

/// The shared variants of a batch's law.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SurfaceKind {
    Levant,
    FirstOrder,
    Exact,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum CompKind {
    Eq7,
    Eq21,
    Off,
    Limited,
}

/// The paper's controller for a chunk of runs, one lane each.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LaneLaw<L: Lane, const N: usize> {
    law: Law<L, N, L::Mask>,
    /// What a lane that cannot use its step applies: zero clamped into the limits.
    safe_tau: Wheels<L>,
    /// Which wheels that clamp saturates.
    safe_saturated: [L::Mask; MAX_WHEELS],
}

/// One step's output and what the metrics and the log read of it.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // read by the streamed metrics
pub(crate) struct LaneOutput<L: Lane> {
    /// The robots' wheel count (the entries of the torques past it are 0).
    pub wheels: usize,
    pub tau_cmd: Wheels<L>,
    pub tau: Wheels<L>,
    pub saturated: [L::Mask; MAX_WHEELS],
    pub e1: V3<L>,
    pub e2: V3<L>,
    pub margin1: V3<L>,
    pub margin2: V3<L>,
    pub constraint_ok: L::Mask,
    /// The measurement was usable (`report.input_ok`).
    pub input_ok: L::Mask,
    /// The law's values were finite (`report.finite_ok`).
    pub finite_ok: L::Mask,
    /// `0 * x` summed over the logged terms of the law: 0 when all are finite.
    pub nonfinite_probe: L,
    /// `(sin, cos)` of the measured heading.
    pub sin: L,
    pub cos: L,
}

/// Checks that every run shares what the lanes share.
fn same<K: PartialEq>(field: &'static str, kinds: impl Iterator<Item = K>) -> Result<(), Error> {
    let mut first = None;
    for (run, k) in kinds.enumerate() {
        match &first {
            None => first = Some(k),
            Some(f) if *f != k => return Err(Error::MixedBatch { field, run }),
            Some(_) => {}
        }
    }
    Ok(())
}

fn surface_kind<T>(s: &Surface<T>) -> SurfaceKind {
    match s {
        Surface::Levant(_) => SurfaceKind::Levant,
        Surface::FirstOrder { .. } => SurfaceKind::FirstOrder,
        Surface::Exact => SurfaceKind::Exact,
    }
}

fn comp_kind<T>(c: &Compensation<T>) -> CompKind {
    match c {
        Compensation::Eq7 => CompKind::Eq7,
        Compensation::Eq21 => CompKind::Eq21,
        Compensation::Off => CompKind::Off,
        Compensation::Limited { .. } => CompKind::Limited,
    }
}

/// Which allocation a controller uses, with the iteration bound the lanes share.
fn allocation_kind<T>(a: &AllocationMode<T>) -> Option<u32> {
    match a {
        AllocationMode::Clip => None,
        AllocationMode::Optimal { max_iterations, .. } => Some(*max_iterations),
    }
}

/// Checks that the runs of `controllers` can share lanes: what the lanes
/// share is the same for every run. Every robot (3 to 8 wheels), both
/// allocations and a known wheel fault (per lane) are on lanes.
pub(crate) fn check<T: Real, const N: usize>(controllers: &[&Controller<T, N>]) -> Result<(), Error> {
    let p = |c: &&Controller<T, N>| c.params();
    for (run, c) in controllers.iter().enumerate() {
        let f = p(c).frontend;
        if f.gate.is_some() || f.observer.is_some() {
            let field = if f.gate.is_some() { "controller.frontend_gate" } else { "controller.frontend_observer" };
            return Err(Error::NotOnLanes { field, run }); // the front end runs in the scalar loop only
        }
    }
    same("robot.wheels", controllers.iter().map(|c| c.model().n_wheels()))?;
    same("controller.allocation", controllers.iter().map(|c| allocation_kind(&p(c).allocation)))?;
    same("controller.surface", controllers.iter().map(|c| surface_kind(&p(c).surface)))?;
    same("controller.compensation", controllers.iter().map(|c| comp_kind(&p(c).aux.compensation)))?;
    same(
        "controller.cross_term",
        controllers.iter().map(|c| matches!(p(c).backstepping.cross_term, CrossTerm::Paper { .. })),
    )?;
    same("controller.lyapunov", controllers.iter().map(|c| p(c).barrier.lyapunov))?;
    same("controller.b1_shape", controllers.iter().map(|c| p(c).barrier.shape1.kind()))?;
    same("controller.b2_shape", controllers.iter().map(|c| p(c).barrier.shape2.kind()))?;
    same("controller.recovery", controllers.iter().map(|c| p(c).barrier.recovery.enabled))?;
    same("controller.rbf", controllers.iter().map(|c| p(c).rbf.enabled))?;
    same("controller.rbf_nodes", controllers.iter().map(|c| p(c).rbf.nodes))?;
    same("controller.rbf_centres", controllers.iter().map(|c| c.rbf().grid().is_some()))
}

impl<L: Lane, const N: usize> LaneLaw<L, N> {
    /// The law of the runs `controllers` (at most the lane width, at least one).
    #[inline(always)]
    pub fn new(like: L, controllers: &[&Controller<L::Scalar, N>]) -> Self {
        let n = controllers.len().min(MAX_WIDTH);
        let laws: [_; MAX_WIDTH] = core::array::from_fn(|r| controllers[r.min(n - 1)].law());
        let law = Law::gather(like, &laws[..n]);
        let (safe_tau, safe_saturated) = law.safe_torque(like);
        LaneLaw { law, safe_tau, safe_saturated }
    }

    /// The initial states of the `n` runs, `state(r)` of run `r`.
    #[inline(always)]
    pub fn state<'s>(like: L, n: usize, state: impl Fn(usize) -> &'s State<L::Scalar, N>) -> State<L, N>
    where
        L::Scalar: 's,
    {
        State {
            aux: AuxState {
                beta1: gather3(like, n, |r| state(r).aux.beta1),
                beta2: gather3(like, n, |r| state(r).aux.beta2),
            },
            surface: SurfaceState {
                xi1: gather3(like, n, |r| state(r).surface.xi1),
                xi2: gather3(like, n, |r| state(r).surface.xi2),
            },
            weights: RbfWeights { w: gather_rows(like, n, |r| state(r).weights.w) },
            bounds: BoundState {
                e1: Opening::gather(like, n, |r| &state(r).bounds.e1),
                e2: Opening::gather(like, n, |r| &state(r).bounds.e2),
            },
        }
    }

    /// One control period at time `t` for every lane (Controller::step): the
    /// output, and the state advanced where the step was usable, left as it
    /// was elsewhere. `r_ok`: the shared reference is finite.
    #[allow(clippy::too_many_arguments)]
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn step(
        &self,
        s: &mut State<L, N>,
        t: L,
        q: &V3<L>,
        v: &V3<L>,
        r: &RefPoint<L>,
        dt: L,
        r_ok: bool,
    ) -> LaneOutput<L> {
        let zero = dt.lit(0.0);
        let valid = finite3(q) & finite3(v) & dt.is_finite() & dt.gt(zero) & dt.mask(r_ok);
        // The paper's three wheels as a constant: its loops over the wheels unrolled.
        let mut phi = [zero; N];
        let terms = match self.law.wheels() {
            3 => self.law.terms_wheels(s, t, q, v, r, 3, &mut phi),
            n => self.law.terms_wheels(s, t, q, v, r, n, &mut phi),
        };
        let a = &terms.allocated;
        let ok = valid & terms.finite;
        // What the log writes of the law's terms: finite exactly when this sum is 0.
        let logged = [
            &terms.alpha,
            &terms.xi1_dot,
            &terms.lambda1,
            &terms.lambda2,
            &terms.nn,
            &s.aux.beta1,
            &s.aux.beta2,
            &terms.e1,
            &terms.e2,
            &terms.margin1,
            &terms.margin2,
            &a.unmet,
        ];
        let mut probe = zero;
        for x in logged {
            for &xi in x.iter() {
                probe = probe + xi * zero;
            }
        }
        // A lane whose input was unusable logs zeros instead.
        let probe = L::select(valid, probe, zero);
        // The state advances where the step was usable, and stays elsewhere.
        if ok.all() {
            self.law.advance(s, &terms, &phi, dt);
        } else if ok.any() {
            let before = *s;
            self.law.advance(s, &terms, &phi, dt);
            *s = select_state(ok, s, &before);
        }
        let z3 = [zero; 3];
        let zw = [zero; MAX_WHEELS];
        let (tau0, sat0) = (&self.safe_tau, &self.safe_saturated);
        LaneOutput {
            wheels: self.law.wheels(),
            tau_cmd: select_n(ok, &a.tau_cmd, &zw),
            tau: select_n(ok, &a.tau, tau0),
            saturated: select_masks(ok, &a.saturated, sat0),
            e1: select_n(valid, &terms.e1, &z3),
            e2: select_n(valid, &terms.e2, &z3),
            margin1: select_n(valid, &terms.margin1, &z3),
            margin2: select_n(valid, &terms.margin2, &z3),
            constraint_ok: terms.inside & ok,
            input_ok: valid,
            finite_ok: terms.finite | !valid,
            nonfinite_probe: probe,
            sin: terms.sin,
            cos: terms.cos,
        }
    }
}

/// Per lane `if m { a } else { b }` of a step's output (a lane that
/// misses a period holds its last).
#[inline(always)]
pub(crate) fn select_output<L: Lane>(m: L::Mask, a: &LaneOutput<L>, b: &LaneOutput<L>) -> LaneOutput<L> {
    let pick = |x: L, y: L| L::select(m, x, y);
    let mask = |x: L::Mask, y: L::Mask| select_mask(m, x, y);
    LaneOutput {
        wheels: a.wheels,
        tau_cmd: select_n(m, &a.tau_cmd, &b.tau_cmd),
        tau: select_n(m, &a.tau, &b.tau),
        saturated: select_masks(m, &a.saturated, &b.saturated),
        e1: select_n(m, &a.e1, &b.e1),
        e2: select_n(m, &a.e2, &b.e2),
        margin1: select_n(m, &a.margin1, &b.margin1),
        margin2: select_n(m, &a.margin2, &b.margin2),
        constraint_ok: mask(a.constraint_ok, b.constraint_ok),
        input_ok: mask(a.input_ok, b.input_ok),
        finite_ok: mask(a.finite_ok, b.finite_ok),
        nonfinite_probe: pick(a.nonfinite_probe, b.nonfinite_probe),
        sin: pick(a.sin, b.sin),
        cos: pick(a.cos, b.cos),
    }
}

/// Per lane `if m { a } else { b }` of a controller state.
#[inline(always)]
pub(crate) fn select_state<L: Lane, const N: usize>(m: L::Mask, a: &State<L, N>, b: &State<L, N>) -> State<L, N> {
    State {
        aux: AuxState {
            beta1: select_n(m, &a.aux.beta1, &b.aux.beta1),
            beta2: select_n(m, &a.aux.beta2, &b.aux.beta2),
        },
        surface: SurfaceState {
            xi1: select_n(m, &a.surface.xi1, &b.surface.xi1),
            xi2: select_n(m, &a.surface.xi2, &b.surface.xi2),
        },
        weights: RbfWeights { w: select_rows(m, &a.weights.w, &b.weights.w) },
        bounds: BoundState {
            e1: Opening::select(m, &a.bounds.e1, &b.bounds.e1),
            e2: Opening::select(m, &a.bounds.e2, &b.bounds.e2),
        },
    }
}
