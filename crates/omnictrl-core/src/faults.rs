//! Faults injected into a closed loop: what a robot meets that the paper's
//! model leaves out.
//!
//! Each fault acts over a [`Window`] (a start time and a duration) and has a
//! size. They fall in four groups, applied by [`crate::sim::simulate_faulty`]
//! in the order a real loop meets them:
//!
//! - **the sensors** ([`sensor`]): encoder quantisation (the body velocity then
//!   estimated from wheel counts), a biased or stuck sensor, outliers,
//!   pose dropouts (the last pose held) and a transport delay of k periods;
//! - **the controller's timing**: a missed period (the controller does not
//!   run; the last torque is held) and jitter (the new torque reaches the
//!   wheels late within the period);
//! - **the robot**: a torque-limit drop (the drives deliver less than the
//!   controller's limits), a payload step (m and Iv change) and a
//!   disturbance pulse; a failing wheel is the plant's own
//!   [`crate::plant::WheelFault`];
//! - **the task**: a reference jump.
//!
//! The random faults (missed periods, jitter, dropouts, outliers) draw from
//! a counter-based generator keyed by the seed, the fault and the period
//! ([`crate::random`]): a run is the same every time, on every target, and nothing
//! here allocates. [`Faults`] never changes after [`Faults::new`]; what
//! evolves (the delay line, held values, wheel counts) is a [`FaultState`].
//!
//! The maths is written once over lanes ([`crate::lanes::Lane`]): the scalar
//! loop runs it one lane wide, the batch simulator ([`crate::batch`]) on a
//! chunk of runs that share one schedule (kinds, sizes, windows;
//! [`Faults::schedule_differs`]) and differ by their seed: the random events
//! are masks per lane (`*_lanes`), the sensor state and the held values are
//! per lane, and what depends on each run's plant is looked up lane by lane
//! ([`PerLane`]).

#[cfg(test)]
#[cfg(feature = "simd")]
mod lane_tests;
pub mod lanes;
pub mod sensor;
#[cfg(test)]
mod tests;

use crate::error::{finite, non_negative, Error};
use crate::lanes::{gather, gather_mask, Lane, LaneMask};
use crate::linalg::Vec3;
use crate::plant::{Layout, ParamGroup, Plant, PlantParams};
use crate::random::{streams as stream, unit};
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::saturation::Saturation;
use crate::tracking::RefPoint;
use crate::wheels::{Wheels, MAX_WHEELS};

pub use lanes::PerLane;
pub use sensor::{FaultState, Sensed, StuckSensor, MAX_DELAY_PERIODS};

/// When a fault acts: on `[start, start + duration)`, s. A duration of
/// `+inf` lasts to the end of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window<T> {
    /// Time the fault starts, s (>= 0, finite).
    pub start: T,
    /// How long it lasts, s (>= 0; `inf` to the end).
    pub duration: T,
}

impl<T: Real> Window<T> {
    /// From `start` to the end of the run.
    pub fn from(start: T) -> Self {
        Window { start, duration: T::infinity() }
    }

    /// Whether `t` lies in the window.
    #[inline(always)]
    pub fn contains(&self, t: T) -> bool {
        t >= self.start && t - self.start < self.duration
    }

    fn validate(&self, start: &'static str, duration: &'static str) -> Result<(), Error> {
        non_negative(start, None, self.start.to_f64_lossless())?;
        let d = self.duration.to_f64_lossless();
        if d.is_nan() || d < 0.0 {
            return Err(Error::OutOfRange {
                field: duration,
                index: None,
                value: d,
                allowed: ">= 0 (inf: to the end)",
            });
        }
        Ok(())
    }
}

/// A fraction in `[0, 1]`, named `field`.
fn fraction(field: &'static str, x: f64) -> Result<(), Error> {
    if (0.0..=1.0).contains(&x) {
        Ok(())
    } else {
        Err(Error::OutOfRange { field, index: None, value: x, allowed: "from 0 to 1" })
    }
}

/// The pose and velocity reach the controller `periods` periods late.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delay<T> {
    /// Delay k, controller periods (1 to [`MAX_DELAY_PERIODS`]).
    pub periods: usize,
    /// When.
    pub window: Window<T>,
}

