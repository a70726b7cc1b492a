//! The auxiliary system that compensates actuator saturation, eq. (10):
//!
//! ```text
//! beta1' = -L1 beta1 + S(theta) beta2
//! beta2' = -L2 beta2 + B dtau
//! ```
//!
//! The paper defines `dtau` twice with opposite signs: eq. (7) says
//! `sat(tau) = tau - dtau`, so `dtau = tau - sat(tau)`; the derivation of
//! eq. (21) only holds with `dtau = sat(tau) - tau`. They behave very
//! differently under persistent saturation (eq. 21 winds up), so the
//! convention is a parameter; eq. (7) is the default.
//!
//! [`Compensation::Limited`] is a magnitude-limited variant that stays
//! bounded under persistent saturation: the saturation error is clipped
//! before it drives (10) and `beta2` is projected onto a box. It follows
//! the compensated-error idea of command-filtered backstepping (J. A.
//! Farrell, M. Polycarpou, M. Sharma, W. Dong, "Command filtered
//! backstepping", IEEE Trans. Automatic Control 54(6):1391–1395, 2009),
//! where the compensator must stay bounded for the tracking guarantee to
//! mean anything; the box bounds are Assumption 5 of the paper
//! (`|beta_i| < eta_i`) made true by construction instead of assumed.

use crate::error::{each3, positive, Error};
use crate::lanes::{gather_n, Lane};
use crate::linalg::cast3;
use crate::linalg::{rotate, Vec3};
use crate::real::{cast, Real};
use crate::wheels::{Wheels, MAX_WHEELS};

/// Which saturation error drives the auxiliary system.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Compensation<T> {
    /// `dtau = tau - sat(tau)`, eq. (7). The default.
    #[default]
    Eq7,
    /// `dtau = sat(tau) - tau`, the sign that makes eq. (21) hold.
    Eq21,
    /// `dtau = 0`: no compensation (beta decays from its initial value).
    Off,
    /// Eq. (7) with `|dtau_i| <= dtau_max_i` and `|beta2_i| <= beta2_max_i`.
    Limited {
        /// Per-wheel limit of the saturation error fed to (10), N m (zero
        /// past the wheels it is given for).
        dtau_max: Wheels<T>,
        /// Per-axis box for `beta2` (m/s, m/s, rad/s).
        beta2_max: Vec3<T>,
    },
}

impl<T: Real> Compensation<T> {
    /// Limits of [`Compensation::Limited`] when none are chosen:
    /// `|dtau_i| <= 0.1` N m on each of the paper's three wheels,
    /// `|beta2_i| <= 0.05` (m/s, m/s, rad/s).
    pub fn limited_default() -> Self {
        let mut dtau_max = [T::zero(); MAX_WHEELS];
        dtau_max[..3].fill(T::lit(0.1));
        Compensation::Limited { dtau_max, beta2_max: [T::lit(0.05); 3] }
    }
}

/// The saturation error per wheel for a convention (the first `n` wheels;
/// zero past them).
#[inline(always)]
pub fn delta_tau<L: Lane>(conv: Compensation<L>, tau: &Wheels<L>, sat: &Wheels<L>, n: usize) -> Wheels<L> {
    let zero = tau[0].lit(0.0);
    let mut d = [zero; MAX_WHEELS];
    for i in 0..n.min(MAX_WHEELS) {
        d[i] = match conv {
            Compensation::Eq7 => tau[i] - sat[i],  // (7)
            Compensation::Eq21 => sat[i] - tau[i], // (21)
            Compensation::Off => zero,
            Compensation::Limited { dtau_max, .. } => (tau[i] - sat[i]).max(-dtau_max[i]).min(dtau_max[i]), // (7), clipped
        };
    }
    d
}

