//! Closed-loop steps per second of a Monte Carlo of the paper's 60 s
//! scenario on one core: each run alone on the scalar path
//! (`metrics::simulate_metrics`), and the runs in lockstep on the batch
//! simulator's lanes (`batch::simulate_metrics`) on each instruction set, in
//! f64 and f32. Every variant is timed in turn, round after round, and the
//! medians and their ratios are printed.
//!
//! The four-wheeled robots (`omni4`, `mecanum4`) with the optimal allocation
//! are timed too, in f64, alone and on the best instruction set's lanes.
//!
//! `cargo bench -p omnictrl-core --features simd --bench batch [-- RUNS SECONDS ROUNDS [ONLY]]`
//! (`ONLY`: time only the variants whose name contains it, e.g. to profile one).

#![allow(clippy::expect_used, clippy::unwrap_used)] // benchmark set-up, not library code

use omnictrl_core::allocation::AllocationMode;
use omnictrl_core::antiwindup::AuxState;
use omnictrl_core::batch::{self, BatchMetrics, BatchReal, BatchRun, Isa, Run, Shared};
use omnictrl_core::metrics::{self, MetricsSpec};
use omnictrl_core::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{NoNoise, SimSpec};
use omnictrl_core::{Controller, ControllerParams, Layout, ParamGroup, Plant, PlantParams, Preset, Real, Saturation};
use std::hint::black_box;
use std::time::Instant;

/// Run `i` of the study: the paper's robot with its mass and inertia spread
/// by up to ±20 % and its start moved (a Monte Carlo's draws).
fn setup<T: Real>(i: usize) -> Setup<T> {
    let f = 0.8 + 0.4 * ((i * 7919) % 101) as f64 / 100.0;
    let mut p = PlantParams::<T>::paper();
    p.m = p.m * T::lit(f);
    p.iv = p.iv * T::lit(2.0 - f);
    let q0 = [T::lit(0.4 - 0.1 * (f - 1.0)), T::lit(-0.4), T::lit(0.3)];
    let c = Controller::new(ControllerParams::paper()).unwrap();
    (Plant::new(p, ParamGroup::Plant).unwrap(), c, q0, [T::lit(0.1); 3])
}

/// [`setup`] on the four-wheeled robot `preset` with the optimal allocation
/// (the studies of `omni4` and `mecanum4`).
fn setup_four<T: Real>(preset: Preset, i: usize) -> Setup<T> {
    let (plant, _, q0, v0) = setup::<T>(i);
    let layout = Layout::Preset(preset);
    let plant = Plant::with_layout(*plant.params(), &layout, ParamGroup::Plant).unwrap();
    let mut p = ControllerParams::paper();
    p.robot = layout;
    p.saturation = Saturation::uniform(layout.n_wheels(), T::lit(-300.0), T::lit(300.0));
    p.allocation = AllocationMode::optimal();
    (plant, Controller::new(p).unwrap(), q0, v0)
}

/// What a run is made of: plant, controller, `q(0)`, `V(0)`.
type Setup<T> = (Plant<T>, Controller<T, 16>, [T; 3], [T; 3]);

const BOUNDS: ([f64; 3], [f64; 3]) = ([0.5; 3], [0.5; 3]);

fn alone<T: Real>(setups: &[Setup<T>], spec: &SimSpec<T>) -> f64 {
    let reference = Sinusoid::paper();
    let m = MetricsSpec::for_run(spec, BOUNDS.0, BOUNDS.1, 10.0);
    let mut total = 0.0;
    for (plant, ctrl, q0, v0) in setups {
        let mut state = ctrl.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default());
        let d = SinusoidDisturbance::paper();
        let (_, out) = metrics::simulate_metrics(
            plant,
            ctrl,
            &reference,
            &d,
            &NoNoise,
            &omnictrl_core::faults::Faults::none(),
            spec,
            q0,
            v0,
            &mut state,
            &m,
            None,
        )
        .unwrap();
        total += out.iae_total;
    }
    total
}

