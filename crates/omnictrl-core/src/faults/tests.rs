//! Each fault alone, then in the closed loop of the paper's scenario.

use super::*;
use crate::antiwindup::AuxState;
use crate::controller::{Controller, ControllerParams};
use crate::reference::{Disturbance as _, Sinusoid, SinusoidDisturbance, Trajectory as _};
use crate::sim::{simulate_faulty, NoNoise, Record, SimSpec};

const DT: f64 = 1e-3;

fn plant() -> Plant<f64> {
    Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap()
}

fn faults(spec: FaultSpec<f64>) -> Faults<f64> {
    Faults::new(spec, &plant(), DT).unwrap()
}

/// The measurements of `n` periods of a state `q = (k, 2k, 0) mm`, `V = (k, 0, 0)` mm/s.
fn measured(f: &Faults<f64>, n: usize) -> std::vec::Vec<(Vec3<f64>, Vec3<f64>, FaultFlags)> {
    let p = plant();
    let mut st = FaultState::new();
    (0..n)
        .map(|k| {
            let x = k as f64 * 1e-3;
            let (q, v) = ([x, 2.0 * x, 0.0], [x, 0.0, 0.0]);
            f.measure(&mut st, &p, k, k as f64 * DT, DT, &v, &q, &v)
        })
        .collect()
}

#[test]
fn no_fault_reads_the_state() {
    for (k, (q, v, flags)) in measured(&Faults::none(), 10).into_iter().enumerate() {
        let x = k as f64 * 1e-3;
        assert_eq!((q, v, flags), ([x, 2.0 * x, 0.0], [x, 0.0, 0.0], FaultFlags::default()));
    }
}

#[test]
fn a_delay_of_k_periods_gives_the_k_old_value() {
    let f = faults(FaultSpec {
        delay: Some(Delay { periods: 3, window: Window { start: 4.5 * DT, duration: 10.0 * DT } }),
        ..Default::default()
    });
    let rows = measured(&f, 100);
    for (k, (q, _, flags)) in rows.iter().enumerate() {
        let expect = if (5..15).contains(&k) { k - 3 } else { k };
        assert!((q[0] - expect as f64 * 1e-3).abs() < 1e-15, "row {k}");
        assert_eq!(flags.has(FaultFlags::DELAY), (5..15).contains(&k));
    }
    // Longer than the line holds is refused; a delay from the start reads the first value.
    let spec = |periods| FaultSpec { delay: Some(Delay { periods, window: Window::from(0.0) }), ..Default::default() };
    assert!(matches!(
        Faults::new(spec(MAX_DELAY_PERIODS + 1), &plant(), DT),
        Err(Error::OutOfRange { field: "faults.delay_periods", .. })
    ));
    let rows = measured(&faults(spec(MAX_DELAY_PERIODS)), 300);
    assert_eq!(rows[10].0[0], 0.0);
    assert!((rows[299].0[0] - (299 - MAX_DELAY_PERIODS) as f64 * 1e-3).abs() < 1e-15);
}

#[test]
fn quantised_encoders_step_and_average_to_the_velocity() {
    let cpr = 1024.0;
    let f = faults(FaultSpec {
        encoders: Some(Encoders { counts_per_rev: cpr, window: Window::from(0.0) }),
        ..Default::default()
    });
    let p = plant();
    let mut st = FaultState::new();
    let v = [0.3, -0.1, 0.2];
    let w = p.wheel_speeds(&v);
    let lsb = core::f64::consts::TAU / (cpr * DT); // one count in one period, rad/s
    let mut sum = [0.0; 3];
    let n = 2_000;
    for k in 0..n {
        let (_, vm, flags) = f.measure(&mut st, &p, k, k as f64 * DT, DT, &v, &[0.0; 3], &v);
        if k == 0 {
            assert_eq!(vm, v); // no count before the first
            continue;
        }
        assert!(flags.has(FaultFlags::ENCODERS));
        // Each wheel's estimate is a whole number of counts per period.
        let w_hat = p.wheel_speeds(&vm);
        for i in 0..3 {
            let ticks = w_hat[i] / lsb;
            assert!((ticks - ticks.round()).abs() < 1e-6, "wheel {i}: {ticks} counts");
            assert!((w_hat[i] - w[i]).abs() <= lsb * 1.000_001, "wheel {i}");
        }
        for i in 0..3 {
            sum[i] += vm[i];
        }
    }
    // The counts lose nothing on average: the mean estimate is the velocity
    // to within one count over the whole run.
    for i in 0..3 {
        assert!((sum[i] / (n - 1) as f64 - v[i]).abs() < 2.0 * lsb * p.params().r / (n - 1) as f64 * 10.0);
    }
}

