//! The nominal closed loop a fuzzed step deviates from: the paper's
//! reference, tracked by a plant integrated (forward Euler) with the torques
//! the controller returns, so that a run of nominal frames is a real
//! control loop and a fuzzed field is one bad value inside it.

use crate::values::Nominal;
use omnictrl_core::reference::{Sinusoid, Trajectory};
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{Layout, ParamGroup, Plant, PlantParams, Real};

/// The paper's initial pose and body velocity.
pub const Q0: [f64; 3] = [0.4, -0.4, 0.3];
/// See [`Q0`].
pub const V0: [f64; 3] = [0.1, 0.1, 0.1];
/// The paper's period, s.
pub const DT: f64 = 1e-3;

/// A plant following the controller's torques.
pub struct Driver {
    plant: Plant<f64>,
    reference: Sinusoid<f64>,
    q: [f64; 3],
    v: [f64; 3],
    t: f64,
}

impl Driver {
    /// The paper's plant on the robot `layout`, at the paper's initial state.
    pub fn new(layout: &Layout<f64>) -> Self {
        match Self::try_new(layout) {
            Some(d) => d,
            None => panic!("the driver's plant on {layout:?} was refused"),
        }
    }

    /// [`Driver::new`], or `None` if the paper's plant cannot have this layout.
    pub fn try_new(layout: &Layout<f64>) -> Option<Self> {
        let plant = Plant::with_layout(PlantParams::paper(), layout, ParamGroup::Plant).ok()?;
        Some(Driver { plant, reference: Sinusoid::paper(), q: Q0, v: V0, t: 0.0 })
    }

    /// Where the loop is now.
    pub fn nominal(&self) -> Nominal {
        Nominal { t: self.t, q: self.q, v: self.v, r: self.reference.eval(self.t), dt: DT }
    }

    /// One period with the torques `tau` (any float type); back to the start
    /// if the plant left the finite numbers.
    pub fn advance<T: Real>(&mut self, tau: &[T; MAX_WHEELS]) {
        let tau: [f64; MAX_WHEELS] = core::array::from_fn(|i| tau[i].to_f64_lossless());
        let (dq, dv) = self.plant.derivative(&self.q, &self.v, &tau, &[0.0; 3]);
        for i in 0..3 {
            self.q[i] += DT * dq[i];
            self.v[i] += DT * dv[i];
        }
        self.t += DT;
        if !self.q.iter().chain(&self.v).all(|x| x.is_finite()) {
            (self.q, self.v) = (Q0, V0);
        }
    }
}
