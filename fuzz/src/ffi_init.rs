//! Target `ffi_init`: the C interface from parameter bytes to steps.
//!
//! `omnictrl_params_paper` fills the parameters; the input then either
//! overwrites any of their bytes with its own (every field of the struct is
//! an `f64` or a `u32`, so any bytes are a value) or sets chosen fields to
//! fuzz values (robot presets, custom wheels, wheel counts, limits,
//! allocation, fault, every gain). `omnictrl_controller_init` must return 0
//! or 1 and, on 1, a NUL-terminated message within the buffer given (any
//! length, or none); on 0, `omnictrl_state_init` and `omnictrl_step` (with
//! any vectors, null pointers included) must give torques finite and within
//! the limits of the first `n_wheels` wheels, zero past them, and flags
//! that clear `OMNICTRL_INPUT_OK` for a non-finite input.

use crate::values::{Frame, Nominal, F};
use arbitrary::{Arbitrary, Unstructured};
use omnictrl::{
    omnictrl_controller_init, omnictrl_params_paper, omnictrl_state_init, omnictrl_step, OmnictrlController,
    OmnictrlOutput, OmnictrlParams, OmnictrlState, OmnictrlWheel, OMNICTRL_FINITE_OK, OMNICTRL_INPUT_OK,
    OMNICTRL_MAX_WHEELS, OMNICTRL_SATURATED_1,
};
use omnictrl_core::reference::{Sinusoid, Trajectory};
use std::mem::{size_of, MaybeUninit};

/// Most steps one input runs.
pub const MAX_STEPS: usize = 16;

/// A count or a choice: usually small, sometimes any `u32`.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum Count {
    /// The paper's value.
    Nominal,
    /// `0..=255`.
    Small(u8),
    /// Any.
    Any(u32),
}

impl Count {
    fn get(self, nominal: u32) -> u32 {
        match self {
            Count::Nominal => nominal,
            Count::Small(k) => u32::from(k),
            Count::Any(k) => k,
        }
    }
}

/// One wheel of a custom robot.
#[derive(Arbitrary, Debug, Clone)]
pub struct WheelIn {
    /// Which entry of `wheels` (modulo 8).
    pub index: u8,
    /// Contact point.
    pub position: [F; 2],
    /// Drive direction.
    pub direction: [F; 2],
    /// Radius.
    pub radius: F,
    /// Roller angle, degrees.
    pub roller_angle_deg: F,
}

/// Chosen fields, each a fuzz value over the paper's.
#[derive(Arbitrary, Debug, Clone)]
pub struct Fields {
    /// `m, L, r, Iv, Iw, c, n`.
    pub model: [F; 7],
    /// `k1, k2, b1, b2, L1, L2`.
    pub gains: [[F; 3]; 6],
    /// `r1, r2, rho, rho_w, rbf_centre_range[0], rbf_centre_range[1], rbf_width, cross_eps, barrier_clip`.
    pub scalars: [F; 9],
    /// `rbf_nodes`.
    pub rbf_nodes: Count,
    /// Limits per wheel.
    pub tau_min: [F; OMNICTRL_MAX_WHEELS],
    /// See `tau_min`.
    pub tau_max: [F; OMNICTRL_MAX_WHEELS],
    /// `cross_term`, `compensation`, `robot`, `n_wheels`, `allocation`,
    /// `allocation_max_iterations`, `fault_wheel`.
    pub choices: [Count; 7],
    /// Wheels of a custom robot, written over the kiwi's.
    pub wheels: Vec<WheelIn>,
    /// `allocation_regularisation`, `fault_effectiveness`, `fault_start`.
    pub tail: [F; 3],
}

/// How the parameters are made.
#[derive(Arbitrary, Debug, Clone)]
pub enum ParamsIn {
    /// The paper's with `bytes` written from byte `offset` (modulo the size).
    Bytes {
        /// Where the bytes go.
        offset: u16,
        /// The bytes.
        bytes: Vec<u8>,
    },
    /// The paper's with chosen fields set.
    Fields(Box<Fields>),
}

