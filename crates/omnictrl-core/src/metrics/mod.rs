//! Streamed metrics of a run: the scalar performance figures of a closed-loop
//! simulation, accumulated row by row while it runs, so that a study's run
//! needs no log.
//!
//! [`Accumulator`] is fed each row of a run exactly as the log records it
//! (the `f64` row of [`crate::log::write_row`] for the robot's wheel count,
//! in the order of [`crate::log::column`]: [`crate::log::COLUMNS`], then the
//! columns of wheels 4 to N) and [`Accumulator::finish`] returns the
//! [`RunMetrics`] the Python reference (`omnictrl.analysis.metrics.compute`)
//! computes from the whole log. The row conventions are that reference's:
//!
//! * row `k` holds the state at `t_k` and the torque applied over
//!   `[t_k, t_{k+1})`; the last row's torque is never applied;
//! * **torque integrals** (control energy) and **time fractions** (time
//!   saturated, time beyond the bounds) use the rectangle rule over the
//!   intervals, `sum_{k=0}^{n-2} f_k (t_{k+1} - t_k)`;
//! * **state-error integrals** (IAE, ISE, ITAE, the trailing RMS) use the
//!   trapezoid rule, `sum_k (f_k + f_{k+1}) / 2 (t_{k+1} - t_k)`;
//! * maxima and minima are over every row and ignore non-finite samples;
//!   integrals propagate them (a non-finite figure is reported as such).
//!
//! Every term of a sum is formed with the same operations, in the same
//! order, as the reference forms it, so each term is bit for bit the same;
//! the sums themselves are compensated (Neumaier), which makes them as close
//! to the exact sum as the reference's pairwise or sequential sums are, i.e.
//! within a few units in the last place of each other.
//!
//! [`ErrorSampler`] samples `|q - q_r|` at given times during the run (the
//! linear interpolation of `numpy.interp`), for error envelopes.
//!
//! [`LaneAccumulator`] and [`LaneErrorSampler`] do the same for a group of
//! runs in lockstep, one per lane of a [`crate::lanes::Lane`], with the
//! scalar results lane by lane, bit for bit.
//!
//! Per-wheel figures cover every wheel of the robot (3 to
//! [`MAX_WHEELS`]); sums over the wheels run in wheel order (1, 2, 3, then
//! 4 …), so that a three-wheeled robot's figures are those of the
//! three-wheeled layout bit for bit.
//!
//! Nothing here allocates or panics.

use crate::error::Error;
use crate::log::{n_columns, COLUMNS, N_COLUMNS};
use crate::real::Real;
use crate::sim::SimSpec;
use crate::wheels::{MAX_WHEELS, MIN_WHEELS};

mod envelope;
mod lanes;
mod run;

pub use envelope::ErrorSampler;
pub use lanes::{LaneAccumulator, LaneErrorSampler, LaneRow};
pub use run::simulate_metrics;

/// Default length of the trailing window of the RMS error, s.
pub const DEFAULT_RMS_WINDOW: f64 = 10.0;

const fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Index of a column of [`COLUMNS`] (`N_COLUMNS` if there is none, which the
/// constants below turn into a compile error).
const fn column(name: &str) -> usize {
    let mut i = 0;
    while i < N_COLUMNS {
        if same(COLUMNS[i].as_bytes(), name.as_bytes()) {
            return i;
        }
        i += 1;
    }
    N_COLUMNS
}

pub(super) const T: usize = column("t");
pub(super) const Q: usize = column("x");
const V: usize = column("vx");
pub(super) const Q_REF: usize = column("x_ref");
const VR: usize = column("vr_x");
const E1: usize = column("e1_x");
const E2: usize = column("e2_x");
const MARGIN1: usize = column("margin1_x");
const MARGIN2: usize = column("margin2_x");
const TAU: usize = column("tau_1");
const SAT: usize = column("sat_1");
const CONSTRAINT_OK: usize = column("constraint_ok");
const INPUT_OK: usize = column("input_ok");
// Every name exists and every vector's three columns are in the row (an
// out-of-range index fails to compile).
const _: [&str; 13] = [
    COLUMNS[T],
    COLUMNS[Q + 2],
    COLUMNS[V + 2],
    COLUMNS[Q_REF + 2],
    COLUMNS[VR + 2],
    COLUMNS[E1 + 2],
    COLUMNS[E2 + 2],
    COLUMNS[MARGIN1 + 2],
    COLUMNS[MARGIN2 + 2],
    COLUMNS[TAU + 2],
    COLUMNS[SAT + 2],
    COLUMNS[CONSTRAINT_OK],
    COLUMNS[INPUT_OK],
];

#[inline(always)]
pub(super) fn abs(x: f64) -> f64 {
    libm::fabs(x)
}

#[inline(always)]
fn vec3(row: &[f64; N_COLUMNS], at: usize) -> [f64; 3] {
    [row[at], row[at + 1], row[at + 2]]
}

#[inline(always)]
pub(super) fn diff3(row: &[f64; N_COLUMNS], a: usize, b: usize) -> [f64; 3] {
    [row[a] - row[b], row[a + 1] - row[b + 1], row[a + 2] - row[b + 2]]
}

/// A compensated (Neumaier) sum: `s + c` is the sum of the terms added to
/// within about one unit in the last place, independent of their number and
/// order. A non-finite term makes the sum non-finite, as a plain sum does.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sum {
    s: f64,
    c: f64,
}

