//! Bounds that move and bounds that re-open: the shapes `b(t)` of the
//! barrier's bounds with their first two derivatives (F5)–(F10), the
//! asymmetric sides (F1), and the recovery that re-opens a bound the
//! measured error is about to leave, then shrinks it back (F11)–(F14).
//! The equations are those of `docs/funnels.md`.
//!
//! Everything here is written once over [`Lane`]s: `L = T` for one robot,
//! a SIMD vector for a batch (one robot per lane).
//!
//! The blocks: a group's [`Shape`] (`b1_shape`, `b2_shape`), the [`Recovery`]
//! parameters (`recovery*` keys), and the [`Opening`] of a group, the part of
//! the bound in force above its nominal shape: a state, in the controller's
//! [`crate::State`].

use crate::error::{positive, Error};
use crate::lanes::{gather, gather3, gather_n, Lane, LaneMask};
use crate::linalg::{cast3, Vec3};
use crate::real::{cast, Real};

/// Most samples of a `table` shape.
pub const MAX_SAMPLES: usize = 16;

/// The shape of one group's bounds (`b1` or `b2`) over time, from its value
/// `b0` at `t = 0` (the key `b1` or `b2`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Shape<T> {
    /// `b(t) = b0`: the paper's. The default.
    #[default]
    Constant,
    /// `b(t) = (b0 - b_inf) exp(-rate t) + b_inf` (F5).
    Exponential {
        /// `b_inf > 0` per axis, the units of the group's bound.
        final_bound: Vec3<T>,
        /// `rate > 0`, 1/s.
        rate: T,
    },
    /// A C² blend from `b0` at `t = 0` to `b_inf` at `t = time`, constant
    /// after (F6): practical prescribed time, with bounded gains.
    PrescribedTime {
        /// `b_inf > 0` per axis.
        final_bound: Vec3<T>,
        /// `time > 0`, s.
        time: T,
    },
    /// `b(t) = b0 f(t)`, `f` the monotone cubic Hermite interpolant of the
    /// samples (F7)–(F8), held before the first and after the last.
    Table(Table<T>),
}

/// The samples `(t_j, f_j)` of a `table` shape with their slopes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table<T> {
    /// Sample times, s, strictly increasing; past `len` the last repeated.
    t: [T; MAX_SAMPLES],
    /// Factors `f_j > 0` on `b0`; past `len` the last repeated.
    f: [T; MAX_SAMPLES],
    /// Slopes `f'(t_j)`, 1/s (F8); zero at both ends and past `len`.
    m: [T; MAX_SAMPLES],
    /// Number of samples, 2 to [`MAX_SAMPLES`].
    len: usize,
}

/// The keys of the shapes, named once.
pub mod keys {
    /// The shape's key of the pose-error bounds.
    pub const SHAPE1: &str = "controller.b1_shape";
    /// The shape's key of the velocity-error bounds.
    pub const SHAPE2: &str = "controller.b2_shape";
}

impl<T: Real> Table<T> {
    /// The table of the samples `rows` (`[t, f]`), checked; `field` names the key.
    pub fn new(field: &'static str, rows: &[[T; 2]]) -> Result<Self, Error> {
        let n = rows.len();
        if !(2..=MAX_SAMPLES).contains(&n) {
            return Err(Error::OutOfRange {
                field,
                index: None,
                value: n as f64,
                allowed: "2 to 16 samples [t, factor]",
            });
        }
        for (j, r) in rows.iter().enumerate() {
            let (t, f) = (r[0].to_f64_lossless(), r[1].to_f64_lossless());
            let after = j == 0 || t > rows[j - 1][0].to_f64_lossless();
            if !(t.is_finite() && t >= 0.0 && after) {
                let allowed = "sample times >= 0, finite and strictly increasing";
                return Err(Error::OutOfRange { field, index: Some(j), value: t, allowed });
            }
            positive(field, Some(j), f)?;
        }
        let last = rows[n - 1];
        let mut table =
            Table { t: [last[0]; MAX_SAMPLES], f: [last[1]; MAX_SAMPLES], m: [T::zero(); MAX_SAMPLES], len: n };
        for (j, r) in rows.iter().enumerate() {
            (table.t[j], table.f[j]) = (r[0], r[1]);
        }
        for j in 1..n - 1 {
            let (h0, h1) = (table.t[j] - table.t[j - 1], table.t[j + 1] - table.t[j]);
            let d0 = (table.f[j] - table.f[j - 1]) / h0;
            let d1 = (table.f[j + 1] - table.f[j]) / h1;
            if d0 * d1 > T::zero() {
                let (w0, w1) = (T::lit(2.0) * h1 + h0, h1 + T::lit(2.0) * h0);
                table.m[j] = (w0 + w1) / (w0 / d0 + w1 / d1); // (F8) weighted harmonic mean
            }
        }
        Ok(table)
    }

