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
            faults: None,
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
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec };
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

/// Without the vector types, the lanes are the scalar types themselves.
#[cfg(not(feature = "simd"))]
#[test]
fn scalar_lanes_agree_bit_for_bit() {
    for k in [1, 3, 5] {
        let (_, dq, dtau) = max_difference::<f64>(Isa::Scalar, k, 5.0);
        assert_eq!((dq, dtau), (0.0, 0.0), "K = {k}");
    }
}

/// The largest difference, pose and torque, between the scalar f32 and f64
/// simulators on the same runs: how far apart two f32 computations of the
/// closed loop can be expected to drift.
fn f32_drift(k: usize, seconds: f64) -> (f64, f64) {
    let n_steps = (seconds * 1e3) as usize;
    let (mut dq, mut dtau) = (0.0f64, 0.0f64);
    for i in 0..k {
        let a = scalar_trace::<f64>(i, &SimSpec { dt: 1e-3, substeps: 1, n_steps });
        let b = scalar_trace::<f32>(i, &SimSpec { dt: 1e-3, substeps: 1, n_steps });
        for (x, y) in a.iter().zip(&b) {
            for j in 0..3 {
                dq = dq.max((x[j] - y[j]).abs());
                dtau = dtau.max((x[j + 3] - y[j + 3]).abs());
            }
        }
    }
    (dq, dtau)
}

/// Every lane within 1e-9 of the scalar simulator in f64; in f32, within
/// twice what separates the f32 simulator from the f64 one: a one-ulp
/// difference of a kernel is amplified by the differentiator's sign
/// switching, as any f32 rounding is, to the same size. For K not a
/// multiple of the width too.
#[test]
fn every_lane_agrees_with_the_scalar_simulator() {
    let seconds = if cfg!(feature = "simd") { 20.0 } else { 2.0 };
    let (drift_q, drift_tau) = f32_drift(5, seconds);
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        for k in [1, 3, 4, 5, 17] {
            let (w, dq, dtau) = max_difference::<f64>(isa, k, seconds);
            std::println!("{isa:?} f64 width {w} K {k}: pose {dq:e} m, torque {dtau:e} N m");
            assert!(dq <= 1e-9 && dtau <= 1e-9, "{isa:?} f64 K = {k}: pose {dq:e}, torque {dtau:e}");
            let (w, dq, dtau) = max_difference::<f32>(isa, k.min(5), seconds);
            std::println!("{isa:?} f32 width {w} K {k}: pose {dq:e} m, torque {dtau:e} N m (f32 against f64: {drift_q:e}, {drift_tau:e})");
            assert!(
                dq <= 2.0 * drift_q && dtau <= 2.0 * drift_tau,
                "{isa:?} f32 K = {k}: pose {dq:e}, torque {dtau:e}"
            );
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
    metrics_alone(&setup::<T>(i), spec, bounds)
}

/// The streamed metrics of the run `setup` alone.
fn metrics_alone<T: Real>(
    setup: &Setup<T>,
    spec: &SimSpec<T>,
    bounds: ([f64; 3], [f64; 3]),
) -> (crate::sim::Summary, crate::metrics::RunMetrics) {
    let (plant, ctrl, q0, v0) = setup;
    let reference = Sinusoid::paper();
    let mut state = ctrl.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default());
    let m = crate::metrics::MetricsSpec::for_run(spec, bounds.0, bounds.1, 2.0);
    crate::metrics::simulate_metrics(
        plant,
        ctrl,
        &reference,
        &SinusoidDisturbance::paper(),
        &NoNoise,
        &crate::faults::Faults::none(),
        spec,
        q0,
        v0,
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
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec };
    let metrics = BatchMetrics { bounds, rms_window: 2.0, envelope_times: &[] };
    simulate_metrics(isa, &runs, shared, metrics, &mut out, &mut []).unwrap();
    out
}

