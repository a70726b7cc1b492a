//! Many closed loops at once: the batch simulator.
//!
//! A study (a Monte Carlo, a sweep, a tuning study's robust samples) runs
//! the same law on many robots. The batch simulator advances K such runs in
//! lockstep, one per SIMD lane: each run has its own plant, controller
//! gains, bounds and model, initial state and measurement noise; the runs
//! of a batch share the law's variants (checked, [`crate::Error::MixedBatch`]),
//! the timing, the reference and the disturbance.
//!
//! Every lane computes what [`crate::sim::simulate`] computes for its run:
//! the same operations in the same order, no fused multiply-add (it is the
//! same law, [`crate::controller::Controller`]'s, on lanes). The lanes
//! differ from the scalar path only where a vector type evaluates `sin`,
//! `cos` or `exp` with its own kernels ([`crate::lanes::kernels`]); the
//! scalar fallback ([`Isa::Scalar`]) and the 1-wide lanes use the scalar
//! functions and agree bit for bit.
//!
//! Every robot (3 to 8 wheels, the runs of a batch of one wheel count), both
//! allocations (the optimal one's active set per lane) and a wheel that
//! fails (the plant's, and the controller's known fault, from each lane's
//! start time) are on lanes. The trace ([`simulate_trace`]) holds the first
//! three wheels' torques; the metrics, every wheel's.
//!
//! Every fault of [`crate::faults`] is on lanes ([`Run::faults`], the same
//! maths as [`crate::sim::simulate_faulty`]'s, written once over lanes): the
//! runs of a batch share the schedule (each fault's kind, size and window;
//! one that differs is a [`crate::Error::MixedBatch`] naming its key) and
//! differ by their seed, so each lane draws its own missed periods,
//! dropouts, outliers and jitter, keeps its own sensor state and held
//! values, and moves its own plant (loaded by a payload, with its failing
//! wheel). A missed period holds that lane's last output and controller
//! state; jitter splits that lane's RK4 sub-step at its own time (its
//! disturbance evaluated at its own stage times).
//!
//! Every robot, allocation, wheel fault and fault of the scalar loop is on
//! lanes; what the runs of one batch must share is checked, and a run that
//! differs is refused as [`crate::Error::MixedBatch`], naming the option.
//!
//! The instruction set is chosen at run time ([`Isa::Auto`]: AVX-512,
//! AVX2 + FMA, NEON, or scalar) with the `simd` feature; without it the
//! batch runs one lane at a time on the scalar types. Nothing allocates:
//! the caller owns every buffer.

mod law;
mod run;

use crate::controller::{Controller, State};
use crate::error::Error;
use crate::faults::Faults;
#[cfg(feature = "simd")]
use crate::lanes::simd::{F64s, M64s};
use crate::lanes::{Lane, LaneMask, V3};
use crate::linalg::Vec3;
use crate::metrics::{Accumulator, ErrorSampler, LaneRow, MetricsSpec, RunMetrics};
use crate::noise::{BandLimited, White};
use crate::plant::Plant;
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::sim::SimSpec;
use crate::sim::Summary;
use crate::wheels::{first3, MAX_WHEELS, MIN_WHEELS};

use run::{run_chunk, LaneRecord};

/// The widest lane vector a batch uses (16 `f32` on AVX-512).
pub const MAX_WIDTH: usize = 16;

/// One run of a batch.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a, T, const N: usize = 64> {
    /// The simulated robot.
    pub plant: &'a Plant<T>,
    /// Its controller.
    pub controller: &'a Controller<T, N>,
    /// Initial pose `q(0)` (m, m, rad).
    pub q0: Vec3<T>,
    /// Initial body velocity `V(0)` (m/s, m/s, rad/s).
    pub v0: Vec3<T>,
    /// The controller's initial state (`Controller::init_state`).
    pub state: State<T, N>,
    /// Noise on what the controller reads.
    pub noise: Option<White>,
    /// The faults injected into its loop (validated for its plant and the
    /// batch's period), if any: the runs of a batch share their schedule
    /// and differ at most by their seed.
    pub faults: Option<&'a Faults<T>>,
}