/// Wheel encoders of finite resolution: the controller's body velocity is
/// estimated from the change of the wheel counts over one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoders<T> {
    /// Counts per wheel revolution (>= 1).
    pub counts_per_rev: T,
    /// When.
    pub window: Window<T>,
}

/// A constant offset on what the sensors report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bias<T> {
    /// Added to the pose (m, m, rad).
    pub q: Vec3<T>,
    /// Added to the body velocity (m/s, m/s, rad/s).
    pub v: Vec3<T>,
    /// When.
    pub window: Window<T>,
}

/// A sensor that stops updating: its output frozen at the window's first period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stuck<T> {
    /// Which.
    pub sensor: StuckSensor,
    /// When.
    pub window: Window<T>,
}

/// Random events, each period with probability `rate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Random<T> {
    /// Probability per controller period, from 0 to 1.
    pub rate: T,
    /// When.
    pub window: Window<T>,
}

/// Spikes on the position measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outliers<T> {
    /// Length of a spike, m, in a random direction of the plane.
    pub size: T,
    /// How often (the probability per period) and when.
    pub events: Random<T>,
}

/// The new torque reaches the wheels late: at `t_k + delta_k`, with `delta_k`
/// uniform on `[0, max)`; the last torque is held until then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jitter<T> {
    /// Largest lateness, s (below the controller period).
    pub max: T,
    /// When.
    pub window: Window<T>,
}

/// The drives deliver only these limits (the controller is not told).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLimit<T> {
    /// The limits the drives deliver, N m.
    pub limits: Saturation<T>,
    /// When.
    pub window: Window<T>,
}

/// A load put on the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload<T> {
    /// Mass added, kg (may be negative: a load dropped, down to m > 0).
    pub mass: T,
    /// Yaw inertia added, kg m².
    pub inertia: T,
    /// When.
    pub window: Window<T>,
}

/// A push: an acceleration added to the disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse<T> {
    /// m/s², m/s², rad/s², body frame (the units of `d` in (5)).
    pub d: Vec3<T>,
    /// When.
    pub window: Window<T>,
}

/// A step in the reference pose (its derivatives unchanged).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceJump<T> {
    /// Added to `q_r` (m, m, rad).
    pub q: Vec3<T>,
    /// When.
    pub window: Window<T>,
}

/// The faults of a run, as given: every one optional.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSpec<T> {
    /// Seed of the random faults.
    pub seed: u64,
    /// Measurement delay.
    pub delay: Option<Delay<T>>,
    /// Missed controller periods.
    pub missed: Option<Random<T>>,
    /// Late torques.
    pub jitter: Option<Jitter<T>>,
    /// Quantised wheel encoders.
    pub encoders: Option<Encoders<T>>,
    /// Pose dropouts (the last pose held).
    pub dropout: Option<Random<T>>,
    /// Position spikes.
    pub outliers: Option<Outliers<T>>,
    /// A stuck sensor.
    pub stuck: Option<Stuck<T>>,
    /// A biased sensor.
    pub bias: Option<Bias<T>>,
    /// A torque-limit drop.
    pub torque_limit: Option<TorqueLimit<T>>,
    /// A payload step.
    pub payload: Option<Payload<T>>,
    /// A disturbance pulse.
    pub pulse: Option<Pulse<T>>,
    /// A reference jump.
    pub reference_jump: Option<ReferenceJump<T>>,
}

/// Which faults acted on a row, one bit each ([`FaultFlags::DELAY`], ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultFlags(pub u16);

