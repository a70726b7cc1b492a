//! Target `controller_new`: `Controller::new` (and the baselines'
//! constructors) on any parameters, every float any bit pattern or a value
//! near the paper's, every count and choice any number; then, if the
//! parameters were accepted, a few steps with the invariants of
//! [`crate::checks::step_checked`].
//!
//! Invariants: construction returns `Ok` or `Err` and never panics; the
//! parameters of a built controller build it again; its steps keep the
//! step invariants. With a measurement front end on, each step's
//! measurement goes through it first (with fuzzed wheel angles): its
//! output is finite or flagged invalid, and the step after it keeps the
//! invariants.

use crate::checks::{step_checked, InputCheck, Snapshot};
use crate::driver::Driver;
use crate::values::{vec3, Frame, F};
use arbitrary::{Arbitrary, Unstructured};
use omnictrl_core::allocation::{AllocationMode, DEFAULT_MAX_ITERATIONS, DEFAULT_REGULARISATION};
use omnictrl_core::baselines::{
    BaselineCommon, BaselineSpec, CascadePi, CascadePiGains, ComputedTorque, ComputedTorqueGains, SlidingMode,
    SlidingModeGains,
};
use omnictrl_core::differentiator::Levant;
use omnictrl_core::frontend::{FrontEndParams, FrontEndState, Gate, Observer};
use omnictrl_core::rbf::Rbf;
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{
    AuxState, Auxiliary, Backstepping, BarrierParams, Compensation, Controller, ControllerParams, CrossTerm, Geometry,
    Layout, Lyapunov, PlantParams, Preset, RbfParams, Real, Saturation, Surface, TrackingController, Wheel, WheelFault,
};

/// RBF capacity of the fuzzed controller.
pub const NODES: usize = 16;
/// Most steps one input runs.
pub const MAX_STEPS: usize = 8;

/// One wheel of a custom robot (nominal: the kiwi's wheel of the same index).
#[derive(Arbitrary, Debug, Clone)]
pub struct WheelIn {
    /// Contact point.
    pub position: [F; 2],
    /// Drive direction.
    pub direction: [F; 2],
    /// Radius.
    pub radius: F,
    /// Roller angle, rad.
    pub roller_angle: F,
}

/// Which law is built.
#[derive(Arbitrary, Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawIn {
    /// The paper's.
    Paper,
    /// Computed torque.
    ComputedTorque,
    /// Sliding mode.
    SlidingMode,
    /// Cascade PI.
    CascadePi,
}

