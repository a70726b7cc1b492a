//! The sampled-data closed loop of [`crate::sim::simulate_faulty`] for a
//! chunk of runs, one per lane, in lockstep: the same times, reference and
//! disturbance (evaluated once per step, in the scalar type), each lane its
//! own plant, controller, initial state and measurement noise, and the same
//! faults' schedule with each lane's own draws, sensor state and held values
//! ([`crate::faults`], written once over lanes).

use super::law::{select_output, select_state, LaneLaw, LaneOutput};
use super::{ChunkSink, Run, Shared, MAX_WIDTH};
use crate::controller::RefPoint;
use crate::faults::{FaultState, Faults, PerLane};
use crate::lanes::{gather, gather3, gather_mask, gather_n, gather_rows, select_n, Lane, LaneMask, V3};
use crate::linalg::{rotate_t, Mat3, Vec3};
use crate::noise::WithNoise;
use crate::plant::{drift_closed, drift_general, Dynamics, Plant};
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::sim::rk4_lanes;
use crate::wheels::{apply, InputMatrix, Wheels, MAX_WHEELS};
use num_traits::{Float, Zero};

/// The plant of each lane (plant::Plant: (1), (5)), of `n` wheels.
#[derive(Debug, Clone, Copy)]
#[allow(non_snake_case)]
struct LanePlant<L: Lane> {
    /// Damping `A` and Coriolis coupling `K` of the drift (5).
    A: Mat3<L>,
    K: Mat3<L>,
    /// `a1`, `a2`, `a3` of the closed form of (5), and the lanes whose
    /// plant is in it (the paper's robot): whether all or any is.
    closed: (L, L, L, L::Mask, bool, bool),
    /// Input matrix B, 3 x n.
    B: InputMatrix<L>,
    n: usize,
    /// A wheel that fails (plant::WheelFault), if any lane's does: the
    /// start (`+inf` in a lane whose robot has none) and the effectiveness
    /// per wheel (1 but on the failing wheel).
    fault: Option<(L, Wheels<L>)>,
}

impl<L: Lane> LanePlant<L> {
    /// The plants of a chunk of runs, one lane each.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn gather<T: Real>(like: L, plants: &[&Plant<T>]) -> Self
    where
        L: Lane<Scalar = T>,
    {
        let n = plants.len();
        let never = <T as Float>::infinity();
        let fault = plants.iter().any(|p| p.fault().is_some()).then(|| {
            let f = |r: usize| plants[r].fault();
            (
                gather(like, n, |r| f(r).map_or(never, |f| f.start)),
                gather_n(like, n, |r| f(r).map_or([T::one(); MAX_WHEELS], |f| f.effectiveness_at(f.start))),
            )
        });
        let closed = gather_mask(like, n, |r| plants[r].closed_form());
        LanePlant {
            A: gather_rows(like, n, |r| plants[r].A),
            K: gather_rows(like, n, |r| plants[r].K),
            closed: (
                gather(like, n, |r| plants[r].a1),
                gather(like, n, |r| plants[r].a2),
                gather(like, n, |r| plants[r].a3),
                closed,
                closed.all(),
                closed.any(),
            ),
            B: gather_rows(like, n, |r| plants[r].B),
            n: plants[0].n_wheels().min(MAX_WHEELS),
            fault,
        }
    }

    /// What the wheels deliver at `t` of the applied `tau` (Plant::delivered).
    #[inline(always)]
    fn delivered(&self, t: L, tau: &Wheels<L>) -> Wheels<L> {
        match &self.fault {
            None => *tau,
            Some((start, lambda)) => {
                let failing = t.ge(*start);
                let one = t.lit(1.0);
                core::array::from_fn(|i| L::select(failing, lambda[i], one) * tau[i])
            }
        }
    }
}