/// The largest relative difference of the float figures of `a` and `b`
/// (their `Debug` text, number by number), after checking that everything
/// else (flags, counts, which times are found) is the same.
fn metrics_difference(a: &crate::metrics::RunMetrics, b: &crate::metrics::RunMetrics) -> f64 {
    let (ta, tb) = (std::format!("{a:?}"), std::format!("{b:?}"));
    let split = |t: &str| -> std::vec::Vec<std::string::String> {
        t.split([',', '[', ']', '(', ')', ' ']).filter(|w| !w.is_empty()).map(std::string::String::from).collect()
    };
    let (wa, wb) = (split(&ta), split(&tb));
    assert_eq!(wa.len(), wb.len(), "{ta}\n{tb}");
    let mut worst = 0.0f64;
    for (x, y) in wa.iter().zip(&wb) {
        match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(x), Ok(y)) if x != y => worst = worst.max((x - y).abs() / x.abs().max(y.abs()).max(1e-300)),
            (Ok(_), Ok(_)) => {}
            _ => assert_eq!(x, y, "{ta}\n{tb}"),
        }
    }
    worst
}

/// Each run's summary and metrics from the batch are those of the run
/// alone: the same outcomes, and the figures within 1e-9 relative in f64
/// (within 5e-2 in f32, whose torques differ as any two f32 runs do).
#[test]
fn batch_metrics_are_each_runs_streamed_metrics() {
    // Tight true bounds on some runs, so that they are left at different times.
    let bounds: std::vec::Vec<_> = (0..7).map(|i| ([0.5 - 0.06 * i as f64; 3], [0.5; 3])).collect();
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 4_000 };
        let got = batch_metrics::<f64>(isa, 7, &spec, &bounds);
        let spec32 = SimSpec { dt: 1e-3f32, substeps: 2, n_steps: 3_000 };
        let got32 = batch_metrics::<f32>(isa, 7, &spec32, &bounds);
        let (mut worst, mut worst32) = (0.0f64, 0.0f64);
        for i in 0..7 {
            let (summary, m) = scalar_metrics::<f64>(i, &spec, bounds[i]);
            assert_eq!(got[i].summary, summary, "{isa:?} run {i}");
            worst = worst.max(metrics_difference(&got[i].metrics, &m));
            let (summary, m) = scalar_metrics::<f32>(i, &spec32, bounds[i]);
            assert_eq!(got32[i].summary, summary, "{isa:?} f32 run {i}");
            worst32 = worst32.max(metrics_difference(&got32[i].metrics, &m));
        }
        std::println!("{isa:?}: metrics within {worst:e} (f64), {worst32:e} (f32) relative");
        assert!(worst <= 1e-9 && worst32 <= 5e-2, "{isa:?}: {worst:e}, {worst32:e}");
        assert!(!got[6].metrics.true_bounds_held && got[0].metrics.true_bounds_held);
    }
}

/// The whole 60 s of the paper's scenario, every lane of 17 spread runs
/// within 1e-9 of the scalar simulator in pose and torque.
#[cfg(feature = "simd")]
#[test]
fn sixty_seconds_of_every_lane_agree() {
    let (w, dq, dtau) = max_difference::<f64>(Isa::Auto, 17, 60.0);
    std::println!("width {w}, 60 s: pose {dq:e} m, torque {dtau:e} N m");
    assert!(dq <= 1e-9 && dtau <= 1e-9, "pose {dq:e}, torque {dtau:e}");
}

/// A robot, allocation and fault of the agreement tests beyond the paper's.
#[derive(Debug, Clone, Copy)]
struct Variant {
    preset: crate::robot::Preset,
    optimal: bool,
    /// Runs with an even index lose 70 % of wheel 2's torque from
    /// `1 + 0.1 i` s on, known to the controller (the others have no fault).
    fault: bool,
    /// Torque limit per wheel, N m: low enough that wheels saturate.
    limit: f64,
}

const VARIANTS: [Variant; 6] = {
    use crate::robot::Preset::{Kiwi, Mecanum4, Omni4};
    [
        Variant { preset: Omni4, optimal: false, fault: false, limit: 1.5 },
        Variant { preset: Omni4, optimal: true, fault: false, limit: 1.5 },
        Variant { preset: Mecanum4, optimal: true, fault: false, limit: 1.0 },
        Variant { preset: Kiwi, optimal: true, fault: false, limit: 1.5 },
        Variant { preset: Kiwi, optimal: false, fault: true, limit: 2.5 },
        Variant { preset: Mecanum4, optimal: true, fault: true, limit: 1.0 },
    ]
};

