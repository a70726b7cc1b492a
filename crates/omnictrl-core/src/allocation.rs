//! Control allocation: sharing a body-frame demand among `n` wheels whose
//! torques are boxed, `tau_min_i <= tau_i <= tau_max_i`.
//!
//! The control law asks for a body-frame acceleration `u` (m/s², m/s²,
//! rad/s²); the wheels deliver `B tau` (the input matrix B of
//! `V' = A(V) + B tau + d`, 3 x n). Two ways of choosing `tau`:
//!
//! * [`AllocationMode::Clip`]: `tau = clamp(P u)` with `P` a right inverse of
//!   B (`B^-1` for three wheels, the minimum-norm `B^T (B B^T)^-1` for more).
//!   For three wheels this is the paper's `sat(B^-1 u)`, bit for bit. When a
//!   wheel clips, the others keep their share and the direction of `B tau`
//!   turns away from `u`.
//! * [`AllocationMode::Optimal`]: the torques within the box that come
//!   closest to the demand,
//!   `min ||B tau - u||² + rho ||tau||²  s.t.  tau_min <= tau <= tau_max`,
//!   solved by a primal active-set method (below). A wheel at its limit
//!   leaves the others to make up what it cannot give, so a demand the box
//!   can deliver is delivered even when `P u` lies outside the box.
//!
//! # The active-set method
//!
//! With `H = B^T B + rho I` (n x n, positive definite) and `c = B^T u`, the
//! problem is `min f(tau) = ½ tau^T H tau - c^T tau` over the box. Its
//! gradient is `g = H tau - c`, and `tau` is the (unique) minimiser if and
//! only if the KKT conditions hold: `g_i = 0` for a wheel strictly inside its
//! limits, `g_i >= 0` at `tau_min_i`, `g_i <= 0` at `tau_max_i` (the
//! multiplier of an active bound has the right sign).
//!
//! Starting from `clamp(P u)`, with the clamped wheels held at their bounds
//! (the working set), every iteration solves the reduced system
//! `H_FF tau_F = c_F - H_FA tau_A` over the free wheels F (Cholesky, on the
//! stack). If the solution lies in the box the method moves there and checks
//! the multipliers of the held wheels: if all have the right sign it stops
//! (KKT point); otherwise it frees the wheel whose multiplier is most wrong.
//! If the solution leaves the box the method moves towards it as far as the
//! box allows and holds the first wheel that hits its bound. Every step keeps
//! `tau` in the box and lowers `f`, so the result is never worse than the
//! start, `clamp(P u)`, in the regularised objective. An iteration costs one
//! `m x m` Cholesky factorisation and solve over the `m <= n` free wheels,
//! about `m³/6 + 2 m² + 2 n²` multiply-adds; strict convexity makes the
//! method terminate in finitely many iterations, and `max_iterations` bounds
//! it in any case (rounding can make it cycle in degenerate cases).
//!
//! # Why regularise
//!
//! With more than three wheels, `B^T B` is singular (rank 3): torques that
//! differ by a vector of B's null space (internal forces between wheels)
//! produce the same `B tau`, and the least-squares problem alone has no
//! unique solution. The term `rho ||tau||²` picks the one of least norm,
//! makes `H` positive definite (so the Cholesky factorisation exists and
//! the method terminates), and keeps the problem well posed when B itself
//! loses rank (a dead wheel on a three-wheeled robot). `rho` is relative to
//! the mean squared column norm of B, so it means the same for every robot.

use crate::error::Error;
use crate::lanes::{gather, gather_mask, gather_rows, select_mask, select_rows, Lane, LaneMask};
use crate::linalg::{inverse, Mat3};
use crate::real::Real;
use crate::saturation::clamp;
use crate::wheels::{apply, distribute, Allocation, InputMatrix, Wheels, MAX_WHEELS, MIN_WHEELS};
use num_traits::Float;

/// Default regularisation of [`AllocationMode::Optimal`] (and of the damped
/// right inverse of a rank-deficient B), relative to the mean squared
/// column norm of B; dimensionless.
pub const DEFAULT_REGULARISATION: f64 = 1e-9;

/// Default iteration bound of [`AllocationMode::Optimal`]: four per wheel of
/// the largest robot.
pub const DEFAULT_MAX_ITERATIONS: u32 = 4 * MAX_WHEELS as u32;

/// Smallest relative regularisation used, in units of the float type's
/// epsilon: below it `H` is not positive definite in the float type's
/// rounding (it only raises the `f32` default, to about 3e-5).
pub const REGULARISATION_FLOOR_EPS: f64 = 256.0;

