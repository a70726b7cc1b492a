//! Tan-type barrier Lyapunov terms, eqs. (15)–(16), (18), (25).
//!
//! For one axis with bound `b > 0` the barrier is
//! `V(e) = b²/π tan(π e² / (2 b²))` (15), defined for `|e| < b`. Its
//! derivative factor is `lambda = e / cos²(π e² / (2 b²))` (16), and the
//! stabilising term of (18) and (25) is `h(e, b) = b² sin(π e²/b²) / (2 π e)`.

use crate::error::{each3, positive, Error};
use crate::lanes::{gather, gather3, Lane, LaneMask};
use crate::linalg::cast3;
use crate::linalg::Vec3;
use crate::real::cast;
use crate::real::Real;

/// The Lyapunov terms of the backstepping design (`"barrier"`, `"quadratic"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Lyapunov {
    /// Tan-type barrier (15): the paper's, with full state constraints. The default.
    #[default]
    Barrier,
    /// Quadratic `e²/2`, the barrier's small-error limit: plain adaptive
    /// backstepping, no constraint guarantee.
    Quadratic,
}

/// The constraint set and how its barrier is evaluated: the block's
/// parameters (keys `b1`, `b2`, `lyapunov`, default `"barrier"`, and `barrier_clip`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BarrierParams<T> {
    /// Pose-error bounds `b1 > 0` (m, m, rad): `|e1| < b1`.
    pub b1: Vec3<T>,
    /// Velocity-error bounds `b2 > 0` (m/s, m/s, rad/s): `|e2| < b2`.
    pub b2: Vec3<T>,
    /// Barrier or quadratic Lyapunov terms (an ablation switch).
    #[cfg_attr(feature = "serde", serde(default))]
    pub lyapunov: Lyapunov,
    /// Relative clip `0 < c < 1`: barrier terms are evaluated at
    /// `|e| <= (1 - c) b`, so they stay finite outside the constraint set.
    #[cfg_attr(feature = "serde", serde(rename = "barrier_clip"))]
    pub clip: T,
}

impl<T: Real> BarrierParams<T> {
    /// The paper's bounds `b1 = b2 = 0.5` with the tan-type barrier, clip `1e-3`.
    pub fn paper() -> Self {
        BarrierParams { b1: [T::lit(0.5); 3], b2: [T::lit(0.5); 3], lyapunov: Lyapunov::Barrier, clip: T::lit(1e-3) }
    }

    /// Checks the bounds (`controller.b1`, `controller.b2`) and the clip
    /// (`controller.barrier_clip`).
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.b1", &self.b1, positive)?;
        each3("controller.b2", &self.b2, positive)?;
        let clip = self.clip.to_f64_lossless();
        if !(clip > 0.0 && clip < 1.0) {
            return Err(Error::OutOfRange {
                field: "controller.barrier_clip",
                index: None,
                value: clip,
                allowed: "0 < barrier_clip < 1",
            });
        }
        Ok(())
    }
}

/// The barrier block built from its [`BarrierParams`]: the parameters and
/// `π / b²` per axis, precomputed so a step does no division by `b²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier<T> {
    params: BarrierParams<T>,
    /// `π / b1²` per axis.
    k_b1: Vec3<T>,
    /// `π / b2²` per axis.
    k_b2: Vec3<T>,
}

impl<T: Real> Barrier<T> {
    /// Validates the parameters and precomputes `π / b²`.
    pub fn new(params: BarrierParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let k_of = |b: &Vec3<T>| [T::PI() / (b[0] * b[0]), T::PI() / (b[1] * b[1]), T::PI() / (b[2] * b[2])];
        Ok(Barrier { k_b1: k_of(&params.b1), k_b2: k_of(&params.b2), params })
    }
}

