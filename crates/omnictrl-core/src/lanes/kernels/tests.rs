//! Accuracy and consistency of the kernels: every test runs on every
//! instruction set available (pulp's scalar fallback, the run-time choice of
//! `Arch`, and AVX2 / AVX-512 when the machine has them), requires identical
//! bits from all of them, and measures the error of the result.

use super::*;
use std::vec;
use std::vec::Vec;

/// The three f64 kernels' outputs for a slice of inputs: sin, cos, exp.
type Out64 = (Vec<f64>, Vec<f64>, Vec<f64>);
/// The three f32 kernels' outputs for a slice of inputs: sin, cos, exp.
type Out32 = (Vec<f32>, Vec<f32>, Vec<f32>);

/// The f64 kernels are within this many ulps of `libm` (itself within 1 ulp
/// of the exact value) over the sweeps.
const MAX_ULP_FROM_LIBM: f64 = 1.0;

/// Every f64 kernel over a slice, one vector at a time.
#[derive(Clone, Copy)]
struct Eval64<'a>(&'a [f64]);

impl pulp::WithSimd for Eval64<'_> {
    type Output = Out64;
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Out64 {
        let n = self.0.len();
        let (mut s, mut c, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (i, chunk) in self.0.chunks(S::F64_LANES).enumerate() {
            let x = simd.partial_load_f64s(chunk);
            let (sin, cos) = sin_cos_f64s(simd, x);
            let exp = exp_f64s(simd, x);
            let at = i * S::F64_LANES..i * S::F64_LANES + chunk.len();
            simd.partial_store_f64s(&mut s[at.clone()], sin);
            simd.partial_store_f64s(&mut c[at.clone()], cos);
            simd.partial_store_f64s(&mut e[at], exp);
        }
        (s, c, e)
    }
}

/// Every f32 kernel over a slice, one vector at a time.
#[derive(Clone, Copy)]
struct Eval32<'a>(&'a [f32]);

impl pulp::WithSimd for Eval32<'_> {
    type Output = Out32;
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Out32 {
        let n = self.0.len();
        let (mut s, mut c, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (i, chunk) in self.0.chunks(S::F32_LANES).enumerate() {
            let x = simd.partial_load_f32s(chunk);
            let (sin, cos) = sin_cos_f32s(simd, x);
            let exp = exp_f32s(simd, x);
            let at = i * S::F32_LANES..i * S::F32_LANES + chunk.len();
            simd.partial_store_f32s(&mut s[at.clone()], sin);
            simd.partial_store_f32s(&mut c[at.clone()], cos);
            simd.partial_store_f32s(&mut e[at], exp);
        }
        (s, c, e)
    }
}

/// `w` on every instruction set this machine has, with its name.
fn every_isa<W: pulp::WithSimd + Copy>(w: W) -> Vec<(&'static str, W::Output)> {
    let mut out = vec![("scalar", Simd::vectorize(pulp::Scalar::new(), w)), ("arch", pulp::Arch::new().dispatch(w))];
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(v3) = pulp::x86::V3::try_new() {
            out.push(("x86-v3", Simd::vectorize(v3, w)));
        }
        if let Some(v4) = pulp::x86::V4::try_new() {
            out.push(("x86-v4", Simd::vectorize(v4, w)));
        }
    }
    out
}

/// The f64 kernels over `xs`, checked bit for bit the same on every
/// instruction set.
fn eval64(xs: &[f64]) -> Out64 {
    let mut runs = every_isa(Eval64(xs));
    let (_, first) = runs.remove(0);
    for (name, run) in &runs {
        for (what, a, b) in [("sin", &first.0, &run.0), ("cos", &first.1, &run.1), ("exp", &first.2, &run.2)] {
            for i in 0..xs.len() {
                assert_eq!(a[i].to_bits(), b[i].to_bits(), "{what}({:e}): scalar {:e}, {name} {:e}", xs[i], a[i], b[i]);
            }
        }
    }
    first
}