/// The instruction set the lanes run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// The best this CPU has.
    #[default]
    Auto,
    /// One lane at a time, on the scalar types.
    Scalar,
    /// AVX2 and FMA (4 `f64` or 8 `f32` lanes); x86-64 only.
    Avx2,
    /// AVX-512 (8 `f64` or 16 `f32` lanes); x86-64 only.
    Avx512,
}

impl Isa {
    /// Every choice, the best first.
    pub const ALL: [Isa; 4] = [Isa::Auto, Isa::Avx512, Isa::Avx2, Isa::Scalar];

    /// Whether this build on this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            Isa::Auto | Isa::Scalar => true,
            #[cfg(all(feature = "simd", target_arch = "x86_64"))]
            Isa::Avx2 => pulp::x86::V3::try_new().is_some(),
            #[cfg(all(feature = "simd", target_arch = "x86_64"))]
            Isa::Avx512 => pulp::x86::V4::try_new().is_some(),
            #[cfg(not(all(feature = "simd", target_arch = "x86_64")))]
            Isa::Avx2 | Isa::Avx512 => false,
        }
    }

    /// Its name: `"auto"`, `"avx512"`, `"avx2"` or `"scalar"`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Auto => "auto",
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Scalar => "scalar",
        }
    }
}

/// A scalar type the batch runs: `f32` or `f64`, with its lane vectors.
pub trait BatchReal: Real {
    /// This type as a lane vector one lane wide (itself).
    type One: Lane<Scalar = Self, Mask = bool>;
    /// Zero, one lane wide.
    fn one_lane() -> Self::One;
    /// The lane vector of this type on instruction set `S`.
    #[cfg(feature = "simd")]
    type Lanes<S: pulp::Simd>: Lane<Scalar = Self>;
    /// A lane vector of zeros on `simd`.
    #[cfg(feature = "simd")]
    fn lanes<S: pulp::Simd>(simd: S) -> Self::Lanes<S>;
    /// Group `g` of the lanes as `f64` lanes (the metrics are kept in `f64`).
    #[cfg(feature = "simd")]
    fn wide<S: pulp::Simd>(x: Self::Lanes<S>, g: usize) -> F64s<S>;
    /// [`BatchReal::wide`] of a mask.
    #[cfg(feature = "simd")]
    fn wide_mask<S: pulp::Simd>(m: <Self::Lanes<S> as Lane>::Mask, g: usize) -> M64s<S>;
    /// One lane as `f64`.
    fn wide_one(x: Self::One) -> f64 {
        x.lane(0).to_f64_lossless()
    }
}

#[cfg(feature = "simd")]
impl BatchReal for f64 {
    type One = f64;
    fn one_lane() -> f64 {
        0.0
    }
    type Lanes<S: pulp::Simd> = crate::lanes::simd::F64s<S>;
    fn lanes<S: pulp::Simd>(simd: S) -> Self::Lanes<S> {
        F64s::splat_in(simd, 0.0)
    }
    #[inline(always)]
    fn wide<S: pulp::Simd>(x: F64s<S>, _g: usize) -> F64s<S> {
        x
    }
    #[inline(always)]
    fn wide_mask<S: pulp::Simd>(m: M64s<S>, _g: usize) -> M64s<S> {
        m
    }
}

