//! C ABI of `omnictrl-core` (header: `include/omnictrl.h`).
//!
//! Nothing here allocates: the caller owns the memory of the controller and
//! its state (fixed-size, suitably aligned opaque structs, so they can live
//! on the stack or in static storage), and every call is a conversion to or
//! from the core's types. The controller is the paper's law, in `f64`, on
//! any of the core's robots (3 to 8 wheels: a preset or wheels given one by
//! one), with either torque allocation and optionally a known wheel fault.

use core::ffi::c_char;
use core::mem::{align_of, size_of};
use omnictrl_core::allocation::{AllocationMode, DEFAULT_MAX_ITERATIONS, DEFAULT_REGULARISATION};
use omnictrl_core::differentiator::Levant;
use omnictrl_core::rbf::{Rbf, PAPER_CENTRE_RANGE};
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{
    AuxState, Compensation, Controller, ControllerParams, CrossTerm, Error, PlantParams, RefPoint, State, StepOutput,
};
use omnictrl_core::{Geometry, Layout, Preset, Saturation, Surface, Wheel, WheelFault};

/// Bytes reserved for a controller (checked against the real size at compile
/// time; a controller of up to 8 wheels, with its allocation and a known
/// fault's second allocation, takes about 5 KB).
pub const OMNICTRL_CONTROLLER_BYTES: usize = 8192;
/// Bytes reserved for a controller state.
pub const OMNICTRL_STATE_BYTES: usize = 2048;

const _: () = assert!(size_of::<Controller<f64>>() <= OMNICTRL_CONTROLLER_BYTES);
const _: () = assert!(size_of::<State<f64>>() <= OMNICTRL_STATE_BYTES);
const _: () = assert!(align_of::<Controller<f64>>() <= 16 && align_of::<State<f64>>() <= 16);

/// Physical parameters (SI units), as `PlantParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
#[allow(non_snake_case)]
pub struct OmnictrlPlantParams {
    /// Mass, kg.
    pub m: f64,
    /// Centre-to-wheel distance, m.
    pub L: f64,
    /// Wheel radius, m.
    pub r: f64,
    /// Yaw inertia, kg m².
    pub Iv: f64,
    /// Wheel inertia, kg m².
    pub Iw: f64,
    /// Viscous friction, N m s/rad.
    pub c: f64,
    /// Gear ratio.
    pub n: f64,
}

/// Most wheels a robot can have (the length of the per-wheel arrays).
pub const OMNICTRL_MAX_WHEELS: usize = 8;
const _: () = assert!(OMNICTRL_MAX_WHEELS == MAX_WHEELS);

/// Robot selection (`robot` of the parameters): the paper's three omni wheels at 30°, 150°, 270° (default).
pub const OMNICTRL_ROBOT_KIWI: u32 = 0;
/// Robot selection (`robot` of the parameters): four omni wheels at 45°, 135°, 225°, 315°.
pub const OMNICTRL_ROBOT_OMNI4: u32 = 1;
/// Robot selection (`robot` of the parameters): four mecanum wheels at the corners of a square.
pub const OMNICTRL_ROBOT_MECANUM4: u32 = 2;
/// Robot selection (`robot` of the parameters): the first `n_wheels` entries of `wheels`.
pub const OMNICTRL_ROBOT_CUSTOM: u32 = 3;

/// Torque allocation (`allocation` of the parameters): `B^-1` (a right inverse for more than three
/// wheels), then each wheel clipped to its limits (the paper's, default).
pub const OMNICTRL_ALLOCATION_CLIP: u32 = 0;
/// Torque allocation (`allocation` of the parameters): box-constrained least squares.
pub const OMNICTRL_ALLOCATION_OPTIMAL: u32 = 1;

