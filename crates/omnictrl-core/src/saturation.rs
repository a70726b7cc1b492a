//! Actuator saturation, eq. (6) (lower branch corrected to `tau_min`).

use crate::error::{finite, Error};
use crate::lanes::{gather_n, Lane};
use crate::real::{cast, Real};
use crate::wheels::{Wheels, MAX_WHEELS};

/// Per-wheel torque limits, N m (keys `tau_min`, `tau_max`: one value per
/// wheel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation<T> {
    /// Lower limits `tau_min_i` (zero past the wheel count).
    pub min: Wheels<T>,
    /// Upper limits `tau_max_i` (zero past the wheel count).
    pub max: Wheels<T>,
    /// The number of wheels the limits are given for.
    pub wheels: usize,
}

impl<T: Real> Saturation<T> {
    /// The paper's limits, ±300 N m on each of three wheels.
    pub fn paper() -> Self {
        Self::uniform(3, T::lit(-300.0), T::lit(300.0))
    }

    /// The same limits `[min, max]` on each of `wheels` wheels.
    pub fn uniform(wheels: usize, min: T, max: T) -> Self {
        let n = wheels.min(MAX_WHEELS);
        let mut s = Saturation { min: [T::zero(); MAX_WHEELS], max: [T::zero(); MAX_WHEELS], wheels: n };
        s.min[..n].fill(min);
        s.max[..n].fill(max);
        s
    }

    /// Limits from per-wheel lists (the first three wheels' of a
    /// three-wheeled robot, say); `min` and `max` have the same length.
    pub fn from_slices(min: &[T], max: &[T]) -> Self {
        let n = min.len().min(max.len()).min(MAX_WHEELS);
        let mut s = Saturation { min: [T::zero(); MAX_WHEELS], max: [T::zero(); MAX_WHEELS], wheels: n };
        s.min[..n].copy_from_slice(&min[..n]);
        s.max[..n].copy_from_slice(&max[..n]);
        s
    }

    /// Checks one pair of finite limits with `min <= max` per wheel, for a
    /// robot of `n` wheels; errors name `controller.tau_min` or
    /// `controller.tau_max`.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        if self.wheels != n {
            return Err(Error::WrongCount {
                field: "controller.tau_min",
                given: self.wheels,
                items: "limits",
                per: "the robot's wheels",
                expected: n,
            });
        }
        for i in 0..n {
            finite("controller.tau_min", Some(i), self.min[i].to_f64_lossless())?;
            finite("controller.tau_max", Some(i), self.max[i].to_f64_lossless())?;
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

    /// The same limits in another float type.
    pub fn cast<U: Real>(&self) -> Saturation<U> {
        Saturation { min: self.min.map(cast), max: self.max.map(cast), wheels: self.wheels }
    }
}

impl<L: Lane> Saturation<L> {
    /// The limits of the runs `blocks`, one lane each (the lanes past them
    /// repeat the last); the wheel count is the first run's (the batch
    /// checks that it is shared).
    pub fn gather(like: L, blocks: &[&Saturation<L::Scalar>]) -> Self {
        let n = blocks.len();
        Saturation {
            min: gather_n(like, n, |r| blocks[r].min),
            max: gather_n(like, n, |r| blocks[r].max),
            wheels: blocks[0].wheels,
        }
    }

    /// `sat(tau_i) = clamp(tau_i, tau_min_i, tau_max_i)` (6); returns the
    /// saturated torque and which wheels were clamped. A non-finite command
    /// (which the controller never produces) maps to 0 clamped into the limits.
    #[inline(always)]
    pub fn apply(&self, tau: &Wheels<L>) -> (Wheels<L>, [L::Mask; MAX_WHEELS]) {
        let zero = tau[0].lit(0.0);
        let mut out = [zero; MAX_WHEELS];
        let mut hit = [zero.mask(false); MAX_WHEELS];
        for i in 0..self.wheels.min(MAX_WHEELS) {
            (out[i], hit[i]) = clamp(tau[i], self.min[i], self.max[i]); // (6)
        }
        (out, hit)
    }
}

/// `sat(t) = clamp(t, lo, hi)` of one wheel (6) and whether it was clamped;
/// a non-finite `t` maps to 0 clamped into the limits.
#[inline(always)]
pub fn clamp<L: Lane>(t: L, lo: L, hi: L) -> (L, L::Mask) {
    let t = L::select(t.is_finite(), t, t.lit(0.0));
    let above = t.gt(hi);
    let below = t.lt(lo);
    // (6): tau_max above it, tau_min below it (the paper prints -tau_min), tau between.
    (L::select(above, hi, L::select(below, lo, t)), above | below)
}

#[cfg(feature = "serde")]
mod keys {
    use super::Saturation;
    use crate::keys::Rows;
    use crate::real::Real;
    use crate::wheels::MAX_WHEELS;

    /// The keys of [`Saturation`]: one limit per wheel.
    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(bound(serialize = "T: Real + serde::Serialize", deserialize = "T: Real + serde::Deserialize<'de>"))]
    struct SaturationKeys<T> {
        tau_min: Rows<T, MAX_WHEELS>,
        tau_max: Rows<T, MAX_WHEELS>,
    }

    impl<T: Real> SaturationKeys<T> {
        fn from_block(s: &Saturation<T>) -> Self {
            SaturationKeys {
                tau_min: Rows { rows: s.min, len: s.wheels },
                tau_max: Rows { rows: s.max, len: s.wheels },
            }
        }

        fn into_block<E: serde::de::Error>(self) -> Result<Saturation<T>, E> {
            let (lo, hi) = (self.tau_min, self.tau_max);
            if lo.len > MAX_WHEELS {
                return Err(E::invalid_length(lo.len, &"at most 8 limits (one per wheel)"));
            }
            if hi.len != lo.len {
                return Err(E::invalid_length(hi.len, &"as many limits in tau_max as in tau_min"));
            }
            Ok(Saturation { min: lo.rows, max: hi.rows, wheels: lo.len })
        }
    }

    crate::keys::via_keys!(Saturation, SaturationKeys);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_per_wheel() {
        let s = Saturation::from_slices(&[-1.0, -2.0, 0.5], &[1.0, 2.0, 3.0]);
        let (t, hit) = s.apply(&crate::wheels::from3(&[1.5, -2.5, 0.0]));
        assert_eq!(crate::wheels::first3(&t), [1.0, -2.0, 0.5]);
        assert_eq!(crate::wheels::first3(&hit), [true, true, true]);
        let (t, hit) = s.apply(&crate::wheels::from3(&[0.2, 1.0, 1.0]));
        assert_eq!(crate::wheels::first3(&t), [0.2, 1.0, 1.0]);
        assert_eq!(hit, [false; MAX_WHEELS]);
    }

    #[test]
    fn non_finite_is_bounded() {
        let s = Saturation::uniform(4, -1.0f32, 1.0);
        let (t, _) = s.apply(&[f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(t, [0.0; MAX_WHEELS]);
        assert!(s.validate(4).is_ok());
        assert_eq!(s.validate(3).unwrap_err().field(), "controller.tau_min");
    }
}