/// A held wheel's multiplier counts as wrong-signed only beyond this many
/// epsilons of the size of the terms of its gradient (rounding of `g_i`).
pub const MULTIPLIER_TOL_EPS: f64 = 64.0;

/// How the demand is shared among the wheels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AllocationMode<T> {
    /// `tau = P u`, then each wheel clamped to its limits (the paper's: for
    /// three wheels `P = B^-1`).
    Clip,
    /// Box-constrained least squares: minimise `||B tau - u||² + rho ||tau||²`
    /// over the box by a primal active-set method with a bounded number of
    /// iterations.
    Optimal {
        /// `rho` relative to the mean squared column norm of B,
        /// dimensionless, finite and `>= 0` (default
        /// [`DEFAULT_REGULARISATION`]).
        regularisation: T,
        /// Most active-set iterations per call (default
        /// [`DEFAULT_MAX_ITERATIONS`]).
        max_iterations: u32,
    },
}

impl<T: Real> AllocationMode<T> {
    /// [`AllocationMode::Optimal`] with the default regularisation and
    /// iteration bound.
    pub fn optimal() -> Self {
        AllocationMode::Optimal {
            regularisation: T::lit(DEFAULT_REGULARISATION),
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

/// The torques of one allocation and what became of the demand (`M`: one
/// truth value per lane, `bool` for one robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocated<T, M = bool> {
    /// The unconstrained `P u`, what a law without limits would command,
    /// N m (not finite when `u` is not).
    pub tau_cmd: Wheels<T>,
    /// The allocated torques, N m: finite and within `[tau_min, tau_max]`
    /// (for every wheel with `tau_min <= tau_max`).
    pub tau: Wheels<T>,
    /// Wheels held at a limit: where `tau_cmd` was beyond it (`Clip`), or in
    /// the final working set (`Optimal`).
    pub saturated: [M; MAX_WHEELS],
    /// `u - B tau`, the part of the demand the wheels could not deliver, in
    /// the body frame (m/s², m/s², rad/s²): zero to rounding when the demand
    /// is within reach of the box (`Optimal`), or when nothing saturates.
    pub unmet: [T; 3],
    /// Active-set iterations used (by the lane that used most): 0 for
    /// `Clip`, and 0 when B has rank 3 and `P u` already lies in the box.
    pub iterations: u32,
    /// `false` only when `max_iterations` was used up (or the reduced system
    /// could not be solved in the float type); `tau` is then the best
    /// feasible iterate.
    pub converged: M,
}

/// Shares body-frame demands among the wheels: built once from B, never
/// changed. On lanes (`T` a [`Lane`], `M` its mask) each lane is one robot's
/// allocator, gathered from theirs ([`Allocator::gather`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocator<T, M = bool> {
    /// B, first `n` columns used, the rest zero.
    b: InputMatrix<T>,
    /// Number of wheels.
    n: usize,
    /// The right inverse P (damped when B has rank < 3).
    p: Allocation<T>,
    /// How demands are shared.
    mode: AllocationMode<T>,
    /// `H = B^T B + rho I` over the first `n` wheels, in the units of B squared.
    h: [[T; MAX_WHEELS]; MAX_WHEELS],
    /// The regularisation `rho`, in the units of B squared.
    rho: T,
    /// Whether B has rank 3 (P an exact right inverse).
    full_rank: M,
}

impl<T: Real> Allocator<T> {
    /// Builds from B (first `n` columns used), `n` in
    /// `MIN_WHEELS..=MAX_WHEELS`.
    ///
    /// `P = B^-1` for three wheels (from [`crate::linalg::inverse`] with
    /// tolerance epsilon, as [`crate::plant::invert_input_matrix`] does) and
    /// `P = B^T (B B^T)^-1` for more. When B has rank < 3 (numerically), P is
    /// the damped right inverse `B^T (B B^T + rho I)^-1` and
    /// [`full_rank`](Self::full_rank) is `false`.
    ///
    /// Errors: `n` out of range (`robot.wheels`), a non-finite entry of B
    /// (`robot.input_matrix`, index the wheel), a regularisation not finite
    /// or negative (`controller.allocation_regularisation`).
    pub fn new(b: &InputMatrix<T>, n: usize, mode: AllocationMode<T>) -> Result<Self, Error> {
        if !(MIN_WHEELS..=MAX_WHEELS).contains(&n) {
            return Err(Error::OutOfRange {
                field: "robot.wheels",
                index: None,
                value: n as f64,
                allowed: "3 to 8 wheels",
            });
        }
        let mut bn = [[T::zero(); MAX_WHEELS]; 3];
        for (row, src) in bn.iter_mut().zip(b) {
            for k in 0..n {
                if !src[k].is_finite() {
                    return Err(Error::OutOfRange {
                        field: "robot.input_matrix",
                        index: Some(k),
                        value: src[k].to_f64_lossless(),
                        allowed: "finite",
                    });
                }
                row[k] = src[k];
            }
        }
        let rel = match mode {
            AllocationMode::Clip => T::lit(DEFAULT_REGULARISATION),
            AllocationMode::Optimal { regularisation, .. } => regularisation,
        };
        if !(rel >= T::zero()) || !rel.is_finite() {
            return Err(Error::OutOfRange {
                field: "controller.allocation_regularisation",
                index: None,
                value: rel.to_f64_lossless(),
                allowed: ">= 0 and finite",
            });
        }
        let rel = rel.max(T::lit(REGULARISATION_FLOOR_EPS) * T::epsilon());
        let mut col_sq = T::zero();
        for row in &bn {
            for k in 0..n {
                col_sq = col_sq + row[k] * row[k];
            }
        }
        let rho = rel * col_sq / T::lit(n as f64); // rho = rel * mean_k ||B e_k||²
        let mut h = [[T::zero(); MAX_WHEELS]; MAX_WHEELS];
        for i in 0..n {
            for j in 0..n {
                h[i][j] = bn[0][i] * bn[0][j] + bn[1][i] * bn[1][j] + bn[2][i] * bn[2][j];
                // (B^T B)_ij
            }
            h[i][i] = h[i][i] + rho; // H = B^T B + rho I
        }
        let (p, full_rank) = right_inverse(&bn, n, rho);
        Ok(Allocator { b: bn, n, p, mode, h, rho, full_rank })
    }

