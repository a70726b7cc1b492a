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
        self.splat(Self::Scalar::lit(x))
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

macro_rules! scalar_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Scalar = $t;
            type Mask = bool;
            const WIDTH: usize = 1;

            #[inline(always)]
            fn splat(self, x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn from_fn(self, mut f: impl FnMut(usize) -> $t) -> Self {
                f(0)
            }
            #[inline(always)]
            fn lane(self, i: usize) -> $t {
                if i == 0 {
                    self
                } else {
                    <$t>::NAN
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
    };
}

scalar_lane!(f64);
scalar_lane!(f32);

/// `sign(x)` per lane with `sign(0) = sign(NaN) = 0`, as MATLAB defines it
/// (see [`crate::real::sign0`]).
#[inline(always)]
pub fn sign0<L: Lane>(x: L) -> L {
    let zero = x.lit(0.0);
    L::select(x.gt(zero), x.lit(1.0), L::select(x.lt(zero), x.lit(-1.0), zero))
}

/// A vector of 3 lanes' worth (x, y, theta or one per wheel).
pub type V3<L> = [L; 3];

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
