use super::*;
use crate::error::Error;
use crate::plant::{ParamGroup, PlantParams};
use crate::wheels::MAX_WHEELS;
use proptest::prelude::*;

fn gate(bound: f64, periods: u32) -> Gate<f64> {
    Gate { bound: [bound, bound, bound], periods }
}

#[test]
fn the_first_sample_is_accepted() {
    let g = gate(0.05, 3);
    let mut st = GateState::default();
    let v = g.check(&mut st, &[1.0, 2.0, 3.0], None);
    assert_eq!((v.q, v.gated, v.accepted_after_k, v.run), ([1.0, 2.0, 3.0], false, false, 0));
}

#[test]
fn a_spike_is_replaced_for_k_periods_then_accepted() {
    let g = gate(0.05, 3);
    let mut st = GateState::default();
    let pred = [0.0, 0.0, 0.0];
    g.check(&mut st, &[0.001, 0.0, 0.0], None);
    for k in 1..=3 {
        let v = g.check(&mut st, &[1.0, 0.0, 0.0], Some(&pred));
        assert!(v.gated && !v.accepted_after_k && v.run == k, "period {k}: {v:?}");
        assert_eq!(v.q, pred);
        assert_eq!(v.innovation, [1.0, 0.0, 0.0]);
    }
    let v = g.check(&mut st, &[1.0, 0.0, 0.0], Some(&pred));
    assert!(!v.gated && v.accepted_after_k && v.run == 0);
    assert_eq!(v.q, [1.0, 0.0, 0.0]);
    // A sample inside the gate is accepted and restarts the count.
    let v = g.check(&mut st, &[0.01, 0.0, 0.0], Some(&pred));
    assert!(!v.gated && !v.accepted_after_k);
    assert!(g.check(&mut st, &[0.0, 0.0, 0.3], Some(&pred)).gated);
}

#[test]
fn a_repeated_sample_is_stale_when_the_model_moved() {
    let g = gate(0.05, 10);
    let mut st = GateState::default();
    let q = [0.5, 0.5, 0.0];
    g.check(&mut st, &q, None);
    // The same sample again while the prediction moved by 0.1 mm: stale.
    let v = g.check(&mut st, &q, Some(&[0.5001, 0.5, 0.0]));
    assert!(v.gated && v.q == [0.5001, 0.5, 0.0]);
    // Repeated and the model agrees (at rest): accepted.
    let v = g.check(&mut st, &q, Some(&q));
    assert!(!v.gated && !v.accepted_after_k);
}

#[test]
fn a_non_finite_sample_is_replaced_then_passed_on() {
    let g = gate(0.05, 2);
    let mut st = GateState::default();
    g.check(&mut st, &[0.0; 3], None);
    let pred = [0.001, 0.0, 0.0];
    for _ in 0..2 {
        let v = g.check(&mut st, &[f64::NAN, 0.0, 0.0], Some(&pred));
        assert!(v.gated && v.q == pred);
    }
    let v = g.check(&mut st, &[f64::NAN, 0.0, 0.0], Some(&pred));
    assert!(v.accepted_after_k && v.q[0].is_nan());
}

#[test]
fn bad_parameters_name_the_field() {
    let e = FrontEnd::new(FrontEndParams { gate: Some(gate(0.0, 3)), observer: None }).unwrap_err();
    assert!(matches!(e, Error::OutOfRange { field: "controller.frontend_gate_bound", index: Some(0), .. }));
    let e = FrontEnd::new(FrontEndParams { gate: Some(gate(0.1, 0)), observer: None }).unwrap_err();
    assert_eq!(e.field(), "controller.frontend_gate_periods");
    let o = Observer { bandwidth: f64::NAN };
    let e = FrontEnd::new(FrontEndParams { gate: None, observer: Some(o) }).unwrap_err();
    assert_eq!(e.field(), "controller.frontend_observer_bandwidth");
    assert!(!FrontEnd::new(FrontEndParams::<f64>::off()).unwrap().is_on());
}

/// The centre of the count cell of `angle` for `cpr` counts per revolution.
fn reading(angle: f64, cpr: f64) -> f64 {
    let cell = core::f64::consts::TAU / cpr;
    ((angle / cell).floor() + 0.5) * cell
}