#[cfg(feature = "simd")]
impl BatchReal for f32 {
    type One = f32;
    fn one_lane() -> f32 {
        0.0
    }
    type Lanes<S: pulp::Simd> = crate::lanes::simd::F32s<S>;
    fn lanes<S: pulp::Simd>(simd: S) -> Self::Lanes<S> {
        crate::lanes::simd::F32s::splat_in(simd, 0.0)
    }
    #[inline(always)]
    fn wide<S: pulp::Simd>(x: Self::Lanes<S>, g: usize) -> F64s<S> {
        let at = g * S::F64_LANES;
        F64s::splat_in(x.simd, 0.0).from_fn(|i| f64::from(x.lane(at + i)))
    }
    #[inline(always)]
    fn wide_mask<S: pulp::Simd>(m: <Self::Lanes<S> as Lane>::Mask, g: usize) -> M64s<S> {
        let at = g * S::F64_LANES;
        let zero = F64s::splat_in(m.simd(), 0.0);
        zero.from_fn(|i| if m.lane(at + i) { 1.0 } else { 0.0 }).gt(zero)
    }
}

#[cfg(not(feature = "simd"))]
impl BatchReal for f64 {
    type One = f64;
    fn one_lane() -> f64 {
        0.0
    }
}
#[cfg(not(feature = "simd"))]
impl BatchReal for f32 {
    type One = f32;
    fn one_lane() -> f32 {
        0.0
    }
}

