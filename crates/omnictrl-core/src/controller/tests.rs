use super::*;

#[test]
fn memory_footprint_is_what_the_docs_say() {
    // docs/embedded.md quotes these bounds; the state is what a firmware
    // keeps between periods, the controller what it builds once.
    use core::mem::size_of;
    assert!(size_of::<Controller<f32, 16>>() <= 2304);
    assert!(size_of::<State<f32, 16>>() <= 256);
    assert!(size_of::<Controller<f64, 64>>() <= 5376);
    assert!(size_of::<State<f64, 64>>() <= 1664);
    assert!(size_of::<StepOutput<f32>>() <= 256);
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