/// The auxiliary system's parameters: its gains (diagonals of L1 and L2,
/// which (18) and (25) also use) and the saturation-error convention.
///
/// Keys (`serde`): `L1`, `L2`, `compensation` (`"eq7"`, `"eq21"`, `"off"`
/// or `"limited"`) and `dtau_max`, `beta2_max` (needed with `"limited"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Auxiliary<T> {
    /// Diagonal of `L1 > 0`, 1/s.
    pub l1: Vec3<T>,
    /// Diagonal of `L2 > 0`, 1/s.
    pub l2: Vec3<T>,
    /// Which saturation error drives (10).
    pub compensation: Compensation<T>,
}

#[cfg(feature = "serde")]
crate::keys::via_keys!(Auxiliary, AuxiliaryKeys);

/// The keys of [`Auxiliary`].
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound(serialize = "T: Real + serde::Serialize", deserialize = "T: Real + serde::Deserialize<'de>"))]
struct AuxiliaryKeys<T> {
    #[serde(rename = "L1")]
    l1: Vec3<T>,
    #[serde(rename = "L2")]
    l2: Vec3<T>,
    compensation: CompensationKind,
    dtau_max: Option<crate::keys::Rows<T, MAX_WHEELS>>,
    beta2_max: Option<Vec3<T>>,
}

/// The name of a [`Compensation`] in a scenario file.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum CompensationKind {
    Eq7,
    Eq21,
    Off,
    Limited,
}

#[cfg(feature = "serde")]
impl<T: Real> AuxiliaryKeys<T> {
    fn from_block(a: &Auxiliary<T>) -> Self {
        let (kind, limits) = match a.compensation {
            Compensation::Eq7 => (CompensationKind::Eq7, Compensation::limited_default()),
            Compensation::Eq21 => (CompensationKind::Eq21, Compensation::limited_default()),
            Compensation::Off => (CompensationKind::Off, Compensation::limited_default()),
            limited @ Compensation::Limited { .. } => (CompensationKind::Limited, limited),
        };
        let (dtau_max, beta2_max) = match limits {
            Compensation::Limited { dtau_max, beta2_max } => {
                let len = dtau_max.iter().rposition(|x| *x != T::zero()).map_or(0, |i| i + 1);
                (Some(crate::keys::Rows { rows: dtau_max, len }), Some(beta2_max))
            }
            _ => (None, None),
        };
        AuxiliaryKeys { l1: a.l1, l2: a.l2, compensation: kind, dtau_max, beta2_max }
    }

    fn into_block<E: serde::de::Error>(self) -> Result<Auxiliary<T>, E> {
        let compensation = match self.compensation {
            CompensationKind::Eq7 => Compensation::Eq7,
            CompensationKind::Eq21 => Compensation::Eq21,
            CompensationKind::Off => Compensation::Off,
            CompensationKind::Limited => Compensation::Limited {
                dtau_max: {
                    let rows = crate::keys::need(self.dtau_max, "dtau_max")?;
                    if rows.len > MAX_WHEELS {
                        return Err(E::invalid_length(rows.len, &"at most 8 limits (one per wheel)"));
                    }
                    rows.rows
                },
                beta2_max: crate::keys::need(self.beta2_max, "beta2_max")?,
            },
        };
        Ok(Auxiliary { l1: self.l1, l2: self.l2, compensation })
    }
}

/// The auxiliary states: `beta1` (pose units) and `beta2` (body-velocity units).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AuxState<T> {
    /// `beta1`, subtracted from the pose error in (11).
    pub beta1: Vec3<T>,
    /// `beta2`, subtracted from the velocity error in (12).
    pub beta2: Vec3<T>,
}

impl<T: Real> Auxiliary<T> {
    /// The paper's auxiliary system: `L1 = L2 = 20 I`, eq. (7).
    pub fn paper() -> Self {
        Auxiliary { l1: [T::lit(20.0); 3], l2: [T::lit(20.0); 3], compensation: Compensation::Eq7 }
    }

