//! SIMD lanes over `pulp`: [`F64s`] and [`F32s`] wrap the vector types of the
//! instruction set chosen at run time ([`pulp::Arch`]: AVX-512, AVX2+FMA,
//! NEON, or the scalar fallback) and implement [`Lane`] with IEEE-exact
//! element-wise arithmetic: no operation is fused, so a lane computes what
//! the scalar type computes. `sin_cos` and `exp` are the polynomial
//! kernels of [`kernels`] on vectors, and the scalar type's own functions
//! on the one-lane fallback, which so is the scalar type bit for bit.
//!
//! Each value carries its instruction-set token `S` (a zero-sized proof that
//! the instructions exist), which is what lets the operators be safe.

use core::fmt;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use pulp::Simd;

use super::{kernels, Lane, LaneMask};

macro_rules! simd_lane {
    ($name:ident, $mask:ident, $t:ty, $v:ident, $m:ident, $lanes:ident,
     $splat:ident, $neg:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $sqrt:ident, $abs:ident,
     $lt:ident, $le:ident, $select:ident, $and:ident, $or:ident, $not:ident, $first:ident,
     $sincos:path, $exp:path) => {
        /// One lane of `
        #[doc = stringify!($t)]
        /// ` per robot, on the instruction set `S`.
        #[derive(Clone, Copy)]
        pub struct $name<S: Simd> {
            /// The instruction set.
            pub simd: S,
            /// The lanes.
            pub v: S::$v,
        }

        /// One truth value per lane of a [`
        #[doc = stringify!($name)]
        /// `].
        #[derive(Clone, Copy)]
        pub struct $mask<S: Simd> {
            simd: S,
            m: S::$m,
        }

        impl<S: Simd> $mask<S> {
            /// Wraps a mask computed by the instruction set itself.
            #[inline(always)]
            pub(crate) fn from_raw(simd: S, m: S::$m) -> Self {
                $mask { simd, m }
            }
        }

        impl<S: Simd> $name<S> {
            /// Every lane `x`.
            #[inline(always)]
            pub fn splat_in(simd: S, x: $t) -> Self {
                $name { simd, v: simd.$splat(x) }
            }
            /// The lanes as a slice (the vector's width).
            #[inline(always)]
            pub fn as_slice(&self) -> &[$t] {
                bytemuck::cast_slice::<S::$v, $t>(core::slice::from_ref(&self.v))
            }
        }

        impl<S: Simd> fmt::Debug for $name<S> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.debug_list().entries(self.as_slice()).finish()
            }
        }

        impl<S: Simd> $mask<S> {
            /// The instruction set.
            #[inline(always)]
            pub fn simd(&self) -> S {
                self.simd
            }
        }

        impl<S: Simd> fmt::Debug for $mask<S> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.debug_list().entries((0..S::$lanes).map(|i| self.lane(i))).finish()
            }
        }

        impl<S: Simd> Add for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $name { simd: self.simd, v: self.simd.$add(self.v, o.v) }
            }
        }
        impl<S: Simd> Sub for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $name { simd: self.simd, v: self.simd.$sub(self.v, o.v) }
            }
        }
        impl<S: Simd> Mul for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                $name { simd: self.simd, v: self.simd.$mul(self.v, o.v) }
            }
        }
        impl<S: Simd> Div for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                $name { simd: self.simd, v: self.simd.$div(self.v, o.v) }
            }
        }
        impl<S: Simd> Neg for $name<S> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                // Flips the sign bit, as scalar negation does (also of 0 and NaN).
                $name { simd: self.simd, v: self.simd.$neg(self.v) }
            }
        }

        impl<S: Simd> BitAnd for $mask<S> {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $mask { simd: self.simd, m: self.simd.$and(self.m, o.m) }
            }
        }
        impl<S: Simd> BitOr for $mask<S> {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $mask { simd: self.simd, m: self.simd.$or(self.m, o.m) }
            }
        }
        impl<S: Simd> Not for $mask<S> {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $mask { simd: self.simd, m: self.simd.$not(self.m) }
            }
        }

        impl<S: Simd> LaneMask for $mask<S> {
            #[inline(always)]
            fn any(self) -> bool {
                self.simd.$first(self.m) < S::$lanes
            }
            #[inline(always)]
            fn all(self) -> bool {
                self.simd.$first(self.simd.$not(self.m)) >= S::$lanes
            }
            #[inline(always)]
            fn lane(self, i: usize) -> bool {
                let one = self.simd.$splat(1.0);
                let zero = self.simd.$splat(0.0);
                let v = $name { simd: self.simd, v: self.simd.$select(self.m, one, zero) };
                v.as_slice().get(i).is_some_and(|&x| x == 1.0)
            }
        }

        impl<S: Simd> Lane for $name<S> {
            type Scalar = $t;
            type Mask = $mask<S>;
            const WIDTH: usize = S::$lanes;

            #[inline(always)]
            fn splat(self, x: $t) -> Self {
                Self::splat_in(self.simd, x)
            }
            #[inline(always)]
            fn from_fn(self, mut f: impl FnMut(usize) -> $t) -> Self {
                let mut v = self.v;
                for (i, x) in
                    bytemuck::cast_slice_mut::<S::$v, $t>(core::slice::from_mut(&mut v)).iter_mut().enumerate()
                {
                    *x = f(i);
                }
                $name { simd: self.simd, v }
            }
            #[inline(always)]
            fn lane(self, i: usize) -> $t {
                self.as_slice().get(i).copied().unwrap_or(<$t>::NAN)
            }
            #[inline(always)]
            fn mask(self, b: bool) -> $mask<S> {
                let z = self.simd.$splat(0.0);
                let m = self.simd.$le(z, z);
                $mask { simd: self.simd, m: if b { m } else { self.simd.$not(m) } }
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $name { simd: self.simd, v: self.simd.$abs(self.v) }
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $name { simd: self.simd, v: self.simd.$sqrt(self.v) }
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                if S::$lanes == 1 {
                    // One lane (the scalar fallback): the scalar type's own
                    // functions, so that it computes what the scalar type does.
                    let (s, c) = <$t as Lane>::sin_cos(self.lane(0));
                    return (self.splat(s), self.splat(c));
                }
                let (s, c) = $sincos(self.simd, self.v);
                ($name { simd: self.simd, v: s }, $name { simd: self.simd, v: c })
            }
            #[inline(always)]
            fn exp(self) -> Self {
                if S::$lanes == 1 {
                    return self.splat(<$t as Lane>::exp(self.lane(0)));
                }
                $name { simd: self.simd, v: $exp(self.simd, self.v) }
            }
            #[inline(always)]
            fn lt(self, o: Self) -> $mask<S> {
                $mask { simd: self.simd, m: self.simd.$lt(self.v, o.v) }
            }
            #[inline(always)]
            fn le(self, o: Self) -> $mask<S> {
                $mask { simd: self.simd, m: self.simd.$le(self.v, o.v) }
            }
            #[inline(always)]
            fn select(m: $mask<S>, a: Self, b: Self) -> Self {
                $name { simd: a.simd, v: a.simd.$select(m.m, a.v, b.v) }
            }
        }
    };
}