/// One wheel of a custom robot (body frame, SI units but the roller angle).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OmnictrlWheel {
    /// Contact point (x, y) from the centre of mass, m.
    pub position: [f64; 2],
    /// Drive direction (x, y): a positive wheel speed moves the chassis along
    /// it; any finite non-zero vector (normalised by the library).
    pub direction: [f64; 2],
    /// Wheel radius, m (> 0).
    pub radius: f64,
    /// Angle of the rollers' axles from `direction`, towards the wheel's
    /// axle, degrees (0 for an omni wheel, ±45 for a mecanum wheel; at most 80 in magnitude).
    pub roller_angle_deg: f64,
}

/// Controller options, as `ControllerParams` (RBF centres uniform on
/// `rbf_centre_range` on every axis; Levant's differentiator). The fields
/// carry the names of the scenario file's `[controller]` and `[model]` keys.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
#[allow(non_snake_case)]
pub struct OmnictrlParams {
    /// The controller's nominal model.
    pub model: OmnictrlPlantParams,
    /// Gains of (18), 1/s.
    pub k1: [f64; 3],
    /// Gains of (25), 1/s.
    pub k2: [f64; 3],
    /// Barrier bounds on e1 (m, m, rad).
    pub b1: [f64; 3],
    /// Barrier bounds on e2 (m/s, m/s, rad/s).
    pub b2: [f64; 3],
    /// Auxiliary-system gains L1 of (10), 1/s.
    pub L1: [f64; 3],
    /// Auxiliary-system gains L2 of (10), 1/s.
    pub L2: [f64; 3],
    /// Levant differentiator gain r1 of (24).
    pub r1: f64,
    /// Levant differentiator gain r2 of (24).
    pub r2: f64,
    /// Adaptation gain of (35), 1/s.
    pub rho: f64,
    /// Sigma-modification gain of (35).
    pub rho_w: f64,
    /// Number of RBF nodes, 1..64.
    pub rbf_nodes: u32,
    /// `[lo, hi]` of the uniform RBF centres (every axis), `lo < hi`.
    pub rbf_centre_range: [f64; 2],
    /// RBF width sigma.
    pub rbf_width: f64,
    /// Lower torque limits per wheel, N m (the first `n_wheels` are used).
    pub tau_min: [f64; OMNICTRL_MAX_WHEELS],
    /// Upper torque limits per wheel, N m (the first `n_wheels` are used).
    pub tau_max: [f64; OMNICTRL_MAX_WHEELS],
    /// 0: non-singular (default), 1: the paper's literal form.
    pub cross_term: u32,
    /// Regularisation of the literal form.
    pub cross_eps: f64,
    /// 0: eq. (7) (default), 1: eq. (21), 2: off.
    pub compensation: u32,
    /// Relative clip of the barrier terms, 0 < c < 1.
    pub barrier_clip: f64,
    /// The robot: `OMNICTRL_ROBOT_KIWI` (0, default), `_OMNI4` (1),
    /// `_MECANUM4` (2) or `_CUSTOM` (3). The presets are sized by `model.L`
    /// and `model.r`; a custom robot's wheels carry their own positions and radii.
    pub robot: u32,
    /// Number of wheels, 3 to 8: the preset's (3 for kiwi, 4 otherwise) or
    /// how many entries of `wheels` a custom robot has; also how many
    /// entries of `tau_min` and `tau_max` are used.
    pub n_wheels: u32,
    /// The wheels of a custom robot (first `n_wheels`; not read for a preset,
    /// where `omnictrl_params_paper` fills in the kiwi's for reference).
    pub wheels: [OmnictrlWheel; OMNICTRL_MAX_WHEELS],
    /// Torque allocation: `OMNICTRL_ALLOCATION_CLIP` (0, default) or `_OPTIMAL` (1).
    pub allocation: u32,
    /// Regularisation of the optimal allocation relative to the mean squared
    /// column norm of B (dimensionless, >= 0; default 1e-9).
    pub allocation_regularisation: f64,
    /// Most active-set iterations of the optimal allocation per step (default 32).
    pub allocation_max_iterations: u32,
    /// A wheel known to the controller to have lost torque, 1-based
    /// (1..n_wheels); 0 for none (default).
    pub fault_wheel: u32,
    /// Fraction of its torque the faulty wheel delivers, 0 (dead) to 1.
    pub fault_effectiveness: f64,
    /// Time from which it does, s (the allocation uses the weakened wheel from then on).
    pub fault_start: f64,
}

