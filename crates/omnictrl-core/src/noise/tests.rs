use super::butterworth::{Butterworth, MIN_CYCLES_PER_SAMPLE, STATES};
use super::*;

/// `(bandwidth Hz, dt s)` pairs from a slow filter to one near Nyquist.
const DESIGNS: [(f64, f64); 5] = [(2.0, 1e-3), (0.05, 1e-3), (20.0, 1e-3), (5.0, 0.02), (240.0, 1e-3)];

#[test]
fn the_filter_is_3_db_down_at_the_cut_off_and_passes_dc() {
    for (bw, dt) in DESIGNS {
        let f = Butterworth::new(bw, dt).unwrap();
        assert!((f.power_gain(bw * dt) - 0.5).abs() < 1e-9, "{bw} Hz at {dt} s: {}", f.power_gain(bw * dt));
        // 1 + a1 + a2 = 4 K^2 / a0 cancels: its relative rounding grows as 1 / K^2.
        assert!((f.power_gain(0.0) - 1.0).abs() < 1e-6, "{bw} Hz at {dt} s: {}", f.power_gain(0.0));
        // Butterworth of order 4: |H|^2 = 1 / (1 + (f / fc)^8) in the pre-warped frequency.
        let warp = |c: f64| libm::tan(core::f64::consts::PI * c) / libm::tan(core::f64::consts::PI * bw * dt);
        for ratio in [0.3, 0.8, 1.5, 1.9] {
            let c = (ratio * bw * dt).min(0.49);
            let want = 1.0 / (1.0 + libm::pow(warp(c), 8.0));
            assert!((f.power_gain(c) - want).abs() < 1e-6 * want.max(1e-3), "{bw} Hz x {ratio}");
        }
    }
}

#[test]
fn the_gain_is_the_energy_of_the_impulse_response() {
    for (bw, dt) in DESIGNS {
        let f = Butterworth::new(bw, dt).unwrap();
        let mut r = [0.0; STATES];
        let mut energy = 0.0;
        for k in 0..400_000 {
            let h = f.step(&mut r, if k == 0 { 1.0 } else { 0.0 });
            energy += h * h;
        }
        let gain = libm::sqrt(energy);
        assert!((f.gain() - gain).abs() < 1e-9 * gain, "{bw} Hz at {dt} s: {} vs {gain}", f.gain());
    }
}

#[test]
fn the_range_of_cut_offs_is_checked() {
    for (bw, dt) in [(500.0, 1e-3), (600.0, 1e-3), (0.0, 1e-3), (-1.0, 1e-3), (f64::NAN, 1e-3), (1e-3, 1e-3)] {
        let err = Butterworth::new(bw, dt).unwrap_err();
        assert_eq!(err.field(), "disturbance.noise_bandwidth", "{bw} Hz");
    }
    assert_eq!(Butterworth::new(2.0, 0.0).unwrap_err().field(), "sim.dt");
    // The smallest cut-off designs a filter of finite, positive gain.
    let f = Butterworth::new(MIN_CYCLES_PER_SAMPLE / 1e-3, 1e-3).unwrap();
    assert!(f.gain() > 0.0 && f.gain().is_finite());
    assert!((f.power_gain(MIN_CYCLES_PER_SAMPLE) - 0.5).abs() < 1e-4);
}

#[test]
fn white_noise_is_keyed_and_zero_where_its_std_is() {
    let w = White::new(5, [0.1, 0.0, 0.2], [0.0, 0.3, 0.0]).unwrap();
    let (q, v) = w.at::<f64>(17);
    assert!(q[0] != 0.0 && q[1] == 0.0 && q[2] != 0.0);
    assert!(v[0] == 0.0 && v[1] != 0.0 && v[2] == 0.0);
    assert_eq!(w.at::<f64>(17), (q, v), "a function of k");
    assert_ne!(White::new(6, [0.1, 0.0, 0.2], [0.0; 3]).unwrap().at::<f64>(17).0, q);
    // The streams of q's axes are not the same stream scaled.
    assert_ne!(q[0] / 0.1, q[2] / 0.2);
    // q and V of one axis are the two halves of one pair: independent, each
    // the same whatever the other's std.
    let both = White::new(5, [0.1, 0.0, 0.2], [0.3, 0.3, 0.0]).unwrap().at::<f64>(17);
    assert_eq!(both.0, q);
    assert_eq!(both.1[1], v[1]);
    let f32_q = w.at::<f32>(17).0;
    assert_eq!(f32_q[0], q[0] as f32, "f32 reads the f64 draw, rounded");
    assert_eq!(White::new(1, [-0.1, 0.0, 0.0], [0.0; 3]).unwrap_err().field(), "noise.q_std");
    assert_eq!(White::new(1, [0.0; 3], [0.0, f64::INFINITY, 0.0]).unwrap_err().field(), "noise.V_std");
}

