//! The paper's controller on lanes: every run of a batch is one lane, with
//! its own gains, bounds, model and state; the law's variants (surface,
//! cross term, compensation, Lyapunov function, network layout) are shared.
//!
//! This is [`crate::controller::Controller::step`] written with selects:
//! each line forms its term with the same operations, in the same order, as
//! the scalar block it mirrors (named on the line), so a lane computes what
//! the scalar controller computes from the same inputs, up to the
//! transcendental kernels of the vector types.

use crate::allocation::AllocationMode;
use crate::antiwindup::Compensation;
use crate::barrier::Lyapunov;
use crate::controller::{Controller, CrossTerm};
use crate::error::Error;
use crate::lanes::{sign0, Lane, LaneMask, V3};
use crate::plant::Layout;
use crate::rbf::RECURRENCE_EXPONENT_LIMIT;
use crate::real::Real;
use crate::surface::Surface;
use crate::wheels::first3;
use num_traits::Zero;

/// A 3 x 3 matrix of lanes.
pub(crate) type M3<L> = [[L; 3]; 3];

/// Lane `i` of every run in a chunk: `f(run)` for the chunk's runs, the
/// last run repeated in the lanes past them.
#[inline(always)]
pub(crate) fn gather<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> L::Scalar) -> L {
    like.from_fn(|i| f(i.min(n.saturating_sub(1))))
}

/// [`gather`] of a 3-vector.
#[inline(always)]
pub(crate) fn gather3<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> [L::Scalar; 3]) -> V3<L> {
    [gather(like, n, |r| f(r)[0]), gather(like, n, |r| f(r)[1]), gather(like, n, |r| f(r)[2])]
}

/// [`gather`] of a 3 x 3 matrix.
#[inline(always)]
pub(crate) fn gather33<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> [[L::Scalar; 3]; 3]) -> M3<L> {
    [gather3(like, n, |r| f(r)[0]), gather3(like, n, |r| f(r)[1]), gather3(like, n, |r| f(r)[2])]
}

#[inline(always)]
pub(crate) fn mat_vec<L: Lane>(m: &M3<L>, v: &V3<L>) -> V3<L> {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Whether every component is finite, per lane.
#[inline(always)]
fn finite3<L: Lane>(x: &V3<L>) -> L::Mask {
    x[0].is_finite() & x[1].is_finite() & x[2].is_finite()
}

/// Per lane `if m { a } else { b }`.
#[inline(always)]
fn select3<L: Lane>(m: L::Mask, a: &V3<L>, b: &V3<L>) -> V3<L> {
    [L::select(m, a[0], b[0]), L::select(m, a[1], b[1]), L::select(m, a[2], b[2])]
}

/// `x = new` in the lanes where `ok`, (all of them when `all_ok`).
#[inline(always)]
fn put<L: Lane>(x: &mut L, new: L, ok: L::Mask, all_ok: bool) {
    *x = if all_ok { new } else { L::select(ok, new, *x) };
}

/// `S(theta) v` (linalg::rotate).
#[inline(always)]
pub(crate) fn rotate<L: Lane>(sin: L, cos: L, v: &V3<L>) -> V3<L> {
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1], v[2]]
}

/// `S(theta)^T v` (linalg::rotate_t).
#[inline(always)]
pub(crate) fn rotate_t<L: Lane>(sin: L, cos: L, v: &V3<L>) -> V3<L> {
    [cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], v[2]]
}

/// What evolves: (10), (24), (35), one lane per run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LaneState<L, const N: usize> {
    pub beta1: V3<L>,
    pub beta2: V3<L>,
    pub xi1: V3<L>,
    pub xi2: V3<L>,
    pub w: [[L; N]; 3],
}