/// The f32 kernels over `xs`, checked bit for bit the same on every
/// instruction set.
fn eval32(xs: &[f32]) -> Out32 {
    let mut runs = every_isa(Eval32(xs));
    let (_, first) = runs.remove(0);
    for (name, run) in &runs {
        for (what, a, b) in [("sin", &first.0, &run.0), ("cos", &first.1, &run.1), ("exp", &first.2, &run.2)] {
            for i in 0..xs.len() {
                assert_eq!(a[i].to_bits(), b[i].to_bits(), "{what}({:e}): scalar {:e}, {name} {:e}", xs[i], a[i], b[i]);
            }
        }
    }
    first
}

/// The spacing of doubles at `r` (subnormals share the smallest normal
/// binade's).
fn ulp64(r: f64) -> f64 {
    let biased = ((r.abs().to_bits() >> 52) as i64).max(1);
    if biased > 52 {
        f64::from_bits(((biased - 52) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (biased - 1))
    }
}

/// The spacing of floats at `r`, as a double.
fn ulp32(r: f64) -> f64 {
    let exponent = ((r.abs().to_bits() >> 52) as i64 - 1023).max(-126);
    ulp64(1.0) * ((exponent - 23 + 52) as f64).exp2()
}

/// Error of `y` in units in the last place of the reference `r`: 0 when
/// they are the same value (also both infinite or both NaN), infinite when
/// only one is finite or NaN.
fn err64(y: f64, r: f64) -> f64 {
    if y == r || (y.is_nan() && r.is_nan()) {
        0.0
    } else if !y.is_finite() || !r.is_finite() {
        f64::INFINITY
    } else {
        (y - r).abs() / ulp64(r)
    }
}

/// Error of the f32 `y` in units in the last place of f32 at the f64
/// reference `r` (the exact value to within 2⁻²⁹ ulp).
fn err32(y: f32, r: f64) -> f64 {
    let rounded = r as f32;
    if y == rounded || (y.is_nan() && r.is_nan()) {
        0.0
    } else if !y.is_finite() || !rounded.is_finite() {
        f64::INFINITY
    } else {
        (y as f64 - r).abs() / ulp32(r)
    }
}

/// Largest error over `xs` and where it is.
#[derive(Debug, Clone, Copy)]
struct Worst {
    err: f64,
    at: f64,
}

impl Worst {
    fn new() -> Self {
        Worst { err: 0.0, at: 0.0 }
    }
    fn add(&mut self, err: f64, at: f64) {
        if err > self.err || err.is_nan() {
            *self = Worst { err, at };
        }
    }
}

/// Seeded xorshift64 generator.
struct XorShift(u64);

impl XorShift {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (-53f64).exp2()
    }
    /// Uniform in [a, b).
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Random sign, magnitude log-uniform in [2^lo, 2^hi).
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let m = self.uniform(lo, hi).exp2();
        if self.next_u64() & 1 == 0 {
            m
        } else {
            -m
        }
    }
}

/// `n + 1` points evenly from `a` to `b`.
fn grid(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| a + (b - a) * (i as f64 / n as f64))
}

/// The doubles `steps` ulps either side of `x`, and `x`.
fn around(x: f64, steps: i64) -> impl Iterator<Item = f64> {
    (-steps..=steps).map(move |d| f64::from_bits((x.to_bits() as i64 + d) as u64))
}

/// Arguments for the sin/cos tests in f64: a dense grid over a few periods,
/// log-uniform magnitudes over the fast range and beyond, and the doubles
/// next to multiples of π/2 (where the reduction cancels most), including
/// the closest one below 2²⁰ (29π/2).
fn sin_cos_inputs_f64() -> Vec<f64> {
    let mut rng = XorShift(0x5eed_0001);
    let mut xs: Vec<f64> = grid(-20.0, 20.0, 100_000).collect();
    xs.extend((0..100_000).map(|_| rng.log_uniform(-30.0, 20.0)));
    xs.extend((0..2_000).map(|_| rng.log_uniform(20.0, 1000.0)));
    for _ in 0..4_000 {
        let k = (rng.next_u64() % 600_000) as f64;
        xs.extend(around(k * core::f64::consts::FRAC_PI_2, 3));
    }
    xs.extend(around(45.553093477052, 3));
    xs
}