fn record(noise: &BandLimited, n: usize) -> impl Iterator<Item = Vec3<f64>> + '_ {
    let mut state = noise.start();
    (0..n).map(move |_| noise.next(&mut state))
}

#[test]
fn band_limited_noise_has_its_standard_deviation_from_the_start() {
    // 400 runs of 50 periods: the spread across runs at each of the first
    // periods is noise_std already (no warm-up), on each axis.
    let (runs, periods) = (400u64, 50usize);
    let std = [0.2, 0.05, 0.0];
    let mut sum2 = [[0.0; 3]; 50];
    for seed in 0..runs {
        let n = BandLimited::new(seed, std, 2.0, 1e-3).unwrap();
        for (k, x) in record(&n, periods).enumerate() {
            for i in 0..3 {
                sum2[k][i] += x[i] * x[i];
            }
        }
    }
    for k in [0, 1, 10, 49] {
        for i in 0..2 {
            let s = libm::sqrt(sum2[k][i] / runs as f64);
            // 400 runs: the standard error of a standard deviation is 3.5 %.
            assert!((s / std[i] - 1.0).abs() < 0.1, "period {k}, axis {i}: {s}");
        }
        assert_eq!(sum2[k][2], 0.0);
    }
}

#[test]
fn a_shorter_run_is_the_prefix_of_a_longer_one_and_the_seed_changes_everything() {
    let n = BandLimited::new(9, [0.2; 3], 2.0, 1e-3).unwrap();
    let long: [Vec3<f64>; 300] = {
        let mut it = record(&n, 300);
        core::array::from_fn(|_| it.next().unwrap())
    };
    assert!(record(&n, 100).zip(long.iter()).all(|(a, b)| a == *b));
    let other = BandLimited::new(10, [0.2; 3], 2.0, 1e-3).unwrap();
    assert!(record(&other, 300).zip(long.iter()).all(|(a, b)| a.iter().zip(b).all(|(x, y)| x != y)));
    // Axes with the same std are different streams.
    assert!(long.iter().all(|x| x[0] != x[1] && x[1] != x[2]));
}

#[test]
fn the_loop_sees_the_samples_interpolated() {
    let n = Signals { measurement: None, disturbance: Some(BandLimited::new(2, [0.2; 3], 2.0, 1e-3).unwrap()) };
    let samples: [Vec3<f64>; 3] = {
        let mut it = record(n.disturbance.as_ref().unwrap(), 3);
        core::array::from_fn(|_| it.next().unwrap())
    };
    let mut state = <Signals as Noise<f64>>::start(&n);
    let first = Noise::<f64>::segment(&n, &mut state, 0.0, 1e-3).unwrap();
    assert_eq!((first.eval(0.0), first.eval(1e-3)), (samples[0], samples[1]));
    let second = Noise::<f64>::segment(&n, &mut state, 1e-3, 1e-3).unwrap();
    assert_eq!(second.start, samples[1]);
    let mid = second.eval(1.5e-3);
    for i in 0..3 {
        assert!((mid[i] - 0.5 * (samples[1][i] + samples[2][i])).abs() < 1e-15);
    }
    let none = Signals::default();
    assert!(Noise::<f64>::segment(&none, &mut <Signals as Noise<f64>>::start(&none), 0.0, 1e-3).is_none());
}

/// FNV-1a of the bits of the first 1000 samples of every signal of seed 1:
/// the core's own arithmetic, the same on every target (the firmware checks
/// the same samples on a Cortex-M4F).
#[test]
fn the_first_samples_are_the_same_on_every_target() {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for byte in x.to_bits().to_le_bytes() {
            hash = (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let band = BandLimited::new(1, [0.2; 3], 2.0, 1e-3).unwrap();
    let white = White::new(1, [0.005; 3], [0.02; 3]).unwrap();
    for (k, d) in record(&band, 1000).enumerate() {
        let (q, v) = white.at::<f64>(k);
        d.iter().chain(&q).chain(&v).for_each(|&x| eat(x));
    }
    assert_eq!(hash, GOLDEN_FNV1A, "{hash:#018x}");
}

/// See [`the_first_samples_are_the_same_on_every_target`].
const GOLDEN_FNV1A: u64 = 0x851c_99f5_72f1_cad5;
