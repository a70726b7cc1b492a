use super::*;
use crate::linalg::{inverse, mat_vec};
use crate::plant::{invert_input_matrix, ParamGroup, Plant, PlantParams};
use crate::saturation::Saturation;
use core::cell::Cell;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Paper's robot: m = 9 kg, Iv = 11 kg m², Iw = 0.05 kg m², r = 0.05 m, gear n = 1.
const M: f64 = 9.0;
const IV: f64 = 11.0;
const IW: f64 = 0.05;
const R: f64 = 0.05;
const GEAR: f64 = 1.0;

fn paper_b() -> InputMatrix<f64> {
    Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant).unwrap().B
}

/// `B = n M^-1 J^T` with `M = diag(m, m, Iv) + Iw J^T J`, from the rows of J (rad/m).
fn from_j(j: &[[f64; 3]]) -> InputMatrix<f64> {
    let mut mm = [[0.0; 3]; 3];
    mm[0][0] = M;
    mm[1][1] = M;
    mm[2][2] = IV;
    for row in j {
        for a in 0..3 {
            for c in 0..3 {
                mm[a][c] += IW * row[a] * row[c]; // M = diag(m, m, Iv) + Iw J^T J
            }
        }
    }
    let mi = inverse(&mm, 1e-12).unwrap();
    let mut b = [[0.0; MAX_WHEELS]; 3];
    for (k, row) in j.iter().enumerate() {
        let col = mat_vec(&mi, row);
        for a in 0..3 {
            b[a][k] = GEAR * col[a]; // B = n M^-1 J^T
        }
    }
    b
}

/// Omni wheels at angles `phi` (rad), distances `l` (m), drive directions at `psi` (rad).
fn omni(phi: &[f64], l: &[f64], psi: &[f64]) -> InputMatrix<f64> {
    let mut j = [[0.0; 3]; MAX_WHEELS];
    for k in 0..phi.len() {
        let (px, py) = (l[k] * phi[k].cos(), l[k] * phi[k].sin());
        let (dx, dy) = (psi[k].cos(), psi[k].sin());
        j[k] = [dx / R, dy / R, (px * dy - py * dx) / R]; // J row = (1/r)(d, p x d)
    }
    from_j(&j[..phi.len()])
}

/// `n` omni wheels equally spaced from 45°, 0.4 m out, tangential drive.
fn omni_n(n: usize) -> InputMatrix<f64> {
    let phi: Vec<f64> =
        (0..n).map(|k| core::f64::consts::FRAC_PI_4 + 2.0 * core::f64::consts::PI * k as f64 / n as f64).collect();
    let psi: Vec<f64> = phi.iter().map(|p| p + core::f64::consts::FRAC_PI_2).collect();
    omni(&phi, &vec![0.4; n], &psi)
}

/// Mecanum-like: J rows (1/r)(1, ∓1, ∓(lx + ly)), lx = 0.3 m, ly = 0.25 m.
fn mecanum() -> InputMatrix<f64> {
    let s = 0.3 + 0.25;
    from_j(&[
        [1.0 / R, -1.0 / R, -s / R],
        [1.0 / R, 1.0 / R, s / R],
        [1.0 / R, 1.0 / R, -s / R],
        [1.0 / R, -1.0 / R, s / R],
    ])
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn residual(b: &InputMatrix<f64>, tau: &Wheels<f64>, u: &[f64; 3], n: usize) -> f64 {
    let bt = apply(b, tau, n);
    norm(&[bt[0] - u[0], bt[1] - u[1], bt[2] - u[2]])
}

/// Largest violation of the KKT conditions of the regularised problem,
/// relative to the size of the gradient's terms.
fn kkt_violation(a: &Allocator<f64>, u: &[f64; 3], lo: &Wheels<f64>, hi: &Wheels<f64>, tau: &Wheels<f64>) -> f64 {
    let (b, n) = (a.input_matrix(), a.n());
    let bt = apply(b, tau, n);
    let r = [bt[0] - u[0], bt[1] - u[1], bt[2] - u[2]];
    let mut worst: f64 = 0.0;
    for k in 0..n {
        let g = b[0][k] * r[0] + b[1][k] * r[1] + b[2][k] * r[2] + a.rho() * tau[k]; // g = B^T (B tau - u) + rho tau
        let scale = (0..3).map(|i| b[i][k].abs() * (bt[i].abs() + u[i].abs())).sum::<f64>() + a.rho() * tau[k].abs();
        let v = if !(lo[k] < hi[k]) {
            0.0 // a fixed wheel: either multiplier sign is right
        } else if tau[k] <= lo[k] {
            (-g).max(0.0)
        } else if tau[k] >= hi[k] {
            g.max(0.0)
        } else {
            g.abs()
        };
        worst = worst.max(v / scale.max(f64::MIN_POSITIVE));
    }
    worst
}

/// Random wheel geometry of `n` wheels around a regular layout (well conditioned).
fn geometry() -> impl Strategy<Value = (usize, InputMatrix<f64>)> {
    (
        3usize..=MAX_WHEELS,
        prop::array::uniform8(-0.3f64..0.3),
        prop::array::uniform8(0.2f64..0.6),
        prop::array::uniform8(-0.4f64..0.4),
    )
        .prop_map(|(n, dphi, l, dpsi)| {
            let phi: Vec<f64> = (0..n).map(|k| 2.0 * core::f64::consts::PI * k as f64 / n as f64 + dphi[k]).collect();
            let psi: Vec<f64> = (0..n).map(|k| phi[k] + core::f64::consts::FRAC_PI_2 + dpsi[k]).collect();
            (n, omni(&phi, &l[..n], &psi))
        })
}

/// Any f64, with NaN, the infinities and 1e300 over-represented.
fn wild() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => -1e3f64..1e3,
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(1e300), Just(-1e300)],
    ]
}