impl Sum {
    /// Adds `x`.
    #[inline(always)]
    pub fn add(&mut self, x: f64) {
        let t = self.s + x;
        if abs(self.s) >= abs(x) {
            self.c += (self.s - t) + x;
        } else {
            self.c += (x - t) + self.s;
        }
        self.s = t;
    }

    /// The sum of the terms added so far (`0` for none).
    pub fn value(&self) -> f64 {
        if self.s.is_finite() {
            self.s + self.c
        } else {
            self.s
        }
    }
}

/// Running maximum or minimum of the finite samples of a signal (NaN while
/// there is none), as `nan_reduce` of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    value: f64,
    found: bool,
}

impl Extremum {
    const NONE: Extremum = Extremum { value: f64::NAN, found: false };

    /// Takes `x` into the maximum if it is finite.
    #[inline(always)]
    pub fn max(&mut self, x: f64) {
        if x.is_finite() && (!self.found || x > self.value) {
            self.value = x;
            self.found = true;
        }
    }

    /// Takes `x` into the minimum if it is finite.
    #[inline(always)]
    pub fn min(&mut self, x: f64) {
        if x.is_finite() && (!self.found || x < self.value) {
            self.value = x;
            self.found = true;
        }
    }

    /// The extremum, NaN if no finite sample was seen.
    pub fn get(&self) -> f64 {
        if self.found {
            self.value
        } else {
            f64::NAN
        }
    }
}

fn get3(e: &[Extremum; 3]) -> [f64; 3] {
    [e[0].get(), e[1].get(), e[2].get()]
}

/// `f(k)` for the first `wheels` wheels, zero past them.
#[inline(always)]
fn per_wheel(wheels: usize, f: impl Fn(usize) -> f64) -> [f64; MAX_WHEELS] {
    core::array::from_fn(|k| if k < wheels { f(k) } else { 0.0 })
}

/// The value of `row[i]`, NaN past its end.
#[inline(always)]
fn at(row: &[f64], i: usize) -> f64 {
    row.get(i).copied().unwrap_or(f64::NAN)
}

/// The first [`N_COLUMNS`] values of `row` (those of the three-wheeled
/// layout), NaN past its end.
pub(super) fn head(row: &[f64]) -> [f64; N_COLUMNS] {
    core::array::from_fn(|i| at(row, i))
}

fn sum3(s: &[Sum; 3]) -> [f64; 3] {
    [s[0].value(), s[1].value(), s[2].value()]
}

/// What the metrics of a run need to know before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSpec {
    /// Pose-error bounds `b1` (m, m, rad) of the true-bound test `|q - q_r| < b1`.
    pub b1: [f64; 3],
    /// Velocity-error bounds `b2` (m/s, m/s, rad/s) of the test `|V - V_r| < b2`.
    pub b2: [f64; 3],
    /// Time of the run's last row, s: where the RMS window ends.
    pub t_end: f64,
    /// Length of the trailing window of the RMS error, s (> 0).
    pub rms_window: f64,
}

impl MetricsSpec {
    /// The spec of a run of [`crate::sim::simulate`] with timing `sim`: its
    /// last row is at `t = n_steps dt`, computed as the simulator computes it.
    pub fn for_run<T: Real>(sim: &SimSpec<T>, b1: [f64; 3], b2: [f64; 3], rms_window: f64) -> Self {
        let t_end = (T::lit(sim.n_steps as f64) * sim.dt).to_f64_lossless();
        MetricsSpec { b1, b2, t_end, rms_window }
    }

