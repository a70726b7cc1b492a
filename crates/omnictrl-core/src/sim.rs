//! Sampled-data closed loop: the controller runs every `dt`, the plant is
//! integrated by classical RK4 with the torque held over the period (a zero-
//! order hold, as on a real robot), optionally in `substeps` RK4 sub-steps.
//!
//! Row `k` handed to the sink is the plant state at `t_k = k dt` together
//! with the controller's terms at `t_k` and the torque applied over
//! `[t_k, t_k + dt)`. The caller owns every buffer; nothing here allocates.

use crate::antiwindup::AuxState;
use crate::controller::{RefPoint, StepOutput, TrackingController};
use crate::error::{positive, Error};
use crate::faults::{FaultFlags, FaultState, Faults};
use crate::frontend::{FrontEndCounts, FrontEndReport, FrontEndState};
use crate::lanes::{Lane, V3};
use crate::linalg::{rotate_t, Vec3};
use crate::noise::WithNoise;
pub use crate::noise::{NoNoise, Noise};
use crate::plant::{Dynamics, Plant};
use crate::real::{sin_cos_shifted, Real};
use crate::reference::{Disturbance, Trajectory};
use crate::wheels::Wheels;

/// Timing of a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSpec<T> {
    /// Controller period, s.
    pub dt: T,
    /// RK4 sub-steps of the plant per controller period (>= 1).
    pub substeps: u32,
    /// Number of controller periods; `n_steps + 1` rows are recorded.
    pub n_steps: usize,
}

impl<T: Real> SimSpec<T> {
    /// The paper's simulation: 60 s at `dt = 1 ms`, one RK4 step per period.
    pub fn paper() -> Self {
        SimSpec { dt: T::lit(1e-3), substeps: 1, n_steps: 60_000 }
    }

    /// Simulated time `n_steps dt`, s.
    pub fn duration(&self) -> T {
        T::lit(self.n_steps as f64) * self.dt
    }

    /// Checks `dt > 0` and `substeps >= 1`.
    pub fn validate(&self) -> Result<(), Error> {
        positive("sim.dt", None, self.dt.to_f64_lossless())?;
        if self.substeps == 0 {
            return Err(Error::OutOfRange { field: "sim.substeps", index: None, value: 0.0, allowed: ">= 1" });
        }
        Ok(())
    }
}

/// Where a run starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initial<T> {
    /// Pose `q(0)` (m, m, rad).
    pub q: Vec3<T>,
    /// Body velocity `V(0)` (m/s, m/s, rad/s).
    pub v: Vec3<T>,
    /// Auxiliary states `beta(0)` of (10).
    pub aux: AuxState<T>,
}

impl<T: Real> Initial<T> {
    /// The paper's: `q(0) = (0.4, -0.4, 0.3)`, `V(0) = (0.1, 0.1, 0.1)`, `beta(0) = 0`.
    pub fn paper() -> Self {
        Initial { q: [T::lit(0.4), T::lit(-0.4), T::lit(0.3)], v: [T::lit(0.1); 3], aux: AuxState::default() }
    }
}

/// What one row records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<T> {
    /// Row index k.
    pub k: usize,
    /// `t_k`, s.
    pub t: T,
    /// Pose `q(t_k)`.
    pub q: Vec3<T>,
    /// Body velocity `V(t_k)`.
    pub v: Vec3<T>,
    /// Reference at `t_k`.
    pub reference: RefPoint<T>,
    /// `V_r = S(theta)^T q_r'`, the reference velocity in the body frame.
    pub vr: Vec3<T>,
    /// Disturbance `d(t_k)`.
    pub d: Vec3<T>,
    /// The controller's output at `t_k` (the last one held when it missed the period).
    pub out: StepOutput<T>,
    /// The pose the controller read (`q` unless noise or a fault changed it).
    pub measured_q: Vec3<T>,
    /// The body velocity the controller read.
    pub measured_v: Vec3<T>,
    /// The faults that acted on this row.
    pub faults: FaultFlags,
    /// What the measurement front end did to this row's measurement
    /// (nothing when it is off).
    pub frontend: FrontEndReport<T>,
}

/// What a run found, besides the rows.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// First row whose state was outside the constraint set.
    pub first_violation: Option<usize>,
    /// First row whose measurement was not finite.
    pub first_invalid: Option<usize>,
    /// The measurement front end's reports, summed (zero when it is off).
    pub frontend: FrontEndCounts,
}

