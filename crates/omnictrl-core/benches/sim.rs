//! The paper's 60 s scenario (60,000 controller periods) through the
//! sampled-data simulator: without logging, logging every row into a
//! caller-owned buffer as the Python front end does, and streaming every row
//! into the run's metrics instead (`simulate_metrics`, no log).

#![allow(clippy::expect_used)] // benchmark set-up, not library code

use criterion::{criterion_group, criterion_main, Criterion};
use omnictrl_core::log::{write_row, N_COLUMNS};
use omnictrl_core::metrics::simulate_metrics;
use omnictrl_core::metrics::MetricsSpec;
use omnictrl_core::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{simulate, NoNoise, SimSpec};
use omnictrl_core::{Controller, ControllerParams, ParamGroup, Plant, PlantParams};
use std::hint::black_box;

fn paper_run(c: &mut Criterion) {
    let plant = Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant).expect("valid");
    let ctrl = Controller::<f64>::new(ControllerParams::paper()).expect("valid");
    let reference = Sinusoid::paper();
    let disturbance = SinusoidDisturbance::paper();
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 60_000 };
    let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut group = c.benchmark_group("paper_60s");
    group.sample_size(20);
    group.bench_function("no_logging", |b| {
        b.iter(|| {
            let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &Default::default());
            let mut last = 0.0;
            simulate(&plant, &ctrl, &reference, &disturbance, &NoNoise, &spec, &q0, &v0, &mut state, |r| last = r.q[0]);
            black_box(last)
        })
    });
    group.bench_function("full_logging", |b| {
        b.iter(|| {
            let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &Default::default());
            let mut data: Vec<f64> = Vec::with_capacity((spec.n_steps + 1) * N_COLUMNS);
            let mut row = [0.0; N_COLUMNS];
            simulate(&plant, &ctrl, &reference, &disturbance, &NoNoise, &spec, &q0, &v0, &mut state, |r| {
                write_row(r, 3, &mut row);
                data.extend_from_slice(&row);
            });
            black_box(data.len())
        })
    });
    group.bench_function("streamed_metrics", |b| {
        let bounds = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: 60.0, rms_window: 10.0 };
        b.iter(|| {
            let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &Default::default());
            let (_, m) = simulate_metrics(
                &plant,
                &ctrl,
                &reference,
                &disturbance,
                &NoNoise,
                &omnictrl_core::faults::Faults::none(),
                &spec,
                &q0,
                &v0,
                &mut state,
                &bounds,
                None,
            )
            .expect("valid window");
            black_box(m.iae_total)
        })
    });
    group.finish();
}

criterion_group!(sim, paper_run);
criterion_main!(sim);