    /// Checks `rms_window > 0` (infinity takes the whole run).
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.rms_window > 0.0) {
            return Err(Error::OutOfRange { field: "rms_window", index: None, value: self.rms_window, allowed: "> 0" });
        }
        Ok(())
    }

    /// First time inside the RMS window: a row at `t >= t_end - window - tol`
    /// with `tol = 1e-9 max(1, |t_end|)` is inside (the reference's
    /// `searchsorted(t, t_end - window - tol, side="left")`), so that a row
    /// at the window's nominal start counts despite rounding.
    fn window_start(&self) -> f64 {
        let tol = 1e-9 * f64::max(1.0, abs(self.t_end));
        self.t_end - self.rms_window - tol
    }
}

/// The metrics of a run. Per-axis arrays are in axis order `(x, y, theta)`,
/// per-wheel arrays in wheel order `(1, 2, …)`: the first
/// [`wheels`](Self::wheels) entries are the robot's wheels, the entries past
/// them are zero. A figure that is not finite
/// (NaN when a reduction saw no finite sample, or an integral of a
/// non-finite sample) is reported as is; front ends turn it into "none".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunMetrics {
    /// Rows seen.
    pub rows: usize,
    /// Wheels of the robot (3 to [`MAX_WHEELS`]): how many entries of each
    /// per-wheel array are used.
    pub wheels: usize,
    /// `t_end - t_0`, s.
    pub duration_s: f64,
    /// Peak `|e1_i|` (constrained position error), per axis.
    pub e1_max_abs: [f64; 3],
    /// Peak `|e2_i|` (constrained velocity error), per axis.
    pub e2_max_abs: [f64; 3],
    /// Smallest margin `b1_i - |e1_i|` the controller reported, per axis.
    pub margin1_min: [f64; 3],
    /// Smallest margin `b2_i - |e2_i|` the controller reported, per axis.
    pub margin2_min: [f64; 3],
    /// Smallest of the six margins above (NaN if none is finite).
    pub margin_min: f64,
    /// Every row has `constraint_ok` and `input_ok` set.
    pub constraint_held: bool,
    /// Time of the first row with `constraint_ok = 0`.
    pub first_violation_t: Option<f64>,
    /// Time of the first row with `input_ok = 0`.
    pub first_invalid_t: Option<f64>,
    /// Every row has `constraint_ok` set.
    pub own_constraint_held: bool,
    /// Rows with `constraint_ok = 0`.
    pub own_violation_rows: usize,
    /// `|q - q_r| < b1` and `|V - V_r| < b2` on every axis of every row.
    pub true_bounds_held: bool,
    /// Rows where a true error reaches its bound (or is not finite).
    pub true_violation_rows: usize,
    /// Time of those rows, each weighted by its interval `[t_k, t_{k+1})`, s.
    pub true_violation_time_s: f64,
    /// Time of the first such row.
    pub first_true_violation_t: Option<f64>,
    /// Every value of every row is finite.
    pub finite: bool,
    /// Peak `|q_i - q_r,i|` (not wrapped), per axis.
    pub tracking_error_max_abs: [f64; 3],
    /// Peak `|V_i - V_r,i|`, per axis.
    pub velocity_error_max_abs: [f64; 3],
    /// RMS of `q_i - q_r,i` over the trailing window, per axis:
    /// `sqrt(∫ e² dt / T)` (trapezoid rule), or `|e|` of the last row if
    /// the window holds a single sample.
    pub rms_error_last: [f64; 3],
    /// `sqrt(sum_i rms_error_last_i²)`.
    pub rms_error_last_total: f64,
    /// The window length `T` used, s (0 for a single sample).
    pub rms_window_s: f64,
    /// `∫ |q_i - q_r,i| dt`, per axis.
    pub iae: [f64; 3],
    /// Sum of `iae` over the axes.
    pub iae_total: f64,
    /// `∫ (q_i - q_r,i)² dt`, per axis.
    pub ise: [f64; 3],
    /// Sum of `ise` over the axes.
    pub ise_total: f64,
    /// `∫ t |q_i - q_r,i| dt`, per axis.
    pub itae: [f64; 3],
    /// Sum of `itae` over the axes.
    pub itae_total: f64,
    /// Peak `|sat(tau_i)|` over the finite samples, per wheel, N m.
    pub tau_max_abs: [f64; MAX_WHEELS],
    /// Peak `|sat(tau_i)|` over every row and wheel (NaN if any is NaN).
    pub tau_peak: f64,
    /// Smallest applied torque, per wheel, N m.
    pub tau_min_observed: [f64; MAX_WHEELS],
    /// Largest applied torque, per wheel, N m.
    pub tau_max_observed: [f64; MAX_WHEELS],
    /// Fraction of the time at least one wheel saturated.
    pub sat_fraction: f64,
    /// Fraction of the time wheel i saturated.
    pub sat_fraction_wheel: [f64; MAX_WHEELS],
    /// `∫ |sat(tau)|² dt` over every wheel (rectangle rule over the applied
    /// rows), N² m² s.
    pub control_energy: f64,
    /// `sum_i sum_{k=0}^{n-3} |tau_i,k+1 - tau_i,k| / (t_{n-1} - t_0)`: the
    /// total variation of the applied torque per second.
    pub chattering: f64,
}

