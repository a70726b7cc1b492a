//! The paper's law written once, on [`Lane`]s: the virtual control (18),
//! the surface (24), the network (9)(35), the torque law (25)(34), the
//! allocation and (6), and the auxiliary system (10).
//!
//! [`Law<L, N, M>`] holds the blocks of one robot (`L = T`, `M = bool`:
//! what [`crate::Controller`] holds and validates) or of a chunk of robots,
//! one per lane (`L` a SIMD vector, `M` its mask: what the batch simulator
//! gathers from its runs' controllers with [`Law::gather`]). Every branch
//! is a select; where one side is costly the code tests the mask's
//! `all()`/`any()` first, which for one robot is the scalar `if` itself.
//!
//! What must stay scalar stays with [`crate::Controller`]: the validation
//! of the parameters, the early return on an unusable input, the errors.

use super::{Backstepping, CrossTerm, State, VirtualControl};
use crate::allocation::{Allocated, Allocator};
use crate::antiwindup::{AuxState, Auxiliary};
use crate::barrier::{self, Barrier, BarrierTerms, MovingTerms};
use crate::batch::MAX_WIDTH;
use crate::funnel::{self, AxisBound, Opening};
use crate::lanes::{gather, Lane, LaneMask};
use crate::linalg::{rotate, rotate_t, Vec3};
use crate::rbf::{Basis, Rbf};
use crate::saturation::Saturation;
use crate::surface::Surface;
use crate::tracking::RefPoint;
use crate::wheels::{apply, Wheels, MAX_WHEELS};

/// The blocks of the paper's law (see the module docs): `L` the numbers,
/// `M` their truth values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Law<L, const N: usize, M = bool> {
    pub backstepping: Backstepping<L>,
    pub barrier: Barrier<L>,
    pub surface: Surface<L>,
    pub rbf: Rbf<L, N>,
    pub aux: Auxiliary<L>,
    pub sat: Saturation<L>,
    /// The allocation over the model's B.
    pub allocator: Allocator<L, M>,
    /// The allocation from a known wheel fault's start on, if any robot has one.
    pub fault: Option<FaultAllocation<L, M>>,
}

/// The allocation of a wheel known to fail: over `B diag(lambda)`, what the
/// robot receives per unit of wheel torque, from `start` on (`+inf` in a
/// lane whose robot has no known fault, whose allocator is then its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FaultAllocation<L, M = bool> {
    pub start: L,
    pub allocator: Allocator<L, M>,
}

/// Every term of one evaluation, before any state update.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Terms<L, const N: usize, M> {
    /// `(sin, cos)` of the measured heading.
    pub sin: L,
    pub cos: L,
    /// `xi1'` (the estimate of `alpha'`) and `xi2'` (24).
    pub xi1_dot: Vec3<L>,
    pub xi2_dot: Vec3<L>,
    /// `B dtau`, the input of (10), with the B in force.
    pub b_dtau: Vec3<L>,
    pub alpha: Vec3<L>,
    pub e1: Vec3<L>,
    pub e2: Vec3<L>,
    pub lambda1: Vec3<L>,
    pub lambda2: Vec3<L>,
    /// `W^T phi` (9).
    pub nn: Vec3<L>,
    /// `dtau` (7) or (21).
    pub dtau: Wheels<L>,
    /// Some barrier term was evaluated at a clipped error.
    pub clipped: M,
    /// The allocation of the demand of (25)(34).
    pub allocated: Allocated<L, M>,
    /// `b - |e|` (barrier::margin).
    pub margin1: Vec3<L>,
    pub margin2: Vec3<L>,
    /// Every margin positive.
    pub inside: M,
    /// The bounds in force where a group's moved (a moving shape, an
    /// asymmetric set, an opening or a re-opening): per axis of `e1`, `e2`.
    pub bounds1: Option<[AxisBound<L, M>; 3]>,
    pub bounds2: Option<[AxisBound<L, M>; 3]>,
    /// `tau_cmd` and the unmet demand finite (with limits near the float
    /// range, `B tau` overflows).
    pub finite: M,
}

/// The virtual control at moving bounds, the bounds in force per axis and
/// the terms the moving bounds add (Law::virtual_control_moving).
type MovingControl<L> =
    (VirtualControl<L, <L as Lane>::Mask>, [AxisBound<L, <L as Lane>::Mask>; 3], [MovingTerms<L>; 3]);