/// A vector argument: a fuzz value or a null pointer.
#[derive(Arbitrary, Debug, Clone)]
pub struct Step {
    /// The values.
    pub frame: Frame,
    /// Bit k set: the k-th vector (q, v, q_r, q_r') is passed as null.
    pub nulls: u8,
}

/// One input of the target.
#[derive(Arbitrary, Debug, Clone)]
pub struct Case {
    /// The parameters.
    pub params: ParamsIn,
    /// Length of the message buffer: a null buffer, or 1, 2, 16, 64 or 256 bytes.
    pub err_len: u8,
    /// Pass null pointers to the calls (a bit per pointer: init's `out`,
    /// `params`; step's controller, state, output).
    pub null_calls: u8,
    /// The state's initial vectors.
    pub init: Step,
    /// The steps.
    pub steps: Vec<Step>,
}

fn paper() -> OmnictrlParams {
    let mut p = MaybeUninit::<OmnictrlParams>::zeroed();
    // SAFETY: a writable `OmnictrlParams`; it fills every field.
    unsafe {
        omnictrl_params_paper(p.as_mut_ptr());
        p.assume_init()
    }
}

/// The parameters of a case.
pub fn params(p: &ParamsIn) -> OmnictrlParams {
    let mut out = paper();
    match p {
        ParamsIn::Bytes { offset, bytes } => {
            let size = size_of::<OmnictrlParams>();
            let start = usize::from(*offset) % size;
            let len = bytes.len().min(size - start);
            // SAFETY: the bytes written lie inside `out`; every field of
            // `OmnictrlParams` is an `f64` or a `u32` (or arrays and structs
            // of them), for which any bytes are a valid value.
            unsafe {
                let dst = (&mut out as *mut OmnictrlParams).cast::<u8>().add(start);
                core::ptr::copy_nonoverlapping(bytes.as_ptr(), dst, len);
            }
        }
        ParamsIn::Fields(f) => set_fields(&mut out, f),
    }
    out
}

fn set_fields(p: &mut OmnictrlParams, f: &Fields) {
    let m = &mut p.model;
    for (dst, v) in [&mut m.m, &mut m.L, &mut m.r, &mut m.Iv, &mut m.Iw, &mut m.c, &mut m.n].into_iter().zip(&f.model) {
        *dst = v.to_f64(*dst);
    }
    for (dst, v) in [&mut p.k1, &mut p.k2, &mut p.b1, &mut p.b2, &mut p.L1, &mut p.L2].into_iter().zip(&f.gains) {
        for i in 0..3 {
            dst[i] = v[i].to_f64(dst[i]);
        }
    }
    let [centre_lo, centre_hi] = &mut p.rbf_centre_range;
    let scalars = [
        &mut p.r1,
        &mut p.r2,
        &mut p.rho,
        &mut p.rho_w,
        centre_lo,
        centre_hi,
        &mut p.rbf_width,
        &mut p.cross_eps,
        &mut p.barrier_clip,
    ];
    for (dst, v) in scalars.into_iter().zip(&f.scalars) {
        *dst = v.to_f64(*dst);
    }
    p.rbf_nodes = f.rbf_nodes.get(p.rbf_nodes);
    for i in 0..OMNICTRL_MAX_WHEELS {
        p.tau_min[i] = f.tau_min[i].to_f64(p.tau_min[i]);
        p.tau_max[i] = f.tau_max[i].to_f64(p.tau_max[i]);
    }
    let choices = [
        &mut p.cross_term,
        &mut p.compensation,
        &mut p.robot,
        &mut p.n_wheels,
        &mut p.allocation,
        &mut p.allocation_max_iterations,
        &mut p.fault_wheel,
    ];
    for (dst, c) in choices.into_iter().zip(&f.choices) {
        *dst = c.get(*dst);
    }
    for w in f.wheels.iter().take(2 * OMNICTRL_MAX_WHEELS) {
        let k = usize::from(w.index) % OMNICTRL_MAX_WHEELS;
        let o: &mut OmnictrlWheel = &mut p.wheels[k];
        let kiwi = p_wheel_nominal(o, k);
        o.position = [w.position[0].to_f64(kiwi.position[0]), w.position[1].to_f64(kiwi.position[1])];
        o.direction = [w.direction[0].to_f64(kiwi.direction[0]), w.direction[1].to_f64(kiwi.direction[1])];
        o.radius = w.radius.to_f64(kiwi.radius);
        o.roller_angle_deg = w.roller_angle_deg.to_f64(kiwi.roller_angle_deg);
    }
    for (dst, v) in
        [&mut p.allocation_regularisation, &mut p.fault_effectiveness, &mut p.fault_start].into_iter().zip(&f.tail)
    {
        *dst = v.to_f64(*dst);
    }
}

