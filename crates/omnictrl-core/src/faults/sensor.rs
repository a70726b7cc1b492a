//! The sensor faults: what the controller reads instead of the state.
//!
//! One period's measurement passes, in this order, through: the wheel
//! encoders (the velocity replaced by its estimate from quantised counts),
//! a bias, an outlier, a stuck sensor, a pose dropout and the transport
//! delay. Each stage acts only inside its window.
//!
//! The stages are written once over lanes ([`Faults::measure_lanes`]): the
//! scalar loop runs them one lane wide ([`Faults::measure`]), the batch
//! simulator on a chunk of runs that share the schedule, each lane with its
//! own plant, draws and held values.

use super::lanes::PerLane;
use super::{FaultFlags, Faults};
use crate::lanes::{select_n, Lane, LaneMask, V3};
use crate::linalg::Vec3;
use crate::plant::Plant;
use crate::real::Real;
use crate::wheels::{Wheels, MAX_WHEELS};

/// The longest measurement delay, controller periods (the delay line's length).
pub const MAX_DELAY_PERIODS: usize = 64;

/// Which sensor is stuck.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum StuckSensor {
    /// The pose.
    Pose,
    /// The body velocity.
    Velocity,
    /// Both.
    Both,
}

/// What the sensor faults carry from one period to the next, one run per
/// lane of `L` (the scalar loop's one lane wide, `L = T`). The runs of a
/// chunk share the faults' schedule, so what is kept, and when, is the same
/// for every lane; only the values differ. Start it with [`FaultState::new`]
/// for a run, [`FaultState::on`] for a chunk of runs.
#[derive(Debug, Clone, Copy)]
pub struct FaultState<L: Lane> {
    /// The last `MAX_DELAY_PERIODS + 1` measurements, a ring.
    line: [(V3<L>, V3<L>); MAX_DELAY_PERIODS + 1],
    /// Measurements written to the ring.
    written: usize,
    /// The pose delivered last period (what a dropout holds).
    held_pose: Option<V3<L>>,
    /// The stuck sensor's frozen values.
    frozen: Option<(V3<L>, V3<L>)>,
    /// Wheel angles, rad, integrated from the true wheel speeds (trapezoid rule).
    angle: Wheels<L>,
    /// The wheel speeds of the last period, rad/s.
    speed: Wheels<L>,
    /// The wheel angles the encoders read this period (the centre of each
    /// count cell, rad), when their fault acted.
    reading: Option<Wheels<L>>,
}

impl<L: Lane> FaultState<L> {
    /// The state at the start of a chunk of runs, on the lanes of `like`.
    pub fn on(like: L) -> Self {
        let z = [like.lit(0.0); 3];
        FaultState {
            line: [(z, z); MAX_DELAY_PERIODS + 1],
            written: 0,
            held_pose: None,
            frozen: None,
            angle: [like.lit(0.0); MAX_WHEELS],
            speed: [like.lit(0.0); MAX_WHEELS],
            reading: None,
        }
    }

    /// The wheel angles the encoders read this period, rad (the centre of
    /// each count cell: `(count + 1/2) 2 pi / cpr`), when their fault acted;
    /// what a measurement front end estimates the velocity from.
    pub fn encoder_reading(&self) -> Option<&Wheels<L>> {
        self.reading.as_ref()
    }
}

impl<T: Real> Default for FaultState<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> FaultState<T> {
    /// The state at the start of a run.
    pub fn new() -> Self {
        Self::on(T::zero())
    }
}

/// The sensor faults that acted on a period: the bits every lane shares
/// (their windows) and, per lane, the random ones.
#[derive(Debug, Clone, Copy)]
pub struct Sensed<M> {
    /// [`FaultFlags::ENCODERS`], [`FaultFlags::BIAS`], [`FaultFlags::STUCK`], [`FaultFlags::DELAY`].
    pub shared: FaultFlags,
    /// Lanes whose pose was held ([`FaultFlags::DROPOUT`]).
    pub dropout: M,
    /// Lanes whose position carried a spike ([`FaultFlags::OUTLIER`]).
    pub outlier: M,
}

impl Sensed<bool> {
    /// The flags of one lane.
    #[inline(always)]
    pub fn flags(self) -> FaultFlags {
        self.shared.with(FaultFlags::DROPOUT, self.dropout).with(FaultFlags::OUTLIER, self.outlier)
    }
}

/// `floor(angle * cpr / 2 pi)`: the count of an encoder of `cpr` counts per revolution.
#[inline(always)]
fn count<T: Real>(angle: T, cpr: T) -> T {
    (angle * cpr / T::TAU()).floor()
}