/// One RK4 step of `(q, V)` over `h` from `t` with the wheel torques `tau`
/// (what the wheels deliver, see [`Plant::delivered`]) held.
///
/// `d_start = d(t)` is passed in and `d(t + h)` returned, so that a chain of
/// steps evaluates the disturbance twice per step (midpoint and end) instead
/// of four times.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step<T: Real, D: Disturbance<T>>(
    plant: &Plant<T>,
    disturbance: &D,
    t: T,
    h: T,
    q: &mut Vec3<T>,
    v: &mut Vec3<T>,
    tau: &Wheels<T>,
    d_start: &Vec3<T>,
) -> Vec3<T> {
    let (s0, c0) = q[2].sin_cos_fast();
    rk4_step_at(plant, disturbance, t, h, q, v, &plant.input(tau), d_start, s0, c0)
}

/// [`rk4_step`] with the held torque as the force it produces, `B tau`
/// ([`Plant::input`], the same in every stage), and `(sin, cos)` of the
/// heading at the start given. The stages' headings differ from it by
/// `h * omega`; their sines and cosines follow by the addition theorem
/// ([`sin_cos_shifted`]) instead of three more evaluations.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rk4_step_at<T: Real, D: Disturbance<T>>(
    plant: &Plant<T>,
    disturbance: &D,
    t: T,
    h: T,
    q: &mut Vec3<T>,
    v: &mut Vec3<T>,
    b_tau: &Vec3<T>,
    d_start: &Vec3<T>,
    s0: T,
    c0: T,
) -> Vec3<T> {
    let dmid = disturbance.eval(t + T::lit(0.5) * h);
    let d_end = disturbance.eval(t + h);
    rk4_lanes(plant, h, q, v, b_tau, [d_start, &dmid, &d_end], s0, c0);
    d_end
}

/// `x + s k`.
#[inline(always)]
fn add<L: Lane>(x: &V3<L>, k: &V3<L>, s: L) -> V3<L> {
    [x[0] + s * k[0], x[1] + s * k[1], x[2] + s * k[2]]
}

/// One classical RK4 step over `h` of the robots of `plant`, one per lane
/// ([`Dynamics`]: a [`Plant`] one lane wide, or the batch simulator's
/// chunk), with the input term `B tau` held and the disturbance at the
/// start, the midpoint and the end given: `d = [d(t), d(t + h/2), d(t + h)]`.
/// `(s0, c0)` are `(sin, cos)` of the heading at the start; the stages'
/// headings differ from it by `h * omega` and their sines and cosines follow
/// by the addition theorem ([`sin_cos_shifted`]) instead of three more
/// evaluations. Each lane may take its own `h`.
#[allow(clippy::too_many_arguments)]
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn rk4_lanes<L: Lane, P: Dynamics<L>>(
    plant: &P,
    h: L,
    q: &mut V3<L>,
    v: &mut V3<L>,
    b_tau: &V3<L>,
    d: [&V3<L>; 3],
    s0: L,
    c0: L,
) {
    let half = h.lit(0.5) * h;
    let (kq1, kv1) = plant.derivative_from(s0, c0, v, b_tau, d[0]);
    let (s2, c2) = sin_cos_shifted(s0, c0, half * kq1[2]);
    let (kq2, kv2) = plant.derivative_from(s2, c2, &add(v, &kv1, half), b_tau, d[1]);
    let (s3, c3) = sin_cos_shifted(s0, c0, half * kq2[2]);
    let (kq3, kv3) = plant.derivative_from(s3, c3, &add(v, &kv2, half), b_tau, d[1]);
    let (s4, c4) = sin_cos_shifted(s0, c0, h * kq3[2]);
    let (kq4, kv4) = plant.derivative_from(s4, c4, &add(v, &kv3, h), b_tau, d[2]);
    let sixth = h / h.lit(6.0);
    let two = h.lit(2.0);
    for i in 0..3 {
        q[i] = q[i] + sixth * (kq1[i] + two * kq2[i] + two * kq3[i] + kq4[i]); // RK4
        v[i] = v[i] + sixth * (kv1[i] + two * kv2[i] + two * kv3[i] + kv4[i]); // RK4
    }
}

/// Runs the closed loop from `(q0, v0)` and the controller state `state`,
/// calling `sink` once per row (`n_steps + 1` rows). The controller reads
/// the state plus `noise`; the rows record the true state.
#[allow(clippy::too_many_arguments)]
pub fn simulate<T, C, R, D, M, F>(
    plant: &Plant<T>,
    controller: &C,
    reference: &R,
    disturbance: &D,
    noise: &M,
    spec: &SimSpec<T>,
    q0: &Vec3<T>,
    v0: &Vec3<T>,
    state: &mut C::State,
    sink: F,
) -> Summary
where
    T: Real,
    C: TrackingController<T>,
    R: Trajectory<T>,
    D: Disturbance<T>,
    M: Noise<T>,
    F: FnMut(&Record<T>),
{
    simulate_faulty(plant, controller, reference, disturbance, noise, &Faults::none(), spec, q0, v0, state, sink)
}