/// One input of the target.
#[derive(Arbitrary, Debug, Clone)]
pub struct Case {
    /// Computes in `f32` (else `f64`).
    pub f32: bool,
    /// The law.
    pub law: LawIn,
    /// `m, L, r, Iv, Iw, c, n` of the nominal model.
    pub model: [F; 7],
    /// Backstepping gains.
    pub k1: [F; 3],
    /// See `k1`.
    pub k2: [F; 3],
    /// Cross term: even the non-singular one, odd the paper's.
    pub cross_term: u8,
    /// The paper's cross term's regularisation.
    pub cross_eps: F,
    /// Bounds.
    pub b1: [F; 3],
    /// See `b1`.
    pub b2: [F; 3],
    /// Quadratic Lyapunov terms (else the barrier).
    pub quadratic: bool,
    /// Barrier clip.
    pub clip: F,
    /// Surface: Levant, first order, exact (modulo 3).
    pub surface: u8,
    /// Levant's gains.
    pub r1: F,
    /// See `r1`.
    pub r2: F,
    /// First-order filter's time constant.
    pub tau_f: F,
    /// RBF network on.
    pub rbf_off: bool,
    /// Node count (any, 0 and beyond the capacity included).
    pub rbf_nodes: u8,
    /// Centres: uniform on `[lo, hi]` if empty, else these (cycled).
    pub rbf_centres: Vec<[F; 3]>,
    /// See `rbf_centres`.
    pub rbf_lo: F,
    /// See `rbf_centres`.
    pub rbf_hi: F,
    /// Width.
    pub rbf_width: F,
    /// Adaptation gain.
    pub rho: F,
    /// Leakage.
    pub rho_w: F,
    /// Auxiliary gains.
    pub l1: [F; 3],
    /// See `l1`.
    pub l2: [F; 3],
    /// Compensation: eq7, eq21, off, limited (modulo 4).
    pub compensation: u8,
    /// Limited compensation's limits.
    pub dtau_max: [F; MAX_WHEELS],
    /// See `dtau_max`.
    pub beta2_max: [F; 3],
    /// Limits given for this many wheels (any; nominal: the robot's).
    pub sat_wheels: Option<u8>,
    /// Lower limits.
    pub tau_min: [F; MAX_WHEELS],
    /// Upper limits.
    pub tau_max: [F; MAX_WHEELS],
    /// Robot: kiwi, omni4, mecanum4, custom (modulo 4).
    pub robot: u8,
    /// A custom robot's wheels (any count).
    pub wheels: Vec<WheelIn>,
    /// Optimal allocation (else clip).
    pub optimal: bool,
    /// Its regularisation.
    pub regularisation: F,
    /// Its iteration bound (nominal if `None`).
    pub max_iterations: Option<u32>,
    /// A known fault: wheel (any), effectiveness, start.
    pub fault: Option<(u8, F, F)>,
    /// Computed-torque gains `kp`, `kd`.
    pub ct: [[F; 3]; 2],
    /// Sliding-mode gains `lambda`, `k`, `phi`.
    pub smc: [[F; 3]; 3],
    /// Cascade gains: pose, wheel `kp`, wheel `ki`.
    pub pi_pose: [F; 3],
    /// See `pi_pose`.
    pub pi_kp: [F; MAX_WHEELS],
    /// See `pi_pose`.
    pub pi_ki: [F; MAX_WHEELS],
    /// The steps run if the parameters are accepted.
    pub frames: Vec<Frame>,
    /// The front end's outlier gate: bound per axis and periods `K`.
    pub gate: Option<([F; 3], u32)>,
    /// The front end's velocity observer: bandwidth.
    pub observer: Option<F>,
    /// The wheel angles read at each step (nominal: zero), for the observer.
    pub encoder: Vec<[F; MAX_WHEELS]>,
}

fn arr<T: Real, const K: usize>(v: &[F; K], nominal: f64) -> [T; K] {
    core::array::from_fn(|i| v[i].get(nominal))
}

fn v3<T: Real>(v: &[F; 3], nominal: f64) -> [T; 3] {
    arr(v, nominal)
}

/// The robot layout of a case (a custom robot's wheels checked by
/// `Geometry::new`, which must not panic either).
fn layout<T: Real>(c: &Case, model: &PlantParams<T>) -> Option<Layout<T>> {
    Some(match c.robot % 4 {
        0 => Layout::Preset(Preset::Kiwi),
        1 => Layout::Preset(Preset::Omni4),
        2 => Layout::Preset(Preset::Mecanum4),
        _ => {
            let l = model.l.to_f64_lossless();
            let r = model.r.to_f64_lossless();
            let kiwi = Geometry::<f64>::preset(Preset::Kiwi, 0.2, 0.05).ok()?;
            let nominal = |i: usize| kiwi.wheels()[i % 3];
            let wheels: Vec<Wheel<T>> = c
                .wheels
                .iter()
                .take(MAX_WHEELS + 2)
                .enumerate()
                .map(|(i, w)| {
                    let k = nominal(i);
                    let scale = if l.is_finite() { l / 0.2 } else { 1.0 };
                    Wheel {
                        position: [w.position[0].get(k.position[0] * scale), w.position[1].get(k.position[1] * scale)],
                        direction: [w.direction[0].get(k.direction[0]), w.direction[1].get(k.direction[1])],
                        radius: w.radius.get(if r.is_finite() { r } else { 0.05 }),
                        roller_angle: w.roller_angle.get(0.0),
                    }
                })
                .collect();
            Layout::Custom(Geometry::new(&wheels).ok()?)
        }
    })
}

