use super::*;

#[test]
fn memory_footprint_is_what_the_docs_say() {
    // docs/embedded.md quotes these bounds; the state is what a firmware
    // keeps between periods, the controller what it builds once.
    use core::mem::size_of;
    assert!(size_of::<Controller<f32, 16>>() <= 2560);
    assert!(size_of::<State<f32, 16>>() <= 320);
    assert!(size_of::<Controller<f64, 64>>() <= 6144);
    assert!(size_of::<State<f64, 64>>() <= 1792);
    assert!(size_of::<StepOutput<f32>>() <= 384);
}

fn paper() -> Controller<f64, 16> {
    Controller::new(ControllerParams::paper()).unwrap()
}

fn reference(t: f64) -> RefPoint<f64> {
    RefPoint {
        q: [1.5 * (0.1 * t).sin(), (0.2 * t).sin(), (0.1 * t).sin()],
        dq: [0.15 * (0.1 * t).cos(), 0.2 * (0.2 * t).cos(), 0.1 * (0.1 * t).cos()],
        ddq: [-0.015 * (0.1 * t).sin(), -0.04 * (0.2 * t).sin(), -0.01 * (0.1 * t).sin()],
    }
}

#[test]
fn first_step_of_the_paper_scenario_is_finite_and_inside() {
    let c = paper();
    let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut s = c.init_state(&q, &v, &reference(0.0), &AuxState::default());
    assert!(c.check_inside(&s, &q, &v, &reference(0.0)).is_ok());
    let out = c.step(&mut s, 0.0, &q, &v, &reference(0.0), 1e-3);
    assert!(out.report.constraint_ok && out.report.input_ok && out.report.finite_ok);
    assert_eq!(out.report.paper().unwrap().alpha_dot, [0.0; 3], "xi1(0) = alpha(0), xi2(0) = 0");
    assert!(out.tau.iter().all(|t| t.abs() < 300.0));
}

#[test]
fn nan_measurement_gives_zero_torque_and_keeps_the_state() {
    let c = paper();
    let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut s = c.init_state(&q, &v, &reference(0.0), &AuxState::default());
    let before = s;
    let out = c.step(&mut s, 0.0, &[f64::NAN, 0.0, 0.0], &v, &reference(0.0), 1e-3);
    assert!(!out.report.input_ok && !out.report.constraint_ok);
    assert_eq!(out.tau, [0.0; MAX_WHEELS]);
    assert_eq!(s, before);
    let out = c.step(&mut s, 0.0, &q, &v, &reference(0.0), f64::NAN);
    assert!(!out.report.input_ok);
}

#[test]
fn a_non_finite_time_or_reference_acceleration_is_flagged() {
    // Found by fuzzing: a NaN `t` or `q_r''` was used as it was (and, with
    // the exact surface, reported as a corrupted state, not a bad input).
    for surface in [Surface::paper(), Surface::Exact] {
        let c = Controller::<f64, 16>::new(ControllerParams { surface, ..ControllerParams::paper() }).unwrap();
        let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        let mut s = c.init_state(&q, &v, &reference(0.0), &AuxState::default());
        let before = s;
        let r = RefPoint { ddq: [0.0, f64::NAN, 0.0], ..reference(0.0) };
        for (t, r) in [(0.0, r), (f64::NAN, reference(0.0)), (f64::INFINITY, reference(0.0))] {
            let out = c.step(&mut s, t, &q, &v, &r, 1e-3);
            assert!(!out.report.input_ok && out.report.finite_ok, "{surface:?} t = {t}");
            assert_eq!((out.tau, s), ([0.0; MAX_WHEELS], before));
        }
    }
}

