//! Reference trajectories with analytic derivatives, and disturbances.

use crate::controller::RefPoint;
use crate::error::{finite, Error};
use crate::linalg::Vec3;
use crate::real::Real;

/// Anything that gives `q_r(t)` and `q_r'(t)`.
pub trait Trajectory<T> {
    /// The reference at time `t` (s).
    fn eval(&self, t: T) -> RefPoint<T>;
}

/// Anything that gives an additive acceleration disturbance `d(t)` (eq. 5),
/// in m/s², m/s², rad/s² (body frame).
pub trait Disturbance<T> {
    /// The disturbance at time `t` (s).
    fn eval(&self, t: T) -> Vec3<T>;
}

/// Per-axis sinusoid with a linear term, `a sin(w t + phi) + o + rate t`;
/// the paper's reference `(1.5 sin 0.1t, sin 0.2t, sin 0.1t)` is one
/// instance, a circle with tangent heading another (heading = rate t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoid<T> {
    /// Amplitude per axis (m, m, rad).
    pub amplitude: Vec3<T>,
    /// Angular frequency per axis, rad/s.
    pub omega: Vec3<T>,
    /// Phase per axis, rad.
    pub phase: Vec3<T>,
    /// Offset per axis (m, m, rad).
    pub offset: Vec3<T>,
    /// Linear rate per axis (m/s, m/s, rad/s).
    pub rate: Vec3<T>,
}

impl<T: Real> Sinusoid<T> {
    /// The paper's reference trajectory.
    pub fn paper() -> Self {
        Sinusoid {
            amplitude: [T::lit(1.5), T::one(), T::one()],
            omega: [T::lit(0.1), T::lit(0.2), T::lit(0.1)],
            phase: [T::zero(); 3],
            offset: [T::zero(); 3],
            rate: [T::zero(); 3],
        }
    }
}

impl<T: Real> Trajectory<T> for Sinusoid<T> {
    #[inline(always)]
    fn eval(&self, t: T) -> RefPoint<T> {
        let mut r = RefPoint::default();
        let mut args = [0.0_f64; 3];
        let mut sin_cos = [(T::zero(), T::one()); 3];
        for i in 0..3 {
            let arg = self.omega[i] * t + self.phase[i];
            // An axis whose argument is an earlier axis's, bit for bit (the
            // paper's x and theta), shares its sine and cosine.
            let bits = arg.to_f64_lossless();
            let (s, c) = match (0..i).find(|&j| args[j].to_bits() == bits.to_bits()) {
                Some(j) => sin_cos[j],
                None => arg.sin_cos_fast(),
            };
            (args[i], sin_cos[i]) = (bits, (s, c));
            r.q[i] = self.amplitude[i] * s + self.offset[i] + self.rate[i] * t;
            r.dq[i] = self.amplitude[i] * self.omega[i] * c + self.rate[i];
            r.ddq[i] = -self.amplitude[i] * self.omega[i] * self.omega[i] * s;
        }
        r
    }
}

/// A C¹ (or smoother) piecewise-cubic reference over breakpoints
/// `t_0 < … < t_M`: on segment j, with `s = t - t_j`,
/// `q_r = c0 + c1 s + c2 s² + c3 s³` per axis. Before `t_0` and after
/// `t_M` the pose holds its end value with `q_r' = 0`.
///
/// Borrows its tables, so it can live on a microcontroller's flash.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiecewiseCubic<'a, T> {
    breaks: &'a [T],
    coeffs: &'a [[[T; 4]; 3]],
}