fn lanes<T: BatchReal>(isa: Isa, setups: &[Setup<T>], spec: &SimSpec<T>, out: &mut [BatchRun]) -> f64 {
    let reference = Sinusoid::paper();
    let runs: Vec<Run<'_, T, 16>> = setups
        .iter()
        .map(|(plant, c, q0, v0)| Run {
            plant,
            controller: c,
            q0: *q0,
            v0: *v0,
            state: c.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default()),
            noise: None,
            faults: None,
        })
        .collect();
    let bounds = vec![BOUNDS; runs.len()];
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec };
    let m = BatchMetrics { bounds: &bounds, rms_window: 10.0, envelope_times: &[] };
    batch::simulate_metrics(isa, &runs, shared, m, out, &mut []).unwrap();
    out.iter().map(|r| r.metrics.iae_total).sum()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `cargo bench` adds `--bench`: the words of the command line are the rest.
    let words: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let args: Vec<usize> = words.iter().filter_map(|a| a.parse().ok()).collect();
    let (n, seconds, rounds) =
        (args.first().copied().unwrap_or(64), args.get(1).copied().unwrap_or(60), args.get(2).copied().unwrap_or(5));
    let steps = seconds * 1000;
    let s64: Vec<_> = (0..n).map(setup::<f64>).collect();
    let s32: Vec<_> = (0..n).map(setup::<f32>).collect();
    let omni4: Vec<_> = (0..n).map(|i| setup_four::<f64>(Preset::Omni4, i)).collect();
    let mecanum4: Vec<_> = (0..n).map(|i| setup_four::<f64>(Preset::Mecanum4, i)).collect();
    let spec64 = SimSpec { dt: 1e-3, substeps: 1, n_steps: steps };
    let spec32 = SimSpec { dt: 1e-3f32, substeps: 1, n_steps: steps };
    let mut out = vec![batch_blank(); n];
    type Case<'a> = (&'a str, Box<dyn FnMut(&mut [BatchRun]) -> f64 + 'a>);
    let mut cases: Vec<Case<'_>> = vec![
        ("f64 alone (scalar path)", Box::new(|_| alone(&s64, &spec64))),
        ("f32 alone (scalar path)", Box::new(|_| alone(&s32, &spec32))),
    ];
    for isa in Isa::ALL.into_iter().filter(|i| i.available() && *i != Isa::Auto) {
        let (a, b) = (&s64, &spec64);
        cases.push((
            Box::leak(format!("f64 lanes, {}", isa.name()).into_boxed_str()),
            Box::new(move |o| lanes(isa, a, b, o)),
        ));
        let (a, b) = (&s32, &spec32);
        cases.push((
            Box::leak(format!("f32 lanes, {}", isa.name()).into_boxed_str()),
            Box::new(move |o| lanes(isa, a, b, o)),
        ));
    }
    let best = Isa::ALL.into_iter().find(|i| i.available() && *i != Isa::Auto).unwrap_or(Isa::Scalar);
    for (robot, setups) in [("omni4", &omni4), ("mecanum4", &mecanum4)] {
        let spec = &spec64;
        cases.push((Box::leak(format!("{robot} f64 alone").into_boxed_str()), Box::new(move |_| alone(setups, spec))));
        cases.push((
            Box::leak(format!("{robot} f64 lanes on {}", best.name()).into_boxed_str()),
            Box::new(move |o| lanes(best, setups, spec, o)),
        ));
    }
    if let Some(only) = words.get(3) {
        cases.retain(|(name, _)| name.contains(only.as_str()));
    }
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    for _ in 0..rounds {
        for (k, (_, f)) in cases.iter_mut().enumerate() {
            let t0 = Instant::now();
            black_box(f(&mut out));
            times[k].push(t0.elapsed().as_secs_f64());
        }
    }
    let total = (n * (steps + 1)) as f64;
    let med: Vec<f64> = times.into_iter().map(median).collect();
    println!("{n} runs x {seconds} s of `paper` (dt = 1 ms), one core, median of {rounds} rounds");
    println!("{:<26} {:>10} {:>14} {:>10}", "variant", "wall s", "M steps/s", "x alone");
    let alone_of =
        |p: &str| cases.iter().position(|(n, _)| n.starts_with(p) && n.contains("alone")).map_or(f64::NAN, |k| med[k]);
    for (k, (name, _)) in cases.iter().enumerate() {
        let base = alone_of(name.split(" lanes").next().unwrap_or(name).split(" alone").next().unwrap_or(name));
        println!("{:<26} {:>10.3} {:>14.2} {:>10.2}", name, med[k], total / med[k] / 1e6, base / med[k]);
    }
}

fn batch_blank() -> BatchRun {
    let spec = MetricsSpec { b1: [0.0; 3], b2: [0.0; 3], t_end: 0.0, rms_window: 1.0 };
    BatchRun { summary: Default::default(), metrics: metrics::Accumulator::new(spec).unwrap().finish() }
}
