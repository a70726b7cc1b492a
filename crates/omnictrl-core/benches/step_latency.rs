//! The distribution of single controller steps in the paper's closed loop,
//! f32 and f64 side by side: every `ctrl.step` is timed on its own with
//! `std::time::Instant`, in blocks of steps that alternate between the two
//! precisions (and an empty timer bracket, to measure the timer itself), so
//! that a change in the machine's load touches all of them alike.
//!
//! Each precision runs its own loop: `Controller<T, 16>` (the firmware's
//! capacity; the paper uses 11 nodes) on `Plant<T>` with the paper's
//! reference, disturbance and initial state, one RK4 step per 1 ms period
//! (untimed), restarted every 60,000 steps (the paper's 60 s scenario).
//!
//! ```text
//! cargo bench -p omnictrl-core --bench step_latency              # 10^6 steps each
//! cargo bench -p omnictrl-core --bench step_latency -- --steps 100000
//! ```
//!
//! `benchmarks/step_latency.py` runs it several times and prints medians.

#![allow(clippy::expect_used)] // benchmark set-up, not library code

use omnictrl_core::linalg::Vec3;
use omnictrl_core::reference::{Disturbance, Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{rk4_step, Initial};
use omnictrl_core::{Controller, ControllerParams, ParamGroup, Plant, PlantParams, Real, State};
use std::hint::black_box;
use std::time::Instant;

const NODES: usize = 16;
const BLOCK: usize = 1_000;
const SCENARIO_STEPS: usize = 60_000;

struct Loop<T: Real> {
    plant: Plant<T>,
    ctrl: Controller<T, NODES>,
    state: State<T, NODES>,
    reference: Sinusoid<T>,
    disturbance: SinusoidDisturbance<T>,
    q: Vec3<T>,
    v: Vec3<T>,
    d: Vec3<T>,
    k: usize,
    /// Nanoseconds of every timed step.
    ns: Vec<u32>,
}

impl<T: Real> Loop<T> {
    fn new(capacity: usize) -> Self {
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).expect("paper plant");
        let ctrl = Controller::new(ControllerParams::paper()).expect("paper controller");
        let reference = Sinusoid::paper();
        let disturbance = SinusoidDisturbance::paper();
        let init = Initial::paper();
        let state = ctrl.init_state(&init.q, &init.v, &reference.eval(T::zero()), &init.aux);
        let d = disturbance.eval(T::zero());
        let ns = Vec::with_capacity(capacity);
        Loop { plant, ctrl, state, reference, disturbance, q: init.q, v: init.v, d, k: 0, ns }
    }

    fn restart(&mut self) {
        let init = Initial::paper();
        self.state = self.ctrl.init_state(&init.q, &init.v, &self.reference.eval(T::zero()), &init.aux);
        self.q = init.q;
        self.v = init.v;
        self.d = self.disturbance.eval(T::zero());
        self.k = 0;
    }

    /// `n` periods, each controller step timed when `record`.
    fn block(&mut self, n: usize, record: bool) {
        let dt = T::lit(1e-3);
        for _ in 0..n {
            if self.k == SCENARIO_STEPS {
                self.restart();
            }
            let t = T::lit(self.k as f64) * dt;
            let r = self.reference.eval(t);
            let start = Instant::now();
            let out = self.ctrl.step(&mut self.state, t, black_box(&self.q), black_box(&self.v), &r, dt);
            let elapsed = start.elapsed();
            let out = black_box(out);
            if record {
                self.ns.push(u32::try_from(elapsed.as_nanos()).unwrap_or(u32::MAX));
            }
            let tau = self.plant.delivered(t, &out.tau);
            self.d = rk4_step(&self.plant, &self.disturbance, t, dt, &mut self.q, &mut self.v, &tau, &self.d);
            self.k += 1;
        }
    }
}

/// `n` empty timer brackets.
fn timer_block(ns: &mut Vec<u32>, n: usize) {
    for _ in 0..n {
        let start = Instant::now();
        let elapsed = black_box(start).elapsed();
        ns.push(u32::try_from(elapsed.as_nanos()).unwrap_or(u32::MAX));
    }
}

/// The `p`-quantile (nearest rank) of sorted data.
fn quantile(sorted: &[u32], p: f64) -> u32 {
    let rank = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

fn print_row(name: &str, ns: &mut [u32]) {
    ns.sort_unstable();
    let mean = ns.iter().map(|&x| f64::from(x)).sum::<f64>() / ns.len() as f64;
    println!(
        "{name:<6} {:>9} {:>8} {:>8} {:>8} {:>9} {:>10.1}",
        ns.len(),
        quantile(ns, 0.5),
        quantile(ns, 0.99),
        quantile(ns, 0.999),
        ns[ns.len() - 1],
        mean
    );
}

fn main() {
    let mut steps = 1_000_000_usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--steps" {
            steps = args.next().and_then(|s| s.parse().ok()).expect("--steps N");
        }
    }
    let blocks = steps.div_ceil(BLOCK);
    let mut l32 = Loop::<f32>::new(blocks * BLOCK);
    let mut l64 = Loop::<f64>::new(blocks * BLOCK);
    let mut timer = Vec::with_capacity(blocks * BLOCK);
    // Warm-up: caches, branch predictors, the CPU's clock.
    l32.block(10 * BLOCK, false);
    l64.block(10 * BLOCK, false);
    l32.restart();
    l64.restart();
    for b in 0..blocks {
        // Alternate which precision goes first.
        if b % 2 == 0 {
            l32.block(BLOCK, true);
            l64.block(BLOCK, true);
        } else {
            l64.block(BLOCK, true);
            l32.block(BLOCK, true);
        }
        timer_block(&mut timer, BLOCK);
    }
    println!(
        "step_latency: Controller<T, {NODES}>, the paper's closed loop, {} timed steps per precision \
         in interleaved blocks of {BLOCK}; std::time::Instant",
        blocks * BLOCK
    );
    println!("{:<6} {:>9} {:>8} {:>8} {:>8} {:>9} {:>10}", "what", "n", "p50", "p99", "p99.9", "max", "mean (ns)");
    print_row("f32", &mut l32.ns);
    print_row("f64", &mut l64.ns);
    print_row("timer", &mut timer);
}