/// What the batch does with every row of a chunk.
pub(crate) trait ChunkSink<L: Lane> {
    /// Row `rec` of the runs `first .. first + count`, lanes `0 .. count`.
    fn row(&mut self, first: usize, count: usize, rec: &LaneRecord<'_, L>);
}

/// How lanes `L` of the runs give the `f64` lanes the metrics are kept on:
/// group `g` of `L`'s lanes as one vector of `A` (a method, not a closure,
/// so that it compiles with the instruction set's features).
trait Widen<L: Lane>: Copy {
    /// The `f64` lanes.
    type A: Lane<Scalar = f64>;
    /// A value of `A` (for constants).
    fn like(self) -> Self::A;
    /// Group `g` of `x`'s lanes.
    fn wide(self, x: L, g: usize) -> Self::A;
    /// Group `g` of `m`'s lanes.
    fn wide_mask(self, m: L::Mask, g: usize) -> <Self::A as Lane>::Mask;
}

/// [`Widen`] on instruction set `S`.
#[cfg(feature = "simd")]
#[derive(Clone, Copy)]
struct SimdWiden<T, S>(S, core::marker::PhantomData<T>);

#[cfg(feature = "simd")]
impl<T: BatchReal, S: pulp::Simd> Widen<T::Lanes<S>> for SimdWiden<T, S> {
    type A = F64s<S>;
    #[inline(always)]
    fn like(self) -> F64s<S> {
        F64s::splat_in(self.0, 0.0)
    }
    #[inline(always)]
    fn wide(self, x: T::Lanes<S>, g: usize) -> F64s<S> {
        T::wide::<S>(x, g)
    }
    #[inline(always)]
    fn wide_mask(self, m: <T::Lanes<S> as Lane>::Mask, g: usize) -> M64s<S> {
        T::wide_mask::<S>(m, g)
    }
}

/// [`Widen`] of one lane of the scalar types.
#[cfg(not(feature = "simd"))]
#[derive(Clone, Copy)]
struct OneWiden<T>(core::marker::PhantomData<T>);

#[cfg(not(feature = "simd"))]
impl<T: BatchReal> Widen<T::One> for OneWiden<T> {
    type A = f64;
    #[inline(always)]
    fn like(self) -> f64 {
        0.0
    }
    #[inline(always)]
    fn wide(self, x: T::One, _g: usize) -> f64 {
        T::wide_one(x)
    }
    #[inline(always)]
    fn wide_mask(self, m: bool, _g: usize) -> bool {
        m
    }
}

/// Group `g` of a 3-vector's lanes, widened.
#[inline(always)]
fn wide3<L: Lane, W: Widen<L>>(w: W, x: &V3<L>, g: usize) -> V3<W::A> {
    [w.wide(x[0], g), w.wide(x[1], g), w.wide(x[2], g)]
}

/// A use of the batch: what happens to the rows.
trait Use<T: BatchReal> {
    /// The sink for runs on lanes `L`, keeping `f64` figures on the lanes
    /// `widen` gives.
    fn sink<L: Lane<Scalar = T>, W: Widen<L>>(self, widen: W) -> impl ChunkSink<L>;
}

/// Checks the runs can share lanes and their timing: every run's law
/// against the first's (`law::check`), and their plants of one wheel count.
fn check<T: Real, const N: usize>(runs: &[Run<'_, T, N>], spec: &SimSpec<T>) -> Result<(), Error> {
    spec.validate()?;
    let Some(r0) = runs.first() else { return Ok(()) };
    // Every run against the first.
    for (i, r) in runs.iter().enumerate() {
        if r.plant.n_wheels() != r0.plant.n_wheels() {
            return Err(Error::MixedBatch { field: "robot.wheels", run: i });
        }
        let none = Faults::none();
        let (f0, f) = (r0.faults.unwrap_or(&none), r.faults.unwrap_or(&none));
        if let Some(field) = f0.schedule_differs(f) {
            return Err(Error::MixedBatch { field, run: i });
        }
        let pair = [r0.controller, r.controller];
        law::check(&pair).map_err(|e| match e {
            Error::MixedBatch { field, .. } => Error::MixedBatch { field, run: i },
            other => other,
        })?;
    }
    Ok(())
}

/// Whether runs of the controllers `a` and `b` can share a batch: the same
/// law variants (surface, compensation, cross term, Lyapunov function,
/// network layout).
pub fn shareable<T: Real, const N: usize>(a: &Controller<T, N>, b: &Controller<T, N>) -> bool {
    law::check(&[a, b]).is_ok()
}

/// Runs every chunk of `runs` on the lanes of `like`.
#[inline(always)]
fn run_all<L, R, D, K, const N: usize>(
    like: L,
    runs: &[Run<'_, L::Scalar, N>],
    shared: &Shared<'_, L::Scalar, R, D>,
    sink: &mut K,
) where
    L: Lane,
    R: Trajectory<L::Scalar>,
    D: Disturbance<L::Scalar>,
    K: ChunkSink<L>,
{
    let width = L::WIDTH.min(MAX_WIDTH);
    for (c, chunk) in runs.chunks(width).enumerate() {
        let first = c * width;
        run_chunk(like, chunk, shared, first, sink);
    }
}

/// A batch ready to run on any instruction set.
struct Job<'a, 'r, T: Real, R, D, U, const N: usize> {
    runs: &'a [Run<'r, T, N>],
    shared: Shared<'a, T, R, D>,
    uses: U,
}

impl<T, R, D, U, const N: usize> Job<'_, '_, T, R, D, U, N>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
    U: Use<T>,
{
    /// Runs on the lanes of `like`, with `f64` lanes from `widen`; returns the width.
    #[inline(always)]
    fn run<L: Lane<Scalar = T>, W: Widen<L>>(self, like: L, widen: W) -> usize {
        let mut sink = self.uses.sink(widen);
        run_all(like, self.runs, &self.shared, &mut sink);
        L::WIDTH
    }
}

#[cfg(feature = "simd")]
impl<T, R, D, U, const N: usize> pulp::WithSimd for Job<'_, '_, T, R, D, U, N>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
    U: Use<T>,
{
    type Output = usize;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> usize {
        self.run(T::lanes(simd), SimdWiden::<T, S>(simd, core::marker::PhantomData))
    }
}

/// Checks the batch and runs it on `isa`; returns the lane width used.
fn dispatch<T, R, D, U, const N: usize>(isa: Isa, job: Job<'_, '_, T, R, D, U, N>) -> Result<usize, Error>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
    U: Use<T>,
{
    check(job.runs, job.shared.spec)?;
    if !isa.available() {
        return Err(Error::Unavailable { field: "isa", choice: isa.name() });
    }
    #[cfg(feature = "simd")]
    {
        Ok(match isa {
            Isa::Auto => pulp::Arch::new().dispatch(job),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => pulp::x86::V3::try_new().map_or(0, |s| pulp::Simd::vectorize(s, job)),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => pulp::x86::V4::try_new().map_or(0, |s| pulp::Simd::vectorize(s, job)),
            _ => pulp::Simd::vectorize(pulp::Scalar::new(), job),
        })
    }
    #[cfg(not(feature = "simd"))]
    {
        Ok(job.run(T::one_lane(), OneWiden::<T>(core::marker::PhantomData)))
    }
}

/// The shared inputs of a batch.
#[derive(Debug, Clone, Copy)]
pub struct Shared<'a, T, R, D> {
    /// The reference every run tracks.
    pub reference: &'a R,
    /// The disturbance every run meets.
    pub disturbance: &'a D,
    /// The band-limited noise added to it, the same for every run.
    pub noise: Option<&'a BandLimited>,
    /// The timing.
    pub spec: &'a SimSpec<T>,
}

/// Writes pose and applied torque of each run's rows: `(q, tau)` in `f64`.
struct TraceSink<'a> {
    rows: usize,
    out: &'a mut [[f64; 6]],
}