#[test]
fn an_overflowing_unmet_demand_gives_zero_torque() {
    // Found by fuzzing (on a baseline; the paper's law shares the check):
    // with limits near the float range, `u - B tau` overflows (here every
    // wheel is held at f64::MAX and the yaw row of B sums three of them).
    let p = ControllerParams { saturation: Saturation::uniform(3, f64::MAX, f64::MAX), ..ControllerParams::paper() };
    let c = Controller::<f64, 16>::new(p).unwrap();
    let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut s = c.init_state(&q, &v, &reference(0.0), &AuxState::default());
    let before = s;
    let out = c.step(&mut s, 0.0, &q, &v, &reference(0.0), 1e-3);
    assert!(out.report.input_ok && !out.report.finite_ok);
    assert_eq!((&out.tau[..3], out.report.unmet, s), (&[f64::MAX; 3][..], [0.0; 3], before));
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Any f64, with NaN and the infinities over-represented.
    fn wild() -> impl Strategy<Value = f64> + Clone {
        prop_oneof![
            6 => -1e3f64..1e3,
            1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
            1 => prop_oneof![Just(1e300), Just(-1e300), Just(0.0)],
        ]
    }

    fn vec3(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = [f64; 3]> {
        [s.clone(), s.clone(), s]
    }

    fn limited() -> Controller<f64, 16> {
        let mut p = ControllerParams::paper();
        p.saturation = Saturation::uniform(3, -1.0, 1.0);
        Controller::new(p).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

        /// Whatever it is fed, a step returns finite torques within the
        /// limits, and the state it leaves is finite; bad input is flagged.
        #[test]
        fn step_is_total_and_bounded(
            q in vec3(wild()), v in vec3(wild()), rq in vec3(wild()), rdq in vec3(wild()),
            dt in prop_oneof![Just(1e-3), 1e-6f64..0.1, Just(0.0), Just(-1e-3), Just(f64::NAN)],
            steps in 1usize..20,
        ) {
            let c = limited();
            let r0 = reference(0.0);
            let mut s = c.init_state(&[0.4, -0.4, 0.3], &[0.1; 3], &r0, &AuxState::default());
            let r = RefPoint { q: rq, dq: rdq, ddq: [0.0; 3] };
            for k in 0..steps {
                let out = c.step(&mut s, k as f64 * 1e-3, &q, &v, &r, dt);
                for i in 0..3 {
                    prop_assert!(out.tau_cmd[i].is_finite());
                    prop_assert!(out.tau[i] >= -1.0 && out.tau[i] <= 1.0);
                }
                let finite_input = q.iter().chain(&v).chain(&rq).chain(&rdq).all(|x| x.is_finite())
                    && dt.is_finite() && dt > 0.0;
                prop_assert_eq!(out.report.input_ok, finite_input);
                if !finite_input {
                    prop_assert!(!out.report.constraint_ok);
                }
            }
            let st = [s.aux.beta1, s.aux.beta2, s.surface.xi1, s.surface.xi2];
            prop_assert!(st.iter().flatten().all(|x| x.is_finite()));
            prop_assert!(s.weights.w.iter().flatten().all(|x| x.is_finite()));
        }

        /// The same in f32, where overflow comes much sooner.
        #[test]
        fn step_is_total_in_f32(q in vec3(wild()), v in vec3(wild()), rq in vec3(wild())) {
            let c = Controller::<f32, 16>::new(ControllerParams::paper()).unwrap();
            let f = |a: [f64; 3]| [a[0] as f32, a[1] as f32, a[2] as f32];
            let r = RefPoint { q: f(rq), dq: [0.1; 3], ddq: [0.0; 3] };
            let mut s = c.init_state(&[0.4, -0.4, 0.3], &[0.1; 3], &r, &AuxState::default());
            for _ in 0..5 {
                let out = c.step(&mut s, 0.0, &f(q), &f(v), &r, 1e-3);
                prop_assert!(out.tau.iter().all(|t| t.is_finite() && t.abs() <= 300.0));
            }
        }
    }
}

#[test]
fn state_outside_the_set_gives_bounded_torque_and_a_flag() {
    let c = paper();
    let v = [0.1, 0.1, 0.1];
    let q0 = [0.4, -0.4, 0.3];
    let mut s = c.init_state(&q0, &v, &reference(0.0), &AuxState::default());
    let far = [3.0, -0.4, 0.3];
    assert!(matches!(
        c.check_inside(&s, &far, &v, &reference(0.0)),
        Err(Error::InitialOutsideConstraint { field: "initial.q", axis: 0, .. })
    ));
    let out = c.step(&mut s, 0.0, &far, &v, &reference(0.0), 1e-3);
    assert!(!out.report.constraint_ok && out.report.paper().unwrap().clipped && out.report.input_ok);
    assert!(out.tau_cmd.iter().all(|t| t.is_finite()));
    assert!(out.tau.iter().all(|t| t.abs() <= 300.0));
    assert!(out.report.margin1[0] < 0.0);
}

#[test]
fn invalid_parameters_name_their_field() {
    let mut p = ControllerParams::<f64, 16>::paper();
    p.barrier.b1[1] = 0.0;
    assert_eq!(Controller::new(p).unwrap_err().field(), "controller.b1");
    let mut p = ControllerParams::<f64, 16>::paper();
    p.saturation.min[2] = 400.0;
    assert_eq!(Controller::new(p).unwrap_err().field(), "controller.tau_min");
    let mut p = ControllerParams::<f64, 16>::paper();
    p.model.m = 0.0;
    assert_eq!(Controller::new(p).unwrap_err().field(), "model.m");
    let mut p = ControllerParams::<f64, 16>::paper();
    p.barrier.clip = 1.0;
    assert_eq!(Controller::new(p).unwrap_err().field(), "controller.barrier_clip");
    let mut p = ControllerParams::<f64, 16>::paper();
    p.backstepping.cross_term = CrossTerm::Paper { eps: 0.0 };
    assert_eq!(Controller::new(p).unwrap_err().field(), "controller.cross_eps");
}

#[test]
fn cross_terms_cancel_the_same_lyapunov_term() {
    // sum_i lambda2_i X_i = lambda1^T S e2 for both forms (away from e2_i = 0).
    let mut p = ControllerParams::<f64, 16>::paper();
    let c_ns = Controller::new(p).unwrap();
    p.backstepping.cross_term = CrossTerm::Paper { eps: 1e-300 };
    let c_p = Controller::new(p).unwrap();
    let q = [0.4, -0.4, 0.3];
    let v = [0.3, -0.2, 0.25];
    let s = c_ns.init_state(&q, &v, &reference(0.0), &AuxState::default());
    let t_ns = c_ns.law.terms(&s, 0.0, &q, &v, &reference(0.0));
    let t_p = c_p.law.terms(&s, 0.0, &q, &v, &reference(0.0));
    let r = &t_ns;
    let (sin, cos) = q[2].sin_cos();
    let s_e2 = crate::linalg::rotate(sin, cos, &t_ns.e2);
    let target: f64 = (0..3).map(|i| r.lambda1[i] * s_e2[i]).sum();
    // Recover X from the torque: B u = tau, X = (everything else) - u.
    let u_ns = crate::wheels::apply(&c_ns.model.B, &t_ns.allocated.tau_cmd, 3);
    let u_p = crate::wheels::apply(&c_p.model.B, &t_p.allocated.tau_cmd, 3);
    // u_ns - u_p = X_p - X_ns; combined with sum lambda2 X_ns = target:
    let x_p: Vec3<f64> = core::array::from_fn(|i| r.lambda1[i] * s_e2[i] / r.lambda2[i]);
    let x_ns: Vec3<f64> = core::array::from_fn(|i| x_p[i] - (u_ns[i] - u_p[i]));
    let got: f64 = (0..3).map(|i| r.lambda2[i] * x_ns[i]).sum();
    assert!((got - target).abs() < 1e-10, "{got} vs {target}");
}

#[test]
fn parameters_are_stored_once_and_composed_back() {
    let mut p = ControllerParams::<f64, 16>::paper();
    p.barrier.b1 = [0.4, 0.5, 0.6];
    p.surface = Surface::FirstOrder { tau_f: 0.02 };
    p.aux.compensation = crate::antiwindup::Compensation::limited_default();
    p.rbf.enabled = false;
    assert_eq!(Controller::new(p).unwrap().params(), p);
    assert_eq!(paper().params(), ControllerParams::paper());
}

#[test]
fn the_report_carries_the_papers_terms() {
    let c = paper();
    let (q, v) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut s = c.init_state(&q, &v, &reference(0.0), &AuxState::default());
    let out = c.step(&mut s, 0.0, &q, &v, &reference(0.0), 1e-3);
    let p = out.report.paper().unwrap();
    assert_eq!(out.report.law.paper_layout(), *p);
    let vc = c.virtual_control(&q, &reference(0.0), &[0.0; 3]);
    assert_eq!(vc.alpha, p.alpha);
    assert_eq!(vc.e1, out.report.e1);
    // A bad input still reports the paper's law, with zero terms.
    let bad = c.step(&mut s, 0.0, &[f64::NAN; 3], &v, &reference(0.0), 1e-3);
    assert_eq!(bad.report.law, LawTerms::Paper(PaperTerms::default()));
}

#[test]
fn runs_in_f32() {
    let c = Controller::<f32, 16>::new(ControllerParams::paper()).unwrap();
    let (q, v) = ([0.4f32, -0.4, 0.3], [0.1f32, 0.1, 0.1]);
    let r = RefPoint { q: [0.0f32; 3], dq: [0.15, 0.2, 0.1], ddq: [0.0; 3] };
    let mut s = c.init_state(&q, &v, &r, &AuxState::default());
    let out = c.step(&mut s, 0.0, &q, &v, &r, 1e-3);
    assert!(out.report.constraint_ok && out.tau.iter().all(|t| t.is_finite()));
}

/// The Lyapunov derivative with moving bounds (docs/funnels.md): along
/// random states, what the law assumes of `dV/dt` from the terms it
/// computes, (F2) with the brackets (F3) and (F4), equals the central
/// difference of `V` along the closed-loop flow at that instant. The exact
/// surface (`xi1' = alpha'` by (F10)), no network, no saturation, a model
/// equal to the plant: every term of (F2) is then one the law computes.
mod funnel_derivation {
    use super::*;
    use crate::funnel::{lyapunov, Opening, Recovery, Shape};
    use crate::linalg::rotate;
    use proptest::prelude::*;

    fn moving(which: usize) -> Controller<f64, 16> {
        let mut p = ControllerParams::<f64, 16>::paper();
        p.surface = Surface::Exact;
        p.rbf.enabled = false;
        let table = crate::funnel::Table::new("controller.b2_table", &[[0.0, 1.0], [2.0, 1.6], [4.0, 0.8], [9.0, 1.2]])
            .unwrap();
        (p.barrier.shape1, p.barrier.shape2) = match which {
            0 => (Shape::Exponential { final_bound: [0.9, 0.3, 0.7], rate: 0.4 }, Shape::Table(table)),
            _ => (
                Shape::PrescribedTime { final_bound: [0.3, 0.8, 0.4], time: 6.0 },
                Shape::Exponential { final_bound: [0.2, 0.9, 0.3], rate: 0.3 },
            ),
        };
        p.barrier.lower1 = [0.7, 1.0, 1.3];
        p.barrier.lower2 = [1.2, 0.8, 1.0];
        p.barrier.recovery = Recovery { enabled: true, trigger: 0.99, ..Recovery::paper() };
        Controller::new(p).unwrap()
    }

    /// The opening `o` a time `dt` later along its flow (F13): `x e^(-r dt)` once shrinking.
    fn flowed(o: &Opening<f64>, rate: f64, dt: f64) -> Opening<f64> {
        let f = |x: f64, hold: f64| if hold <= 0.0 { x * (-rate * dt).exp() } else { x };
        let m = |x: &Vec3<f64>| core::array::from_fn(|i| f(x[i], o.hold[i]));
        Opening { upper: m(&o.upper), lower: m(&o.lower), hold: o.hold }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, max_global_rejects: 4096, failure_persistence: None, ..ProptestConfig::default() })]
        #[test]
        fn dv_dt_the_law_assumes_is_the_flow_s(
            which in 0usize..2,
            t in 0.0f64..8.0,
            e1s in proptest::array::uniform3(-0.2f64..0.2),
            e2s in proptest::array::uniform3(-0.1f64..0.1),
            beta1 in proptest::array::uniform3(-0.05f64..0.05),
            beta2 in proptest::array::uniform3(-0.05f64..0.05),
            open in proptest::array::uniform4(0.0f64..0.2),
            held in proptest::array::uniform3(proptest::bool::ANY),
        ) {
            let c = moving(which);
            let law = c.law();
            let r1 = c.params().aux.l1;
            let l2 = c.params().aux.l2;
            let (k1, k2) = (c.params().backstepping.k1, c.params().backstepping.k2);
            let rate = c.params().barrier.recovery.rate;
            let hold = held.map(|h| if h { 0.05 } else { 0.0 });
            let o1 = Opening { upper: [open[0], 0.0, open[1]], lower: [open[1], open[2], 0.0], hold };
            let o2 = Opening { upper: [0.0, open[3], open[0]], lower: [open[2], 0.0, open[3]], hold };
            let mut state = State::<f64, 16>::with_aux(AuxState { beta1, beta2 });
            state.bounds.e1 = o1;
            state.bounds.e2 = o2;
            let reference = |t: f64| super::reference(t);
            // The pose and the velocity of the chosen errors (11), (12).
            let q: Vec3<f64> = core::array::from_fn(|i| reference(t).q[i] + beta1[i] + e1s[i]);
            let (s0, c0) = q[2].sin_cos();
            let (vc0, _, _) = law.virtual_control_moving(s0, c0, &q, &reference(t), &beta1, t, &o1);
            let v: Vec3<f64> = core::array::from_fn(|i| vc0.alpha[i] + beta2[i] + e2s[i]);
            let terms = law.terms(&state, t, &q, &v, &reference(t));
            let (b1, b2) = (terms.bounds1.unwrap(), terms.bounds2.unwrap());
            // Inside, away from the clip and the trigger.
            for i in 0..3 {
                prop_assume!(terms.e1[i].abs() < 0.9 * b1[i].side.b && terms.e2[i].abs() < 0.9 * b2[i].side.b);
                prop_assume!(!b1[i].reopened && !b2[i].reopened);
            }
            prop_assume!(terms.allocated.saturated.iter().all(|s| !s));
            let (sin, cos) = q[2].sin_cos();
            // What the law assumes (F2) with (F3), (F4): -(k - 2 g) V + the cross terms.
            let g = |b: &crate::funnel::AxisBound<f64>| b.side.db / b.side.b;
            let s_e2 = rotate(sin, cos, &terms.e2);
            let drift = c.model().drift(&v);
            let mut dv1 = 0.0;
            let mut dv2 = 0.0;
            let (_, _, m2) = (0, 0, terms.lambda2);
            let cross = {
                let st_l1 = crate::linalg::rotate_t(sin, cos, &terms.lambda1);
                let c2: Vec3<f64> = core::array::from_fn(|i| crate::barrier::cos2(terms.e2[i], b2[i].side.b));
                [c2[0] * st_l1[0], c2[1] * st_l1[1], c2[2] * st_l1[2]]
            };
            for i in 0..3 {
                let v1 = lyapunov(terms.e1[i], b1[i].side.b);
                let v2 = lyapunov(terms.e2[i], b2[i].side.b);
                dv1 += -(k1[i] - 2.0 * g(&b1[i])) * v1 + terms.lambda1[i] * s_e2[i];
                dv2 += -(k2[i] - 2.0 * g(&b2[i])) * v2 - m2[i] * cross[i] + m2[i] * drift[i] - 1.5 * m2[i] * m2[i];
            }
            // The flow: q' = S V, beta' of (10) with dtau = 0, V' = drift + B tau, the openings (F13).
            let dq = rotate(sin, cos, &v);
            let sb2 = rotate(sin, cos, &beta2);
            let db1: Vec3<f64> = core::array::from_fn(|i| -r1[i] * beta1[i] + sb2[i]);
            let db2: Vec3<f64> = core::array::from_fn(|i| -l2[i] * beta2[i]);
            let bt = c.model().input(&terms.allocated.tau);
            let dv: Vec3<f64> = core::array::from_fn(|i| drift[i] + bt[i]);
            let at = |h: f64| {
                let shift = |x: &Vec3<f64>, d: &Vec3<f64>| -> Vec3<f64> { core::array::from_fn(|i| x[i] + h * d[i]) };
                let (q, v, beta1, beta2) = (shift(&q, &dq), shift(&v, &dv), shift(&beta1, &db1), shift(&beta2, &db2));
                let o1 = flowed(&o1, rate, h);
                let o2 = flowed(&o2, rate, h);
                let (s, c_) = q[2].sin_cos();
                let (vc, b1, _) = law.virtual_control_moving(s, c_, &q, &reference(t + h), &beta1, t + h, &o1);
                let mut v1 = 0.0;
                let mut v2 = 0.0;
                for i in 0..3 {
                    let e2 = v[i] - vc.alpha[i] - beta2[i];
                    let b2 = c.barrier().bound2(&o2, i, t + h, e2);
                    v1 += lyapunov(vc.e1[i], b1[i].side.b);
                    v2 += lyapunov(e2, b2.side.b);
                }
                (v1, v2)
            };
            // Central differences at h and h/2, extrapolated (Richardson): O(h⁴).
            let central = |h: f64| {
                let (p, m) = (at(h), at(-h));
                ((p.0 - m.0) / (2.0 * h), (p.1 - m.1) / (2.0 * h))
            };
            let (a, b) = (central(1e-4), central(5e-5));
            let (fd1, fd2) = ((4.0 * b.0 - a.0) / 3.0, (4.0 * b.1 - a.1) / 3.0);
            prop_assert!((dv1 - fd1).abs() < 1e-7 * (1.0 + dv1.abs()), "dV1/dt: law {dv1}, flow {fd1}");
            prop_assert!((dv2 - fd2).abs() < 1e-7 * (1.0 + dv2.abs()), "dV2/dt: law {dv2}, flow {fd2}");
        }
    }
}

