//! The streamed metrics of a group of runs advanced in lockstep, one run per
//! lane of a [`Lane`] (the batch simulator's SIMD lanes, or `f64` for one).
//!
//! [`LaneAccumulator`] is [`Accumulator`] written in lane operations: every
//! term is formed with the same operations, in the same order, and every
//! branch of the scalar accumulator is a select (or, for what is rarely
//! needed, work done only when some lane needs it), so lane `i` holds bit
//! for bit the state the scalar accumulator would hold had it been fed the
//! log rows of run `i`. [`LaneAccumulator::lane`] hands that state over as
//! an [`Accumulator`], whose [`Accumulator::finish`] then computes the
//! figures: there is one post-processing, the scalar one.
//!
//! The rows of a group share their times (`t` is one number), and so the
//! RMS window (`t_end`, `rms_window`) is the same for every lane; the bounds
//! `b1`, `b2` of the true-bound test may differ per lane
//! ([`LaneAccumulator::with_bounds`]).
//!
//! The lanes hold three wheels, those of the paper's robot (the one robot
//! the batch runs on lanes): [`LaneAccumulator::lane`] hands over the state
//! of an accumulator of three wheels ([`Accumulator::new`]), and the
//! [`RunMetrics`] it gives have `wheels = 3`.
//!
//! [`LaneErrorSampler`] is [`super::ErrorSampler`] for a group of lanes.

use super::envelope::interpolate;
use super::{Accumulator, Extremum, MetricsSpec, Previous, RunMetrics, Sum};
use crate::error::Error;
use crate::lanes::{Lane, LaneMask, V3};
use crate::wheels::{MAX_WHEELS, MIN_WHEELS};

/// What one row contributes to the metrics of a group of lanes, as the log
/// would record it (f64): lane `i` of each field is the value of run `i`.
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
    /// Applied (saturated) wheel torques, N m (the accumulator's wheel
    /// count of them; zero past it).
    pub tau: [A; MAX_WHEELS],
    /// Whether each wheel saturated (the log's `sat_i >= 0.5`; false past
    /// the wheel count).
    pub sat: [A::Mask; MAX_WHEELS],
    /// The controller's own constraint held (the log's `constraint_ok >= 0.5`).
    pub constraint_ok: A::Mask,
    /// The controller's input was valid (the log's `input_ok >= 0.5`).
    pub input_ok: A::Mask,
    /// Every value the log row would hold is finite.
    pub finite: A::Mask,
}

/// Compensated (Neumaier) sums, one per lane: [`Sum`] with the branch on
/// `|s| >= |x|` as a select.
#[derive(Debug, Clone, Copy)]
struct Sums<A> {
    s: A,
    c: A,
}

impl<A: Lane<Scalar = f64>> Sums<A> {
    fn zero(like: A) -> Self {
        let z = like.lit(0.0);
        Sums { s: z, c: z }
    }

    /// `(s + x, c + correction)`, as [`Sum::add`] forms them.
    #[inline(always)]
    fn added(&self, x: A) -> (A, A) {
        let t = self.s + x;
        let big = self.s.abs().ge(x.abs());
        let d = A::select(big, (self.s - t) + x, (x - t) + self.s);
        (t, self.c + d)
    }

    /// Adds `x` in every lane.
    #[inline(always)]
    fn add(&mut self, x: A) {
        (self.s, self.c) = self.added(x);
    }

    /// Adds `x` in the lanes of `m` (the others are left as they are).
    #[inline(always)]
    fn add_where(&mut self, m: A::Mask, x: A) {
        if m.any() {
            let (s, c) = self.added(x);
            self.s = A::select(m, s, self.s);
            self.c = A::select(m, c, self.c);
        }
    }

    fn lane(&self, i: usize) -> Sum {
        Sum { s: self.s.lane(i), c: self.c.lane(i) }
    }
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

    fn lane(&self, i: usize) -> Option<f64> {
        if self.found.lane(i) {
            Some(self.t.lane(i))
        } else {
            None
        }
    }
}

