//! The sampled-data closed loop of [`crate::sim::simulate`] for a chunk of
//! runs, one per lane, in lockstep: the same times, reference and
//! disturbance (evaluated once per step, in the scalar type), each lane its
//! own plant, controller, initial state and measurement noise.

use super::law::{LaneLaw, LaneOutput};
use super::{ChunkSink, Run, Shared, MAX_WIDTH};
use crate::controller::RefPoint;
use crate::lanes::{gather, gather3, gather_n, gather_rows, Lane, LaneMask, V3};
use crate::linalg::{rotate, rotate_t, Mat3, Vec3};
use crate::noise::WithNoise;
use crate::real::{Real, SMALL_ANGLE};
use crate::reference::{Disturbance, Trajectory};
use crate::wheels::{apply, InputMatrix, Wheels, MAX_WHEELS};
use num_traits::{Float, Zero};

/// The plant of each lane (plant::Plant: (1), (5)), of `n` wheels.
#[derive(Debug, Clone, Copy)]
#[allow(non_snake_case)]
struct LanePlant<L> {
    /// Damping `A` and Coriolis coupling `K` of the drift (5).
    A: Mat3<L>,
    K: Mat3<L>,
    /// Input matrix B, 3 x n.
    B: InputMatrix<L>,
    n: usize,
    /// A wheel that fails (plant::WheelFault), if any lane's does: the
    /// start (`+inf` in a lane whose robot has none) and the effectiveness
    /// per wheel (1 but on the failing wheel).
    fault: Option<(L, Wheels<L>)>,
}

