//! The core against golden data: the paper scenario's first 5 s as computed
//! by the project's independent numpy transcription of the equations
//! (`tests/golden/generate.py` regenerates the file). Both f64 and f32.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use omnictrl_core::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{simulate, NoNoise, SimSpec};
use omnictrl_core::{Controller, ControllerParams, ParamGroup, Plant, PlantParams, Real};

const GOLDEN: &str = include_str!("../../../tests/golden/paper_5s.csv");

/// Golden rows: (column names, rows of values).
fn golden() -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = GOLDEN.lines();
    let header = lines.next().unwrap().split(',').map(str::to_owned).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

/// Runs the paper scenario for 5 s and returns, for every 10th row, the
/// golden columns t, q, V, tau, e1, e2.
fn run<T: Real>() -> Vec<Vec<f64>> {
    let plant = Plant::<T>::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
    let ctrl = Controller::<T>::new(ControllerParams::paper()).unwrap();
    let reference = Sinusoid::<T>::paper();
    let (q0, v0) = ([T::lit(0.4), T::lit(-0.4), T::lit(0.3)], [T::lit(0.1); 3]);
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(T::zero()), &Default::default());
    let spec = SimSpec { dt: T::lit(1e-3), substeps: 1, n_steps: 5000 };
    let mut out = Vec::new();
    let f = |v: &[T; 3]| v.iter().map(|x| x.to_f64_lossless()).collect::<Vec<_>>();
    simulate(&plant, &ctrl, &reference, &SinusoidDisturbance::paper(), &NoNoise, &spec, &q0, &v0, &mut state, |r| {
        if r.k % 10 == 0 {
            let mut row = vec![r.t.to_f64_lossless()];
            let tau = omnictrl_core::wheels::first3(&r.out.tau);
            for v in [&r.q, &r.v, &tau, &r.out.report.e1, &r.out.report.e2] {
                row.extend(f(v));
            }
            out.push(row);
        }
    });
    out
}

#[test]
fn f64_matches_golden_data() {
    let (header, rows) = golden();
    assert_eq!(header[..4], ["t", "x", "y", "theta"]);
    let got = run::<f64>();
    assert_eq!(got.len(), rows.len());
    let mut worst = [0.0f64; 16];
    for (g, w) in got.iter().zip(&rows) {
        for (c, (a, b)) in g.iter().zip(w).enumerate() {
            worst[c] = worst[c].max((a - b).abs());
        }
    }
    // q and V agree to rounding; tau carries the sqrt of (24) near zero.
    for (c, name) in header.iter().enumerate() {
        assert!(worst[c] < 1e-9, "{name}: {}", worst[c]);
    }
}

#[test]
fn f32_tracks_the_golden_data() {
    let (header, rows) = golden();
    let got = run::<f32>();
    for (c, name) in header.iter().enumerate().skip(1).take(6) {
        let worst = got.iter().zip(&rows).map(|(g, w)| (g[c] - w[c]).abs()).fold(0.0, f64::max);
        // Single precision over 5,000 steps: measured 4e-7 (q) and 5e-6 (V).
        assert!(worst < 1e-4, "{name}: {worst}");
    }
}