/// Barrier terms of one axis (barrier::BarrierTerms).
#[derive(Debug, Clone, Copy)]
struct Terms<L> {
    h: L,
    lambda: L,
    cos2: L,
    dh: L,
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
#[allow(non_snake_case)]
pub(crate) struct LaneLaw<L: Lane, const N: usize> {
    B: M3<L>,
    B_inv: M3<L>,
    k1: V3<L>,
    k2: V3<L>,
    paper_cross: bool,
    cross_eps: L,
    barrier: bool,
    b1: V3<L>,
    b2: V3<L>,
    kb1: V3<L>,
    kb2: V3<L>,
    clip: L,
    surface: SurfaceKind,
    r1: L,
    r2: L,
    tau_f: L,
    rbf: bool,
    nodes: usize,
    grid: bool,
    c0: L,
    d: L,
    g: L,
    centres: [V3<L>; N],
    inv_w2: L,
    rho: L,
    rho_w: L,
    l1: V3<L>,
    l2: V3<L>,
    comp: CompKind,
    dtau_max: V3<L>,
    beta2_max: V3<L>,
    tau_min: V3<L>,
    tau_max: V3<L>,
    /// What a lane that cannot use its step applies: zero clamped into the limits.
    safe_tau: V3<L>,
    /// Which wheels that clamp saturates.
    safe_saturated: [L::Mask; 3],
}

/// One step's output and what the metrics and the log read of it.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // read by the streamed metrics
pub(crate) struct LaneOutput<L: Lane> {
    pub tau_cmd: V3<L>,
    pub tau: V3<L>,
    pub saturated: [L::Mask; 3],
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

/// Checks that the runs of `controllers` can share lanes.
pub(crate) fn check<T: Real, const N: usize>(controllers: &[&Controller<T, N>]) -> Result<(), Error> {
    let p = |c: &&Controller<T, N>| c.params();
    for (run, c) in controllers.iter().enumerate() {
        let q = p(c);
        if q.robot != Layout::default() {
            return Err(Error::NotOnLanes { field: "robot", run });
        }
        if q.allocation != AllocationMode::Clip {
            return Err(Error::NotOnLanes { field: "controller.allocation", run });
        }
        if q.known_fault.is_some() {
            return Err(Error::NotOnLanes { field: "faults.wheel", run });
        }
    }
    same("controller.surface", controllers.iter().map(|c| surface_kind(&p(c).surface)))?;
    same("controller.compensation", controllers.iter().map(|c| comp_kind(&p(c).aux.compensation)))?;
    same(
        "controller.cross_term",
        controllers.iter().map(|c| matches!(p(c).backstepping.cross_term, CrossTerm::Paper { .. })),
    )?;
    same("controller.lyapunov", controllers.iter().map(|c| p(c).barrier.lyapunov))?;
    same("controller.rbf", controllers.iter().map(|c| p(c).rbf.enabled))?;
    same("controller.rbf_nodes", controllers.iter().map(|c| p(c).rbf.nodes))?;
    same("controller.rbf_centres", controllers.iter().map(|c| c.rbf().grid().is_some()))
}

impl<L: Lane, const N: usize> LaneLaw<L, N> {
    /// The law of the runs `controllers` (at most the lane width, at least one).
    #[inline(always)]
    pub fn new(like: L, controllers: &[&Controller<L::Scalar, N>]) -> Self {
        let n = controllers.len();
        let p = |r: usize| controllers[r].params();
        let zero = L::Scalar::zero();
        let g = |f: &dyn Fn(usize) -> L::Scalar| gather(like, n, f);
        let g3 = |f: &dyn Fn(usize) -> [L::Scalar; 3]| gather3(like, n, f);
        let p0 = p(0);
        let levant = |r: usize| match p(r).surface {
            Surface::Levant(l) => (l.r1, l.r2),
            _ => (zero, zero),
        };
        let limits = |r: usize| match p(r).aux.compensation {
            Compensation::Limited { dtau_max, beta2_max } => (first3(&dtau_max), beta2_max),
            _ => ([zero; 3], [zero; 3]),
        };
        let grid = |r: usize| controllers[r].rbf().grid();
        let mut centres = [[like; 3]; N];
        for (j, c) in centres.iter_mut().enumerate() {
            *c = g3(&|r| p(r).rbf.centres[j]);
        }
        let mut law = LaneLaw {
            B: gather33(like, n, |r| controllers[r].model().b3()),
            B_inv: gather33(like, n, |r| controllers[r].model().b3_inv()),
            k1: g3(&|r| p(r).backstepping.k1),
            k2: g3(&|r| p(r).backstepping.k2),
            paper_cross: matches!(p0.backstepping.cross_term, CrossTerm::Paper { .. }),
            cross_eps: g(&|r| match p(r).backstepping.cross_term {
                CrossTerm::Paper { eps } => eps,
                CrossTerm::NonSingular => zero,
            }),
            barrier: p0.barrier.lyapunov == Lyapunov::Barrier,
            b1: g3(&|r| p(r).barrier.b1),
            b2: g3(&|r| p(r).barrier.b2),
            kb1: g3(&|r| controllers[r].barrier().scales().0),
            kb2: g3(&|r| controllers[r].barrier().scales().1),
            clip: g(&|r| p(r).barrier.clip),
            surface: surface_kind(&p0.surface),
            r1: g(&|r| levant(r).0),
            r2: g(&|r| levant(r).1),
            tau_f: g(&|r| match p(r).surface {
                Surface::FirstOrder { tau_f } => tau_f,
                _ => zero,
            }),
            rbf: p0.rbf.enabled,
            nodes: p0.rbf.nodes.min(N),
            grid: grid(0).is_some(),
            c0: g(&|r| grid(r).map_or(zero, |x| x.c0)),
            d: g(&|r| grid(r).map_or(zero, |x| x.d)),
            g: g(&|r| grid(r).map_or(zero, |x| x.g)),
            centres,
            inv_w2: g(&|r| controllers[r].rbf().inv_width2()),
            rho: g(&|r| p(r).rbf.rho),
            rho_w: g(&|r| p(r).rbf.rho_w),
            l1: g3(&|r| p(r).aux.l1),
            l2: g3(&|r| p(r).aux.l2),
            comp: comp_kind(&p0.aux.compensation),
            dtau_max: g3(&|r| limits(r).0),
            beta2_max: g3(&|r| limits(r).1),
            tau_min: g3(&|r| first3(&p(r).saturation.min)),
            tau_max: g3(&|r| first3(&p(r).saturation.max)),
            safe_tau: [like; 3],
            safe_saturated: [like.mask(false); 3],
        };
        (law.safe_tau, law.safe_saturated) = law.saturate(&[like.lit(0.0); 3]);
        law
    }