/// [`Extremum::max`] per lane. An extremum is kept as its value alone, NaN
/// while no finite sample was seen (so "not found" is "NaN", and
/// `!(x <= value)` is "none yet or `x > value`"); `finite` is whether `x`
/// is finite.
#[inline(always)]
fn take_max<A: Lane>(value: &mut A, x: A, finite: A::Mask) {
    *value = A::select(finite & !x.le(*value), x, *value);
}

/// [`Extremum::min`] per lane (see [`take_max`]).
#[inline(always)]
fn take_min<A: Lane>(value: &mut A, x: A, finite: A::Mask) {
    *value = A::select(finite & !x.ge(*value), x, *value);
}

fn extrema<A: Lane<Scalar = f64>>(v: &V3<A>, i: usize) -> [Extremum; 3] {
    core::array::from_fn(|k| {
        let value = v[k].lane(i);
        Extremum { value, found: !value.is_nan() }
    })
}

/// The extrema of the first `w` wheels of lane `i`, the others without a sample.
fn wheel_extrema<A: Lane<Scalar = f64>>(v: &[A; MAX_WHEELS], w: usize, i: usize) -> [Extremum; MAX_WHEELS] {
    core::array::from_fn(|k| {
        let value = v[k].lane(i);
        if k < w {
            Extremum { value, found: !value.is_nan() }
        } else {
            Extremum::NONE
        }
    })
}

/// Lane `i` of every wheel.
fn wheel_lanes<A: Lane<Scalar = f64>>(v: &[A; MAX_WHEELS], i: usize) -> [f64; MAX_WHEELS] {
    core::array::from_fn(|k| v[k].lane(i))
}

fn lane3<A: Lane<Scalar = f64>>(v: &V3<A>, i: usize) -> [f64; 3] {
    [v[0].lane(i), v[1].lane(i), v[2].lane(i)]
}

/// The wheels' flags of lane `i`.
fn wheel_mask<M: LaneMask>(m: &[M; MAX_WHEELS], i: usize) -> [bool; MAX_WHEELS] {
    core::array::from_fn(|k| m[k].lane(i))
}

/// What is kept of the previous row (the lanes' `Previous`).
#[derive(Debug, Clone, Copy)]
struct LanePrevious<A: Lane<Scalar = f64>> {
    t: f64,
    abs_err: V3<A>,
    sq_err: V3<A>,
    t_abs_err: V3<A>,
    tau: [A; MAX_WHEELS],
    tau_sq: A,
    sat: [A::Mask; MAX_WHEELS],
    true_bad: A::Mask,
    in_window: bool,
}

/// The streaming accumulator of the [`RunMetrics`] of each lane of a group
/// of runs in lockstep: [`push`](Self::push) every row in order, then
/// [`finish`](Self::finish) each lane. Lane `i` gives bit for bit what an
/// [`Accumulator`] gives when fed run `i`'s log rows.
///
/// Every lane of a group shares the row times and the spec's `t_end` and
/// `rms_window` (the batch groups runs accordingly); the bounds may differ
/// per lane. Nothing allocates; a row costs a few hundred lane operations
/// and no per-lane scalar work.
#[derive(Debug, Clone, Copy)]
pub struct LaneAccumulator<A: Lane<Scalar = f64>> {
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
    prev: Option<LanePrevious<A>>,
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
    own_bad_rows: A,
    first_violation: First<A>,
    first_invalid: First<A>,
    true_bad_rows: A,
    first_true_violation: First<A>,
    true_bad_time: Sums<A>,
    finite: A::Mask,
    iae: [Sums<A>; 3],
    ise: [Sums<A>; 3],
    itae: [Sums<A>; 3],
    window: [Sums<A>; 3],
    window_rows: usize,
    window_t0: f64,
    sat_any: Sums<A>,
    sat_wheel: [Sums<A>; MAX_WHEELS],
    energy: Sums<A>,
    variation: Sums<A>,
}

impl<A: Lane<Scalar = f64>> LaneAccumulator<A> {
    /// An accumulator for a group of runs described by `spec` (checked),
    /// the same for every lane; `like` is any value of `A` (it provides the
    /// instruction set of the constants).
    pub fn new(spec: MetricsSpec, like: A) -> Result<Self, Error> {
        let splat = |b: [f64; 3]| [like.splat(b[0]), like.splat(b[1]), like.splat(b[2])];
        Self::with_bounds(spec, splat(spec.b1), splat(spec.b2))
    }