/// [`simulate`] with `faults` injected (see [`crate::faults`]): the
/// reference jumps, the disturbance pulses, the sensors' faults change what
/// the controller reads, a missed period holds the last output, jitter
/// delivers the new torque late, and the drives and the payload change what
/// moves the robot.
///
/// Without faults ([`Faults::is_none`]) and without a measurement front end
/// ([`TrackingController::front_end`]) the loop is compiled without their
/// plumbing: every fault's test would be false, so it computes the same
/// rows, bit for bit, in less time.
#[allow(clippy::too_many_arguments)]
pub fn simulate_faulty<T, C, R, D, M, F>(
    plant: &Plant<T>,
    controller: &C,
    reference: &R,
    disturbance: &D,
    noise: &M,
    faults: &Faults<T>,
    spec: &SimSpec<T>,
    q0: &Vec3<T>,
    v0: &Vec3<T>,
    state: &mut C::State,
    sink: F,
) -> Summary
where
    T: Real,
    C: TrackingController<T>,
    R: Trajectory<T>,
    D: Disturbance<T>,
    M: Noise<T>,
    F: FnMut(&Record<T>),
{
    if faults.is_none() && controller.front_end().is_none() {
        closed_loop::<false, _, _, _, _, _, _>(
            plant,
            controller,
            reference,
            disturbance,
            noise,
            faults,
            spec,
            q0,
            v0,
            state,
            sink,
        )
    } else {
        closed_loop::<true, _, _, _, _, _, _>(
            plant,
            controller,
            reference,
            disturbance,
            noise,
            faults,
            spec,
            q0,
            v0,
            state,
            sink,
        )
    }
}