impl FaultFlags {
    /// The measurement was delayed.
    pub const DELAY: u16 = 1 << 0;
    /// The controller missed this period.
    pub const MISSED: u16 = 1 << 1;
    /// The torque reached the wheels late.
    pub const JITTER: u16 = 1 << 2;
    /// The velocity came from quantised encoders.
    pub const ENCODERS: u16 = 1 << 3;
    /// The pose was not updated (dropout).
    pub const DROPOUT: u16 = 1 << 4;
    /// The position carried a spike.
    pub const OUTLIER: u16 = 1 << 5;
    /// A sensor was stuck.
    pub const STUCK: u16 = 1 << 6;
    /// A sensor was biased.
    pub const BIAS: u16 = 1 << 7;
    /// The drives' limits were lowered.
    pub const TORQUE_LIMIT: u16 = 1 << 8;
    /// The payload was on.
    pub const PAYLOAD: u16 = 1 << 9;
    /// The pulse pushed.
    pub const PULSE: u16 = 1 << 10;
    /// The reference was shifted.
    pub const REFERENCE_JUMP: u16 = 1 << 11;
    /// A wheel delivered only part of its torque.
    pub const WHEEL: u16 = 1 << 12;

    /// Whether `bit` is set.
    pub fn has(self, bit: u16) -> bool {
        self.0 & bit != 0
    }

    /// With `bit` set when `on`.
    #[inline(always)]
    pub fn with(self, bit: u16, on: bool) -> Self {
        if on {
            FaultFlags(self.0 | bit)
        } else {
            self
        }
    }

    /// [`FaultFlags::WHEEL`] when the plant's failing wheel
    /// ([`crate::plant::WheelFault`]) has failed by `t`, else none.
    #[inline(always)]
    pub fn wheel<T: Real>(plant: &Plant<T>, t: T) -> Self {
        FaultFlags::default().with(FaultFlags::WHEEL, plant.fault().is_some_and(|f| t >= f.start))
    }
}

/// The faults of a run, validated, with what they need precomputed (the
/// loaded plant of a payload step). Never changes after [`Faults::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults<T> {
    spec: FaultSpec<T>,
    loaded: Option<Plant<T>>,
}

impl<T: Real> Default for Faults<T> {
    fn default() -> Self {
        Self::none()
    }
}

impl<T: Real> Faults<T> {
    /// No fault.
    pub const fn none() -> Self {
        Faults {
            spec: FaultSpec {
                seed: 0,
                delay: None,
                missed: None,
                jitter: None,
                encoders: None,
                dropout: None,
                outliers: None,
                stuck: None,
                bias: None,
                torque_limit: None,
                payload: None,
                pulse: None,
                reference_jump: None,
            },
            loaded: None,
        }
    }

    /// Validates `spec` for `plant` at the controller period `dt` (s);
    /// errors name the scenario key (`faults.delay_periods`, ...).
    pub fn new(spec: FaultSpec<T>, plant: &Plant<T>, dt: T) -> Result<Self, Error> {
        if let Some(f) = &spec.delay {
            f.window.validate("faults.delay_start", "faults.delay_duration")?;
            if f.periods == 0 || f.periods > MAX_DELAY_PERIODS {
                return Err(Error::OutOfRange {
                    field: "faults.delay_periods",
                    index: None,
                    value: f.periods as f64,
                    allowed: "from 1 to 64 periods",
                });
            }
        }
        if let Some(f) = &spec.missed {
            f.window.validate("faults.missed_start", "faults.missed_duration")?;
            fraction("faults.missed_rate", f.rate.to_f64_lossless())?;
        }
        if let Some(f) = &spec.jitter {
            f.window.validate("faults.jitter_start", "faults.jitter_duration")?;
            let (max, period) = (f.max.to_f64_lossless(), dt.to_f64_lossless());
            if !(max >= 0.0 && max < period) {
                return Err(Error::OutOfRange {
                    field: "faults.jitter",
                    index: None,
                    value: max,
                    allowed: ">= 0 and below the controller period sim.dt",
                });
            }
        }
        if let Some(f) = &spec.encoders {
            f.window.validate("faults.encoder_start", "faults.encoder_duration")?;
            let c = f.counts_per_rev.to_f64_lossless();
            if !(c.is_finite() && c >= 1.0) {
                return Err(Error::OutOfRange {
                    field: "faults.encoder_cpr",
                    index: None,
                    value: c,
                    allowed: ">= 1 count per revolution",
                });
            }
        }
        if let Some(f) = &spec.dropout {
            f.window.validate("faults.dropout_start", "faults.dropout_duration")?;
            fraction("faults.dropout_rate", f.rate.to_f64_lossless())?;
        }
        if let Some(f) = &spec.outliers {
            f.events.window.validate("faults.outlier_start", "faults.outlier_duration")?;
            non_negative("faults.outlier_size", None, f.size.to_f64_lossless())?;
            fraction("faults.outlier_rate", f.events.rate.to_f64_lossless())?;
        }
        if let Some(f) = &spec.stuck {
            f.window.validate("faults.stuck_start", "faults.stuck_duration")?;
        }
        if let Some(f) = &spec.bias {
            f.window.validate("faults.bias_start", "faults.bias_duration")?;
            crate::error::each3("faults.bias_q", &f.q, finite)?;
            crate::error::each3("faults.bias_V", &f.v, finite)?;
        }
        if let Some(f) = &spec.torque_limit {
            f.window.validate("faults.torque_limit_start", "faults.torque_limit_duration")?;
            f.limits.validate(plant.n_wheels())?;
        }
        let loaded = match &spec.payload {
            Some(f) => {
                f.window.validate("faults.payload_start", "faults.payload_duration")?;
                Some(loaded_plant(plant, f)?)
            }
            None => None,
        };
        if let Some(f) = &spec.pulse {
            f.window.validate("faults.pulse_start", "faults.pulse_duration")?;
            crate::error::each3("faults.pulse", &f.d, finite)?;
        }
        if let Some(f) = &spec.reference_jump {
            f.window.validate("faults.reference_jump_start", "faults.reference_jump_duration")?;
            crate::error::each3("faults.reference_jump", &f.q, finite)?;
        }
        Ok(Faults { spec, loaded })
    }

