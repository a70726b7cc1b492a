//! Vectorised `sin`, `cos` and `exp` for the SIMD lanes.
//!
//! Every kernel is written with separately rounded `mul`, `add`, `sub` and
//! `div`, selects, comparisons and integer bit operations only: no fused
//! multiply-add, so the scalar fallback, AVX2, AVX-512 and NEON compute the
//! same bits from the same inputs. pulp has no float/integer conversions, so
//! rounding to an integer is the magic-number trick: adding and subtracting
//! [`ROUND_SHIFT_F64`] (1.5·2⁵²) rounds to the nearest integer, and the
//! integer itself is then the low mantissa bits of the sum.
//!
//! # `sin` and `cos`
//!
//! The argument is reduced by π/2: `q = round(x·2/π)`, `r = x − q·π/2`, with
//! π/2 split Cody–Waite style into four parts, the first three short enough
//! that `q` times each is exact. The differences are accumulated error-free
//! (Knuth's two-sum), so `r` comes out as an unevaluated sum `hi + lo`
//! accurate to about 2⁻¹³⁰ (f64) absolutely, far below the smallest `|r|` any
//! input in range can produce (2⁻⁶⁰·⁵ for f64, at x = 29π/2 ≈ 45.553; 2⁻²⁷·⁸
//! for f32; bounds from the continued fraction of π/2). The minimax
//! polynomials of FreeBSD's `__kernel_sin`/`__kernel_cos` (f64) and
//! `__sindf`/`__cosdf` (f32) on [−π/4, π/4] take the tail `lo` as a first
//! order correction, and the quadrant `q mod 4` swaps and negates them.
//!
//! Fast range: `|x| <` [`SIN_COS_F64_FAST_MAX`] (2²⁰) for f64 and
//! [`SIN_COS_F32_FAST_MAX`] (2¹⁰) for f32. Lanes beyond it, and NaN or ±∞
//! (which give NaN), are computed by `libm::sincos`/`libm::sincosf`; that loop
//! only runs when some lane needs it. Tiny arguments return `sin x = x`
//! (keeping −0) and `cos x = 1`.
//!
//! # `exp`
//!
//! `x = k·ln2 + r` with `k = round(x/ln2)`, `|r| ≤ ln2/2`, ln2 in two parts
//! (the first short enough that `k` times it is exact); `exp(r)` is the
//! Remez rational form of fdlibm (`1 + r + r·c/(2 − c)`, `c` a polynomial in
//! r²), scaled by 2ᵏ = 2^k₁·2^k₂, with k₁ ≈ k/2: each factor is a normal
//! number built from its exponent bits, so the scaling overflows to +∞ or
//! underflows gradually through the subnormals to 0 exactly where the true
//! value does, rounding once. Lanes far out of range are set directly
//! (+∞ above, 0 below, −∞ gives 0); NaN gives NaN.
//!
//! # Measured accuracy
//!
//! Errors in units in the last place (ulp) of the exact value, measured by
//! the tests (`kernels/tests.rs`); the f64 reference points are written by
//! `tools/kernel_reference.py` (mpmath, seeded):
//!
//! | kernel | fast range | max error | measured over |
//! |---|---|---|---|
//! | `sin_cos_f64s` | `|x| < 2²⁰` | 0.615, 0.642 on another draw (bound [`SIN_COS_F64_MAX_ULP`]) | 473 mpmath reference points, including the doubles next to multiples of π/2 |
//! | `exp_f64s` | all `x` | 0.677, 0.704 on another draw (bound [`EXP_F64_MAX_ULP`]) | 450 mpmath reference points, including subnormal results |
//! | `sin_cos_f32s` | `|x| < 2¹⁰` | 0.797 ([`SIN_COS_F32_MAX_ULP`]) | every f32 with `|x| < 2¹⁰` |
//! | `exp_f32s` | all `x` | 0.910 ([`EXP_F32_MAX_ULP`]) | every f32 |
//!
//! So the f32 kernels are faithful: always the exact value rounded up or
//! down. The f64 kernels are also within 1 ulp of `libm` (itself within
//! 1 ulp) over dense sweeps and 10⁵ random samples of each range; results
//! in the subnormal range of `exp` are rounded twice (to 53 bits, then to
//! the subnormal's precision), still within 1 ulp. For f32 the reference is
//! `libm`'s f64 result, the exact value to within 2⁻²⁹ ulp. Outside the fast
//! ranges the results are `libm`'s, bit for bit.

