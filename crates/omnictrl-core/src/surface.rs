//! The dynamic surface: how the torque law (25) obtains `alpha'`, the time
//! derivative of the virtual control (18), without differentiating (18)
//! analytically.
//!
//! - [`Surface::Levant`]: Levant's second-order sliding-mode differentiator
//!   (24), the paper's choice (`crate::differentiator`);
//! - [`Surface::FirstOrder`]: Swaroop's first-order filter
//!   `tau_f alpha_f' + alpha_f = alpha`, estimate `(alpha - alpha_f) / tau_f`;
//! - [`Surface::Exact`]: `alpha'` by the chain rule of (18), the "no
//!   differentiator" reference (computed by the controller, which knows (18)).
//!
//! All three keep the same [`SurfaceState`] and advance it by forward Euler
//! with the estimate, so a state can move between them.

use crate::differentiator::Levant;
pub use crate::differentiator::SurfaceState;
use crate::error::{positive, Error};
use crate::lanes::{gather, gather_n, Lane};
use crate::linalg::Vec3;
use crate::real::cast;
use crate::real::Real;

/// How `alpha'` is obtained in the torque law (25), with the parameters of
/// each choice.
///
/// Keys (`serde`): `surface` (`"levant"`, the default, `"first-order"` or
/// `"exact"`), Levant's `r1`, `r2` (always given) and `tau_f` (needed with
/// `"first-order"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface<T> {
    /// Levant's second-order sliding-mode differentiator (24), the paper's.
    Levant(Levant<T>),
    /// Swaroop's first-order dynamic-surface filter.
    FirstOrder {
        /// Filter time constant `tau_f > 0`, s.
        tau_f: T,
    },
    /// `alpha'` computed analytically from (18) with the measured V, the
    /// known `q_r''` and the auxiliary states: the "no differentiator"
    /// reference (it needs what the dynamic surface exists to avoid).
    Exact,
}

impl<T: Real> Surface<T> {
    /// The paper's surface: Levant's differentiator with `r1 = r2 = 1.1`.
    pub fn paper() -> Self {
        Surface::Levant(Levant { r1: T::lit(1.1), r2: T::lit(1.1) })
    }

    /// Time constant of the first-order filter when none is chosen, s.
    pub const DEFAULT_TAU_F: f64 = 0.05;

    /// Checks the parameters; errors name `controller.r1`, `controller.r2`
    /// or `controller.tau_f`.
    pub fn validate(&self) -> Result<(), Error> {
        match self {
            Surface::Levant(l) => {
                positive("controller.r1", None, l.r1.to_f64_lossless())?;
                positive("controller.r2", None, l.r2.to_f64_lossless())
            }
            Surface::FirstOrder { tau_f } => positive("controller.tau_f", None, tau_f.to_f64_lossless()),
            Surface::Exact => Ok(()),
        }
    }
}

impl<L: Lane> Surface<L> {
    /// The surfaces of the runs `blocks`, one lane each (the lanes past them
    /// repeat the last); the kind is the first run's (the batch checks that
    /// it is shared).
    pub fn gather(like: L, blocks: &[&Surface<L::Scalar>]) -> Self {
        let n = blocks.len();
        let levant = |r: usize| match *blocks[r] {
            Surface::Levant(l) => [l.r1, l.r2],
            _ => [<L::Scalar as Real>::lit(0.0); 2],
        };
        let tau_f = |r: usize| match *blocks[r] {
            Surface::FirstOrder { tau_f } => tau_f,
            _ => <L::Scalar as Real>::lit(1.0),
        };
        match blocks[0] {
            Surface::Levant(_) => {
                let [r1, r2] = gather_n(like, n, levant);
                Surface::Levant(Levant { r1, r2 })
            }
            Surface::FirstOrder { .. } => Surface::FirstOrder { tau_f: gather(like, n, tau_f) },
            Surface::Exact => Surface::Exact,
        }
    }

