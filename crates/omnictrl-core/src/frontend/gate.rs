//! Outlier gating of the measured pose against a one-step prediction.
//!
//! Each period the front end predicts the pose from the last cleaned
//! measurement with the controller's nominal model and the torque applied
//! over the period ([`super::FrontEnd::step`]). The gate compares the
//! measured pose with that prediction:
//!
//! ```text
//! nu      = q_meas - q_pred                                 (G1)
//! outside = |nu_i| > g_i on some axis i                      (G2)
//! stale   = q_meas == q_raw,prev (bit for bit), q_pred != q_meas   (G3)
//! ```
//!
//! A sample that is outside (a spike), stale (a sensor that repeats its
//! last value while the model says the robot moved: a stuck or a slower
//! sensor) or not finite is replaced by the prediction, at most `K` periods
//! in a row. Past that the sample is accepted: a pose that stays away from
//! the prediction for `K` periods is a real move (the robot relocalised,
//! was pushed, slipped), not an outlier.

use crate::error::{each3, positive, Error};
use crate::linalg::{all_finite, Vec3};
use crate::real::{cast, Real};

/// The gate's parameters (fixed after construction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate<T> {
    /// Largest innovation `|q_meas - q_pred|` a sample may have per axis
    /// (G2), m, m, rad.
    pub bound: Vec3<T>,
    /// Most periods in a row a sample is replaced by the prediction (`K >= 1`).
    pub periods: u32,
}

impl<T: Real> Gate<T> {
    /// The default bound, m, m, rad: far above one period's motion and the
    /// sensors' noise, far below the spikes that leave the barrier's set.
    pub const DEFAULT_BOUND: [f64; 3] = [0.05, 0.05, 0.05];
    /// The default `K`, periods (1 s at the paper's 1 kHz).
    pub const DEFAULT_PERIODS: u32 = 1000;

    /// The gate with the default bound and `K`.
    pub fn default_on() -> Self {
        Gate { bound: Self::DEFAULT_BOUND.map(T::lit), periods: Self::DEFAULT_PERIODS }
    }

    /// Checks `bound > 0` (`controller.frontend_gate_bound`) and `K >= 1`
    /// (`controller.frontend_gate_periods`).
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.frontend_gate_bound", &self.bound, positive)?;
        if self.periods == 0 {
            return Err(Error::OutOfRange {
                field: "controller.frontend_gate_periods",
                index: None,
                value: 0.0,
                allowed: ">= 1",
            });
        }
        Ok(())
    }

    /// The same gate in another float type.
    pub fn cast<U: Real>(&self) -> Gate<U> {
        Gate { bound: self.bound.map(cast), periods: self.periods }
    }
}

/// What the gate carries from one period to the next.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GateState<T> {
    /// The last finite raw sample (what (G3) compares with).
    raw: Option<Vec3<T>>,
    /// Samples replaced in a row up to the last period.
    run: u32,
}

/// The gate's decision on one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Verdict<T> {
    /// The pose to hand on: the sample, or the prediction.
    pub q: Vec3<T>,
    /// The innovation (G1) (zero without a prediction).
    pub innovation: Vec3<T>,
    /// The sample was replaced by the prediction.
    pub gated: bool,
    /// The sample failed the gate but was accepted: `K` periods in a row
    /// had been replaced already.
    pub accepted_after_k: bool,
    /// Samples replaced in a row, this one included.
    pub run: u32,
}

impl<T: Real> Gate<T> {
    /// The decision on `q_meas` given the prediction `q_pred` (none at the
    /// first sample, which is accepted). A non-finite sample is replaced
    /// like an outlier; accepted after `K`, it reaches the controller, which
    /// refuses it.
    #[inline]
    pub fn check(&self, st: &mut GateState<T>, q_meas: &Vec3<T>, q_pred: Option<&Vec3<T>>) -> Verdict<T> {
        let finite = all_finite(q_meas);
        let Some(pred) = q_pred else {
            st.run = 0;
            st.raw = finite.then_some(*q_meas);
            return Verdict { q: *q_meas, ..Verdict::default() };
        };
        let nu: Vec3<T> = core::array::from_fn(|i| q_meas[i] - pred[i]); // (G1)
        let outside = (0..3).any(|i| nu[i].abs() > self.bound[i]); // (G2)
        let stale = st.raw.is_some_and(|r| r == *q_meas) && *pred != *q_meas; // (G3)
        if finite {
            st.raw = Some(*q_meas);
        }
        let suspect = !finite || outside || stale;
        if suspect && st.run < self.periods {
            st.run += 1;
            return Verdict { q: *pred, innovation: nu, gated: true, accepted_after_k: false, run: st.run };
        }
        st.run = 0;
        Verdict { q: *q_meas, innovation: nu, gated: false, accepted_after_k: suspect, run: 0 }
    }
}