    /// The same robot with wheel `i`'s column of B scaled by its
    /// effectiveness `lambda_i` in `[0, 1]` (1: intact, 0: no torque reaches
    /// the ground), for wheels known to have lost torque. Scales this
    /// allocator's B, so effectiveness compounds over calls.
    ///
    /// Errors: a `lambda_i` outside `[0, 1]` (`robot.wheel_effectiveness`).
    pub fn with_effectiveness(&self, lambda: &Wheels<T>) -> Result<Self, Error> {
        let mut b = self.b;
        for k in 0..self.n {
            if !(lambda[k] >= T::zero() && lambda[k] <= T::one()) {
                return Err(Error::OutOfRange {
                    field: "robot.wheel_effectiveness",
                    index: Some(k),
                    value: lambda[k].to_f64_lossless(),
                    allowed: "0 to 1",
                });
            }
            for row in b.iter_mut() {
                row[k] = row[k] * lambda[k]; // B e_k -> lambda_k B e_k
            }
        }
        Self::new(&b, self.n, self.mode)
    }

    /// `true` when B has rank 3, so that `B P = I`.
    pub fn full_rank(&self) -> bool {
        self.full_rank
    }

    /// How demands are shared.
    pub fn mode(&self) -> AllocationMode<T> {
        self.mode
    }
}

impl<L: Lane> Allocator<L, L::Mask> {
    /// The allocators of the runs `blocks`, one lane each (the lanes past
    /// them repeat the last); the wheel count, the mode and the iteration
    /// bound are the first run's (the batch checks that they are shared).
    pub fn gather(like: L, blocks: &[&Allocator<L::Scalar>]) -> Self {
        let n = blocks.len();
        let mode = match blocks[0].mode {
            AllocationMode::Clip => AllocationMode::Clip,
            AllocationMode::Optimal { max_iterations, .. } => AllocationMode::Optimal {
                regularisation: gather(like, n, |r| match blocks[r].mode {
                    AllocationMode::Optimal { regularisation, .. } => regularisation,
                    AllocationMode::Clip => <L::Scalar as Real>::lit(DEFAULT_REGULARISATION),
                }),
                max_iterations,
            },
        };
        Allocator {
            b: gather_rows(like, n, |r| blocks[r].b),
            n: blocks[0].n,
            p: gather_rows(like, n, |r| blocks[r].p),
            mode,
            h: gather_rows(like, n, |r| blocks[r].h),
            rho: gather(like, n, |r| blocks[r].rho),
            full_rank: gather_mask(like, n, |r| blocks[r].full_rank),
        }
    }