/// What is kept of the previous row.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Previous {
    t: f64,
    abs_err: [f64; 3],
    sq_err: [f64; 3],
    t_abs_err: [f64; 3],
    tau: [f64; MAX_WHEELS],
    tau_sq: f64,
    sat: [bool; MAX_WHEELS],
    true_bad: bool,
    in_window: bool,
}

/// The streaming accumulator of [`RunMetrics`]: [`push`](Self::push) every
/// row in order, then [`finish`](Self::finish). A few hundred bytes, no
/// allocation; each row costs a few dozen floating-point operations.
///
/// The accumulator knows the robot's wheel count ([`with_wheels`](Self::with_wheels);
/// [`new`](Self::new) is for three wheels), which sets the row layout it reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accumulator {
    spec: MetricsSpec,
    wheels: usize,
    window_start: f64,
    rows: usize,
    t0: f64,
    prev: Option<Previous>,
    tau_before_prev: [f64; MAX_WHEELS],
    e1: [Extremum; 3],
    e2: [Extremum; 3],
    margin1: [Extremum; 3],
    margin2: [Extremum; 3],
    err: [Extremum; 3],
    verr: [Extremum; 3],
    tau_abs: [Extremum; MAX_WHEELS],
    tau_min: [Extremum; MAX_WHEELS],
    tau_max: [Extremum; MAX_WHEELS],
    tau_peak: f64,
    tau_nan: bool,
    own_bad_rows: usize,
    first_violation_t: Option<f64>,
    first_invalid_t: Option<f64>,
    true_bad_rows: usize,
    first_true_violation_t: Option<f64>,
    true_bad_time: Sum,
    finite: bool,
    iae: [Sum; 3],
    ise: [Sum; 3],
    itae: [Sum; 3],
    window: [Sum; 3],
    window_rows: usize,
    window_t0: f64,
    sat_any: Sum,
    sat_wheel: [Sum; MAX_WHEELS],
    energy: Sum,
    variation: Sum,
    last_abs_err: [f64; 3],
    last_t: f64,
    last_sat: [bool; MAX_WHEELS],
}

impl Accumulator {
    /// An accumulator for a run of a three-wheeled robot described by
    /// `spec` (checked): rows of [`N_COLUMNS`] values.
    pub fn new(spec: MetricsSpec) -> Result<Self, Error> {
        Self::with_wheels(spec, 3)
    }

    /// An accumulator for a run of a robot of `wheels` wheels (3 to
    /// [`MAX_WHEELS`]) described by `spec` (both checked): rows of
    /// [`n_columns`]`(wheels)` values.
    pub fn with_wheels(spec: MetricsSpec, wheels: usize) -> Result<Self, Error> {
        spec.validate()?;
        if !(MIN_WHEELS..=MAX_WHEELS).contains(&wheels) {
            return Err(Error::OutOfRange { field: "wheels", index: None, value: wheels as f64, allowed: "3 to 8" });
        }
        let none = [Extremum::NONE; 3];
        let none_wheel = [Extremum::NONE; MAX_WHEELS];
        Ok(Accumulator {
            window_start: spec.window_start(),
            spec,
            wheels,
            rows: 0,
            t0: f64::NAN,
            prev: None,
            tau_before_prev: [0.0; MAX_WHEELS],
            e1: none,
            e2: none,
            margin1: none,
            margin2: none,
            err: none,
            verr: none,
            tau_abs: none_wheel,
            tau_min: none_wheel,
            tau_max: none_wheel,
            tau_peak: f64::NEG_INFINITY,
            tau_nan: false,
            own_bad_rows: 0,
            first_violation_t: None,
            first_invalid_t: None,
            true_bad_rows: 0,
            first_true_violation_t: None,
            true_bad_time: Sum::default(),
            finite: true,
            iae: [Sum::default(); 3],
            ise: [Sum::default(); 3],
            itae: [Sum::default(); 3],
            window: [Sum::default(); 3],
            window_rows: 0,
            window_t0: f64::NAN,
            sat_any: Sum::default(),
            sat_wheel: [Sum::default(); MAX_WHEELS],
            energy: Sum::default(),
            variation: Sum::default(),
            last_abs_err: [f64::NAN; 3],
            last_t: f64::NAN,
            last_sat: [false; MAX_WHEELS],
        })
    }

