//! Lanes: the arithmetic the equations are written in, so that one
//! transcription of a block runs on one robot (`f32`, `f64`) or on several
//! robots at once (a SIMD vector of them, `simd` feature).
//!
//! A [`Lane`] value holds one number per robot. Arithmetic is element-wise
//! and IEEE-exact (no fused multiply-add), so every lane computes bit for
//! bit what the scalar type computes from the same inputs; only the
//! transcendental functions of a vector type ([`Lane::sin_cos`],
//! [`Lane::exp`]) are polynomial kernels instead of `libm`, within the
//! error their module states.
//!
//! Branches are written as selects: a comparison gives a [`LaneMask`] and
//! [`Lane::select`] picks per lane; where one side is costly, the caller
//! tests the mask's [`LaneMask::all`] or [`LaneMask::any`] and computes only
//! the sides some lane needs.
//!
//! Code on lanes that should compile to vector instructions must be
//! functions (`#[inline(always)]`), not closures: a closure is compiled
//! without the instruction set's features the code around it runs with.

use core::fmt::Debug;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use crate::real::Real;

#[cfg(feature = "simd")]
pub mod kernels;
#[cfg(feature = "simd")]
pub mod simd;

/// One truth value per lane.
pub trait LaneMask: Copy + Debug + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Whether any lane is true.
    fn any(self) -> bool;
    /// Whether every lane is true.
    fn all(self) -> bool;
    /// Lane `i` (false past the width).
    fn lane(self, i: usize) -> bool;
}

impl LaneMask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        i == 0 && self
    }
}

/// One number per lane (robot): `f32` and `f64` are one lane wide.
///
/// Constants are made from a value already at hand (`e.lit(0.5)`): a SIMD
/// vector carries the proof that its instructions exist, and a constant
/// made from it carries the same.
pub trait Lane:
    Copy + Debug + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// The number type of one lane.
    type Scalar: Real;
    /// One truth value per lane.
    type Mask: LaneMask;
    /// Number of lanes.
    const WIDTH: usize;

    /// Every lane `x`.
    fn splat(self, x: Self::Scalar) -> Self;
    /// Every lane the literal `x` (rounded once for `f32`).
    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        self.splat(<Self::Scalar as Real>::lit(x))
    }
    /// Lane `i` is `f(i)`, for `i` below the width.
    #[allow(clippy::wrong_self_convention)] // `self` is only the instruction set's token
    fn from_fn(self, f: impl FnMut(usize) -> Self::Scalar) -> Self;
    /// Lane `i` (NaN past the width).
    fn lane(self, i: usize) -> Self::Scalar;
    /// Every lane `b`.
    fn mask(self, b: bool) -> Self::Mask;

    /// `|x|`.
    fn abs(self) -> Self;
    /// `sqrt(x)` (correctly rounded, as IEEE 754 requires).
    fn sqrt(self) -> Self;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// `exp(x)`.
    fn exp(self) -> Self;

    /// `self < o`, false when either is NaN.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o`, false when either is NaN.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o`, false when either is NaN.
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        o.lt(self)
    }
    /// `self >= o`, false when either is NaN.
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        o.le(self)
    }
    /// Per lane `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;

    /// Whether the lane is finite (not NaN, not infinite).
    #[inline(always)]
    fn is_finite(self) -> Self::Mask {
        #[allow(clippy::eq_op)] // x - x is 0 exactly when x is finite
        let z = self - self;
        z.le(z.lit(0.0)) & z.ge(z.lit(0.0))
    }
    /// `f64::max` per lane: the larger, and the other operand when one is NaN.
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self::select(self.lt(o) | !self.le(self), o, self)
    }
    /// `f64::min` per lane: the smaller, and the other operand when one is NaN.
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::select(o.lt(self) | !self.le(self), o, self)
    }
}

