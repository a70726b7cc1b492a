//! The measurement front end: what cleans the measurements before the law
//! reads them (off by default; see the project's `docs/frontend.md`).
//!
//! Two blocks, each in its own module and each optional:
//!
//! - [`Gate`] ([`gate`]): a measured pose far from the one-step prediction
//!   of the nominal model (an outlier), or repeated while the model says
//!   the robot moved (a stuck sensor), is replaced by the prediction, at
//!   most `K` periods in a row.
//! - [`Observer`] ([`encoder`]): the body velocity from quantised wheel
//!   angles by a model-based observer per wheel, instead of the counts over
//!   one period.
//!
//! [`FrontEnd`] is fixed after construction; what evolves lives in a
//! [`FrontEndState`]. [`FrontEnd::step`] returns the cleaned measurement
//! with a [`FrontEndReport`]; [`FrontEndCounts`] sums the reports of a run.

pub mod encoder;
pub mod gate;

pub use encoder::{Observer, ObserverState};
pub use gate::{Gate, GateState, Verdict};

use crate::error::Error;
use crate::linalg::{all_finite, Vec3};
use crate::plant::Plant;
use crate::real::Real;
use crate::reference::SinusoidDisturbance;
use crate::sim::rk4_step;
use crate::wheels::Wheels;

/// Which blocks of the front end are on, with their parameters. The
/// default (both off) hands the measurements on unchanged.
///
/// Keys (`serde`, in `[controller]`): `frontend_gate` (`true` or `false`),
/// `frontend_gate_bound`, `frontend_gate_periods`, `frontend_observer`
/// (`true` or `false`), `frontend_observer_bandwidth`; each has a default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontEndParams<T> {
    /// The outlier gate, if on.
    pub gate: Option<Gate<T>>,
    /// The velocity observer on wheel angles, if on.
    pub observer: Option<Observer<T>>,
}

impl<T: Real> FrontEndParams<T> {
    /// Both blocks off (the paper's controller reads its sensors as they are).
    pub fn off() -> Self {
        FrontEndParams { gate: None, observer: None }
    }

    /// The same parameters in another float type.
    pub fn cast<U: Real>(&self) -> FrontEndParams<U> {
        FrontEndParams { gate: self.gate.map(|g| g.cast()), observer: self.observer.map(|o| o.cast()) }
    }
}

/// The front end, validated, fixed after construction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontEnd<T> {
    params: FrontEndParams<T>,
}

/// What the front end carries from one period to the next.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontEndState<T> {
    /// The gate's.
    pub gate: GateState<T>,
    /// The observer's.
    pub observer: ObserverState<T>,
    /// The cleaned pose and velocity of the last period (the prediction's start).
    pub last: Option<(Vec3<T>, Vec3<T>)>,
}

impl<T: Real> FrontEndState<T> {
    /// The state at the start of a run.
    pub fn new() -> Self {
        Self::default()
    }
}

/// What the front end did to one period's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontEndReport<T> {
    /// The pose was replaced by the prediction.
    pub gated: bool,
    /// The pose failed the gate but was accepted after `K` replaced periods.
    pub accepted_after_k: bool,
    /// Poses replaced in a row, this one included.
    pub run: u32,
    /// The velocity came from the observer on wheel angles.
    pub estimated: bool,
    /// An input (pose, velocity or wheel angle) was not finite.
    pub invalid: bool,
    /// The pose innovation `q_meas - q_pred` (G1), m, m, rad (zero without the gate).
    pub innovation: Vec3<T>,
}

/// The reports of a run, summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrontEndCounts {
    /// Periods whose pose was replaced by the prediction.
    pub gated: usize,
    /// The longest run of replaced periods.
    pub longest_run: u32,
    /// Poses accepted after `K` replaced periods.
    pub accepted_after_k: usize,
    /// Periods with a non-finite input.
    pub invalid: usize,
}

impl FrontEndCounts {
    /// Adds one period's report.
    #[inline]
    pub fn record<T>(&mut self, r: &FrontEndReport<T>) {
        self.gated += usize::from(r.gated);
        self.longest_run = self.longest_run.max(r.run);
        self.accepted_after_k += usize::from(r.accepted_after_k);
        self.invalid += usize::from(r.invalid);
    }
}

/// One period's cleaned measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontEndOutput<T> {
    /// The pose for the law, m, m, rad.
    pub q: Vec3<T>,
    /// The body velocity for the law, m/s, m/s, rad/s.
    pub v: Vec3<T>,
    /// What was done.
    pub report: FrontEndReport<T>,
}

