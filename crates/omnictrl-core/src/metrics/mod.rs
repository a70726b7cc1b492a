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
//! Both are written once, in the operations of a [`crate::lanes::Lane`] of
//! `f64`: `Accumulator<f64>` (the default) takes the log's rows, and
//! `Accumulator<A>` on wider lanes takes a group of runs in lockstep, one per
//! lane ([`LaneRow`], [`Accumulator::push_lanes`]), with the scalar results
//! lane by lane, bit for bit, since they are the same code
//! ([`Accumulator::lane`] hands one lane over as an `Accumulator<f64>`). The
//! same goes for [`ErrorSampler`].
//!
//! Per-wheel figures cover every wheel of the robot (3 to
//! [`MAX_WHEELS`]); sums over the wheels run in wheel order (1, 2, 3, then
//! 4 …), so that a three-wheeled robot's figures are those of the
//! three-wheeled layout bit for bit.
//!
//! Nothing here allocates or panics.

use crate::error::Error;
use crate::lanes::{Lane, LaneMask};
use crate::log::{COLUMNS, N_COLUMNS};
use crate::real::Real;
use crate::sim::SimSpec;
use crate::wheels::MAX_WHEELS;

mod accumulator;
mod envelope;
mod run;

pub use accumulator::{Accumulator, LaneRow};
pub use envelope::ErrorSampler;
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

const T: usize = column("t");
const Q: usize = column("x");
const V: usize = column("vx");
const Q_REF: usize = column("x_ref");
const VR: usize = column("vr_x");
const E1: usize = column("e1_x");
const E2: usize = column("e2_x");
const MARGIN1: usize = column("margin1_x");
const MARGIN2: usize = column("margin2_x");
const TAU: usize = column("tau_1");
const SAT: usize = column("sat_1");
const CONSTRAINT_OK: usize = column("constraint_ok");
const INPUT_OK: usize = column("input_ok");
const UNMET: usize = column("unmet_x");
// Every name exists and every vector's three columns are in the row (an
// out-of-range index fails to compile).
const _: [&str; 14] = [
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
    COLUMNS[UNMET + 2],
];

#[inline(always)]
fn vec3(row: &[f64; N_COLUMNS], at: usize) -> [f64; 3] {
    [row[at], row[at + 1], row[at + 2]]
}

/// A compensated (Neumaier) sum, one per lane: `s + c` is the sum of the
/// terms added to within about one unit in the last place, independent of
/// their number and order. A non-finite term makes the sum non-finite, as a
/// plain sum does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sum<A = f64> {
    s: A,
    c: A,
}

impl Default for Sum {
    fn default() -> Self {
        Sum::zero(0.0)
    }
}

impl<A: Lane<Scalar = f64>> Sum<A> {
    /// No term yet, in every lane (`like` is any value of `A`).
    pub fn zero(like: A) -> Self {
        let z = like.lit(0.0);
        Sum { s: z, c: z }
    }

    /// `(s + x, c + correction)`: the correction is `(s - t) + x` where
    /// `|s| >= |x|`, `(x - t) + s` elsewhere.
    #[inline(always)]
    fn added(&self, x: A) -> (A, A) {
        let t = self.s + x;
        let big = self.s.abs().ge(x.abs());
        let d = A::select(big, (self.s - t) + x, (x - t) + self.s);
        (t, self.c + d)
    }

    /// Adds `x` in every lane.
    #[inline(always)]
    pub fn add(&mut self, x: A) {
        (self.s, self.c) = self.added(x);
    }

    /// Adds `x` in the lanes of `m` (the others are left as they are).
    #[inline(always)]
    pub fn add_where(&mut self, m: A::Mask, x: A) {
        if m.any() {
            let (s, c) = self.added(x);
            self.s = A::select(m, s, self.s);
            self.c = A::select(m, c, self.c);
        }
    }

    /// The sum of lane `i`.
    pub fn lane(&self, i: usize) -> Sum {
        Sum { s: self.s.lane(i), c: self.c.lane(i) }
    }
}

impl Sum {
    /// The sum of the terms added so far (`0` for none).
    pub fn value(&self) -> f64 {
        if self.s.is_finite() {
            self.s + self.c
        } else {
            self.s
        }
    }
}

/// The value of `row[i]`, NaN past its end.
#[inline(always)]
fn at(row: &[f64], i: usize) -> f64 {
    row.get(i).copied().unwrap_or(f64::NAN)
}

/// The first [`N_COLUMNS`] values of `row` (those of the three-wheeled
/// layout), NaN past its end.
fn head(row: &[f64]) -> [f64; N_COLUMNS] {
    core::array::from_fn(|i| at(row, i))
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
        let tol = 1e-9 * f64::max(1.0, libm::fabs(self.t_end));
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

#[cfg(test)]
mod tests;
