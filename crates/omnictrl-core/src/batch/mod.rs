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
//! the same operations in the same order, no fused multiply-add. The lanes
//! differ from the scalar path only where a vector type evaluates `sin`,
//! `cos` or `exp` with its own kernels ([`crate::lanes::kernels`]); the
//! scalar fallback and the 1-wide lanes use the scalar functions and agree
//! bit for bit.
//!
//! The instruction set is chosen at run time ([`Isa::Auto`]: AVX-512,
//! AVX2 + FMA, NEON, or scalar) with the `simd` feature; without it the
//! batch runs one lane at a time on the scalar types. Nothing allocates:
//! the caller owns every buffer.

mod law;
mod run;

use crate::controller::{Controller, State};
use crate::error::Error;
use crate::lanes::Lane;
use crate::linalg::Vec3;
use crate::plant::Plant;
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::sim::{SampledNoise, SimSpec};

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
    /// Noise on what the controller reads, one row per period.
    pub noise: Option<SampledNoise<'a, T>>,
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

/// A scalar type the batch runs: `f32` or `f64`, with its lane vectors.
pub trait BatchReal: Real {
    /// This type as a lane vector one lane wide (itself).
    type One: Lane<Scalar = Self>;
    /// Zero, one lane wide.
    fn one_lane() -> Self::One;
    /// The lane vector of this type on instruction set `S`.
    #[cfg(feature = "simd")]
    type Lanes<S: pulp::Simd>: Lane<Scalar = Self>;
    /// A lane vector of zeros on `simd`.
    #[cfg(feature = "simd")]
    fn lanes<S: pulp::Simd>(simd: S) -> Self::Lanes<S>;
}

#[cfg(feature = "simd")]
impl BatchReal for f64 {
    type One = f64;
    fn one_lane() -> f64 {
        0.0
    }
    type Lanes<S: pulp::Simd> = crate::lanes::simd::F64s<S>;
    fn lanes<S: pulp::Simd>(simd: S) -> Self::Lanes<S> {
        crate::lanes::simd::F64s::splat_in(simd, 0.0)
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
trait ChunkSink<T> {
    /// Row `rec` of the runs `first .. first + rec`'s lanes (`count` of them).
    fn row<L: Lane<Scalar = T>>(&mut self, first: usize, count: usize, rec: &LaneRecord<L>);
}

/// Checks the runs can share lanes and their timing.
fn check<T: Real, const N: usize>(runs: &[Run<'_, T, N>], spec: &SimSpec<T>) -> Result<(), Error> {
    spec.validate()?;
    let Some(r0) = runs.first() else { return Ok(()) };
    // Every run against the first.
    for (i, r) in runs.iter().enumerate().skip(1) {
        let pair = [r0.controller, r.controller];
        law::check(&pair).map_err(|e| match e {
            Error::MixedBatch { field, .. } => Error::MixedBatch { field, run: i },
            other => other,
        })?;
    }
    Ok(())
}

/// Runs every chunk of `runs` on the lanes of `like`.
#[inline(always)]
fn run_all<L, R, D, K, const N: usize>(
    like: L,
    runs: &[Run<'_, L::Scalar, N>],
    reference: &R,
    disturbance: &D,
    spec: &SimSpec<L::Scalar>,
    sink: &mut K,
) where
    L: Lane,
    L::Scalar: Real,
    R: Trajectory<L::Scalar>,
    D: Disturbance<L::Scalar>,
    K: ChunkSink<L::Scalar>,
{
    let width = L::WIDTH.min(MAX_WIDTH);
    for (c, chunk) in runs.chunks(width).enumerate() {
        let first = c * width;
        run_chunk(like, chunk, reference, disturbance, spec, |rec| sink.row(first, chunk.len(), rec));
    }
}

#[cfg(feature = "simd")]
struct Job<'a, 'r, T: Real, R, D, K, const N: usize> {
    runs: &'a [Run<'r, T, N>],
    reference: &'a R,
    disturbance: &'a D,
    spec: &'a SimSpec<T>,
    sink: &'a mut K,
}

#[cfg(feature = "simd")]
impl<T, R, D, K, const N: usize> pulp::WithSimd for Job<'_, '_, T, R, D, K, N>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
    K: ChunkSink<T>,
{
    type Output = usize;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> usize {
        let like = T::lanes(simd);
        run_all(like, self.runs, self.reference, self.disturbance, self.spec, self.sink);
        <T::Lanes<S> as Lane>::WIDTH
    }
}

/// Runs the batch on `isa`, returning the lane width used (0 when `isa`
/// is not available on this CPU).
fn dispatch<T, R, D, K, const N: usize>(
    isa: Isa,
    runs: &[Run<'_, T, N>],
    reference: &R,
    disturbance: &D,
    spec: &SimSpec<T>,
    sink: &mut K,
) -> usize
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
    K: ChunkSink<T>,
{
    #[cfg(feature = "simd")]
    {
        let job = Job { runs, reference, disturbance, spec, sink };
        match isa {
            Isa::Auto => pulp::Arch::new().dispatch(job),
            Isa::Scalar => pulp::Simd::vectorize(pulp::Scalar::new(), job),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => pulp::x86::V3::try_new().map_or(0, |s| pulp::Simd::vectorize(s, job)),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => pulp::x86::V4::try_new().map_or(0, |s| pulp::Simd::vectorize(s, job)),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 | Isa::Avx512 => 0,
        }
    }
    #[cfg(not(feature = "simd"))]
    {
        match isa {
            Isa::Auto | Isa::Scalar => {
                run_all(T::one_lane(), runs, reference, disturbance, spec, sink);
                1
            }
            Isa::Avx2 | Isa::Avx512 => 0,
        }
    }
}

/// Writes pose and applied torque of each run's rows: `(q, tau)` in `f64`.
struct TraceSink<'a> {
    rows: usize,
    out: &'a mut [[f64; 6]],
}

impl<T: Real> ChunkSink<T> for TraceSink<'_> {
    #[inline(always)]
    fn row<L: Lane<Scalar = T>>(&mut self, first: usize, count: usize, rec: &LaneRecord<L>) {
        for i in 0..count {
            let at = (first + i) * self.rows + rec.k;
            let f = |x: L| x.lane(i).to_f64_lossless();
            let (q, tau) = (&rec.q, &rec.out.tau);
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
    reference: &R,
    disturbance: &D,
    spec: &SimSpec<T>,
    out: &mut [[f64; 6]],
) -> Result<usize, Error>
where
    T: BatchReal,
    R: Trajectory<T>,
    D: Disturbance<T>,
{
    check(runs, spec)?;
    let rows = spec.n_steps + 1;
    if out.len() != runs.len() * rows {
        return Err(Error::WrongCount {
            field: "out",
            given: out.len(),
            items: "rows",
            per: "runs",
            expected: runs.len() * rows,
        });
    }
    let width = dispatch(isa, runs, reference, disturbance, spec, &mut TraceSink { rows, out });
    unavailable(isa, width)
}

fn unavailable(isa: Isa, width: usize) -> Result<usize, Error> {
    if width == 0 {
        let code = if isa == Isa::Avx512 { 512.0 } else { 2.0 };
        return Err(Error::OutOfRange {
            field: "isa",
            index: None,
            value: code,
            allowed: "an instruction set this CPU has",
        });
    }
    Ok(width)
}

#[cfg(test)]
mod tests;