/// Run `i` of a variant: [`setup`]'s spread on the variant's robot.
fn setup_of<T: Real>(variant: Variant, i: usize) -> Setup<T> {
    let (plant, ctrl, q0, v0) = setup::<T>(i);
    let layout = crate::plant::Layout::Preset(variant.preset);
    let n = layout.n_wheels();
    let mut plant = Plant::with_layout(*plant.params(), &layout, ParamGroup::Plant).unwrap();
    let mut cp = ctrl.params();
    cp.model = *plant.params();
    cp.robot = layout;
    cp.saturation = crate::saturation::Saturation::uniform(n, T::lit(-variant.limit), T::lit(variant.limit));
    if variant.optimal {
        cp.allocation = crate::allocation::AllocationMode::optimal();
    }
    if variant.fault && i.is_multiple_of(2) {
        let fault =
            crate::plant::WheelFault { wheel: 1, effectiveness: T::lit(0.3), start: T::lit(1.0 + 0.1 * i as f64) };
        cp.known_fault = Some(fault);
        plant = plant.with_fault(fault).unwrap();
    }
    (plant, Controller::new(cp).unwrap(), q0, v0)
}

/// Every wheel's torque and the pose of every row of the runs `setups`, on the lanes of `isa`.
fn wheel_trace<T: BatchReal>(isa: Isa, setups: &[Setup<T>], spec: &SimSpec<T>) -> std::vec::Vec<[f64; 11]> {
    struct Wheels<'a>(usize, &'a mut std::vec::Vec<[f64; 11]>);
    impl<L: Lane> ChunkSink<L> for Wheels<'_> {
        fn row(&mut self, first: usize, count: usize, rec: &LaneRecord<'_, L>) {
            for i in 0..count {
                let f = |x: L| x.lane(i).to_f64_lossless();
                let mut r = [0.0; 11];
                r[..3].copy_from_slice(&rec.q.map(f));
                r[3..].copy_from_slice(&rec.out.tau.map(f));
                self.1[(first + i) * self.0 + rec.k] = r;
            }
        }
    }
    struct Trace<'a>(usize, &'a mut std::vec::Vec<[f64; 11]>);
    impl<T: BatchReal> Use<T> for Trace<'_> {
        fn sink<L: Lane<Scalar = T>, W: Widen<L>>(self, _widen: W) -> impl ChunkSink<L> {
            Wheels(self.0, self.1)
        }
    }
    let reference = Sinusoid::paper();
    let runs = runs_of(setups, &reference);
    let rows = spec.n_steps + 1;
    let mut out = std::vec![[0.0; 11]; setups.len() * rows];
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec };
    dispatch(isa, Job { runs: &runs, shared, uses: Trace(rows, &mut out) }).unwrap();
    out
}

/// The scalar simulator's rows of one run, as [`wheel_trace`] writes them.
fn scalar_wheel_trace<T: Real>(setup: &Setup<T>, spec: &SimSpec<T>) -> std::vec::Vec<[f64; 11]> {
    let (plant, ctrl, q0, v0) = setup;
    let reference = Sinusoid::paper();
    let mut state = ctrl.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default());
    let mut out = std::vec::Vec::new();
    let f = |x: T| x.to_f64_lossless();
    simulate(plant, ctrl, &reference, &SinusoidDisturbance::paper(), &NoNoise, spec, q0, v0, &mut state, |r| {
        let mut row = [0.0; 11];
        row[..3].copy_from_slice(&r.q.map(f));
        row[3..].copy_from_slice(&r.out.tau.map(f));
        out.push(row);
    });
    out
}

