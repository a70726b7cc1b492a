//! The scalar type the core is generic over (`f32` or `f64`).

use num_traits::{Float, FloatConst};

/// A real scalar: `f32` on a microcontroller, `f64` on a workstation.
///
/// Everything in the core is written once against this trait. Constants are
/// written as `T::lit(0.5)`; for `f32` they are rounded once, at the call.
pub trait Real: Float + FloatConst + Default + core::fmt::Debug + Send + Sync + 'static {
    /// Converts an `f64` literal or parameter to this type (rounding for `f32`).
    fn lit(x: f64) -> Self;
    /// Converts this value to `f64` (exact for both `f32` and `f64`).
    fn to_f64_lossless(self) -> f64;
    /// Smallest `u` for which `sin(u)/u` is evaluated directly; below it the
    /// series `1 - u^2/6` is used. Chosen so the series is exact to rounding.
    fn sinc_cutoff() -> Self;
    /// `(sin x, cos x)` in one evaluation (one range reduction), from the
    /// portable `libm`: measured faster than two calls to the platform's
    /// `sin` and `cos`, and identical on every target.
    fn sin_cos_fast(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64_lossless(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sinc_cutoff() -> Self {
        1e-4
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        libm::sincos(self)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64_lossless(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn sinc_cutoff() -> Self {
        1e-2
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        libm::sincosf(self)
    }
}

pub use crate::lanes::sign0;
use crate::lanes::{Lane, LaneMask};

/// Largest `|delta|` (rad) for which [`sin_cos_shifted`] uses its series:
/// the first neglected terms, `delta^9 / 9!` and `delta^10 / 10!`, are below
/// 1e-23 there, far under the rounding of `f64`.
pub const SMALL_ANGLE: f64 = 1e-2;

/// `(sin, cos)(theta + delta)` from `(sin, cos)(theta)` by the addition
/// theorem, with `(sin, cos)(delta)` from their Taylor series when `delta`
/// is small (an RK4 stage moves the heading by `h * omega`, micro-radians at
/// the paper's step), and from [`Real::sin_cos_fast`] otherwise.
///
/// ```
/// use omnictrl_core::real::sin_cos_shifted;
/// let (s, c) = sin_cos_shifted(0.3_f64.sin(), 0.3_f64.cos(), 1e-3);
/// assert!((s - 0.301_f64.sin()).abs() < 1e-16 && (c - 0.301_f64.cos()).abs() < 1e-16);
/// ```
///
/// Written over lanes: on a vector of them, the lanes whose `delta` is
/// small take the series and the others the sine and cosine.
#[inline(always)]
pub fn sin_cos_shifted<L: Lane>(s0: L, c0: L, delta: L) -> (L, L) {
    let small = delta.abs().le(delta.lit(SMALL_ANGLE));
    let (sd, cd) = if small.all() {
        small_angle(delta)
    } else if !small.any() {
        delta.sin_cos()
    } else {
        let (a, b) = (small_angle(delta), delta.sin_cos());
        (L::select(small, a.0, b.0), L::select(small, a.1, b.1))
    };
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// `(sin d, cos d)` from their Taylor series (`|d| <= SMALL_ANGLE`).
#[inline(always)]
fn small_angle<L: Lane>(delta: L) -> (L, L) {
    let d2 = delta * delta;
    let one = delta.lit(1.0);
    let l = |x: f64| delta.lit(x);
    // sin d = d (1 - d²/6 (1 - d²/20 (1 - d²/42))), cos d = 1 - d²/2 (1 - d²/12 (1 - d²/30 (1 - d²/56)))
    let sd = delta * (one - d2 / l(6.0) * (one - d2 / l(20.0) * (one - d2 / l(42.0))));
    let cd = one - d2 / l(2.0) * (one - d2 / l(12.0) * (one - d2 / l(30.0) * (one - d2 / l(56.0))));
    (sd, cd)
}

/// `x` in another float type (rounded to nearest for `f64` to `f32`).
#[inline(always)]
pub fn cast<T: Real, U: Real>(x: T) -> U {
    U::lit(x.to_f64_lossless())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifted_sin_cos_matches_direct_evaluation() {
        for &theta in &[0.0, 0.3, -2.0, 3.1, 6.0] {
            let (s0, c0) = f64::sin_cos(theta);
            for &d in &[0.0, 1e-9, -1e-6, 1e-3, -0.0099, 0.01, 0.02, -0.5, 2.0] {
                let (s, c) = sin_cos_shifted(s0, c0, d);
                let (se, ce) = f64::sin_cos(theta + d);
                assert!((s - se).abs() < 1e-15 && (c - ce).abs() < 1e-15, "theta {theta} delta {d}");
            }
        }
        let (s, c) = sin_cos_shifted(0.3_f32.sin(), 0.3_f32.cos(), 1e-3_f32);
        assert!((s - 0.301_f32.sin()).abs() < 1e-6 && (c - 0.301_f32.cos()).abs() < 1e-6);
    }
}
