use super::*;

#[test]
fn round_trip_through_the_c_abi() {
    let mut p = core::mem::MaybeUninit::<OmnictrlParams>::uninit();
    let mut ctrl = Box::new(OmnictrlController { opaque: [0; OMNICTRL_CONTROLLER_BYTES] });
    let mut state = Box::new(OmnictrlState { opaque: [0; OMNICTRL_STATE_BYTES] });
    let mut err = [0 as c_char; 256];
    let mut out = OmnictrlOutput::default();
    let (q, v, qr, dqr) = ([0.4, -0.4, 0.3], [0.1; 3], [0.0; 3], [0.15, 0.2, 0.1]);
    unsafe {
        omnictrl_params_paper(p.as_mut_ptr());
        let mut p = p.assume_init();
        assert_eq!(omnictrl_controller_init(&mut *ctrl, &p, err.as_mut_ptr(), err.len()), 0);
        omnictrl_state_init(&*ctrl, &mut *state, q.as_ptr(), v.as_ptr(), qr.as_ptr(), dqr.as_ptr());
        let f =
            omnictrl_step(&*ctrl, &mut *state, 0.0, q.as_ptr(), v.as_ptr(), qr.as_ptr(), dqr.as_ptr(), 1e-3, &mut out);
        assert!(f & OMNICTRL_CONSTRAINT_OK != 0 && f & OMNICTRL_INPUT_OK != 0);
        // Same as the core directly.
        let c = Controller::<f64>::new(ControllerParams::paper()).unwrap();
        let r = RefPoint { q: qr, dq: dqr, ddq: [0.0; 3] };
        let mut s = c.init_state(&q, &v, &r, &AuxState::default());
        let o = c.step(&mut s, 0.0, &q, &v, &r, 1e-3);
        assert_eq!((o.tau, o.tau_cmd, o.report.unmet), (out.tau, out.tau_cmd, out.unmet));
        assert_eq!(out.n_wheels, 3);
        // The C defaults are the core's.
        assert_eq!(to_core(&p).unwrap(), ControllerParams::paper());
        // A bad parameter names its field.
        p.model.m = -1.0;
        assert_eq!(omnictrl_controller_init(&mut *ctrl, &p, err.as_mut_ptr(), err.len()), 1);
        let msg = core::ffi::CStr::from_ptr(err.as_ptr()).to_str().unwrap();
        assert!(msg.starts_with("model.m = -1"), "{msg}");
    }
}

fn paper() -> OmnictrlParams {
    let mut p = core::mem::MaybeUninit::<OmnictrlParams>::uninit();
    // SAFETY: writes one OmnictrlParams.
    unsafe {
        omnictrl_params_paper(p.as_mut_ptr());
        p.assume_init()
    }
}

/// `omnictrl_controller_init` on `p`: the controller, or the message.
fn init(p: &OmnictrlParams) -> Result<Box<OmnictrlController>, String> {
    let mut ctrl = Box::new(OmnictrlController { opaque: [0; OMNICTRL_CONTROLLER_BYTES] });
    let mut err = [1 as c_char; 256];
    // SAFETY: valid storage, parameters and buffer.
    unsafe {
        match omnictrl_controller_init(&mut *ctrl, p, err.as_mut_ptr(), err.len()) {
            0 => Ok(ctrl),
            _ => Err(core::ffi::CStr::from_ptr(err.as_ptr()).to_str().unwrap().to_owned()),
        }
    }
}

/// Four omni wheels on the axes, driving counter-clockwise.
fn cross4() -> [OmnictrlWheel; 4] {
    [([0.4, 0.0], [0.0, 1.0]), ([0.0, 0.4], [-1.0, 0.0]), ([-0.4, 0.0], [0.0, -1.0]), ([0.0, -0.4], [1.0, 0.0])]
        .map(|(position, direction)| OmnictrlWheel { position, direction, radius: 0.05, roller_angle_deg: 0.0 })
}

fn custom(wheels: &[OmnictrlWheel]) -> OmnictrlParams {
    let mut p = paper();
    p.robot = OMNICTRL_ROBOT_CUSTOM;
    p.n_wheels = wheels.len() as u32;
    p.wheels[..wheels.len()].copy_from_slice(wheels);
    p
}