/// Opaque storage for a controller.
#[repr(C, align(16))]
pub struct OmnictrlController {
    opaque: [u8; OMNICTRL_CONTROLLER_BYTES],
}

/// Opaque storage for a controller state.
#[repr(C, align(16))]
pub struct OmnictrlState {
    opaque: [u8; OMNICTRL_STATE_BYTES],
}

/// One step's torques and report (see `Report` and `PaperTerms` in the core).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct OmnictrlOutput {
    /// Commanded torque (25)(34) per wheel, before the limits, N m (first
    /// `n_wheels` entries; zero past them).
    pub tau_cmd: [f64; OMNICTRL_MAX_WHEELS],
    /// Applied torque per wheel, within the limits, N m (first `n_wheels`
    /// entries; zero past them).
    pub tau: [f64; OMNICTRL_MAX_WHEELS],
    /// The robot's number of wheels.
    pub n_wheels: u32,
    /// Body-frame demand the wheels did not deliver, u - B tau (m/s², m/s²,
    /// rad/s²): zero to rounding while no wheel saturates.
    pub unmet: [f64; 3],
    /// Pose error e1 (11).
    pub e1: [f64; 3],
    /// Velocity error e2 (12).
    pub e2: [f64; 3],
    /// Virtual control alpha (18).
    pub alpha: [f64; 3],
    /// Dynamic-surface estimate of alpha' (24).
    pub alpha_dot: [f64; 3],
    /// lambda1 (16).
    pub lambda1: [f64; 3],
    /// lambda2 (16).
    pub lambda2: [f64; 3],
    /// RBF network output (9).
    pub nn: [f64; 3],
    /// Auxiliary state beta1 (10) at the start of the step.
    pub beta1: [f64; 3],
    /// Auxiliary state beta2 (10) at the start of the step.
    pub beta2: [f64; 3],
    /// Margins b1 - |e1|.
    pub margin1: [f64; 3],
    /// Margins b2 - |e2|.
    pub margin2: [f64; 3],
    /// `OMNICTRL_*` flag bits.
    pub flags: u32,
}

/// `|e1| < b1` and `|e2| < b2`.
pub const OMNICTRL_CONSTRAINT_OK: u32 = 1;
/// A barrier term was evaluated at a clipped error.
pub const OMNICTRL_CLIPPED: u32 = 2;
/// The inputs were finite and `dt > 0`.
pub const OMNICTRL_INPUT_OK: u32 = 4;
/// The torque law produced finite values.
pub const OMNICTRL_FINITE_OK: u32 = 8;
/// Wheel 1 saturated: its torque was clamped or held at a limit. Wheel `i`
/// (1-based, up to 8) is `OMNICTRL_SATURATED_1 << (i - 1)`: bits 4 to 11,
/// clear of the other flags (bits 0 to 3).
pub const OMNICTRL_SATURATED_1: u32 = 16;
/// Every wheel's saturation bit.
pub const OMNICTRL_SATURATED_ALL: u32 = 0xff << 4;
const _: () = assert!(OMNICTRL_SATURATED_ALL == OMNICTRL_SATURATED_1 * 0xff);
const _: () = assert!(
    OMNICTRL_SATURATED_ALL & (OMNICTRL_CONSTRAINT_OK | OMNICTRL_CLIPPED | OMNICTRL_INPUT_OK | OMNICTRL_FINITE_OK) == 0
);