/// Constant bounds: the recovery on changes nothing, bit for bit, while no
/// error reaches its trigger (the paper's first 5 s), and the report shows
/// the bounds at nominal.
#[test]
fn recovery_without_an_upset_is_the_papers_law_bit_for_bit() {
    let plain = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
    let mut p = ControllerParams::<f64, 16>::paper();
    p.barrier.recovery.enabled = true;
    let on = Controller::new(p).unwrap();
    let plant = crate::Plant::new(crate::PlantParams::paper(), crate::ParamGroup::Plant).unwrap();
    use crate::reference::Trajectory;
    let reference = crate::reference::Sinusoid::<f64>::paper();
    let spec = crate::sim::SimSpec { dt: 1e-3, substeps: 1, n_steps: 5000 };
    let (q0, v0) = ([0.4, -0.4, 0.3], [0.1; 3]);
    let run = |c: &Controller<f64, 16>| {
        let mut out = std::vec::Vec::new();
        let mut s = c.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
        let d = crate::reference::SinusoidDisturbance::paper();
        crate::sim::simulate(&plant, c, &reference, &d, &crate::sim::NoNoise, &spec, &q0, &v0, &mut s, |r| {
            out.push((r.q, r.v, r.out));
        });
        out
    };
    let (a, b) = (run(&plain), run(&on));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y);
        let bounds = y.2.report.paper().unwrap().bounds;
        assert!(bounds.nominal && !bounds.reopened() && bounds.upper1 == [0.5; 3]);
    }
}