impl<L: Lane> Barrier<L> {
    /// The blocks of the runs `blocks`, one lane each (the lanes past them
    /// repeat the last); the Lyapunov terms are the first run's (the batch
    /// checks that they are shared).
    pub fn gather(like: L, blocks: &[&Barrier<L::Scalar>]) -> Self {
        let n = blocks.len();
        let p = |r: usize| &blocks[r].params;
        Barrier {
            params: BarrierParams {
                b1: gather3(like, n, |r| p(r).b1),
                b2: gather3(like, n, |r| p(r).b2),
                lyapunov: p(0).lyapunov,
                clip: gather(like, n, |r| p(r).clip),
            },
            k_b1: gather3(like, n, |r| blocks[r].k_b1),
            k_b2: gather3(like, n, |r| blocks[r].k_b2),
        }
    }

    /// The parameters the block was built from.
    pub fn params(&self) -> &BarrierParams<L> {
        &self.params
    }

    /// The scales `pi / b1²` and `pi / b2²` per axis, as the terms use them.
    pub fn scales(&self) -> (Vec3<L>, Vec3<L>) {
        (self.k_b1, self.k_b2)
    }

    /// Terms of `h(e1, b1)` on axis `i` (16), at the clipped error; whether
    /// clipping was active.
    #[inline(always)]
    pub fn terms1(&self, i: usize, e: L) -> (BarrierTerms<L>, L::Mask) {
        self.axis_terms(e, self.params.b1[i], self.k_b1[i])
    }

    /// Terms of `h(e2, b2)` on axis `i` (16), at the clipped error.
    #[inline(always)]
    pub fn terms2(&self, i: usize, e: L) -> (BarrierTerms<L>, L::Mask) {
        self.axis_terms(e, self.params.b2[i], self.k_b2[i])
    }

    /// Barrier (or quadratic) terms of one axis, at the clipped error.
    #[inline(always)]
    fn axis_terms(&self, e: L, b: L, k_b: L) -> (BarrierTerms<L>, L::Mask) {
        match self.params.lyapunov {
            Lyapunov::Barrier => {
                let (ec, clipped) = clip(e, b, self.params.clip);
                (terms_scaled(ec, k_b), clipped)
            }
            Lyapunov::Quadratic => (quadratic(e), e.mask(false)),
        }
    }
}

/// `h(e, b) = b² sin(π e² / b²) / (2 π e)`, the stabilising term of (18) and (25).
///
/// Written as `(e/2) · sin(u)/u` with `u = π e² / b²`, which removes the
/// singularity at `e = 0` (where `h → e/2`) without changing any other value.
///
/// ```
/// use omnictrl_core::barrier::h;
/// assert_eq!(h(0.0_f64, 0.5), 0.0);
/// assert!((h(1e-9_f64, 0.5) - 0.5e-9).abs() < 1e-24);
/// ```
#[inline(always)]
pub fn h<T: Real>(e: T, b: T) -> T {
    let u = T::PI() * e * e / (b * b);
    T::lit(0.5) * e * sinc(u)
}

/// `sin(u)/u`, with its limit 1 at `u = 0` (series below the cut-off).
#[inline(always)]
pub fn sinc<T: Real>(u: T) -> T {
    if u.abs() < T::sinc_cutoff() {
        T::one() - u * u / T::lit(6.0)
    } else {
        u.sin() / u
    }
}

/// `lambda = e / cos²(π e² / (2 b²))` (16).
#[inline(always)]
pub fn lambda<T: Real>(e: T, b: T) -> T {
    let c = cos2(e, b);
    e / c
}

/// `cos²(π e² / (2 b²))`: the factor of (16), also used by the non-singular
/// cross term that replaces the paper's `lambda1 / lambda2` (see `controller`).
#[inline(always)]
pub fn cos2<T: Real>(e: T, b: T) -> T {
    let c = (T::FRAC_PI_2() * e * e / (b * b)).cos();
    c * c
}

/// Every barrier quantity of one axis from a single `sin_cos` evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierTerms<T> {
    /// `h(e, b)` of (18)/(25).
    pub h: T,
    /// `lambda(e, b)` of (16).
    pub lambda: T,
    /// `cos²(π e² / (2 b²))`.
    pub cos2: T,
    /// `dh/de = cos(u) - sin(u)/(2u)`, `u = π e²/b²` (1/2 at e = 0); used by
    /// the exact-derivative reference surface.
    pub dh: T,
}