#[test]
fn a_dropout_holds_the_last_pose() {
    let f = faults(FaultSpec {
        dropout: Some(Random { rate: 1.0, window: Window { start: 9.5 * DT, duration: 5.0 * DT } }),
        ..Default::default()
    });
    let rows = measured(&f, 30);
    for (k, (q, v, flags)) in rows.iter().enumerate() {
        let held = (10..15).contains(&k);
        let source = if held { 9 } else { k };
        assert!((q[0] - source as f64 * 1e-3).abs() < 1e-15, "row {k}");
        assert!((v[0] - k as f64 * 1e-3).abs() < 1e-15, "the velocity still arrives");
        assert_eq!(flags.has(FaultFlags::DROPOUT), held);
    }
    // At a rate of 0.3, about 30 % of the periods drop, the same ones each time.
    let f = faults(FaultSpec {
        seed: 7,
        dropout: Some(Random { rate: 0.3, window: Window::from(0.0) }),
        ..Default::default()
    });
    let a = measured(&f, 10_000);
    let dropped = a.iter().filter(|r| r.2.has(FaultFlags::DROPOUT)).count();
    assert!((2_800..3_200).contains(&dropped), "{dropped}");
    assert_eq!(a, measured(&f, 10_000));
}

#[test]
fn outliers_spike_the_position_by_their_size() {
    let f = faults(FaultSpec {
        seed: 3,
        outliers: Some(Outliers { size: 0.2, events: Random { rate: 0.05, window: Window::from(0.0) } }),
        ..Default::default()
    });
    let rows = measured(&f, 10_000);
    let mut spikes = 0;
    for (k, (q, _, flags)) in rows.iter().enumerate() {
        let x = k as f64 * 1e-3;
        let jump = ((q[0] - x).powi(2) + (q[1] - 2.0 * x).powi(2)).sqrt();
        if flags.has(FaultFlags::OUTLIER) {
            spikes += 1;
            assert!((jump - 0.2).abs() < 1e-12);
        } else {
            assert!(jump < 1e-15);
        }
        assert_eq!(q[2], 0.0);
    }
    assert!((400..600).contains(&spikes), "{spikes}");
}

#[test]
fn a_stuck_sensor_freezes_and_a_bias_offsets() {
    let window = Window { start: 3.5 * DT, duration: 3.0 * DT };
    let f = faults(FaultSpec { stuck: Some(Stuck { sensor: StuckSensor::Velocity, window }), ..Default::default() });
    for (k, (q, v, _)) in measured(&f, 12).iter().enumerate() {
        let source = if (4..7).contains(&k) { 4 } else { k };
        assert!((v[0] - source as f64 * 1e-3).abs() < 1e-15, "row {k}");
        assert!((q[0] - k as f64 * 1e-3).abs() < 1e-15);
    }
    let f = faults(FaultSpec {
        bias: Some(Bias { q: [0.01, 0.0, -0.02], v: [0.0, 0.5, 0.0], window }),
        ..Default::default()
    });
    for (k, (q, v, flags)) in measured(&f, 12).iter().enumerate() {
        let on = if (4..7).contains(&k) { 1.0 } else { 0.0 };
        let x = k as f64 * 1e-3;
        assert!((q[0] - x - 0.01 * on).abs() < 1e-15 && (q[2] + 0.02 * on).abs() < 1e-15);
        assert!((v[1] - 0.5 * on).abs() < 1e-15);
        assert_eq!(flags.has(FaultFlags::BIAS), on == 1.0);
    }
}

