//! The control step never touches the heap: a counting global allocator
//! watches every controller (the paper's in each configuration, and the
//! baselines) step through valid input, states outside the constraint set,
//! NaN and infinite measurements, and a zero or negative period.
//!
//! The core is `no_std` and has no allocator of its own; this test makes the
//! claim measurable on a host that does have one.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
#![allow(unsafe_code)] // the counting allocator: `GlobalAlloc` is an unsafe trait

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use omnictrl_core::baselines::{
    BaselineCommon, CascadePi, CascadePiGains, ComputedTorque, ComputedTorqueGains, SlidingMode, SlidingModeGains,
};
use omnictrl_core::reference::{Sinusoid, Trajectory};
use omnictrl_core::{
    Compensation, Controller, ControllerParams, CrossTerm, Lyapunov, PlantParams, RefPoint, Surface, TrackingController,
};

/// The system allocator, counting the allocations a thread makes while its
/// `COUNTING` flag is set (tests run in parallel threads; each counts its own).
struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: the thread-locals may be gone while a thread shuts down.
    let _ = COUNTING.try_with(|c| {
        if c.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: forwards to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: the caller's contract is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: the caller's contract is passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

/// One step's input: `t`, `q`, `V`, the reference and `dt`.
type Input = (f64, [f64; 3], [f64; 3], RefPoint<f64>, f64);

/// Valid inputs, then a state far outside the constraint set, NaN, inf and
/// bad periods: what a controller meets on a real robot.
fn inputs() -> Vec<Input> {
    let reference = Sinusoid::<f64>::paper();
    let mut out = Vec::new();
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let q = [0.4 - 0.1 * t, -0.4 + 0.1 * t, 0.3];
        out.push((t, q, [0.1; 3], reference.eval(t), 1e-3));
    }
    let r = reference.eval(2.0);
    out.push((2.0, [5.0, -5.0, 3.0], [4.0; 3], r, 1e-3)); // outside every bound
    out.push((2.0, [f64::NAN, 0.0, 0.0], [0.1; 3], r, 1e-3));
    out.push((2.0, [0.0; 3], [f64::INFINITY, 0.0, 0.0], r, 1e-3));
    out.push((2.0, [0.0; 3], [0.1; 3], RefPoint { q: [f64::NAN; 3], ..r }, 1e-3));
    out.push((2.0, [0.0; 3], [0.1; 3], r, 0.0));
    out.push((2.0, [0.0; 3], [0.1; 3], r, -1e-3));
    out.push((2.0, [0.0; 3], [0.1; 3], r, f64::NAN));
    out.push((2.001, [0.1; 3], [0.1; 3], reference.eval(2.001), 1e-3));
    out
}

/// Steps `ctrl` through [`inputs`] and returns the number of allocations.
fn count<C: TrackingController<f64>>(ctrl: &C, state: &mut C::State) -> usize {
    let inputs = inputs();
    let mut finite = true;
    let n = allocations_in(|| {
        for (t, q, v, r, dt) in &inputs {
            let out = ctrl.step(state, *t, q, v, r, *dt);
            finite &= out.tau.iter().chain(&out.tau_cmd).all(|x| x.is_finite());
        }
    });
    assert!(finite, "a step returned a non-finite torque");
    n
}

fn paper_with(f: impl FnOnce(&mut ControllerParams<f64>)) -> usize {
    let mut params = ControllerParams::<f64>::paper();
    f(&mut params);
    let ctrl = Controller::new(params).unwrap();
    let r0 = Sinusoid::<f64>::paper().eval(0.0);
    let mut state = ctrl.init_state(&[0.4, -0.4, 0.3], &[0.1; 3], &r0, &Default::default());
    count(&ctrl, &mut state)
}

#[test]
fn the_papers_controller_never_allocates_in_any_configuration() {
    assert_eq!(paper_with(|_| {}), 0, "paper");
    assert_eq!(paper_with(|p| p.aux.compensation = Compensation::Eq21), 0, "eq21");
    assert_eq!(paper_with(|p| p.aux.compensation = Compensation::Off), 0, "off");
    assert_eq!(
        paper_with(|p| p.aux.compensation = Compensation::Limited { dtau_max: [1.0; 8], beta2_max: [0.2; 3] }),
        0,
        "limited"
    );
    assert_eq!(paper_with(|p| p.backstepping.cross_term = CrossTerm::Paper { eps: 1e-6 }), 0, "paper cross term");
    assert_eq!(paper_with(|p| p.surface = Surface::FirstOrder { tau_f: 0.02 }), 0, "first order");
    assert_eq!(paper_with(|p| p.surface = Surface::Exact), 0, "exact");
    assert_eq!(paper_with(|p| p.barrier.lyapunov = Lyapunov::Quadratic), 0, "quadratic");
    assert_eq!(paper_with(|p| p.rbf.enabled = false), 0, "no rbf");
    assert_eq!(
        paper_with(|p| {
            p.saturation = omnictrl_core::Saturation::uniform(3, -1.0, 1.0);
        }),
        0,
        "tight limits"
    );
}

#[test]
fn the_baselines_never_allocate() {
    let common = || BaselineCommon::new(omnictrl_core::baselines::BaselineSpec::paper([0.5; 3], [0.5; 3])).unwrap();
    let ct = ComputedTorque::new(common(), ComputedTorqueGains::paper()).unwrap();
    assert_eq!(count(&ct, &mut ()), 0, "computed torque");
    let smc = SlidingMode::new(common(), SlidingModeGains { phi: [0.05; 3], ..SlidingModeGains::paper() }).unwrap();
    assert_eq!(count(&smc, &mut ()), 0, "sliding mode");
    let pi = CascadePi::new(
        common(),
        CascadePiGains { kp_pose: [1.0; 3], ..CascadePiGains::uniform(3, [1.0; 3], 2.0, 5.0) },
    )
    .unwrap();
    assert_eq!(count(&pi, &mut Default::default()), 0, "cascade PI");
}

#[test]
fn a_noisy_faulty_run_streamed_to_its_metrics_never_allocates() {
    use omnictrl_core::faults::{
        Bias, Delay, Encoders, FaultSpec, Faults, Jitter, Outliers, Payload, Pulse, Random, ReferenceJump, Stuck,
        StuckSensor, TorqueLimit, Window,
    };
    use omnictrl_core::metrics::simulate_metrics;
    use omnictrl_core::metrics::{ErrorSampler, MetricsSpec};
    use omnictrl_core::noise::{BandLimited, Signals, White};
    use omnictrl_core::reference::SinusoidDisturbance;
    use omnictrl_core::sim::SimSpec;
    use omnictrl_core::{ParamGroup, Plant, Saturation};

    let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
    let ctrl = Controller::<f64>::new(ControllerParams::paper()).unwrap();
    let reference = Sinusoid::<f64>::paper();
    let (q0, v0) = ([0.4, -0.4, 0.3], [0.1; 3]);
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &Default::default());
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 2_000 };
    let bounds = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: 0.0, rms_window: 1.0 };
    let times = [0.0, 0.5, 1.0, 2.0];
    let mut envelope = [[0.0; 3]; 4];
    // Every fault at once, from 0.5 s (built before the window: building may check, never allocates).
    let w = Window { start: 0.5, duration: f64::INFINITY };
    let faults = Faults::new(
        FaultSpec {
            seed: 1,
            delay: Some(Delay { periods: 3, window: w }),
            missed: Some(Random { rate: 0.1, window: w }),
            jitter: Some(Jitter { max: 5e-4, window: w }),
            encoders: Some(Encoders { counts_per_rev: 1e5, window: w }),
            dropout: Some(Random { rate: 0.1, window: w }),
            outliers: Some(Outliers { size: 0.01, events: Random { rate: 0.01, window: w } }),
            stuck: Some(Stuck { sensor: StuckSensor::Velocity, window: Window { start: 1.0, duration: 0.01 } }),
            bias: Some(Bias { q: [0.001; 3], v: [0.0; 3], window: w }),
            torque_limit: Some(TorqueLimit { limits: Saturation::paper(), window: w }),
            payload: Some(Payload { mass: 1.0, inertia: 1.0, window: w }),
            pulse: Some(Pulse { d: [1.0, 0.0, 0.0], window: Window { start: 1.0, duration: 0.1 } }),
            reference_jump: Some(ReferenceJump { q: [0.01, 0.0, 0.0], window: w }),
        },
        &plant,
        spec.dt,
    )
    .unwrap();
    // And both noises, generated as the loop runs.
    let noise = Signals {
        measurement: Some(White::new(1, [1e-4; 3], [1e-3; 3]).unwrap()),
        disturbance: Some(BandLimited::new(1, [0.05; 3], 2.0, spec.dt).unwrap()),
    };
    let mut held = false;
    let n = allocations_in(|| {
        let mut sampler = ErrorSampler::new(&times, &mut envelope).unwrap();
        let d = SinusoidDisturbance::paper();
        let (_, m) = simulate_metrics(
            &plant,
            &ctrl,
            &reference,
            &d,
            &noise,
            &faults,
            &spec,
            &q0,
            &v0,
            &mut state,
            &bounds,
            Some(&mut sampler),
        )
        .unwrap();
        held = m.constraint_held && m.finite;
    });
    assert!(held);
    assert_eq!(n, 0);
}

#[test]
fn the_counter_sees_an_allocation() {
    // The instrument works: a heap allocation inside the window is counted.
    let n = allocations_in(|| {
        std::hint::black_box(vec![1u8; 64]);
    });
    assert_eq!(n, 1);
}