/// The core's parameters for the C ones: the paper's (`ControllerParams::paper`)
/// with every field the C struct carries replaced.
fn to_core(p: &OmnictrlParams) -> Result<ControllerParams<f64>, Message> {
    let m = &p.model;
    let mut c = ControllerParams::<f64>::paper();
    c.model = PlantParams { m: m.m, l: m.L, r: m.r, iv: m.Iv, iw: m.Iw, c: m.c, n: m.n };
    (c.backstepping.k1, c.backstepping.k2) = (p.k1, p.k2);
    (c.barrier.b1, c.barrier.b2, c.barrier.clip) = (p.b1, p.b2, p.barrier_clip);
    (c.aux.l1, c.aux.l2) = (p.L1, p.L2);
    c.surface = Surface::Levant(Levant { r1: p.r1, r2: p.r2 });
    c.rbf.nodes = p.rbf_nodes as usize;
    c.rbf.centres = Rbf::<f64, 64>::uniform_centres(c.rbf.nodes, p.rbf_centre_range[0], p.rbf_centre_range[1]);
    (c.rbf.width, c.rbf.rho, c.rbf.rho_w) = (p.rbf_width, p.rho, p.rho_w);
    c.backstepping.cross_term = match p.cross_term {
        0 => CrossTerm::NonSingular,
        1 => CrossTerm::Paper { eps: p.cross_eps },
        _ => return Err(Message::Static("controller.cross_term: allowed values: 0 (non-singular), 1 (paper)")),
    };
    c.aux.compensation = match p.compensation {
        0 => Compensation::Eq7,
        1 => Compensation::Eq21,
        2 => Compensation::Off,
        _ => return Err(Message::Static("controller.compensation: allowed values: 0 (eq7), 1 (eq21), 2 (off)")),
    };
    let n = p.n_wheels as usize;
    let wheel_count = |allowed: &'static str| {
        Message::Core(Error::OutOfRange { field: "robot.n_wheels", index: None, value: n as f64, allowed })
    };
    c.robot = match p.robot {
        OMNICTRL_ROBOT_KIWI if n == 3 => Layout::Preset(Preset::Kiwi),
        OMNICTRL_ROBOT_KIWI => return Err(wheel_count("3 (the kiwi's wheels)")),
        OMNICTRL_ROBOT_OMNI4 if n == 4 => Layout::Preset(Preset::Omni4),
        OMNICTRL_ROBOT_OMNI4 => return Err(wheel_count("4 (the omni4's wheels)")),
        OMNICTRL_ROBOT_MECANUM4 if n == 4 => Layout::Preset(Preset::Mecanum4),
        OMNICTRL_ROBOT_MECANUM4 => return Err(wheel_count("4 (the mecanum4's wheels)")),
        OMNICTRL_ROBOT_CUSTOM if (3..=OMNICTRL_MAX_WHEELS).contains(&n) => {
            let mut wheels = [Wheel::default(); MAX_WHEELS];
            for (o, w) in wheels.iter_mut().zip(&p.wheels) {
                *o = Wheel {
                    position: w.position,
                    direction: w.direction,
                    radius: w.radius,
                    roller_angle: w.roller_angle_deg.to_radians(),
                };
            }
            Layout::Custom(Geometry::new(&wheels[..n]).map_err(Message::Core)?)
        }
        OMNICTRL_ROBOT_CUSTOM => return Err(wheel_count("from 3 to 8 wheels")),
        _ => {
            return Err(Message::Static("robot: allowed values: 0 (kiwi), 1 (omni4), 2 (mecanum4), 3 (custom)"));
        }
    };
    c.saturation = Saturation::from_slices(&p.tau_min[..n], &p.tau_max[..n]);
    c.allocation = match p.allocation {
        OMNICTRL_ALLOCATION_CLIP => AllocationMode::Clip,
        OMNICTRL_ALLOCATION_OPTIMAL => AllocationMode::Optimal {
            regularisation: p.allocation_regularisation,
            max_iterations: p.allocation_max_iterations,
        },
        _ => return Err(Message::Static("controller.allocation: allowed values: 0 (clip), 1 (optimal)")),
    };
    c.known_fault = match p.fault_wheel {
        0 => None,
        k => Some(WheelFault { wheel: k as usize - 1, effectiveness: p.fault_effectiveness, start: p.fault_start }),
    };
    Ok(c)
}