    /// Checks the gains (`controller.L1`, `controller.L2`) and the limits of
    /// [`Compensation::Limited`] (`controller.dtau_max`, one per wheel of a
    /// robot of `n` wheels, and `controller.beta2_max`).
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        each3("controller.L1", &self.l1, positive)?;
        each3("controller.L2", &self.l2, positive)?;
        if let Compensation::Limited { dtau_max, beta2_max } = self.compensation {
            for (i, x) in dtau_max.iter().enumerate().take(n) {
                positive("controller.dtau_max", Some(i), x.to_f64_lossless())?;
            }
            each3("controller.beta2_max", &beta2_max, positive)?;
        }
        Ok(())
    }
}

impl<L: Lane> Auxiliary<L> {
    /// The auxiliary systems of the runs `blocks`, one lane each (the lanes
    /// past them repeat the last); the convention is the first run's (the
    /// batch checks that it is shared).
    pub fn gather(like: L, blocks: &[&Auxiliary<L::Scalar>]) -> Self {
        let n = blocks.len();
        let compensation = match blocks[0].compensation {
            Compensation::Eq7 => Compensation::Eq7,
            Compensation::Eq21 => Compensation::Eq21,
            Compensation::Off => Compensation::Off,
            Compensation::Limited { .. } => {
                let limits = |r: usize| match blocks[r].compensation {
                    Compensation::Limited { dtau_max, beta2_max } => (dtau_max, beta2_max),
                    _ => ([<L::Scalar as Real>::lit(0.0); MAX_WHEELS], [<L::Scalar as Real>::lit(0.0); 3]),
                };
                Compensation::Limited {
                    dtau_max: gather_n(like, n, |r| limits(r).0),
                    beta2_max: gather_n(like, n, |r| limits(r).1),
                }
            }
        };
        Auxiliary { l1: gather_n(like, n, |r| blocks[r].l1), l2: gather_n(like, n, |r| blocks[r].l2), compensation }
    }

    /// The saturation error fed to (10) for the commanded `tau` and applied
    /// `sat` of `n` wheels.
    #[inline(always)]
    pub fn delta_tau(&self, tau: &Wheels<L>, sat: &Wheels<L>, n: usize) -> Wheels<L> {
        delta_tau(self.compensation, tau, sat, n)
    }

    /// Right-hand side of (10) at heading `(sin, cos)` of theta: `(beta1', beta2')`,
    /// for the body-frame input `bd = B dtau` the saturation error produces.
    #[inline(always)]
    pub fn derivatives(&self, s: &AuxState<L>, sin: L, cos: L, bd: &Vec3<L>) -> (Vec3<L>, Vec3<L>) {
        let sb2 = rotate(sin, cos, &s.beta2);
        let mut d1 = [sin; 3];
        let mut d2 = [sin; 3];
        for i in 0..3 {
            d1[i] = -self.l1[i] * s.beta1[i] + sb2[i]; // (10) beta1'
            d2[i] = -self.l2[i] * s.beta2[i] + bd[i]; // (10) beta2'
        }
        (d1, d2)
    }

    /// Forward-Euler update with derivatives evaluated at the step start,
    /// then the projection of [`Compensation::Limited`] (if selected).
    #[inline(always)]
    pub fn advance(&self, s: &mut AuxState<L>, d1: &Vec3<L>, d2: &Vec3<L>, dt: L) {
        for i in 0..3 {
            s.beta1[i] = s.beta1[i] + dt * d1[i];
            s.beta2[i] = s.beta2[i] + dt * d2[i];
        }
        if let Compensation::Limited { beta2_max, .. } = self.compensation {
            for i in 0..3 {
                s.beta2[i] = s.beta2[i].max(-beta2_max[i]).min(beta2_max[i]); // projection onto the box
            }
        }
    }
}