    /// `(xi1', xi2')` at the state `s` for the current `alpha`; `xi1'` is the
    /// estimate of `alpha'`. `None` for [`Surface::Exact`], whose `alpha'`
    /// the controller computes by the chain rule of (18) (its `xi2'` is 0).
    #[inline(always)]
    pub fn derivatives(&self, s: &SurfaceState<L>, alpha: &Vec3<L>) -> Option<(Vec3<L>, Vec3<L>)> {
        let zero = alpha[0].lit(0.0);
        match self {
            Surface::Levant(levant) => Some(levant.derivatives(s, alpha)), // (24)
            Surface::FirstOrder { tau_f } => {
                let tau_f = *tau_f;
                let xi1 = &s.xi1;
                let d = [(alpha[0] - xi1[0]) / tau_f, (alpha[1] - xi1[1]) / tau_f, (alpha[2] - xi1[2]) / tau_f];
                Some((d, [zero; 3])) // tau_f alpha_f' + alpha_f = alpha
            }
            Surface::Exact => None,
        }
    }

    /// Forward-Euler update of the state over `dt` with the derivatives
    /// evaluated at the start of the step.
    #[inline(always)]
    pub fn advance(s: &mut SurfaceState<L>, d1: &Vec3<L>, d2: &Vec3<L>, dt: L) {
        Levant::advance(s, d1, d2, dt);
    }
}

#[cfg(feature = "serde")]
crate::keys::via_keys!(Surface, SurfaceKeys);

/// The keys of [`Surface`].
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct SurfaceKeys<T> {
    surface: Option<SurfaceKind>,
    r1: T,
    r2: T,
    tau_f: Option<T>,
}

/// The name of a [`Surface`] in a scenario file.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
enum SurfaceKind {
    Levant,
    FirstOrder,
    Exact,
}

#[cfg(feature = "serde")]
impl<T: Real> SurfaceKeys<T> {
    fn from_block(s: &Surface<T>) -> Self {
        let levant = match Surface::<T>::paper() {
            Surface::Levant(l) => l,
            _ => Levant { r1: T::zero(), r2: T::zero() },
        };
        let tau_f = T::lit(Surface::<T>::DEFAULT_TAU_F);
        let (kind, l, tau_f) = match *s {
            Surface::Levant(l) => (SurfaceKind::Levant, l, tau_f),
            Surface::FirstOrder { tau_f } => (SurfaceKind::FirstOrder, levant, tau_f),
            Surface::Exact => (SurfaceKind::Exact, levant, tau_f),
        };
        SurfaceKeys { surface: Some(kind), r1: l.r1, r2: l.r2, tau_f: Some(tau_f) }
    }

    fn into_block<E: serde::de::Error>(self) -> Result<Surface<T>, E> {
        Ok(match self.surface.unwrap_or(SurfaceKind::Levant) {
            SurfaceKind::Levant => Surface::Levant(Levant { r1: self.r1, r2: self.r2 }),
            SurfaceKind::FirstOrder => Surface::FirstOrder { tau_f: crate::keys::need(self.tau_f, "tau_f")? },
            SurfaceKind::Exact => Surface::Exact,
        })
    }
}

impl<T: Real> Surface<T> {
    /// The same surface in another float type.
    pub fn cast<U: Real>(&self) -> Surface<U> {
        match *self {
            Surface::Levant(l) => Surface::Levant(Levant { r1: cast(l.r1), r2: cast(l.r2) }),
            Surface::FirstOrder { tau_f } => Surface::FirstOrder { tau_f: cast(tau_f) },
            Surface::Exact => Surface::Exact,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_filter_estimates_the_lag() {
        let s = Surface::FirstOrder { tau_f: 0.5 };
        let st = SurfaceState::new(&[0.0, 1.0, -1.0]);
        let (d1, d2) = s.derivatives(&st, &[1.0, 1.0, 0.0]).unwrap();
        assert_eq!(d1, [2.0, 0.0, 2.0]);
        assert_eq!(d2, [0.0; 3]);
    }

    #[test]
    fn exact_leaves_the_chain_rule_to_the_controller() {
        let st = SurfaceState::<f64>::default();
        assert_eq!(Surface::Exact.derivatives(&st, &[1.0; 3]), None);
    }

    #[test]
    fn invalid_parameters_name_their_field() {
        let bad = Surface::Levant(Levant { r1: 1.0, r2: 0.0 });
        assert_eq!(bad.validate().unwrap_err().field(), "controller.r2");
        assert_eq!(Surface::FirstOrder { tau_f: -1.0 }.validate().unwrap_err().field(), "controller.tau_f");
        assert!(Surface::<f64>::paper().validate().is_ok());
    }
}