/// `e1 = q - q_r - beta1` (11).
#[inline(always)]
fn pose_error<L: Lane>(q: &Vec3<L>, reference: &RefPoint<L>, beta1: &Vec3<L>) -> Vec3<L> {
    core::array::from_fn(|i| q[i] - reference.q[i] - beta1[i]) // (11)
}

impl<L: Lane> Backstepping<L> {
    /// The gains of the runs `blocks`, one lane each (the lanes past them
    /// repeat the last); the form of the cross term is the first run's (the
    /// batch checks that it is shared).
    pub fn gather(like: L, blocks: &[&Backstepping<L::Scalar>]) -> Self {
        let n = blocks.len();
        let eps = |r: usize| match blocks[r].cross_term {
            CrossTerm::Paper { eps } => eps,
            CrossTerm::NonSingular => <L::Scalar as crate::real::Real>::lit(CrossTerm::<L::Scalar>::DEFAULT_EPS),
        };
        let cross_term = match blocks[0].cross_term {
            CrossTerm::NonSingular => CrossTerm::NonSingular,
            CrossTerm::Paper { .. } => CrossTerm::Paper { eps: gather(like, n, eps) },
        };
        Backstepping {
            k1: crate::lanes::gather3(like, n, |r| blocks[r].k1),
            k2: crate::lanes::gather3(like, n, |r| blocks[r].k2),
            cross_term,
        }
    }
}

impl<L: Lane, const N: usize> Law<L, N, L::Mask> {
    /// The laws of the runs `laws`, one lane each (the lanes past them repeat
    /// the last); the variants are the first run's (the batch checks that
    /// they are shared).
    pub fn gather(like: L, laws: &[&Law<L::Scalar, N>]) -> Self {
        let n = laws.len().min(MAX_WIDTH);
        let law = |r: usize| laws[r.min(n - 1)];
        macro_rules! gathered {
            ($block:ident, $field:ident) => {{
                let refs: [_; MAX_WIDTH] = core::array::from_fn(|r| &law(r).$field);
                $block::gather(like, &refs[..n])
            }};
        }
        let fault = laws.iter().any(|l| l.fault.is_some()).then(|| {
            let never = <L::Scalar as num_traits::Float>::infinity();
            let allocators: [&Allocator<L::Scalar>; MAX_WIDTH] =
                core::array::from_fn(|r| law(r).fault.as_ref().map_or(&law(r).allocator, |f| &f.allocator));
            FaultAllocation {
                start: gather(like, n, |r| law(r).fault.map_or(never, |f| f.start)),
                allocator: Allocator::gather(like, &allocators[..n]),
            }
        });
        Law {
            backstepping: gathered!(Backstepping, backstepping),
            barrier: gathered!(Barrier, barrier),
            surface: gathered!(Surface, surface),
            rbf: gathered!(Rbf, rbf),
            aux: gathered!(Auxiliary, aux),
            sat: gathered!(Saturation, sat),
            allocator: gathered!(Allocator, allocator),
            fault,
        }
    }

    /// The number of wheels.
    #[inline(always)]
    pub fn wheels(&self) -> usize {
        self.allocator.n().min(MAX_WHEELS)
    }