#[test]
fn the_defaults_are_the_papers_robot_with_limits_on_every_entry() {
    let p = paper();
    assert_eq!((p.robot, p.n_wheels, p.allocation, p.fault_wheel), (OMNICTRL_ROBOT_KIWI, 3, 0, 0));
    assert_eq!((p.tau_min, p.tau_max), ([-300.0; 8], [300.0; 8]));
    assert_eq!(p.allocation_regularisation, DEFAULT_REGULARISATION);
    assert_eq!(p.allocation_max_iterations, DEFAULT_MAX_ITERATIONS);
    // The kiwi's wheels, for reference: the third at (0, -L), driving along +x.
    let w = p.wheels[2];
    assert!((w.position[0]).abs() < 1e-15 && (w.position[1] + 0.4).abs() < 1e-15, "{w:?}");
    assert_eq!((w.direction, w.radius, w.roller_angle_deg), ([1.0, 0.0], 0.05, 0.0));
    assert_eq!(p.wheels[3], OmnictrlWheel::default());
    // Switching to a preset of four wheels needs only the robot and the count.
    let mut q = p;
    (q.robot, q.n_wheels) = (OMNICTRL_ROBOT_OMNI4, 4);
    let c = to_core(&q).unwrap();
    assert_eq!(c.robot, Layout::Preset(Preset::Omni4));
    assert_eq!(c.saturation, Saturation::uniform(4, -300.0, 300.0));
    assert!(init(&q).is_ok());
}

#[test]
fn every_new_field_survives_the_round_trip() {
    let mut cases = Vec::new();
    let mut c = ControllerParams::<f64>::paper();
    c.robot = Layout::Preset(Preset::Omni4);
    c.saturation = Saturation::from_slices(&[-10.0, -20.0, -30.0, -40.0], &[11.0, 21.0, 31.0, 41.0]);
    c.allocation = AllocationMode::Optimal { regularisation: 1e-6, max_iterations: 7 };
    cases.push(c);
    c.robot = Layout::Preset(Preset::Mecanum4);
    c.known_fault = Some(WheelFault { wheel: 3, effectiveness: 0.25, start: 2.5 });
    cases.push(c);
    let g = to_core(&custom(&cross4())).unwrap().robot;
    c.robot = g;
    c.allocation = AllocationMode::Clip;
    cases.push(c);
    let mut six = ControllerParams::<f64>::paper();
    let ring: Vec<Wheel<f64>> = (0..6)
        .map(|k| {
            let a = f64::from(k) * core::f64::consts::FRAC_PI_3;
            let (s, co) = a.sin_cos();
            Wheel { position: [0.3 * co, 0.3 * s], direction: [-s, co], radius: 0.04, roller_angle: 0.0 }
        })
        .collect();
    six.robot = Layout::Custom(Geometry::new(&ring).unwrap());
    six.saturation = Saturation::uniform(6, -5.0, 5.0);
    six.known_fault = Some(WheelFault { wheel: 5, effectiveness: 0.0, start: 0.0 });
    cases.push(six);
    for c in cases {
        let p = from_core(&c);
        assert_eq!(p.n_wheels as usize, c.robot.n_wheels());
        assert_eq!(to_core(&p).unwrap(), c);
        // And the controller built from it reports the same parameters.
        let ctrl = init(&p).unwrap();
        // SAFETY: initialised by omnictrl_controller_init.
        let built = unsafe { &*(&*ctrl as *const OmnictrlController).cast::<Controller<f64>>() };
        assert_eq!(built.params(), c);
        assert_eq!(from_core(&built.params()).fault_wheel, p.fault_wheel);
    }
    // The limits past the wheel count repeat the last wheel's.
    let p = from_core(&cases_first());
    assert_eq!(p.tau_min[4..], [-40.0; 4]);
    assert_eq!(p.tau_max[4..], [41.0; 4]);
}

fn cases_first() -> ControllerParams<f64> {
    let mut c = ControllerParams::<f64>::paper();
    c.robot = Layout::Preset(Preset::Omni4);
    c.saturation = Saturation::from_slices(&[-10.0, -20.0, -30.0, -40.0], &[11.0, 21.0, 31.0, 41.0]);
    c
}

#[test]
fn a_custom_robots_wheels_are_read_in_degrees_and_normalised() {
    let mut w = cross4();
    w[0].direction = [0.0, 3.0];
    w[1].roller_angle_deg = 45.0;
    let Layout::Custom(g) = to_core(&custom(&w)).unwrap().robot else { panic!("not custom") };
    assert_eq!(g.n(), 4);
    assert_eq!(g.wheels()[0].direction, [0.0, 1.0]);
    assert_eq!(g.wheels()[1].roller_angle, 45f64.to_radians());
    assert_eq!(g.wheels()[3].position, [0.0, -0.4]);
}