impl<T: BatchReal> Use<T> for TraceSink<'_> {
    fn sink<L: Lane<Scalar = T>, W: Widen<L>>(self, _widen: W) -> impl ChunkSink<L> {
        self
    }
}

impl<L: Lane> ChunkSink<L> for TraceSink<'_> {
    #[inline(always)]
    fn row(&mut self, first: usize, count: usize, rec: &LaneRecord<'_, L>) {
        for i in 0..count {
            let at = (first + i) * self.rows + rec.k;
            let f = |x: L| x.lane(i).to_f64_lossless();
            let (q, tau) = (&rec.q, &first3(&rec.out.tau));
            if let Some(dst) = self.out.get_mut(at) {
                *dst = [f(q[0]), f(q[1]), f(q[2]), f(tau[0]), f(tau[1]), f(tau[2])];
            }
        }
    }
}

/// Runs the batch and writes each run's pose `q(t_k)` and applied torque
/// `tau(t_k)` to `out[run * (n_steps + 1) + k]` as `[x, y, theta, tau_1,
/// tau_2, tau_3]`. Returns the lane width used.
///
/// # Errors
/// A timing out of range, runs that cannot share lanes
/// ([`Error::MixedBatch`]), an `out` of the wrong length, or an `isa` this
/// CPU does not have.
pub fn simulate_trace<T, R, D, const N: usize>(
    isa: Isa,
    runs: &[Run<'_, T, N>],
    shared: Shared<'_, T, R, D>,
    out: &mut [[f64; 6]],
) -> Result<usize, Error>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
{
    let rows = shared.spec.n_steps + 1;
    if out.len() != runs.len() * rows {
        return Err(Error::WrongCount {
            field: "out",
            given: out.len(),
            items: "rows",
            per: "runs",
            expected: runs.len() * rows,
        });
    }
    dispatch(isa, Job { runs, shared, uses: TraceSink { rows, out } })
}

/// What a batch run found: [`crate::sim::Summary`] and its metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchRun {
    /// First rows outside the constraint set and with an unusable input.
    pub summary: Summary,
    /// The metrics of [`crate::metrics::simulate_metrics`].
    pub metrics: RunMetrics,
}

/// What the metrics of a batch are measured against.
#[derive(Debug, Clone, Copy)]
pub struct BatchMetrics<'a> {
    /// The true bounds `(b1, b2)` of each run.
    pub bounds: &'a [([f64; 3], [f64; 3])],
    /// Length of the trailing RMS window, s.
    pub rms_window: f64,
    /// Times at which to sample `|q - q_r|` (the error envelope), if any:
    /// finite and non-decreasing.
    pub envelope_times: &'a [f64],
}

/// The metrics of each run, and its envelope.
struct MetricsUse<'a> {
    spec: MetricsSpec,
    /// Wheels of every run's robot.
    wheels: usize,
    n_steps: usize,
    metrics: BatchMetrics<'a>,
    out: &'a mut [BatchRun],
    envelope: &'a mut [[f64; 3]],
}