    /// The samples `[t, f]` the table was built from.
    pub fn rows(&self) -> impl Iterator<Item = [T; 2]> + '_ {
        (0..self.len).map(|j| [self.t[j], self.f[j]])
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never: a table has at least two samples.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The same table in another float type.
    pub fn cast<U: Real>(&self) -> Table<U> {
        Table { t: self.t.map(cast), f: self.f.map(cast), m: self.m.map(cast), len: self.len }
    }
}

/// A bound and its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving<L> {
    /// `b`.
    pub b: L,
    /// `b'`.
    pub db: L,
    /// `b''`.
    pub ddb: L,
}

impl<L: Lane> Moving<L> {
    /// `s b` (a side's ratio on the upper side's bound).
    #[inline(always)]
    fn scaled(self, s: L) -> Self {
        Moving { b: s * self.b, db: s * self.db, ddb: s * self.ddb }
    }
}

impl<L: Lane> Table<L> {
    /// `(f, f', f'')` at `t` (F7): the cubic Hermite segment `t` is in.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn factor(&self, t: L) -> Moving<L> {
        let (zero, one) = (t.lit(0.0), t.lit(1.0));
        let first = self.t[0].gt(t);
        let mut out = Moving { b: L::select(first, self.f[0], self.f[MAX_SAMPLES - 1]), db: zero, ddb: zero };
        for j in 0..MAX_SAMPLES - 1 {
            let inside = t.ge(self.t[j]) & t.lt(self.t[j + 1]);
            if !inside.any() {
                continue;
            }
            let h = self.t[j + 1] - self.t[j];
            let s = (t - self.t[j]) / h;
            let (f0, f1, m0, m1) = (self.f[j], self.f[j + 1], h * self.m[j], h * self.m[j + 1]);
            let (s2, s3) = (s * s, s * s * s);
            let (two, three, four, six) = (t.lit(2.0), t.lit(3.0), t.lit(4.0), t.lit(6.0));
            let f = (two * s3 - three * s2 + one) * f0
                + (s3 - two * s2 + s) * m0
                + (three * s2 - two * s3) * f1
                + (s3 - s2) * m1; // (F7)
            let df =
                (six * s2 - six * s) * (f0 - f1) + (three * s2 - four * s + one) * m0 + (three * s2 - two * s) * m1; // (F7) d/ds
            let ddf = (t.lit(12.0) * s - six) * (f0 - f1) + (six * s - four) * m0 + (six * s - two) * m1; // (F7) d²/ds²
            out = Moving {
                b: L::select(inside, f, out.b),
                db: L::select(inside, df / h, out.db),
                ddb: L::select(inside, ddf / (h * h), out.ddb),
            };
        }
        out
    }

    /// The tables of the runs `tables`, one lane each (lanes past them repeat the last).
    pub fn gather(like: L, tables: &[&Table<L::Scalar>]) -> Self {
        let n = tables.len();
        Table {
            t: gather_n(like, n, |r| tables[r].t),
            f: gather_n(like, n, |r| tables[r].f),
            m: gather_n(like, n, |r| tables[r].m),
            len: tables.iter().map(|t| t.len).max().unwrap_or(MAX_SAMPLES),
        }
    }
}

impl<T: Real> Shape<T> {
    /// Checks the shape's parameters; `field` names the group's shape key.
    pub fn validate(&self, field: &'static str) -> Result<(), Error> {
        let (fin, par) = match field {
            keys::SHAPE1 => ("controller.b1_final", ["controller.b1_rate", "controller.b1_time"]),
            _ => ("controller.b2_final", ["controller.b2_rate", "controller.b2_time"]),
        };
        match self {
            Shape::Constant | Shape::Table(_) => Ok(()),
            Shape::Exponential { final_bound, rate } => {
                crate::error::each3(fin, final_bound, positive)?;
                positive(par[0], None, rate.to_f64_lossless())
            }
            Shape::PrescribedTime { final_bound, time } => {
                crate::error::each3(fin, final_bound, positive)?;
                positive(par[1], None, time.to_f64_lossless())
            }
        }
    }