    /// The initial states of the `n` runs, `state(r)` of run `r`.
    #[inline(always)]
    pub fn state<'s>(
        like: L,
        n: usize,
        state: impl Fn(usize) -> &'s crate::controller::State<L::Scalar, N>,
    ) -> LaneState<L, N>
    where
        L::Scalar: 's,
    {
        let mut w = [[like; N]; 3];
        for (i, wi) in w.iter_mut().enumerate() {
            for (j, x) in wi.iter_mut().enumerate() {
                *x = gather(like, n, |r| state(r).weights.w[i][j]);
            }
        }
        LaneState {
            beta1: gather3(like, n, |r| state(r).aux.beta1),
            beta2: gather3(like, n, |r| state(r).aux.beta2),
            xi1: gather3(like, n, |r| state(r).surface.xi1),
            xi2: gather3(like, n, |r| state(r).surface.xi2),
            w,
        }
    }

    /// `(terms, clipped)` of one axis (barrier::Barrier::axis_terms).
    #[inline(always)]
    fn axis_terms(&self, e: L, b: L, k_b: L) -> (Terms<L>, L::Mask) {
        if !self.barrier {
            // barrier::quadratic
            return (Terms { h: e.lit(0.5) * e, lambda: e, cos2: e.lit(1.0), dh: e.lit(0.5) }, e.mask(false));
        }
        let one = e.lit(1.0);
        let lim = (one - self.clip) * b; // barrier::clip
        let above = e.gt(lim);
        let below = e.lt(-lim);
        let ec = L::select(above, lim, L::select(below, -lim, e));
        (terms_scaled(ec, k_b), above | below)
    }

    /// The RBF basis `phi(x)` (rbf::Rbf::basis, with its recurrence).
    #[inline(always)]
    fn basis(&self, x: &V3<L>, phi: &mut [L; N]) {
        let nodes = self.nodes;
        if self.grid {
            let k = self.inv_w2;
            let two = k.lit(2.0);
            let (d0, d1, d2) = (x[0] - self.c0, x[1] - self.c0, x[2] - self.c0);
            let e0 = -(d0 * d0 + d1 * d1 + d2 * d2) * k; // E_0
            let a0 = k * self.d * (two * (x[0] + x[1] + x[2]) - k.lit(6.0) * self.c0 - k.lit(3.0) * self.d);
            let lim = k.lit(RECURRENCE_EXPONENT_LIMIT);
            let ok = e0.gt(-lim) & a0.abs().lt(lim);
            if ok.any() {
                let mut p = e0.exp(); // phi_0
                let mut r = a0.exp(); // r_0
                for v in phi.iter_mut().take(nodes) {
                    *v = p; // phi_j
                    p = p * r; // phi_{j+1} = phi_j r_j
                    r = r * self.g; // r_{j+1} = r_j g
                }
                if ok.all() {
                    return;
                }
            }
            let mut direct = [k; N];
            self.basis_direct(x, &mut direct);
            for (v, &dv) in phi.iter_mut().zip(direct.iter()).take(nodes) {
                *v = L::select(ok, *v, dv);
            }
            return;
        }
        self.basis_direct(x, phi);
    }