#[test]
fn sin_cos_f64_within_its_bound_of_libm() {
    let xs = sin_cos_inputs_f64();
    let (s, c, _) = eval64(&xs);
    let (mut ws, mut wc) = (Worst::new(), Worst::new());
    for i in 0..xs.len() {
        let x = xs[i];
        ws.add(err64(s[i], libm::sin(x)), x);
        wc.add(err64(c[i], libm::cos(x)), x);
        if !(x.abs() < SIN_COS_F64_FAST_MAX) {
            assert_eq!((s[i].to_bits(), c[i].to_bits()), (libm::sin(x).to_bits(), libm::cos(x).to_bits()), "{x:e}");
        }
    }
    std::eprintln!("sin f64: {ws:?}, cos f64: {wc:?}");
    assert!(ws.err <= MAX_ULP_FROM_LIBM, "sin {ws:?}");
    assert!(wc.err <= MAX_ULP_FROM_LIBM, "cos {wc:?}");
}

/// Error of `y` in units in the last place of the exact value, given as
/// the nearest double and the exact value's offset from it in its ulps.
fn err_exact64(y: f64, (rounded, offset): (f64, f64)) -> f64 {
    ((y - rounded) / ulp64(rounded) - offset).abs()
}

#[test]
fn f64_kernels_within_their_bound_of_the_exact_value() {
    let xs: Vec<f64> = super::reference_f64::SIN_COS.iter().map(|r| r.0).collect();
    let (s, c, _) = eval64(&xs);
    let (mut ws, mut wc) = (Worst::new(), Worst::new());
    for (i, &(x, sin, cos)) in super::reference_f64::SIN_COS.iter().enumerate() {
        ws.add(err_exact64(s[i], sin), x);
        wc.add(err_exact64(c[i], cos), x);
    }
    let xs: Vec<f64> = super::reference_f64::EXP.iter().map(|r| r.0).collect();
    let (_, _, e) = eval64(&xs);
    let mut we = Worst::new();
    for (i, &(x, exp)) in super::reference_f64::EXP.iter().enumerate() {
        we.add(err_exact64(e[i], exp), x);
    }
    std::eprintln!("exact f64: sin {ws:?}, cos {wc:?}, exp {we:?}");
    assert!(ws.err.max(wc.err) <= SIN_COS_F64_MAX_ULP, "sin {ws:?}, cos {wc:?}");
    assert!(we.err <= EXP_F64_MAX_ULP, "exp {we:?}");
}

#[test]
fn sin_cos_f64_special_values() {
    let tiny = [0.0, f64::from_bits(1), 1e-310, f64::MIN_POSITIVE, 1e-200, 1e-9];
    let mut xs: Vec<f64> = tiny.iter().flat_map(|&x| [x, -x]).collect();
    xs.extend([f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, -f64::MAX, 1e22, 1048576.0]);
    let (s, c, _) = eval64(&xs);
    for (i, &x) in xs.iter().take(2 * tiny.len()).enumerate() {
        assert_eq!(s[i].to_bits(), x.to_bits(), "sin({x:e}) is x");
        assert_eq!(c[i], 1.0, "cos({x:e}) is 1");
    }
    for i in 2 * tiny.len()..2 * tiny.len() + 4 {
        assert!(s[i].is_nan() && c[i].is_nan(), "sin, cos({:e}) are NaN", xs[i]);
    }
    for i in 2 * tiny.len() + 4..xs.len() {
        let (rs, rc) = libm::sincos(xs[i]);
        assert_eq!((s[i].to_bits(), c[i].to_bits()), (rs.to_bits(), rc.to_bits()), "{:e}", xs[i]);
    }
    let exact = [1.0, core::f64::consts::FRAC_PI_6, core::f64::consts::FRAC_PI_2, core::f64::consts::PI];
    let (s, c, _) = eval64(&exact);
    // sin(fl(π/6)) = 0.5 − 0.9·2⁻⁵⁴: 0.5 like libm, 0.9 ulp (of the binade
    // below) from the exact value.
    assert!(err64(s[1], 0.49999999999999994) <= 1.0);
    assert_eq!(s[2], 1.0);
    assert_eq!(c[2], 6.123233995736766e-17); // cos(fl(π/2)) = π/2 − fl(π/2)
    assert_eq!(s[3], 1.2246467991473532e-16); // sin(fl(π)) = π − fl(π)
    assert_eq!(c[3], -1.0);
    assert!(err64(s[0], 0.8414709848078965) <= 0.5 && err64(c[0], 0.5403023058681398) <= 0.5);
}