    /// The same shape in another float type.
    pub fn cast<U: Real>(&self) -> Shape<U> {
        match *self {
            Shape::Constant => Shape::Constant,
            Shape::Exponential { final_bound, rate } => {
                Shape::Exponential { final_bound: cast3(&final_bound), rate: cast(rate) }
            }
            Shape::PrescribedTime { final_bound, time } => {
                Shape::PrescribedTime { final_bound: cast3(&final_bound), time: cast(time) }
            }
            Shape::Table(t) => Shape::Table(t.cast()),
        }
    }
}

/// Which shape, without its parameters (what the lanes of a batch share).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// [`Shape::Constant`].
    Constant,
    /// [`Shape::Exponential`].
    Exponential,
    /// [`Shape::PrescribedTime`].
    PrescribedTime,
    /// [`Shape::Table`].
    Table,
}

impl<T> Shape<T> {
    /// The shape's kind.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Constant => ShapeKind::Constant,
            Shape::Exponential { .. } => ShapeKind::Exponential,
            Shape::PrescribedTime { .. } => ShapeKind::PrescribedTime,
            Shape::Table(_) => ShapeKind::Table,
        }
    }
}

impl<L: Lane> Shape<L> {
    /// The upper bounds of axis `i` at `t`, from `b0` at `t = 0`, with their
    /// derivatives (F5)–(F7).
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn at(&self, i: usize, b0: L, t: L) -> Moving<L> {
        let zero = t.lit(0.0);
        match self {
            Shape::Constant => Moving { b: b0, db: zero, ddb: zero },
            Shape::Exponential { final_bound, rate } => {
                let span = (b0 - final_bound[i]) * (-*rate * t.max(zero)).exp();
                let grown = t.ge(zero);
                Moving {
                    b: span + final_bound[i],                          // (F5)
                    db: L::select(grown, -*rate * span, zero),         // (F5) b'
                    ddb: L::select(grown, *rate * *rate * span, zero), // (F5) b''
                }
            }
            Shape::PrescribedTime { final_bound, time } => {
                let one = t.lit(1.0);
                let s = (t / *time).max(zero).min(one);
                let (s2, r) = (s * s, one - s);
                let p = one - s2 * s * (t.lit(10.0) - t.lit(15.0) * s + t.lit(6.0) * s2); // (F6) p(s)
                let dp = -t.lit(30.0) * s2 * r * r; // (F6) p'(s)
                let ddp = -t.lit(60.0) * s * r * (one - t.lit(2.0) * s); // (F6) p''(s)
                let span = b0 - final_bound[i];
                Moving { b: final_bound[i] + span * p, db: span * dp / *time, ddb: span * ddp / (*time * *time) }
            }
            Shape::Table(table) => table.factor(t).scaled(b0),
        }
    }

    /// The shapes of the runs `shapes`, one lane each; the kind is the first
    /// run's (the batch checks that it is shared).
    pub fn gather(like: L, shapes: &[&Shape<L::Scalar>]) -> Self {
        let n = shapes.len();
        let one = <L::Scalar as Real>::lit(1.0);
        let final_of = |r: usize| match shapes[r] {
            Shape::Exponential { final_bound, .. } | Shape::PrescribedTime { final_bound, .. } => *final_bound,
            _ => [one; 3],
        };
        let par = |r: usize| match shapes[r] {
            Shape::Exponential { rate, .. } => *rate,
            Shape::PrescribedTime { time, .. } => *time,
            _ => one,
        };
        match shapes[0] {
            Shape::Constant => Shape::Constant,
            Shape::Exponential { .. } => {
                Shape::Exponential { final_bound: gather3(like, n, final_of), rate: gather(like, n, par) }
            }
            Shape::PrescribedTime { .. } => {
                Shape::PrescribedTime { final_bound: gather3(like, n, final_of), time: gather(like, n, par) }
            }
            Shape::Table(first) => {
                let tables: [&Table<L::Scalar>; crate::batch::MAX_WIDTH] =
                    core::array::from_fn(|r| match shapes[r.min(n - 1)] {
                        Shape::Table(t) => t,
                        _ => first,
                    });
                Shape::Table(Table::gather(like, &tables[..n]))
            }
        }
    }
}