use pulp::Simd;

use super::simd::{F32s, F64s, M32s, M64s};
use super::{Lane, LaneMask};

/// Largest error, in units in the last place, of [`sin_cos_f64s`] from the
/// exact `sin`/`cos` measured by the tests (fast range, reference points).
pub const SIN_COS_F64_MAX_ULP: f64 = 0.65;
/// Largest error, in units in the last place, of [`exp_f64s`] from the
/// exact `exp` measured by the tests (reference points).
pub const EXP_F64_MAX_ULP: f64 = 0.71;
/// Largest error, in units in the last place, of [`sin_cos_f32s`] from the
/// exact `sin`/`cos` measured by the tests (every f32 of the fast range).
pub const SIN_COS_F32_MAX_ULP: f64 = 0.8;
/// Largest error, in units in the last place, of [`exp_f32s`] from the exact
/// `exp` measured by the tests (every f32).
pub const EXP_F32_MAX_ULP: f64 = 0.92;

/// [`sin_cos_f64s`] computes lanes with `|x|` below this with its
/// polynomials (`q < 2²⁰` keeps the products of the reduction exact); other
/// lanes go to `libm`.
pub const SIN_COS_F64_FAST_MAX: f64 = 1048576.0;
/// [`sin_cos_f32s`] computes lanes with `|x|` below this with its
/// polynomials (`q < 2¹⁰` keeps the products of the reduction exact); other
/// lanes go to `libm`.
pub const SIN_COS_F32_FAST_MAX: f32 = 1024.0;

/// 1.5·2⁵²: `(y + s) − s` is `y` rounded to the nearest integer (ties to
/// even) for `|y| < 2⁵¹`, and the bits of `y + s` are the bits of `s` plus
/// that integer.
pub const ROUND_SHIFT_F64: f64 = 6755399441055744.0;
/// 1.5·2²³, the f32 counterpart of [`ROUND_SHIFT_F64`] (`|y| < 2²²`).
pub const ROUND_SHIFT_F32: f32 = 12582912.0;

/// Constants of the f64 kernels.
mod c64 {
    /// 2/π.
    pub const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
    /// π/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_4 to 2⁻¹⁶⁰ (FreeBSD's
    /// `pio2_1`, `pio2_2`, `pio2_3`, `pio2_3t`): the first three have 33
    /// significant bits, so `q·PIO2_i` is exact for `|q| < 2²⁰`.
    pub const PIO2_1: f64 = 1.5707963267341256;
    /// Second part of π/2 (33 bits).
    pub const PIO2_2: f64 = 6.077100506303966e-11;
    /// Third part of π/2 (33 bits).
    pub const PIO2_3: f64 = 2.0222662487111665e-21;
    /// Fourth part of π/2 (53 bits).
    pub const PIO2_4: f64 = 8.4784276603689e-32;
    /// Below this `sin x` rounds to `x` and `cos x` to 1.
    pub const TINY: f64 = 7.450580596923828e-9; // 2⁻²⁷

    /// `sin x ≈ x + S1·x³ + x⁵·(S2 + S3·x² + … + S6·x⁸)` on [−π/4, π/4],
    /// relative error below 2⁻⁵⁸ (FreeBSD `__kernel_sin`).
    pub const S1: f64 = -0.16666666666666632;
    /// See [`S1`].
    pub const S2: f64 = 0.00833333333332249;
    /// See [`S1`].
    pub const S3: f64 = -0.0001984126982985795;
    /// See [`S1`].
    pub const S4: f64 = 2.7557313707070068e-6;
    /// See [`S1`].
    pub const S5: f64 = -2.5050760253406863e-8;
    /// See [`S1`].
    pub const S6: f64 = 1.58969099521155e-10;