impl<T: Real> Faults<T> {
    /// What the controller reads at period `k` (time `t`, period `dt`):
    /// `q_read`, `v_read` (the state plus noise) through the sensor faults.
    /// `v_true` drives the wheel encoders. Returns the measurement and the
    /// sensor faults that acted. [`Faults::measure_lanes`] one lane wide.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn measure(
        &self,
        st: &mut FaultState<T>,
        plant: &Plant<T>,
        k: usize,
        t: T,
        dt: T,
        v_true: &Vec3<T>,
        q_read: &Vec3<T>,
        v_read: &Vec3<T>,
    ) -> (Vec3<T>, Vec3<T>, FaultFlags) {
        let plants = PerLane(core::slice::from_ref(&plant));
        let (q, v, sensed) = self.measure_lanes(st, &plants, self.seeds(), k, t, dt, v_true, q_read, v_read);
        (q, v, sensed.flags())
    }

    /// [`Faults::measure`] of a chunk of runs, one per lane of `L`, that
    /// share these faults' schedule: lane `i` is run `i` of `plants`, its
    /// random faults drawn with `seeds[i]` (the lanes past either repeat the
    /// last).
    #[allow(clippy::too_many_arguments)]
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn measure_lanes<L: Lane<Scalar = T>>(
        &self,
        st: &mut FaultState<L>,
        plants: &PerLane<'_, T>,
        seeds: &[u64],
        k: usize,
        t: T,
        dt: T,
        v_true: &V3<L>,
        q_read: &V3<L>,
        v_read: &V3<L>,
    ) -> (V3<L>, V3<L>, Sensed<L::Mask>) {
        let s = self.spec();
        let like = q_read[0];
        let (mut q, mut v) = (*q_read, *v_read);
        let mut sensed = Sensed { shared: FaultFlags::default(), dropout: like.mask(false), outlier: like.mask(false) };
        st.reading = None;
        if let Some(e) = &s.encoders {
            let n = plants.n_wheels();
            let w = plants.wheel_speeds(v_true);
            let before = st.angle;
            if k > 0 {
                let half_dt = like.splat(T::lit(0.5) * dt);
                for i in 0..n {
                    st.angle[i] = st.angle[i] + half_dt * (st.speed[i] + w[i]); // trapezoid
                }
            }
            st.speed = w;
            if k > 0 && e.window.contains(t) {
                let c = e.counts_per_rev;
                let (tau, per_period) = (like.splat(T::TAU()), like.splat(c * dt));
                let mut w_hat = [like.lit(0.0); MAX_WHEELS];
                let mut reading = [like.lit(0.0); MAX_WHEELS];
                let cell = like.splat(T::TAU() / c);
                for i in 0..n {
                    // The counts, lane by lane (floor is a scalar operation).
                    let now = like.from_fn(|l| count(st.angle[i].lane(l), c));
                    let ticks = now - like.from_fn(|l| count(before[i].lane(l), c));
                    w_hat[i] = ticks * tau / per_period; // counts over one period
                    reading[i] = (now + like.lit(0.5)) * cell; // the count cell's centre
                }
                st.reading = Some(reading);
                v = plants.body_velocity(&w_hat);
                sensed.shared = sensed.shared.with(FaultFlags::ENCODERS, true);
            }
        }
        if let Some(b) = &s.bias {
            if b.window.contains(t) {
                for i in 0..3 {
                    q[i] = q[i] + like.splat(b.q[i]);
                    v[i] = v[i] + like.splat(b.v[i]);
                }
                sensed.shared = sensed.shared.with(FaultFlags::BIAS, true);
            }
        }
        if let Some((fired, spike)) = self.outlier_lanes(like, seeds, k, t) {
            q[0] = L::select(fired, q[0] + spike[0], q[0]);
            q[1] = L::select(fired, q[1] + spike[1], q[1]);
            sensed.outlier = fired;
        }
        if let Some(f) = &s.stuck {
            if f.window.contains(t) {
                let (fq, fv) = *st.frozen.get_or_insert((q, v));
                if matches!(f.sensor, StuckSensor::Pose | StuckSensor::Both) {
                    q = fq;
                }
                if matches!(f.sensor, StuckSensor::Velocity | StuckSensor::Both) {
                    v = fv;
                }
                sensed.shared = sensed.shared.with(FaultFlags::STUCK, true);
            } else {
                st.frozen = None;
            }
        }
        if let Some(held) = &st.held_pose {
            let dropped = self.dropout_lanes(like, seeds, k, t);
            if dropped.any() {
                q = select_n(dropped, held, &q);
                sensed.dropout = dropped;
            }
        }
        st.held_pose = Some(q);
        if let Some(d) = &s.delay {
            let len = MAX_DELAY_PERIODS + 1;
            st.line[st.written % len] = (q, v);
            st.written += 1;
            if d.window.contains(t) {
                let newest = st.written - 1;
                (q, v) = st.line[newest.saturating_sub(d.periods) % len];
                sensed.shared = sensed.shared.with(FaultFlags::DELAY, true);
            }
        }
        (q, v, sensed)
    }
}