/// The nominal wheel `k`: the kiwi's for the first three (as the paper's
/// parameters hold them), a wheel on the same circle for the others.
fn p_wheel_nominal(current: &OmnictrlWheel, k: usize) -> OmnictrlWheel {
    if current.radius > 0.0 {
        return *current;
    }
    let a = (30.0 + 45.0 * k as f64).to_radians();
    OmnictrlWheel {
        position: [0.2 * a.cos(), 0.2 * a.sin()],
        direction: [-a.sin(), a.cos()],
        radius: 0.05,
        roller_angle_deg: 0.0,
    }
}

const ERR_LENS: [usize; 6] = [0, 1, 2, 16, 64, 256];
const SENTINEL: u8 = 0xa5;

fn vectors(step: &Step, n: &Nominal) -> ([[f64; 3]; 4], [bool; 4]) {
    let inp = step.frame.inputs::<f64>(n);
    let v = [inp.q, inp.v, inp.r.q, inp.r.dq];
    let nulls = core::array::from_fn(|k| step.nulls & (1 << k) != 0);
    (v, nulls)
}

fn ptr(v: &[f64; 3], null: bool) -> *const f64 {
    if null {
        core::ptr::null()
    } else {
        v.as_ptr()
    }
}

/// The target: any bytes, read as a [`Case`].
pub fn run(data: &[u8]) {
    let Ok(case) = Case::arbitrary_take_rest(Unstructured::new(data)) else { return };
    run_case(&case);
}

