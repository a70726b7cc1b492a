//! The seeded noise of a run, generated while the loop runs.
//!
//! Two signals, both from the counter-based generator of [`crate::random`]
//! keyed by `(seed, signal, axis, period)`:
//!
//! - [`White`]: **measurement noise**, white Gaussian, one sample per
//!   controller period and axis, added to the pose and the body velocity
//!   the controller reads. It has no state: sample `k` is a function of `k`.
//! - [`BandLimited`]: **disturbance noise**, white Gaussian samples at the
//!   controller period low-pass filtered by a Butterworth filter
//!   ([`butterworth`]) with its cut-off at `noise_bandwidth`, scaled to the
//!   stationary standard deviation `noise_std` per axis. The filter starts
//!   from a state drawn from its stationary distribution, so the noise is
//!   stationary from `t = 0`. Between samples the loop interpolates
//!   linearly ([`Segment`]). What evolves (the filter's registers) is a
//!   [`BandLimitedState`] on the loop's stack.
//!
//! Nothing is tabulated, nothing allocates, and every operation is integer
//! arithmetic, a plain IEEE operation or the portable `libm`, in `f64`
//! whatever the loop's scalar type: the same seed gives the same bits on
//! every target. A shorter run sees the beginning of a longer one, and each
//! signal and axis has a stream of its own, so changing one leaves the
//! others as they were.

pub mod butterworth;
#[cfg(test)]
mod tests;

use crate::error::{non_negative, Error};
use crate::linalg::Vec3;
use crate::random::{normal_pair, streams};
use crate::real::Real;
use crate::reference::Disturbance;
pub use butterworth::Butterworth;
use butterworth::{Registers, STATES};

/// The noise of a run: what is added to the
/// measurements the controller reads and to the disturbance. It never
/// changes; what evolves is its [`Noise::State`], which the loop keeps.
pub trait Noise<T> {
    /// What evolves from period to period.
    type State;
    /// The state at `t = 0`.
    fn start(&self) -> Self::State;
    /// `(noise on q, noise on V)` at row `k`.
    fn measurement(&self, k: usize) -> (Vec3<T>, Vec3<T>);
    /// The disturbance noise over the period `[t, t + dt]` that starts now
    /// (`None` without one); advances `state` by one period. Called once per
    /// period, in order.
    fn segment(&self, state: &mut Self::State, t: T, dt: T) -> Option<Segment<T>>;
}

/// No noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoNoise;

impl<T: Real> Noise<T> for NoNoise {
    type State = ();

    #[inline(always)]
    fn start(&self) {}

    #[inline(always)]
    fn measurement(&self, _k: usize) -> (Vec3<T>, Vec3<T>) {
        ([T::zero(); 3], [T::zero(); 3])
    }

    #[inline(always)]
    fn segment(&self, _state: &mut (), _t: T, _dt: T) -> Option<Segment<T>> {
        None
    }
}

/// White Gaussian measurement noise of standard deviation `q_std` on the
/// pose (m, m, rad) and `v_std` on the body velocity (m/s, m/s, rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct White {
    seed: u64,
    q_std: Vec3<f64>,
    v_std: Vec3<f64>,
}

impl White {
    /// Validates the standard deviations (`>= 0`, finite; errors name
    /// `noise.q_std` and `noise.V_std`).
    pub fn new(seed: u64, q_std: Vec3<f64>, v_std: Vec3<f64>) -> Result<Self, Error> {
        for (field, std) in [("noise.q_std", &q_std), ("noise.V_std", &v_std)] {
            for (i, &x) in std.iter().enumerate() {
                non_negative(field, Some(i), x)?;
            }
        }
        Ok(White { seed, q_std, v_std })
    }

    /// `(noise on q, noise on V)` at period `k`; an axis of zero standard
    /// deviation is exactly zero. Axis i of q and of V are the two halves of
    /// one Box–Muller pair keyed by `(seed, measurement, i, k)`.
    #[inline]
    pub fn at<T: Real>(&self, k: usize) -> (Vec3<T>, Vec3<T>) {
        let mut q = [T::zero(); 3];
        let mut v = [T::zero(); 3];
        for i in 0..3 {
            if self.q_std[i] == 0.0 && self.v_std[i] == 0.0 {
                continue;
            }
            let (zq, zv) = normal_pair(self.seed, streams::MEASUREMENT + i as u64, k as u64);
            q[i] = if self.q_std[i] == 0.0 { T::zero() } else { T::lit(self.q_std[i] * zq) };
            v[i] = if self.v_std[i] == 0.0 { T::zero() } else { T::lit(self.v_std[i] * zv) };
        }
        (q, v)
    }
}

/// Band-limited Gaussian disturbance noise: white samples at the period
/// `dt` through a [`Butterworth`] low-pass filter, scaled to the stationary
/// standard deviation `std` per axis (m/s², m/s², rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandLimited {
    seed: u64,
    /// `std / gain` per axis: the white input's standard deviation.
    scale: Vec3<f64>,
    filter: Butterworth,
}

/// What evolves in a [`BandLimited`] noise: the filter's registers per axis,
/// the next period's sample and its index, and the second halves of the
/// white input's last Box–Muller pairs (periods `2j` and `2j + 1` share the
/// pair `j`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandLimitedState {
    registers: [Registers; 3],
    /// The sample of period `k`, not yet handed out.
    next: Vec3<f64>,
    k: u64,
    /// The white input of the odd period `2j + 1`, drawn with period `2j`'s.
    odd: Vec3<f64>,
}