/// Limits with `min <= max` (some equal, some one-sided), N m.
fn limits() -> impl Strategy<Value = (Wheels<f64>, Wheels<f64>)> {
    (prop::array::uniform8(-300f64..300.0), prop::array::uniform8(-300f64..300.0), prop::array::uniform8(0u8..10))
        .prop_map(|(a, b, eq)| {
            let (mut lo, mut hi) = ([0.0; MAX_WHEELS], [0.0; MAX_WHEELS]);
            for k in 0..MAX_WHEELS {
                lo[k] = a[k].min(b[k]);
                hi[k] = if eq[k] == 0 { lo[k] } else { a[k].max(b[k]) };
            }
            (lo, hi)
        })
}

/// A runner with a fixed seed, so that the counts it reports are reproducible.
fn runner(cases: u32) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

/// The result is the regularised problem's KKT point, or (when the active
/// set was not entered) meets the demand exactly.
fn optimal_or_exact(
    a: &Allocator<f64>,
    u: &[f64; 3],
    lo: &Wheels<f64>,
    hi: &Wheels<f64>,
    out: &Allocated<f64>,
) -> bool {
    if out.iterations == 0 {
        residual(a.input_matrix(), &out.tau, u, a.n()) <= 1e-12 * norm(u)
    } else {
        kkt_violation(a, u, lo, hi, &out.tau) <= 1e-9
    }
}

#[test]
fn exact_when_nothing_saturates() {
    let cases: [(usize, InputMatrix<f64>); 6] =
        [(3, paper_b()), (4, omni_n(4)), (4, mecanum()), (6, omni_n(6)), (8, omni_n(8)), (5, omni_n(5))];
    let (lo, hi) = ([-1e6; MAX_WHEELS], [1e6; MAX_WHEELS]);
    for (n, b) in cases {
        for mode in [AllocationMode::Clip, AllocationMode::optimal()] {
            let a = Allocator::new(&b, n, mode).unwrap();
            assert!(a.full_rank());
            for u in [[1.0, -2.0, 0.5], [0.0, 0.0, 3.0], [-40.0, 25.0, -7.0]] {
                let out = a.allocate(&u, &lo, &hi);
                assert!(residual(&b, &out.tau, &u, n) <= 1e-12 * norm(&u), "n {n} {mode:?} {u:?}");
                assert_eq!(out.tau, out.tau_cmd);
                assert_eq!((out.iterations, out.converged, out.saturated), (0, true, [false; MAX_WHEELS]));
            }
        }
    }
    // Three wheels: B^-1 u exactly.
    let b_inv = invert_input_matrix(&Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant).unwrap().b3()).unwrap();
    let a = Allocator::new(&paper_b(), 3, AllocationMode::optimal()).unwrap();
    let u = [3.0, -1.0, 2.0];
    assert_eq!(&a.allocate(&u, &lo, &hi).tau[..3], &mat_vec(&b_inv, &u)[..]);
}