#[test]
fn bad_new_fields_are_refused_with_their_names() {
    let check = |p: OmnictrlParams, start: &str| {
        let msg = init(&p).err().unwrap_or_else(|| panic!("accepted, expected {start}"));
        assert!(msg.starts_with(start), "{msg} (expected {start})");
    };
    let mut w = cross4();
    w[1].radius = 0.0;
    check(custom(&w), "robot.wheels.radius[1] = 0");
    let mut w = cross4();
    w[2].direction = [0.0, 0.0];
    check(custom(&w), "robot.wheels.direction[2]");
    let mut w = cross4();
    w[0].roller_angle_deg = 85.0;
    check(custom(&w), "robot.wheels.roller_angle_deg[0] = 85");
    let mut w = cross4();
    w[3].position = w[0].position;
    check(custom(&w), "robot.wheels.position[3]");
    let mut w = cross4();
    w[0].position[1] = f64::NAN;
    check(custom(&w), "robot.wheels.position[0] = NaN");
    // Four parallel wheels cannot turn the robot.
    let w = cross4().map(|w| OmnictrlWheel { direction: [1.0, 0.0], position: [w.position[0], 0.0], ..w });
    check(custom(&[w[0], w[2], OmnictrlWheel { position: [0.1, 0.0], ..w[0] }]), "robot.wheels");
    check(custom(&cross4()[..2]), "robot.n_wheels = 2: allowed range: from 3 to 8 wheels");
    let mut p = custom(&cross4());
    p.n_wheels = 9;
    check(p, "robot.n_wheels = 9");
    let mut p = paper();
    p.robot = OMNICTRL_ROBOT_OMNI4;
    check(p, "robot.n_wheels = 3: allowed range: 4");
    p.n_wheels = 4;
    p.robot = OMNICTRL_ROBOT_KIWI;
    check(p, "robot.n_wheels = 4: allowed range: 3");
    p.robot = 4;
    check(p, "robot: allowed values");
    let mut p = paper();
    p.allocation = 2;
    check(p, "controller.allocation: allowed values");
    p.allocation = OMNICTRL_ALLOCATION_OPTIMAL;
    p.allocation_regularisation = -1.0;
    check(p, "controller.allocation_regularisation = -1");
    let mut p = paper();
    p.tau_min[2] = 400.0;
    check(p, "controller.tau_min[2] = 400");
    p.tau_min[2] = -300.0;
    p.tau_max[1] = f64::INFINITY;
    check(p, "controller.tau_max[1]");
    let mut p = paper();
    p.fault_wheel = 4;
    check(p, "faults.wheel.wheel = 4");
    p.fault_wheel = 1;
    p.fault_effectiveness = 1.5;
    check(p, "faults.wheel.effectiveness = 1.5");
    p.fault_effectiveness = 0.5;
    p.fault_start = f64::NAN;
    check(p, "faults.wheel.start");
    // Unused entries are not read.
    let mut p = paper();
    p.tau_min[3..].fill(f64::NAN);
    p.wheels = [OmnictrlWheel::default(); 8];
    assert!(init(&p).is_ok());
}

#[test]
fn a_step_on_four_wheels_reports_every_wheel() {
    let mut p = paper();
    (p.robot, p.n_wheels, p.allocation) = (OMNICTRL_ROBOT_OMNI4, 4, OMNICTRL_ALLOCATION_OPTIMAL);
    p.tau_min = [-2.0; 8];
    p.tau_max = [2.5; 8];
    let ctrl = init(&p).unwrap();
    let mut state = Box::new(OmnictrlState { opaque: [0; OMNICTRL_STATE_BYTES] });
    let mut out = OmnictrlOutput::default();
    let (q, v, qr, dqr) = ([0.4, -0.4, 0.3], [0.1; 3], [0.0; 3], [0.15, 0.2, 0.1]);
    // SAFETY: valid storage and vectors of three doubles.
    let f = unsafe {
        omnictrl_state_init(&*ctrl, &mut *state, q.as_ptr(), v.as_ptr(), qr.as_ptr(), dqr.as_ptr());
        omnictrl_step(&*ctrl, &mut *state, 0.0, q.as_ptr(), v.as_ptr(), qr.as_ptr(), dqr.as_ptr(), 1e-3, &mut out)
    };
    assert_eq!(f, out.flags);
    assert_eq!(out.n_wheels, 4);
    assert!(out.tau[..4].iter().all(|t| (-2.0..=2.5).contains(t)), "{:?}", out.tau);
    assert_eq!(out.tau[4..], [0.0; 4]);
    // Tight limits: some wheel saturates, only wheels 1 to 4 carry a bit,
    // and the demand is not met.
    assert_ne!(f & OMNICTRL_SATURATED_ALL, 0);
    assert_eq!(f & OMNICTRL_SATURATED_ALL & !(0xf * OMNICTRL_SATURATED_1), 0);
    assert!(out.unmet.iter().any(|u| u.abs() > 1e-9), "{:?}", out.unmet);
    // The same as the core directly.
    let c = Controller::<f64>::new(to_core(&p).unwrap()).unwrap();
    let r = RefPoint { q: qr, dq: dqr, ddq: [0.0; 3] };
    let mut s = c.init_state(&q, &v, &r, &AuxState::default());
    let o = c.step(&mut s, 0.0, &q, &v, &r, 1e-3);
    assert_eq!((o.tau, o.tau_cmd, o.report.unmet), (out.tau, out.tau_cmd, out.unmet));
    for (i, &sat) in o.report.saturated.iter().enumerate() {
        assert_eq!(f & (OMNICTRL_SATURATED_1 << i) != 0, sat, "wheel {i}");
    }
}
