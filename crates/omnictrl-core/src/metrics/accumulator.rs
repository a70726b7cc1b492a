//! The streaming accumulator of [`RunMetrics`], written once in lane
//! operations: on `f64` (one lane, `bool` masks) it is the scalar
//! accumulator of a run's log rows; on a SIMD vector of `f64` it is that of a
//! group of runs in lockstep, one run per lane.
//!
//! Every branch on a value is a select (or, for what is rarely needed, work
//! done only when some lane needs it), so lane `i` of a group holds bit for
//! bit the state the scalar accumulator holds when fed the log rows of run
//! `i`: the same code at another lane type. [`Accumulator::lane`] hands that
//! state over as an `Accumulator<f64>`, whose [`Accumulator::finish`] then
//! computes the figures: there is one post-processing, the scalar one.
//!
//! The rows of a group share their times (`t` is one number), and so the
//! RMS window (`t_end`, `rms_window`) and the wheel count are the same for
//! every lane; the bounds `b1`, `b2` of the true-bound test may differ per
//! lane ([`Accumulator::with_bounds`]).

use super::{
    at, head, vec3, MetricsSpec, RunMetrics, Sum, CONSTRAINT_OK, E1, E2, INPUT_OK, MARGIN1, MARGIN2, Q, Q_REF, SAT, T,
    TAU, UNMET, V, VR,
};
use crate::error::Error;
use crate::lanes::{Lane, LaneMask, V3};
use crate::log::{n_columns, N_COLUMNS};
use crate::wheels::{MAX_WHEELS, MIN_WHEELS};

/// What one row contributes to the metrics, as the log records it (`f64`):
/// lane `i` of each field is the value of run `i` (on `f64`, the run's).
///
/// It holds what the metrics read of a log row and the unmet demand; the
/// per-wheel fields hold the robot's wheels first (the accumulator's wheel
/// count; the entries past them are not read). [`finite`](Self::finite)
/// stands for the log row's other values.
#[derive(Debug, Clone, Copy)]
pub struct LaneRow<A: Lane<Scalar = f64>> {
    /// Time `t_k` of the row, s, shared by every lane.
    pub t: f64,
    /// Pose `q` (m, m, rad).
    pub q: V3<A>,
    /// Body velocity `V` (m/s, m/s, rad/s).
    pub v: V3<A>,
    /// Reference pose `q_r`.
    pub q_ref: V3<A>,
    /// Reference velocity `V_r`.
    pub vr: V3<A>,
    /// Constrained position error `e1` the controller reported.
    pub e1: V3<A>,
    /// Constrained velocity error `e2` the controller reported.
    pub e2: V3<A>,
    /// Margins `b1 - |e1|` the controller reported.
    pub margin1: V3<A>,
    /// Margins `b2 - |e2|` the controller reported.
    pub margin2: V3<A>,
    /// Applied (saturated) torque of each wheel, N m.
    pub tau: [A; MAX_WHEELS],
    /// Whether each wheel saturated (the log's `sat_i >= 0.5`).
    pub sat: [A::Mask; MAX_WHEELS],
    /// The body-frame demand the wheels left unmet (m/s², m/s², rad/s²).
    pub unmet: V3<A>,
    /// The controller's own constraint held (the log's `constraint_ok >= 0.5`).
    pub constraint_ok: A::Mask,
    /// The controller's input was valid (the log's `input_ok >= 0.5`).
    pub input_ok: A::Mask,
    /// Every value of the log row that is not a field above (the
    /// reference's derivative, the law's terms, the commanded torques, the
    /// disturbance) is finite; the accumulator checks the fields above
    /// itself. A field's value that is true of the whole row is as good.
    pub finite: A::Mask,
}

/// Time of the first row of a condition, per lane: `t` is valid where
/// `found` is set.
#[derive(Debug, Clone, Copy)]
struct First<A: Lane<Scalar = f64>> {
    t: A,
    found: A::Mask,
}

impl<A: Lane<Scalar = f64>> First<A> {
    fn none(like: A) -> Self {
        First { t: like.lit(f64::NAN), found: like.mask(false) }
    }