#[test]
fn sin_cos_f64_symmetry() {
    let xs = sin_cos_inputs_f64();
    let neg: Vec<f64> = xs.iter().map(|&x| -x).collect();
    let (s, c, _) = eval64(&xs);
    let (sn, cn, _) = eval64(&neg);
    for i in (0..xs.len()).filter(|&i| !xs[i].is_nan()) {
        assert_eq!(sn[i].to_bits(), (-s[i]).to_bits(), "sin(-{:e})", xs[i]);
        assert_eq!(cn[i].to_bits(), c[i].to_bits(), "cos(-{:e})", xs[i]);
    }
}

/// Arguments for the exp tests in f64: a dense grid over the whole finite
/// range, the subnormal results densely, random samples, small arguments,
/// and the doubles at the overflow and underflow thresholds.
fn exp_inputs_f64() -> Vec<f64> {
    let mut rng = XorShift(0x5eed_0002);
    let mut xs: Vec<f64> = grid(-750.0, 712.0, 200_000).collect();
    xs.extend(grid(-745.2, -708.0, 50_000));
    xs.extend(grid(-2.0, 2.0, 50_000));
    xs.extend((0..100_000).map(|_| rng.uniform(-746.0, 710.0)));
    xs.extend((0..50_000).map(|_| rng.log_uniform(-60.0, 0.0)));
    xs.extend(around(709.782712893384, 100));
    xs.extend(around(-708.3964185322641, 100));
    xs.extend(around(-745.1332191019411, 100));
    xs.extend(around(-744.4400719213812, 100));
    xs
}

#[test]
fn exp_f64_within_its_bound_of_libm() {
    let xs = exp_inputs_f64();
    let (_, _, e) = eval64(&xs);
    let mut w = Worst::new();
    for i in 0..xs.len() {
        w.add(err64(e[i], libm::exp(xs[i])), xs[i]);
    }
    std::eprintln!("exp f64: {w:?}");
    assert!(w.err <= MAX_ULP_FROM_LIBM, "{w:?}");
}

#[test]
fn exp_f64_special_values() {
    let xs = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e-300,
        -1e-300,
        5e-324,
        710.0,
        1e300,
        -746.0,
        -1e300,
    ];
    let (_, _, e) = eval64(&xs);
    assert_eq!(e[0], 1.0);
    assert_eq!(e[1], 1.0);
    assert!(err64(e[2], core::f64::consts::E) <= 1.0); // libm's value, 0.67 ulp above e
    assert_eq!(e[3], 0.36787944117144233);
    assert!(e[4].is_nan());
    assert_eq!(e[5], f64::INFINITY);
    assert_eq!(e[6].to_bits(), 0.0f64.to_bits());
    assert!(e[7..10].iter().all(|&y| y == 1.0));
    assert!(e[10..12].iter().all(|&y| y == f64::INFINITY));
    assert!(e[12..14].iter().all(|&y| y.to_bits() == 0));
    // Gradual underflow: exp(−745.13) is the smallest subnormal (ties to
    // even below it), exp(fl(ln of the smallest normal)) that normal.
    let (_, _, e) = eval64(&[-745.13, -745.14, -708.3964185322641, -740.0]);
    assert_eq!(e[0], 5e-324);
    assert_eq!(e[1], 0.0);
    assert!(err64(e[2], libm::exp(-708.3964185322641)) <= 1.0 && (e[2] / f64::MIN_POSITIVE - 1.0).abs() < 1e-12);
    assert_eq!(e[3], libm::exp(-740.0));
}

