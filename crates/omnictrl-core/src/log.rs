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

/// Number of columns of a row.
pub const N_COLUMNS: usize = 63;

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
const TAIL: [&str; 14] = [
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

/// Column names, in order. Units: s; m, m, rad; m/s, m/s, rad/s; N m for torques;
/// 0/1 for flags (`sat_*`, `constraint_ok`, `input_ok`).
pub const COLUMNS: [&str; N_COLUMNS] = cat::<49, 14, 63>(cat::<13, 36, 49>(HEAD, flatten(VECS)), TAIL);

/// Writes one record as a row of `f64` in the order of [`COLUMNS`].
pub fn write_row<T: Real>(rec: &Record<T>, row: &mut [f64; N_COLUMNS]) {
    let r = &rec.out.report;
    let p = r.law.paper_layout();
    let mut i = 0;
    let mut put = |x: T| {
        row[i] = x.to_f64_lossless();
        i += 1;
    };
    put(rec.t);
    let vecs: [&Vec3<T>; 18] = [
        &rec.q,
        &rec.v,
        &rec.reference.q,
        &rec.reference.dq,
        &rec.vr,
        &r.e1,
        &r.e2,
        &p.alpha,
        &p.alpha_dot,
        &p.lambda1,
        &p.lambda2,
        &p.nn,
        &p.beta1,
        &p.beta2,
        &r.margin1,
        &r.margin2,
        &rec.out.tau_cmd,
        &rec.out.tau,
    ];
    for v in vecs {
        for &x in v {
            put(x);
        }
    }
    let flag = |b: bool| if b { T::one() } else { T::zero() };
    for &s in &r.saturated {
        put(flag(s));
    }
    for &x in &rec.d {
        put(x);
    }
    put(flag(r.constraint_ok));
    put(flag(r.input_ok && r.finite_ok));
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
        assert_eq!(COLUMNS[N_COLUMNS - 1], "input_ok");
    }
}