    /// Records `t` in the lanes of `m` that have no time yet.
    #[inline(always)]
    fn record(&mut self, m: A::Mask, t: A) {
        self.t = A::select(m & !self.found, t, self.t);
        self.found = self.found | m;
    }

    fn lane(&self, i: usize) -> First<f64> {
        First { t: self.t.lane(i), found: self.found.lane(i) }
    }
}

impl First<f64> {
    fn get(&self) -> Option<f64> {
        self.found.then_some(self.t)
    }
}

/// The running maximum of the finite samples of a signal, per lane, as
/// `nan_reduce` of the reference: an extremum is kept as its value alone,
/// NaN while no finite sample was seen (so "none yet or `x > value`" is
/// `!(x <= value)`); `finite` is whether `x` is finite.
#[inline(always)]
pub(super) fn take_max<A: Lane>(value: &mut A, x: A, finite: A::Mask) {
    *value = A::select(finite & !x.le(*value), x, *value);
}

/// The running minimum (see [`take_max`]).
#[inline(always)]
pub(super) fn take_min<A: Lane>(value: &mut A, x: A, finite: A::Mask) {
    *value = A::select(finite & !x.ge(*value), x, *value);
}

/// `a - b`.
#[inline(always)]
fn sub3<A: Lane>(a: &V3<A>, b: &V3<A>) -> V3<A> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Lane `i` of each entry.
fn lanes_of<A: Lane<Scalar = f64>, const K: usize>(v: &[A; K], i: usize) -> [f64; K] {
    core::array::from_fn(|k| v[k].lane(i))
}

/// Lane `i` of each flag.
fn masks_of<M: LaneMask, const K: usize>(m: &[M; K], i: usize) -> [bool; K] {
    core::array::from_fn(|k| m[k].lane(i))
}

/// Lane `i` of each sum.
fn sums_of<A: Lane<Scalar = f64>, const K: usize>(s: &[Sum<A>; K], i: usize) -> [Sum; K] {
    core::array::from_fn(|k| s[k].lane(i))
}

/// What is kept of the previous row besides its wheels' values.
#[derive(Debug, Clone, Copy)]
struct Previous<A: Lane<Scalar = f64>> {
    t: f64,
    abs_err: V3<A>,
    sq_err: V3<A>,
    t_abs_err: V3<A>,
    tau_sq: A,
    true_bad: A::Mask,
    in_window: bool,
}

impl<A: Lane<Scalar = f64>> Previous<A> {
    fn lane(&self, i: usize) -> Previous<f64> {
        Previous {
            t: self.t,
            abs_err: lanes_of(&self.abs_err, i),
            sq_err: lanes_of(&self.sq_err, i),
            t_abs_err: lanes_of(&self.t_abs_err, i),
            tau_sq: self.tau_sq.lane(i),
            true_bad: self.true_bad.lane(i),
            in_window: self.in_window,
        }
    }
}

/// The streaming accumulator of [`RunMetrics`]: [`push`](Self::push) every
/// row in order, then [`finish`](Self::finish). A few hundred bytes, no
/// allocation; each row costs a few dozen floating-point operations.
///
/// The accumulator knows the robot's wheel count ([`with_wheels`](Self::with_wheels);
/// [`new`](Self::new) is for three wheels), which sets the row layout it reads.
///
/// On lanes `A` wider than `f64` it accumulates a group of runs in lockstep
/// ([`with_bounds`](Self::with_bounds), [`push_lanes`](Self::push_lanes),
/// [`lane`](Self::lane)): lane `i` gives bit for bit what an
/// `Accumulator<f64>` gives when fed run `i`'s log rows. Every lane of a
/// group shares the row times and the spec's `t_end` and `rms_window` (the
/// batch groups runs accordingly); the bounds may differ per lane. A row
/// costs a few hundred lane operations and no per-lane scalar work.
#[derive(Debug, Clone, Copy)]
pub struct Accumulator<A: Lane<Scalar = f64> = f64> {
    spec: MetricsSpec,
    wheels: usize,
    window_start: f64,
    b1: V3<A>,
    b2: V3<A>,
    one: A,
    half: A,
    inf: A,
    rows: usize,
    t0: f64,
    prev: Option<Previous<A>>,
    /// The previous row's torques and saturation, and the torques of the
    /// row before it (valid where `prev` is; past the wheels, zero and unset).
    prev_tau: [A; MAX_WHEELS],
    prev_sat: [A::Mask; MAX_WHEELS],
    tau_before_prev: [A; MAX_WHEELS],
    e1: V3<A>,
    e2: V3<A>,
    margin1: V3<A>,
    margin2: V3<A>,
    err: V3<A>,
    verr: V3<A>,
    tau_abs: [A; MAX_WHEELS],
    tau_min: [A; MAX_WHEELS],
    tau_max: [A; MAX_WHEELS],
    tau_peak: A,
    tau_nan: A::Mask,
    /// Counts of rows, exact in `f64` below 2^53.
    own_bad_rows: A,
    first_violation: First<A>,
    first_invalid: First<A>,
    true_bad_rows: A,
    first_true_violation: First<A>,
    true_bad_time: Sum<A>,
    finite: A::Mask,
    iae: [Sum<A>; 3],
    ise: [Sum<A>; 3],
    itae: [Sum<A>; 3],
    window: [Sum<A>; 3],
    window_rows: usize,
    window_t0: f64,
    sat_any: Sum<A>,
    sat_wheel: [Sum<A>; MAX_WHEELS],
    energy: Sum<A>,
    variation: Sum<A>,
}