/// The loop of [`simulate_faulty`]; `FAULTY = false` when `faults` is none
/// and the front end off (each fault's step then drops out at compile time).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn closed_loop<const FAULTY: bool, T, C, R, D, M, F>(
    plant: &Plant<T>,
    controller: &C,
    reference: &R,
    disturbance: &D,
    noise: &M,
    faults: &Faults<T>,
    spec: &SimSpec<T>,
    q0: &Vec3<T>,
    v0: &Vec3<T>,
    state: &mut C::State,
    mut sink: F,
) -> Summary
where
    T: Real,
    C: TrackingController<T>,
    R: Trajectory<T>,
    D: Disturbance<T>,
    M: Noise<T>,
    F: FnMut(&Record<T>),
{
    let reference = faults.reference(reference);
    let faulted = faults.disturbance(disturbance);
    let mut noise_state = noise.start();
    let mut disturbance = WithNoise { base: &faulted, noise: noise.segment(&mut noise_state, T::zero(), spec.dt) };
    let mut sensors = FaultState::new();
    let front = controller.front_end();
    let mut cleaner = FrontEndState::new();
    let mut summary = Summary::default();
    let subs = spec.substeps.max(1);
    let h = spec.dt / T::lit(f64::from(subs));
    let (mut q, mut v) = (*q0, *v0);
    // d at the current time: d(t_k) (carried over from the end of the last
    // RK4 step, which evaluated it at t_{k-1} + dt).
    let mut d = disturbance.eval(T::zero());
    let mut held = StepOutput::default(); // the last output, held when the controller misses a period
    let mut applied = crate::faults::no_torque::<T>(); // what the wheels delivered last period
    for k in 0..=spec.n_steps {
        let t = T::lit(k as f64) * spec.dt;
        let r = reference.eval(t);
        let (nq, nv) = noise.measurement(k);
        let qn = [q[0] + nq[0], q[1] + nq[1], q[2] + nq[2]];
        let vn = [v[0] + nv[0], v[1] + nv[1], v[2] + nv[2]];
        let (s, c) = q[2].sin_cos_fast();
        let vr = rotate_t(s, c, &r.dq);
        // The record is built afresh each period, the controller's output
        // written into it directly (not copied) when no period is missed.
        let rec = if FAULTY {
            let (qm, vm, sensed) = faults.measure(&mut sensors, plant, k, t, spec.dt, &v, &qn, &vn);
            // The front end, on the torque the controller applied last period.
            let (qm, vm, cleaned) = match front {
                Some((fe, model)) => {
                    let read = sensors.encoder_reading();
                    let o = fe.step(&mut cleaner, model, &qm, &vm, read, &held.tau, spec.dt);
                    summary.frontend.record(&o.report);
                    (o.q, o.v, o.report)
                }
                None => (qm, vm, FrontEndReport::default()),
            };
            let missed = faults.missed(k, t);
            if !missed {
                held = controller.step(state, t, &qm, &vm, &r, spec.dt);
            }
            let flags = FaultFlags(sensed.0 | faults.world_flags(t, plant).0).with(FaultFlags::MISSED, missed);
            let (measured_q, measured_v, frontend) = (qm, vm, cleaned);
            Record { k, t, q, v, reference: r, vr, d, out: held, measured_q, measured_v, faults: flags, frontend }
        } else {
            let faults = FaultFlags::wheel(plant, t);
            let out = controller.step(state, t, &qn, &vn, &r, spec.dt);
            let frontend = FrontEndReport::default();
            Record { out, k, t, q, v, reference: r, vr, d, measured_q: qn, measured_v: vn, faults, frontend }
        };
        let report = &rec.out.report;
        if !report.constraint_ok && summary.first_violation.is_none() {
            summary.first_violation = Some(k);
        }
        if !report.input_ok && summary.first_invalid.is_none() {
            summary.first_invalid = Some(k);
        }
        sink(&rec);
        if k == spec.n_steps {
            break;
        }
        if FAULTY {
            let moving = faults.plant_at(t, plant); // a payload changes m and Iv
            let tau = faults.limit(t, &moving.delivered(t, &rec.out.tau)); // a failing wheel, lowered limits
            let late = t + faults.lateness(k, t); // the new torque arrives then
            for j in 0..subs {
                let tj = t + T::lit(f64::from(j)) * h;
                if late > tj && late < tj + h {
                    // The sub-step the torque changes in: the old one up to `late`, the new one after.
                    let mid = rk4_step(moving, &disturbance, tj, late - tj, &mut q, &mut v, &applied, &d);
                    d = rk4_step(moving, &disturbance, late, tj + h - late, &mut q, &mut v, &tau, &mid);
                    continue;
                }
                let held = if late > tj { &applied } else { &tau };
                d = if j == 0 {
                    rk4_step_at(moving, &disturbance, tj, h, &mut q, &mut v, &moving.input(held), &d, s, c)
                } else {
                    rk4_step(moving, &disturbance, tj, h, &mut q, &mut v, held, &d)
                };
            }
            applied = tau;
        } else {
            let b_tau = plant.input(&plant.delivered(t, &rec.out.tau)); // a failing wheel
            for j in 0..subs {
                let tj = t + T::lit(f64::from(j)) * h;
                let (sj, cj) = if j == 0 { (s, c) } else { q[2].sin_cos_fast() };
                d = rk4_step_at(plant, &disturbance, tj, h, &mut q, &mut v, &b_tau, &d, sj, cj);
            }
        }
        disturbance.noise = noise.segment(&mut noise_state, T::lit((k + 1) as f64) * spec.dt, spec.dt);
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Controller, ControllerParams};
    use crate::plant::{ParamGroup, PlantParams};
    use crate::reference::{Sinusoid, SinusoidDisturbance};

    #[test]
    fn rk4_is_fourth_order() {
        // Constant torque, no disturbance: halving h divides the error by ~16.
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let d = SinusoidDisturbance::<f64>::none();
        let run = |h: f64, n: usize| {
            let (mut q, mut v) = ([0.0; 3], [0.2, 0.1, 0.5]);
            for k in 0..n {
                rk4_step(
                    &plant,
                    &d,
                    k as f64 * h,
                    h,
                    &mut q,
                    &mut v,
                    &crate::wheels::from3(&[0.5, -0.3, 0.2]),
                    &[0.0; 3],
                );
            }
            q
        };
        let exact = run(1e-4, 20_000);
        let e1 = (run(0.04, 50)[2] - exact[2]).abs();
        let e2 = (run(0.02, 100)[2] - exact[2]).abs();
        assert!(e1 / e2 > 14.0 && e1 / e2 < 18.0, "ratio {}", e1 / e2);
    }

    #[test]
    fn paper_scenario_ten_seconds() {
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let ctrl = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
        let reference = Sinusoid::paper();
        let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 10_000 };
        let mut rows = 0;
        let mut last_t = -1.0;
        let summary = simulate(
            &plant,
            &ctrl,
            &reference,
            &SinusoidDisturbance::paper(),
            &NoNoise,
            &spec,
            &q0,
            &v0,
            &mut state,
            |r| {
                rows += 1;
                assert!(r.t > last_t);
                last_t = r.t;
                assert!(r.out.tau.iter().all(|x| x.abs() <= 300.0));
            },
        );
        assert_eq!(rows, 10_001);
        assert_eq!(summary, Summary::default());
        assert!((last_t - 10.0).abs() < 1e-12);
    }
}