    /// `cos x ≈ 1 − x²/2 + x⁴·(C1 + C2·x² + … + C6·x¹⁰)` on [−π/4, π/4],
    /// error below 2⁻⁵⁸ (FreeBSD `__kernel_cos`).
    pub const C1: f64 = 0.0416666666666666;
    /// See [`C1`].
    pub const C2: f64 = -0.001388888888887411;
    /// See [`C1`].
    pub const C3: f64 = 2.480158728947673e-5;
    /// See [`C1`].
    pub const C4: f64 = -2.7557314351390663e-7;
    /// See [`C1`].
    pub const C5: f64 = 2.087572321298175e-9;
    /// See [`C1`].
    pub const C6: f64 = -1.1359647557788195e-11;

    /// log₂e = 1/ln2.
    pub const LOG2_E: f64 = core::f64::consts::LOG2_E;
    /// ln2 = LN2_HI + LN2_LO; LN2_HI has 32 significant bits, so `k·LN2_HI`
    /// is exact for `|k| < 2²¹` (fdlibm's `ln2HI`, `ln2LO`).
    pub const LN2_HI: f64 = 0.6931471803691238;
    /// See [`LN2_HI`].
    pub const LN2_LO: f64 = 1.9082149292705877e-10;
    /// `r·(e^r + 1)/(e^r − 1) ≈ 2 + P1·r² + … + P5·r¹⁰` on [−ln2/2, ln2/2],
    /// error below 2⁻⁵⁹ (fdlibm `exp`).
    pub const P1: f64 = 0.16666666666666602;
    /// See [`P1`].
    pub const P2: f64 = -0.0027777777777015593;
    /// See [`P1`].
    pub const P3: f64 = 6.613756321437934e-5;
    /// See [`P1`].
    pub const P4: f64 = -1.6533902205465252e-6;
    /// See [`P1`].
    pub const P5: f64 = 4.1381367970572385e-8;
    /// Above this `exp` is +∞ (ln of the largest double is 709.78).
    pub const EXP_INF_ABOVE: f64 = 710.0;
    /// Below this `exp` is 0 (it rounds to 0 below −745.13).
    pub const EXP_ZERO_BELOW: f64 = -746.0;
    /// Bits of 1.0: the exponent bias 1023 in the exponent field.
    pub const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;
    /// 2⁵²: multiplying the bits by it shifts them into the exponent field.
    pub const EXPONENT_SHIFT: u64 = 1 << 52;
}

/// Constants of the f32 kernels.
mod c32 {
    /// 2/π.
    pub const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
    /// π/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_4 to 2⁻⁷⁶: the first three have
    /// 14 significant bits, so `q·PIO2_i` is exact for `|q| < 2¹⁰`.
    pub const PIO2_1: f32 = 1.570_800_8;
    /// Second part of π/2 (14 bits).
    pub const PIO2_2: f32 = -4.454_516e-6;
    /// Third part of π/2 (14 bits).
    pub const PIO2_3: f32 = 6.077_272e-11;
    /// Fourth part of π/2 (24 bits).
    pub const PIO2_4: f32 = -1.715_124_5e-15;
    /// Below this `sin x` rounds to `x` and `cos x` to 1.
    pub const TINY: f32 = 2.441_406_3e-4; // 2⁻¹²

    /// `sin x ≈ x + S1·x³ + x⁵·(S2 + S3·x² + S4·x⁴)` on [−π/4, π/4] (musl
    /// `__sindf`, error below 2⁻³⁷ relative, coefficients rounded to f32).
    pub const S1: f32 = -0.166_666_67;
    /// See [`S1`].
    pub const S2: f32 = 0.008_333_329;
    /// See [`S1`].
    pub const S3: f32 = -0.000_198_393_35;
    /// See [`S1`].
    pub const S4: f32 = 2.718_311_4e-6;
    /// `cos x ≈ 1 − x²/2 + x²·(C0 + C1·x² + C2·x⁴ + C3·x⁶)` on [−π/4, π/4]
    /// (musl `__cosdf`, error below 2⁻³⁴, whose x² coefficient is
    /// −1/2 + C0).
    pub const C0: f32 = 2.748_969e-9;
    /// See [`C0`].
    pub const C1: f32 = 0.041_666_623;
    /// See [`C0`].
    pub const C2: f32 = -0.001_388_676_3;
    /// See [`C0`].
    pub const C3: f32 = 2.439_044_9e-5;