impl<A: Lane<Scalar = f64>> Accumulator<A> {
    /// An accumulator for a group of runs of robots of `wheels` wheels (3
    /// to [`MAX_WHEELS`]) described by `spec` (both checked), the same for
    /// every lane; `like` is any value of `A` (it provides the instruction
    /// set of the constants).
    pub fn for_lanes(spec: MetricsSpec, wheels: usize, like: A) -> Result<Self, Error> {
        let splat = |b: [f64; 3]| [like.splat(b[0]), like.splat(b[1]), like.splat(b[2])];
        Self::with_bounds(spec, wheels, splat(spec.b1), splat(spec.b2))
    }

    /// As [`for_lanes`](Self::for_lanes), with bounds `b1`, `b2` per lane
    /// (those of `spec` are not used): lane `i` is the run of `spec` with
    /// the bounds of lane `i`.
    pub fn with_bounds(spec: MetricsSpec, wheels: usize, b1: V3<A>, b2: V3<A>) -> Result<Self, Error> {
        spec.validate()?;
        if !(MIN_WHEELS..=MAX_WHEELS).contains(&wheels) {
            return Err(Error::OutOfRange { field: "wheels", index: None, value: wheels as f64, allowed: "3 to 8" });
        }
        let like = b1[0];
        let nan = like.lit(f64::NAN);
        let zero = like.lit(0.0);
        Ok(Accumulator {
            window_start: spec.window_start(),
            spec,
            wheels,
            b1,
            b2,
            one: like.lit(1.0),
            half: like.lit(0.5),
            inf: like.lit(f64::INFINITY),
            rows: 0,
            t0: f64::NAN,
            prev: None,
            prev_tau: [zero; MAX_WHEELS],
            prev_sat: [like.mask(false); MAX_WHEELS],
            tau_before_prev: [zero; MAX_WHEELS],
            e1: [nan; 3],
            e2: [nan; 3],
            margin1: [nan; 3],
            margin2: [nan; 3],
            err: [nan; 3],
            verr: [nan; 3],
            tau_abs: [nan; MAX_WHEELS],
            tau_min: [nan; MAX_WHEELS],
            tau_max: [nan; MAX_WHEELS],
            tau_peak: like.lit(f64::NEG_INFINITY),
            tau_nan: like.mask(false),
            own_bad_rows: zero,
            first_violation: First::none(like),
            first_invalid: First::none(like),
            true_bad_rows: zero,
            first_true_violation: First::none(like),
            true_bad_time: Sum::zero(like),
            finite: like.mask(true),
            iae: [Sum::zero(like); 3],
            ise: [Sum::zero(like); 3],
            itae: [Sum::zero(like); 3],
            window: [Sum::zero(like); 3],
            window_rows: 0,
            window_t0: f64::NAN,
            sat_any: Sum::zero(like),
            sat_wheel: [Sum::zero(like); MAX_WHEELS],
            energy: Sum::zero(like),
            variation: Sum::zero(like),
        })
    }