impl<'a, T: Real> PiecewiseCubic<'a, T> {
    /// Checks `breaks` strictly increasing and finite, one coefficient block
    /// per segment (`coeffs.len() == breaks.len() - 1 >= 1`), all finite.
    pub fn new(breaks: &'a [T], coeffs: &'a [[[T; 4]; 3]]) -> Result<Self, Error> {
        if breaks.len() < 2 {
            return Err(Error::OutOfRange {
                field: "reference.breaks",
                index: None,
                value: breaks.len() as f64,
                allowed: "at least 2 breakpoints",
            });
        }
        for (j, w) in breaks.windows(2).enumerate() {
            finite("reference.breaks", Some(j), w[0].to_f64_lossless())?;
            finite("reference.breaks", Some(j + 1), w[1].to_f64_lossless())?;
            if !(w[1] > w[0]) {
                return Err(Error::OutOfRange {
                    field: "reference.breaks",
                    index: Some(j + 1),
                    value: w[1].to_f64_lossless(),
                    allowed: "strictly increasing",
                });
            }
        }
        if coeffs.len() + 1 != breaks.len() {
            return Err(Error::OutOfRange {
                field: "reference.coeffs",
                index: None,
                value: coeffs.len() as f64,
                allowed: "one block per segment (len(breaks) - 1)",
            });
        }
        for (j, block) in coeffs.iter().enumerate() {
            for axis in block {
                for &c in axis {
                    finite("reference.coeffs", Some(j), c.to_f64_lossless())?;
                }
            }
        }
        Ok(PiecewiseCubic { breaks, coeffs })
    }

    fn eval_segment(&self, j: usize, s: T) -> RefPoint<T> {
        let mut r = RefPoint::default();
        let two = T::lit(2.0);
        let three = T::lit(3.0);
        for (i, c) in self.coeffs[j].iter().enumerate() {
            r.q[i] = c[0] + s * (c[1] + s * (c[2] + s * c[3]));
            r.dq[i] = c[1] + s * (two * c[2] + s * three * c[3]);
            r.ddq[i] = two * c[2] + T::lit(6.0) * c[3] * s;
        }
        r
    }
}

impl<T: Real> Trajectory<T> for PiecewiseCubic<'_, T> {
    fn eval(&self, t: T) -> RefPoint<T> {
        let n = self.coeffs.len();
        let first = self.breaks[0];
        let last = self.breaks[n];
        if !(t > first) {
            return RefPoint { q: self.eval_segment(0, T::zero()).q, ..RefPoint::default() };
        }
        if t >= last {
            return RefPoint { q: self.eval_segment(n - 1, last - self.breaks[n - 1]).q, ..RefPoint::default() };
        }
        // Segment j with breaks[j] <= t < breaks[j + 1].
        let j = self.breaks.partition_point(|&b| b <= t).saturating_sub(1).min(n - 1);
        self.eval_segment(j, t - self.breaks[j])
    }
}

/// Any of the built-in reference types.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference<'a, T> {
    /// Sinusoids with linear terms (paper, circle, lemniscate).
    Sinusoid(Sinusoid<T>),
    /// A piecewise cubic (waypoint splines).
    Spline(PiecewiseCubic<'a, T>),
}

impl<T: Real> Trajectory<T> for Reference<'_, T> {
    #[inline(always)]
    fn eval(&self, t: T) -> RefPoint<T> {
        match self {
            Reference::Sinusoid(s) => s.eval(t),
            Reference::Spline(s) => s.eval(t),
        }
    }
}

/// Per-axis sinusoid plus bias: `a sin(w t + phi) + bias`. The paper's
/// disturbance is `0.01 (sin t, sin 2t, sin 3t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinusoidDisturbance<T> {
    /// Amplitude per axis.
    pub amplitude: Vec3<T>,
    /// Angular frequency per axis, rad/s.
    pub omega: Vec3<T>,
    /// Phase per axis, rad.
    pub phase: Vec3<T>,
    /// Constant bias per axis.
    pub bias: Vec3<T>,
}

impl<T: Real> SinusoidDisturbance<T> {
    /// The paper's disturbance.
    pub fn paper() -> Self {
        SinusoidDisturbance {
            amplitude: [T::lit(0.01); 3],
            omega: [T::one(), T::lit(2.0), T::lit(3.0)],
            phase: [T::zero(); 3],
            bias: [T::zero(); 3],
        }
    }