impl<L: Lane> Dynamics<L> for LanePlant<L> {
    /// Plant::drift of each lane: the closed form of (5) on the paper's robots.
    #[inline(always)]
    fn drift(&self, v: &V3<L>) -> V3<L> {
        let (a1, a2, a3, closed, all, any) = self.closed;
        if all {
            return drift_closed(a1, a2, a3, v);
        }
        let general = drift_general(&self.A, &self.K, v);
        if !any {
            return general;
        }
        select_n(closed, &drift_closed(a1, a2, a3, v), &general)
    }

    #[inline(always)]
    fn input(&self, tau_sat: &Wheels<L>) -> V3<L> {
        // The paper's three wheels as a constant: the sum unrolled.
        if self.n == 3 {
            apply(&self.B, tau_sat, 3)
        } else {
            apply(&self.B, tau_sat, self.n)
        }
    }
}

/// What one row records of every lane of a chunk.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // read by the streamed metrics
pub(crate) struct LaneRecord<'o, L: Lane> {
    /// Row index k.
    pub k: usize,
    /// `t_k`, s.
    pub t: L::Scalar,
    /// True pose and body velocity at `t_k`.
    pub q: V3<L>,
    pub v: V3<L>,
    /// The shared reference at `t_k` (every lane the same) and its
    /// velocity in each body frame.
    pub reference: RefPoint<L>,
    pub vr: V3<L>,
    /// The disturbance at `t_k` (as each lane's last RK4 step evaluated it).
    pub d: V3<L>,
    /// The controller's output at `t_k` (by reference: it holds every
    /// wheel, and a row is handed on every period).
    pub out: &'o LaneOutput<L>,
}

#[inline(always)]
fn splat3<L: Lane>(like: L, x: &V3<L::Scalar>) -> V3<L> {
    [like.splat(x[0]), like.splat(x[1]), like.splat(x[2])]
}

/// One RK4 sub-step of every lane over the whole of `[t, t + h)` (the
/// shared disturbance at its midpoint and end), from the heading `(s0, c0)`.
struct Whole<'a, L: Lane, D> {
    plant: &'a LanePlant<L>,
    disturbance: &'a D,
    t: L::Scalar,
    h_s: L::Scalar,
    h: L,
    s0: L,
    c0: L,
}

impl<L: Lane, D: Disturbance<L::Scalar>> Whole<'_, L, D> {
    /// Steps `(q, v)` with the input term `b` held from `d(t) = d_start`; returns `d(t + h)`.
    #[inline(always)]
    fn step(&self, q: &mut V3<L>, v: &mut V3<L>, b: &V3<L>, d_start: &V3<L>) -> V3<L> {
        let like = self.h;
        let d_mid = splat3(like, &self.disturbance.eval(self.t + <L::Scalar as Real>::lit(0.5) * self.h_s));
        let d_end = splat3(like, &self.disturbance.eval(self.t + self.h_s));
        rk4_lanes(self.plant, self.h, q, v, b, [d_start, &d_mid, &d_end], self.s0, self.c0);
        d_end
    }
}

/// The shared disturbance `d` at each lane's own time `t` (a lane's jitter
/// moves its RK4 stages), for the chunk's `n` runs.
#[inline(always)]
fn at_lanes<L: Lane, D: Disturbance<L::Scalar>>(d: &D, t: L, n: usize) -> V3<L> {
    let mut each = [[L::Scalar::zero(); 3]; MAX_WIDTH];
    for (i, e) in each.iter_mut().enumerate().take(n) {
        *e = d.eval(t.lane(i));
    }
    gather3(t, n, |r| each[r])
}

