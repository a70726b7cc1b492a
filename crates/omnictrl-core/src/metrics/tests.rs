//! Tests of the accumulator and the envelope sampler against hand-computed figures.

use super::*;
use crate::log::n_columns;

/// A row with the given time, true error `q - q_r = err`, velocity error
/// `verr`, torques, saturation and flags; `e1 = err`, `e2 = verr`, the
/// margins `0.5 - |e|`.
fn row(t: f64, err: [f64; 3], verr: [f64; 3], tau: [f64; 3], sat: [bool; 3], ok: bool) -> [f64; N_COLUMNS] {
    let mut r = [0.0; N_COLUMNS];
    r[T] = t;
    for i in 0..3 {
        r[Q + i] = err[i];
        r[Q_REF + i] = 0.0;
        r[V + i] = verr[i];
        r[VR + i] = 0.0;
        r[E1 + i] = err[i];
        r[E2 + i] = verr[i];
        r[MARGIN1 + i] = 0.5 - err[i].abs();
        r[MARGIN2 + i] = 0.5 - verr[i].abs();
        r[TAU + i] = tau[i];
        r[SAT + i] = if sat[i] { 1.0 } else { 0.0 };
    }
    r[CONSTRAINT_OK] = if ok { 1.0 } else { 0.0 };
    r[INPUT_OK] = 1.0;
    r
}

fn spec(t_end: f64, window: f64) -> MetricsSpec {
    MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end, rms_window: window }
}