    /// As [`new`](Self::new), with bounds `b1`, `b2` per lane (those of
    /// `spec` are not used): lane `i` is the run of `spec` with the bounds of
    /// lane `i`.
    pub fn with_bounds(spec: MetricsSpec, b1: V3<A>, b2: V3<A>) -> Result<Self, Error> {
        spec.validate()?;
        let like = b1[0];
        let nan = like.lit(f64::NAN);
        let none = [nan; 3];
        let zero = like.lit(0.0);
        Ok(LaneAccumulator {
            window_start: spec.window_start(),
            spec,
            wheels: 3,
            b1,
            b2,
            one: like.lit(1.0),
            half: like.lit(0.5),
            inf: like.lit(f64::INFINITY),
            rows: 0,
            t0: f64::NAN,
            prev: None,
            tau_before_prev: [zero; MAX_WHEELS],
            e1: none,
            e2: none,
            margin1: none,
            margin2: none,
            err: none,
            verr: none,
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
            true_bad_time: Sums::zero(like),
            finite: like.mask(true),
            iae: [Sums::zero(like); 3],
            ise: [Sums::zero(like); 3],
            itae: [Sums::zero(like); 3],
            window: [Sums::zero(like); 3],
            window_rows: 0,
            window_t0: f64::NAN,
            sat_any: Sums::zero(like),
            sat_wheel: [Sums::zero(like); MAX_WHEELS],
            energy: Sums::zero(like),
            variation: Sums::zero(like),
        })
    }

    /// This accumulator for a robot of `wheels` wheels (3 to
    /// [`MAX_WHEELS`]; [`new`](Self::new) and [`with_bounds`](Self::with_bounds)
    /// are for three), whose rows carry that many torques and flags.
    pub fn with_wheels(self, wheels: usize) -> Result<Self, Error> {
        if !(MIN_WHEELS..=MAX_WHEELS).contains(&wheels) {
            return Err(Error::OutOfRange { field: "wheels", index: None, value: wheels as f64, allowed: "3 to 8" });
        }
        Ok(LaneAccumulator { wheels, ..self })
    }