fn params<T: Real>(c: &Case) -> Option<ControllerParams<T, NODES>> {
    let p = ControllerParams::<f64, NODES>::paper();
    let m = &p.model;
    let model = PlantParams {
        m: c.model[0].get(m.m),
        l: c.model[1].get(m.l),
        r: c.model[2].get(m.r),
        iv: c.model[3].get(m.iv),
        iw: c.model[4].get(m.iw),
        c: c.model[5].get(m.c),
        n: c.model[6].get(m.n),
    };
    let robot = layout(c, &model)?;
    let n = robot.n_wheels();
    let cross_term = if c.cross_term.is_multiple_of(2) {
        CrossTerm::NonSingular
    } else {
        CrossTerm::Paper { eps: c.cross_eps.get(CrossTerm::<f64>::DEFAULT_EPS) }
    };
    let surface = match c.surface % 3 {
        0 => Surface::Levant(Levant { r1: c.r1.get(1.1), r2: c.r2.get(1.1) }),
        1 => Surface::FirstOrder { tau_f: c.tau_f.get(Surface::<f64>::DEFAULT_TAU_F) },
        _ => Surface::Exact,
    };
    let nodes = if c.rbf_nodes == 0 { p.rbf.nodes } else { usize::from(c.rbf_nodes) - 1 };
    let centres = if c.rbf_centres.is_empty() {
        Rbf::<T, NODES>::uniform_centres(nodes, c.rbf_lo.get(-1.0), c.rbf_hi.get(1.0))
    } else {
        let uniform = Rbf::<f64, NODES>::uniform_centres(nodes, -1.0, 1.0);
        core::array::from_fn(|j| vec3(&c.rbf_centres[j % c.rbf_centres.len()], &uniform[j]))
    };
    let compensation = match c.compensation % 4 {
        0 => Compensation::Eq7,
        1 => Compensation::Eq21,
        2 => Compensation::Off,
        _ => Compensation::Limited { dtau_max: arr(&c.dtau_max, 0.1), beta2_max: v3(&c.beta2_max, 0.05) },
    };
    let wheels = c.sat_wheels.map_or(n, usize::from);
    let mut saturation = Saturation::uniform(wheels, T::zero(), T::zero());
    for i in 0..saturation.wheels {
        saturation.min[i] = c.tau_min[i].get(-300.0);
        saturation.max[i] = c.tau_max[i].get(300.0);
    }
    let allocation = if c.optimal {
        AllocationMode::Optimal {
            regularisation: c.regularisation.get(DEFAULT_REGULARISATION),
            max_iterations: c.max_iterations.unwrap_or(DEFAULT_MAX_ITERATIONS),
        }
    } else {
        AllocationMode::Clip
    };
    let known_fault = c.fault.map(|(wheel, e, start)| WheelFault {
        wheel: usize::from(wheel),
        effectiveness: e.get(0.5),
        start: start.get(0.002),
    });
    Some(ControllerParams {
        model,
        backstepping: Backstepping { k1: v3(&c.k1, 0.5), k2: v3(&c.k2, 0.1), cross_term },
        barrier: BarrierParams {
            b1: v3(&c.b1, 0.5),
            b2: v3(&c.b2, 0.5),
            lyapunov: if c.quadratic { Lyapunov::Quadratic } else { Lyapunov::Barrier },
            clip: c.clip.get(1e-3),
        },
        surface,
        rbf: RbfParams {
            enabled: !c.rbf_off,
            nodes,
            centres,
            width: c.rbf_width.get(2.0),
            rho: c.rho.get(2.0),
            rho_w: c.rho_w.get(2.0),
        },
        aux: Auxiliary { l1: v3(&c.l1, 1.0), l2: v3(&c.l2, 1.0), compensation },
        saturation,
        robot,
        allocation,
        known_fault,
        frontend: FrontEndParams {
            gate: c.gate.map(|(bound, periods)| Gate { bound: v3(&bound, Gate::<f64>::DEFAULT_BOUND[0]), periods }),
            observer: c.observer.map(|w| Observer { bandwidth: w.get(Observer::<f64>::DEFAULT_BANDWIDTH) }),
        },
    })
}