    /// Wheels of the robot whose rows this accumulator reads.
    pub fn wheels(&self) -> usize {
        self.wheels
    }

    /// Rows pushed so far.
    pub fn rows(&self) -> usize {
        self.rows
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
        let row: &[f64; N_COLUMNS] = match full.first_chunk() {
            Some(h) => h,
            None => {
                padded = head(full);
                &padded
            }
        };
        let t = row[T];
        let err = diff3(row, Q, Q_REF);
        let verr = diff3(row, V, VR);
        // Wheels 1 to 3 in the three-wheeled layout, 4 to N after it: all
        // `tau_cmd_k`, then all `tau_k`, then all `sat_k`.
        let extra = w - 3;
        let mut tau = [0.0; MAX_WHEELS];
        let mut sat = [false; MAX_WHEELS];
        tau[..3].copy_from_slice(&vec3(row, TAU));
        sat[..3].copy_from_slice(&[row[SAT] >= 0.5, row[SAT + 1] >= 0.5, row[SAT + 2] >= 0.5]);
        for k in 3..w {
            tau[k] = at(full, N_COLUMNS + extra + (k - 3));
            sat[k] = at(full, N_COLUMNS + 2 * extra + (k - 3)) >= 0.5;
        }
        let abs_err = [abs(err[0]), abs(err[1]), abs(err[2])];
        let sq_err = [err[0] * err[0], err[1] * err[1], err[2] * err[2]];
        let t_abs_err = [t * abs_err[0], t * abs_err[1], t * abs_err[2]];
        // ((tau_1² + tau_2²) + tau_3²) + tau_4² …, the reference's row sum.
        let mut tau_sq = tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2];
        for x in &tau[3..w] {
            tau_sq += x * x;
        }
        let (b1, b2) = (&self.spec.b1, &self.spec.b2);
        let inside = (0..3).all(|i| abs(err[i]) < b1[i]) && (0..3).all(|i| abs(verr[i]) < b2[i]);
        let true_bad = !inside;
        let in_window = t >= self.window_start;

        // Peaks and smallest margins (finite samples only).
        for i in 0..3 {
            self.e1[i].max(abs(row[E1 + i]));
            self.e2[i].max(abs(row[E2 + i]));
            self.margin1[i].min(row[MARGIN1 + i]);
            self.margin2[i].min(row[MARGIN2 + i]);
            self.err[i].max(abs_err[i]);
            self.verr[i].max(abs(verr[i]));
        }
        for i in 0..w {
            self.tau_abs[i].max(abs(tau[i]));
            self.tau_min[i].min(tau[i]);
            self.tau_max[i].max(tau[i]);
            let a = abs(tau[i]);
            if a.is_nan() {
                self.tau_nan = true;
            } else if a > self.tau_peak {
                self.tau_peak = a;
            }
        }

        // Flags.
        if !(row[CONSTRAINT_OK] >= 0.5) {
            self.own_bad_rows += 1;
            self.first_violation_t.get_or_insert(t);
        }
        if !(row[INPUT_OK] >= 0.5) {
            self.first_invalid_t.get_or_insert(t);
        }
        if true_bad {
            self.true_bad_rows += 1;
            self.first_true_violation_t.get_or_insert(t);
        }
        if self.finite && (full.len() < n || !full.iter().all(|x| x.is_finite())) {
            self.finite = false;
        }