#[test]
fn rejects_bad_configurations() {
    let b = paper_b();
    for n in [0, 2, 9] {
        assert_eq!(Allocator::new(&b, n, AllocationMode::Clip).unwrap_err().field(), "robot.wheels");
    }
    let mut bad = b;
    bad[1][2] = f64::NAN;
    let e = Allocator::new(&bad, 3, AllocationMode::Clip).unwrap_err();
    assert!(matches!(e, Error::OutOfRange { field: "robot.input_matrix", index: Some(2), .. }));
    // A non-finite column past n is not looked at.
    let mut past = b;
    past[0][5] = f64::INFINITY;
    assert!(Allocator::new(&past, 3, AllocationMode::Clip).is_ok());
    let mode = AllocationMode::Optimal { regularisation: -1.0, max_iterations: 4 };
    assert_eq!(Allocator::new(&b, 3, mode).unwrap_err().field(), "controller.allocation_regularisation");
    let a = Allocator::new(&b, 3, AllocationMode::Clip).unwrap();
    let e = a.with_effectiveness(&[1.0, 1.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap_err();
    assert!(matches!(e, Error::OutOfRange { field: "robot.wheel_effectiveness", index: Some(1), .. }));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Three wheels, Clip: bit for bit the paper's `sat(B^-1 u)`.
    #[test]
    fn three_wheel_clip_is_the_papers_saturation(u in prop::array::uniform3(wild()), (lo, hi) in limits()) {
        let plant = Plant::<f64>::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let b_inv = invert_input_matrix(&plant.b3()).unwrap();
        let sat = Saturation::from_slices(&lo[..3], &hi[..3]);
        let (want, hit) = sat.apply(&crate::wheels::from3(&mat_vec(&b_inv, &u)));
        let out = Allocator::new(&plant.B, 3, AllocationMode::Clip).unwrap().allocate(&u, &lo, &hi);
        for k in 0..3 {
            prop_assert_eq!(out.tau[k].to_bits(), want[k].to_bits());
            prop_assert_eq!(out.saturated[k], hit[k]);
        }
        prop_assert_eq!(out.iterations, 0);
    }

    /// Whatever the demand and the limits, both modes return finite torques
    /// within the limits, and Optimal is never worse than Clip:
    /// `||r_opt||² + rho ||tau_opt||² <= ||r_clip||² + rho ||tau_clip||²`
    /// (the iterates descend from `clamp(P u)`), so
    /// `||r_opt|| <= ||r_clip|| + sqrt(rho) ||tau_clip||`.
    #[test]
    fn bounded_finite_and_never_worse_than_clip((n, b) in geometry(), u in prop::array::uniform3(wild()), (lo, hi) in limits()) {
        let clip = Allocator::new(&b, n, AllocationMode::Clip).unwrap();
        let opt = Allocator::new(&b, n, AllocationMode::optimal()).unwrap();
        prop_assert!(opt.full_rank());
        let (c, o) = (clip.allocate(&u, &lo, &hi), opt.allocate(&u, &lo, &hi));
        for out in [&c, &o] {
            for k in 0..n {
                prop_assert!(out.tau[k].is_finite() && lo[k] <= out.tau[k] && out.tau[k] <= hi[k], "{:?}", out);
            }
            prop_assert!(out.tau[n..].iter().all(|&t| t == 0.0));
            prop_assert!(out.iterations <= DEFAULT_MAX_ITERATIONS);
        }
        let (rc, ro) = (residual(&b, &c.tau, &u, n), residual(&b, &o.tau, &u, n));
        if rc.is_finite() && u.iter().all(|x| x.abs() < 1e6) {
            prop_assert!(ro <= rc + opt.rho().sqrt() * norm(&c.tau) + 1e-12 * (1.0 + rc), "opt {ro} clip {rc}");
        }
    }

    /// A rank-deficient B (a dead wheel on a three-wheeled robot, or none
    /// left at all) neither panics nor leaves the limits, and Optimal's
    /// result is still a KKT point.
    #[test]
    fn rank_deficient_b_is_safe(dead in 0usize..4, u in prop::array::uniform3(wild()), (lo, hi) in limits()) {
        let mut lambda = [1.0; MAX_WHEELS];
        if dead < 3 { lambda[dead] = 0.0 } else { lambda = [0.0; MAX_WHEELS] }
        for mode in [AllocationMode::Clip, AllocationMode::optimal()] {
            let a = Allocator::new(&paper_b(), 3, mode).unwrap().with_effectiveness(&lambda).unwrap();
            prop_assert!(!a.full_rank());
            let out = a.allocate(&u, &lo, &hi);
            for k in 0..3 {
                prop_assert!(out.tau[k].is_finite() && lo[k] <= out.tau[k] && out.tau[k] <= hi[k]);
            }
            if dead < 3 && u.iter().all(|x| x.abs() < 1e6) && matches!(mode, AllocationMode::Optimal { .. }) {
                prop_assert!(out.converged);
                prop_assert!(kkt_violation(&a, &u, &lo, &hi, &out.tau) <= 1e-9);
            }
        }
    }
}

/// Demands the box can deliver, `u = B tau*` with `tau*` strictly inside a
/// tight, asymmetric box, are delivered by Optimal although `P u` (the
/// minimum-norm torques) often lies outside the box. Provable bound: the
/// regularised optimum has `||B tau - u||² <= rho ||tau*||²`; asserted:
/// relative residual <= 1e-6 and that bound. Measured with the fixed seed
/// (512 cases, n = 3..8): 405 cases saturate `P u`, at most 17 iterations,
/// relative residual at most 7.9e-9 (the bias of rho); over 20000 cases at
/// most 21 iterations and 3.4e-8.
#[test]
fn feasible_demands_are_met() {
    let strategy = (
        geometry(),
        prop::array::uniform8(-300f64..300.0),
        prop::array::uniform8(1f64..60.0),
        prop::array::uniform8(1f64..60.0),
        prop::array::uniform8(0.02f64..0.98),
    );
    let (max_iter, max_rel, saturating) = (Cell::new(0), Cell::new(0.0f64), Cell::new(0));
    let mut runner = runner(512);
    runner
        .run(&strategy, |((n, b), centre, below, above, t)| {
            let (mut lo, mut hi, mut star) = ([0.0; MAX_WHEELS], [0.0; MAX_WHEELS], [0.0; MAX_WHEELS]);
            for k in 0..n {
                lo[k] = centre[k] - below[k];
                hi[k] = centre[k] + above[k];
                star[k] = lo[k] + t[k] * (hi[k] - lo[k]); // strictly inside
            }
            let u = apply(&b, &star, n);
            let a = Allocator::new(&b, n, AllocationMode::optimal()).unwrap();
            let out = a.allocate(&u, &lo, &hi);
            if (0..n).any(|k| out.tau_cmd[k] < lo[k] || out.tau_cmd[k] > hi[k]) {
                saturating.set(saturating.get() + 1);
            }
            prop_assert!(out.converged);
            let res = residual(&b, &out.tau, &u, n);
            prop_assert!(res <= 1e-6 * norm(&u), "n {} residual {} of {}", n, res, norm(&u));
            prop_assert!(res <= a.rho().sqrt() * norm(&star) * (1.0 + 1e-9) + 1e-12 * norm(&u));
            prop_assert!(optimal_or_exact(&a, &u, &lo, &hi, &out));
            max_iter.set(max_iter.get().max(out.iterations));
            max_rel.set(max_rel.get().max(res / norm(&u)));
            Ok(())
        })
        .unwrap();
    eprintln!(
        "feasible: {} of 512 saturate P u; iterations <= {}; relative residual <= {:e}",
        saturating.get(),
        max_iter.get(),
        max_rel.get()
    );
    assert!(saturating.get() >= 100, "only {} cases saturate P u", saturating.get());
}

/// On random (mostly infeasible) demands, Optimal's result satisfies the
/// KKT conditions: gradient ~0 at free wheels, of the right sign at held
/// ones. Measured with the fixed seed (512 cases, n = 3..8): at most 8
/// iterations; over 20000 cases at most 9.
#[test]
fn optimal_result_is_a_kkt_point() {
    let strategy = (geometry(), prop::array::uniform3(-2e3f64..2e3), limits());
    let max_iter = Cell::new(0);
    let mut runner = runner(512);
    runner
        .run(&strategy, |((n, b), u, (lo, hi))| {
            let a = Allocator::new(&b, n, AllocationMode::optimal()).unwrap();
            let out = a.allocate(&u, &lo, &hi);
            prop_assert!(out.converged && out.iterations <= DEFAULT_MAX_ITERATIONS);
            prop_assert!(optimal_or_exact(&a, &u, &lo, &hi, &out), "{:?}", out);
            for k in 0..n {
                let at_bound = out.tau[k] == lo[k] || out.tau[k] == hi[k];
                prop_assert!(!out.saturated[k] || at_bound);
            }
            max_iter.set(max_iter.get().max(out.iterations));
            Ok(())
        })
        .unwrap();
    eprintln!("kkt: iterations <= {}", max_iter.get());
}

#[test]
fn iteration_bound_is_respected() {
    let (b, n) = (omni_n(8), 8);
    let (lo, hi) = ([-1.0; MAX_WHEELS], [3.0; MAX_WHEELS]);
    let u = [400.0, -300.0, 80.0];
    let full = Allocator::new(&b, n, AllocationMode::optimal()).unwrap().allocate(&u, &lo, &hi);
    assert!(full.converged && full.iterations > 1);
    for max_iterations in 0..full.iterations {
        let mode = AllocationMode::Optimal { regularisation: DEFAULT_REGULARISATION, max_iterations };
        let out = Allocator::new(&b, n, mode).unwrap().allocate(&u, &lo, &hi);
        assert_eq!((out.iterations, out.converged), (max_iterations, false));
        assert!((0..n).all(|k| lo[k] <= out.tau[k] && out.tau[k] <= hi[k]));
        assert!(residual(&b, &out.tau, &u, n) >= residual(&b, &full.tau, &u, n) * (1.0 - 1e-12));
    }
}

#[test]
fn inverted_limits_do_not_panic() {
    let a = Allocator::new(&omni_n(4), 4, AllocationMode::optimal()).unwrap();
    let (mut lo, mut hi) = ([-5.0; MAX_WHEELS], [5.0; MAX_WHEELS]);
    (lo[1], hi[1]) = (2.0, -2.0);
    let out = a.allocate(&[300.0, 100.0, -50.0], &lo, &hi);
    assert!(out.tau.iter().all(|t| t.is_finite()));
    assert!(out.tau[1] == 2.0 || out.tau[1] == -2.0);
}

#[test]
fn f32_works() {
    let plant = Plant::<f32>::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
    let b_inv = invert_input_matrix(&plant.b3()).unwrap();
    let clip = Allocator::new(&plant.B, 3, AllocationMode::Clip).unwrap();
    let (lo, hi) = ([-30.0f32; MAX_WHEELS], [30.0f32; MAX_WHEELS]);
    for u in [[1.0f32, -2.0, 0.5], [100.0, 50.0, -30.0], [f32::NAN, 0.0, 1.0]] {
        let sat = Saturation::uniform(3, -30.0f32, 30.0);
        assert_eq!(
            &clip.allocate(&u, &lo, &hi).tau[..3],
            &sat.apply(&crate::wheels::from3(&mat_vec(&b_inv, &u))).0[..3]
        );
    }
    let b64 = omni_n(4);
    let mut b = [[0.0f32; MAX_WHEELS]; 3];
    for i in 0..3 {
        for k in 0..4 {
            b[i][k] = b64[i][k] as f32;
        }
    }
    let a = Allocator::new(&b, 4, AllocationMode::optimal()).unwrap();
    let (lo, hi) = ([7.0f32, -2.0, -10.0, -10.0, 0.0, 0.0, 0.0, 0.0], [10.0f32, 12.0, 3.0, 10.0, 0.0, 0.0, 0.0, 0.0]);
    let star = [8.0f32, -1.5, 2.5, -9.0, 0.0, 0.0, 0.0, 0.0];
    let u = apply(&b, &star, 4);
    let out = a.allocate(&u, &lo, &hi);
    assert!((0..4).any(|k| out.tau_cmd[k] < lo[k] || out.tau_cmd[k] > hi[k]), "P u should saturate");
    assert!(out.converged && out.iterations > 0);
    let r = out.unmet.iter().map(|x| x * x).sum::<f32>().sqrt();
    let un = u.iter().map(|x| x * x).sum::<f32>().sqrt();
    assert!(r <= 1e-4 * un, "f32 residual {r} of {un}");
    assert!((0..4).all(|k| out.tau[k].is_finite() && lo[k] <= out.tau[k] && out.tau[k] <= hi[k]));
}

/// A dead wheel on a four-wheeled robot: B keeps rank 3, P gives it no
/// torque, and the other three deliver the demand.
#[test]
fn dead_wheel_on_four_wheels_is_bypassed() {
    let (b, n) = (omni_n(4), 4);
    let mut lambda = [1.0; MAX_WHEELS];
    lambda[2] = 0.0;
    for mode in [AllocationMode::Clip, AllocationMode::optimal()] {
        let a = Allocator::new(&b, n, mode).unwrap().with_effectiveness(&lambda).unwrap();
        assert!(a.full_rank());
        assert_eq!(a.right_inverse()[2], [0.0; 3]);
        let u = [2.0, -1.0, 0.5];
        let out = a.allocate(&u, &[-1e3; MAX_WHEELS], &[1e3; MAX_WHEELS]);
        assert_eq!(out.tau[2], 0.0);
        assert!(residual(a.input_matrix(), &out.tau, &u, n) <= 1e-12 * norm(&u));
    }
}