#[test]
fn missed_periods_jitter_limits_and_payload_alone() {
    let w = Window { start: 1.0, duration: 1.0 };
    let f = faults(FaultSpec {
        seed: 4,
        missed: Some(Random { rate: 0.25, window: w }),
        jitter: Some(Jitter { max: 0.5 * DT, window: w }),
        torque_limit: Some(TorqueLimit { limits: Saturation::uniform(3, -2.0, 1.0), window: w }),
        ..Default::default()
    });
    // Missed: about a quarter of the periods inside the window, none outside, never the first.
    let t = |k: usize| k as f64 * DT;
    let missed = (0..3_000).filter(|&k| f.missed(k, t(k))).collect::<std::vec::Vec<_>>();
    assert!(missed.iter().all(|&k| (1_000..2_000).contains(&k)));
    assert!((200..300).contains(&missed.len()), "{}", missed.len());
    let always =
        faults(FaultSpec { missed: Some(Random { rate: 1.0, window: Window::from(0.0) }), ..Default::default() });
    assert!(!always.missed(0, 0.0) && always.missed(1, DT));
    // Jitter: late by [0, max) inside the window, on time outside.
    let late: std::vec::Vec<f64> = (1_000..2_000).map(|k| f.lateness(k, t(k))).collect();
    assert!(late.iter().all(|&d| (0.0..0.5 * DT).contains(&d)));
    assert!(late.iter().sum::<f64>() / 1_000.0 > 0.2 * DT);
    assert_eq!(f.lateness(500, t(500)), 0.0);
    // Lowered limits clip what the drives deliver, inside the window only.
    let tau = crate::wheels::from3(&[5.0, -5.0, 0.5]);
    assert_eq!(&f.limit(1.5, &tau)[..3], &[1.0, -2.0, 0.5]);
    assert_eq!(f.limit(2.5, &tau), tau);
    // A payload: the loaded plant in its window, the same wheels and B scaled by the mass.
    let p = plant();
    let loaded =
        faults(FaultSpec { payload: Some(Payload { mass: 9.0, inertia: 0.0, window: w }), ..Default::default() });
    let heavy = loaded.plant_at(1.5, &p);
    assert_eq!(heavy.params().m, 18.0);
    assert_eq!(heavy.geometry(), p.geometry());
    assert!(heavy.B[0][0].abs() < p.B[0][0].abs());
    assert_eq!(loaded.plant_at(0.5, &p), &p);
}

#[test]
fn a_pulse_adds_to_the_disturbance_and_a_jump_to_the_reference() {
    let w = Window { start: 2.0, duration: 0.5 };
    let f = faults(FaultSpec {
        pulse: Some(Pulse { d: [1.0, -2.0, 3.0], window: w }),
        reference_jump: Some(ReferenceJump { q: [0.1, 0.0, -0.2], window: w }),
        ..Default::default()
    });
    let d = SinusoidDisturbance::paper();
    let r = Sinusoid::paper();
    let (pulsed, jumped) = (f.disturbance(&d), f.reference(&r));
    for t in [1.9, 2.0, 2.2, 2.5] {
        let on = if w.contains(t) { 1.0 } else { 0.0 };
        let (base, with) = (d.eval(t), pulsed.eval(t));
        assert_eq!(with, [base[0] + on, base[1] - 2.0 * on, base[2] + 3.0 * on]);
        let (base, with) = (r.eval(t), jumped.eval(t));
        assert_eq!(with.q, [base.q[0] + 0.1 * on, base.q[1], base.q[2] - 0.2 * on]);
        assert_eq!((with.dq, with.ddq), (base.dq, base.ddq), "the derivatives do not jump");
    }
    assert!(!w.contains(2.5) && Window::from(0.0).contains(1e9));
}