    /// `phi_j(x) = exp(-|x - c_j|² / sigma²)` node by node (rbf::Rbf::basis_direct).
    #[inline(always)]
    fn basis_direct(&self, x: &V3<L>, phi: &mut [L; N]) {
        for (p, c) in phi.iter_mut().zip(self.centres.iter()).take(self.nodes) {
            let d0 = x[0] - c[0];
            let d1 = x[1] - c[1];
            let d2 = x[2] - c[2];
            *p = (-(d0 * d0 + d1 * d1 + d2 * d2) * self.inv_w2).exp(); // phi_j(x)
        }
    }

    /// `alpha'` by the chain rule of (18) (Controller::exact_alpha_dot).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn exact_alpha_dot(
        &self,
        sin: L,
        cos: L,
        v: &V3<L>,
        r: &crate::controller::RefPoint<L>,
        s: &LaneState<L, N>,
        clipped: &[L::Mask; 3],
        terms: &[Terms<L>; 3],
        world: &V3<L>,
    ) -> V3<L> {
        let (k1, l1) = (&self.k1, &self.l1);
        let sv = rotate(sin, cos, v);
        let sb2 = rotate(sin, cos, &s.beta2);
        let zero = sin.lit(0.0);
        let mut dw = [zero; 3];
        for i in 0..3 {
            let db1 = -l1[i] * s.beta1[i] + sb2[i]; // (10) beta1'
            let de1 = sv[i] - r.dq[i] - db1; // e1' from (1), (11)
            let dh = L::select(clipped[i], zero, terms[i].dh);
            dw[i] = -k1[i] * dh * de1 + r.ddq[i] - l1[i] * db1; // (18) bracket, differentiated
        }
        let w = world;
        let om = v[2];
        let ds = [om * (-sin * w[0] + cos * w[1]), om * (-cos * w[0] - sin * w[1]), zero]; // (S^T)' w
        let st_dw = rotate_t(sin, cos, &dw);
        [ds[0] + st_dw[0], ds[1] + st_dw[1], ds[2] + st_dw[2]]
    }