        // Integrals over the interval [t_prev, t] that this row closes.
        if let Some(p) = self.prev {
            let dt = t - p.t;
            for i in 0..3 {
                self.iae[i].add(0.5 * (abs_err[i] + p.abs_err[i]) * dt);
                self.ise[i].add(0.5 * (sq_err[i] + p.sq_err[i]) * dt);
                self.itae[i].add(0.5 * (t_abs_err[i] + p.t_abs_err[i]) * dt);
                if p.in_window {
                    self.window[i].add(0.5 * (sq_err[i] + p.sq_err[i]) * dt);
                }
            }
            for i in 0..w {
                if p.sat[i] {
                    self.sat_wheel[i].add(dt);
                }
            }
            if p.sat.iter().any(|&s| s) {
                self.sat_any.add(dt);
            }
            if p.true_bad {
                self.true_bad_time.add(dt);
            }
            self.energy.add(p.tau_sq * dt);
            // The previous row's torque was applied: its step from the one
            // before counts (the last row's torque never does).
            if self.rows >= 2 {
                for i in 0..w {
                    self.variation.add(abs(p.tau[i] - self.tau_before_prev[i]));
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
        self.prev = Some(Previous { t, abs_err, sq_err, t_abs_err, tau, tau_sq, sat, true_bad, in_window });
        self.last_abs_err = abs_err;
        self.last_t = t;
        self.last_sat = sat;
        self.rows += 1;
    }

    /// The metrics of the rows pushed. With no row every figure is NaN (and
    /// the flags are those of an empty run). If the last row is not at the
    /// spec's `t_end`, the trailing window was not the one the run's end
    /// defines and the RMS figures are NaN.
    pub fn finish(&self) -> RunMetrics {
        let n = self.rows;
        let span = self.last_t - self.t0;
        let fraction = |s: &Sum, last: bool| {
            if n < 2 || !(self.last_t > self.t0) {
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
        let margin1_min = get3(&self.margin1);
        let margin2_min = get3(&self.margin2);
        let mut margin = Extremum::NONE;
        for &m in margin1_min.iter().chain(&margin2_min) {
            margin.min(m);
        }
        let iae = sum3(&self.iae);
        let ise = sum3(&self.ise);
        let itae = sum3(&self.itae);
        let total = |v: &[f64; 3]| v[0] + v[1] + v[2];
        let r = &rms_error_last;
        let chattering = if n < 3 || !(self.last_t > self.t0) { 0.0 } else { self.variation.value() / span };
        let any_last = self.last_sat.iter().any(|&s| s);
        let w = self.wheels;
        RunMetrics {
            rows: n,
            wheels: w,
            duration_s: span,
            e1_max_abs: get3(&self.e1),
            e2_max_abs: get3(&self.e2),
            margin1_min,
            margin2_min,
            margin_min: margin.get(),
            constraint_held: self.own_bad_rows == 0 && self.first_invalid_t.is_none(),
            first_violation_t: self.first_violation_t,
            first_invalid_t: self.first_invalid_t,
            own_constraint_held: self.own_bad_rows == 0,
            own_violation_rows: self.own_bad_rows,
            true_bounds_held: self.true_bad_rows == 0,
            true_violation_rows: self.true_bad_rows,
            true_violation_time_s: self.true_bad_time.value(),
            first_true_violation_t: self.first_true_violation_t,
            finite: self.finite,
            tracking_error_max_abs: get3(&self.err),
            velocity_error_max_abs: get3(&self.verr),
            rms_error_last,
            rms_error_last_total: libm::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]),
            rms_window_s,
            iae,
            iae_total: total(&iae),
            ise,
            ise_total: total(&ise),
            itae,
            itae_total: total(&itae),
            tau_max_abs: per_wheel(w, |k| self.tau_abs[k].get()),
            tau_peak: if self.tau_nan || n == 0 { f64::NAN } else { self.tau_peak },
            tau_min_observed: per_wheel(w, |k| self.tau_min[k].get()),
            tau_max_observed: per_wheel(w, |k| self.tau_max[k].get()),
            sat_fraction: fraction(&self.sat_any, any_last),
            sat_fraction_wheel: per_wheel(w, |k| fraction(&self.sat_wheel[k], self.last_sat[k])),
            control_energy: if n == 0 { f64::NAN } else { self.energy.value() },
            chattering: if n == 0 { f64::NAN } else { chattering },
        }
    }

    /// `(rms per axis, window length)` of the trailing window.
    fn rms(&self) -> ([f64; 3], f64) {
        if self.rows == 0 || self.last_t != self.spec.t_end || self.window_rows == 0 {
            return ([f64::NAN; 3], f64::NAN);
        }
        let span = self.last_t - self.window_t0;
        if self.window_rows < 2 || !(span > 0.0) {
            return (self.last_abs_err, 0.0);
        }
        let s = sum3(&self.window);
        ([libm::sqrt(s[0] / span), libm::sqrt(s[1] / span), libm::sqrt(s[2] / span)], span)
    }
}

#[cfg(test)]
mod tests;