    /// Rows pushed so far (the same for every lane).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Takes the next row of the group (times strictly increasing).
    ///
    /// Inlined always, so that it is compiled with the instruction set of
    /// the caller's vectorised context (`pulp`'s `with_simd`).
    #[inline(always)]
    pub fn push(&mut self, row: &LaneRow<A>) {
        let t = row.t;
        let ts = self.one.splat(t);
        let err = sub3(&row.q, &row.q_ref);
        let verr = sub3(&row.v, &row.vr);
        let tau = row.tau;
        let abs_err = [err[0].abs(), err[1].abs(), err[2].abs()];
        let abs_verr = [verr[0].abs(), verr[1].abs(), verr[2].abs()];
        let sq_err = [err[0] * err[0], err[1] * err[1], err[2] * err[2]];
        let t_abs_err = [ts * abs_err[0], ts * abs_err[1], ts * abs_err[2]];
        let w = self.wheels;
        // ((tau_1² + tau_2²) + tau_3²) + tau_4² …, as the scalar accumulator sums.
        let mut tau_sq = tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2];
        for x in &tau[3..w] {
            tau_sq = tau_sq + *x * *x;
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
        // whether `x` is finite.
        let inf = self.inf;
        for i in 0..3 {
            let a = row.e1[i].abs();
            take_max(&mut self.e1[i], a, a.lt(inf));
            let a = row.e2[i].abs();
            take_max(&mut self.e2[i], a, a.lt(inf));
            let m = row.margin1[i];
            take_min(&mut self.margin1[i], m, m.abs().lt(inf));
            let m = row.margin2[i];
            take_min(&mut self.margin2[i], m, m.abs().lt(inf));
            take_max(&mut self.err[i], abs_err[i], abs_err[i].lt(inf));
            take_max(&mut self.verr[i], abs_verr[i], abs_verr[i].lt(inf));
        }
        for i in 0..w {
            let a = tau[i].abs();
            let finite = a.lt(inf);
            take_max(&mut self.tau_abs[i], a, finite);
            take_min(&mut self.tau_min[i], tau[i], finite);
            take_max(&mut self.tau_max[i], tau[i], finite);
            // NaN is the one value not `<=` itself; `a > peak` is false for it.
            self.tau_nan = self.tau_nan | !a.le(a);
            self.tau_peak = A::select(a.gt(self.tau_peak), a, self.tau_peak);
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
        self.finite = self.finite & row.finite;

        // Integrals over the interval [t_prev, t] that this row closes.
        if let Some(p) = &self.prev {
            let dt = self.one.splat(t - p.t);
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
            let mut any = p.sat[0];
            for i in 0..w {
                self.sat_wheel[i].add_where(p.sat[i], dt);
                any = any | p.sat[i];
            }
            self.sat_any.add_where(any, dt);
            self.true_bad_time.add_where(p.true_bad, dt);
            self.energy.add(p.tau_sq * dt);
            if self.rows >= 2 {
                for i in 0..w {
                    self.variation.add((p.tau[i] - self.tau_before_prev[i]).abs());
                }
            }
            self.tau_before_prev = p.tau;
        } else {
            self.t0 = t;
        }
        if in_window {
            if self.window_rows == 0 {
                self.window_t0 = t;
            }
            self.window_rows += 1;
        }
        self.prev =
            Some(LanePrevious { t, abs_err, sq_err, t_abs_err, tau, tau_sq, sat: row.sat, true_bad, in_window });
        self.rows += 1;
    }

    /// The state of lane `i` as the [`Accumulator`] fed run `i`'s log rows
    /// holds it (bit for bit): it can be finished, or fed further rows of
    /// that run alone. Lane `i` must be below the width `A::WIDTH` (past it
    /// every number is NaN and every flag false: no run's state).
    pub fn lane(&self, i: usize) -> Accumulator {
        let b = |v: &V3<A>| lane3(v, i);
        let spec = MetricsSpec { b1: b(&self.b1), b2: b(&self.b2), ..self.spec };
        let prev = self.prev.as_ref().map(|p| Previous {
            t: p.t,
            abs_err: b(&p.abs_err),
            sq_err: b(&p.sq_err),
            t_abs_err: b(&p.t_abs_err),
            tau: wheel_lanes(&p.tau, i),
            tau_sq: p.tau_sq.lane(i),
            sat: wheel_mask(&p.sat, i),
            true_bad: p.true_bad.lane(i),
            in_window: p.in_window,
        });
        let sums = |s: &[Sums<A>; 3]| [s[0].lane(i), s[1].lane(i), s[2].lane(i)];
        let w = self.wheels;
        let wheel_sums =
            |s: &[Sums<A>; MAX_WHEELS]| core::array::from_fn(|k| if k < w { s[k].lane(i) } else { Sum::default() });
        Accumulator {
            spec,
            wheels: w,
            window_start: self.window_start,
            rows: self.rows,
            t0: self.t0,
            prev,
            tau_before_prev: wheel_lanes(&self.tau_before_prev, i),
            e1: extrema(&self.e1, i),
            e2: extrema(&self.e2, i),
            margin1: extrema(&self.margin1, i),
            margin2: extrema(&self.margin2, i),
            err: extrema(&self.err, i),
            verr: extrema(&self.verr, i),
            tau_abs: wheel_extrema(&self.tau_abs, w, i),
            tau_min: wheel_extrema(&self.tau_min, w, i),
            tau_max: wheel_extrema(&self.tau_max, w, i),
            tau_peak: self.tau_peak.lane(i),
            tau_nan: self.tau_nan.lane(i),
            // Counts of rows, exact in f64 below 2^53.
            own_bad_rows: self.own_bad_rows.lane(i) as usize,
            first_violation_t: self.first_violation.lane(i),
            first_invalid_t: self.first_invalid.lane(i),
            true_bad_rows: self.true_bad_rows.lane(i) as usize,
            first_true_violation_t: self.first_true_violation.lane(i),
            true_bad_time: self.true_bad_time.lane(i),
            finite: self.finite.lane(i),
            iae: sums(&self.iae),
            ise: sums(&self.ise),
            itae: sums(&self.itae),
            window: sums(&self.window),
            window_rows: self.window_rows,
            window_t0: self.window_t0,
            sat_any: self.sat_any.lane(i),
            sat_wheel: wheel_sums(&self.sat_wheel),
            energy: self.energy.lane(i),
            variation: self.variation.lane(i),
            last_abs_err: self.prev.as_ref().map_or([f64::NAN; 3], |p| b(&p.abs_err)),
            last_t: self.prev.as_ref().map_or(f64::NAN, |p| p.t),
            last_sat: self.prev.as_ref().map_or([false; MAX_WHEELS], |p| wheel_mask(&p.sat, i)),
        }
    }

    /// The metrics of lane `i` (below `A::WIDTH`): [`Accumulator::finish`]
    /// of [`lane(i)`](Self::lane).
    pub fn finish(&self, i: usize) -> RunMetrics {
        self.lane(i).finish()
    }
}

/// [`super::ErrorSampler`] for a group of lanes: samples `|q_i - q_r,i|` of
/// each of the first `lanes` lanes at given times while the group runs, with
/// the same results, lane by lane, as a scalar sampler fed that lane's run.
///
/// The samples of lane `l` are `out[l * times.len()..(l + 1) * times.len()]`
/// (one run after the other). Only a row that passes a sample time costs
/// per-lane work.
#[derive(Debug)]
pub struct LaneErrorSampler<'a, A: Lane<Scalar = f64>> {
    times: &'a [f64],
    out: &'a mut [[f64; 3]],
    lanes: usize,
    next: usize,
    prev: Option<(f64, V3<A>)>,
}