/// Runs `runs` (at most the lane width; the batch's runs `first ..`) in the
/// lanes of `like`, handing `sink` every row. The runs share their faults'
/// schedule (the batch checks it); without faults every fault's step is
/// skipped.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub(crate) fn run_chunk<L, R, D, const N: usize>(
    like: L,
    runs: &[Run<'_, L::Scalar, N>],
    shared: &Shared<'_, L::Scalar, R, D>,
    first: usize,
    sink: &mut impl ChunkSink<L>,
) where
    L: Lane,
    L::Scalar: Real,
    R: Trajectory<L::Scalar>,
    D: Disturbance<L::Scalar>,
{
    type S<L> = <L as Lane>::Scalar;
    let none = Faults::none();
    let faults = runs[0].faults.unwrap_or(&none);
    let faulty = !faults.is_none();
    // The faulted reference and disturbance (a jump, a pulse: shared).
    let (reference, disturbance) = (faults.reference(shared.reference), faults.disturbance(shared.disturbance));
    let spec = shared.spec;
    let n = runs.len().min(MAX_WIDTH);
    let controllers: [&crate::Controller<S<L>, N>; MAX_WIDTH] = core::array::from_fn(|i| runs[i.min(n - 1)].controller);
    let law = LaneLaw::<L, N>::new(like, &controllers[..n]);
    let mut state = LaneLaw::<L, N>::state(like, n, |r| &runs[r].state);
    let plants: [&Plant<S<L>>; MAX_WIDTH] = core::array::from_fn(|i| runs[i.min(n - 1)].plant);
    let (plants, lanes) = (&plants[..n], PerLane(&plants[..n]));
    let plant = LanePlant::gather(like, plants);
    // Each lane's plant with the payload on, and each lane's seed of the random faults.
    let loaded: [&Plant<S<L>>; MAX_WIDTH] =
        core::array::from_fn(|i| runs[i.min(n - 1)].faults.and_then(Faults::loaded).unwrap_or(plants[i.min(n - 1)]));
    let loaded = faults.loaded().map(|_| LanePlant::gather(like, &loaded[..n]));
    let seeds: [u64; MAX_WIDTH] = core::array::from_fn(|i| runs[i.min(n - 1)].faults.map_or(0, |f| f.spec().seed));
    let seeds = &seeds[..n];
    let mut q = gather3(like, n, |r| runs[r].q0);
    let mut v = gather3(like, n, |r| runs[r].v0);
    let noisy = runs.iter().any(|r| r.noise.is_some());
    let zero3 = [like.lit(0.0); 3];
    // The measurement noise of period k on every lane: (on q, on V).
    let noise_at = |k: usize| -> (V3<L>, V3<L>) {
        if !noisy {
            return (zero3, zero3);
        }
        let mut on_q = [[S::<L>::zero(); 3]; MAX_WIDTH];
        let mut on_v = on_q;
        for (r, run) in runs.iter().enumerate().take(MAX_WIDTH) {
            if let Some(nz) = run.noise {
                (on_q[r], on_v[r]) = nz.at(k);
            }
        }
        let lanes =
            |drawn: &[Vec3<S<L>>; MAX_WIDTH]| -> V3<L> { core::array::from_fn(|i| gather(like, n, |r| drawn[r][i])) };
        (lanes(&on_q), lanes(&on_v))
    };
    let subs = spec.substeps.max(1);
    let dt_s = spec.dt;
    let h_s = dt_s / <S<L> as Real>::lit(f64::from(subs));
    let (dt, h) = (like.splat(dt_s), like.splat(h_s));
    // The shared disturbance noise, one period at a time (as the scalar loop has it).
    let mut band = shared.noise.map(|b| (b, b.start()));
    let mut noise_over = |t: S<L>| band.as_mut().map(|(b, st)| b.segment(st, t, dt_s));
    let mut disturbance = WithNoise { base: &disturbance, noise: noise_over(S::<L>::zero()) };
    let mut d_now = splat3(like, &disturbance.eval(S::<L>::zero()));
    let mut sensors = FaultState::on(like);
    let mut held: Option<LaneOutput<L>> = None; // the last output, held where a lane misses a period
    let mut applied = [like.lit(0.0); MAX_WHEELS]; // what the wheels delivered last period
    for k in 0..=spec.n_steps {
        let t = <S<L> as Real>::lit(k as f64) * dt_s;
        let r = reference.eval(t);
        let r_ok = r.q.iter().chain(&r.dq).chain(&r.ddq).all(|x| Float::is_finite(*x));
        let rl = RefPoint { q: splat3(like, &r.q), dq: splat3(like, &r.dq), ddq: splat3(like, &r.ddq) };
        let (nq, nv) = noise_at(k);
        let qn = [q[0] + nq[0], q[1] + nq[1], q[2] + nq[2]];
        let vn = [v[0] + nv[0], v[1] + nv[1], v[2] + nv[2]];
        let out = if faulty {
            let (qm, vm, _) = faults.measure_lanes(&mut sensors, &lanes, seeds, k, t, dt_s, &v, &qn, &vn);
            let missed = faults.missed_lanes(like, seeds, k, t); // never at k = 0: `held` is set
            match held {
                Some(last) if missed.all() => last,
                Some(last) if missed.any() => {
                    let before = state;
                    let out = law.step(&mut state, like.splat(t), &qm, &vm, &rl, dt, r_ok);
                    state = select_state(missed, &before, &state);
                    select_output(missed, &last, &out)
                }
                _ => law.step(&mut state, like.splat(t), &qm, &vm, &rl, dt, r_ok),
            }
        } else {
            law.step(&mut state, like.splat(t), &qn, &vn, &rl, dt, r_ok)
        };
        if faulty {
            held = Some(out);
        }
        // The true heading's (sin, cos): the law's when it read the true pose.
        let (s, c) = if noisy || faulty { q[2].sin_cos() } else { (out.sin, out.cos) };
        sink.row(first, n, &LaneRecord { k, t, q, v, vr: rotate_t(s, c, &rl.dq), reference: rl, d: d_now, out: &out });
        if k == spec.n_steps {
            break;
        }
        // A payload changes m and Iv; a failing wheel and lowered limits what the drives deliver.
        let moving = match &loaded {
            Some(loaded) if faults.payload_on(t) => loaded,
            _ => &plant,
        };
        let tau = faults.limit_lanes(t, &lanes, &moving.delivered(like.splat(t), &out.tau));
        // Jitter: the new torque arrives at `late`, each lane at its own time.
        let late = faults.lateness_lanes(like, seeds, k, t).map(|l| like.splat(t) + l);
        let b_tau = moving.input(&tau);
        for j in 0..subs {
            let tj = t + <S<L> as Real>::lit(f64::from(j)) * h_s;
            let (s0, c0) = if j == 0 { (s, c) } else { q[2].sin_cos() };
            let whole = Whole { plant: moving, disturbance: &disturbance, t: tj, h_s, h, s0, c0 };
            let Some(late) = late else {
                d_now = whole.step(&mut q, &mut v, &b_tau, &d_now);
                continue;
            };
            let (start, end) = (like.splat(tj), like.splat(tj + h_s));
            let (after, split) = (late.gt(start), late.gt(start) & late.lt(end));
            let (mut q1, mut v1, mut d1) = (q, v, d_now);
            if !split.all() {
                // Lanes whose torque changes outside this sub-step: the old one until it arrives.
                let b = moving.input(&select_n(after, &applied, &tau));
                d1 = whole.step(&mut q1, &mut v1, &b, &d_now);
            }
            if split.any() {
                // The sub-step the torque changes in: the old one up to `late`, the new one after.
                let (h1, h2) = (late - start, end - late);
                let half = like.lit(0.5);
                let (mid, stop) = (at_lanes(&disturbance, start + half * h1, n), at_lanes(&disturbance, start + h1, n));
                rk4_lanes(moving, h1, &mut q, &mut v, &moving.input(&applied), [&d_now, &mid, &stop], s0, c0);
                let (s1, c1) = q[2].sin_cos();
                let mid2 = at_lanes(&disturbance, late + half * h2, n);
                let stop2 = at_lanes(&disturbance, late + h2, n);
                rk4_lanes(moving, h2, &mut q, &mut v, &b_tau, [&stop, &mid2, &stop2], s1, c1);
                q = select_n(split, &q, &q1);
                v = select_n(split, &v, &v1);
                d_now = select_n(split, &stop2, &d1);
            } else {
                (q, v, d_now) = (q1, v1, d1);
            }
        }
        applied = tau;
        disturbance.noise = noise_over(<S<L> as Real>::lit((k + 1) as f64) * dt_s);
    }
}