/// [`h`], [`lambda`] and [`cos2`] at once. With `u = π e²/b²`, all three
/// follow from `(sin, cos)(u/2)`: `cos2 = cos²`, `sin(u)/u = 2 sin cos / u`.
#[inline(always)]
pub fn terms<T: Real>(e: T, b: T) -> BarrierTerms<T> {
    terms_scaled(e, T::PI() / (b * b))
}

/// [`terms`] with the bound given as `k = π / b²` (precomputed once by the
/// controller, so a step does no division by `b²`), on any lanes.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn terms_scaled<L: Lane>(e: L, k: L) -> BarrierTerms<L> {
    let (one, half, two) = (e.lit(1.0), e.lit(0.5), e.lit(2.0));
    let u = k * e * e; // u = π e² / b²
    let (s, c) = (half * u).sin_cos();
    let cos2 = c * c;
    let small = u.abs().lt(e.splat(L::Scalar::sinc_cutoff()));
    // sin(u)/u: its series below the cut-off, 2 sin(u/2) cos(u/2) / u above.
    let sinc = if small.all() {
        one - u * u / e.lit(6.0)
    } else if !small.any() {
        two * s * c / u
    } else {
        L::select(small, one - u * u / e.lit(6.0), two * s * c / u)
    };
    BarrierTerms {
        h: half * e * sinc, // (18)/(25) b² sin(π e²/b²) / (2 π e)
        lambda: e / cos2,   // (16)
        cos2,
        dh: two * cos2 - one - half * sinc, // cos(u) - sin(u)/(2u)
    }
}

/// The terms of a quadratic Lyapunov function `e²/2` written in the same
/// form: `h = e/2`, `lambda = e`, `cos2 = 1` — the tan-type barrier's
/// small-error limit, i.e. plain adaptive backstepping with the same gains.
#[inline(always)]
pub fn quadratic<L: Lane>(e: L) -> BarrierTerms<L> {
    BarrierTerms { h: e.lit(0.5) * e, lambda: e, cos2: e.lit(1.0), dh: e.lit(0.5) }
}

/// Barrier margin `b - |e|`: positive inside the constraint set.
#[inline(always)]
pub fn margin<L: Lane>(e: L, b: L) -> L {
    b - e.abs()
}

/// Limits `e` to `[-(1 - clip) b, (1 - clip) b]`.
///
/// The barrier is undefined for `|e| >= b` (15). A controller that is fed
/// such a state (noise, a bad initial condition, a disturbance beyond the
/// design assumptions) evaluates its barrier terms at the clipped error, so
/// that `lambda` and `h` stay finite: `|lambda| <= lambda((1 - clip) b, b)`.
/// Returns the clipped value and whether clipping was active.
#[inline(always)]
pub fn clip<L: Lane>(e: L, b: L, clip: L) -> (L, L::Mask) {
    let lim = (e.lit(1.0) - clip) * b;
    let above = e.gt(lim);
    let below = e.lt(-lim);
    (L::select(above, lim, L::select(below, -lim, e)), above | below)
}