    /// Per lane `if m { a } else { b }`: the allocator of `a` in the lanes
    /// where `m`, of `b` elsewhere (the same robot, mode and wheel count).
    #[inline(always)]
    pub fn select(m: L::Mask, a: &Self, b: &Self) -> Self {
        let mode = match (a.mode, b.mode) {
            (
                AllocationMode::Optimal { regularisation: ra, max_iterations },
                AllocationMode::Optimal { regularisation: rb, .. },
            ) => AllocationMode::Optimal { regularisation: L::select(m, ra, rb), max_iterations },
            (mode, _) => mode,
        };
        Allocator {
            b: select_rows(m, &a.b, &b.b),
            n: a.n,
            p: select_rows(m, &a.p, &b.p),
            mode,
            h: select_rows(m, &a.h, &b.h),
            rho: L::select(m, a.rho, b.rho),
            full_rank: select_mask(m, a.full_rank, b.full_rank),
        }
    }
}

impl<L: Copy, M: Copy> Allocator<L, M> {
    /// Number of wheels.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The right inverse P of B (damped when B has rank < 3).
    pub fn right_inverse(&self) -> &Allocation<L> {
        &self.p
    }

    /// The input matrix B this allocator was built from (columns past `n`
    /// zero).
    pub fn input_matrix(&self) -> &InputMatrix<L> {
        &self.b
    }

    /// The regularisation `rho` of `H = B^T B + rho I` (the relative one
    /// times the mean squared column norm of B), in B's units squared.
    pub fn rho(&self) -> L {
        self.rho
    }
}

impl<L: Lane> Allocator<L, L::Mask> {
    /// Wheel torques (N m) for the body-frame demand `u` (m/s², m/s², rad/s²)
    /// within the per-wheel limits `tau_min`, `tau_max` (N m). A non-finite
    /// `u` gives zero torque clamped into the limits. Never panics; a wheel
    /// with `tau_min > tau_max` (a caller error) gets one of its limits.
    #[inline(always)]
    pub fn allocate(&self, u: &[L; 3], tau_min: &Wheels<L>, tau_max: &Wheels<L>) -> Allocated<L, L::Mask> {
        self.allocate_wheels(u, tau_min, tau_max, self.n)
    }

    /// [`allocate`](Self::allocate) with the wheel count given (it is the
    /// allocator's own: a caller that knows it as a constant lets the loops
    /// over the wheels be unrolled).
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub(crate) fn allocate_wheels(
        &self,
        u: &[L; 3],
        tau_min: &Wheels<L>,
        tau_max: &Wheels<L>,
        n: usize,
    ) -> Allocated<L, L::Mask> {
        let n = n.min(MAX_WHEELS);
        let zero = u[0].lit(0.0);
        let tau_cmd = distribute(&self.p, u, n);
        let mut tau = [zero; MAX_WHEELS];
        let mut saturated = [zero.mask(false); MAX_WHEELS];
        let finite = u[0].is_finite() & u[1].is_finite() & u[2].is_finite();
        let mut any_saturated = zero.mask(false);
        for k in 0..n {
            let cmd = L::select(finite, tau_cmd[k], zero);
            (tau[k], saturated[k]) = clamp(cmd, tau_min[k], tau_max[k]);
            any_saturated = any_saturated | saturated[k];
        }
        let mut iterations = 0;
        let mut converged = zero.mask(true);
        if let AllocationMode::Optimal { max_iterations, .. } = self.mode {
            // With B of rank < 3, P u (the damped inverse's) is only as accurate as
            // B B^T + rho I is conditioned: the active-set solve refines it.
            let solve = finite & (!self.full_rank | any_saturated);
            if solve.any() {
                // The clamped wheels start held at the bound they were clamped to.
                let mut set = WorkingSet { lower: saturated, upper: saturated };
                for k in 0..n {
                    let at_max = tau[k].ge(tau_max[k]) & tau[k].le(tau_max[k]);
                    set.upper[k] = saturated[k] & at_max;
                    set.lower[k] = saturated[k] & !at_max;
                }
                let mut x = tau;
                let (used, done) = self.active_set(u, tau_min, tau_max, max_iterations, solve, &mut x, &mut set);
                for k in 0..n {
                    let (t, _) = clamp(x[k], tau_min[k], tau_max[k]);
                    tau[k] = L::select(solve, t, tau[k]);
                    saturated[k] = select_mask(solve, set.lower[k] | set.upper[k], saturated[k]);
                }
                (iterations, converged) = (used, done);
            }
        }
        let bt = apply(&self.b, &tau, n);
        let unmet = [u[0] - bt[0], u[1] - bt[1], u[2] - bt[2]]; // u - B tau
        Allocated { tau_cmd, tau, saturated, unmet, iterations, converged }
    }