    /// One control period for every lane (Controller::step): the output and
    /// the state advanced where the step was usable, left as it was elsewhere.
    #[inline(always)]
    pub fn step(
        &self,
        s: &mut LaneState<L, N>,
        q: &V3<L>,
        v: &V3<L>,
        r: &crate::controller::RefPoint<L>,
        dt: L,
        r_ok: bool,
    ) -> LaneOutput<L> {
        let zero = dt.lit(0.0);
        let valid = finite3(q) & finite3(v) & dt.is_finite() & dt.gt(zero) & dt.mask(r_ok);
        let (sin, cos) = q[2].sin_cos();
        // Controller::virtual_control_at
        let mut e1 = [zero; 3];
        let mut bt1 = [Terms { h: zero, lambda: zero, cos2: zero, dh: zero }; 3];
        let mut clipped1 = [dt.mask(false); 3];
        let mut world = [zero; 3];
        for i in 0..3 {
            e1[i] = q[i] - r.q[i] - s.beta1[i]; // (11)
            (bt1[i], clipped1[i]) = self.axis_terms(e1[i], self.b1[i], self.kb1[i]); // (16), h(e1, b1)
            world[i] = -self.k1[i] * bt1[i].h + r.dq[i] - self.l1[i] * s.beta1[i];
            // (18) bracket
        }
        let alpha = rotate_t(sin, cos, &world); // (18) alpha = S^T [...]
                                                // Controller::terms
        let mut e2 = [zero; 3];
        let mut bt2 = bt1;
        for i in 0..3 {
            e2[i] = v[i] - alpha[i] - s.beta2[i]; // (12)
            (bt2[i], _) = self.axis_terms(e2[i], self.b2[i], self.kb2[i]); // (16), h(e2, b2)
        }
        let lambda1 = [bt1[0].lambda, bt1[1].lambda, bt1[2].lambda];
        let lambda2 = [bt2[0].lambda, bt2[1].lambda, bt2[2].lambda];
        let (xi1_dot, xi2_dot) = match self.surface {
            SurfaceKind::Levant => {
                let mut d1 = [zero; 3];
                let mut d2 = [zero; 3];
                for i in 0..3 {
                    let z = s.xi1[i] - alpha[i];
                    let sg = sign0(z);
                    d1[i] = -self.r1 * z.abs().sqrt() * sg + s.xi2[i]; // (24) xi1'
                    d2[i] = -self.r2 * sg; // (24) xi2'
                }
                (d1, d2)
            }
            SurfaceKind::FirstOrder => {
                let tf = self.tau_f;
                let x = &s.xi1;
                ([(alpha[0] - x[0]) / tf, (alpha[1] - x[1]) / tf, (alpha[2] - x[2]) / tf], [zero; 3])
                // tau_f alpha_f' + alpha_f = alpha
            }
            SurfaceKind::Exact => (self.exact_alpha_dot(sin, cos, v, r, s, &clipped1, &bt1, &world), [zero; 3]),
        };
        let mut phi = [zero; N];
        let mut nn = [zero; 3];
        if self.rbf {
            self.basis(v, &mut phi); // phi(V)
            for (gi, wi) in nn.iter_mut().zip(s.w.iter()) {
                let mut acc = zero;
                for (a, p) in wi.iter().zip(phi.iter()).take(self.nodes) {
                    acc = acc + *a * *p;
                }
                *gi = acc; // (9) W_i^T phi
            }
        }
        let mut cross = [zero; 3];
        if self.paper_cross {
            let s_e2 = rotate(sin, cos, &e2); // S e2
            let eps = self.cross_eps;
            for i in 0..3 {
                let l2 = lambda2[i];
                let num = lambda1[i] * s_e2[i] * l2;
                cross[i] = num / (l2 * l2 + eps * eps); // (25) X = lambda1 / lambda2 S e2, regularised
            }
        } else {
            let st_l1 = rotate_t(sin, cos, &lambda1); // S^T lambda1
            for i in 0..3 {
                cross[i] = bt2[i].cos2 * st_l1[i]; // X = cos²(π e2²/(2 b2²)) S^T lambda1, non-singular (25)
            }
        }
        let mut u = [zero; 3];
        let three_halves = zero.lit(1.5);
        for i in 0..3 {
            let damping = self.k2[i] * bt2[i].h + self.l2[i] * s.beta2[i];
            let tau2 = three_halves * lambda2[i]; // (34) 3/2 lambda2
            u[i] = -damping - cross[i] - nn[i] + xi1_dot[i] - tau2; // (25)(34) bracket
        }
        let tau_cmd = mat_vec(&self.B_inv, &u); // (25)(34) tau = B^-1 [...]
        let (tau, saturated) = self.saturate(&tau_cmd); // (6)
        let dtau = self.delta_tau(&tau_cmd, &tau); // (7) or (21)
        let mut margin1 = [zero; 3];
        let mut margin2 = [zero; 3];
        let mut inside = dt.mask(true);
        for i in 0..3 {
            margin1[i] = self.b1[i] - e1[i].abs(); // barrier::margin
            margin2[i] = self.b2[i] - e2[i].abs();
            inside = inside & margin1[i].gt(zero) & margin2[i].gt(zero);
        }
        let finite_ok = finite3(&tau_cmd);
        let ok = valid & finite_ok;
        // The state advances where the step was usable (Controller::step).
        // What a bad lane reports (Controller::safe_output): zero torque
        // clamped into the limits; a lane whose input was unusable reports
        // zero terms, one whose law was not finite its terms.
        let z3 = [zero; 3];
        let logged = [&alpha, &xi1_dot, &lambda1, &lambda2, &nn, &s.beta1, &s.beta2];
        let mut probe = zero;
        for x in logged.iter().copied().chain([&e1, &e2, &margin1, &margin2]) {
            for &xi in x.iter() {
                probe = probe + xi * zero;
            }
        }
        // A lane whose input was unusable logs zeros instead.
        let probe = L::select(valid, probe, zero);
        // The state advances where the step was usable, and stays elsewhere.
        let all_ok = ok.all();
        let sb2 = rotate(sin, cos, &s.beta2);
        let bd = mat_vec(&self.B, &dtau);
        for i in 0..3 {
            let d1 = -self.l1[i] * s.beta1[i] + sb2[i]; // (10) beta1'
            let d2 = -self.l2[i] * s.beta2[i] + bd[i]; // (10) beta2'
            let mut beta2 = s.beta2[i] + dt * d2;
            if self.comp == CompKind::Limited {
                beta2 = beta2.max(-self.beta2_max[i]).min(self.beta2_max[i]); // projection onto the box
            }
            let beta1 = s.beta1[i] + dt * d1;
            let (xi1, xi2) = (s.xi1[i] + dt * xi1_dot[i], s.xi2[i] + dt * xi2_dot[i]); // (24), forward Euler
            put(&mut s.beta1[i], beta1, ok, all_ok);
            put(&mut s.beta2[i], beta2, ok, all_ok);
            put(&mut s.xi1[i], xi1, ok, all_ok);
            put(&mut s.xi2[i], xi2, ok, all_ok);
        }
        if self.rbf {
            let g = dt * self.rho;
            for (wi, &l) in s.w.iter_mut().zip(lambda2.iter()) {
                for (a, p) in wi.iter_mut().zip(phi.iter()).take(self.nodes) {
                    let w = *a + g * (l * *p - self.rho_w * *a); // (35)
                    put(a, w, ok, all_ok);
                }
            }
        }
        let (tau0, sat0) = (self.safe_tau, self.safe_saturated);
        LaneOutput {
            tau_cmd: select3(ok, &tau_cmd, &z3),
            tau: select3(ok, &tau, &tau0),
            saturated: [
                (ok & saturated[0]) | (!ok & sat0[0]),
                (ok & saturated[1]) | (!ok & sat0[1]),
                (ok & saturated[2]) | (!ok & sat0[2]),
            ],
            e1: select3(valid, &e1, &z3),
            e2: select3(valid, &e2, &z3),
            margin1: select3(valid, &margin1, &z3),
            margin2: select3(valid, &margin2, &z3),
            constraint_ok: inside & ok,
            input_ok: valid,
            finite_ok: finite_ok | !valid,
            nonfinite_probe: probe,
            sin,
            cos,
        }
    }