    /// log₂e = 1/ln2.
    pub const LOG2_E: f32 = core::f32::consts::LOG2_E;
    /// ln2 = LN2_HI + LN2_LO; LN2_HI has 15 significant bits, so `k·LN2_HI`
    /// is exact for `|k| < 2⁹` (fdlibm's `ln2HI`, `ln2LO`).
    pub const LN2_HI: f32 = 0.693_145_75;
    /// See [`LN2_HI`].
    pub const LN2_LO: f32 = 1.428_606_8e-6;
    /// `r·(e^r + 1)/(e^r − 1) ≈ 2 + P1·r² + P2·r⁴` on [−ln2/2, ln2/2]
    /// (fdlibm `expf`).
    pub const P1: f32 = 0.166_666_25;
    /// See [`P1`].
    pub const P2: f32 = -0.002_766_733_3;
    /// Above this `exp` is +∞ (ln of the largest float is 88.72).
    pub const EXP_INF_ABOVE: f32 = 89.0;
    /// Below this `exp` is 0 (it rounds to 0 below −103.97).
    pub const EXP_ZERO_BELOW: f32 = -105.0;
    /// Bits of 1.0: the exponent bias 127 in the exponent field.
    pub const ONE_BITS: u32 = 0x3f80_0000;
    /// Position of the exponent field.
    pub const EXPONENT_SHIFT: u32 = 23;
}

/// `s + e = a − b` exactly, `s` the rounded difference (Knuth's two-sum,
/// no condition on the magnitudes).
#[inline(always)]
fn two_diff<L: Lane>(a: L, b: L) -> (L, L) {
    let s = a - b;
    let a_part = s + b;
    let b_part = a_part - s;
    let e = (a - a_part) + (b_part - b);
    (s, e)
}

/// `s + e = a + b` exactly when `|a| ≥ |b|` (Dekker's fast two-sum).
#[inline(always)]
fn fast_two_sum<L: Lane>(a: L, b: L) -> (L, L) {
    let s = a + b;
    let e = b - (s - a);
    (s, e)
}

/// Swaps and negates the sine and cosine of the reduced argument by the
/// quadrant: `(sin x, cos x)` is `(s, c)`, `(c, −s)`, `(−s, −c)`, `(−c, s)`
/// for `q mod 4 = 0, 1, 2, 3`.
#[inline(always)]
fn by_quadrant<L: Lane>(odd: L::Mask, sin_negative: L::Mask, cos_negative: L::Mask, s: L, c: L) -> (L, L) {
    let sin = L::select(odd, c, s);
    let cos = L::select(odd, s, c);
    (L::select(sin_negative, -sin, sin), L::select(cos_negative, -cos, cos))
}

/// `sin(hi + lo)` for `|hi| ≲ π/4`, `|lo| ≤ ulp(hi)`: FreeBSD's
/// `__kernel_sin`, `hi + S1·hi³ + hi⁵·p(hi²) + lo·(1 − hi²/2)`.
#[inline(always)]
fn sin_poly_f64<S: Simd>(hi: F64s<S>, lo: F64s<S>) -> F64s<S> {
    let z = hi * hi;
    let w = z * z;
    let p =
        hi.lit(c64::S2) + z * (hi.lit(c64::S3) + z * hi.lit(c64::S4)) + z * w * (hi.lit(c64::S5) + z * hi.lit(c64::S6));
    let v = z * hi;
    hi - ((z * (hi.lit(0.5) * lo - v * p) - lo) - v * hi.lit(c64::S1))
}

/// `cos(hi + lo)` for `|hi| ≲ π/4`, `|lo| ≤ ulp(hi)`: FreeBSD's
/// `__kernel_cos`, `1 − hi²/2 + hi⁴·p(hi²) − hi·lo`, with `1 − hi²/2` split
/// so that its rounding error is kept.
#[inline(always)]
fn cos_poly_f64<S: Simd>(hi: F64s<S>, lo: F64s<S>) -> F64s<S> {
    let one = hi.lit(1.0);
    let z = hi * hi;
    let w = z * z;
    let p = z * (hi.lit(c64::C1) + z * (hi.lit(c64::C2) + z * hi.lit(c64::C3)))
        + w * w * (hi.lit(c64::C4) + z * (hi.lit(c64::C5) + z * hi.lit(c64::C6)));
    let half_z = hi.lit(0.5) * z;
    let head = one - half_z;
    head + (((one - head) - half_z) + (z * p - hi * lo))
}