/// The C description of a geometry's wheels (directions normalised, roller
/// angles in degrees), zero past its wheel count.
fn wheels_of(g: &Geometry<f64>) -> [OmnictrlWheel; OMNICTRL_MAX_WHEELS] {
    let mut out = [OmnictrlWheel::default(); OMNICTRL_MAX_WHEELS];
    for (o, w) in out.iter_mut().zip(g.wheels()) {
        *o = OmnictrlWheel {
            position: w.position,
            direction: w.direction,
            radius: w.radius,
            roller_angle_deg: w.roller_angle.to_degrees(),
        };
    }
    out
}

/// `v`'s first `n` entries, then copies of the `n`-th (so that a robot with
/// more wheels gets the same limits on its extra wheels).
fn padded(v: &[f64; OMNICTRL_MAX_WHEELS], n: usize) -> [f64; OMNICTRL_MAX_WHEELS] {
    let n = n.clamp(1, OMNICTRL_MAX_WHEELS);
    core::array::from_fn(|i| v[i.min(n - 1)])
}

/// The C parameters of the core's: the inverse of [`to_core`] on what the C
/// struct can express (uniform centres, no limited compensation). The
/// entries of `tau_min`, `tau_max` past the wheel count repeat the last
/// wheel's; for a preset, `wheels` holds the preset's wheels (not read back).
fn from_core(c: &ControllerParams<f64>) -> OmnictrlParams {
    let m = c.model;
    let (r1, r2) = match c.surface {
        Surface::Levant(l) => (l.r1, l.r2),
        _ => (f64::NAN, f64::NAN),
    };
    let (cross_term, cross_eps) = match c.backstepping.cross_term {
        CrossTerm::NonSingular => (0, CrossTerm::<f64>::DEFAULT_EPS),
        CrossTerm::Paper { eps } => (1, eps),
    };
    let compensation = match c.aux.compensation {
        Compensation::Eq21 => 1,
        Compensation::Off => 2,
        _ => 0,
    };
    let n = c.robot.n_wheels();
    let (robot, wheels) = match c.robot {
        Layout::Preset(p) => {
            let code = match p {
                Preset::Kiwi => OMNICTRL_ROBOT_KIWI,
                Preset::Omni4 => OMNICTRL_ROBOT_OMNI4,
                Preset::Mecanum4 => OMNICTRL_ROBOT_MECANUM4,
            };
            (code, Geometry::preset(p, m.l, m.r).map(|g| wheels_of(&g)).unwrap_or_default())
        }
        Layout::Custom(g) => (OMNICTRL_ROBOT_CUSTOM, wheels_of(&g)),
    };
    let (allocation, allocation_regularisation, allocation_max_iterations) = match c.allocation {
        AllocationMode::Clip => (OMNICTRL_ALLOCATION_CLIP, DEFAULT_REGULARISATION, DEFAULT_MAX_ITERATIONS),
        AllocationMode::Optimal { regularisation, max_iterations } => {
            (OMNICTRL_ALLOCATION_OPTIMAL, regularisation, max_iterations)
        }
    };
    let (fault_wheel, fault_effectiveness, fault_start) = match c.known_fault {
        None => (0, 1.0, 0.0),
        Some(f) => (f.wheel as u32 + 1, f.effectiveness, f.start),
    };
    OmnictrlParams {
        model: OmnictrlPlantParams { m: m.m, L: m.l, r: m.r, Iv: m.iv, Iw: m.iw, c: m.c, n: m.n },
        k1: c.backstepping.k1,
        k2: c.backstepping.k2,
        b1: c.barrier.b1,
        b2: c.barrier.b2,
        L1: c.aux.l1,
        L2: c.aux.l2,
        r1,
        r2,
        rho: c.rbf.rho,
        rho_w: c.rbf.rho_w,
        rbf_nodes: c.rbf.nodes as u32,
        rbf_centre_range: [PAPER_CENTRE_RANGE.0, PAPER_CENTRE_RANGE.1],
        rbf_width: c.rbf.width,
        tau_min: padded(&c.saturation.min, c.saturation.wheels),
        tau_max: padded(&c.saturation.max, c.saturation.wheels),
        cross_term,
        cross_eps,
        compensation,
        barrier_clip: c.barrier.clip,
        robot,
        n_wheels: n as u32,
        wheels,
        allocation,
        allocation_regularisation,
        allocation_max_iterations,
        fault_wheel,
        fault_effectiveness,
        fault_start,
    }
}