impl<L: Lane> LanePlant<L> {
    /// The plants of the runs, one lane each.
    #[inline(always)]
    fn gather<T: Real, const N: usize>(like: L, runs: &[Run<'_, T, N>]) -> Self
    where
        L: Lane<Scalar = T>,
    {
        let n = runs.len();
        let never = <T as Float>::infinity();
        let fault = runs.iter().any(|r| r.plant.fault().is_some()).then(|| {
            let f = |r: usize| runs[r].plant.fault();
            (
                gather(like, n, |r| f(r).map_or(never, |f| f.start)),
                gather_n(like, n, |r| f(r).map_or([T::one(); MAX_WHEELS], |f| f.effectiveness_at(f.start))),
            )
        });
        LanePlant {
            A: gather_rows(like, n, |r| runs[r].plant.A),
            K: gather_rows(like, n, |r| runs[r].plant.K),
            B: gather_rows(like, n, |r| runs[r].plant.B),
            n: runs[0].plant.n_wheels(),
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

    /// `(q', V')` at heading `(sin, cos)` (Plant::derivative_at).
    #[inline(always)]
    fn derivative_at(&self, sin: L, cos: L, v: &V3<L>, tau: &Wheels<L>, d: &V3<L>) -> (V3<L>, V3<L>) {
        let (a, k) = (&self.A, &self.K);
        let mut g = [sin; 3];
        for i in 0..3 {
            let damping = a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2]; // (5) A V
            let coriolis = k[i][0] * v[2] * v[1] - k[i][1] * v[2] * v[0]; // (5) K (w vy, -w vx)
            g[i] = damping + coriolis;
        }
        let bt = apply(&self.B, tau, self.n);
        (rotate(sin, cos, v), [g[0] + bt[0] + d[0], g[1] + bt[1] + d[1], g[2] + bt[2] + d[2]])
        // (1), (5)/(8)
    }
}

/// `(sin, cos)(delta)` from their series (real::sin_cos_shifted).
#[inline(always)]
fn small_angle<L: Lane>(delta: L) -> (L, L) {
    let d2 = delta * delta;
    let one = delta.lit(1.0);
    let sd = delta * (one - d2 / delta.lit(6.0) * (one - d2 / delta.lit(20.0) * (one - d2 / delta.lit(42.0))));
    let cd = one
        - d2 / delta.lit(2.0)
            * (one - d2 / delta.lit(12.0) * (one - d2 / delta.lit(30.0) * (one - d2 / delta.lit(56.0))));
    (sd, cd)
}

/// `(sin, cos)(theta + delta)` from those of `theta` (real::sin_cos_shifted).
#[inline(always)]
fn sin_cos_shifted<L: Lane>(s0: L, c0: L, delta: L) -> (L, L) {
    let small = delta.abs().le(delta.lit(SMALL_ANGLE));
    let (sd, cd) = if small.all() {
        small_angle(delta)
    } else if !small.any() {
        delta.sin_cos()
    } else {
        let (a, b) = (small_angle(delta), delta.sin_cos());
        (L::select(small, a.0, b.0), L::select(small, a.1, b.1))
    };
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// `x + s k`.
#[inline(always)]
fn add<L: Lane>(x: &V3<L>, k: &V3<L>, s: L) -> V3<L> {
    [x[0] + s * k[0], x[1] + s * k[1], x[2] + s * k[2]]
}

/// One RK4 step of every lane over `h` with `tau` held (sim::rk4_step_at);
/// the disturbance at the midpoint and the end is shared.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rk4_step_at<L: Lane>(
    plant: &LanePlant<L>,
    h: L,
    q: &mut V3<L>,
    v: &mut V3<L>,
    tau: &Wheels<L>,
    d: [&V3<L>; 3],
    s0: L,
    c0: L,
) {
    let half = h.lit(0.5) * h;
    let (kq1, kv1) = plant.derivative_at(s0, c0, v, tau, d[0]);
    let (s2, c2) = sin_cos_shifted(s0, c0, half * kq1[2]);
    let (kq2, kv2) = plant.derivative_at(s2, c2, &add(v, &kv1, half), tau, d[1]);
    let (s3, c3) = sin_cos_shifted(s0, c0, half * kq2[2]);
    let (kq3, kv3) = plant.derivative_at(s3, c3, &add(v, &kv2, half), tau, d[1]);
    let (s4, c4) = sin_cos_shifted(s0, c0, h * kq3[2]);
    let (kq4, kv4) = plant.derivative_at(s4, c4, &add(v, &kv3, h), tau, d[2]);
    let sixth = h / h.lit(6.0);
    let two = h.lit(2.0);
    for i in 0..3 {
        q[i] = q[i] + sixth * (kq1[i] + two * kq2[i] + two * kq3[i] + kq4[i]);
        v[i] = v[i] + sixth * (kv1[i] + two * kv2[i] + two * kv3[i] + kv4[i]);
    }
}

/// What one row records of every lane of a chunk.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)] // read by the streamed metrics
pub(crate) struct LaneRecord<L: Lane> {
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
    /// The shared disturbance at `t_k`.
    pub d: V3<L::Scalar>,
    /// The controller's output at `t_k`.
    pub out: LaneOutput<L>,
}

#[inline(always)]
fn splat3<L: Lane>(like: L, x: &V3<L::Scalar>) -> V3<L> {
    [like.splat(x[0]), like.splat(x[1]), like.splat(x[2])]
}

/// Runs `runs` (at most the lane width; the batch's runs `first ..`) in the
/// lanes of `like`, handing `sink` every row.
#[inline(always)]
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
    let (reference, disturbance, spec) = (shared.reference, shared.disturbance, shared.spec);
    let n = runs.len();
    let controllers: [&crate::Controller<S<L>, N>; MAX_WIDTH] = core::array::from_fn(|i| runs[i.min(n - 1)].controller);
    let law = LaneLaw::<L, N>::new(like, &controllers[..n.min(MAX_WIDTH)]);
    let mut state = LaneLaw::<L, N>::state(like, n, |r| &runs[r].state);
    let plant = LanePlant::gather(like, runs);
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
    let mut disturbance = WithNoise { base: disturbance, noise: noise_over(S::<L>::zero()) };
    let mut d_now = disturbance.eval(S::<L>::zero());
    for k in 0..=spec.n_steps {
        let t = <S<L> as Real>::lit(k as f64) * dt_s;
        let r = reference.eval(t);
        let r_ok = r.q.iter().chain(&r.dq).chain(&r.ddq).all(|x| Float::is_finite(*x));
        let rl = RefPoint { q: splat3(like, &r.q), dq: splat3(like, &r.dq), ddq: splat3(like, &r.ddq) };
        let (nq, nv) = noise_at(k);
        let qm = [q[0] + nq[0], q[1] + nq[1], q[2] + nq[2]];
        let vm = [v[0] + nv[0], v[1] + nv[1], v[2] + nv[2]];
        let out = law.step(&mut state, like.splat(t), &qm, &vm, &rl, dt, r_ok);
        let (s, c) = if noisy { q[2].sin_cos() } else { (out.sin, out.cos) };
        sink.row(first, n, &LaneRecord { k, t, q, v, vr: rotate_t(s, c, &rl.dq), reference: rl, d: d_now, out });
        if k == spec.n_steps {
            break;
        }
        let tau = plant.delivered(like.splat(t), &out.tau); // a failing wheel
        for j in 0..subs {
            let tj = t + <S<L> as Real>::lit(f64::from(j)) * h_s;
            let d_mid = disturbance.eval(tj + <S<L> as Real>::lit(0.5) * h_s);
            let d_end = disturbance.eval(tj + h_s);
            let (s0, c0) = if j == 0 { (s, c) } else { q[2].sin_cos() };
            let ds = [splat3(like, &d_now), splat3(like, &d_mid), splat3(like, &d_end)];
            rk4_step_at(&plant, h, &mut q, &mut v, &tau, [&ds[0], &ds[1], &ds[2]], s0, c0);
            d_now = d_end;
        }
        disturbance.noise = noise_over(<S<L> as Real>::lit((k + 1) as f64) * dt_s);
    }
}