/// Lane `i` of `out` is `f(x[i])` where `x[i]` is not `fast(x[i])`.
#[inline(always)]
fn patch_lanes<V: bytemuck::Pod, T: bytemuck::Pod + Copy>(
    x: V,
    sin: &mut V,
    cos: &mut V,
    fast: impl Fn(T) -> bool,
    f: impl Fn(T) -> (T, T),
) {
    let xs = bytemuck::cast_slice::<V, T>(core::slice::from_ref(&x));
    let ss = bytemuck::cast_slice_mut::<V, T>(core::slice::from_mut(sin));
    let cs = bytemuck::cast_slice_mut::<V, T>(core::slice::from_mut(cos));
    for ((&x, s), c) in xs.iter().zip(ss.iter_mut()).zip(cs.iter_mut()) {
        if !fast(x) {
            (*s, *c) = f(x);
        }
    }
}

/// Lanes of `bits` with all of the bits `bit` set.
#[inline(always)]
fn bits_set_u64s<S: Simd>(simd: S, bits: S::u64s, bit: u64) -> M64s<S> {
    let b = simd.splat_u64s(bit);
    M64s::from_raw(simd, simd.equal_u64s(simd.and_u64s(bits, b), b))
}

/// Lanes of `bits` with all of the bits `bit` set.
#[inline(always)]
fn bits_set_u32s<S: Simd>(simd: S, bits: S::u32s, bit: u32) -> M32s<S> {
    let b = simd.splat_u32s(bit);
    M32s::from_raw(simd, simd.equal_u32s(simd.and_u32s(bits, b), b))
}

/// `(sin x, cos x)` per lane; see the [module documentation](self) for the
/// method and its accuracy.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn sin_cos_f64s<S: Simd>(simd: S, x: S::f64s) -> (S::f64s, S::f64s) {
    let x = F64s { simd, v: x };
    let shift = x.lit(ROUND_SHIFT_F64);

    // Quadrant: q = round(x·2/π), with q in the low bits of `q_shifted`.
    let q_shifted = x * x.lit(c64::FRAC_2_PI) + shift;
    let q = q_shifted - shift;

    // r = x − q·π/2 = hi + lo. The first difference is exact (Sterbenz);
    // the next two keep their rounding errors e1, e2.
    let a = x - q * x.lit(c64::PIO2_1);
    let (b, e1) = two_diff(a, q * x.lit(c64::PIO2_2));
    let (c, e2) = two_diff(b, q * x.lit(c64::PIO2_3));
    let tail = (e1 + e2) - q * x.lit(c64::PIO2_4);
    let (hi, lo) = fast_two_sum(c, tail);

    let s = sin_poly_f64(hi, lo);
    let co = cos_poly_f64(hi, lo);

    // q mod 4: bit 0 swaps sine and cosine, bit 1 negates the sine and
    // bit 1 of q + 1 the cosine.
    let q_bits = simd.transmute_u64s_f64s(q_shifted.v);
    let odd = bits_set_u64s(simd, q_bits, 1);
    let sin_negative = bits_set_u64s(simd, q_bits, 2);
    let cos_negative = bits_set_u64s(simd, simd.add_u64s(q_bits, simd.splat_u64s(1)), 2);
    let (sin, cos) = by_quadrant(odd, sin_negative, cos_negative, s, co);

    let tiny = x.abs().lt(x.lit(c64::TINY));
    let sin = F64s::select(tiny, x, sin);
    let cos = F64s::select(tiny, x.lit(1.0), cos);

    let (mut sin, mut cos) = (sin.v, cos.v);
    let fast = |x: f64| x.abs() < SIN_COS_F64_FAST_MAX;
    if !x.abs().lt(x.lit(SIN_COS_F64_FAST_MAX)).all() {
        patch_lanes(x.v, &mut sin, &mut cos, fast, libm::sincos);
    }
    (sin, cos)
}