/// Four wheels (omni and mecanum), the optimal allocation and a known
/// wheel fault (on some lanes of a chunk, from different times) on lanes:
/// the scalar fallback bit for bit the scalar simulator, every wheel; the
/// vector lanes within 1e-9 in f64 (the kernels' rounding, through the
/// allocation's active set too). The metrics of the scalar lanes are the
/// runs' own, bit for bit.
#[test]
fn every_robot_allocation_and_known_fault_agree_on_lanes() {
    let seconds = if cfg!(feature = "simd") { 4.0 } else { 1.0 };
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: (seconds * 1e3) as usize };
    for variant in VARIANTS {
        let setups: std::vec::Vec<_> = (0..5).map(|i| setup_of::<f64>(variant, i)).collect();
        let rows = spec.n_steps + 1;
        let scalar: std::vec::Vec<_> = setups.iter().map(|s| scalar_wheel_trace(s, &spec)).collect();
        let saturated = scalar.iter().flatten().any(|r| r[3..].iter().any(|t| t.abs() >= variant.limit));
        assert!(saturated, "{variant:?}: no wheel saturates");
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            let lanes = wheel_trace(isa, &setups, &spec);
            let mut worst = 0.0f64;
            for (i, s) in scalar.iter().enumerate() {
                for (a, b) in s.iter().zip(&lanes[i * rows..(i + 1) * rows]) {
                    for j in 0..11 {
                        if isa == Isa::Scalar {
                            assert_eq!(a[j].to_bits(), b[j].to_bits(), "{variant:?} run {i} column {j}: {a:?} {b:?}");
                        }
                        worst = worst.max((a[j] - b[j]).abs());
                    }
                }
            }
            std::println!("{variant:?} {isa:?}: within {worst:e}");
            assert!(worst <= 1e-9, "{variant:?} {isa:?}: {worst:e}");
        }
        // The metrics of every wheel, on the scalar lanes bit for bit.
        let bounds = [([0.5; 3], [0.5; 3]); 5];
        let reference = Sinusoid::paper();
        let runs = runs_of(&setups, &reference);
        let empty = scalar_metrics::<f64>(0, &SimSpec { n_steps: 1, ..spec }, bounds[0]).1;
        let mut out = std::vec![BatchRun { summary: Default::default(), metrics: empty }; 5];
        let shared =
            Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec: &spec };
        let metrics = BatchMetrics { bounds: &bounds, rms_window: 2.0, envelope_times: &[] };
        simulate_metrics(Isa::Scalar, &runs, shared, metrics, &mut out, &mut []).unwrap();
        for (i, setup) in setups.iter().enumerate() {
            let (summary, alone) = metrics_alone(setup, &spec, bounds[i]);
            assert_eq!(out[i].summary, summary, "{variant:?} run {i}");
            assert_eq!(std::format!("{:?}", out[i].metrics), std::format!("{alone:?}"), "{variant:?} run {i}");
        }
    }
}