impl<T: Real> Auxiliary<T> {
    /// The same auxiliary system in another float type.
    pub fn cast<U: Real>(&self) -> Auxiliary<U> {
        let compensation = match self.compensation {
            Compensation::Eq7 => Compensation::Eq7,
            Compensation::Eq21 => Compensation::Eq21,
            Compensation::Off => Compensation::Off,
            Compensation::Limited { dtau_max, beta2_max } => {
                Compensation::Limited { dtau_max: dtau_max.map(cast), beta2_max: cast3(&beta2_max) }
            }
        };
        Auxiliary { l1: cast3(&self.l1), l2: cast3(&self.l2), compensation }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wheels::{first3, from3};

    #[test]
    fn conventions_have_opposite_signs() {
        let tau = from3(&[2.0, -3.0, 0.5]);
        let sat = from3(&[1.0, -1.0, 0.5]);
        assert_eq!(first3(&delta_tau(Compensation::Eq7, &tau, &sat, 3)), [1.0, -2.0, 0.0]);
        assert_eq!(first3(&delta_tau(Compensation::Eq21, &tau, &sat, 3)), [-1.0, 2.0, 0.0]);
        assert_eq!(delta_tau(Compensation::Off, &tau, &sat, 3), [0.0; MAX_WHEELS]);
        let lim = Compensation::Limited { dtau_max: [0.5; MAX_WHEELS], beta2_max: [1.0; 3] };
        assert_eq!(first3(&delta_tau(lim, &tau, &sat, 3)), [0.5, -0.5, 0.0]);
    }

    #[test]
    fn limited_keeps_beta2_in_its_box() {
        let conv = Compensation::Limited { dtau_max: [10.0; MAX_WHEELS], beta2_max: [0.2, 0.3, 0.4] };
        let aux = Auxiliary::<f64> { compensation: conv, ..Auxiliary::paper() };
        let mut s = AuxState::default();
        for _ in 0..10_000 {
            let dtau = delta_tau(conv, &from3(&[50.0, -50.0, 50.0]), &from3(&[1.0, -1.0, 1.0]), 3);
            let bd = first3(&dtau).map(|x| 100.0 * x); // B = 100 I
            let (d1, d2) = aux.derivatives(&s, 0.0, 1.0, &bd);
            aux.advance(&mut s, &d1, &d2, 1e-3);
        }
        assert_eq!(s.beta2, [0.2, -0.3, 0.4]);
        // beta1' = -L1 beta1 + beta2 settles at beta2 / L1.
        assert!((s.beta1[0] - 0.01).abs() < 1e-6);
    }

    #[test]
    fn decays_without_saturation() {
        let aux = Auxiliary::<f64>::paper();
        let mut s = AuxState::<f64> { beta1: [0.1; 3], beta2: [0.2; 3] };
        for _ in 0..1000 {
            let (d1, d2) = aux.derivatives(&s, 0.0, 1.0, &[0.0; 3]);
            aux.advance(&mut s, &d1, &d2, 1e-3);
        }
        assert!(s.beta1.iter().chain(s.beta2.iter()).all(|x| x.abs() < 1e-6));
    }

    #[test]
    fn driven_by_b_dtau() {
        let aux = Auxiliary { l1: [1.0; 3], l2: [1.0; 3], compensation: Compensation::Eq7 };
        let s = AuxState::default();
        let (d1, d2) = aux.derivatives(&s, 0.0, 1.0, &[2.0, 3.0, -4.0]);
        assert_eq!(d1, [0.0; 3]);
        assert_eq!(d2, [2.0, 3.0, -4.0]);
    }

    #[test]
    fn limited_needs_a_limit_per_wheel() {
        let aux = Auxiliary::<f64> { compensation: Compensation::limited_default(), ..Auxiliary::paper() };
        assert!(aux.validate(3).is_ok());
        let e = aux.validate(4).unwrap_err();
        assert_eq!((e.field(), matches!(e, Error::OutOfRange { index: Some(3), .. })), ("controller.dtau_max", true));
    }
}