#[test]
fn bad_sizes_are_refused_with_their_key() {
    let p = plant();
    let w = Window::from(0.0);
    let cases: [(FaultSpec<f64>, &str); 8] = [
        (FaultSpec { missed: Some(Random { rate: 1.5, window: w }), ..Default::default() }, "faults.missed_rate"),
        (FaultSpec { jitter: Some(Jitter { max: DT, window: w }), ..Default::default() }, "faults.jitter"),
        (
            FaultSpec { encoders: Some(Encoders { counts_per_rev: 0.5, window: w }), ..Default::default() },
            "faults.encoder_cpr",
        ),
        (
            FaultSpec { payload: Some(Payload { mass: -9.0, inertia: 0.0, window: w }), ..Default::default() },
            "faults.payload_mass",
        ),
        (FaultSpec { pulse: Some(Pulse { d: [f64::NAN, 0.0, 0.0], window: w }), ..Default::default() }, "faults.pulse"),
        (
            FaultSpec {
                dropout: Some(Random { rate: 0.5, window: Window { start: -1.0, duration: 1.0 } }),
                ..Default::default()
            },
            "faults.dropout_start",
        ),
        (
            FaultSpec {
                stuck: Some(Stuck { sensor: StuckSensor::Pose, window: Window { start: 0.0, duration: f64::NAN } }),
                ..Default::default()
            },
            "faults.stuck_duration",
        ),
        (
            FaultSpec {
                torque_limit: Some(TorqueLimit { limits: Saturation::uniform(4, -1.0, 1.0), window: w }),
                ..Default::default()
            },
            "controller.tau_min",
        ),
    ];
    for (spec, field) in cases {
        assert_eq!(Faults::new(spec, &p, DT).unwrap_err().field(), field);
    }
}

// ----------------------------------------------------------------------------
// the closed loop: the paper's scenario, 30 s, a fault from 10 s
// ----------------------------------------------------------------------------

/// What a run of the paper's scenario with `spec` gave.
struct Run {
    rows: std::vec::Vec<Record<f64>>,
}

impl Run {
    fn of(spec: FaultSpec<f64>) -> Run {
        let plant = plant();
        let f = Faults::new(spec, &plant, DT).unwrap();
        let ctrl = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
        let reference = Sinusoid::paper();
        let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
        let spec = SimSpec { dt: DT, substeps: 1, n_steps: 30_000 };
        let mut rows = std::vec::Vec::with_capacity(30_001);
        simulate_faulty(
            &plant,
            &ctrl,
            &reference,
            &SinusoidDisturbance::paper(),
            &NoNoise,
            &f,
            &spec,
            &q0,
            &v0,
            &mut state,
            |r| rows.push(*r),
        );
        Run { rows }
    }

    /// Peak true `|q_i - q_r,i|` over rows from `t0` on.
    fn peak_error(&self, t0: f64) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.t >= t0)
            .flat_map(|r| (0..3).map(move |i| (r.q[i] - r.reference.q[i]).abs()))
            .fold(0.0, f64::max)
    }

    /// Whether the true errors stayed inside the paper's bounds `|e1| < 0.5`, `|e2| < 0.5`.
    fn held(&self) -> bool {
        self.rows
            .iter()
            .all(|r| (0..3).all(|i| (r.q[i] - r.reference.q[i]).abs() < 0.5 && (r.v[i] - r.vr[i]).abs() < 0.5))
    }

    fn finite(&self) -> bool {
        self.rows.iter().all(|r| r.q.iter().chain(&r.v).chain(&r.out.tau).all(|x| x.is_finite()))
    }

    fn flagged(&self, bit: u16) -> usize {
        self.rows.iter().filter(|r| r.faults.has(bit)).count()
    }
}