impl<'a, T: BatchReal> Use<T> for MetricsUse<'a> {
    #[inline(always)]
    fn sink<L: Lane<Scalar = T>, W: Widen<L>>(self, widen: W) -> impl ChunkSink<L> {
        MetricsSink {
            spec: self.spec,
            wheels: self.wheels,
            like: widen.like(),
            widen,
            groups: L::WIDTH.div_ceil(W::A::WIDTH).clamp(1, GROUPS),
            bounds: self.metrics.bounds,
            times: self.metrics.envelope_times,
            n_steps: self.n_steps,
            acc: [None, None],
            samplers: [None, None],
            summary: [Summary::default(); MAX_WIDTH],
            out: self.out,
            envelope: self.envelope,
            _lane: core::marker::PhantomData,
        }
    }
}

/// Groups of `f64` lanes per lane vector: 2 for `f32`, whose vectors hold
/// twice as many lanes.
const GROUPS: usize = 2;

struct MetricsSink<'a, L: Lane, W: Widen<L>> {
    spec: MetricsSpec,
    wheels: usize,
    like: W::A,
    widen: W,
    groups: usize,
    bounds: &'a [([f64; 3], [f64; 3])],
    times: &'a [f64],
    n_steps: usize,
    acc: [Option<Accumulator<W::A>>; GROUPS],
    samplers: [Option<ErrorSampler<'a, W::A>>; GROUPS],
    summary: [Summary; MAX_WIDTH],
    out: &'a mut [BatchRun],
    envelope: &'a mut [[f64; 3]],
    _lane: core::marker::PhantomData<L>,
}

impl<L: Lane, W: Widen<L>> ChunkSink<L> for MetricsSink<'_, L, W> {
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn row(&mut self, first: usize, count: usize, rec: &LaneRecord<'_, L>) {
        let aw = W::A::WIDTH;
        if rec.k == 0 {
            self.summary = [Summary::default(); MAX_WIDTH];
            for g in 0..self.groups {
                let lane_run = |i: usize| first + (g * aw + i).min(count.saturating_sub(1));
                let b1 =
                    crate::lanes::gather3(self.like, aw, |i| self.bounds.get(lane_run(i)).map_or([0.0; 3], |b| b.0));
                let b2 =
                    crate::lanes::gather3(self.like, aw, |i| self.bounds.get(lane_run(i)).map_or([0.0; 3], |b| b.1));
                self.acc[g] = Accumulator::with_bounds(self.spec, self.wheels, b1, b2).ok();
                // This group's runs' envelope rows, split off the rest.
                let lanes = count.saturating_sub(g * aw).min(aw);
                self.samplers[g] = None;
                if !self.times.is_empty() && lanes > 0 {
                    let rest = core::mem::take(&mut self.envelope);
                    let (mine, rest) = rest.split_at_mut((lanes * self.times.len()).min(rest.len()));
                    self.envelope = rest;
                    self.samplers[g] = ErrorSampler::for_lanes(self.times, mine, lanes).ok();
                }
            }
        }
        let out = &rec.out;
        let bad = !out.constraint_ok | !out.input_ok;
        if bad.any() {
            for i in 0..count {
                let s = &mut self.summary[i];
                if !out.constraint_ok.lane(i) && s.first_violation.is_none() {
                    s.first_violation = Some(rec.k);
                }
                if !out.input_ok.lane(i) && s.first_invalid.is_none() {
                    s.first_invalid = Some(rec.k);
                }
            }
        }
        // The values of the log row the metrics' row does not hold are
        // finite: 0 * x summed (the accumulator checks the others).
        let zero = rec.q[0].lit(0.0);
        let mut probe = out.nonfinite_probe;
        for &x in &rec.d {
            probe = probe + x * zero;
        }
        let (w, wheels) = (self.widen, self.wheels.min(out.tau.len()));
        for &x in rec.reference.dq.iter().chain(&out.tau_cmd[..wheels]) {
            probe = probe + x * zero;
        }
        let finite = probe.le(zero) & probe.ge(zero);
        let input_ok = out.input_ok & out.finite_ok;
        for g in 0..self.groups {
            let zero = self.like.lit(0.0);
            let (mut tau, mut sat) = ([zero; MAX_WHEELS], [zero.mask(false); MAX_WHEELS]);
            for k in 0..wheels {
                tau[k] = w.wide(out.tau[k], g);
                sat[k] = w.wide_mask(out.saturated[k], g);
            }
            let row = LaneRow {
                t: rec.t.to_f64_lossless(),
                q: wide3(w, &rec.q, g),
                v: wide3(w, &rec.v, g),
                q_ref: wide3(w, &rec.reference.q, g),
                vr: wide3(w, &rec.vr, g),
                e1: wide3(w, &out.e1, g),
                e2: wide3(w, &out.e2, g),
                margin1: wide3(w, &out.margin1, g),
                margin2: wide3(w, &out.margin2, g),
                tau,
                sat,
                // The lanes' law does not report the unmet demand `u - B tau`
                // (finite where its commanded torques are): none.
                unmet: [zero; 3],
                constraint_ok: w.wide_mask(out.constraint_ok, g),
                input_ok: w.wide_mask(input_ok, g),
                finite: w.wide_mask(finite, g),
            };
            if let Some(acc) = self.acc[g].as_mut() {
                acc.push_lanes(&row);
            }
            if let Some(sampler) = self.samplers[g].as_mut() {
                sampler.push_lanes(&row);
            }
        }
        if rec.k == self.n_steps {
            for sampler in self.samplers.iter_mut().flatten() {
                sampler.finish();
            }
            for i in 0..count {
                let (g, l) = (i / aw, i % aw);
                if let (Some(acc), Some(dst)) = (self.acc[g.min(GROUPS - 1)].as_ref(), self.out.get_mut(first + i)) {
                    *dst = BatchRun { summary: self.summary[i], metrics: acc.lane(l).finish() };
                }
            }
        }
    }
}