impl<'a, A: Lane<Scalar = f64>> LaneErrorSampler<'a, A> {
    /// A sampler of the first `lanes` lanes (at most `A::WIDTH`) writing the
    /// samples at `times` (finite, non-decreasing) into `out`
    /// (`lanes * times.len()` rows, lane after lane).
    pub fn new(times: &'a [f64], out: &'a mut [[f64; 3]], lanes: usize) -> Result<Self, Error> {
        if lanes > A::WIDTH {
            return Err(Error::OutOfRange {
                field: "lanes",
                index: None,
                value: lanes as f64,
                allowed: "at most the lane width",
            });
        }
        if Some(out.len()) != times.len().checked_mul(lanes) {
            return Err(Error::WrongCount {
                field: "t_grid",
                given: out.len(),
                items: "output rows",
                per: "time and lane",
                expected: times.len().saturating_mul(lanes),
            });
        }
        super::envelope::check_times(times)?;
        Ok(LaneErrorSampler { times, out, lanes, next: 0, prev: None })
    }

    /// Takes the next row of the group (times strictly increasing).
    #[inline]
    pub fn push(&mut self, row: &LaneRow<A>) {
        let t = row.t;
        let (q, r) = (&row.q, &row.q_ref);
        let y = [(q[0] - r[0]).abs(), (q[1] - r[1]).abs(), (q[2] - r[2]).abs()];
        let n = self.times.len();
        while self.next < n && self.times[self.next] < t {
            let x = self.times[self.next];
            for l in 0..self.lanes {
                let yl = lane3(&y, l);
                self.out[l * n + self.next] = match &self.prev {
                    // Before the first row: its value.
                    None => yl,
                    Some((tp, yp)) => {
                        let yp = lane3(yp, l);
                        if x == *tp {
                            yp
                        } else {
                            interpolate(x, *tp, &yp, t, &yl)
                        }
                    }
                };
            }
            self.next += 1;
        }
        self.prev = Some((t, y));
    }

    /// Fills the times at or after the last row with its value; returns how
    /// many sample times were written (all of them once a row was pushed).
    pub fn finish(&mut self) -> usize {
        let n = self.times.len();
        if let Some((_, y)) = &self.prev {
            while self.next < n {
                for l in 0..self.lanes {
                    self.out[l * n + self.next] = lane3(y, l);
                }
                self.next += 1;
            }
        }
        self.next
    }
}

#[cfg(test)]
#[path = "lane_tests.rs"]
mod tests;

/// `a - b`.
#[inline(always)]
fn sub3<A: Lane>(a: &V3<A>, b: &V3<A>) -> V3<A> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