    /// [`crate::Controller::virtual_control`] with `(sin, cos)` of the heading given.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn virtual_control_at(
        &self,
        sin: L,
        cos: L,
        q: &Vec3<L>,
        reference: &RefPoint<L>,
        beta1: &Vec3<L>,
    ) -> VirtualControl<L, L::Mask> {
        let g = &self.backstepping;
        let l1 = &self.aux.l1;
        let zero = sin.lit(0.0);
        let e1 = pose_error(q, reference, beta1); // (11)
        let mut terms = [barrier::quadratic(zero); 3];
        let mut world = [zero; 3];
        let mut clipped = [zero.mask(false); 3];
        for i in 0..3 {
            (terms[i], clipped[i]) = self.barrier.terms1(i, e1[i]); // (16), h(e1, b1)
            world[i] = -g.k1[i] * terms[i].h + reference.dq[i] - l1[i] * beta1[i];
            // (18) bracket
        }
        let alpha = rotate_t(sin, cos, &world); // (18) alpha = S^T [...]
        VirtualControl { alpha, e1, terms, clipped, world }
    }

    /// [`Law::virtual_control_at`] with the pose-error bounds in force at
    /// `t` (opening `o`, re-opened where the error triggers it): the
    /// bracket of (18) gains `g1 e1` (F3). Also the bounds and the terms
    /// the moving bound adds.
    #[allow(clippy::too_many_arguments)]
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn virtual_control_moving(
        &self,
        sin: L,
        cos: L,
        q: &Vec3<L>,
        reference: &RefPoint<L>,
        beta1: &Vec3<L>,
        t: L,
        o: &Opening<L>,
    ) -> MovingControl<L> {
        let g = &self.backstepping;
        let l1 = &self.aux.l1;
        let e1 = pose_error(q, reference, beta1); // (11)
        let bounds: [AxisBound<L, L::Mask>; 3] = core::array::from_fn(|i| self.barrier.bound1(o, i, t, e1[i])); // (F1), (F11), (F12)
        let moving: [MovingTerms<L>; 3] = core::array::from_fn(|i| self.barrier.moving_terms(e1[i], &bounds[i].side)); // (16) at b1(t)
        let world: Vec3<L> = core::array::from_fn(|i| {
            let m = &moving[i];
            -g.k1[i] * m.terms.h + reference.dq[i] - l1[i] * beta1[i] + m.g * m.ec
            // (F3) bracket of (18)
        });
        let alpha = rotate_t(sin, cos, &world); // (18) alpha = S^T [...]
        let terms = [moving[0].terms, moving[1].terms, moving[2].terms];
        let clipped = [moving[0].clipped, moving[1].clipped, moving[2].clipped];
        (VirtualControl { alpha, e1, terms, clipped, world }, bounds, moving)
    }

    /// `alpha'` from (18) by the chain rule:
    /// `alpha' = (S^T)' w + S^T [-k1 h'(e1) e1' + q_r'' - L1 beta1']`, with
    /// `e1' = S V - q_r' - beta1'` and `beta1' = -L1 beta1 + S beta2` (10).
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    #[allow(clippy::too_many_arguments)]
    fn exact_alpha_dot(
        &self,
        sin: L,
        cos: L,
        v: &Vec3<L>,
        reference: &RefPoint<L>,
        aux: &AuxState<L>,
        vc: &VirtualControl<L, L::Mask>,
        moving: Option<&[MovingTerms<L>; 3]>,
    ) -> Vec3<L> {
        let (k1, l1) = (&self.backstepping.k1, &self.aux.l1);
        let zero = sin.lit(0.0);
        let sv = rotate(sin, cos, v);
        let sb2 = rotate(sin, cos, &aux.beta2);
        let mut dw = [zero; 3];
        for i in 0..3 {
            let db1 = -l1[i] * aux.beta1[i] + sb2[i]; // (10) beta1'
            let de1 = sv[i] - reference.dq[i] - db1; // e1' from (1), (11)
            match moving {
                None => {
                    let dh = L::select(vc.clipped[i], zero, vc.terms[i].dh);
                    dw[i] = -k1[i] * dh * de1 + reference.ddq[i] - l1[i] * db1; // (18) bracket, differentiated
                }
                Some(m) => {
                    let m = &m[i];
                    let dec = L::select(m.clipped, m.g * m.ec, de1); // (F10) ec' (clipped: ec = (1 - c) b)
                    let dh = m.terms.dh * (dec - m.g * m.ec) + m.g * m.terms.h; // (F10) h' at a moving b
                    dw[i] = -k1[i] * dh + reference.ddq[i] - l1[i] * db1 + m.dg * m.ec + m.g * dec;
                    // (F10) (F3) differentiated
                }
            }
        }
        let w = &vc.world;
        let om = v[2];
        let ds = [om * (-sin * w[0] + cos * w[1]), om * (-cos * w[0] - sin * w[1]), zero]; // (S^T)' w
        let st_dw = rotate_t(sin, cos, &dw);
        [ds[0] + st_dw[0], ds[1] + st_dw[1], ds[2] + st_dw[2]]
    }

    /// Evaluates every term at the current state and time `t`; changes nothing.
    #[inline(always)]
    pub fn terms(
        &self,
        state: &State<L, N>,
        t: L,
        q: &Vec3<L>,
        v: &Vec3<L>,
        reference: &RefPoint<L>,
    ) -> Terms<L, N, L::Mask> {
        let mut phi = [t.lit(0.0); N];
        self.terms_wheels(state, t, q, v, reference, self.wheels(), &mut phi)
    }

    /// [`Law::terms`] with the wheel count `n` given (the law's own: a caller
    /// that passes it as a constant, the paper's three, has the loops over
    /// the wheels unrolled), and `phi(V)` (9) written into `phi` (what
    /// [`Law::advance`] reads), where the caller keeps it: not a part of the
    /// terms, which would copy its `N` values.
    #[allow(clippy::too_many_arguments)]
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn terms_wheels(
        &self,
        state: &State<L, N>,
        t: L,
        q: &Vec3<L>,
        v: &Vec3<L>,
        reference: &RefPoint<L>,
        n: usize,
        phi: &mut Basis<L, N>,
    ) -> Terms<L, N, L::Mask> {
        let g = &self.backstepping;
        let aux = &state.aux;
        let zero = t.lit(0.0);
        let (sin, cos) = q[2].sin_cos();
        let b = self.barrier.params();
        let (fixed1, fixed2) = self.barrier.fixed();
        // The paper's path while the bounds are constant, symmetric and at
        // nominal, and no error triggers a re-opening (F11); else the bounds in force.
        let fixed1 =
            fixed1 && state.bounds.e1.closed() && !self.barrier.triggers(&pose_error(q, reference, &aux.beta1), &b.b1);
        let (vc, bounds1, moving1) = if fixed1 {
            (self.virtual_control_at(sin, cos, q, reference, &aux.beta1), None, None)
        } else {
            let (vc, bounds, moving) =
                self.virtual_control_moving(sin, cos, q, reference, &aux.beta1, t, &state.bounds.e1);
            (vc, Some(bounds), Some(moving))
        };
        let (alpha, e1, bt1) = (vc.alpha, vc.e1, vc.terms);
        let mut e2 = [zero; 3];
        let mut bt2: [BarrierTerms<L>; 3] = bt1;
        let mut clipped = vc.clipped[0] | vc.clipped[1] | vc.clipped[2];
        for i in 0..3 {
            e2[i] = v[i] - alpha[i] - aux.beta2[i]; // (12)
        }
        let fixed2 = fixed2 && state.bounds.e2.closed() && !self.barrier.triggers(&e2, &b.b2);
        let (mut bounds2, mut moving2) = (None, None);
        if fixed2 {
            for i in 0..3 {
                let (terms, c) = self.barrier.terms2(i, e2[i]); // (16), h(e2, b2)
                bt2[i] = terms;
                clipped = clipped | c;
            }
        } else {
            let bounds: [AxisBound<L, L::Mask>; 3] =
                core::array::from_fn(|i| self.barrier.bound2(&state.bounds.e2, i, t, e2[i])); // (F1), (F11), (F12)
            let moving: [MovingTerms<L>; 3] =
                core::array::from_fn(|i| self.barrier.moving_terms(e2[i], &bounds[i].side)); // (16), h(e2, b2(t))
            for i in 0..3 {
                bt2[i] = moving[i].terms;
                clipped = clipped | moving[i].clipped;
            }
            (bounds2, moving2) = (Some(bounds), Some(moving));
        }
        let lambda1 = [bt1[0].lambda, bt1[1].lambda, bt1[2].lambda];
        let lambda2 = [bt2[0].lambda, bt2[1].lambda, bt2[2].lambda];
        let (xi1_dot, xi2_dot) = match self.surface.derivatives(&state.surface, &alpha) {
            Some(d) => d, // (24) or the filter
            None => (self.exact_alpha_dot(sin, cos, v, reference, aux, &vc, moving1.as_ref()), [zero; 3]), // the chain rule
        };
        let nn = if self.rbf.enabled() {
            self.rbf.basis(v, phi); // phi(V)
            self.rbf.output(&state.weights, phi) // (9)
        } else {
            [zero; 3]
        };
        let mut cross = [zero; 3];
        match g.cross_term {
            CrossTerm::NonSingular => {
                let st_l1 = rotate_t(sin, cos, &lambda1); // S^T lambda1
                for i in 0..3 {
                    cross[i] = bt2[i].cos2 * st_l1[i]; // X = cos²(π e2²/(2 b2²)) S^T lambda1, non-singular (25)
                }
            }
            CrossTerm::Paper { eps } => {
                let s_e2 = rotate(sin, cos, &e2); // S e2
                for i in 0..3 {
                    let l2 = lambda2[i];
                    let num = lambda1[i] * s_e2[i] * l2;
                    cross[i] = num / (l2 * l2 + eps * eps); // (25) X = lambda1 / lambda2 S e2, regularised
                }
            }
        }
        let mut u = [zero; 3];
        let three_halves = zero.lit(1.5);
        for i in 0..3 {
            let damping = g.k2[i] * bt2[i].h + self.aux.l2[i] * aux.beta2[i];
            let tau2 = three_halves * lambda2[i]; // (34) 3/2 lambda2
            u[i] = -damping - cross[i] - nn[i] + xi1_dot[i] - tau2; // (25)(34) bracket
        }
        if let Some(m) = &moving2 {
            for i in 0..3 {
                u[i] = u[i] + m[i].g * m[i].ec; // (F4) the bracket of (25) gains g2 e2
            }
        }
        // The allocation in force at t: the known fault's from its start on.
        let mixed;
        let allocator = match &self.fault {
            Some(f) => {
                let faulty = t.ge(f.start);
                if faulty.all() {
                    &f.allocator
                } else if !faulty.any() {
                    &self.allocator
                } else {
                    mixed = Allocator::select(faulty, &f.allocator, &self.allocator);
                    &mixed
                }
            }
            None => &self.allocator,
        };
        let allocated = allocator.allocate_wheels(&u, &self.sat.min, &self.sat.max, n); // (25)(34) tau = B^-1 [...], then (6)
        let dtau = self.aux.delta_tau(&allocated.tau_cmd, &allocated.tau, n); // (7) or (21)
        let b_dtau = apply(allocator.input_matrix(), &dtau, n); // B dtau, the input of (10)
        let mut margin1 = [zero; 3];
        let mut margin2 = [zero; 3];
        let mut inside = zero.mask(true);
        for i in 0..3 {
            let b1 = bounds1.as_ref().map_or(b.b1[i], |m| m[i].side.b);
            let b2 = bounds2.as_ref().map_or(b.b2[i], |m| m[i].side.b);
            margin1[i] = barrier::margin(e1[i], b1);
            margin2[i] = barrier::margin(e2[i], b2);
            inside = inside & margin1[i].gt(zero) & margin2[i].gt(zero);
        }
        let mut finite = zero.mask(true);
        for k in 0..n {
            finite = finite & allocated.tau_cmd[k].is_finite();
        }
        for x in allocated.unmet {
            finite = finite & x.is_finite();
        }
        Terms {
            sin,
            cos,
            xi1_dot,
            xi2_dot,
            b_dtau,
            alpha,
            e1,
            e2,
            lambda1,
            lambda2,
            nn,
            dtau,
            clipped,
            allocated,
            margin1,
            margin2,
            inside,
            finite,
            bounds1,
            bounds2,
        }
    }

    /// Advances the states (10), (24), (35) by forward Euler over `dt`, every
    /// derivative taken at the step's start (`terms`, and `phi(V)` of
    /// [`Law::terms_wheels`]).
    #[inline(always)]
    pub fn advance(&self, state: &mut State<L, N>, terms: &Terms<L, N, L::Mask>, phi: &Basis<L, N>, dt: L) {
        let (db1, db2) = self.aux.derivatives(&state.aux, terms.sin, terms.cos, &terms.b_dtau); // (10)
        self.aux.advance(&mut state.aux, &db1, &db2, dt);
        Surface::advance(&mut state.surface, &terms.xi1_dot, &terms.xi2_dot, dt); // (24)
        if self.rbf.enabled() {
            self.rbf.adapt(&mut state.weights, phi, &terms.lambda2, dt); // (35)
        }
        let recovery = &self.barrier.params().recovery;
        if let Some(b) = &terms.bounds1 {
            state.bounds.e1 = funnel::advance(b, recovery, dt); // (F13)-(F14)
        }
        if let Some(b) = &terms.bounds2 {
            state.bounds.e2 = funnel::advance(b, recovery, dt); // (F13)-(F14)
        }
    }

    /// What a robot applies when it cannot use its step: zero torque
    /// clamped into the limits, and which wheels that clamp holds.
    #[inline(always)]
    pub fn safe_torque(&self, like: L) -> (Wheels<L>, [L::Mask; MAX_WHEELS]) {
        self.sat.apply(&[like.lit(0.0); MAX_WHEELS])
    }
}