    /// No disturbance.
    pub fn none() -> Self {
        SinusoidDisturbance {
            amplitude: [T::zero(); 3],
            omega: [T::zero(); 3],
            phase: [T::zero(); 3],
            bias: [T::zero(); 3],
        }
    }
}

impl<T: Real> Disturbance<T> for SinusoidDisturbance<T> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let mut d = [T::zero(); 3];
        for i in 0..3 {
            d[i] = self.amplitude[i] * (self.omega[i] * t + self.phase[i]).sin() + self.bias[i];
        }
        d
    }
}

/// A sum of up to `K` per-axis sinusoids and one bias:
/// `d(t) = sum_k a_k sin(w_k t + phi_k) + bias` (element-wise), stored
/// inline (no heap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinusoidSum<T, const K: usize = 8> {
    terms: [SinusoidDisturbance<T>; K],
    n: usize,
    bias: Vec3<T>,
}

impl<T: Real, const K: usize> SinusoidSum<T, K> {
    /// The sum of `1..=K` sinusoids (their own biases are ignored) and `bias`.
    pub fn new(amplitude: &[Vec3<T>], omega: &[Vec3<T>], phase: &[Vec3<T>], bias: Vec3<T>) -> Result<Self, Error> {
        let n = amplitude.len();
        if n == 0 || n > K {
            return Err(Error::OutOfRange {
                field: "disturbance.amplitude",
                index: None,
                value: n as f64,
                allowed: "1 to 8 sinusoids (rows)",
            });
        }
        for (field, rows) in [("disturbance.omega", omega), ("disturbance.phase", phase)] {
            if rows.len() != n {
                return Err(Error::OutOfRange {
                    field,
                    index: None,
                    value: rows.len() as f64,
                    allowed: "as many rows as disturbance.amplitude",
                });
            }
        }
        for (field, rows) in
            [("disturbance.amplitude", amplitude), ("disturbance.omega", omega), ("disturbance.phase", phase)]
        {
            for (k, row) in rows.iter().enumerate() {
                for &x in row {
                    finite(field, Some(k), x.to_f64_lossless())?;
                }
            }
        }
        for &x in &bias {
            finite("disturbance.bias", None, x.to_f64_lossless())?;
        }
        let mut terms = [SinusoidDisturbance::none(); K];
        for (k, term) in terms.iter_mut().enumerate().take(n) {
            *term =
                SinusoidDisturbance { amplitude: amplitude[k], omega: omega[k], phase: phase[k], bias: [T::zero(); 3] };
        }
        Ok(SinusoidSum { terms, n, bias })
    }

    /// One sinusoid per axis: the paper's form.
    pub fn single(d: SinusoidDisturbance<T>) -> Self {
        let mut terms = [SinusoidDisturbance::none(); K];
        if let Some(first) = terms.first_mut() {
            *first = SinusoidDisturbance { bias: [T::zero(); 3], ..d };
        }
        SinusoidSum { terms, n: K.min(1), bias: d.bias }
    }
}

impl<T: Real, const K: usize> Disturbance<T> for SinusoidSum<T, K> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let mut d = self.bias;
        for term in self.terms.iter().take(self.n) {
            for i in 0..3 {
                d[i] = d[i] + term.amplitude[i] * (term.omega[i] * t + term.phase[i]).sin();
                // sum_k a_k sin(w_k t + phi_k)
            }
        }
        d
    }
}

/// The sum of two disturbances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sum<A, B>(pub A, pub B);

impl<T: Real, A: Disturbance<T>, B: Disturbance<T>> Disturbance<T> for Sum<A, B> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let (a, b) = (self.0.eval(t), self.1.eval(t));
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
}

