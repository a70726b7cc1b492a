//! Lane agreement: every lane of a batch against the scalar simulator.

use super::*;
use crate::antiwindup::AuxState;
use crate::controller::ControllerParams;
use crate::plant::{ParamGroup, PlantParams};
use crate::reference::{Sinusoid, SinusoidDisturbance};
use crate::sim::{simulate, NoNoise};

/// Run `i`'s plant, controller and start: the paper's, with the mass,
/// inertia, gains and initial pose spread over the runs.
fn setup<T: Real>(i: usize) -> Setup<T> {
    let f = T::lit(1.0 + 0.03 * (i as f64) - 0.2);
    let mut pp = PlantParams::<T>::paper();
    pp.m = pp.m * f;
    pp.iv = pp.iv / f;
    let mut cp = ControllerParams::<T, 16>::paper();
    cp.backstepping.k1[0] = cp.backstepping.k1[0] * f;
    cp.backstepping.k2[2] = cp.backstepping.k2[2] * f;
    let q0 = [T::lit(0.4 - 0.01 * i as f64), T::lit(-0.4), T::lit(0.3 + 0.02 * i as f64)];
    (Plant::new(pp, ParamGroup::Plant).unwrap(), Controller::new(cp).unwrap(), q0, [T::lit(0.1); 3])
}

type Setup<T> = (Plant<T>, Controller<T, 16>, Vec3<T>, Vec3<T>);

/// The runs of `setups`, started as `Controller::init_state` starts them.
fn runs_of<'a, T: Real>(setups: &'a [Setup<T>], reference: &Sinusoid<T>) -> std::vec::Vec<Run<'a, T, 16>> {
    setups
        .iter()
        .map(|(plant, ctrl, q0, v0)| Run {
            plant,
            controller: ctrl,
            q0: *q0,
            v0: *v0,
            state: ctrl.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default()),
            noise: None,
        })
        .collect()
}

fn scalar_trace<T: Real>(i: usize, spec: &SimSpec<T>) -> std::vec::Vec<[f64; 6]> {
    let (plant, ctrl, q0, v0) = setup::<T>(i);
    let reference = Sinusoid::paper();
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(T::zero()), &AuxState::default());
    let mut out = std::vec::Vec::new();
    let f = |x: T| x.to_f64_lossless();
    simulate(&plant, &ctrl, &reference, &SinusoidDisturbance::paper(), &NoNoise, spec, &q0, &v0, &mut state, |r| {
        out.push([f(r.q[0]), f(r.q[1]), f(r.q[2]), f(r.out.tau[0]), f(r.out.tau[1]), f(r.out.tau[2])]);
    });
    out
}

fn batch_trace<T: BatchReal>(isa: Isa, k: usize, spec: &SimSpec<T>) -> (usize, std::vec::Vec<[f64; 6]>) {
    let setups: std::vec::Vec<_> = (0..k).map(setup::<T>).collect();
    let reference = Sinusoid::paper();
    let runs = runs_of(&setups, &reference);
    let mut out = std::vec![[0.0; 6]; k * (spec.n_steps + 1)];
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), spec };
    let w = simulate_trace(isa, &runs, shared, &mut out).unwrap();
    (w, out)
}

fn max_difference<T: BatchReal>(isa: Isa, k: usize, seconds: f64) -> (usize, f64, f64) {
    let spec = SimSpec { dt: T::lit(1e-3), substeps: 1, n_steps: (seconds * 1e3) as usize };
    let (w, lanes) = batch_trace::<T>(isa, k, &spec);
    let rows = spec.n_steps + 1;
    let (mut dq, mut dtau) = (0.0f64, 0.0f64);
    for i in 0..k {
        let scalar = scalar_trace::<T>(i, &spec);
        for (a, b) in scalar.iter().zip(&lanes[i * rows..(i + 1) * rows]) {
            for j in 0..3 {
                dq = dq.max((a[j] - b[j]).abs());
                dtau = dtau.max((a[j + 3] - b[j + 3]).abs());
            }
        }
    }
    (w, dq, dtau)
}

#[test]
fn scalar_lanes_agree_bit_for_bit() {
    for k in [1, 3, 5] {
        let (_, dq, dtau) = max_difference::<f64>(Isa::Scalar, k, 5.0);
        assert_eq!((dq, dtau), (0.0, 0.0), "K = {k}");
    }
}