/// The observer on one wheel turning at `speed` from `start` (rad),
/// read by an encoder of `cpr` counts: the largest speed error after `settle` s.
fn worst_late_error(o: &Observer<f64>, speed: f64, start: f64, cpr: f64, settle: f64, seconds: f64) -> f64 {
    let dt = 1e-3;
    let mut st = ObserverState::default();
    let mut worst = 0.0f64;
    for k in 0..(seconds / dt) as usize {
        let t = k as f64 * dt;
        let mut y = [0.0; MAX_WHEELS];
        y[0] = reading(start + speed * t, cpr);
        o.advance(&mut st, 1, &y, &[0.0; MAX_WHEELS], &[0.0; MAX_WHEELS], dt);
        assert!(st.speed[0].is_finite());
        if t > settle {
            worst = worst.max((st.speed[0] - speed).abs());
        }
    }
    worst
}

#[test]
fn the_observer_converges_on_a_constant_speed_wheel() {
    let o = Observer { bandwidth: 50.0 };
    // Started at zero speed; 1024 counts: one count is 6.1 rad/s over one period.
    let worst = worst_late_error(&o, 7.3, 0.2, 1024.0, 0.5, 5.0);
    assert!(worst < 0.2, "late speed error {worst} rad/s");
    // Without quantisation it converges to the speed itself.
    let worst = worst_late_error(&o, 7.3, 0.2, 1e12, 0.5, 2.0);
    assert!(worst < 1e-6, "late speed error {worst} rad/s");
}

#[test]
fn the_observer_works_in_f32() {
    let o = Observer { bandwidth: 50.0f32 };
    let mut st = ObserverState::default();
    let (dt, speed) = (1e-3f32, 3.0f32);
    for k in 0..3000 {
        let mut y = [0.0f32; MAX_WHEELS];
        y[0] = speed * k as f32 * dt;
        o.advance(&mut st, 1, &y, &[0.0; MAX_WHEELS], &[0.0; MAX_WHEELS], dt);
    }
    assert!((st.speed[0] - speed).abs() < 1e-3, "{}", st.speed[0]);
}

#[test]
fn a_non_finite_reading_keeps_the_prediction_and_is_flagged() {
    let o = Observer { bandwidth: 50.0 };
    let mut st = ObserverState::default();
    let dt = 1e-3;
    let mut y = [0.0; MAX_WHEELS];
    assert!(!o.advance(&mut st, 3, &y, &[2.0; MAX_WHEELS], &[0.0; MAX_WHEELS], dt));
    y[1] = f64::NAN;
    y[0] = 2.0 * dt;
    y[2] = 2.0 * dt;
    assert!(o.advance(&mut st, 3, &y, &[0.0; MAX_WHEELS], &[0.0; MAX_WHEELS], dt));
    assert!(st.speed.iter().chain(&st.angle).all(|x| x.is_finite()));
    assert_eq!((st.angle[1], st.speed[1]), (2.0 * dt, 2.0));
}

/// A model of the paper's robot and the front end with both blocks on.
fn paper_front_end(periods: u32) -> (Plant<f64>, FrontEnd<f64>) {
    let model = Plant::new(PlantParams::paper(), ParamGroup::Model).unwrap();
    let params = FrontEndParams { gate: Some(gate(0.05, periods)), observer: Some(Observer::default_on()) };
    (model, FrontEnd::new(params).unwrap())
}

#[test]
fn the_front_end_replaces_a_spike_by_the_models_prediction() {
    let (model, fe) = paper_front_end(5);
    let mut st = FrontEndState::new();
    let (dt, tau) = (1e-3, crate::wheels::from3(&[0.02, -0.01, 0.01]));
    let (mut q, mut v) = ([0.1, 0.2, 0.3], [0.2, -0.1, 0.05]);
    let none = SinusoidDisturbance::none();
    for k in 0..200 {
        let spike = if k % 50 == 25 { 1.0 } else { 0.0 };
        let out = fe.step(&mut st, &model, &[q[0] + spike, q[1], q[2]], &v, None, &tau, dt);
        assert_eq!(out.report.gated, spike != 0.0, "period {k}");
        assert!((0..3).all(|i| (out.q[i] - q[i]).abs() < 1e-9), "period {k}: {:?} vs {q:?}", out.q);
        assert_eq!(out.v, v);
        rk4_step(&model, &none, 0.0, dt, &mut q, &mut v, &tau, &[0.0; 3]);
    }
}

