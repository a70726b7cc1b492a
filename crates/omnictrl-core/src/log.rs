//! The flat row layout of a simulation log: one name per column, SI units.
//!
//! Front ends (Python, C) read a run as a `(rows, COLUMNS.len())` array; this
//! is the one place that layout is defined.
//!
//! The columns named after the paper's terms (`alpha_*`, `lambda2_*`, …)
//! hold the law's terms in the paper's layout ([`crate::LawTerms::paper_layout`]):
//! for a baseline, its body-velocity target in `alpha_*`, the sliding
//! variable in `lambda2_*`, zero where it has no such term.

use crate::linalg::Vec3;
use crate::real::Real;
use crate::sim::Record;
use crate::tracking::LawTerms;
use crate::wheels::MAX_WHEELS;

macro_rules! axes {
    ($p:literal) => {
        [concat!($p, "_x"), concat!($p, "_y"), concat!($p, "_theta")]
    };
}

const fn cat<const A: usize, const B: usize, const C: usize>(
    a: [&'static str; A],
    b: [&'static str; B],
) -> [&'static str; C] {
    let mut out = [""; C];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < C {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// Number of columns of a row of the paper's three-wheeled robot.
pub const N_COLUMNS: usize = 66;

/// Number of columns of a row of the robot with the most wheels.
pub const MAX_COLUMNS: usize = N_COLUMNS + 3 * (MAX_WHEELS - 3);

/// Number of columns of a row for a robot of `wheels` wheels: the
/// three-wheeled layout, then `tau_cmd`, `tau` and `sat` of wheels 4 to N.
pub const fn n_columns(wheels: usize) -> usize {
    let extra = wheels.saturating_sub(3);
    N_COLUMNS + 3 * extra
}

const HEAD: [&str; 13] =
    ["t", "x", "y", "theta", "vx", "vy", "omega", "x_ref", "y_ref", "theta_ref", "dx_ref", "dy_ref", "dtheta_ref"];
const VECS: [[&str; 3]; 12] = [
    axes!("vr"),
    axes!("e1"),
    axes!("e2"),
    axes!("alpha"),
    axes!("alpha_dot"),
    axes!("lambda1"),
    axes!("lambda2"),
    axes!("nn"),
    axes!("beta1"),
    axes!("beta2"),
    axes!("margin1"),
    axes!("margin2"),
];
const TAIL: [&str; 17] = [
    "tau_cmd_1",
    "tau_cmd_2",
    "tau_cmd_3",
    "tau_1",
    "tau_2",
    "tau_3",
    "sat_1",
    "sat_2",
    "sat_3",
    "d_x",
    "d_y",
    "d_theta",
    "constraint_ok",
    "input_ok",
    "unmet_x",
    "unmet_y",
    "unmet_theta",
];

/// Names of the columns of wheels 4 to 8, by quantity.
const MORE_WHEELS: [[&str; MAX_WHEELS - 3]; 3] = [
    ["tau_cmd_4", "tau_cmd_5", "tau_cmd_6", "tau_cmd_7", "tau_cmd_8"],
    ["tau_4", "tau_5", "tau_6", "tau_7", "tau_8"],
    ["sat_4", "sat_5", "sat_6", "sat_7", "sat_8"],
];

const fn flatten(v: [[&'static str; 3]; 12]) -> [&'static str; 36] {
    let mut out = [""; 36];
    let mut i = 0;
    while i < 36 {
        out[i] = v[i / 3][i % 3];
        i += 1;
    }
    out
}

/// Column names of the three-wheeled robot's rows, in order. Units: s; m, m,
/// rad; m/s, m/s, rad/s; N m for torques; m/s², m/s², rad/s² for the unmet
/// demand; 0/1 for flags (`sat_*`, `constraint_ok`, `input_ok`).
pub const COLUMNS: [&str; N_COLUMNS] = cat::<49, 17, 66>(cat::<13, 36, 49>(HEAD, flatten(VECS)), TAIL);

/// The name of column `i` of a row for a robot of `wheels` wheels (`None`
/// past the last column).
pub fn column(i: usize, wheels: usize) -> Option<&'static str> {
    if i < N_COLUMNS {
        return Some(COLUMNS[i]);
    }
    let extra = wheels.saturating_sub(3).min(MAX_WHEELS - 3);
    let j = i - N_COLUMNS;
    if j >= 3 * extra {
        return None;
    }
    Some(MORE_WHEELS[j / extra][j % extra])
}

/// Writes one record of a robot of `wheels` wheels as a row of `f64` in the
/// order of [`column`]; `row` holds at least [`n_columns`]`(wheels)` values
/// (a shorter one gets the first `row.len()`).
#[inline(always)]
pub fn write_row<T: Real>(rec: &Record<T>, wheels: usize, row: &mut [f64]) {
    let n = wheels.clamp(3, MAX_WHEELS);
    if let Some((head, more)) = row.split_first_chunk_mut::<N_COLUMNS>() {
        write_head(rec, head);
        write_more(rec, n, more);
        return;
    }
    let mut full = [0.0; MAX_COLUMNS];
    if let Some((head, more)) = full.split_first_chunk_mut::<N_COLUMNS>() {
        write_head(rec, head);
        write_more(rec, n, more);
    }
    let m = row.len().min(MAX_COLUMNS);
    row[..m].copy_from_slice(&full[..m]);
}

/// The cells of a row in order: each [`Cells::put`] fills the next one.
struct Cells<'a, const N: usize> {
    row: &'a mut [f64; N],
    next: usize,
}

impl<const N: usize> Cells<'_, N> {
    #[inline(always)]
    fn put<T: Real>(&mut self, x: T) {
        if let Some(cell) = self.row.get_mut(self.next) {
            *cell = x.to_f64_lossless();
        }
        self.next += 1;
    }

    #[inline(always)]
    fn put_all<T: Real>(&mut self, xs: &[T]) {
        for &x in xs {
            self.put(x);
        }
    }

    #[inline(always)]
    fn put3<T: Real>(&mut self, v: &Vec3<T>) {
        self.put(v[0]);
        self.put(v[1]);
        self.put(v[2]);
    }

    #[inline(always)]
    fn put_flags<T: Real>(&mut self, flags: &[bool]) {
        for &b in flags {
            self.put(flag::<T>(b));
        }
    }
}

/// A flag as a cell: 1 or 0.
#[inline(always)]
fn flag<T: Real>(b: bool) -> T {
    if b {
        T::one()
    } else {
        T::zero()
    }
}

/// The [`COLUMNS`] of a record: a fixed-size row, every cell at an index
/// known when compiled.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline)]
fn write_head<T: Real>(rec: &Record<T>, row: &mut [f64; N_COLUMNS]) {
    let r = &rec.out.report;
    let layout;
    let p = match &r.law {
        LawTerms::Paper(p) => p,
        other => {
            layout = other.paper_layout();
            &layout
        }
    };
    let mut cells = Cells { row, next: 0 };
    let (tau_cmd, tau, sat) = (&rec.out.tau_cmd, &rec.out.tau, &r.saturated);
    cells.put(rec.t);
    cells.put3(&rec.q);
    cells.put3(&rec.v);
    cells.put3(&rec.reference.q);
    cells.put3(&rec.reference.dq);
    cells.put3(&rec.vr);
    cells.put3(&r.e1);
    cells.put3(&r.e2);
    cells.put3(&p.alpha);
    cells.put3(&p.alpha_dot);
    cells.put3(&p.lambda1);
    cells.put3(&p.lambda2);
    cells.put3(&p.nn);
    cells.put3(&p.beta1);
    cells.put3(&p.beta2);
    cells.put3(&r.margin1);
    cells.put3(&r.margin2);
    cells.put3(&[tau_cmd[0], tau_cmd[1], tau_cmd[2]]);
    cells.put3(&[tau[0], tau[1], tau[2]]);
    cells.put3(&[flag::<T>(sat[0]), flag(sat[1]), flag(sat[2])]);
    cells.put3(&rec.d);
    cells.put(flag::<T>(r.constraint_ok));
    cells.put(flag::<T>(r.input_ok && r.finite_ok));
    cells.put3(&r.unmet);
}

/// The columns past [`COLUMNS`]: `tau_cmd`, `tau` and `sat` of wheels 4 to `n`.
#[inline(always)]
fn write_more<T: Real>(rec: &Record<T>, n: usize, more: &mut [f64]) {
    if n <= 3 {
        return;
    }
    let mut full = [0.0; MAX_COLUMNS - N_COLUMNS];
    let mut cells = Cells { row: &mut full, next: 0 };
    cells.put_all(&rec.out.tau_cmd[3..n]);
    cells.put_all(&rec.out.tau[3..n]);
    cells.put_flags::<T>(&rec.out.report.saturated[3..n]);
    let m = more.len().min(cells.next);
    more[..m].copy_from_slice(&full[..m]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_complete() {
        for (i, a) in COLUMNS.iter().enumerate() {
            assert!(!a.is_empty());
            for b in &COLUMNS[i + 1..] {
                assert_ne!(a, b);
            }
        }
        assert_eq!(COLUMNS[0], "t");
        assert_eq!(COLUMNS[13], "vr_x");
        assert_eq!(COLUMNS[N_COLUMNS - 4], "input_ok");
        assert_eq!(COLUMNS[N_COLUMNS - 1], "unmet_theta");
    }

    #[test]
    fn more_wheels_append_their_columns() {
        assert_eq!(n_columns(3), N_COLUMNS);
        assert_eq!(n_columns(MAX_WHEELS), MAX_COLUMNS);
        let names: [Option<&str>; 7] = core::array::from_fn(|k| column(N_COLUMNS + k, 5));
        assert_eq!(
            names,
            [Some("tau_cmd_4"), Some("tau_cmd_5"), Some("tau_4"), Some("tau_5"), Some("sat_4"), Some("sat_5"), None]
        );
        assert_eq!(column(N_COLUMNS, 3), None);
        assert_eq!(column(0, 8), Some("t"));
    }
}