    /// The primal active-set iterations from the feasible `tau` with the
    /// wheels of `set` held at their bounds, in the lanes `active`; returns
    /// (iterations of the lane that used most, converged per lane).
    ///
    /// Each lane follows its own working set: the iterations go on while any
    /// lane's do, a lane's updates masked once it has stopped, so that every
    /// lane computes what it would compute alone.
    #[allow(clippy::too_many_arguments)]
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn active_set(
        &self,
        u: &[L; 3],
        lo: &Wheels<L>,
        hi: &Wheels<L>,
        max_iterations: u32,
        mut active: L::Mask,
        tau: &mut Wheels<L>,
        set: &mut WorkingSet<L::Mask>,
    ) -> (u32, L::Mask) {
        let n = self.n.min(MAX_WHEELS);
        let b = &self.b;
        let h = &self.h;
        let zero = u[0].lit(0.0);
        let none = zero.mask(false);
        let mut c = [zero; MAX_WHEELS];
        for k in 0..n {
            c[k] = b[0][k] * u[0] + b[1][k] * u[1] + b[2][k] * u[2]; // c = B^T u
        }
        let tol = zero.splat(<L::Scalar as Real>::lit(MULTIPLIER_TOL_EPS) * <L::Scalar as Float>::epsilon());
        let mut converged = zero.mask(true);
        let mut iterations = 0;
        while iterations < max_iterations && active.any() {
            iterations += 1;
            // The free wheels (a wheel with tau_min >= tau_max stays held), and their subspace minimiser `target`.
            let mut free = [none; MAX_WHEELS];
            for k in 0..n {
                free[k] = !set.lower[k] & !set.upper[k] & lo[k].lt(hi[k]);
            }
            let (target, solved) = self.solve_free(&c, tau, &free);
            converged = converged & !(active & !solved); // a lane whose reduced system fails stops there
            active = active & solved;
            // Longest step towards `target` within the box, and the wheel that blocks it.
            let mut alpha = zero.lit(1.0);
            let mut block = [none; MAX_WHEELS];
            let mut block_up = [none; MAX_WHEELS];
            for k in 0..n {
                let d = target[k] - tau[k]; // direction towards the subspace minimiser
                let up = d.gt(zero);
                let to_bound = L::select(up, hi[k] - tau[k], lo[k] - tau[k]);
                let outside = target[k].gt(hi[k]) | target[k].lt(lo[k]);
                let hit = active & free[k] & outside & to_bound.abs().lt(alpha * d.abs());
                if hit.any() {
                    alpha = L::select(hit, to_bound / d, alpha); // in [0, 1): the step that puts wheel k on its bound
                    for earlier in block.iter_mut().take(k) {
                        *earlier = *earlier & !hit;
                    }
                    (block[k], block_up[k]) = (hit, up);
                }
            }
            let mut blocked = none;
            for k in 0..n {
                blocked = blocked | block[k];
            }
            for k in 0..n {
                let step = L::select(blocked, tau[k] + alpha * (target[k] - tau[k]), target[k]);
                let (t, _) = clamp(step, lo[k], hi[k]);
                tau[k] = L::select(active & free[k], t, tau[k]);
            }
            for k in 0..n {
                let (up, down) = (block[k] & block_up[k], block[k] & !block_up[k]);
                tau[k] = L::select(up, hi[k], L::select(down, lo[k], tau[k]));
                set.upper[k] = set.upper[k] | up;
                set.lower[k] = set.lower[k] | down;
            }
            // At the subspace minimiser: free the held wheel whose multiplier is most wrong.
            let check = active & !blocked;
            if !check.any() {
                continue;
            }
            let mut worst = zero;
            let mut release = [none; MAX_WHEELS];
            for k in 0..n {
                let held = check & (set.lower[k] | set.upper[k]) & lo[k].lt(hi[k]);
                if !held.any() {
                    continue;
                }
                let mut g = -c[k];
                let mut scale = c[k].abs();
                for j in 0..n {
                    g = g + h[k][j] * tau[j]; // g = H tau - c
                    scale = scale + (h[k][j] * tau[j]).abs();
                }
                // Multiplier of the held bound: g at tau_min, -g at tau_max; must be >= 0.
                let mult = L::select(set.lower[k], g, -g);
                let wrong = held & mult.lt(-tol * scale) & mult.lt(worst);
                worst = L::select(wrong, mult, worst);
                for earlier in release.iter_mut().take(k) {
                    *earlier = *earlier & !wrong;
                }
                release[k] = wrong;
            }
            let mut released = none;
            for k in 0..n {
                released = released | release[k];
                set.lower[k] = set.lower[k] & !release[k];
                set.upper[k] = set.upper[k] & !release[k];
            }
            active = active & !(check & !released); // no multiplier wrong: a KKT point
        }
        (iterations, converged & !active)
    }