/// Every scalar is one lane: `f32` and `f64` (any [`Real`]) are [`Lane`]s
/// of width 1 whose masks are `bool`, so a block written once against
/// [`Lane`] is the scalar block when it runs on `T: Real`. The methods are
/// the scalar operations themselves (`libm`'s `sin_cos`, the platform's
/// `exp`), so the scalar controller computes what it computed before.
///
/// A generic function with the bound `T: Real` reaches these methods only
/// through the trait (`Lane::select(m, a, b)`); its own `x.abs()` stay
/// [`num_traits::Float`]'s, so no call is ambiguous.
impl<T: Real> Lane for T {
    type Scalar = T;
    type Mask = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(self, x: T) -> Self {
        x
    }
    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        T::lit(x)
    }
    #[inline(always)]
    fn from_fn(self, mut f: impl FnMut(usize) -> T) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> T {
        if i == 0 {
            self
        } else {
            T::nan()
        }
    }
    #[inline(always)]
    fn mask(self, b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn abs(self) -> Self {
        num_traits::Float::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        num_traits::Float::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        Real::sin_cos_fast(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        num_traits::Float::exp(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        num_traits::Float::is_finite(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        num_traits::Float::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        num_traits::Float::min(self, o)
    }
}

/// `sign(x)` per lane with `sign(0) = sign(NaN) = 0`, as MATLAB defines it.
///
/// Rust's `signum(0.0)` is `1.0`; using it in the Levant differentiator (24)
/// would kick `xi2` at `t = 0` although the error is exactly zero.
#[inline(always)]
pub fn sign0<L: Lane>(x: L) -> L {
    let zero = x.lit(0.0);
    L::select(x.gt(zero), x.lit(1.0), L::select(x.lt(zero), x.lit(-1.0), zero))
}

/// A vector of 3 lanes' worth (x, y, theta or one per wheel).
pub type V3<L> = [L; 3];

/// Lane `i` of every block of a chunk of runs: `f(run)` for the chunk's
/// runs, the last run repeated in the lanes past them (`n >= 1`).
#[inline(always)]
pub fn gather<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> L::Scalar) -> L {
    like.from_fn(|i| f(i.min(n.saturating_sub(1))))
}

/// [`gather`] of an array (a 3-vector, one value per wheel, per node).
#[inline(always)]
pub fn gather_n<L: Lane, const K: usize>(like: L, n: usize, f: impl Fn(usize) -> [L::Scalar; K]) -> [L; K] {
    core::array::from_fn(|k| gather(like, n, |r| f(r)[k]))
}

/// [`gather`] of a 3-vector.
#[inline(always)]
pub fn gather3<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> [L::Scalar; 3]) -> V3<L> {
    gather_n(like, n, f)
}

/// [`gather`] of a matrix, row by row.
#[inline(always)]
pub fn gather_rows<L: Lane, const R: usize, const K: usize>(
    like: L,
    n: usize,
    f: impl Fn(usize) -> [[L::Scalar; K]; R],
) -> [[L; K]; R] {
    core::array::from_fn(|i| gather_n(like, n, |r| f(r)[i]))
}

/// [`gather`] of a truth value per run.
#[inline(always)]
pub fn gather_mask<L: Lane>(like: L, n: usize, f: impl Fn(usize) -> bool) -> L::Mask {
    let one = like.lit(1.0);
    let zero = like.lit(0.0);
    let ones = like.from_fn(|i| if f(i.min(n.saturating_sub(1))) { one.lane(0) } else { zero.lane(0) });
    ones.gt(zero)
}

/// Per lane `if m { a } else { b }` of arrays.
#[inline(always)]
pub fn select_n<L: Lane, const K: usize>(m: L::Mask, a: &[L; K], b: &[L; K]) -> [L; K] {
    let mut out = *b;
    for k in 0..K {
        out[k] = L::select(m, a[k], b[k]);
    }
    out
}

/// [`select_n`] of masks.
#[inline(always)]
pub fn select_masks<M: LaneMask, const K: usize>(m: M, a: &[M; K], b: &[M; K]) -> [M; K] {
    let mut out = *b;
    for k in 0..K {
        out[k] = select_mask(m, a[k], b[k]);
    }
    out
}

/// [`select_n`] of a matrix, row by row.
#[inline(always)]
pub fn select_rows<L: Lane, const R: usize, const K: usize>(
    m: L::Mask,
    a: &[[L; K]; R],
    b: &[[L; K]; R],
) -> [[L; K]; R] {
    let mut out = *b;
    for i in 0..R {
        out[i] = select_n(m, &a[i], &b[i]);
    }
    out
}

/// Per lane `if m { a } else { b }` of masks.
#[inline(always)]
pub fn select_mask<M: LaneMask>(m: M, a: M, b: M) -> M {
    (m & a) | (!m & b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_lanes_are_the_scalar_operations() {
        assert_eq!(sign0(-2.0f64), -1.0);
        assert_eq!(sign0(0.0f64), 0.0);
        assert_eq!(sign0(f64::NAN), 0.0);
        assert_eq!(sign0(3.0f32), 1.0);
        assert_eq!(Lane::max(1.0f64, f64::NAN), 1.0);
        assert_eq!(Lane::min(f64::NAN, -1.0f64), -1.0);
        assert!(!Lane::is_finite(f64::INFINITY) && Lane::is_finite(1.0f32));
        assert_eq!(Lane::lane(2.0f64, 0), 2.0);
        assert!(Lane::lane(2.0f64, 1).is_nan());
        assert_eq!(0.0f32.lit(0.1), 0.1f32);
    }
}