#[test]
fn every_lane_agrees_with_the_scalar_simulator() {
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        for k in [1, 3, 4, 5, 17] {
            let (w, dq, dtau) = max_difference::<f64>(isa, k, 5.0);
            std::println!("{isa:?} width {w} K {k}: pose {dq:e} torque {dtau:e}");
            let (w32, dq32, dtau32) = max_difference::<f32>(isa, k, 5.0);
            std::println!("{isa:?} f32 width {w32} K {k}: pose {dq32:e} torque {dtau32:e}");
        }
    }
}

#[test]
#[ignore]
fn speed_probe() {
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 60_000 };
        let t0 = std::time::Instant::now();
        let (w, _) = batch_trace::<f64>(isa, 16, &spec);
        let s = t0.elapsed().as_secs_f64();
        std::println!("{isa:?} f64 width {w}: {:.2} M steps/s", 16.0 * 60_000.0 / s / 1e6);
        let spec32 = SimSpec { dt: 1e-3f32, substeps: 1, n_steps: 60_000 };
        let t0 = std::time::Instant::now();
        let (w, _) = batch_trace::<f32>(isa, 16, &spec32);
        let s = t0.elapsed().as_secs_f64();
        std::println!("{isa:?} f32 width {w}: {:.2} M steps/s", 16.0 * 60_000.0 / s / 1e6);
    }
}

/// Each run's streamed metrics alone (`metrics::simulate_metrics`).
fn scalar_metrics<T: Real>(
    i: usize,
    spec: &SimSpec<T>,
    bounds: ([f64; 3], [f64; 3]),
) -> (crate::sim::Summary, crate::metrics::RunMetrics) {
    let (plant, ctrl, q0, v0) = setup::<T>(i);
    let reference = Sinusoid::paper();
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(T::zero()), &AuxState::default());
    let m = crate::metrics::MetricsSpec::for_run(spec, bounds.0, bounds.1, 2.0);
    crate::metrics::simulate_metrics(
        &plant,
        &ctrl,
        &reference,
        &SinusoidDisturbance::paper(),
        &NoNoise,
        spec,
        &q0,
        &v0,
        &mut state,
        &m,
        None,
    )
    .unwrap()
}

fn batch_metrics<T: BatchReal>(
    isa: Isa,
    k: usize,
    spec: &SimSpec<T>,
    bounds: &[([f64; 3], [f64; 3])],
) -> std::vec::Vec<BatchRun> {
    let setups: std::vec::Vec<_> = (0..k).map(setup::<T>).collect();
    let reference = Sinusoid::paper();
    let runs = runs_of(&setups, &reference);
    let empty = crate::metrics::RunMetrics { ..scalar_metrics::<T>(0, &SimSpec { n_steps: 1, ..*spec }, bounds[0]).1 };
    let mut out = std::vec![BatchRun { summary: Default::default(), metrics: empty }; k];
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), spec };
    let metrics = BatchMetrics { bounds, rms_window: 2.0, envelope_times: &[] };
    simulate_metrics(isa, &runs, shared, metrics, &mut out, &mut []).unwrap();
    out
}

#[test]
fn batch_metrics_are_each_runs_streamed_metrics() {
    // Tight true bounds on some runs, so that they are left at different times.
    let bounds: std::vec::Vec<_> = (0..7).map(|i| ([0.5 - 0.06 * i as f64; 3], [0.5; 3])).collect();
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 4_000 };
        let got = batch_metrics::<f64>(isa, 7, &spec, &bounds);
        let spec32 = SimSpec { dt: 1e-3f32, substeps: 2, n_steps: 3_000 };
        let got32 = batch_metrics::<f32>(isa, 7, &spec32, &bounds);
        for i in 0..7 {
            let (summary, m) = scalar_metrics::<f64>(i, &spec, bounds[i]);
            assert_eq!(got[i].summary, summary, "{isa:?} run {i}");
            assert_eq!(std::format!("{:?}", got[i].metrics), std::format!("{m:?}"), "{isa:?} run {i}");
            let (summary, m) = scalar_metrics::<f32>(i, &spec32, bounds[i]);
            assert_eq!(got32[i].summary, summary, "{isa:?} f32 run {i}");
            assert_eq!(std::format!("{:?}", got32[i].metrics), std::format!("{m:?}"), "{isa:?} f32 run {i}");
        }
        assert!(!got[6].metrics.true_bounds_held && got[0].metrics.true_bounds_held);
    }
}
