//! The sensor faults: what the controller reads instead of the state.
//!
//! One period's measurement passes, in this order, through: the wheel
//! encoders (the velocity replaced by its estimate from quantised counts),
//! a bias, an outlier, a stuck sensor, a pose dropout and the transport
//! delay. Each stage acts only inside its window.

use super::{FaultFlags, Faults};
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

/// What the sensor faults carry from one period to the next. Start it with
/// [`FaultState::new`] for each run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultState<T> {
    /// The last `MAX_DELAY_PERIODS + 1` measurements, a ring.
    line: [(Vec3<T>, Vec3<T>); MAX_DELAY_PERIODS + 1],
    /// Measurements written to the ring.
    written: usize,
    /// The pose delivered last period (what a dropout holds).
    held_pose: Option<Vec3<T>>,
    /// The stuck sensor's frozen values.
    frozen: Option<(Vec3<T>, Vec3<T>)>,
    /// Wheel angles, rad, integrated from the true wheel speeds (trapezoid rule).
    angle: Wheels<T>,
    /// The wheel speeds of the last period, rad/s.
    speed: Wheels<T>,
}

impl<T: Real> Default for FaultState<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> FaultState<T> {
    /// The state at the start of a run.
    pub fn new() -> Self {
        let z = [T::zero(); 3];
        FaultState {
            line: [(z, z); MAX_DELAY_PERIODS + 1],
            written: 0,
            held_pose: None,
            frozen: None,
            angle: [T::zero(); MAX_WHEELS],
            speed: [T::zero(); MAX_WHEELS],
        }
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
    /// sensor faults that acted.
    #[allow(clippy::too_many_arguments)]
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
        let s = self.spec();
        let (mut q, mut v) = (*q_read, *v_read);
        let mut flags = FaultFlags::default();
        if let Some(e) = &s.encoders {
            let n = plant.n_wheels();
            let w = plant.wheel_speeds(v_true);
            let before = st.angle;
            if k > 0 {
                for i in 0..n {
                    st.angle[i] = st.angle[i] + T::lit(0.5) * dt * (st.speed[i] + w[i]);
                    // trapezoid
                }
            }
            st.speed = w;
            if k > 0 && e.window.contains(t) {
                let c = e.counts_per_rev;
                let mut w_hat = [T::zero(); MAX_WHEELS];
                for i in 0..n {
                    let ticks = count(st.angle[i], c) - count(before[i], c);
                    w_hat[i] = ticks * T::TAU() / (c * dt); // counts over one period
                }
                v = plant.body_velocity(&w_hat);
                flags = flags.with(FaultFlags::ENCODERS, true);
            }
        }
        if let Some(b) = &s.bias {
            if b.window.contains(t) {
                for i in 0..3 {
                    q[i] = q[i] + b.q[i];
                    v[i] = v[i] + b.v[i];
                }
                flags = flags.with(FaultFlags::BIAS, true);
            }
        }
        if let Some(spike) = self.outlier(k, t) {
            q[0] = q[0] + spike[0];
            q[1] = q[1] + spike[1];
            flags = flags.with(FaultFlags::OUTLIER, true);
        }
        if let Some(f) = &s.stuck {
            if f.window.contains(t) {
                let (fq, fv) = *st.frozen.get_or_insert((q, v));
                if matches!(f.sensor, super::StuckSensor::Pose | super::StuckSensor::Both) {
                    q = fq;
                }
                if matches!(f.sensor, super::StuckSensor::Velocity | super::StuckSensor::Both) {
                    v = fv;
                }
                flags = flags.with(FaultFlags::STUCK, true);
            } else {
                st.frozen = None;
            }
        }
        if self.dropout(k, t) {
            if let Some(held) = st.held_pose {
                q = held;
                flags = flags.with(FaultFlags::DROPOUT, true);
            }
        }
        st.held_pose = Some(q);
        if let Some(d) = &s.delay {
            let len = MAX_DELAY_PERIODS + 1;
            st.line[st.written % len] = (q, v);
            st.written += 1;
            if d.window.contains(t) {
                let newest = st.written - 1;
                let (dq, dv) = st.line[newest.saturating_sub(d.periods) % len];
                (q, v) = (dq, dv);
                flags = flags.with(FaultFlags::DELAY, true);
            }
        }
        (q, v, flags)
    }
}