/// `2ᵏ` for integral `k` in [−1022, 1023]: `k + 1.5·2⁵²` has `k` in its low
/// bits, so its bits times 2⁵² are `k` in the exponent field (the bits of
/// the shift constant above bit 11 leave), and adding the bits of 1.0 adds
/// the bias.
#[inline(always)]
fn pow2_f64s<S: Simd>(k: F64s<S>) -> F64s<S> {
    let simd = k.simd;
    let k_shifted = simd.transmute_u64s_f64s((k + k.lit(ROUND_SHIFT_F64)).v);
    let exponent = simd.mul_u64s(k_shifted, simd.splat_u64s(c64::EXPONENT_SHIFT));
    let bits = simd.add_u64s(exponent, simd.splat_u64s(c64::ONE_BITS));
    F64s { simd, v: simd.transmute_f64s_u64s(bits) }
}

/// `exp(x)` per lane; see the [module documentation](self) for the method
/// and its accuracy.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn exp_f64s<S: Simd>(simd: S, x: S::f64s) -> S::f64s {
    let x = F64s { simd, v: x };
    let shift = x.lit(ROUND_SHIFT_F64);
    let one = x.lit(1.0);

    // x = k·ln2 + r, r = hi − lo; k·LN2_HI and hi are exact.
    let k = (x * x.lit(c64::LOG2_E) + shift) - shift;
    let hi = x - k * x.lit(c64::LN2_HI);
    let lo = k * x.lit(c64::LN2_LO);
    let r = hi - lo;

    // e^r = 1 + r + r·c/(2 − c), c = r − r²·(P1 + P2·r² + … + P5·r⁸).
    let rr = r * r;
    let p =
        x.lit(c64::P1) + rr * (x.lit(c64::P2) + rr * (x.lit(c64::P3) + rr * (x.lit(c64::P4) + rr * x.lit(c64::P5))));
    let c = r - rr * p;
    let exp_r = one + ((r * c) / (x.lit(2.0) - c) - lo + hi);

    // 2ᵏ = 2^k1 · 2^k2, both factors normal for |k| ≤ 1076.
    let k1 = (k * x.lit(0.5) + shift) - shift;
    let k2 = k - k1;
    let y = exp_r * pow2_f64s(k1) * pow2_f64s(k2);

    let y = F64s::select(x.lit(c64::EXP_INF_ABOVE).lt(x), x.lit(f64::INFINITY), y);
    let y = F64s::select(x.lt(x.lit(c64::EXP_ZERO_BELOW)), x.lit(0.0), y);
    let is_nan = !x.le(x);
    F64s::select(is_nan, x + x, y).v
}

/// `sin(hi + lo)` for `|hi| ≲ π/4`, `|lo| ≤ ulp(hi)`, in f32: the structure
/// of [`sin_poly_f64`] with musl's `__sindf` polynomial.
#[inline(always)]
fn sin_poly_f32<S: Simd>(hi: F32s<S>, lo: F32s<S>) -> F32s<S> {
    let z = hi * hi;
    let p = hi.splat(c32::S2) + z * (hi.splat(c32::S3) + z * hi.splat(c32::S4));
    let v = z * hi;
    hi - ((z * (hi.splat(0.5) * lo - v * p) - lo) - v * hi.splat(c32::S1))
}

/// `cos(hi + lo)` for `|hi| ≲ π/4`, `|lo| ≤ ulp(hi)`, in f32: the structure
/// of [`cos_poly_f64`] with musl's `__cosdf` polynomial.
#[inline(always)]
fn cos_poly_f32<S: Simd>(hi: F32s<S>, lo: F32s<S>) -> F32s<S> {
    let one = hi.splat(1.0);
    let z = hi * hi;
    let p = hi.splat(c32::C0) + z * (hi.splat(c32::C1) + z * (hi.splat(c32::C2) + z * hi.splat(c32::C3)));
    let half_z = hi.splat(0.5) * z;
    let head = one - half_z;
    head + (((one - head) - half_z) + (z * p - hi * lo))
}