/// Every fault of [`crate::faults`] alone, then several at once, from 0.5 s
/// to 2 s of a 3 s run (seed given per run by [`fault_trace`]).
fn fault_schedules<T: Real>() -> std::vec::Vec<(&'static str, crate::faults::FaultSpec<T>)> {
    use crate::faults::*;
    let l = |x: f64| T::lit(x);
    let w = Window { start: l(0.5), duration: l(1.5) };
    let r = |rate: f64| Random { rate: l(rate), window: w };
    let d = FaultSpec::<T>::default();
    let limits = crate::saturation::Saturation::uniform(3, l(-5.0), l(5.0));
    std::vec![
        ("delay", FaultSpec { delay: Some(Delay { periods: 7, window: w }), ..d }),
        ("missed", FaultSpec { missed: Some(r(0.3)), ..d }),
        ("jitter", FaultSpec { jitter: Some(Jitter { max: l(9e-4), window: w }), ..d }),
        ("encoders", FaultSpec { encoders: Some(Encoders { counts_per_rev: l(1024.0), window: w }), ..d }),
        ("dropout", FaultSpec { dropout: Some(r(0.5)), ..d }),
        ("outliers", FaultSpec { outliers: Some(Outliers { size: l(0.2), events: r(0.05) }), ..d }),
        ("stuck", FaultSpec { stuck: Some(Stuck { sensor: StuckSensor::Both, window: w }), ..d }),
        (
            "bias",
            FaultSpec {
                bias: Some(Bias { q: [l(0.05), l(0.0), l(0.01)], v: [l(0.0), l(0.1), l(0.0)], window: w }),
                ..d
            }
        ),
        ("torque_limit", FaultSpec { torque_limit: Some(TorqueLimit { limits, window: w }), ..d }),
        ("payload", FaultSpec { payload: Some(Payload { mass: l(9.0), inertia: l(0.5), window: w }), ..d }),
        ("pulse", FaultSpec { pulse: Some(Pulse { d: [l(10.0), l(0.0), l(0.0)], window: w }), ..d }),
        (
            "reference_jump",
            FaultSpec { reference_jump: Some(ReferenceJump { q: [l(0.2), l(0.0), l(0.0)], window: w }), ..d }
        ),
        ("wheel", d),
        (
            "several",
            FaultSpec {
                delay: Some(Delay { periods: 3, window: w }),
                missed: Some(r(0.2)),
                jitter: Some(Jitter { max: l(5e-4), window: w }),
                encoders: Some(Encoders { counts_per_rev: l(2048.0), window: w }),
                dropout: Some(r(0.2)),
                outliers: Some(Outliers { size: l(0.1), events: r(0.05) }),
                bias: Some(Bias { q: [l(0.01); 3], v: [l(0.01); 3], window: w }),
                torque_limit: Some(TorqueLimit { limits, window: w }),
                payload: Some(Payload { mass: l(3.0), inertia: l(0.1), window: w }),
                pulse: Some(Pulse { d: [l(5.0); 3], window: w }),
                reference_jump: Some(ReferenceJump { q: [l(0.05); 3], window: w }),
                ..d
            },
        ),
    ]
}

/// Run `i` of a fault study's cell: [`setup`]'s robot (failing from 1 s for
/// the `"wheel"` schedule), its own seed.
fn faulty_setup<T: Real>(i: usize, name: &str) -> Setup<T> {
    let (plant, ctrl, q0, v0) = setup::<T>(i);
    let fault = crate::plant::WheelFault { wheel: 0, effectiveness: T::lit(0.3), start: T::lit(1.0) };
    let plant = if name == "wheel" { plant.with_fault(fault).unwrap() } else { plant };
    (plant, funnel_controller(&ctrl, i, name), q0, v0)
}

/// Run `i`'s controller for the schedules `"funnel-moving"` (moving,
/// asymmetric bounds, per run) and `"funnel-jump"` (the recovery on); the
/// others as they are.
fn funnel_controller<T: Real>(ctrl: &Controller<T, 16>, i: usize, name: &str) -> Controller<T, 16> {
    use crate::funnel::{Recovery, Shape};
    let mut p = ctrl.params();
    let l = |x: f64| T::lit(x);
    match name {
        "funnel-moving" => {
            let f = 0.05 * i as f64;
            p.barrier.shape1 = Shape::Exponential { final_bound: [l(0.3 + f), l(0.45), l(0.35)], rate: l(0.5 + f) };
            p.barrier.shape2 = Shape::PrescribedTime { final_bound: [l(0.6), l(0.4 + f), l(0.7)], time: l(2.0) };
            p.barrier.lower1 = [l(1.2), l(0.9 + f), l(1.0)];
        }
        "funnel-jump" => p.barrier.recovery = Recovery { enabled: true, ..Recovery::paper() },
        _ => return *ctrl,
    }
    Controller::new(p).unwrap()
}