/// Arguments for the sin/cos tests in f32.
fn sin_cos_inputs_f32() -> Vec<f32> {
    let mut rng = XorShift(0x5eed_0003);
    let mut xs: Vec<f32> = grid(-20.0, 20.0, 100_000).map(|x| x as f32).collect();
    xs.extend((0..100_000).map(|_| rng.log_uniform(-20.0, 10.0) as f32));
    xs.extend((0..2_000).map(|_| rng.log_uniform(10.0, 120.0) as f32));
    for k in 0..=652 {
        let x = (k as f64 * core::f64::consts::FRAC_PI_2) as f32;
        xs.extend((-3i32..=3).map(|d| f32::from_bits((x.to_bits() as i32 + d) as u32)));
    }
    xs
}

#[test]
fn sin_cos_f32_within_its_bound_of_the_exact_value() {
    let xs = sin_cos_inputs_f32();
    let (s, c, _) = eval32(&xs);
    let (mut ws, mut wc) = (Worst::new(), Worst::new());
    for i in 0..xs.len() {
        let x = xs[i];
        if x.abs() < SIN_COS_F32_FAST_MAX {
            ws.add(err32(s[i], libm::sin(x as f64)), x as f64);
            wc.add(err32(c[i], libm::cos(x as f64)), x as f64);
        } else {
            let (rs, rc) = libm::sincosf(x);
            assert_eq!((s[i].to_bits(), c[i].to_bits()), (rs.to_bits(), rc.to_bits()), "{x:e}");
        }
    }
    std::eprintln!("sin f32: {ws:?}, cos f32: {wc:?}");
    assert!(ws.err <= SIN_COS_F32_MAX_ULP, "sin {ws:?}");
    assert!(wc.err <= SIN_COS_F32_MAX_ULP, "cos {wc:?}");
}

#[test]
fn sin_cos_f32_special_values_and_symmetry() {
    let tiny = [0.0f32, f32::from_bits(1), 1e-40, f32::MIN_POSITIVE, 1e-20, 1e-5];
    let mut xs: Vec<f32> = tiny.iter().flat_map(|&x| [x, -x]).collect();
    xs.extend([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, 1e10, 1024.0, -1024.0]);
    let (s, c, _) = eval32(&xs);
    for (i, &x) in xs.iter().take(2 * tiny.len()).enumerate() {
        assert_eq!(s[i].to_bits(), x.to_bits(), "sin({x:e}) is x");
        assert_eq!(c[i], 1.0, "cos({x:e}) is 1");
    }
    for i in 2 * tiny.len()..2 * tiny.len() + 3 {
        assert!(s[i].is_nan() && c[i].is_nan(), "sin, cos({:e}) are NaN", xs[i]);
    }
    for i in 2 * tiny.len() + 3..xs.len() {
        let (rs, rc) = libm::sincosf(xs[i]);
        assert_eq!((s[i].to_bits(), c[i].to_bits()), (rs.to_bits(), rc.to_bits()), "{:e}", xs[i]);
    }
    let xs = sin_cos_inputs_f32();
    let neg: Vec<f32> = xs.iter().map(|&x| -x).collect();
    let (s, c, _) = eval32(&xs);
    let (sn, cn, _) = eval32(&neg);
    for i in (0..xs.len()).filter(|&i| !xs[i].is_nan()) {
        assert_eq!(sn[i].to_bits(), (-s[i]).to_bits(), "sin(-{:e})", xs[i]);
        assert_eq!(cn[i].to_bits(), c[i].to_bits(), "cos(-{:e})", xs[i]);
    }
}

/// Arguments for the exp tests in f32.
fn exp_inputs_f32() -> Vec<f32> {
    let mut rng = XorShift(0x5eed_0004);
    let mut xs: Vec<f32> = grid(-106.0, 90.0, 200_000).map(|x| x as f32).collect();
    xs.extend(grid(-104.0, -87.0, 50_000).map(|x| x as f32));
    xs.extend((0..100_000).map(|_| rng.uniform(-105.0, 89.0) as f32));
    xs.extend((0..50_000).map(|_| rng.log_uniform(-30.0, 0.0) as f32));
    for edge in [88.72284f32, -87.33655, -103.27893, -103.97208] {
        xs.extend((-100i32..=100).map(|d| f32::from_bits((edge.to_bits() as i32 + d) as u32)));
    }
    xs
}