    /// Wheels of the robot whose rows this accumulator reads.
    pub fn wheels(&self) -> usize {
        self.wheels
    }

    /// Rows pushed so far (the same for every lane).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Takes the next row of every lane (times strictly increasing).
    ///
    /// Inlined always, so that it is compiled with the instruction set of
    /// the caller's vectorised context (`pulp`'s `with_simd`).
    #[inline(always)]
    pub fn push_lanes(&mut self, row: &LaneRow<A>) {
        self.push_row(row, true);
    }

    /// [`push_lanes`](Self::push_lanes); `check_fields`: whether the
    /// finiteness of the row's fields is to be checked (`false` only where
    /// `row.finite` is that of the whole row).
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn push_row(&mut self, row: &LaneRow<A>, check_fields: bool) {
        let w = self.wheels;
        let t = row.t;
        let ts = self.one.splat(t);
        let inf = self.inf;
        let err = sub3(&row.q, &row.q_ref);
        let verr = sub3(&row.v, &row.vr);
        let tau = &row.tau;
        let abs_err = [err[0].abs(), err[1].abs(), err[2].abs()];
        let abs_verr = [verr[0].abs(), verr[1].abs(), verr[2].abs()];
        let sq_err = [err[0] * err[0], err[1] * err[1], err[2] * err[2]];
        let t_abs_err = [ts * abs_err[0], ts * abs_err[1], ts * abs_err[2]];
        // ((tau_1² + tau_2²) + tau_3²) + tau_4² …, the reference's row sum.
        let mut tau_sq = tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2];
        for &x in &tau[3..w] {
            tau_sq = tau_sq + x * x;
        }
        let (b1, b2) = (&self.b1, &self.b2);
        let inside = abs_err[0].lt(b1[0])
            & abs_err[1].lt(b1[1])
            & abs_err[2].lt(b1[2])
            & abs_verr[0].lt(b2[0])
            & abs_verr[1].lt(b2[1])
            & abs_verr[2].lt(b2[2]);
        let true_bad = !inside;
        let in_window = t >= self.window_start;

        // Peaks and smallest margins (finite samples only): `|x| < inf` is
        // whether `x` is finite. What the row's fields contribute to its
        // finiteness is gathered on the way.
        let mut finite = row.finite;
        for i in 0..3 {
            let a = row.e1[i].abs();
            let e1_ok = a.lt(inf);
            take_max(&mut self.e1[i], a, e1_ok);
            let a = row.e2[i].abs();
            let e2_ok = a.lt(inf);
            take_max(&mut self.e2[i], a, e2_ok);
            let m = row.margin1[i];
            let m1_ok = m.abs().lt(inf);
            take_min(&mut self.margin1[i], m, m1_ok);
            let m = row.margin2[i];
            let m2_ok = m.abs().lt(inf);
            take_min(&mut self.margin2[i], m, m2_ok);
            take_max(&mut self.err[i], abs_err[i], abs_err[i].lt(inf));
            take_max(&mut self.verr[i], abs_verr[i], abs_verr[i].lt(inf));
            if check_fields {
                finite = finite & e1_ok & e2_ok & m1_ok & m2_ok;
            }
        }
        if check_fields {
            // `0 x` is 0 exactly when `x` is finite.
            let zero = self.inf.lit(0.0);
            let mut probe = ts * zero;
            for v in [&row.q, &row.v, &row.q_ref, &row.vr, &row.unmet] {
                for &x in v {
                    probe = probe + x * zero;
                }
            }
            finite = finite & probe.le(zero) & probe.ge(zero);
        }

        // Flags, worked on only when some lane raises them.
        let bad = !row.constraint_ok;
        if bad.any() {
            self.own_bad_rows = A::select(bad, self.own_bad_rows + self.one, self.own_bad_rows);
            self.first_violation.record(bad, ts);
        }
        let invalid = !row.input_ok;
        if invalid.any() {
            self.first_invalid.record(invalid, ts);
        }
        if true_bad.any() {
            self.true_bad_rows = A::select(true_bad, self.true_bad_rows + self.one, self.true_bad_rows);
            self.first_true_violation.record(true_bad, ts);
        }

