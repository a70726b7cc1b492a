//! The shapes' derivatives against finite differences, the table's
//! monotonicity, the recovery's re-opening, hold and shrinking.

use super::*;
use proptest::prelude::*;

fn shapes() -> [(&'static str, Shape<f64>); 5] {
    let rows = [[0.0, 1.0], [1.0, 0.8], [2.5, 0.4], [3.0, 0.4], [4.0, 0.9], [6.0, 0.7]];
    [
        ("exponential, shrinking", Shape::Exponential { final_bound: [0.1, 0.2, 0.05], rate: 0.7 }),
        ("exponential, growing", Shape::Exponential { final_bound: [0.9, 1.0, 0.6], rate: 0.3 }),
        ("prescribed-time", Shape::PrescribedTime { final_bound: [0.1, 0.2, 0.05], time: 3.0 }),
        ("table", Shape::Table(Table::new("controller.b1_table", &rows).unwrap())),
        ("constant", Shape::Constant),
    ]
}

/// `b'` and `b''` of every shape match central differences of `b` and `b'`
/// (away from the table's knots, where `b''` jumps: PCHIP is C¹).
#[test]
fn derivatives_match_finite_differences() {
    let step = 1e-6;
    for (name, shape) in shapes() {
        for k in 0..400 {
            let t = 0.0173 + 0.0191 * k as f64;
            for i in 0..3 {
                let b0 = 0.5 + 0.1 * i as f64;
                let at = |t: f64| shape.at(i, b0, t);
                let (m, lo, hi) = (at(t), at(t - step), at(t + step));
                let db = (hi.b - lo.b) / (2.0 * step);
                let ddb = (hi.db - lo.db) / (2.0 * step);
                assert!(m.b > 0.0, "{name} t = {t}");
                assert!((m.db - db).abs() < 1e-7, "{name} t = {t}: b' {} vs {db}", m.db);
                let knot = matches!(shape, Shape::Table(_))
                    && [1.0, 2.5, 3.0, 4.0, 6.0].iter().any(|k| (t - k).abs() < 2.0 * step);
                if !knot {
                    assert!((m.ddb - ddb).abs() < 1e-5 * (1.0 + m.ddb.abs()), "{name} t = {t}: b'' {} vs {ddb}", m.ddb);
                }
            }
        }
    }
}

#[test]
fn shapes_start_at_b0_and_reach_their_final_band() {
    let (exp, pt) = (&shapes()[0].1, &shapes()[2].1);
    assert_eq!(exp.at(0, 0.5, 0.0).b, 0.5);
    assert!((exp.at(0, 0.5, 60.0).b - 0.1).abs() < 1e-12);
    assert_eq!(pt.at(1, 0.5, 0.0).b, 0.5);
    // Exactly b_inf from T on, with no slope: bounded gains after T.
    for t in [3.0, 3.5, 100.0] {
        let m = pt.at(1, 0.5, t);
        assert_eq!((m.b, m.db, m.ddb), (0.2, 0.0, 0.0), "t = {t}");
    }
    // Before t = 0 every shape holds b0.
    for (name, shape) in shapes() {
        let m = shape.at(0, 0.5, -1.0);
        assert_eq!((m.b, m.db, m.ddb), (0.5, 0.0, 0.0), "{name}");
    }
}

#[test]
fn the_table_is_held_outside_its_samples_and_interpolates_through_them() {
    let rows = [[1.0, 1.0], [2.0, 0.5], [3.0, 0.25]];
    let table = Table::new("controller.b1_table", &rows).unwrap();
    let shape = Shape::Table(table);
    for (t, f) in [(0.0, 1.0), (1.0, 1.0), (2.0, 0.5), (3.0, 0.25), (9.0, 0.25)] {
        let m = shape.at(0, 2.0, t);
        assert!((m.b - 2.0 * f).abs() < 1e-15, "t = {t}: {}", m.b);
    }
    assert_eq!(shape.at(0, 2.0, 9.0).db, 0.0);
    assert_eq!(table.rows().count(), 3);
}

#[test]
fn bad_tables_and_parameters_name_their_field() {
    let field = |r: Result<Table<f64>, Error>| r.unwrap_err().field();
    assert_eq!(field(Table::new("controller.b1_table", &[[0.0, 1.0]])), "controller.b1_table");
    assert_eq!(field(Table::new("controller.b2_table", &[[0.0, 1.0], [0.0, 0.5]])), "controller.b2_table");
    assert_eq!(field(Table::new("controller.b1_table", &[[0.0, 1.0], [1.0, -0.5]])), "controller.b1_table");
    let exp = Shape::Exponential { final_bound: [0.1, -0.2, 0.1], rate: 1.0 };
    assert_eq!(exp.validate(keys::SHAPE2).unwrap_err().field(), "controller.b2_final");
    let pt = Shape::PrescribedTime { final_bound: [0.1; 3], time: 0.0 };
    assert_eq!(pt.validate(keys::SHAPE1).unwrap_err().field(), "controller.b1_time");
    let r = Recovery::<f64>::paper();
    assert!(r.validate().is_ok());
    let bad = |r: Recovery<f64>| r.validate().unwrap_err().field();
    assert_eq!(bad(Recovery { trigger: 0.85, ..r }), "controller.recovery_trigger");
    assert_eq!(bad(Recovery { margin: 1.0, ..r }), "controller.recovery_margin");
    assert_eq!(bad(Recovery { rate: 0.0, ..r }), "controller.recovery_rate");
    assert_eq!(bad(Recovery { dwell: -1.0, ..r }), "controller.recovery_dwell");
}

fn on() -> Recovery<f64> {
    Recovery { enabled: true, ..Recovery::paper() }
}

/// The error beyond `trigger b` re-opens its side to `|e| / (1 - margin)`,
/// holds it for the dwell, then shrinks it at the rate back to nominal.
#[test]
fn a_bound_reopens_holds_and_shrinks_back() {
    let r = on();
    let o = Opening::default();
    let shape = Shape::Constant;
    let below = axis_bound(&shape, 0.5, 1.0, &o, &r, 0, 0.0, -0.47);
    assert!(!below.reopened && below.side.b == 0.5, "0.94 b does not trigger");
    let a = axis_bound(&shape, 0.5, 1.0, &o, &r, 0, 0.0, -0.6);
    assert!(a.reopened);
    assert!((a.lower - 0.6 / 0.9).abs() < 1e-15 && a.upper == 0.5, "only the error's side re-opens");
    assert_eq!((a.before, a.side.db), (0.5, 0.0), "held: no slope");
    let dt = 1e-3;
    let mut bounds = [a; 3];
    let mut state = advance(&bounds, &r, dt);
    let mut t = dt;
    // Held for the dwell: the opening does not move.
    while t < r.dwell - dt / 2.0 {
        let b = axis_bound(&shape, 0.5, 1.0, &state, &r, 0, t, -0.3);
        assert!(!b.shrinking && b.lower == a.lower, "t = {t}");
        bounds = [b; 3];
        state = advance(&bounds, &r, dt);
        t += dt;
    }
    // Then it shrinks: b' = -r x, and it is back at nominal in finite time.
    let b = axis_bound(&shape, 0.5, 1.0, &state, &r, 0, t, -0.3);
    assert!(b.shrinking && (b.side.db + r.rate * b.x_lower).abs() < 1e-15);
    let mut steps = 0;
    while state.lower[0] > 0.0 {
        let b = axis_bound(&shape, 0.5, 1.0, &state, &r, 0, t, -0.1);
        state = advance(&[b; 3], &r, dt);
        t += dt;
        steps += 1;
        assert!(steps < 20_000);
    }
    // ln(x0 / (settle b)) / rate: x0 = 1/6, settle b = 5e-4.
    let expected = ((0.6 / 0.9 - 0.5) / (r.settle * 0.5)).ln() / r.rate;
    assert!((steps as f64 * dt - expected).abs() < 0.01, "{} s vs {expected} s", steps as f64 * dt);
    assert_eq!(state, Opening { upper: [0.0; 3], lower: [0.0; 3], hold: [0.0; 3] });
}

#[test]
fn recovery_off_never_reopens() {
    let r = Recovery::paper();
    let a = axis_bound(&Shape::Constant, 0.5, 1.0, &Opening::default(), &r, 0, 0.0, 3.0);
    assert!(!a.reopened && a.side.b == 0.5);
}

proptest! {
    /// A noisy error re-opens its bound only upward, by at least
    /// `trigger / (1 - margin)` each time, and never leaves the set.
    #[test]
    fn reopenings_only_grow_and_hold_the_error(seed in 0u64..1000) {
        let r = on();
        let mut o = Opening::default();
        let dt = 1e-3;
        for k in 0..500 {
            let e = 0.48 + 0.1 * (crate::random::unit(seed, 0, k) - 0.5);
            let a = axis_bound(&Shape::Constant, 0.5, 1.0, &o, &r, 1, k as f64 * dt, e);
            prop_assert!(e.abs() < a.side.b);
            if a.reopened {
                prop_assert!(a.side.b >= a.before * r.trigger / (1.0 - r.margin) * (1.0 - 1e-12));
            }
            o = advance(&[a; 3], &r, dt);
        }
    }
}

#[test]
fn the_barrier_is_tan_type() {
    assert_eq!(lyapunov(0.0, 0.5), 0.0);
    assert!((lyapunov(1e-4, 0.5) - 0.5e-8).abs() < 1e-16);
    assert!(lyapunov(0.4999, 0.5) > 100.0);
}