/// `(sin x, cos x)` per lane; see the [module documentation](self) for the
/// method and its accuracy.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn sin_cos_f32s<S: Simd>(simd: S, x: S::f32s) -> (S::f32s, S::f32s) {
    let x = F32s { simd, v: x };
    let shift = x.splat(ROUND_SHIFT_F32);

    // Quadrant: q = round(x·2/π), with q in the low bits of `q_shifted`.
    let q_shifted = x * x.splat(c32::FRAC_2_PI) + shift;
    let q = q_shifted - shift;

    // r = x − q·π/2 = hi + lo, as for f64.
    let a = x - q * x.splat(c32::PIO2_1);
    let (b, e1) = two_diff(a, q * x.splat(c32::PIO2_2));
    let (c, e2) = two_diff(b, q * x.splat(c32::PIO2_3));
    let tail = (e1 + e2) - q * x.splat(c32::PIO2_4);
    let (hi, lo) = fast_two_sum(c, tail);

    let s = sin_poly_f32(hi, lo);
    let co = cos_poly_f32(hi, lo);

    let q_bits = simd.transmute_u32s_f32s(q_shifted.v);
    let odd = bits_set_u32s(simd, q_bits, 1);
    let sin_negative = bits_set_u32s(simd, q_bits, 2);
    let cos_negative = bits_set_u32s(simd, simd.add_u32s(q_bits, simd.splat_u32s(1)), 2);
    let (sin, cos) = by_quadrant(odd, sin_negative, cos_negative, s, co);

    let tiny = x.abs().lt(x.splat(c32::TINY));
    let sin = F32s::select(tiny, x, sin);
    let cos = F32s::select(tiny, x.splat(1.0), cos);

    let (mut sin, mut cos) = (sin.v, cos.v);
    let fast = |x: f32| x.abs() < SIN_COS_F32_FAST_MAX;
    if !x.abs().lt(x.splat(SIN_COS_F32_FAST_MAX)).all() {
        patch_lanes(x.v, &mut sin, &mut cos, fast, libm::sincosf);
    }
    (sin, cos)
}

/// `2ᵏ` for integral `k` in [−126, 127]: `k + 1.5·2²³` has `k` in its low
/// bits, shifted into the exponent field, plus the bias (the bits of 1.0).
#[inline(always)]
fn pow2_f32s<S: Simd>(k: F32s<S>) -> F32s<S> {
    let simd = k.simd;
    let k_shifted = simd.transmute_u32s_f32s((k + k.splat(ROUND_SHIFT_F32)).v);
    let exponent = simd.wrapping_dyn_shl_u32s(k_shifted, simd.splat_u32s(c32::EXPONENT_SHIFT));
    let bits = simd.add_u32s(exponent, simd.splat_u32s(c32::ONE_BITS));
    F32s { simd, v: simd.transmute_f32s_u32s(bits) }
}

/// `exp(x)` per lane; see the [module documentation](self) for the method
/// and its accuracy.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn exp_f32s<S: Simd>(simd: S, x: S::f32s) -> S::f32s {
    let x = F32s { simd, v: x };
    let shift = x.splat(ROUND_SHIFT_F32);
    let one = x.splat(1.0);

    // x = k·ln2 + r, r = hi − lo; k·LN2_HI and hi are exact.
    let k = (x * x.splat(c32::LOG2_E) + shift) - shift;
    let hi = x - k * x.splat(c32::LN2_HI);
    let lo = k * x.splat(c32::LN2_LO);
    let r = hi - lo;

    // e^r = 1 + r + r·c/(2 − c), c = r − r²·(P1 + P2·r²).
    let rr = r * r;
    let c = r - rr * (x.splat(c32::P1) + rr * x.splat(c32::P2));
    let exp_r = one + ((r * c) / (x.splat(2.0) - c) - lo + hi);

    // 2ᵏ = 2^k1 · 2^k2, both factors normal for |k| ≤ 152.
    let k1 = (k * x.splat(0.5) + shift) - shift;
    let k2 = k - k1;
    let y = exp_r * pow2_f32s(k1) * pow2_f32s(k2);

    let y = F32s::select(x.splat(c32::EXP_INF_ABOVE).lt(x), x.splat(f32::INFINITY), y);
    let y = F32s::select(x.lt(x.splat(c32::EXP_ZERO_BELOW)), x.splat(0.0), y);
    let is_nan = !x.le(x);
    F32s::select(is_nan, x + x, y).v
}

#[cfg(test)]
mod reference_f64;
#[cfg(test)]
mod tests;
