//! Levant's second-order sliding-mode differentiator, eq. (24): the dynamic
//! surface that estimates the derivative of the virtual control `alpha`.
//!
//! ```text
//! xi1' = -r1 |xi1 - alpha|^(1/2) sign(xi1 - alpha) + xi2
//! xi2' = -r2 sign(xi1 - alpha)
//! ```
//! `xi1'` itself (the right-hand side, not a finite difference) is the
//! estimate of `alpha'` used in the torque law (25).

use crate::lanes::{sign0, Lane};
use crate::linalg::Vec3;
use crate::real::Real;

/// Gains of the differentiator (fixed after construction). Its state is the
/// dynamic surface's [`SurfaceState`]: `xi1` tracks `alpha`, `xi2` the
/// integral of the switching term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levant<T> {
    /// Gain of the square-root term, in sqrt(units of alpha)/s.
    pub r1: T,
    /// Gain of the switching term, in units of alpha per s².
    /// Must exceed the Lipschitz constant of `alpha'` for exact convergence.
    pub r2: T,
}

impl<L: Lane> Levant<L> {
    /// Right-hand side of (24): returns `(xi1', xi2')`.
    #[inline(always)]
    pub fn derivatives(&self, s: &SurfaceState<L>, alpha: &Vec3<L>) -> (Vec3<L>, Vec3<L>) {
        let mut d1 = [alpha[0]; 3];
        let mut d2 = [alpha[0]; 3];
        for i in 0..3 {
            let z = s.xi1[i] - alpha[i];
            let sg = sign0(z);
            d1[i] = -self.r1 * z.abs().sqrt() * sg + s.xi2[i]; // (24) xi1'
            d2[i] = -self.r2 * sg; // (24) xi2'
        }
        (d1, d2)
    }

    /// Forward-Euler update of the state over `dt` with the derivatives
    /// already evaluated at the start of the step.
    #[inline(always)]
    pub fn advance(s: &mut SurfaceState<L>, d1: &Vec3<L>, d2: &Vec3<L>, dt: L) {
        for i in 0..3 {
            s.xi1[i] = s.xi1[i] + dt * d1[i];
            s.xi2[i] = s.xi2[i] + dt * d2[i];
        }
    }
}

/// The surface's state: `xi1` follows `alpha` (Levant's `xi1`, the
/// first-order filter's `alpha_f`), `xi2` is Levant's integral of the
/// switching term (zero for the other surfaces).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SurfaceState<T> {
    /// `xi1`, the filtered copy of alpha.
    pub xi1: Vec3<T>,
    /// `xi2`, the integral of the switching term of (24).
    pub xi2: Vec3<T>,
}

impl<T: Real> SurfaceState<T> {
    /// Starts at `xi1 = alpha(0)`, `xi2 = 0`, so no transient is injected.
    pub fn new(alpha0: &Vec3<T>) -> Self {
        SurfaceState { xi1: *alpha0, xi2: [T::zero(); 3] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_of_zero_is_zero() {
        let lev = Levant { r1: 1.1, r2: 1.1 };
        let s = SurfaceState::new(&[0.3, -0.2, 0.0]);
        let (d1, d2) = lev.derivatives(&s, &[0.3, -0.2, 0.0]);
        assert_eq!(d1, [0.0; 3]);
        assert_eq!(d2, [0.0; 3]);
    }

    #[test]
    fn converges_to_the_derivative_of_a_smooth_signal() {
        // alpha(t) = sin(0.5 t): alpha'' is bounded by 0.25 < r2.
        let lev = Levant { r1: 1.5, r2: 1.1 };
        let dt = 1e-4;
        let mut s = SurfaceState::new(&[0.0; 3]);
        let mut worst_late = 0.0f64;
        for k in 0..200_000 {
            let t = k as f64 * dt;
            let a = (0.5 * t).sin();
            let (d1, d2) = lev.derivatives(&s, &[a, 2.0 * a, -a]);
            if t > 10.0 {
                let da = 0.5 * (0.5 * t).cos();
                worst_late = worst_late.max((d1[0] - da).abs()).max((d1[1] - 2.0 * da).abs()).max((d1[2] + da).abs());
            }
            Levant::advance(&mut s, &d1, &d2, dt);
        }
        assert!(worst_late < 0.02, "late error {worst_late}");
    }

    #[test]
    fn works_in_f32() {
        let lev = Levant { r1: 1.1f32, r2: 1.1 };
        let s = SurfaceState::new(&[0.0f32; 3]);
        let (d1, d2) = lev.derivatives(&s, &[0.25, 0.0, -0.25]);
        assert!((d1[0] - 0.55).abs() < 1e-6 && d2[0] == 1.1 && d2[2] == -1.1);
    }
}