/// Moving bounds, and a jump of the reference beyond b1 that re-opens it, on
/// lanes: each run's own trace, bit for bit on the scalar lanes, within 1e-9
/// on the vector lanes.
#[test]
fn moving_and_reopening_bounds_agree_on_lanes() {
    use crate::faults::{FaultSpec, ReferenceJump, Window};
    let w = Window { start: 0.5, duration: 1.5 };
    let jump =
        FaultSpec { reference_jump: Some(ReferenceJump { q: [-0.6, 0.0, 0.0], window: w }), ..FaultSpec::default() };
    for (name, fault) in [("funnel-moving", FaultSpec::default()), ("funnel-jump", jump)] {
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 3_000 };
        let (alone, lanes) = fault_trace(Isa::Scalar, 5, name, fault, &spec);
        assert_eq!(fault_difference(&alone, &lanes), (0.0, 0.0), "{name}, scalar lanes");
        for isa in [Isa::Auto, Isa::Avx2].into_iter().filter(|i| i.available()) {
            let (alone, lanes) = fault_trace(isa, 5, name, fault, &spec);
            let (dq, dtau) = fault_difference(&alone, &lanes);
            assert!(dq.max(dtau) <= 1e-9, "{name} {isa:?}: pose {dq:e}, torque {dtau:e}");
        }
    }
    // The jump does re-open the bound (without it the run is lost).
    let (plant, ctrl, q0, v0) = faulty_setup::<f64>(0, "funnel-jump");
    let faults = crate::faults::Faults::new(jump, &plant, 1e-3).unwrap();
    let reference = Sinusoid::paper();
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
    let mut reopened = 0;
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 3_000 };
    let d = SinusoidDisturbance::paper();
    crate::sim::simulate_faulty(&plant, &ctrl, &reference, &d, &NoNoise, &faults, &spec, &q0, &v0, &mut state, |r| {
        reopened += usize::from(r.out.report.paper().is_some_and(|p| p.bounds.reopened()));
    });
    assert!(reopened >= 1);
}

/// The traces of `k` runs of the schedule `name`, alone on the scalar
/// simulator and on the lanes of `isa`.
#[allow(clippy::type_complexity)]
fn fault_trace<T: BatchReal>(
    isa: Isa,
    k: usize,
    name: &'static str,
    fault: crate::faults::FaultSpec<T>,
    spec: &SimSpec<T>,
) -> (std::vec::Vec<std::vec::Vec<[f64; 6]>>, std::vec::Vec<[f64; 6]>) {
    let setups: std::vec::Vec<_> = (0..k).map(|i| faulty_setup::<T>(i, name)).collect();
    let faults: std::vec::Vec<_> = setups
        .iter()
        .enumerate()
        .map(|(i, s)| {
            crate::faults::Faults::new(crate::faults::FaultSpec { seed: 100 + i as u64, ..fault }, &s.0, spec.dt)
                .unwrap()
        })
        .collect();
    let reference = Sinusoid::paper();
    let disturbance = SinusoidDisturbance::paper();
    let f = |x: T| x.to_f64_lossless();
    let alone = setups
        .iter()
        .zip(&faults)
        .map(|((plant, ctrl, q0, v0), faults)| {
            let mut state = ctrl.init_state(q0, v0, &reference.eval(T::zero()), &AuxState::default());
            let mut out = std::vec::Vec::new();
            crate::sim::simulate_faulty(
                plant,
                ctrl,
                &reference,
                &disturbance,
                &NoNoise,
                faults,
                spec,
                q0,
                v0,
                &mut state,
                |r| {
                    out.push([f(r.q[0]), f(r.q[1]), f(r.q[2]), f(r.out.tau[0]), f(r.out.tau[1]), f(r.out.tau[2])]);
                },
            );
            out
        })
        .collect();
    let mut runs = runs_of(&setups, &reference);
    for (run, faults) in runs.iter_mut().zip(&faults) {
        run.faults = Some(faults);
    }
    let mut lanes = std::vec![[0.0; 6]; k * (spec.n_steps + 1)];
    let shared = Shared { reference: &reference, disturbance: &disturbance, noise: None, spec };
    simulate_trace(isa, &runs, shared, &mut lanes).unwrap();
    (alone, lanes)
}

