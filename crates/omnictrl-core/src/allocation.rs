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
use crate::linalg::{inverse, Mat3};
use crate::real::Real;
use crate::wheels::{apply, distribute, Allocation, InputMatrix, WheelFlags, Wheels, MAX_WHEELS, MIN_WHEELS};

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

/// The torques of one allocation and what became of the demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocated<T> {
    /// The unconstrained `P u`, what a law without limits would command,
    /// N m (not finite when `u` is not).
    pub tau_cmd: Wheels<T>,
    /// The allocated torques, N m: finite and within `[tau_min, tau_max]`
    /// (for every wheel with `tau_min <= tau_max`).
    pub tau: Wheels<T>,
    /// Wheels held at a limit: where `tau_cmd` was beyond it (`Clip`), or in
    /// the final working set (`Optimal`).
    pub saturated: WheelFlags,
    /// `u - B tau`, the part of the demand the wheels could not deliver, in
    /// the body frame (m/s², m/s², rad/s²): zero to rounding when the demand
    /// is within reach of the box (`Optimal`), or when nothing saturates.
    pub unmet: [T; 3],
    /// Active-set iterations used: 0 for `Clip`, and 0 when B has rank 3
    /// and `P u` already lies in the box.
    pub iterations: u32,
    /// `false` only when `max_iterations` was used up (or the reduced system
    /// could not be solved in the float type); `tau` is then the best
    /// feasible iterate.
    pub converged: bool,
}

/// Shares body-frame demands among the wheels: built once from B, never
/// changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocator<T> {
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
    full_rank: bool,
}

/// Lower and upper limits of a wheel, and whether it is held at one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Free,
    Lower,
    Upper,
}