fn write_message(err: *mut c_char, err_len: usize, msg: &dyn core::fmt::Display) {
    if err.is_null() || err_len == 0 {
        return;
    }
    struct Buf<'a> {
        out: &'a mut [u8],
        len: usize,
    }
    impl core::fmt::Write for Buf<'_> {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            for &b in s.as_bytes() {
                if self.len + 1 < self.out.len() {
                    self.out[self.len] = b;
                    self.len += 1;
                }
            }
            Ok(())
        }
    }
    // SAFETY: the caller passes a writable buffer of `err_len` bytes.
    let out = unsafe { core::slice::from_raw_parts_mut(err.cast::<u8>(), err_len) };
    let mut buf = Buf { out, len: 0 };
    let _ = core::fmt::write(&mut buf, format_args!("{msg}"));
    let end = buf.len;
    buf.out[end] = 0;
}

/// Fills `out` with the paper's parameters (the core's `ControllerParams::paper`):
/// the kiwi robot (`n_wheels` 3, its wheels in `wheels` for reference),
/// ±300 N m on every entry of `tau_min`/`tau_max` (so that choosing a
/// four-wheeled preset needs only `robot` and `n_wheels`), the clip
/// allocation (with the optimal one's default options) and no fault.
///
/// # Safety
/// `out` must point to writable memory for one `OmnictrlParams`.
#[no_mangle]
pub unsafe extern "C" fn omnictrl_params_paper(out: *mut OmnictrlParams) {
    if out.is_null() {
        return;
    }
    let p = from_core(&ControllerParams::<f64>::paper());
    // SAFETY: checked non-null; the caller guarantees it is writable.
    unsafe { out.write(p) };
}

/// Builds a controller into `out`. Returns 0, or 1 with a message naming
/// the field written (NUL-terminated) into `err[0..err_len]`: the core's
/// scenario names, with per-wheel fields indexed from 0 like the C arrays
/// (`robot.wheels.radius[1] = 0: ...` for `wheels[1].radius`,
/// `controller.tau_min[3]`), `robot.n_wheels` for a wheel count that does
/// not fit the robot, and `faults.wheel.wheel`, `.effectiveness`, `.start`
/// for `fault_wheel`, `fault_effectiveness`, `fault_start`.
///
/// # Safety
/// `out` writable, `params` readable, `err` null or writable for `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn omnictrl_controller_init(
    out: *mut OmnictrlController,
    params: *const OmnictrlParams,
    err: *mut c_char,
    err_len: usize,
) -> i32 {
    if out.is_null() || params.is_null() {
        write_message(err, err_len, &"null pointer");
        return 1;
    }
    // SAFETY: checked non-null.
    let p = unsafe { &*params };
    let built = to_core(p).and_then(|c| Controller::new(c).map_err(Message::Core));
    match built {
        Ok(ctrl) => {
            // SAFETY: the storage is large and aligned enough (asserted above).
            unsafe { out.cast::<Controller<f64>>().write(ctrl) };
            0
        }
        Err(e) => {
            write_message(err, err_len, &e);
            1
        }
    }
}

/// Why a controller could not be built.
#[derive(Debug, PartialEq)]
enum Message {
    Static(&'static str),
    Core(Error),
}

impl core::fmt::Display for Message {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Message::Static(s) => f.write_str(s),
            Message::Core(e) => write!(f, "{e}"),
        }
    }
}