        // Integrals over the interval [t_prev, t] that this row closes, and
        // the wheels' peaks: the previous row's torque was applied, and its
        // step from the one before counts (the last row's torque never does).
        let dt = self.one.splat(self.prev.as_ref().map_or(f64::NAN, |p| t - p.t));
        let (closes, stepped) = (self.prev.is_some(), self.rows >= 2);
        // The three wheels every robot has (a loop of known length), then the others.
        let mut any = self.prev_sat[0];
        for k in 0..MIN_WHEELS {
            let (ok, was) = self.wheel(k, tau[k], row.sat[k], dt, closes, stepped);
            (finite, any) = (finite & ok, any | was);
        }
        for k in MIN_WHEELS..w {
            let (ok, was) = self.wheel(k, tau[k], row.sat[k], dt, closes, stepped);
            (finite, any) = (finite & ok, any | was);
        }
        self.finite = self.finite & finite;
        if let Some(p) = &self.prev {
            let half = self.half;
            for i in 0..3 {
                self.iae[i].add(half * (abs_err[i] + p.abs_err[i]) * dt);
                let sq = half * (sq_err[i] + p.sq_err[i]) * dt;
                self.ise[i].add(sq);
                self.itae[i].add(half * (t_abs_err[i] + p.t_abs_err[i]) * dt);
                if p.in_window {
                    self.window[i].add(sq);
                }
            }
            self.sat_any.add_where(any, dt);
            self.true_bad_time.add_where(p.true_bad, dt);
            self.energy.add(p.tau_sq * dt);
        } else {
            self.t0 = t;
        }
        if in_window {
            if self.window_rows == 0 {
                self.window_t0 = t;
            }
            self.window_rows += 1;
        }
        self.prev = Some(Previous { t, abs_err, sq_err, t_abs_err, tau_sq, true_bad, in_window });
        self.rows += 1;
    }

    /// Takes wheel `i`'s torque `x` and saturation `sat`; `dt` is the
    /// interval the row closes, if it `closes` one, and `stepped` whether the
    /// previous row's step from the one before counts. Returns whether `x`
    /// is finite and whether the wheel saturated in the previous row.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    fn wheel(&mut self, i: usize, x: A, sat: A::Mask, dt: A, closes: bool, stepped: bool) -> (A::Mask, A::Mask) {
        let a = x.abs();
        let ok = a.lt(self.inf);
        take_max(&mut self.tau_abs[i], a, ok);
        take_min(&mut self.tau_min[i], x, ok);
        take_max(&mut self.tau_max[i], x, ok);
        // NaN is the one value not `<=` itself; `a > peak` is false for it.
        self.tau_nan = self.tau_nan | !a.le(a);
        self.tau_peak = A::select(a.gt(self.tau_peak), a, self.tau_peak);
        let was = self.prev_sat[i];
        if closes {
            self.sat_wheel[i].add_where(was, dt);
            if stepped {
                self.variation.add((self.prev_tau[i] - self.tau_before_prev[i]).abs());
            }
            self.tau_before_prev[i] = self.prev_tau[i];
        }
        self.prev_tau[i] = x;
        self.prev_sat[i] = sat;
        (ok, was)
    }

    /// The state of lane `i` as the accumulator fed run `i`'s log rows holds
    /// it (bit for bit): it can be finished, or fed further rows of that run
    /// alone. Lane `i` must be below the width `A::WIDTH` (past it every
    /// number is NaN and every flag false: no run's state).
    pub fn lane(&self, i: usize) -> Accumulator {
        let b = |v: &V3<A>| lanes_of(v, i);
        Accumulator {
            spec: MetricsSpec { b1: b(&self.b1), b2: b(&self.b2), ..self.spec },
            wheels: self.wheels,
            window_start: self.window_start,
            b1: b(&self.b1),
            b2: b(&self.b2),
            one: self.one.lane(i),
            half: self.half.lane(i),
            inf: self.inf.lane(i),
            rows: self.rows,
            t0: self.t0,
            prev: self.prev.as_ref().map(|p| p.lane(i)),
            prev_tau: lanes_of(&self.prev_tau, i),
            prev_sat: masks_of(&self.prev_sat, i),
            tau_before_prev: lanes_of(&self.tau_before_prev, i),
            e1: b(&self.e1),
            e2: b(&self.e2),
            margin1: b(&self.margin1),
            margin2: b(&self.margin2),
            err: b(&self.err),
            verr: b(&self.verr),
            tau_abs: lanes_of(&self.tau_abs, i),
            tau_min: lanes_of(&self.tau_min, i),
            tau_max: lanes_of(&self.tau_max, i),
            tau_peak: self.tau_peak.lane(i),
            tau_nan: self.tau_nan.lane(i),
            own_bad_rows: self.own_bad_rows.lane(i),
            first_violation: self.first_violation.lane(i),
            first_invalid: self.first_invalid.lane(i),
            true_bad_rows: self.true_bad_rows.lane(i),
            first_true_violation: self.first_true_violation.lane(i),
            true_bad_time: self.true_bad_time.lane(i),
            finite: self.finite.lane(i),
            iae: sums_of(&self.iae, i),
            ise: sums_of(&self.ise, i),
            itae: sums_of(&self.itae, i),
            window: sums_of(&self.window, i),
            window_rows: self.window_rows,
            window_t0: self.window_t0,
            sat_any: self.sat_any.lane(i),
            sat_wheel: sums_of(&self.sat_wheel, i),
            energy: self.energy.lane(i),
            variation: self.variation.lane(i),
        }
    }
}

