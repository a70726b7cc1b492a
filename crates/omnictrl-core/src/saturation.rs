//! Actuator saturation, eq. (6) (lower branch corrected to `tau_min`).

use crate::error::{each3, finite, Error};
use crate::linalg::cast3;
use crate::linalg::Vec3;
use crate::real::Real;

/// Per-wheel torque limits, N m (keys `tau_min`, `tau_max`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Saturation<T> {
    /// Lower limits `tau_min_i`.
    #[cfg_attr(feature = "serde", serde(rename = "tau_min"))]
    pub min: Vec3<T>,
    /// Upper limits `tau_max_i`.
    #[cfg_attr(feature = "serde", serde(rename = "tau_max"))]
    pub max: Vec3<T>,
}

impl<T: Real> Saturation<T> {
    /// The paper's limits, ±300 N m on every wheel.
    pub fn paper() -> Self {
        Saturation { min: [T::lit(-300.0); 3], max: [T::lit(300.0); 3] }
    }

    /// Checks finite limits with `min <= max` per wheel; errors name
    /// `controller.tau_min` or `controller.tau_max`.
    pub fn validate(&self) -> Result<(), Error> {
        each3("controller.tau_min", &self.min, finite)?;
        each3("controller.tau_max", &self.max, finite)?;
        for i in 0..3 {
            if self.min[i] > self.max[i] {
                return Err(Error::OutOfRange {
                    field: "controller.tau_min",
                    index: Some(i),
                    value: self.min[i].to_f64_lossless(),
                    allowed: "<= controller.tau_max of the same wheel",
                });
            }
        }
        Ok(())
    }

    /// `sat(tau_i) = clamp(tau_i, tau_min_i, tau_max_i)` (6); returns the
    /// saturated torque and which wheels were clamped. A non-finite command
    /// (which the controller never produces) maps to 0 clamped into the limits.
    #[inline(always)]
    pub fn apply(&self, tau: &Vec3<T>) -> (Vec3<T>, [bool; 3]) {
        let mut out = [T::zero(); 3];
        let mut hit = [false; 3];
        for i in 0..3 {
            let t = if tau[i].is_finite() { tau[i] } else { T::zero() };
            out[i] = if t > self.max[i] {
                hit[i] = true;
                self.max[i] // (6) tau > tau_max
            } else if t < self.min[i] {
                hit[i] = true;
                self.min[i] // (6) tau < tau_min (the paper prints -tau_min)
            } else {
                t // (6)
            };
        }
        (out, hit)
    }
}

impl<T: Real> Saturation<T> {
    /// The same limits in another float type.
    pub fn cast<U: Real>(&self) -> Saturation<U> {
        Saturation { min: cast3(&self.min), max: cast3(&self.max) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_per_wheel() {
        let s = Saturation { min: [-1.0, -2.0, 0.5], max: [1.0, 2.0, 3.0] };
        let (t, hit) = s.apply(&[1.5, -2.5, 0.0]);
        assert_eq!(t, [1.0, -2.0, 0.5]);
        assert_eq!(hit, [true, true, true]);
        let (t, hit) = s.apply(&[0.2, 1.0, 1.0]);
        assert_eq!(t, [0.2, 1.0, 1.0]);
        assert_eq!(hit, [false; 3]);
    }

    #[test]
    fn non_finite_is_bounded() {
        let s = Saturation { min: [-1.0f32; 3], max: [1.0; 3] };
        let (t, _) = s.apply(&[f32::NAN, f32::INFINITY, f32::NEG_INFINITY]);
        assert_eq!(t, [0.0; 3]);
    }
}