/// `clamp(t, lo, hi)` as [`crate::Saturation::apply`] does it (a non-finite
/// `t` maps to 0 clamped), and whether it was clamped.
#[inline(always)]
fn clamp<T: Real>(t: T, lo: T, hi: T) -> (T, bool) {
    let t = if t.is_finite() { t } else { T::zero() };
    if t > hi {
        (hi, true) // (6) tau > tau_max
    } else if t < lo {
        (lo, true) // (6) tau < tau_min
    } else {
        (t, false)
    }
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

    /// Number of wheels.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The right inverse P of B (damped when B has rank < 3).
    pub fn right_inverse(&self) -> &Allocation<T> {
        &self.p
    }

    /// `true` when B has rank 3, so that `B P = I`.
    pub fn full_rank(&self) -> bool {
        self.full_rank
    }

    /// The input matrix B this allocator was built from (columns past `n`
    /// zero).
    pub fn input_matrix(&self) -> &InputMatrix<T> {
        &self.b
    }

    /// The regularisation `rho` of `H = B^T B + rho I` (the relative one
    /// times the mean squared column norm of B), in B's units squared.
    pub fn rho(&self) -> T {
        self.rho
    }

    /// How demands are shared.
    pub fn mode(&self) -> AllocationMode<T> {
        self.mode
    }

    /// Wheel torques (N m) for the body-frame demand `u` (m/s², m/s², rad/s²)
    /// within the per-wheel limits `tau_min`, `tau_max` (N m). A non-finite
    /// `u` gives zero torque clamped into the limits. Never panics; a wheel
    /// with `tau_min > tau_max` (a caller error) gets one of its limits.
    pub fn allocate(&self, u: &[T; 3], tau_min: &Wheels<T>, tau_max: &Wheels<T>) -> Allocated<T> {
        let n = self.n;
        let tau_cmd = distribute(&self.p, u, n);
        let mut tau = [T::zero(); MAX_WHEELS];
        let mut saturated = [false; MAX_WHEELS];
        let finite = u[0].is_finite() && u[1].is_finite() && u[2].is_finite();
        let mut any_saturated = false;
        for k in 0..n {
            let cmd = if finite { tau_cmd[k] } else { T::zero() };
            (tau[k], saturated[k]) = clamp(cmd, tau_min[k], tau_max[k]);
            any_saturated |= saturated[k];
        }
        let mut iterations = 0;
        let mut converged = true;
        // With B of rank < 3, P u (the damped inverse's) is only as accurate as
        // B B^T + rho I is conditioned: the active-set solve refines it.
        let solve = !self.full_rank || any_saturated;
        if let (AllocationMode::Optimal { max_iterations, .. }, true, true) = (self.mode, finite, solve) {
            let mut held = [Bound::Free; MAX_WHEELS];
            for k in 0..n {
                if saturated[k] {
                    held[k] = if tau[k] == tau_max[k] { Bound::Upper } else { Bound::Lower };
                }
            }
            (iterations, converged) = self.active_set(u, tau_min, tau_max, max_iterations, &mut tau, &mut held);
            for k in 0..n {
                (tau[k], _) = clamp(tau[k], tau_min[k], tau_max[k]);
                saturated[k] = held[k] != Bound::Free;
            }
        }
        let bt = apply(&self.b, &tau, n);
        let unmet = [u[0] - bt[0], u[1] - bt[1], u[2] - bt[2]]; // u - B tau
        Allocated { tau_cmd, tau, saturated, unmet, iterations, converged }
    }

    /// The primal active-set iterations from the feasible `tau` with the
    /// wheels `held` at their bounds; returns (iterations, converged).
    fn active_set(
        &self,
        u: &[T; 3],
        lo: &Wheels<T>,
        hi: &Wheels<T>,
        max_iterations: u32,
        tau: &mut Wheels<T>,
        held: &mut [Bound; MAX_WHEELS],
    ) -> (u32, bool) {
        let n = self.n;
        let b = &self.b;
        let h = &self.h;
        let mut c = [T::zero(); MAX_WHEELS];
        for k in 0..n {
            c[k] = b[0][k] * u[0] + b[1][k] * u[1] + b[2][k] * u[2]; // c = B^T u
        }
        let tol = T::lit(MULTIPLIER_TOL_EPS) * T::epsilon();
        let mut iterations = 0;
        while iterations < max_iterations {
            iterations += 1;
            // The free wheels, and their subspace minimiser `target`.
            let mut free = [0usize; MAX_WHEELS];
            let mut m = 0;
            for k in 0..n {
                // A wheel with tau_min >= tau_max stays held.
                if held[k] == Bound::Free && lo[k] < hi[k] {
                    free[m] = k;
                    m += 1;
                }
            }
            let mut target = [T::zero(); MAX_WHEELS];
            if m > 0 && !self.solve_free(&c, tau, &free, m, &mut target) {
                return (iterations, false);
            }
            // Longest step towards `target` within the box, and the wheel that blocks it.
            let mut alpha = T::one();
            let mut block = MAX_WHEELS;
            let mut block_up = false;
            for j in 0..m {
                let k = free[j];
                let d = target[j] - tau[k]; // direction towards the subspace minimiser
                let to_bound = if d > T::zero() { hi[k] - tau[k] } else { lo[k] - tau[k] };
                if (target[j] > hi[k] || target[j] < lo[k]) && to_bound.abs() < alpha * d.abs() {
                    alpha = to_bound / d; // in [0, 1): the step that puts wheel k on its bound
                    block = k;
                    block_up = d > T::zero();
                }
            }
            for j in 0..m {
                let k = free[j];
                let step = if block == MAX_WHEELS { target[j] } else { tau[k] + alpha * (target[j] - tau[k]) };
                (tau[k], _) = clamp(step, lo[k], hi[k]);
            }
            if block < MAX_WHEELS {
                tau[block] = if block_up { hi[block] } else { lo[block] };
                held[block] = if block_up { Bound::Upper } else { Bound::Lower };
                continue;
            }
            // At the subspace minimiser: free the held wheel whose multiplier is most wrong.
            let mut worst = T::zero();
            let mut release = MAX_WHEELS;
            for k in 0..n {
                if held[k] == Bound::Free || !(lo[k] < hi[k]) {
                    continue;
                }
                let mut g = -c[k];
                let mut scale = c[k].abs();
                for j in 0..n {
                    g = g + h[k][j] * tau[j]; // g = H tau - c
                    scale = scale + (h[k][j] * tau[j]).abs();
                }
                // Multiplier of the held bound: g at tau_min, -g at tau_max; must be >= 0.
                let mult = if held[k] == Bound::Lower { g } else { -g };
                if mult < -tol * scale && mult < worst {
                    worst = mult;
                    release = k;
                }
            }
            if release == MAX_WHEELS {
                return (iterations, true);
            }
            held[release] = Bound::Free;
        }
        (iterations, false)
    }

    /// Solves `H_FF x = c_F - H_FA tau_A` over the `m` free wheels `free`
    /// by Cholesky on the stack; `false` when a pivot is not positive.
    fn solve_free(
        &self,
        c: &Wheels<T>,
        tau: &Wheels<T>,
        free: &[usize; MAX_WHEELS],
        m: usize,
        x: &mut Wheels<T>,
    ) -> bool {
        let n = self.n;
        let h = &self.h;
        let mut is_free = [false; MAX_WHEELS];
        for j in 0..m {
            is_free[free[j]] = true;
        }
        let mut l = [[T::zero(); MAX_WHEELS]; MAX_WHEELS];
        for i in 0..m {
            let fi = free[i];
            let mut r = c[fi];
            for k in 0..n {
                if !is_free[k] {
                    r = r - h[fi][k] * tau[k]; // c_F - H_FA tau_A
                }
            }
            x[i] = r;
            for j in 0..=i {
                let mut s = h[fi][free[j]];
                for k in 0..j {
                    s = s - l[i][k] * l[j][k]; // H_FF = L L^T
                }
                if i == j {
                    if !(s > T::zero()) || !s.is_finite() {
                        return false;
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        for i in 0..m {
            let mut s = x[i];
            for k in 0..i {
                s = s - l[i][k] * x[k]; // L y = r
            }
            x[i] = s / l[i][i];
        }
        let mut finite = true;
        for i in (0..m).rev() {
            let mut s = x[i];
            for k in i + 1..m {
                s = s - l[k][i] * x[k]; // L^T x = y
            }
            x[i] = s / l[i][i];
            finite &= x[i].is_finite();
        }
        finite
    }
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