/// `f(k)` for the first `wheels` wheels, zero past them.
fn per_wheel(wheels: usize, f: impl Fn(usize) -> f64) -> [f64; MAX_WHEELS] {
    core::array::from_fn(|k| if k < wheels { f(k) } else { 0.0 })
}

impl Accumulator {
    /// An accumulator for a run of a three-wheeled robot described by
    /// `spec` (checked): rows of [`N_COLUMNS`] values.
    pub fn new(spec: MetricsSpec) -> Result<Self, Error> {
        Self::with_wheels(spec, MIN_WHEELS)
    }

    /// An accumulator for a run of a robot of `wheels` wheels (3 to
    /// [`MAX_WHEELS`]) described by `spec` (both checked): rows of
    /// [`n_columns`]`(wheels)` values.
    pub fn with_wheels(spec: MetricsSpec, wheels: usize) -> Result<Self, Error> {
        Self::for_lanes(spec, wheels, 0.0)
    }

    /// Takes the next row of the run (times strictly increasing), laid out
    /// as [`crate::log::column`] lays out the rows of the robot's wheel
    /// count: its first [`n_columns`]`(wheels)` values are read (a longer
    /// row's others are not; a shorter row's missing values are NaN).
    pub fn push(&mut self, row: &[f64]) {
        let w = self.wheels;
        let n = n_columns(w);
        let full = &row[..n.min(row.len())];
        let padded;
        let r: &[f64; N_COLUMNS] = match full.first_chunk() {
            Some(h) => h,
            None => {
                padded = head(full);
                &padded
            }
        };
        // Wheels 1 to 3 in the three-wheeled layout, 4 to N after it: all
        // `tau_cmd_k`, then all `tau_k`, then all `sat_k`.
        let extra = w - MIN_WHEELS;
        let mut tau = [0.0; MAX_WHEELS];
        let mut sat = [false; MAX_WHEELS];
        for k in 0..w {
            (tau[k], sat[k]) = if k < MIN_WHEELS {
                (r[TAU + k], r[SAT + k] >= 0.5)
            } else {
                let j = k - MIN_WHEELS;
                (at(full, N_COLUMNS + extra + j), at(full, N_COLUMNS + 2 * extra + j) >= 0.5)
            };
        }
        let row = LaneRow {
            t: r[T],
            q: vec3(r, Q),
            v: vec3(r, V),
            q_ref: vec3(r, Q_REF),
            vr: vec3(r, VR),
            e1: vec3(r, E1),
            e2: vec3(r, E2),
            margin1: vec3(r, MARGIN1),
            margin2: vec3(r, MARGIN2),
            tau,
            sat,
            unmet: vec3(r, UNMET),
            constraint_ok: r[CONSTRAINT_OK] >= 0.5,
            input_ok: r[INPUT_OK] >= 0.5,
            // The whole row (once a row was not, the run is not).
            finite: !self.finite || (full.len() == n && !full.iter().fold(false, |bad, x| bad | !x.is_finite())),
        };
        self.push_row(&row, false);
    }

