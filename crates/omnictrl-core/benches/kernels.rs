//! The vectorised kernels over a buffer of 4096 values against the scalar
//! `libm` loop, f64 and f32.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use omnictrl_core::lanes::kernels::{exp_f32s, exp_f64s, sin_cos_f32s, sin_cos_f64s};
use pulp::{Simd, WithSimd};
use std::hint::black_box;

const N: usize = 4096;

/// `sin_cos` or `exp` of every value of `xs` into `a` (and `b`).
struct Run<'a, T> {
    xs: &'a [T],
    a: &'a mut [T],
    b: &'a mut [T],
    exp: bool,
}

impl WithSimd for Run<'_, f64> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let (xs, _) = S::as_simd_f64s(self.xs);
        let (a, _) = S::as_mut_simd_f64s(self.a);
        let (b, _) = S::as_mut_simd_f64s(self.b);
        for ((x, a), b) in xs.iter().zip(a).zip(b) {
            if self.exp {
                *a = exp_f64s(simd, *x);
            } else {
                (*a, *b) = sin_cos_f64s(simd, *x);
            }
        }
    }
}

impl WithSimd for Run<'_, f32> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let (xs, _) = S::as_simd_f32s(self.xs);
        let (a, _) = S::as_mut_simd_f32s(self.a);
        let (b, _) = S::as_mut_simd_f32s(self.b);
        for ((x, a), b) in xs.iter().zip(a).zip(b) {
            if self.exp {
                *a = exp_f32s(simd, *x);
            } else {
                (*a, *b) = sin_cos_f32s(simd, *x);
            }
        }
    }
}

fn benches(c: &mut Criterion) {
    let arch = pulp::Arch::new();
    // Angles over a few turns, exponents over a wide range: the fast paths.
    let angles64: Vec<f64> = (0..N).map(|i| (i as f64 * 0.7548776662466927) % 40.0 - 20.0).collect();
    let powers64: Vec<f64> = (0..N).map(|i| (i as f64 * 0.5698402909980532) % 100.0 - 50.0).collect();
    let angles32: Vec<f32> = angles64.iter().map(|&x| x as f32).collect();
    let powers32: Vec<f32> = powers64.iter().map(|&x| x as f32).collect();
    let (mut a64, mut b64) = (vec![0.0f64; N], vec![0.0f64; N]);
    let (mut a32, mut b32) = (vec![0.0f32; N], vec![0.0f32; N]);

    let mut g = c.benchmark_group("kernels");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("sin_cos_f64/simd", |bench| {
        bench.iter(|| arch.dispatch(Run { xs: black_box(&angles64), a: &mut a64, b: &mut b64, exp: false }))
    });
    g.bench_function("sin_cos_f64/libm", |bench| {
        bench.iter(|| {
            for ((x, a), b) in black_box(&angles64).iter().zip(&mut a64).zip(&mut b64) {
                (*a, *b) = libm::sincos(*x);
            }
        })
    });
    g.bench_function("exp_f64/simd", |bench| {
        bench.iter(|| arch.dispatch(Run { xs: black_box(&powers64), a: &mut a64, b: &mut b64, exp: true }))
    });
    g.bench_function("exp_f64/libm", |bench| {
        bench.iter(|| {
            for (x, a) in black_box(&powers64).iter().zip(&mut a64) {
                *a = libm::exp(*x);
            }
        })
    });
    g.bench_function("sin_cos_f32/simd", |bench| {
        bench.iter(|| arch.dispatch(Run { xs: black_box(&angles32), a: &mut a32, b: &mut b32, exp: false }))
    });
    g.bench_function("sin_cos_f32/libm", |bench| {
        bench.iter(|| {
            for ((x, a), b) in black_box(&angles32).iter().zip(&mut a32).zip(&mut b32) {
                (*a, *b) = libm::sincosf(*x);
            }
        })
    });
    g.bench_function("exp_f32/simd", |bench| {
        bench.iter(|| arch.dispatch(Run { xs: black_box(&powers32), a: &mut a32, b: &mut b32, exp: true }))
    });
    g.bench_function("exp_f32/libm", |bench| {
        bench.iter(|| {
            for (x, a) in black_box(&powers32).iter().zip(&mut a32) {
                *a = libm::expf(*x);
            }
        })
    });
    g.finish();
    black_box((&a64, &b64, &a32, &b32));
}

criterion_group!(kernels, benches);
criterion_main!(kernels);