    /// The faults as given.
    pub fn spec(&self) -> &FaultSpec<T> {
        &self.spec
    }

    /// Whether no fault is given.
    pub fn is_none(&self) -> bool {
        self.spec == Self::none().spec
    }

    /// The first fault (the scenario key of its size) whose kind, size or window
    /// differs between `self` and `other`; `None` when they differ at most
    /// by their seed: the runs can then share one schedule on lanes.
    pub fn schedule_differs(&self, other: &Self) -> Option<&'static str> {
        let (a, b) = (&self.spec, &other.spec);
        [
            ("faults.delay_periods", a.delay == b.delay),
            ("faults.missed_rate", a.missed == b.missed),
            ("faults.jitter", a.jitter == b.jitter),
            ("faults.encoder_cpr", a.encoders == b.encoders),
            ("faults.dropout_rate", a.dropout == b.dropout),
            ("faults.outlier_size", a.outliers == b.outliers),
            ("faults.stuck", a.stuck == b.stuck),
            ("faults.bias_q", a.bias == b.bias),
            ("faults.torque_limit_scale", a.torque_limit == b.torque_limit),
            ("faults.payload_mass", a.payload == b.payload),
            ("faults.pulse", a.pulse == b.pulse),
            ("faults.reference_jump", a.reference_jump == b.reference_jump),
        ]
        .into_iter()
        .find_map(|(field, same)| (!same).then_some(field))
    }

    /// The seed of the random faults, as the seeds of one lane.
    #[inline(always)]
    fn seeds(&self) -> &[u64] {
        core::slice::from_ref(&self.spec.seed)
    }

    /// Whether the random fault of `stream` with probability `rate` fires at
    /// period `k`, on each lane (lane `i` drawing with `seeds[i]`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn fires<L: Lane<Scalar = T>>(
        &self,
        like: L,
        seeds: &[u64],
        events: Option<&Random<T>>,
        stream: u64,
        k: usize,
        t: T,
    ) -> L::Mask {
        match events {
            Some(e) if e.window.contains(t) => {
                let rate = e.rate.to_f64_lossless();
                gather_mask(like, seeds.len(), |r| unit(seeds[r], stream, k as u64) < rate)
            }
            _ => like.mask(false),
        }
    }

    /// Whether the controller misses period `k` (never the first).
    #[inline(always)]
    pub fn missed(&self, k: usize, t: T) -> bool {
        self.missed_lanes(t, self.seeds(), k, t)
    }

    /// [`Faults::missed`] of each lane, lane `i` drawing with `seeds[i]`
    /// (the last seed past them): a lane that misses holds its last torque.
    #[inline(always)]
    pub fn missed_lanes<L: Lane<Scalar = T>>(&self, like: L, seeds: &[u64], k: usize, t: T) -> L::Mask {
        if k == 0 {
            return like.mask(false);
        }
        self.fires(like, seeds, self.spec.missed.as_ref(), stream::MISSED, k, t)
    }

    /// How late the torque of period `k` reaches the wheels, s (0 without jitter).
    #[inline(always)]
    pub fn lateness(&self, k: usize, t: T) -> T {
        self.lateness_lanes(t, self.seeds(), k, t).unwrap_or(T::zero())
    }

    /// [`Faults::lateness`] of each lane, lane `i` drawing with `seeds[i]`;
    /// `None` outside the jitter's window (every lane on time).
    #[inline(always)]
    pub fn lateness_lanes<L: Lane<Scalar = T>>(&self, like: L, seeds: &[u64], k: usize, t: T) -> Option<L> {
        match &self.spec.jitter {
            Some(j) if j.window.contains(t) => {
                Some(gather(like, seeds.len(), |r| j.max * T::lit(unit(seeds[r], stream::JITTER, k as u64))))
            }
            _ => None,
        }
    }

    /// Whether a payload is on over the period starting at `t`.
    #[inline(always)]
    pub fn payload_on(&self, t: T) -> bool {
        self.spec.payload.as_ref().is_some_and(|p| p.window.contains(t))
    }

    /// The plant with the payload on (`None` without a payload).
    pub fn loaded(&self) -> Option<&Plant<T>> {
        self.loaded.as_ref()
    }

    /// The plant that moves over the period starting at `t`: `nominal`, or
    /// the loaded one while a payload is on.
    #[inline(always)]
    pub fn plant_at<'a>(&'a self, t: T, nominal: &'a Plant<T>) -> &'a Plant<T> {
        match &self.loaded {
            Some(loaded) if self.payload_on(t) => loaded,
            _ => nominal,
        }
    }

    /// What the drives deliver of `tau` at `t`: `tau`, or clipped to the lowered limits.
    #[inline(always)]
    pub fn limit(&self, t: T, tau: &Wheels<T>) -> Wheels<T> {
        match &self.spec.torque_limit {
            Some(f) if f.window.contains(t) => f.limits.apply(tau).0,
            _ => *tau,
        }
    }

    /// [`Faults::limit`] of each lane's torques (the limits are shared).
    #[inline(always)]
    pub fn limit_lanes<L: Lane<Scalar = T>>(&self, t: T, plants: &PerLane<'_, T>, tau: &Wheels<L>) -> Wheels<L> {
        match &self.spec.torque_limit {
            Some(_) => plants.map_wheels(tau, |_, tau| self.limit(t, tau)),
            None => *tau,
        }
    }

    /// The faults acting on the robot and the task at `t` (the sensors' and
    /// the timing's are added by the loop).
    pub fn world_flags(&self, t: T, plant: &Plant<T>) -> FaultFlags {
        let s = &self.spec;
        let on = |w: Option<&Window<T>>| w.is_some_and(|w| w.contains(t));
        FaultFlags::wheel(plant, t)
            .with(FaultFlags::TORQUE_LIMIT, on(s.torque_limit.as_ref().map(|f| &f.window)))
            .with(FaultFlags::PAYLOAD, on(s.payload.as_ref().map(|f| &f.window)))
            .with(FaultFlags::PULSE, on(s.pulse.as_ref().map(|f| &f.window)))
            .with(FaultFlags::REFERENCE_JUMP, on(s.reference_jump.as_ref().map(|f| &f.window)))
            .with(FaultFlags::JITTER, on(s.jitter.as_ref().map(|f| &f.window)))
    }

    /// `reference` with the jump added.
    pub fn reference<'a, R>(&'a self, reference: &'a R) -> Jumped<'a, T, R> {
        Jumped { inner: reference, jump: self.spec.reference_jump }
    }

    /// `disturbance` with the pulse added.
    pub fn disturbance<'a, D>(&'a self, disturbance: &'a D) -> Pulsed<'a, T, D> {
        Pulsed { inner: disturbance, pulse: self.spec.pulse }
    }

    /// Whether the random pose dropout fires at period `k`, on each lane.
    #[inline(always)]
    pub(crate) fn dropout_lanes<L: Lane<Scalar = T>>(&self, like: L, seeds: &[u64], k: usize, t: T) -> L::Mask {
        self.fires(like, seeds, self.spec.dropout.as_ref(), stream::DROPOUT, k, t)
    }

    /// The lanes whose position carries a spike at period `k`, and the
    /// spike of each lane; `None` when no lane's fires. The directions are
    /// the scalar functions' lane by lane (exact on every lane).
    #[inline(always)]
    pub(crate) fn outlier_lanes<L: Lane<Scalar = T>>(
        &self,
        like: L,
        seeds: &[u64],
        k: usize,
        t: T,
    ) -> Option<(L::Mask, [L; 2])> {
        let o = self.spec.outliers.as_ref()?;
        let fired = self.fires(like, seeds, Some(&o.events), stream::OUTLIER, k, t);
        if !fired.any() {
            return None;
        }
        // (sin, cos) of each lane's uniform angle.
        let mut each = [(T::zero(), T::zero()); crate::batch::MAX_WIDTH];
        let n = seeds.len().min(each.len());
        for (sc, &seed) in each.iter_mut().zip(seeds) {
            *sc = T::lit(core::f64::consts::TAU * unit(seed, stream::OUTLIER_DIRECTION, k as u64)).sin_cos_fast();
        }
        Some((fired, [gather(like, n, |r| o.size * each[r].1), gather(like, n, |r| o.size * each[r].0)]))
    }
}