const FROM_10S: Window<f64> = Window { start: 10.0, duration: f64::INFINITY };

#[test]
fn no_fault_is_the_plain_simulation() {
    let plain = Run::of(FaultSpec::default());
    let plant = plant();
    let ctrl = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
    let reference = Sinusoid::paper();
    let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
    let mut rows = std::vec::Vec::new();
    let spec = SimSpec { dt: DT, substeps: 1, n_steps: 30_000 };
    crate::sim::simulate(
        &plant,
        &ctrl,
        &reference,
        &SinusoidDisturbance::paper(),
        &NoNoise,
        &spec,
        &q0,
        &v0,
        &mut state,
        |r| rows.push(*r),
    );
    assert_eq!(plain.rows, rows);
    assert!(plain.held() && plain.rows.iter().all(|r| r.faults == FaultFlags::default()));
}

/// The first row whose true error reaches a bound, s.
fn lost_at(spec: FaultSpec<f64>) -> Option<f64> {
    let run = Run::of(spec);
    assert!(run.finite());
    assert!(run.rows.iter().all(|r| r.out.tau.iter().all(|x| x.abs() <= 300.0)));
    run.rows
        .iter()
        .find(|x| (0..3).any(|i| (x.q[i] - x.reference.q[i]).abs() >= 0.5 || (x.v[i] - x.vr[i]).abs() >= 0.5))
        .map(|r| r.t)
}

#[test]
fn closed_loop_delay() {
    // Up to the line's 64 periods late from 10 s, the bounds hold and the
    // error even falls: a late pose compared with the current reference
    // acts as a feed-forward of the reference's motion.
    let plain = Run::of(FaultSpec::default()).peak_error(10.0);
    for periods in [10, MAX_DELAY_PERIODS] {
        let run = Run::of(FaultSpec { delay: Some(Delay { periods, window: FROM_10S }), ..Default::default() });
        assert!(run.held() && run.finite());
        assert_eq!(run.flagged(FaultFlags::DELAY), 20_001);
        assert!(run.peak_error(10.0) < plain);
    }
}

#[test]
fn closed_loop_missed_periods_and_jitter() {
    // Half the periods missed, the rest late by up to 0.9 ms: held.
    let run = Run::of(FaultSpec {
        seed: 1,
        missed: Some(Random { rate: 0.5, window: FROM_10S }),
        jitter: Some(Jitter { max: 0.9 * DT, window: FROM_10S }),
        ..Default::default()
    });
    assert!(run.held() && run.finite());
    let missed = run.flagged(FaultFlags::MISSED);
    assert!((9_500..10_500).contains(&missed), "{missed}");
    let k = run.rows.iter().position(|r| r.faults.has(FaultFlags::MISSED)).unwrap();
    assert_eq!(run.rows[k].out, run.rows[k - 1].out, "a missed period holds the last output");
    // Every period missed: the torque of 10 s held, lost near 17.7 s.
    let lost = lost_at(FaultSpec { missed: Some(Random { rate: 1.0, window: FROM_10S }), ..Default::default() });
    assert!(lost.is_some_and(|t| t > 15.0 && t < 20.0), "{lost:?}");
}

#[test]
fn closed_loop_quantised_encoders() {
    // At 1 kHz one count of a 1024-count encoder is 6.1 rad/s of wheel
    // speed (0.3 m/s of the robot's): the velocity error leaves its bound of
    // 0.5 m/s within a second. 4096 counts hold.
    let encoders =
        |c| FaultSpec { encoders: Some(Encoders { counts_per_rev: c, window: FROM_10S }), ..Default::default() };
    let run = Run::of(encoders(4096.0));
    assert!(run.held() && run.finite());
    assert_eq!(run.flagged(FaultFlags::ENCODERS), 20_001);
    let lost = lost_at(encoders(1024.0));
    assert!(lost.is_some_and(|t| t > 10.0 && t < 11.0), "{lost:?}");
}