/// Runs the batch without a log and writes each run's summary and metrics
/// to `out[run]` (the figures [`crate::metrics::simulate_metrics`] gives
/// for the run alone) and its error envelope at `metrics.envelope_times`
/// to `envelope[run * times.len() ..]`. Returns the lane width used.
///
/// # Errors
/// As [`simulate_trace`], and a bounds list or `out` of another length than
/// `runs`, or an RMS window that is not positive.
pub fn simulate_metrics<T, R, D, const N: usize>(
    isa: Isa,
    runs: &[Run<'_, T, N>],
    shared: Shared<'_, T, R, D>,
    metrics: BatchMetrics<'_>,
    out: &mut [BatchRun],
    envelope: &mut [[f64; 3]],
) -> Result<usize, Error>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
{
    let spec = MetricsSpec::for_run(shared.spec, [0.0; 3], [0.0; 3], metrics.rms_window);
    spec.validate()?;
    for (field, given) in [("bounds", metrics.bounds.len()), ("out", out.len())] {
        if given != runs.len() {
            return Err(Error::WrongCount { field, given, items: "entries", per: "runs", expected: runs.len() });
        }
    }
    let rows = metrics.envelope_times.len() * runs.len();
    if envelope.len() != rows {
        return Err(Error::WrongCount {
            field: "t_grid",
            given: envelope.len(),
            items: "rows",
            per: "time and run",
            expected: rows,
        });
    }
    // Checks the times (the sampler of each group would refuse them silently).
    ErrorSampler::<f64>::for_lanes(metrics.envelope_times, &mut [], 0)?;
    // The runs' robots, the same for every run (`check`).
    let wheels = runs.first().map_or(MIN_WHEELS, |r| r.plant.n_wheels());
    let uses = MetricsUse { spec, wheels, n_steps: shared.spec.n_steps, metrics, out, envelope };
    dispatch(isa, Job { runs, shared, uses })
}

#[cfg(test)]
mod tests;