/// The recovery: when the measured error would leave its set, its bound
/// re-opens to hold it with a margin, then shrinks back to the nominal shape
/// (F11)–(F14). Keys `recovery`, `recovery_trigger`, `recovery_margin`,
/// `recovery_rate`, `recovery_dwell`, `recovery_settle`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery<T> {
    /// Whether bounds re-open (off: the paper's barrier, which the error may leave).
    pub enabled: bool,
    /// Re-open when `|e| > trigger b`, `1 - margin < trigger < 1`.
    pub trigger: T,
    /// Re-open to `b = |e| / (1 - margin)`, `0 < margin < 1`.
    pub margin: T,
    /// Rate at which the opening shrinks back, 1/s (> 0).
    pub rate: T,
    /// Time an opening is held before it shrinks, s (>= 0).
    pub dwell: T,
    /// The bound is back at nominal when the opening is below `settle` times
    /// the nominal bound (`0 < settle < 1`).
    pub settle: T,
}

impl<T: Real> Recovery<T> {
    /// Off, with the values a robot would start from when it turns it on:
    /// trigger 0.99 (close to the bound, where the barrier holds what it
    /// still can: see the project's `docs/funnels.md`), margin 0.1, rate 1/s,
    /// dwell 0.1 s, settle 1e-3.
    pub fn paper() -> Self {
        Recovery {
            enabled: false,
            trigger: T::lit(0.99),
            margin: T::lit(0.1),
            rate: T::lit(1.0),
            dwell: T::lit(0.1),
            settle: T::lit(1e-3),
        }
    }

    /// Checks the parameters (`controller.recovery_*`).
    pub fn validate(&self) -> Result<(), Error> {
        let f = |x: T| x.to_f64_lossless();
        let (trigger, margin) = (f(self.trigger), f(self.margin));
        let open = |field: &'static str, x: f64| {
            if x > 0.0 && x < 1.0 {
                Ok(())
            } else {
                Err(Error::OutOfRange { field, index: None, value: x, allowed: "0 < value < 1" })
            }
        };
        open("controller.recovery_margin", margin)?;
        open("controller.recovery_settle", f(self.settle))?;
        if !(trigger > 1.0 - margin && trigger < 1.0) {
            let allowed = "1 - recovery_margin < recovery_trigger < 1 (the hysteresis band)";
            return Err(Error::OutOfRange {
                field: "controller.recovery_trigger",
                index: None,
                value: trigger,
                allowed,
            });
        }
        positive("controller.recovery_rate", None, f(self.rate))?;
        crate::error::non_negative("controller.recovery_dwell", None, f(self.dwell))
    }

    /// The same parameters in another float type.
    pub fn cast<U: Real>(&self) -> Recovery<U> {
        Recovery {
            enabled: self.enabled,
            trigger: cast(self.trigger),
            margin: cast(self.margin),
            rate: cast(self.rate),
            dwell: cast(self.dwell),
            settle: cast(self.settle),
        }
    }
}

impl<L: Lane> Recovery<L> {
    /// The parameters of the runs `blocks`, one lane each; `enabled` is the
    /// first run's (the batch checks that it is shared).
    pub fn gather(like: L, blocks: &[&Recovery<L::Scalar>]) -> Self {
        let n = blocks.len();
        Recovery {
            enabled: blocks[0].enabled,
            trigger: gather(like, n, |r| blocks[r].trigger),
            margin: gather(like, n, |r| blocks[r].margin),
            rate: gather(like, n, |r| blocks[r].rate),
            dwell: gather(like, n, |r| blocks[r].dwell),
            settle: gather(like, n, |r| blocks[r].settle),
        }
    }
}

/// The part of a group's bounds in force above their nominal shape, per
/// axis and side, and how long it is still held: a state (F11)–(F14).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Opening<T> {
    /// Opening of the upper side `x_hi >= 0` (the group's units).
    pub upper: Vec3<T>,
    /// Opening of the lower side `x_lo >= 0`.
    pub lower: Vec3<T>,
    /// Time the opening is still held before it shrinks, s.
    pub hold: Vec3<T>,
}

impl<L: Lane> Opening<L> {
    /// Every lane and axis at nominal (no opening, nothing held).
    #[inline(always)]
    pub fn closed(&self) -> bool {
        let z = self.upper[0].lit(0.0);
        let mut closed = z.mask(true);
        for i in 0..3 {
            closed = closed & self.upper[i].le(z) & self.lower[i].le(z) & self.hold[i].le(z);
        }
        closed.all()
    }