    /// `(sat(tau), clamped)` per wheel (saturation::Saturation::apply).
    #[inline(always)]
    fn saturate(&self, tau: &V3<L>) -> (V3<L>, [L::Mask; 3]) {
        let zero = tau[0].lit(0.0);
        let mut out = [zero; 3];
        let mut hit = [zero.mask(false); 3];
        for i in 0..3 {
            let t = L::select(tau[i].is_finite(), tau[i], zero);
            let above = t.gt(self.tau_max[i]);
            let below = t.lt(self.tau_min[i]);
            out[i] = L::select(above, self.tau_max[i], L::select(below, self.tau_min[i], t)); // (6)
            hit[i] = above | below;
        }
        (out, hit)
    }

    /// The saturation error that drives (10) (antiwindup::delta_tau).
    #[inline(always)]
    fn delta_tau(&self, tau: &V3<L>, sat: &V3<L>) -> V3<L> {
        let zero = tau[0].lit(0.0);
        match self.comp {
            CompKind::Eq7 => [tau[0] - sat[0], tau[1] - sat[1], tau[2] - sat[2]], // (7)
            CompKind::Eq21 => [sat[0] - tau[0], sat[1] - tau[1], sat[2] - tau[2]], // (21)
            CompKind::Off => [zero; 3],
            CompKind::Limited => {
                let m = &self.dtau_max;
                [
                    (tau[0] - sat[0]).max(-m[0]).min(m[0]), // (7), clipped
                    (tau[1] - sat[1]).max(-m[1]).min(m[1]),
                    (tau[2] - sat[2]).max(-m[2]).min(m[2]),
                ]
            }
        }
    }
}

/// Barrier terms at `e` with `k = pi / b²` (barrier::terms_scaled).
#[inline(always)]
fn terms_scaled<L: Lane>(e: L, k: L) -> Terms<L> {
    let one = e.lit(1.0);
    let half = e.lit(0.5);
    let u = k * e * e; // u = π e² / b²
    let (s, c) = (half * u).sin_cos();
    let cos2 = c * c;
    let small = u.abs().lt(e.splat(L::Scalar::sinc_cutoff()));
    let sinc = L::select(small, one - u * u / e.lit(6.0), e.lit(2.0) * s * c / u);
    Terms {
        h: half * e * sinc, // (18)/(25) b² sin(π e²/b²) / (2 π e)
        lambda: e / cos2,   // (16)
        cos2,
        dh: e.lit(2.0) * cos2 - one - half * sinc, // cos(u) - sin(u)/(2u)
    }
}