/// A reference that jumps 0.6 m, beyond b1 = 0.5: with the recovery the
/// bound re-opens (reported), holds the error, and shrinks back to
/// nominal; without it the barrier is left.
#[test]
fn a_jump_beyond_the_bound_reopens_it_and_it_shrinks_back() {
    let mut p = ControllerParams::<f64, 16>::paper();
    p.barrier.recovery.enabled = true;
    let on = Controller::new(p).unwrap();
    let (q, v) = ([0.0, 0.0, 0.0], [0.0; 3]);
    let r = |t: f64| RefPoint { q: [if t >= 1.0 { -0.6 } else { 0.0 }, 0.0, 0.0], dq: [0.0; 3], ddq: [0.0; 3] };
    let mut s = on.init_state(&q, &v, &r(0.0), &AuxState::default());
    let (mut t, dt) = (0.0, 1e-3);
    let mut events = 0;
    let mut nominal_again = None;
    let plant = crate::Plant::new(crate::PlantParams::paper(), crate::ParamGroup::Plant).unwrap();
    let (mut q, mut v) = (q, v);
    while t < 30.0 {
        let out = on.step(&mut s, t, &q, &v, &r(t), dt);
        let b = out.report.paper().unwrap().bounds;
        if b.reopened1[0] {
            events += 1;
            assert!(b.before1[0] < b.upper1[0] && (b.upper1[0] - 0.6 / 0.9).abs() < 1e-12, "{b:?}");
        }
        assert!(out.report.constraint_ok, "t = {t}: {b:?}");
        if t > 1.0 && b.nominal && nominal_again.is_none() {
            nominal_again = Some(t);
        }
        let (dq, dv) = plant.derivative(&q, &v, &out.tau, &[0.0; 3]);
        for i in 0..3 {
            q[i] += dt * dq[i];
            v[i] += dt * dv[i];
        }
        t += dt;
    }
    assert_eq!(events, 1);
    assert!(nominal_again.is_some_and(|t| t < 20.0), "{nominal_again:?}");
    assert!((q[0] + 0.6).abs() < 0.05, "tracks the new reference: {q:?}");
}