fn steps<T: Real, C: TrackingController<T>>(ctrl: &C, sat: &Saturation<T>, robot: &Layout<T>, c: &Case)
where
    C::State: Snapshot,
{
    // The driver's plant is the paper's on the controller's preset robot, or
    // the kiwi for a custom one (the torques then only feed the plant's
    // first three wheels: still a loop, if a mismatched one).
    let layout = match robot {
        Layout::Preset(p) => Layout::Preset(*p),
        Layout::Custom(g) if g.n() == 3 => Layout::Custom(g.cast()),
        Layout::Custom(_) => Layout::Preset(Preset::Omni4),
    };
    let driver_ok = Driver::try_new(&layout);
    let mut driver = match driver_ok {
        Some(d) => d,
        None => Driver::new(&Layout::default()),
    };
    let aux = AuxState::default();
    let init = Frame::nominal().inputs::<T>(&driver.nominal());
    let mut state = ctrl.init_state(&init.q, &init.v, &init.r, &aux);
    let mut cleaner = FrontEndState::new();
    let mut last_tau = [T::zero(); MAX_WHEELS];
    for (k, frame) in c.frames.iter().take(MAX_STEPS).enumerate() {
        let mut inp = frame.inputs::<T>(&driver.nominal());
        if let Some((fe, model)) = ctrl.front_end() {
            // The cleaned measurement replaces the measured one; the step's
            // invariants are then checked on what the law was given.
            let angles: Option<[T; MAX_WHEELS]> = c.encoder.get(k).map(|a| core::array::from_fn(|i| a[i].get(0.0)));
            let o = fe.step(&mut cleaner, model, &inp.q, &inp.v, angles.as_ref(), &last_tau, inp.dt);
            let finite = o.q.iter().chain(&o.v).all(|x| x.is_finite());
            assert!(finite || o.report.invalid, "a non-finite front-end output not flagged\n{inp:?}\n{o:?}");
            (inp.q, inp.v) = (o.q, o.v);
        }
        let out = step_checked(ctrl, &mut state, &inp, sat, sat.wheels, InputCheck::Exact);
        last_tau = out.tau;
        driver.advance(&out.tau);
    }
}

fn run_in<T: Real>(c: &Case) {
    let Some(p) = params::<T>(c) else { return };
    match c.law {
        LawIn::Paper => {
            let Ok(ctrl) = Controller::new(p) else { return };
            let again = ctrl.params();
            if let Err(e) = Controller::new(again) {
                panic!("the parameters of a built controller are refused: {e}\n{again:?}");
            }
            steps(&ctrl, &p.saturation, &p.robot, c);
        }
        law => {
            let spec = BaselineSpec {
                model: p.model,
                robot: p.robot,
                saturation: p.saturation,
                allocation: p.allocation,
                b1: p.barrier.b1,
                b2: p.barrier.b2,
            };
            let Ok(common) = BaselineCommon::new(spec) else { return };
            match law {
                LawIn::ComputedTorque => {
                    let g = ComputedTorqueGains { kp: v3(&c.ct[0], 4.0), kd: v3(&c.ct[1], 4.0) };
                    let Ok(ctrl) = ComputedTorque::new(common, g) else { return };
                    steps(&ctrl, &p.saturation, &p.robot, c);
                }
                LawIn::SlidingMode => {
                    let g =
                        SlidingModeGains { lambda: v3(&c.smc[0], 2.0), k: v3(&c.smc[1], 1.0), phi: v3(&c.smc[2], 0.1) };
                    let Ok(ctrl) = SlidingMode::new(common, g) else { return };
                    steps(&ctrl, &p.saturation, &p.robot, c);
                }
                _ => {
                    let g =
                        CascadePiGains { kp_pose: v3(&c.pi_pose, 0.5), kp: arr(&c.pi_kp, 2.0), ki: arr(&c.pi_ki, 4.0) };
                    let Ok(ctrl) = CascadePi::new(common, g) else { return };
                    steps(&ctrl, &p.saturation, &p.robot, c);
                }
            }
        }
    }
}

/// The target: any bytes, read as a [`Case`].
pub fn run(data: &[u8]) {
    let Ok(case) = Case::arbitrary_take_rest(Unstructured::new(data)) else { return };
    run_case(&case);
}

/// One case, in the float type it asks for.
pub fn run_case(case: &Case) {
    if case.f32 {
        run_in::<f32>(case);
    } else {
        run_in::<f64>(case);
    }
}