/// One case.
pub fn run_case(case: &Case) {
    let p = params(&case.params);
    let err_len = ERR_LENS[usize::from(case.err_len) % ERR_LENS.len()];
    let mut err = vec![SENTINEL; err_len + 16];
    let err_ptr = if err_len == 0 { core::ptr::null_mut() } else { err.as_mut_ptr().cast() };
    let mut ctrl = Box::<OmnictrlController>::new_uninit();
    let null = |bit: u8| case.null_calls & (1 << bit) != 0;
    let out_ptr = if null(0) { core::ptr::null_mut() } else { ctrl.as_mut_ptr() };
    let params_ptr: *const OmnictrlParams = if null(1) { core::ptr::null() } else { &p };
    // SAFETY: every pointer is null or valid for what the call writes or reads.
    let rc = unsafe { omnictrl_controller_init(out_ptr, params_ptr, err_ptr, err_len) };
    assert!(rc == 0 || rc == 1, "omnictrl_controller_init returned {rc}");
    assert!(err[err_len..].iter().all(|&b| b == SENTINEL), "message written past the buffer of {err_len} bytes");
    if rc == 1 {
        if err_len > 0 {
            assert!(err[..err_len].contains(&0), "message not NUL-terminated within {err_len} bytes");
        }
        return;
    }
    assert!(!null(0) && !null(1), "omnictrl_controller_init accepted a null pointer");
    let n = p.n_wheels as usize;
    assert!((3..=OMNICTRL_MAX_WHEELS).contains(&n), "a controller of {n} wheels was built");
    // SAFETY: initialised by omnictrl_controller_init, which returned 0.
    let ctrl = unsafe { ctrl.assume_init() };
    let mut state = Box::<OmnictrlState>::new_zeroed();
    let reference = Sinusoid::<f64>::paper();
    let nominal =
        |t: f64| Nominal { t, q: crate::driver::Q0, v: crate::driver::V0, r: reference.eval(t), dt: crate::driver::DT };
    let (v, nulls) = vectors(&case.init, &nominal(0.0));
    // SAFETY: valid controller and state storage; vectors of 3 or null.
    unsafe {
        omnictrl_state_init(
            &*ctrl,
            state.as_mut_ptr(),
            ptr(&v[0], nulls[0]),
            ptr(&v[1], nulls[1]),
            ptr(&v[2], nulls[2]),
            ptr(&v[3], nulls[3]),
        );
    }
    // SAFETY: zeroed, then written by omnictrl_state_init: initialised bytes.
    let mut state = unsafe { state.assume_init() };
    let state_bytes = |s: &OmnictrlState| -> Vec<u8> {
        // SAFETY: the storage is initialised bytes of its size.
        unsafe { core::slice::from_raw_parts((s as *const OmnictrlState).cast::<u8>(), size_of::<OmnictrlState>()) }
            .to_vec()
    };
    let mut t = 0.0;
    for step in case.steps.iter().take(MAX_STEPS) {
        let nom = nominal(t);
        let (v, nulls) = vectors(step, &nom);
        let inp = step.frame.inputs::<f64>(&nom);
        let mut out = OmnictrlOutput::default();
        let before = state_bytes(&state);
        let null_ctrl = null(2) && step.nulls & 0x10 != 0;
        let null_state = null(3) && step.nulls & 0x20 != 0;
        let null_out = null(4) && step.nulls & 0x40 != 0;
        // SAFETY: valid storage or null; vectors of 3 or null.
        let flags = unsafe {
            omnictrl_step(
                if null_ctrl { core::ptr::null() } else { &*ctrl },
                if null_state { core::ptr::null_mut() } else { &mut *state },
                inp.t,
                ptr(&v[0], nulls[0]),
                ptr(&v[1], nulls[1]),
                ptr(&v[2], nulls[2]),
                ptr(&v[3], nulls[3]),
                inp.dt,
                if null_out { core::ptr::null_mut() } else { &mut out },
            )
        };
        if null_ctrl || null_state || null_out {
            assert!(flags == 0, "a step with a null pointer returned flags {flags:#x}");
            assert!(state_bytes(&state) == before, "a step with a null pointer changed the state");
            continue;
        }
        let ctx = || format!("params {p:?}\ninputs {inp:?} nulls {:#x}\noutput {out:?}", step.nulls);
        assert!(out.flags == flags, "flags returned {flags:#x} and stored {:#x} differ", out.flags);
        assert!(out.n_wheels as usize == n, "n_wheels {} for a robot of {n}\n{}", out.n_wheels, ctx());
        for i in 0..OMNICTRL_MAX_WHEELS {
            if i < n {
                let tau = out.tau[i];
                assert!(tau.is_finite() && out.tau_cmd[i].is_finite(), "wheel {i}: torque not finite\n{}", ctx());
                assert!(p.tau_min[i] <= tau && tau <= p.tau_max[i], "wheel {i}: outside the limits\n{}", ctx());
            } else {
                assert!(out.tau[i] == 0.0 && out.tau_cmd[i] == 0.0, "wheel {i} past {n}: torque\n{}", ctx());
                assert!(flags & (OMNICTRL_SATURATED_1 << i) == 0, "wheel {i} past {n}: saturated\n{}", ctx());
            }
        }
        let usable = !nulls.iter().any(|&b| b)
            && inp.t.is_finite()
            && v.iter().flatten().all(|x| x.is_finite())
            && inp.dt.is_finite()
            && inp.dt > 0.0;
        assert!(
            usable == (flags & OMNICTRL_INPUT_OK != 0),
            "OMNICTRL_INPUT_OK is {} for inputs that are {}\n{}",
            flags & OMNICTRL_INPUT_OK != 0,
            if usable { "usable" } else { "not" },
            ctx()
        );
        if flags & OMNICTRL_INPUT_OK == 0 || flags & OMNICTRL_FINITE_OK == 0 {
            assert!(out.tau_cmd == [0.0; OMNICTRL_MAX_WHEELS], "refused step: command not zero\n{}", ctx());
            assert!(state_bytes(&state) == before, "refused step: state changed\n{}", ctx());
        }
        t += crate::driver::DT;
    }
}