impl BandLimited {
    /// Validates `std` (`>= 0`, finite; `disturbance.noise_std`) and designs
    /// the filter of cut-off `bandwidth` (Hz) at the period `dt` (s), see
    /// [`Butterworth::new`].
    pub fn new(seed: u64, std: Vec3<f64>, bandwidth: f64, dt: f64) -> Result<Self, Error> {
        for (i, &x) in std.iter().enumerate() {
            non_negative("disturbance.noise_std", Some(i), x)?;
        }
        let filter = Butterworth::new(bandwidth, dt)?;
        let gain = filter.gain();
        Ok(BandLimited { seed, scale: core::array::from_fn(|i| std[i] / gain), filter })
    }

    /// The filter.
    pub fn filter(&self) -> &Butterworth {
        &self.filter
    }

    /// The state at `t = 0`: each axis's registers drawn from the filter's
    /// stationary distribution, and sample 0 computed.
    pub fn start(&self) -> BandLimitedState {
        let mut registers = [[0.0; STATES]; 3];
        for (i, r) in registers.iter_mut().enumerate() {
            let stream = streams::DISTURBANCE_START + i as u64;
            let mut z = [0.0; STATES];
            for (j, pair) in z.chunks_exact_mut(2).enumerate() {
                (pair[0], pair[1]) = normal_pair(self.seed, stream, j as u64);
            }
            *r = self.filter.stationary_registers(&z);
        }
        let mut state = BandLimitedState { registers, next: [0.0; 3], k: 0, odd: [0.0; 3] };
        state.next = self.sample(&mut state);
        state
    }

    /// The sample of the current period; advances the state to the next.
    #[inline]
    pub fn next(&self, state: &mut BandLimitedState) -> Vec3<f64> {
        let now = state.next;
        state.k += 1;
        state.next = self.sample(state);
        now
    }

    /// The noise over the period `[t, t + dt]` that starts now: the samples
    /// at its ends; advances the state by one period.
    #[inline]
    pub fn segment<T: Real>(&self, state: &mut BandLimitedState, t: T, dt: T) -> Segment<T> {
        let start = self.next(state);
        Segment { t0: t, dt, start: start.map(T::lit), end: state.next.map(T::lit) }
    }

    /// The filter's output for period `state.k` (registers advanced).
    #[inline]
    fn sample(&self, state: &mut BandLimitedState) -> Vec3<f64> {
        let (pair, even) = (state.k / 2, state.k.is_multiple_of(2));
        core::array::from_fn(|i| {
            if self.scale[i] == 0.0 {
                return 0.0;
            }
            let x = if even {
                let (now, later) = normal_pair(self.seed, streams::DISTURBANCE + i as u64, pair);
                state.odd[i] = later;
                now
            } else {
                state.odd[i]
            };
            self.scale[i] * self.filter.step(&mut state.registers[i], x)
        })
    }
}

/// The noise of a run: measurement noise, disturbance noise, either or
/// both. Never changes after construction; [`Noise::start`] gives what
/// evolves.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Signals {
    /// White noise on what the controller reads.
    pub measurement: Option<White>,
    /// Band-limited noise added to the disturbance d(t).
    pub disturbance: Option<BandLimited>,
}

/// What evolves in [`Signals`]: the disturbance noise's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalsState {
    band: Option<BandLimitedState>,
}

impl<T: Real> Noise<T> for Signals {
    type State = SignalsState;

    fn start(&self) -> SignalsState {
        SignalsState { band: self.disturbance.as_ref().map(BandLimited::start) }
    }

    #[inline]
    fn measurement(&self, k: usize) -> (Vec3<T>, Vec3<T>) {
        match &self.measurement {
            Some(w) => w.at(k),
            None => ([T::zero(); 3], [T::zero(); 3]),
        }
    }

    #[inline]
    fn segment(&self, state: &mut SignalsState, t: T, dt: T) -> Option<Segment<T>> {
        let (band, st) = (self.disturbance.as_ref()?, state.band.as_mut()?);
        Some(band.segment(st, t, dt))
    }
}

/// The disturbance noise over one period `[t0, t0 + dt]`: the samples at its
/// ends, interpolated linearly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment<T> {
    /// Start of the period, s.
    pub t0: T,
    /// The period, s.
    pub dt: T,
    /// The sample at `t0`.
    pub start: Vec3<T>,
    /// The sample at `t0 + dt`.
    pub end: Vec3<T>,
}

impl<T: Real> Disturbance<T> for Segment<T> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let w = (t - self.t0) / self.dt; // the weight of the end sample
        core::array::from_fn(|i| self.start[i] + w * (self.end[i] - self.start[i]))
    }
}

/// A disturbance with the noise of the current period added, when there is
/// any.
#[derive(Debug, Clone, Copy)]
pub struct WithNoise<'a, D, T> {
    /// The deterministic disturbance.
    pub base: &'a D,
    /// The noise of the current period.
    pub noise: Option<Segment<T>>,
}

impl<T: Real, D: Disturbance<T>> Disturbance<T> for WithNoise<'_, D, T> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let d = self.base.eval(t);
        match &self.noise {
            Some(n) => {
                let x = n.eval(t);
                [d[0] + x[0], d[1] + x[1], d[2] + x[2]]
            }
            None => d,
        }
    }
}