simd_lane!(
    F64s,
    M64s,
    f64,
    f64s,
    m64s,
    F64_LANES,
    splat_f64s,
    neg_f64s,
    add_f64s,
    sub_f64s,
    mul_f64s,
    div_f64s,
    sqrt_f64s,
    abs_f64s,
    less_than_f64s,
    less_than_or_equal_f64s,
    select_f64s,
    and_m64s,
    or_m64s,
    not_m64s,
    first_true_m64s,
    kernels::sin_cos_f64s,
    kernels::exp_f64s
);
simd_lane!(
    F32s,
    M32s,
    f32,
    f32s,
    m32s,
    F32_LANES,
    splat_f32s,
    neg_f32s,
    add_f32s,
    sub_f32s,
    mul_f32s,
    div_f32s,
    sqrt_f32s,
    abs_f32s,
    less_than_f32s,
    less_than_or_equal_f32s,
    select_f32s,
    and_m32s,
    or_m32s,
    not_m32s,
    first_true_m32s,
    kernels::sin_cos_f32s,
    kernels::exp_f32s
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::sign0;

    struct Check;
    impl pulp::WithSimd for Check {
        type Output = ();
        fn with_simd<S: Simd>(self, simd: S) {
            let x = F64s::splat_in(simd, 0.0).from_fn(|i| [-1.5, 0.0, f64::NAN, 2.0, -0.0, 1e300, -3.0, 0.25][i % 8]);
            let y = x.lit(1.0);
            for i in 0..F64s::<S>::WIDTH {
                let (a, b) = (x.lane(i), y.lane(i));
                assert_eq!((x + y).lane(i).to_bits(), (a + b).to_bits());
                assert_eq!((x * x / y - y).lane(i).to_bits(), (a * a / b - b).to_bits());
                assert_eq!((-x).lane(i).to_bits(), (-a).to_bits());
                assert_eq!(x.abs().sqrt().lane(i).to_bits(), a.abs().sqrt().to_bits());
                assert_eq!(x.lt(y).lane(i), a < b);
                assert_eq!(x.is_finite().lane(i), a.is_finite());
                assert_eq!(Lane::max(x, y).lane(i).to_bits(), a.max(b).to_bits());
                assert_eq!(Lane::min(y, x).lane(i).to_bits(), b.min(a).to_bits());
                assert_eq!(sign0(x).lane(i), crate::real::sign0(a));
            }
            assert!(x.mask(true).all() && !x.mask(false).any());
            assert!(x.lt(y).any() && (F64s::<S>::WIDTH == 1 || !x.lt(y).all()));
            let z = F32s::splat_in(simd, 0.5f32).from_fn(|i| i as f32);
            for i in 0..F32s::<S>::WIDTH {
                assert_eq!((z * z + z.lit(0.1)).lane(i), (i as f32) * (i as f32) + 0.1f32);
            }
        }
    }

    #[test]
    fn every_instruction_set_computes_what_the_scalar_type_computes() {
        pulp::Arch::new().dispatch(Check);
        pulp::Scalar::new().vectorize(Check);
    }
}