fn run(rows: &[[f64; N_COLUMNS]], window: f64) -> RunMetrics {
    let t_end = rows.last().map_or(0.0, |r| r[T]);
    let mut acc = Accumulator::new(spec(t_end, window)).unwrap();
    for r in rows {
        acc.push(r);
    }
    acc.finish()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn column_indices_name_their_columns() {
    let names = [
        (T, "t"),
        (Q, "x"),
        (V, "vx"),
        (Q_REF, "x_ref"),
        (VR, "vr_x"),
        (E1, "e1_x"),
        (E2, "e2_x"),
        (MARGIN1, "margin1_x"),
        (MARGIN2, "margin2_theta"),
        (TAU, "tau_1"),
        (SAT, "sat_1"),
        (CONSTRAINT_OK, "constraint_ok"),
        (INPUT_OK, "input_ok"),
    ];
    for (i, name) in names {
        if name == "margin2_theta" {
            assert_eq!(COLUMNS[i + 2], name);
        } else {
            assert_eq!(COLUMNS[i], name);
        }
    }
    assert_eq!(COLUMNS[Q + 2], "theta");
    assert_eq!(COLUMNS[V + 2], "omega");
    assert_eq!(COLUMNS[Q_REF + 2], "theta_ref");
    assert_eq!(COLUMNS[VR + 2], "vr_theta");
    assert_eq!(COLUMNS[TAU + 2], "tau_3");
    assert_eq!(COLUMNS[SAT + 2], "sat_3");
}

#[test]
fn compensated_sum_is_exact_where_a_plain_one_is_not() {
    let mut s = Sum::default();
    for x in [1e16, 1.0, 1.0, -1e16] {
        s.add(x);
    }
    assert_eq!(s.value(), 2.0);
    let mut s = Sum::default();
    for _ in 0..1_000_000 {
        s.add(0.1);
    }
    assert_eq!(s.value(), 100_000.0);
    let mut s = Sum::default();
    s.add(f64::INFINITY);
    s.add(1.0);
    assert_eq!(s.value(), f64::INFINITY);
    s.add(f64::NAN);
    assert!(s.value().is_nan());
}

#[test]
fn extrema_ignore_non_finite_samples() {
    use accumulator::{take_max, take_min};
    let mut e = f64::NAN;
    take_max(&mut e, f64::NAN, false);
    take_max(&mut e, f64::INFINITY, false);
    assert!(e.is_nan());
    for x in [-3.0, 2.0, f64::NAN] {
        take_max(&mut e, x, x.is_finite());
    }
    assert_eq!(e, 2.0);
    let mut m = f64::NAN;
    for x in [1.0, f64::NEG_INFINITY, -1.0] {
        take_min(&mut m, x, x.is_finite());
    }
    assert_eq!(m, -1.0);
}

#[test]
fn integrals_by_hand() {
    // err_x = 0, 1, 2 at t = 0, 1, 3: IAE = 0.5 + 3, ISE = 0.5 + 5, ITAE = 0.5 + 7.
    let z = [0.0; 3];
    let rows = [
        row(0.0, [0.0, 0.0, 0.0], z, [1.0, 0.0, 0.0], [false; 3], true),
        row(1.0, [1.0, 0.0, 0.0], z, [2.0, 0.0, 0.0], [true, false, false], true),
        row(3.0, [2.0, 0.0, 0.0], z, [-1.0, 0.0, 0.0], [false; 3], true),
    ];
    let m = run(&rows, 100.0);
    assert_eq!(m.iae, [3.5, 0.0, 0.0]);
    assert_eq!(m.ise, [5.5, 0.0, 0.0]);
    assert_eq!(m.itae, [7.5, 0.0, 0.0]);
    assert_eq!(m.iae_total, 3.5);
    assert_eq!(m.duration_s, 3.0);
    // Rectangle rule: tau_0 over [0, 1), tau_1 over [1, 3); the last row is never applied.
    assert_eq!(m.control_energy, 1.0 + 4.0 * 2.0);
    // Row 1 saturated for 2 s of 3.
    assert!(close(m.sat_fraction, 2.0 / 3.0));
    assert_eq!(m.sat_fraction_wheel[1], 0.0);
    // One applied step |2 - 1| over 3 s (the last row's -1 is not applied).
    assert!(close(m.chattering, 1.0 / 3.0));
    assert_eq!(m.tau_peak, 2.0);
    assert_eq!(m.tau_min_observed[0], -1.0);
    // Errors beyond b1 = 0.5 on rows 1 and 2: 2 s (row 2 has no interval).
    assert_eq!(m.true_violation_rows, 2);
    assert_eq!(m.true_violation_time_s, 2.0);
    assert_eq!(m.first_true_violation_t, Some(1.0));
    assert!(m.own_constraint_held && m.constraint_held && !m.true_bounds_held);
    // The window is longer than the run: the whole run, sqrt(ISE / 3).
    assert_eq!(m.rms_window_s, 3.0);
    assert!(close(m.rms_error_last[0], (5.5f64 / 3.0).sqrt()));
}

#[test]
fn trailing_window_starts_at_the_row_on_its_edge() {
    // Rows at t = 0..=10; a window of 4 s starts at the row t = 6 despite
    // rounding of t_end - window.
    let rows: [[f64; N_COLUMNS]; 11] =
        core::array::from_fn(|k| row(k as f64, [k as f64 * 0.01, 0.0, 0.0], [0.0; 3], [0.0; 3], [false; 3], true));
    let m = run(&rows, 4.0);
    assert_eq!(m.rms_window_s, 4.0);
    let ise: f64 = (6..10).map(|k| 0.5 * (f64::powi(k as f64 * 0.01, 2) + f64::powi((k + 1) as f64 * 0.01, 2))).sum();
    assert!(close(m.rms_error_last[0], (ise / 4.0).sqrt()));
    // A window shorter than one interval holds one row: |e| of the last row.
    let m = run(&rows, 0.5);
    assert_eq!(m.rms_window_s, 0.0);
    assert_eq!(m.rms_error_last[0], 0.1);
}

#[test]
fn a_single_row_and_the_flags() {
    let r = row(0.0, [0.1, 0.0, 0.0], [0.0; 3], [3.0, 0.0, 0.0], [true, false, false], false);
    let m = run(&[r], 10.0);
    assert_eq!(m.sat_fraction, 1.0);
    assert_eq!(m.sat_fraction_wheel[..3], [1.0, 0.0, 0.0]);
    assert_eq!(m.chattering, 0.0);
    assert_eq!(m.control_energy, 0.0);
    assert_eq!(m.iae, [0.0; 3]);
    assert_eq!(m.rms_window_s, 0.0);
    assert_eq!(m.rms_error_last, [0.1, 0.0, 0.0]);
    assert!(!m.own_constraint_held && !m.constraint_held);
    assert_eq!(m.first_violation_t, Some(0.0));
    assert_eq!(m.own_violation_rows, 1);
}

#[test]
fn non_finite_rows() {
    let z = [0.0; 3];
    let mut bad = row(1.0, [f64::NAN, 0.0, 0.0], z, [f64::NAN, 0.0, 0.0], [false; 3], false);
    bad[INPUT_OK] = 0.0;
    let mut later = bad;
    later[T] = 2.0;
    let m = run(&[row(0.0, [0.1, 0.0, 0.0], z, [1.0, 0.0, 0.0], [false; 3], true), bad, later], 10.0);
    assert!(!m.finite);
    assert_eq!(m.first_invalid_t, Some(1.0));
    assert_eq!(m.tracking_error_max_abs[0], 0.1);
    assert!(m.iae[0].is_nan() && m.iae_total.is_nan());
    assert_eq!(m.iae[1], 0.0);
    assert!(m.tau_peak.is_nan());
    assert_eq!(m.tau_max_abs[0], 1.0);
    assert!(m.control_energy.is_nan());
    assert_eq!(m.true_violation_rows, 2);
    assert!(!m.constraint_held);
}

#[test]
fn window_must_be_positive_and_end_at_the_last_row() {
    assert!(Accumulator::new(spec(1.0, 0.0)).is_err());
    assert!(Accumulator::new(spec(1.0, f64::NAN)).is_err());
    let mut acc = Accumulator::new(spec(5.0, 1.0)).unwrap();
    acc.push(&row(0.0, [0.1; 3], [0.0; 3], [0.0; 3], [false; 3], true));
    acc.push(&row(1.0, [0.1; 3], [0.0; 3], [0.0; 3], [false; 3], true));
    let m = acc.finish();
    assert!(m.rms_window_s.is_nan() && m.rms_error_last[0].is_nan());
    assert!(close(m.iae[0], 0.1));
}

#[test]
fn sampler_interpolates_as_numpy() {
    let times = [-1.0, 0.0, 0.25, 1.0, 1.5, 2.0, 2.0, 9.0];
    let mut out = [[0.0; 3]; 8];
    let mut s = ErrorSampler::new(&times, &mut out).unwrap();
    for (t, e) in [(0.0, 1.0), (1.0, -3.0), (2.0, 5.0)] {
        s.push(&row(t, [e, 0.0, f64::INFINITY], [0.0; 3], [0.0; 3], [false; 3], true));
    }
    assert_eq!(s.finish(), 8);
    let x: [f64; 8] = core::array::from_fn(|i| out[i][0]);
    assert_eq!(x, [1.0, 1.0, 1.5, 3.0, 4.0, 5.0, 5.0, 5.0]);
    // inf everywhere: the slope is NaN, the right end gives NaN, equal ends give inf.
    assert!(out.iter().all(|r| r[2] == f64::INFINITY));
    assert!(out.iter().all(|r| r[1] == 0.0));
    let mut short = [[0.0; 3]; 2];
    assert!(ErrorSampler::new(&times, &mut short).is_err());
    let mut two = [[0.0; 3]; 2];
    assert!(ErrorSampler::new(&[1.0, 0.0], &mut two).is_err());
}

/// A row of a five-wheeled robot: the three-wheeled `base`, then
/// `tau_cmd_4..5` (unused by the metrics), `tau_4..5` and `sat_4..5`.
fn row5(base: [f64; N_COLUMNS], tau: [f64; 2], sat: [bool; 2]) -> [f64; n_columns(5)] {
    let mut r = [0.0; n_columns(5)];
    r[..N_COLUMNS].copy_from_slice(&base);
    r[N_COLUMNS] = 1e3;
    r[N_COLUMNS + 1] = -1e3;
    r[N_COLUMNS + 2..N_COLUMNS + 4].copy_from_slice(&tau);
    r[N_COLUMNS + 4] = if sat[0] { 1.0 } else { 0.0 };
    r[N_COLUMNS + 5] = if sat[1] { 1.0 } else { 0.0 };
    r
}

#[test]
fn five_wheels_by_hand() {
    let z = [0.0; 3];
    let rows = [
        row5(row(0.0, z, z, [1.0, 0.0, 0.0], [false; 3], true), [2.0, -1.0], [false, true]),
        row5(row(1.0, z, z, [1.0, 0.0, 0.0], [false; 3], true), [-3.0, -1.0], [true, false]),
        row5(row(3.0, z, z, [1.0, 0.0, 0.0], [false; 3], true), [9.0, 4.0], [true, true]),
    ];
    let mut acc = Accumulator::with_wheels(spec(3.0, 10.0), 5).unwrap();
    assert_eq!(acc.wheels(), 5);
    for r in &rows {
        acc.push(r);
    }
    let m = acc.finish();
    assert_eq!(m.wheels, 5);
    assert_eq!(m.tau_max_abs, [1.0, 0.0, 0.0, 9.0, 4.0, 0.0, 0.0, 0.0]);
    assert_eq!(m.tau_min_observed[3..5], [-3.0, -1.0]);
    assert_eq!(m.tau_max_observed[3..5], [9.0, 4.0]);
    assert_eq!(m.tau_peak, 9.0);
    // Wheel 4 saturated over [1, 3), wheel 5 over [0, 1): any wheel all along.
    assert!(close(m.sat_fraction_wheel[3], 2.0 / 3.0) && close(m.sat_fraction_wheel[4], 1.0 / 3.0));
    assert_eq!(m.sat_fraction_wheel[..3], [0.0; 3]);
    assert_eq!(m.sat_fraction, 1.0);
    // (1 + 4 + 1) over 1 s, (1 + 9 + 1) over 2 s; the tau_cmd columns do not count.
    assert_eq!(m.control_energy, 6.0 + 22.0);
    // One applied step: |-3 - 2| + |-1 - -1| over 3 s.
    assert!(close(m.chattering, 5.0 / 3.0));
    assert!(m.finite);
    // A longer row is read up to the robot's columns; a shorter one misses values.
    let mut long = [0.0; crate::log::MAX_COLUMNS];
    long[..n_columns(5)].copy_from_slice(&rows[0]);
    long[n_columns(5)..].fill(f64::NAN);
    let mut acc = Accumulator::with_wheels(spec(0.0, 10.0), 5).unwrap();
    acc.push(&long);
    assert!(acc.finish().finite);
    let mut acc = Accumulator::with_wheels(spec(0.0, 10.0), 5).unwrap();
    acc.push(&rows[0][..N_COLUMNS]);
    let m = acc.finish();
    assert!(!m.finite && m.tau_max_abs[3].is_nan());
    assert_eq!(m.tau_max_abs[0], 1.0);
}

#[test]
fn wheel_count_is_checked() {
    assert!(Accumulator::with_wheels(spec(1.0, 1.0), 2).is_err());
    assert!(Accumulator::with_wheels(spec(1.0, 1.0), crate::wheels::MAX_WHEELS + 1).is_err());
    let (a, b) = (Accumulator::new(spec(1.0, 1.0)).unwrap(), Accumulator::with_wheels(spec(1.0, 1.0), 3).unwrap());
    assert_eq!(std::format!("{a:?}"), std::format!("{b:?}"));
    let mut acc = Accumulator::with_wheels(spec(1.0, 1.0), crate::wheels::MAX_WHEELS).unwrap();
    acc.push(&[0.0; crate::log::MAX_COLUMNS]);
    assert_eq!(acc.finish().wheels, crate::wheels::MAX_WHEELS);
}