#[test]
fn closed_loop_dropout_and_outliers() {
    // 99 % of the poses dropped and 0.2 m spikes in 1 % of the periods: held.
    let run = Run::of(FaultSpec {
        seed: 2,
        dropout: Some(Random { rate: 0.99, window: FROM_10S }),
        outliers: Some(Outliers { size: 0.2, events: Random { rate: 0.01, window: FROM_10S } }),
        ..Default::default()
    });
    assert!(run.held() && run.finite());
    assert!(run.flagged(FaultFlags::DROPOUT) > 19_000 && run.flagged(FaultFlags::OUTLIER) > 100);
    // A 1 m spike puts the measured error beyond its bound of 0.5 m: the
    // barrier is undefined there and the robot is lost.
    let lost = lost_at(FaultSpec {
        outliers: Some(Outliers { size: 1.0, events: Random { rate: 0.01, window: FROM_10S } }),
        ..Default::default()
    });
    assert!(lost.is_some_and(|t| t > 10.0 && t < 11.0), "{lost:?}");
}

#[test]
fn closed_loop_stuck_pose() {
    let stuck = |duration| FaultSpec {
        stuck: Some(Stuck { sensor: StuckSensor::Pose, window: Window { start: 10.0, duration } }),
        ..Default::default()
    };
    assert!(Run::of(stuck(1.0)).held());
    // Frozen for 5 s: the robot drifts from a reference it cannot see.
    let lost = lost_at(stuck(5.0));
    assert!(lost.is_some_and(|t| t > 10.0 && t < 15.0), "{lost:?}");
}

#[test]
fn closed_loop_torque_limit_and_payload() {
    let plant = plant();
    let run = Run::of(FaultSpec {
        torque_limit: Some(TorqueLimit { limits: Saturation::uniform(3, -1.0, 1.0), window: FROM_10S }),
        ..Default::default()
    });
    assert!(run.held() && run.finite());
    assert_eq!(run.flagged(FaultFlags::TORQUE_LIMIT), 20_001);
    assert!(run.rows.iter().skip(10_001).all(|r| r.out.tau.iter().all(|x| x.abs() <= 300.0)));
    // Ten times the mass and inertia: held, the error doubled.
    let payload = Payload { mass: 81.0, inertia: 99.0, window: FROM_10S };
    let run = Run::of(FaultSpec { payload: Some(payload), ..Default::default() });
    assert!(run.held() && run.finite());
    let f = faults(FaultSpec { payload: Some(payload), ..Default::default() });
    assert_eq!(f.plant_at(10.0, &plant).params().m, 90.0);
    assert_eq!(f.plant_at(9.999, &plant).params().m, 9.0);
}

#[test]
fn closed_loop_pulse_and_reference_jump() {
    let pulse = |a| FaultSpec {
        pulse: Some(Pulse { d: [a, 0.0, 0.0], window: Window { start: 10.0, duration: 0.2 } }),
        ..Default::default()
    };
    let run = Run::of(pulse(20.0));
    assert!(run.held() && run.peak_error(20.0) < 0.03);
    // 50 m/s² for 0.2 s pushes the state out of the constraint set: lost.
    let lost = lost_at(pulse(50.0));
    assert!(lost.is_some_and(|t| t > 10.0 && t < 10.2), "{lost:?}");
    let jump = |x| FaultSpec {
        reference_jump: Some(ReferenceJump { q: [x, 0.0, 0.0], window: FROM_10S }),
        ..Default::default()
    };
    let run = Run::of(jump(0.45));
    assert!(run.held() && run.peak_error(10.0) > 0.45 && run.peak_error(20.0) < 0.03);
    // A jump beyond the bound of 0.5 m starts outside the constraint set.
    assert!(lost_at(jump(0.6)).is_some_and(|t| t == 10.0));
}