    /// Solves `H_FF x = c_F - H_FA tau_A` over the wheels `free` by Cholesky
    /// on the stack (the held wheels' rows and columns skipped, so each lane
    /// factorises over its own free wheels); `x` by wheel, and `false` where
    /// a pivot is not positive or `x` not finite.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn solve_free(&self, c: &Wheels<L>, tau: &Wheels<L>, free: &[L::Mask; MAX_WHEELS]) -> (Wheels<L>, L::Mask) {
        let n = self.n.min(MAX_WHEELS);
        let h = &self.h;
        let zero = c[0].lit(0.0);
        let one = zero.lit(1.0);
        let mut l = [[zero; MAX_WHEELS]; MAX_WHEELS];
        let mut x = [zero; MAX_WHEELS];
        let mut ok = zero.mask(true);
        for i in 0..n {
            let mut r = c[i];
            for k in 0..n {
                r = L::select(free[k], r, r - h[i][k] * tau[k]); // c_F - H_FA tau_A
            }
            x[i] = r;
            for j in 0..=i {
                let mut s = h[i][j];
                for k in 0..j {
                    s = L::select(free[k], s - l[i][k] * l[j][k], s); // H_FF = L L^T
                }
                if i == j {
                    ok = ok & (!free[i] | (s.gt(zero) & s.is_finite()));
                    l[i][i] = L::select(free[i], s.sqrt(), one);
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        for i in 0..n {
            let mut s = x[i];
            for k in 0..i {
                s = L::select(free[k], s - l[i][k] * x[k], s); // L y = r
            }
            x[i] = s / l[i][i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s = L::select(free[k], s - l[k][i] * x[k], s); // L^T x = y
            }
            x[i] = s / l[i][i];
            ok = ok & (!free[i] | x[i].is_finite());
        }
        (x, ok)
    }
}

/// The wheels held at their lower and upper limits (the working set of the
/// active-set method), per lane.
#[derive(Debug, Clone, Copy)]
struct WorkingSet<M> {
    lower: [M; MAX_WHEELS],
    upper: [M; MAX_WHEELS],
}

/// P and whether B has rank 3: `B^-1` for three wheels, `B^T (B B^T)^-1`
/// for more, `B^T (B B^T + rho I)^-1` when B has rank < 3 (zero if even
/// that is singular, as for B = 0). The plant's right inverse is this one.
pub fn right_inverse<T: Real>(b: &InputMatrix<T>, n: usize, rho: T) -> (Allocation<T>, bool) {
    let mut p = [[T::zero(); 3]; MAX_WHEELS];
    if n == 3 {
        let b3: Mat3<T> = [[b[0][0], b[0][1], b[0][2]], [b[1][0], b[1][1], b[1][2]], [b[2][0], b[2][1], b[2][2]]];
        if let Some(inv) = inverse(&b3, T::epsilon()) {
            p[..3].copy_from_slice(&inv);
            return (p, true);
        }
    }
    let mut g: Mat3<T> = [[T::zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut s = T::zero();
            for k in 0..n {
                s = s + b[i][k] * b[j][k]; // G = B B^T
            }
            g[i][j] = s;
        }
    }
    let (gi, full) = match inverse(&g, T::epsilon()) {
        Some(gi) if n > 3 => (gi, true),
        _ => {
            for i in 0..3 {
                g[i][i] = g[i][i] + rho; // G + rho I
            }
            match inverse(&g, T::zero()) {
                Some(gi) => (gi, false),
                None => return (p, false),
            }
        }
    };
    for k in 0..n {
        for j in 0..3 {
            p[k][j] = b[0][k] * gi[0][j] + b[1][k] * gi[1][j] + b[2][k] * gi[2][j];
            // P = B^T G^-1
        }
    }
    (p, full)
}

#[cfg(test)]
mod tests;