    /// Per lane `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(m: L::Mask, a: &Self, b: &Self) -> Self {
        use crate::lanes::select_n;
        Opening {
            upper: select_n(m, &a.upper, &b.upper),
            lower: select_n(m, &a.lower, &b.lower),
            hold: select_n(m, &a.hold, &b.hold),
        }
    }

    /// The openings of the runs, `opening(r)` of run `r`, one lane each.
    pub fn gather<'s>(like: L, n: usize, opening: impl Fn(usize) -> &'s Opening<L::Scalar>) -> Self
    where
        L::Scalar: 's,
    {
        Opening {
            upper: gather3(like, n, |r| opening(r).upper),
            lower: gather3(like, n, |r| opening(r).lower),
            hold: gather3(like, n, |r| opening(r).hold),
        }
    }
}

impl<T: Real> Opening<T> {
    /// The same state in another float type.
    pub fn cast<U: Real>(&self) -> Opening<U> {
        Opening { upper: cast3(&self.upper), lower: cast3(&self.lower), hold: cast3(&self.hold) }
    }
}

/// The bound in force on one axis of a group at one step: what the law
/// uses, what the report shows, what [`advance`] commits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisBound<L, M = bool> {
    /// The bound on the error's side (`b_hi` for `e >= 0`, `b_lo` else) and
    /// its derivatives (F1), after this step's re-opening.
    pub side: Moving<L>,
    /// Upper and lower bounds in force: `-lower < e < upper`.
    pub upper: L,
    /// See `upper`.
    pub lower: L,
    /// The nominal upper and lower bounds (the shape's), at `t`.
    pub nominal_upper: L,
    /// See `nominal_upper`.
    pub nominal_lower: L,
    /// Openings and hold after this step's re-opening.
    pub x_upper: L,
    /// See `x_upper`.
    pub x_lower: L,
    /// See `x_upper`.
    pub hold: L,
    /// The opening shrinks over this step (its hold is over).
    pub shrinking: M,
    /// The bound re-opened at this step.
    pub reopened: M,
    /// The bound of the error's side before this step's re-opening.
    pub before: L,
}

/// The bound in force on axis `i` of a group at `t` for the error `e`:
/// the nominal shape from `b0` (F5)–(F7), the lower side at `ratio` of the
/// upper (F1), the opening `o` and its shrinking (F12), and, with
/// `recovery` enabled, the re-opening of (F11).
#[allow(clippy::too_many_arguments)]
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
pub fn axis_bound<L: Lane>(
    shape: &Shape<L>,
    b0: L,
    ratio: L,
    o: &Opening<L>,
    recovery: &Recovery<L>,
    i: usize,
    t: L,
    e: L,
) -> AxisBound<L, L::Mask> {
    let zero = t.lit(0.0);
    let nominal = shape.at(i, b0, t);
    let nominal_lo = nominal.scaled(ratio);
    let (mut x_hi, mut x_lo, mut hold) = (o.upper[i], o.lower[i], o.hold[i]);
    let up = e.ge(zero);
    let b_of = |x_hi: L, x_lo: L| L::select(up, nominal.b + x_hi, nominal_lo.b + x_lo); // (F1), (F12)
    let before = b_of(x_hi, x_lo);
    let mut reopened = zero.mask(false);
    if recovery.enabled {
        reopened = e.abs().gt(recovery.trigger * before); // (F11) trigger
        if reopened.any() {
            let opened = e.abs() / (t.lit(1.0) - recovery.margin); // (F11) b <- |e| / (1 - margin)
            x_hi = L::select(reopened & up, opened - nominal.b, x_hi);
            x_lo = L::select(reopened & !up, opened - nominal_lo.b, x_lo);
            hold = L::select(reopened, recovery.dwell, hold);
        }
    }
    let shrinking = hold.le(zero);
    let rate = L::select(shrinking, recovery.rate, zero);
    let side_nominal = Moving {
        b: L::select(up, nominal.b, nominal_lo.b),
        db: L::select(up, nominal.db, nominal_lo.db),
        ddb: L::select(up, nominal.ddb, nominal_lo.ddb),
    };
    let x = L::select(up, x_hi, x_lo);
    let side = Moving {
        b: side_nominal.b + x,                   // (F12) b = b_nom + x
        db: side_nominal.db - rate * x,          // (F12) b' = b_nom' - r x
        ddb: side_nominal.ddb + rate * rate * x, // (F12) b'' = b_nom'' + r² x
    };
    AxisBound {
        side,
        upper: nominal.b + x_hi,
        lower: nominal_lo.b + x_lo,
        nominal_upper: nominal.b,
        nominal_lower: nominal_lo.b,
        x_upper: x_hi,
        x_lower: x_lo,
        hold,
        shrinking,
        reopened,
        before,
    }
}