impl<T: Real, D: Disturbance<T>> Disturbance<T> for Option<D> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        match self {
            Some(d) => d.eval(t),
            None => [T::zero(); 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_segments_and_ends() {
        // Two segments: q = t on [0, 1], q = 1 + 2 (t - 1) on [1, 2] (axis 0 only).
        let breaks = [0.0, 1.0, 2.0];
        let z = [0.0; 4];
        let coeffs = [[[0.0, 1.0, 0.0, 0.0], z, z], [[1.0, 2.0, 0.0, 0.0], z, z]];
        let s = PiecewiseCubic::new(&breaks, &coeffs).unwrap();
        assert_eq!(s.eval(0.5).q[0], 0.5);
        assert_eq!(s.eval(0.5).dq[0], 1.0);
        assert_eq!(s.eval(1.5).q[0], 2.0);
        assert_eq!(s.eval(1.5).dq[0], 2.0);
        assert_eq!(s.eval(1.0).q[0], 1.0);
        assert_eq!(s.eval(-1.0).q[0], 0.0);
        assert_eq!(s.eval(-1.0).dq[0], 0.0);
        assert_eq!(s.eval(5.0).q[0], 3.0);
        assert_eq!(s.eval(5.0).dq[0], 0.0);
        assert_eq!(PiecewiseCubic::new(&[0.0, 0.0], &coeffs[..1]).unwrap_err().field(), "reference.breaks");
        assert_eq!(PiecewiseCubic::new(&breaks, &coeffs[..1]).unwrap_err().field(), "reference.coeffs");
    }

    #[test]
    fn sinusoid_sum_adds_its_terms() {
        let a = [[1.0, 0.0, 2.0], [0.5, 1.0, 0.0]];
        let w = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]];
        let p = [[0.0, 0.1, 0.2], [0.3, 0.4, 0.5]];
        let d = SinusoidSum::<f64, 8>::new(&a, &w, &p, [0.1, 0.2, 0.3]).unwrap();
        let t = 0.7;
        let got = d.eval(t);
        for i in 0..3 {
            let want = 0.1 * (i as f64 + 1.0)
                + a[0][i] * (w[0][i] * t + p[0][i]).sin()
                + a[1][i] * (w[1][i] * t + p[1][i]).sin();
            assert!((got[i] - want).abs() < 1e-15);
        }
        // One term is the paper's single sinusoid, bit for bit.
        let paper = SinusoidDisturbance::<f64>::paper();
        let single = SinusoidSum::<f64, 8>::single(paper);
        assert_eq!(single.eval(1.3), paper.eval(1.3));
        let err = SinusoidSum::<f64, 8>::new(&a, &w[..1], &p, [0.0; 3]).unwrap_err();
        assert_eq!(err.field(), "disturbance.omega");
        assert_eq!(SinusoidSum::<f64, 1>::new(&a, &w, &p, [0.0; 3]).unwrap_err().field(), "disturbance.amplitude");
        assert_eq!(SinusoidSum::<f64, 8>::new(&[], &[], &[], [0.0; 3]).unwrap_err().field(), "disturbance.amplitude");
    }

    #[test]
    fn derivative_matches_central_difference() {
        let r = Sinusoid::<f64> {
            amplitude: [1.5, 1.0, 0.3],
            omega: [0.1, 0.2, 2.0],
            phase: [0.0, 1.0, -0.5],
            offset: [0.2, 0.0, 1.0],
            rate: [0.0, 0.1, -0.3],
        };
        let h = 1e-5;
        for t in [0.0, 1.3, 17.0] {
            let (a, b, c) = (r.eval(t - h), r.eval(t + h), r.eval(t));
            for i in 0..3 {
                assert!(((b.q[i] - a.q[i]) / (2.0 * h) - c.dq[i]).abs() < 1e-8);
                assert!(((b.dq[i] - a.dq[i]) / (2.0 * h) - c.ddq[i]).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn paper_reference_at_zero() {
        let r = Sinusoid::<f64>::paper().eval(0.0);
        assert_eq!(r.q, [0.0; 3]);
        assert!((r.dq[0] - 0.15).abs() < 1e-15 && (r.dq[1] - 0.2).abs() < 1e-15);
    }
}