#[test]
fn exp_f32_within_its_bound_of_the_exact_value() {
    let xs = exp_inputs_f32();
    let (_, _, e) = eval32(&xs);
    let mut w = Worst::new();
    for i in 0..xs.len() {
        w.add(err32(e[i], libm::exp(xs[i] as f64)), xs[i] as f64);
    }
    std::eprintln!("exp f32: {w:?}");
    assert!(w.err <= EXP_F32_MAX_ULP, "{w:?}");
}

#[test]
fn exp_f32_special_values() {
    let xs = [0.0f32, -0.0, 1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e-30, f32::from_bits(1), 89.0, -105.0];
    let (_, _, e) = eval32(&xs);
    assert_eq!(e[0], 1.0);
    assert_eq!(e[1], 1.0);
    assert_eq!(e[2], core::f32::consts::E);
    assert!(e[3].is_nan());
    assert_eq!(e[4], f32::INFINITY);
    assert_eq!(e[5].to_bits(), 0);
    assert_eq!((e[6], e[7]), (1.0, 1.0));
    assert_eq!(e[8], f32::INFINITY);
    assert_eq!(e[9].to_bits(), 0);
}

/// Every f32 in `[lo, hi)` by bits, `kernel` against `reference`, on the
/// instruction set `Arch` picks, split over the machine's threads: the
/// largest error of each output.
fn exhaustive_f32(lo: f32, hi: f32, kernel: fn(&[f32]) -> Vec<Vec<f32>>, reference: fn(f64) -> Vec<f64>) -> Vec<Worst> {
    let (a, b) = (lo.to_bits() as u64, hi.to_bits() as u64);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    let per = (b - a).div_ceil(threads);
    let handles: Vec<_> = (0..threads)
        .map(|t| {
            std::thread::spawn(move || {
                let mut worst: Vec<Worst> = Vec::new();
                let end = (a + (t + 1) * per).min(b);
                let mut start = a + t * per;
                while start < end {
                    let stop = (start + (1 << 16)).min(end);
                    let xs: Vec<f32> = (start..stop).map(|u| f32::from_bits(u as u32)).collect();
                    let ys = kernel(&xs);
                    worst.resize(ys.len(), Worst::new());
                    for (i, &x) in xs.iter().enumerate() {
                        let rs = reference(x as f64);
                        for (j, y) in ys.iter().enumerate() {
                            worst[j].add(err32(y[i], rs[j]), x as f64);
                        }
                    }
                    start = stop;
                }
                worst
            })
        })
        .collect();
    let mut worst: Vec<Worst> = Vec::new();
    for h in handles {
        let w = h.join().unwrap_or_default();
        worst.resize(w.len(), Worst::new());
        for (a, b) in worst.iter_mut().zip(w) {
            a.add(b.err, b.at);
        }
    }
    worst
}

/// Every non-negative f32 of the fast range (the negative ones are their
/// mirror image, see the symmetry test). Long: run with
/// `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn sin_cos_f32_exhaustive() {
    let w = exhaustive_f32(
        0.0,
        SIN_COS_F32_FAST_MAX,
        |xs| {
            let (s, c, _) = pulp::Arch::new().dispatch(Eval32(xs));
            vec![s, c]
        },
        |x| vec![libm::sin(x), libm::cos(x)],
    );
    std::eprintln!("exhaustive sin f32: {:?}, cos f32: {:?}", w[0], w[1]);
    assert!(w.iter().all(|w| w.err <= SIN_COS_F32_MAX_ULP), "{w:?}");
}

/// Every f32 whose exp is neither 0 nor +∞ by a margin. Long: run with
/// `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn exp_f32_exhaustive() {
    let kernel = |xs: &[f32]| vec![pulp::Arch::new().dispatch(Eval32(xs)).2];
    let reference = |x: f64| vec![libm::exp(x)];
    let up = exhaustive_f32(0.0, c32::EXP_INF_ABOVE, kernel, reference);
    let down = exhaustive_f32(-0.0, c32::EXP_ZERO_BELOW, kernel, reference);
    std::eprintln!("exhaustive exp f32: x >= 0 {:?}, x <= 0 {:?}", up[0], down[0]);
    assert!(up[0].err <= EXP_F32_MAX_ULP && down[0].err <= EXP_F32_MAX_ULP);
}