/// The opening after one period `dt` (forward Euler, as every controller
/// state): it shrinks at `rate` once its hold is over, snaps to zero below
/// `settle` times the nominal bound, and the hold counts down (F13)–(F14).
#[inline(always)]
pub fn advance<L: Lane>(bounds: &[AxisBound<L, L::Mask>; 3], recovery: &Recovery<L>, dt: L) -> Opening<L> {
    let zero = dt.lit(0.0);
    let mut out = Opening { upper: [zero; 3], lower: [zero; 3], hold: [zero; 3] };
    for (i, a) in bounds.iter().enumerate() {
        let shrink = |x: L, nominal: L| {
            let next = L::select(a.shrinking, x - dt * recovery.rate * x, x); // (F13) x' = -r x
            L::select(a.shrinking & next.le(recovery.settle * nominal), zero, next)
            // (F14) back at nominal
        };
        out.upper[i] = shrink(a.x_upper, a.nominal_upper);
        out.lower[i] = shrink(a.x_lower, a.nominal_lower);
        out.hold[i] = (a.hold - dt).max(zero);
    }
    out
}

/// The openings of both groups: the part of the controller's state that
/// holds the bounds in force (zero: the nominal shapes).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundState<T> {
    /// Of the pose-error bounds.
    pub e1: Opening<T>,
    /// Of the velocity-error bounds.
    pub e2: Opening<T>,
}

impl<T: Real> BoundState<T> {
    /// The same state in another float type.
    pub fn cast<U: Real>(&self) -> BoundState<U> {
        BoundState { e1: self.e1.cast(), e2: self.e2.cast() }
    }
}

/// What a step reports of the bounds: those in force, each re-opening
/// (which axis, of `e1` or `e2`, from which bound), and whether every bound
/// is back at its nominal shape.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundsReport<T> {
    /// Upper pose-error bounds in force: `-lower1 < e1 < upper1` (m, m, rad).
    pub upper1: Vec3<T>,
    /// Lower pose-error bounds in force (magnitudes, > 0).
    pub lower1: Vec3<T>,
    /// Upper velocity-error bounds in force (m/s, m/s, rad/s).
    pub upper2: Vec3<T>,
    /// Lower velocity-error bounds in force (magnitudes, > 0).
    pub lower2: Vec3<T>,
    /// Which axes of the pose-error bounds re-opened at this step.
    pub reopened1: [bool; 3],
    /// Which axes of the velocity-error bounds re-opened at this step.
    pub reopened2: [bool; 3],
    /// Per axis, the bound of the side `e1` is on before this step's
    /// re-opening (after it: `upper1` or `lower1`).
    pub before1: Vec3<T>,
    /// The same for `e2`.
    pub before2: Vec3<T>,
    /// Every bound in force is its nominal shape's (no opening left).
    pub nominal: bool,
}

impl<T: Real> BoundsReport<T> {
    /// The report of constant, symmetric bounds `b1`, `b2` at nominal.
    #[inline(always)]
    pub fn fixed(b1: &Vec3<T>, b2: &Vec3<T>) -> Self {
        BoundsReport {
            upper1: *b1,
            lower1: *b1,
            upper2: *b2,
            lower2: *b2,
            reopened1: [false; 3],
            reopened2: [false; 3],
            before1: *b1,
            before2: *b2,
            nominal: true,
        }
    }

    /// Whether some bound re-opened at this step.
    pub fn reopened(&self) -> bool {
        self.reopened1.iter().chain(&self.reopened2).any(|&r| r)
    }

    /// The same report in another float type.
    pub fn cast<U: Real>(&self) -> BoundsReport<U> {
        BoundsReport {
            upper1: cast3(&self.upper1),
            lower1: cast3(&self.lower1),
            upper2: cast3(&self.upper2),
            lower2: cast3(&self.lower2),
            reopened1: self.reopened1,
            reopened2: self.reopened2,
            before1: cast3(&self.before1),
            before2: cast3(&self.before2),
            nominal: self.nominal,
        }
    }
}

/// `V(e, b) = b²/π tan(π e² / (2 b²))` (15), the barrier itself (the law
/// needs only its derivative; the tests check the derivation with it).
#[inline(always)]
pub fn lyapunov<T: Real>(e: T, b: T) -> T {
    let u = T::FRAC_PI_2() * e * e / (b * b);
    b * b / T::PI() * u.tan()
}

#[cfg(test)]
mod tests;