/// The plant with a payload on: `m + mass`, `Iv + inertia`, the same wheels
/// and the same failing wheel.
fn loaded_plant<T: Real>(plant: &Plant<T>, payload: &Payload<T>) -> Result<Plant<T>, Error> {
    let p = plant.params();
    let loaded = PlantParams { m: p.m + payload.mass, iv: p.iv + payload.inertia, ..*p };
    for (field, x) in [("faults.payload_mass", loaded.m), ("faults.payload_inertia", loaded.iv)] {
        let v = x.to_f64_lossless();
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::OutOfRange {
                field,
                index: None,
                value: v,
                allowed: "a total (plant value + payload) > 0",
            });
        }
    }
    let out = Plant::with_layout(loaded, &Layout::Custom(*plant.geometry()), ParamGroup::Plant)?;
    match plant.fault() {
        Some(f) => out.with_fault(*f),
        None => Ok(out),
    }
}

/// A reference with a [`ReferenceJump`] added to its pose.
#[derive(Debug, Clone, Copy)]
pub struct Jumped<'a, T, R> {
    inner: &'a R,
    jump: Option<ReferenceJump<T>>,
}

impl<T: Real, R: Trajectory<T>> Trajectory<T> for Jumped<'_, T, R> {
    #[inline(always)]
    fn eval(&self, t: T) -> RefPoint<T> {
        let mut r = self.inner.eval(t);
        if let Some(j) = &self.jump {
            if j.window.contains(t) {
                for i in 0..3 {
                    r.q[i] = r.q[i] + j.q[i];
                }
            }
        }
        r
    }
}

/// A disturbance with a [`Pulse`] added.
#[derive(Debug, Clone, Copy)]
pub struct Pulsed<'a, T, D> {
    inner: &'a D,
    pulse: Option<Pulse<T>>,
}

impl<T: Real, D: Disturbance<T>> Disturbance<T> for Pulsed<'_, T, D> {
    #[inline(always)]
    fn eval(&self, t: T) -> Vec3<T> {
        let mut d = self.inner.eval(t);
        if let Some(p) = &self.pulse {
            if p.window.contains(t) {
                for i in 0..3 {
                    d[i] = d[i] + p.d[i];
                }
            }
        }
        d
    }
}

/// Zero wheel torques.
pub(crate) fn no_torque<T: Real>() -> Wheels<T> {
    [T::zero(); MAX_WHEELS]
}