#[test]
fn the_front_end_estimates_the_velocity_from_wheel_angles() {
    let (model, fe) = paper_front_end(5);
    let mut st = FrontEndState::new();
    let (dt, tau) = (1e-3, crate::wheels::from3(&[0.02, -0.01, 0.01]));
    let (mut q, mut v) = ([0.0; 3], [0.2, -0.1, 0.05]);
    let mut angle = [0.0; MAX_WHEELS];
    let none = SinusoidDisturbance::none();
    for k in 0..3000 {
        let y: Wheels<f64> = core::array::from_fn(|i| reading(angle[i], 1024.0));
        let out = fe.step(&mut st, &model, &q, &v, Some(&y), &tau, dt);
        assert!(out.report.estimated && !out.report.invalid);
        if k > 500 {
            assert!((0..3).all(|i| (out.v[i] - v[i]).abs() < 0.02), "period {k}: {:?} vs {v:?}", out.v);
        }
        let w0 = model.wheel_speeds(&v);
        rk4_step(&model, &none, 0.0, dt, &mut q, &mut v, &tau, &[0.0; 3]);
        let w1 = model.wheel_speeds(&v);
        for i in 0..3 {
            angle[i] += 0.5 * dt * (w0[i] + w1[i]);
        }
    }
}

#[test]
fn a_non_finite_measurement_gives_a_finite_output_flagged() {
    let (model, fe) = paper_front_end(5);
    let mut st = FrontEndState::new();
    let tau = [0.0; MAX_WHEELS];
    fe.step(&mut st, &model, &[0.0; 3], &[0.1; 3], None, &tau, 1e-3);
    let out = fe.step(&mut st, &model, &[f64::NAN; 3], &[f64::NAN; 3], None, &tau, 1e-3);
    assert!(out.report.invalid && out.report.gated);
    assert!(all_finite(&out.q) && all_finite(&out.v));
    let mut counts = FrontEndCounts::default();
    counts.record(&out.report);
    assert_eq!(counts, FrontEndCounts { gated: 1, longest_run: 1, accepted_after_k: 0, invalid: 1 });
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// Whatever the samples, a sample farther than the bound from the
    /// prediction on some axis never passes while fewer than K periods in a
    /// row were replaced; past K it does, and the count restarts.
    #[test]
    fn the_gate_lets_no_spike_through_within_k(
        bound in 1e-3f64..1.0,
        periods in 1u32..6,
        steps in proptest::collection::vec((prop::array::uniform3(-3.0f64..3.0), any::<bool>()), 1..60),
    ) {
        let g = gate(bound, periods);
        let mut st = GateState::default();
        g.check(&mut st, &[0.0; 3], None);
        let mut run = 0u32;
        for (k, (delta, spike)) in steps.iter().enumerate() {
            let pred = [k as f64 * 1e-3, 0.0, 0.0];
            let scale = if *spike { 1.0 } else { bound * 0.5 / 3.0 };
            let q = [pred[0] + delta[0] * scale, pred[1] + delta[1] * scale, pred[2] + delta[2] * scale];
            let outside = (0..3).any(|i| (q[i] - pred[i]).abs() > bound);
            let v = g.check(&mut st, &q, Some(&pred));
            if outside && run < periods {
                prop_assert!(v.gated && v.q == pred);
                run += 1;
            } else {
                prop_assert!(!v.gated && v.q == q);
                prop_assert_eq!(v.accepted_after_k, outside);
                run = 0;
            }
            prop_assert_eq!(v.run, run);
        }
    }

    /// On a wheel at constant speed, whatever the encoder's resolution and
    /// the observer's bandwidth, the speed estimate settles within a
    /// bandwidth times a count cell of the speed and stays finite.
    #[test]
    fn the_observer_is_bounded_under_quantisation(
        speed in -30.0f64..30.0,
        start in -10.0f64..10.0,
        cpr in 256.0f64..8192.0,
        bandwidth in 10.0f64..150.0,
    ) {
        let o = Observer { bandwidth };
        let cell = core::f64::consts::TAU / cpr;
        let worst = worst_late_error(&o, speed, start, cpr, 20.0 / bandwidth, 3.0);
        prop_assert!(worst < bandwidth * cell, "late error {} rad/s, bound {}", worst, bandwidth * cell);
    }
}