impl<T: Real> BarrierParams<T> {
    /// The same bounds in another float type.
    pub fn cast<U: Real>(&self) -> BarrierParams<U> {
        BarrierParams { b1: cast3(&self.b1), b2: cast3(&self.b2), lyapunov: self.lyapunov, clip: cast(self.clip) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn h_direct(e: f64, b: f64) -> f64 {
        b * b * (core::f64::consts::PI * e * e / (b * b)).sin() / (2.0 * core::f64::consts::PI * e)
    }

    #[test]
    fn h_near_zero_is_e_over_two() {
        for e in [1e-12f64, -1e-9, 1e-6, 3e-4] {
            assert!((h(e, 0.5) - e / 2.0).abs() <= 1e-6 * e.abs(), "e = {e}");
        }
        assert_eq!(h(0.0, 0.5), 0.0);
    }

    #[test]
    fn h_agrees_with_the_paper_formula_away_from_zero() {
        for e in [0.01f64, 0.1, -0.3, 0.49, 0.4999] {
            assert!((h(e, 0.5) - h_direct(e, 0.5)).abs() < 1e-15, "e = {e}");
        }
    }

    #[test]
    fn h_is_continuous_across_the_series_cutoff() {
        let cut = <f64 as Real>::sinc_cutoff();
        let lo = sinc(cut * (1.0 - 1e-12));
        let hi = sinc(cut * (1.0 + 1e-12));
        assert!((lo - hi).abs() < 1e-15, "{lo} vs {hi}");
        let cut = <f32 as Real>::sinc_cutoff();
        assert!((sinc(cut * 0.9999) - sinc(cut * 1.0001)).abs() < 1e-6);
    }

    #[test]
    fn h_near_the_bound() {
        // At |e| = b, sin(pi) = 0: h vanishes at the bound.
        assert!(h(0.5f64, 0.5).abs() < 1e-16);
        assert!(h(0.4999, 0.5) > 0.0);
    }

    #[test]
    fn lambda_grows_without_bound_near_b() {
        let l1 = lambda(0.49f64, 0.5);
        let l2 = lambda(0.4999, 0.5);
        let l3 = lambda(0.499999, 0.5);
        assert!(l1 < l2 && l2 < l3);
        assert!(l3 > 1e5);
        assert!((lambda(1e-3f64, 0.5) - 1e-3).abs() < 1e-8);
    }

    #[test]
    fn clipped_lambda_is_bounded() {
        let (e, active) = clip(0.7f64, 0.5, 1e-3);
        assert!(active);
        assert!(lambda(e, 0.5).is_finite());
        let (e, active) = clip(0.2, 0.5, 1e-3);
        assert!(!active && e == 0.2);
    }

    #[test]
    fn combined_terms_match_the_single_functions() {
        for e in [0.0f64, 1e-7, -0.003, 0.1, -0.25, 0.4, 0.4999] {
            let t = terms(e, 0.5);
            assert!((t.h - h(e, 0.5)).abs() <= 1e-15 * e.abs().max(1e-300));
            assert!((t.lambda - lambda(e, 0.5)).abs() <= 1e-12 * lambda(e, 0.5).abs().max(1e-300));
            assert!((t.cos2 - cos2(e, 0.5)).abs() <= 1e-15);
        }
    }

    #[test]
    fn dh_matches_a_central_difference() {
        for e in [0.0f64, 1e-3, 0.1, -0.3, 0.45] {
            let step = 1e-6;
            let fd = (h(e + step, 0.5) - h(e - step, 0.5)) / (2.0 * step);
            assert!((terms(e, 0.5).dh - fd).abs() < 1e-8, "e = {e}");
        }
        assert_eq!(quadratic(0.3f64).lambda, 0.3);
    }

    #[test]
    fn works_in_f32() {
        assert_eq!(h(0.0f32, 0.5), 0.0);
        assert!((h(1e-3f32, 0.5) - 5e-4).abs() < 1e-9);
        assert!((lambda(0.25f32, 0.5) - lambda(0.25f64, 0.5) as f32).abs() < 1e-5);
    }

    proptest! {
        #[test]
        fn h_is_odd_and_bounded(e in -0.5f64..0.5, b in 0.01f64..10.0) {
            let e = e * b * 2.0;
            prop_assume!(e.abs() < b);
            prop_assert!((h(e, b) + h(-e, b)).abs() < 1e-15);
            // |h| <= |e|/2: sin(u)/u <= 1.
            prop_assert!(h(e, b).abs() <= e.abs() / 2.0 + 1e-15);
            // h has the sign of e (sin(u) >= 0 for u in [0, pi]).
            prop_assert!(h(e, b) * e >= 0.0);
        }

        #[test]
        fn lambda_has_the_sign_of_e_and_exceeds_it(e in -0.999f64..0.999, b in 0.01f64..10.0) {
            let e = e * b;
            let l = lambda(e, b);
            prop_assert!(l.is_finite());
            prop_assert!(l * e >= 0.0);
            prop_assert!(l.abs() >= e.abs());
        }
    }
}