impl<T: Real> FrontEnd<T> {
    /// Validates the blocks that are on; the error names the field.
    pub fn new(params: FrontEndParams<T>) -> Result<Self, Error> {
        if let Some(g) = &params.gate {
            g.validate()?;
        }
        if let Some(o) = &params.observer {
            o.validate()?;
        }
        Ok(FrontEnd { params })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &FrontEndParams<T> {
        &self.params
    }

    /// Whether some block is on.
    pub fn is_on(&self) -> bool {
        self.params.gate.is_some() || self.params.observer.is_some()
    }

    /// One period: the measured pose `q` and body velocity `v`, the wheel
    /// angles `wheels` read this period (rad; `None` when the velocity was
    /// measured directly), the torque `tau` applied over the last period
    /// and the period `dt`; `model` is the controller's nominal model.
    ///
    /// The velocity first: the observer's estimate when it is on and wheel
    /// angles were read, else `v`. Then the pose through the gate, against
    /// the model integrated over `dt` (RK4, [`rk4_step`], no disturbance)
    /// from the last period's cleaned pose and velocity with `tau` held. A
    /// non-finite velocity is replaced by the predicted one when there is
    /// one (flagged [`FrontEndReport::invalid`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn step(
        &self,
        st: &mut FrontEndState<T>,
        model: &Plant<T>,
        q: &Vec3<T>,
        v: &Vec3<T>,
        wheels: Option<&Wheels<T>>,
        tau: &Wheels<T>,
        dt: T,
    ) -> FrontEndOutput<T> {
        let mut report = FrontEndReport::default();
        let v_start = st.last.map_or(*v, |(_, v_last)| v_last);
        let mut v_clean = match (&self.params.observer, wheels) {
            (Some(o), Some(y)) => {
                let (v_hat, invalid) = o.step(&mut st.observer, model, y, &v_start, tau, dt);
                report.estimated = true;
                report.invalid |= invalid;
                v_hat
            }
            _ => {
                st.observer.started = false; // the next reading starts it afresh
                *v
            }
        };
        let predicted = st.last.map(|(q_last, v_last)| {
            let (mut qp, mut vp) = (q_last, v_last);
            let none = SinusoidDisturbance::none();
            rk4_step(model, &none, T::zero(), dt, &mut qp, &mut vp, tau, &[T::zero(); 3]);
            (qp, vp)
        });
        if !all_finite(&v_clean) {
            report.invalid = true;
            if let Some((_, vp)) = predicted {
                v_clean = vp;
            }
        }
        let q_clean = match &self.params.gate {
            Some(g) => {
                let verdict = g.check(&mut st.gate, q, predicted.as_ref().map(|(qp, _)| qp));
                report.gated = verdict.gated;
                report.accepted_after_k = verdict.accepted_after_k;
                report.run = verdict.run;
                report.innovation = verdict.innovation;
                verdict.q
            }
            None => *q,
        };
        report.invalid |= !all_finite(q);
        st.last = (all_finite(&q_clean) && all_finite(&v_clean)).then_some((q_clean, v_clean));
        FrontEndOutput { q: q_clean, v: v_clean, report }
    }
}

#[cfg(feature = "serde")]
crate::keys::via_keys!(FrontEndParams, FrontEndKeys);

/// The keys of [`FrontEndParams`].
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct FrontEndKeys<T> {
    frontend_gate: Option<bool>,
    frontend_gate_bound: Option<Vec3<T>>,
    frontend_gate_periods: Option<u32>,
    frontend_observer: Option<bool>,
    frontend_observer_bandwidth: Option<T>,
}

#[cfg(feature = "serde")]
impl<T: Real> FrontEndKeys<T> {
    fn from_block(p: &FrontEndParams<T>) -> Self {
        let gate = p.gate.unwrap_or_else(Gate::default_on);
        let observer = p.observer.unwrap_or_else(Observer::default_on);
        FrontEndKeys {
            frontend_gate: Some(p.gate.is_some()),
            frontend_gate_bound: Some(gate.bound),
            frontend_gate_periods: Some(gate.periods),
            frontend_observer: Some(p.observer.is_some()),
            frontend_observer_bandwidth: Some(observer.bandwidth),
        }
    }

    fn into_block<E: serde::de::Error>(self) -> Result<FrontEndParams<T>, E> {
        let d = Gate::<T>::default_on();
        let gate = self.frontend_gate.unwrap_or(false).then(|| Gate {
            bound: self.frontend_gate_bound.unwrap_or(d.bound),
            periods: self.frontend_gate_periods.unwrap_or(d.periods),
        });
        let observer = self.frontend_observer.unwrap_or(false).then(|| Observer {
            bandwidth: self.frontend_observer_bandwidth.unwrap_or_else(|| Observer::default_on().bandwidth),
        });
        Ok(FrontEndParams { gate, observer })
    }
}

#[cfg(test)]
mod tests;