/// The largest difference, pose and torque, of the lanes against each run
/// alone, relative to the largest `|q|` and `|tau|` of the runs.
fn fault_difference(alone: &[std::vec::Vec<[f64; 6]>], lanes: &[[f64; 6]]) -> (f64, f64) {
    let rows = alone[0].len();
    let (mut dq, mut dtau, mut q_max, mut tau_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (i, run) in alone.iter().enumerate() {
        for (a, b) in run.iter().zip(&lanes[i * rows..(i + 1) * rows]) {
            for j in 0..3 {
                dq = dq.max((a[j] - b[j]).abs());
                dtau = dtau.max((a[j + 3] - b[j + 3]).abs());
                q_max = q_max.max(a[j].abs());
                tau_max = tau_max.max(a[j + 3].abs());
            }
        }
    }
    (dq / q_max.max(1.0), dtau / tau_max.max(1.0))
}

/// Every fault on lanes: the runs of a cell (one schedule, each run its
/// robot and seed) give each run's own trace, bit for bit on the scalar
/// lanes (f64 and f32, one and two RK4 sub-steps), on the vector lanes in
/// f64 within 1e-9 of the runs' largest `|q|` and `|tau|` (a stuck sensor
/// leaves the loop blind for 1.5 s, which lets the kernels' last-ulp
/// differences grow to about 2e-11 of the torque); for K not a multiple of
/// the width.
#[test]
fn every_fault_on_lanes_agrees_with_the_scalar_simulator() {
    let mut worst = std::vec::Vec::new();
    for (name, fault) in fault_schedules::<f64>() {
        for substeps in [1, 2] {
            let spec = SimSpec { dt: 1e-3, substeps, n_steps: 3_000 };
            let (alone, lanes) = fault_trace(Isa::Scalar, 5, name, fault, &spec);
            assert_eq!(fault_difference(&alone, &lanes), (0.0, 0.0), "{name}, {substeps} sub-steps, scalar lanes");
            for isa in [Isa::Auto, Isa::Avx2].into_iter().filter(|i| i.available()) {
                let (alone, lanes) = fault_trace(isa, 5, name, fault, &spec);
                let (dq, dtau) = fault_difference(&alone, &lanes);
                std::println!("{name} {isa:?} {substeps} sub-steps: pose {dq:e}, torque {dtau:e} relative");
                worst.push((name, dq.max(dtau)));
            }
        }
    }
    assert!(worst.iter().all(|w| w.1 <= 1e-9), "{worst:?}");
    for (name, fault) in fault_schedules::<f32>() {
        let spec = SimSpec { dt: 1e-3f32, substeps: 1, n_steps: 2_000 };
        let (alone, lanes) = fault_trace(Isa::Scalar, 3, name, fault, &spec);
        assert_eq!(fault_difference(&alone, &lanes), (0.0, 0.0), "{name} f32, scalar lanes");
    }
}

/// Runs whose faults differ other than by their seed cannot share lanes:
/// the error names the fault.
#[test]
fn runs_of_different_faults_are_a_mixed_batch() {
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 10 };
    let schedules = fault_schedules::<f64>();
    let setups: std::vec::Vec<_> = (0..2).map(setup::<f64>).collect();
    let reference = Sinusoid::paper();
    let delay = crate::faults::Faults::new(schedules[0].1, &setups[0].0, spec.dt).unwrap();
    let longer = crate::faults::FaultSpec {
        delay: schedules[0].1.delay.map(|d| crate::faults::Delay { periods: 8, ..d }),
        ..schedules[0].1
    };
    let longer = crate::faults::Faults::new(longer, &setups[1].0, spec.dt).unwrap();
    let mut runs = runs_of(&setups, &reference);
    runs[0].faults = Some(&delay);
    runs[1].faults = Some(&longer);
    let mut out = std::vec![[0.0; 6]; 2 * 11];
    let shared = Shared { reference: &reference, disturbance: &SinusoidDisturbance::paper(), noise: None, spec: &spec };
    let err = simulate_trace(Isa::Auto, &runs, shared, &mut out).unwrap_err();
    assert!(matches!(err, Error::MixedBatch { field: "faults.delay_periods", run: 1 }), "{err:?}");
    runs[1].faults = None;
    assert!(matches!(simulate_trace(Isa::Auto, &runs, shared, &mut out), Err(Error::MixedBatch { run: 1, .. })));
}
