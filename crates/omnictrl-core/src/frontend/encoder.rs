//! Wheel speeds from quantised wheel angles: a model-based observer per
//! wheel (an alpha-beta filter whose prediction carries the model's wheel
//! acceleration), then the body velocity by the wheel map's least-squares
//! inverse ([`Plant::body_velocity`]).
//!
//! With `phi` a wheel's angle estimate, `w` its speed estimate, `a` the
//! wheel acceleration the nominal model gives for the estimated velocity
//! and the torque applied over the period, and `y` the angle read (the
//! centre of the encoder's count cell):
//!
//! ```text
//! phi_p = phi + dt w + dt²/2 a                                     (O1)
//! w_p   = w + dt a                                                 (O2)
//! nu    = y - phi_p                                                (O3)
//! phi   = phi_p + l1 nu,    w = w_p + (l2 / dt) nu                 (O4)
//! p = exp(-omega_o dt),  l1 = 1 - p²,  l2 = (1 - p)²               (O5)
//! ```
//!
//! (O5) places both poles of the error dynamics at `p`: the discrete
//! critically damped observer of bandwidth `omega_o`. Quantisation (a
//! uniform error of one count cell) reaches the speed estimate filtered by
//! it; the model's acceleration removes the lag a plain filter of the same
//! bandwidth would have. An unmodelled acceleration `a_u` leaves a speed
//! error of `2 a_u / omega_o` in steady state.

use crate::error::{positive, Error};
use crate::linalg::Vec3;
use crate::plant::Plant;
use crate::real::{cast, Real};
use crate::wheels::{Wheels, MAX_WHEELS};

/// The observer's parameters (fixed after construction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer<T> {
    /// Bandwidth `omega_o` of (O5), rad/s.
    pub bandwidth: T,
}

impl<T: Real> Observer<T> {
    /// The default bandwidth, rad/s.
    pub const DEFAULT_BANDWIDTH: f64 = 50.0;

    /// The observer with the default bandwidth.
    pub fn default_on() -> Self {
        Observer { bandwidth: T::lit(Self::DEFAULT_BANDWIDTH) }
    }

    /// Checks `bandwidth > 0` (`controller.frontend_observer_bandwidth`).
    pub fn validate(&self) -> Result<(), Error> {
        positive("controller.frontend_observer_bandwidth", None, self.bandwidth.to_f64_lossless())
    }

    /// The same observer in another float type.
    pub fn cast<U: Real>(&self) -> Observer<U> {
        Observer { bandwidth: cast(self.bandwidth) }
    }

    /// The gains `(l1, l2)` of (O5) for the period `dt`.
    #[inline]
    pub fn gains(&self, dt: T) -> (T, T) {
        let p = (-self.bandwidth * dt).exp(); // (O5)
        (T::one() - p * p, (T::one() - p) * (T::one() - p)) // (O5)
    }
}

/// The observer's estimates, per wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverState<T> {
    /// Angle estimates `phi`, rad.
    pub angle: Wheels<T>,
    /// Speed estimates `w`, rad/s.
    pub speed: Wheels<T>,
    /// Whether the estimates started (from the first reading).
    pub started: bool,
}

impl<T: Real> Observer<T> {
    /// One period of (O1)–(O4) on the first `n` wheels with the wheel
    /// accelerations `accel` given: the readings `y` (rad) of this period.
    /// The first call starts the estimates at `y` and the speeds `w0`. A
    /// non-finite reading leaves its wheel on the prediction; returns
    /// whether one was.
    #[inline]
    pub fn advance(
        &self,
        st: &mut ObserverState<T>,
        n: usize,
        y: &Wheels<T>,
        w0: &Wheels<T>,
        accel: &Wheels<T>,
        dt: T,
    ) -> bool {
        let mut invalid = false;
        if !st.started {
            for i in 0..n.min(MAX_WHEELS) {
                let ok = y[i].is_finite() && w0[i].is_finite();
                invalid |= !ok;
                st.angle[i] = if ok { y[i] } else { T::zero() };
                st.speed[i] = if ok { w0[i] } else { T::zero() };
            }
            st.started = !invalid;
            return invalid;
        }
        let (l1, l2) = self.gains(dt);
        let half = T::lit(0.5);
        for i in 0..n.min(MAX_WHEELS) {
            let a = if accel[i].is_finite() { accel[i] } else { T::zero() };
            let phi_p = st.angle[i] + dt * st.speed[i] + half * dt * dt * a; // (O1)
            let w_p = st.speed[i] + dt * a; // (O2)
            let nu = y[i] - phi_p; // (O3)
            if nu.is_finite() {
                st.angle[i] = phi_p + l1 * nu; // (O4)
                st.speed[i] = w_p + l2 / dt * nu; // (O4)
            } else {
                invalid = true;
                (st.angle[i], st.speed[i]) = (phi_p, w_p);
            }
        }
        invalid
    }

    /// One period on the robot of `model`: the wheel accelerations of (O1)
    /// from the model at the estimated body velocity with the torque `tau`
    /// applied over the last period; the speeds start from the body
    /// velocity `v0`. Returns the body velocity estimate and whether a
    /// reading was not finite.
    #[inline]
    pub fn step(
        &self,
        st: &mut ObserverState<T>,
        model: &Plant<T>,
        y: &Wheels<T>,
        v0: &Vec3<T>,
        tau: &Wheels<T>,
        dt: T,
    ) -> (Vec3<T>, bool) {
        let v_hat = model.body_velocity(&st.speed);
        let accel = model.wheel_speeds(&model.acceleration(&v_hat, tau, &[T::zero(); 3])); // J V' (5)
        let invalid = self.advance(st, model.n_wheels(), y, &model.wheel_speeds(v0), &accel, dt);
        (model.body_velocity(&st.speed), invalid) // V = (J^T J)^-1 J^T w
    }
}
