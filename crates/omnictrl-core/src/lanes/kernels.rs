//! Vectorised `sin`, `cos` and `exp` for the SIMD lanes.
//!
//! Lane by lane through `libm` for now: exact agreement with the scalar
//! path, none of the speed.

use pulp::Simd;

macro_rules! per_lane {
    ($name:ident, $t:ty, $v:ident, $f:expr) => {
        /// Lane by lane through `libm`.
        #[inline(always)]
        pub fn $name<S: Simd>(_simd: S, x: S::$v) -> (S::$v, S::$v) {
            let mut a = x;
            let mut b = x;
            {
                let xs = bytemuck::cast_slice::<S::$v, $t>(core::slice::from_ref(&x));
                let f: fn($t) -> ($t, $t) = $f;
                let (sa, sb) = (
                    bytemuck::cast_slice_mut::<S::$v, $t>(core::slice::from_mut(&mut a)),
                    bytemuck::cast_slice_mut::<S::$v, $t>(core::slice::from_mut(&mut b)),
                );
                for i in 0..xs.len() {
                    (sa[i], sb[i]) = f(xs[i]);
                }
            }
            (a, b)
        }
    };
}

per_lane!(sin_cos_f64s, f64, f64s, libm::sincos);
per_lane!(sin_cos_f32s, f32, f32s, libm::sincosf);
per_lane!(exp2_f64s, f64, f64s, |x| (num_traits::Float::exp(x), 0.0));
per_lane!(exp2_f32s, f32, f32s, |x| (num_traits::Float::exp(x), 0.0));

/// `exp(x)` per lane.
#[inline(always)]
pub fn exp_f64s<S: Simd>(simd: S, x: S::f64s) -> S::f64s {
    exp2_f64s(simd, x).0
}

/// `exp(x)` per lane.
#[inline(always)]
pub fn exp_f32s<S: Simd>(simd: S, x: S::f32s) -> S::f32s {
    exp2_f32s(simd, x).0
}