/// # Safety
/// `v` must point to 3 readable doubles.
unsafe fn vec3(v: *const f64) -> [f64; 3] {
    if v.is_null() {
        return [f64::NAN; 3];
    }
    // SAFETY: the caller passes 3 doubles.
    unsafe { [*v, *v.add(1), *v.add(2)] }
}

/// Initial state: zero auxiliary states and weights, `xi1 = alpha(0)`.
///
/// # Safety
/// `ctrl` initialised by `omnictrl_controller_init`, `out` writable, the
/// vectors point to 3 doubles each.
#[no_mangle]
pub unsafe extern "C" fn omnictrl_state_init(
    ctrl: *const OmnictrlController,
    out: *mut OmnictrlState,
    q: *const f64,
    v: *const f64,
    qr: *const f64,
    qr_dot: *const f64,
) {
    if ctrl.is_null() || out.is_null() {
        return;
    }
    // SAFETY: initialised by omnictrl_controller_init; pointers as documented.
    unsafe {
        let c = &*ctrl.cast::<Controller<f64>>();
        let r = RefPoint { q: vec3(qr), dq: vec3(qr_dot), ddq: [0.0; 3] };
        let s = c.init_state(&vec3(q), &vec3(v), &r, &AuxState::default());
        out.cast::<State<f64>>().write(s);
    }
}

/// One control period (see `Controller::step`). Returns the flag bits, also
/// stored in `out->flags`. Never fails: bad inputs give zero torque and a
/// cleared `OMNICTRL_INPUT_OK`.
///
/// # Safety
/// As `omnictrl_state_init`; `state` initialised by it; `out` writable.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn omnictrl_step(
    ctrl: *const OmnictrlController,
    state: *mut OmnictrlState,
    t: f64,
    q: *const f64,
    v: *const f64,
    qr: *const f64,
    qr_dot: *const f64,
    dt: f64,
    out: *mut OmnictrlOutput,
) -> u32 {
    if ctrl.is_null() || state.is_null() || out.is_null() {
        return 0;
    }
    // SAFETY: as documented.
    unsafe {
        let c = &*ctrl.cast::<Controller<f64>>();
        let s = &mut *state.cast::<State<f64>>();
        let r = RefPoint { q: vec3(qr), dq: vec3(qr_dot), ddq: [0.0; 3] };
        let o = c.step(s, t, &vec3(q), &vec3(v), &r, dt);
        let flags = flags_of(&o);
        out.write(convert(&o, c.model().n_wheels(), flags));
        flags
    }
}

fn flags_of(o: &StepOutput<f64>) -> u32 {
    let r = &o.report;
    let mut f = 0;
    for (bit, on) in [
        (OMNICTRL_CONSTRAINT_OK, r.constraint_ok),
        (OMNICTRL_CLIPPED, r.paper().is_some_and(|p| p.clipped)),
        (OMNICTRL_INPUT_OK, r.input_ok),
        (OMNICTRL_FINITE_OK, r.finite_ok),
    ] {
        if on {
            f |= bit;
        }
    }
    for (i, &s) in r.saturated.iter().enumerate() {
        if s {
            f |= OMNICTRL_SATURATED_1 << i;
        }
    }
    f
}

fn convert(o: &StepOutput<f64>, n_wheels: usize, flags: u32) -> OmnictrlOutput {
    let r = &o.report;
    let p = r.law.paper_layout();
    OmnictrlOutput {
        tau_cmd: o.tau_cmd,
        tau: o.tau,
        n_wheels: n_wheels as u32,
        unmet: r.unmet,
        e1: r.e1,
        e2: r.e2,
        alpha: p.alpha,
        alpha_dot: p.alpha_dot,
        lambda1: p.lambda1,
        lambda2: p.lambda2,
        nn: p.nn,
        beta1: p.beta1,
        beta2: p.beta2,
        margin1: r.margin1,
        margin2: r.margin2,
        flags,
    }
}

#[cfg(test)]
mod tests;
