//! C ABI of `omnictrl-core` (header: `include/omnictrl.h`).
//!
//! Nothing here allocates: the caller owns the memory of the controller and
//! its state (fixed-size, suitably aligned opaque structs, so they can live
//! on the stack or in static storage), and every call is a conversion to or
//! from the core's types. The controller is the paper's, in `f64`.

use core::ffi::c_char;
use core::mem::{align_of, size_of};
use omnictrl_core::differentiator::Levant;
use omnictrl_core::rbf::{Rbf, PAPER_CENTRE_RANGE};
use omnictrl_core::wheels::first3;
use omnictrl_core::{
    AuxState, Compensation, Controller, ControllerParams, CrossTerm, PlantParams, RefPoint, State, StepOutput,
};
use omnictrl_core::{Saturation, Surface};

/// Bytes reserved for a controller (checked against the real size at compile time).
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

/// Controller options, as `ControllerParams` (RBF centres uniform on
/// `[rbf_centre_lo, rbf_centre_hi]` on every axis; Levant's differentiator).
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
    /// Lower end of the uniform RBF centres (every axis).
    pub rbf_centre_lo: f64,
    /// Upper end of the uniform RBF centres (every axis).
    pub rbf_centre_hi: f64,
    /// RBF width sigma.
    pub rbf_width: f64,
    /// Lower torque limits per wheel, N m.
    pub tau_min: [f64; 3],
    /// Upper torque limits per wheel, N m.
    pub tau_max: [f64; 3],
    /// 0: non-singular (default), 1: the paper's literal form.
    pub cross_term: u32,
    /// Regularisation of the literal form.
    pub cross_eps: f64,
    /// 0: eq. (7) (default), 1: eq. (21), 2: off.
    pub compensation: u32,
    /// Relative clip of the barrier terms, 0 < c < 1.
    pub barrier_clip: f64,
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
    /// Commanded torque (25)(34), N m.
    pub tau_cmd: [f64; 3],
    /// Applied torque sat(tau) (6), N m.
    pub tau: [f64; 3],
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
/// Wheel 1 saturated (wheel 2: `<< 1`, wheel 3: `<< 2`).
pub const OMNICTRL_SATURATED_1: u32 = 16;

/// The core's parameters for the C ones: the paper's (`ControllerParams::paper`)
/// with every field the C struct carries replaced.
fn to_core(p: &OmnictrlParams) -> Result<ControllerParams<f64>, &'static str> {
    let m = &p.model;
    let mut c = ControllerParams::<f64>::paper();
    c.model = PlantParams { m: m.m, l: m.L, r: m.r, iv: m.Iv, iw: m.Iw, c: m.c, n: m.n };
    (c.backstepping.k1, c.backstepping.k2) = (p.k1, p.k2);
    (c.barrier.b1, c.barrier.b2, c.barrier.clip) = (p.b1, p.b2, p.barrier_clip);
    (c.aux.l1, c.aux.l2) = (p.L1, p.L2);
    c.surface = Surface::Levant(Levant { r1: p.r1, r2: p.r2 });
    c.rbf.nodes = p.rbf_nodes as usize;
    c.rbf.centres = Rbf::<f64, 64>::uniform_centres(c.rbf.nodes, p.rbf_centre_lo, p.rbf_centre_hi);
    (c.rbf.width, c.rbf.rho, c.rbf.rho_w) = (p.rbf_width, p.rho, p.rho_w);
    c.saturation = Saturation::from_slices(&p.tau_min, &p.tau_max);
    c.backstepping.cross_term = match p.cross_term {
        0 => CrossTerm::NonSingular,
        1 => CrossTerm::Paper { eps: p.cross_eps },
        _ => return Err("controller.cross_term: allowed values: 0 (non-singular), 1 (paper)"),
    };
    c.aux.compensation = match p.compensation {
        0 => Compensation::Eq7,
        1 => Compensation::Eq21,
        2 => Compensation::Off,
        _ => return Err("controller.compensation: allowed values: 0 (eq7), 1 (eq21), 2 (off)"),
    };
    Ok(c)
}

/// The C parameters of the core's: the inverse of [`to_core`] on what the C
/// struct can express (uniform centres, no limited compensation).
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
        rbf_centre_lo: PAPER_CENTRE_RANGE.0,
        rbf_centre_hi: PAPER_CENTRE_RANGE.1,
        rbf_width: c.rbf.width,
        tau_min: first3(&c.saturation.min),
        tau_max: first3(&c.saturation.max),
        cross_term,
        cross_eps,
        compensation,
        barrier_clip: c.barrier.clip,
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

/// Fills `out` with the paper's parameters (the core's `ControllerParams::paper`).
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
/// the field written (NUL-terminated) into `err[0..err_len]`.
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
    let built = to_core(p).map_err(Message::Static).and_then(|c| Controller::new(c).map_err(Message::Core));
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
enum Message {
    Static(&'static str),
    Core(omnictrl_core::Error),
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
        out.write(convert(&o, flags));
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
    for (i, &s) in r.saturated.iter().take(3).enumerate() {
        if s {
            f |= OMNICTRL_SATURATED_1 << i;
        }
    }
    f
}

fn convert(o: &StepOutput<f64>, flags: u32) -> OmnictrlOutput {
    let r = &o.report;
    let p = r.law.paper_layout();
    OmnictrlOutput {
        tau_cmd: first3(&o.tau_cmd),
        tau: first3(&o.tau),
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
mod tests {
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
            let f = omnictrl_step(
                &*ctrl,
                &mut *state,
                0.0,
                q.as_ptr(),
                v.as_ptr(),
                qr.as_ptr(),
                dqr.as_ptr(),
                1e-3,
                &mut out,
            );
            assert!(f & OMNICTRL_CONSTRAINT_OK != 0 && f & OMNICTRL_INPUT_OK != 0);
            // Same as the core directly.
            let c = Controller::<f64>::new(ControllerParams::paper()).unwrap();
            let r = RefPoint { q: qr, dq: dqr, ddq: [0.0; 3] };
            let mut s = c.init_state(&q, &v, &r, &AuxState::default());
            assert_eq!(first3(&c.step(&mut s, 0.0, &q, &v, &r, 1e-3).tau), out.tau);
            // The C defaults are the core's.
            assert_eq!(to_core(&p).unwrap(), ControllerParams::paper());
            // A bad parameter names its field.
            p.model.m = -1.0;
            assert_eq!(omnictrl_controller_init(&mut *ctrl, &p, err.as_mut_ptr(), err.len()), 1);
            let msg = core::ffi::CStr::from_ptr(err.as_ptr()).to_str().unwrap();
            assert!(msg.starts_with("model.m = -1"), "{msg}");
        }
    }
}