    /// The metrics of the rows pushed. With no row every figure is NaN (and
    /// the flags are those of an empty run). If the last row is not at the
    /// spec's `t_end`, the trailing window was not the one the run's end
    /// defines and the RMS figures are NaN.
    pub fn finish(&self) -> RunMetrics {
        let n = self.rows;
        let last_t = self.prev.map_or(f64::NAN, |p| p.t);
        let last_sat = if self.prev.is_some() { self.prev_sat } else { [false; MAX_WHEELS] };
        let span = last_t - self.t0;
        let fraction = |s: &Sum, last: bool| {
            if n < 2 || !(last_t > self.t0) {
                if last {
                    1.0
                } else {
                    0.0
                }
            } else {
                s.value() / span
            }
        };
        let (rms_error_last, rms_window_s) = self.rms();
        let (margin1_min, margin2_min) = (self.margin1, self.margin2);
        let mut margin = f64::NAN;
        for &m in margin1_min.iter().chain(&margin2_min) {
            take_min(&mut margin, m, m.is_finite());
        }
        let sum3 = |s: &[Sum; 3]| [s[0].value(), s[1].value(), s[2].value()];
        let iae = sum3(&self.iae);
        let ise = sum3(&self.ise);
        let itae = sum3(&self.itae);
        let total = |v: &[f64; 3]| v[0] + v[1] + v[2];
        let r = &rms_error_last;
        let chattering = if n < 3 || !(last_t > self.t0) { 0.0 } else { self.variation.value() / span };
        let any_last = last_sat.iter().any(|&s| s);
        let w = self.wheels;
        let own_bad_rows = self.own_bad_rows as usize;
        let first_invalid_t = self.first_invalid.get();
        RunMetrics {
            rows: n,
            wheels: w,
            duration_s: span,
            e1_max_abs: self.e1,
            e2_max_abs: self.e2,
            margin1_min,
            margin2_min,
            margin_min: margin,
            constraint_held: own_bad_rows == 0 && first_invalid_t.is_none(),
            first_violation_t: self.first_violation.get(),
            first_invalid_t,
            own_constraint_held: own_bad_rows == 0,
            own_violation_rows: own_bad_rows,
            true_bounds_held: self.true_bad_rows == 0.0,
            true_violation_rows: self.true_bad_rows as usize,
            true_violation_time_s: self.true_bad_time.value(),
            first_true_violation_t: self.first_true_violation.get(),
            finite: self.finite,
            tracking_error_max_abs: self.err,
            velocity_error_max_abs: self.verr,
            rms_error_last,
            rms_error_last_total: libm::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]),
            rms_window_s,
            iae,
            iae_total: total(&iae),
            ise,
            ise_total: total(&ise),
            itae,
            itae_total: total(&itae),
            tau_max_abs: per_wheel(w, |k| self.tau_abs[k]),
            tau_peak: if self.tau_nan || n == 0 { f64::NAN } else { self.tau_peak },
            tau_min_observed: per_wheel(w, |k| self.tau_min[k]),
            tau_max_observed: per_wheel(w, |k| self.tau_max[k]),
            sat_fraction: fraction(&self.sat_any, any_last),
            sat_fraction_wheel: per_wheel(w, |k| fraction(&self.sat_wheel[k], last_sat[k])),
            control_energy: if n == 0 { f64::NAN } else { self.energy.value() },
            chattering: if n == 0 { f64::NAN } else { chattering },
        }
    }

    /// `(rms per axis, window length)` of the trailing window.
    fn rms(&self) -> ([f64; 3], f64) {
        let Some(last) = self.prev.filter(|p| p.t == self.spec.t_end && self.window_rows > 0) else {
            return ([f64::NAN; 3], f64::NAN);
        };
        let span = last.t - self.window_t0;
        if self.window_rows < 2 || !(span > 0.0) {
            return (last.abs_err, 0.0);
        }
        let s = self.window.map(|w| w.value());
        ([libm::sqrt(s[0] / span), libm::sqrt(s[1] / span), libm::sqrt(s[2] / span)], span)
    }
}

#[cfg(test)]
#[path = "lane_tests.rs"]
mod tests;
