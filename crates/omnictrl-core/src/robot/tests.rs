use super::*;
use crate::controller::{Controller, ControllerParams};
use crate::plant::{input_matrix, invert_input_matrix, Layout, ParamGroup, Plant, PlantParams, WheelFault};
use crate::reference::{Sinusoid, SinusoidDisturbance, Trajectory};
use crate::sim::{simulate, NoNoise, SimSpec};
use crate::wheels::{apply, Wheels};
use crate::{AuxState, Saturation};

const P: PlantParams<f64> = PlantParams { m: 9.0, l: 0.4, r: 0.05, iv: 11.0, iw: 0.05, c: 0.02, n: 1.0 };

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-3), "{what}: {a} vs {b}");
}

fn plant(preset: Preset) -> Plant<f64> {
    Plant::with_layout(P, &Layout::Preset(preset), ParamGroup::Plant).unwrap()
}

#[test]
fn kiwi_preset_is_the_papers_model_bit_for_bit() {
    let p = plant(Preset::Kiwi);
    let c = P.coefficients();
    let b3 = input_matrix(c.b1, c.b2);
    assert_eq!(p.b3(), b3);
    assert_eq!(p.b3_inv(), invert_input_matrix(&b3).unwrap());
    assert!(p.B.iter().all(|row| row[3..].iter().all(|x| *x == 0.0)));
    for v in [[0.3, -0.2, 0.7], [-1.1, 0.4, -2.5], [1e-3, 5.0, 0.25]] {
        let g = p.drift(&v);
        assert_eq!(g[0].to_bits(), (c.a1 * v[0] + c.a2 * v[2] * v[1]).to_bits()); // (5)
        assert_eq!(g[1].to_bits(), (c.a1 * v[1] - c.a2 * v[2] * v[0]).to_bits());
        assert_eq!(g[2].to_bits(), (c.a3 * v[2]).to_bits());
    }
    // The general derivation agrees with the closed form to rounding.
    let m = Geometry::kiwi(&P).unwrap().model(&P).unwrap();
    for i in 0..3 {
        for k in 0..3 {
            close(m.b[i][k], b3[i][k], "B");
        }
    }
    close(m.a[0][0], c.a1, "a1");
    close(m.a[2][2], c.a3, "a3");
    close(m.k[0][0], c.a2, "a2");
}

#[test]
fn omni4_matches_a_hand_computation() {
    let p = plant(Preset::Omni4);
    let (m, r, l, iw, iv, c) = (P.m, P.r, P.l, P.iw, P.iv, P.c);
    let dx = m * r * r + 2.0 * iw; // m r² + 2 Iw: J^T J = diag(2, 2, 4 L²) / r²
    let dt = iv * r * r + 4.0 * iw * l * l;
    for (i, phi) in [45.0f64, 135.0, 225.0, 315.0].iter().enumerate() {
        let (s, co) = phi.to_radians().sin_cos();
        close(p.B[0][i], -r * s / dx, "B x");
        close(p.B[1][i], r * co / dx, "B y");
        close(p.B[2][i], r * l / dt, "B yaw");
    }
    close(p.A[0][0], -2.0 * c / dx, "A xx");
    close(p.A[2][2], -4.0 * c * l * l / dt, "A yaw");
    close(p.K[0][0], m * r * r / dx, "K");
    assert!(p.A[0][1].abs() < 1e-15 && p.A[0][2].abs() < 1e-15 && p.B[0][4] == 0.0);
}

#[test]
fn mecanum4_matches_a_hand_computation() {
    let p = plant(Preset::Mecanum4);
    let (m, r, iw, iv) = (P.m, P.r, P.iw, P.iv);
    let s = 2.0 * P.l / 2f64.sqrt(); // lx + ly
    let dx = m * r * r + 4.0 * iw; // J^T J = diag(4, 4, 4 (lx + ly)²) / r²
    let dt = iv * r * r + 4.0 * iw * s * s;
    // FL, FR, RL, RR: r w = vx ∓ vy ∓ (lx + ly) w.
    for (i, (ty, tw)) in [(-1.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0)].iter().enumerate() {
        close(p.B[0][i], r / dx, "B x");
        close(p.B[1][i], ty * r / dx, "B y");
        close(p.B[2][i], tw * s * r / dt, "B yaw");
    }
    let w = p.wheel_speeds(&[0.2, 0.1, 0.5]);
    close(w[0], (0.2 - 0.1 - s * 0.5) / r, "front-left speed");
    let v = p.body_velocity(&w);
    for (a, b) in v.iter().zip([0.2, 0.1, 0.5]) {
        close(*a, b, "round trip");
    }
}

#[test]
fn custom_plus_layout_matches_a_hand_computation() {
    // Drive directions along the sides of a plus: w = J V with rows (0, 1, a), (0, -1, a), (-1, 0, b), (1, 0, b).
    let (a, b, r) = (0.3, 0.2, 0.04);
    let wheel = |px, py, dx, dy| Wheel { position: [px, py], direction: [dx, dy], radius: r, roller_angle: 0.0 };
    let g = Geometry::new(&[
        wheel(a, 0.0, 0.0, 1.0),
        wheel(-a, 0.0, 0.0, -1.0),
        wheel(0.0, b, -1.0, 0.0),
        wheel(0.0, -b, 1.0, 0.0),
    ])
    .unwrap();
    let p = Plant::with_layout(P, &Layout::Custom(g), ParamGroup::Plant).unwrap();
    let dx = P.m * r * r + 2.0 * P.iw;
    let dt = P.iv * r * r + P.iw * (2.0 * a * a + 2.0 * b * b);
    let bx = [0.0, 0.0, -r / dx, r / dx];
    let by = [r / dx, -r / dx, 0.0, 0.0];
    let bt = [a * r / dt, a * r / dt, b * r / dt, b * r / dt];
    for i in 0..4 {
        close(p.B[0][i], bx[i], "B x");
        close(p.B[1][i], by[i], "B y");
        close(p.B[2][i], bt[i], "B yaw");
    }
}

#[test]
fn right_inverse_inverts() {
    for preset in [Preset::Omni4, Preset::Mecanum4] {
        let p = plant(preset);
        let u = [0.3, -1.2, 0.8];
        let back = apply(&p.B, &crate::wheels::distribute(&p.B_inv, &u, 4), 4);
        for i in 0..3 {
            close(back[i], u[i], "B B+ u");
        }
    }
}

#[test]
fn bad_geometry_names_the_field() {
    let w = |x: f64, y: f64| Wheel { position: [x, y], direction: [-y, x], radius: 0.05, roller_angle: 0.0 };
    let good = [w(0.3, 0.0), w(-0.15, 0.26), w(-0.15, -0.26)];
    assert!(Geometry::new(&good).is_ok());
    let field = |ws: &[Wheel<f64>]| Geometry::new(ws).unwrap_err().field();
    assert_eq!(field(&good[..2]), "robot.wheels");
    assert_eq!(field(&[good[0]; 9]), "robot.wheels");
    assert_eq!(field(&[good[0], good[0], good[2]]), "robot.wheels.position");
    assert_eq!(field(&[Wheel { radius: 0.0, ..good[0] }, good[1], good[2]]), "robot.wheels.radius");
    assert_eq!(field(&[Wheel { direction: [0.0, 0.0], ..good[0] }, good[1], good[2]]), "robot.wheels.direction");
    assert_eq!(field(&[Wheel { roller_angle: 1.5, ..good[0] }, good[1], good[2]]), "robot.wheels.roller_angle_deg");
    // Three wheels driving along x: no sideways force, rank < 3.
    let along_x = |y: f64| Wheel { position: [0.0, y], direction: [1.0, 0.0], radius: 0.05, roller_angle: 0.0 };
    assert!(matches!(
        Geometry::new(&[along_x(0.2), along_x(0.0), along_x(-0.2)]),
        Err(Error::SingularInputMatrix { field: "robot.wheels", .. })
    ));
}

/// 20 s of the paper's scenario on a robot: the first row outside the set,
/// if any, and the peak true pose error `max |q - q_r|` per axis.
fn closed_loop(
    preset: Preset,
    params: ControllerParams<f64, 16>,
    fault: Option<WheelFault<f64>>,
) -> (Option<usize>, [f64; 3]) {
    let mut plant = Plant::with_layout(P, &Layout::Preset(preset), ParamGroup::Plant).unwrap();
    if let Some(f) = fault {
        plant = plant.with_fault(f).unwrap();
    }
    let ctrl = Controller::<f64, 16>::new(params).unwrap();
    let reference = Sinusoid::paper();
    let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
    let mut state = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
    let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 20_000 };
    let n = plant.n_wheels();
    let sat = params.saturation;
    let mut peak = [0.0f64; 3];
    let summary = simulate(
        &plant,
        &ctrl,
        &reference,
        &SinusoidDisturbance::paper(),
        &NoNoise,
        &spec,
        &q0,
        &v0,
        &mut state,
        |r| {
            if r.t >= 5.0 {
                for i in 0..3 {
                    peak[i] = peak[i].max((r.q[i] - r.reference.q[i]).abs());
                }
            }
            for i in 0..n {
                assert!(r.out.tau[i] >= sat.min[i] && r.out.tau[i] <= sat.max[i]);
            }
            assert!(r.out.tau[n..].iter().all(|x| *x == 0.0));
        },
    );
    (summary.first_violation, peak)
}

fn four_wheels(preset: Preset) -> ControllerParams<f64, 16> {
    ControllerParams {
        robot: Layout::Preset(preset),
        saturation: Saturation::uniform(4, -300.0, 300.0),
        ..ControllerParams::paper()
    }
}

#[test]
fn four_wheeled_robots_hold_the_bounds() {
    for preset in [Preset::Omni4, Preset::Mecanum4] {
        for allocation in [crate::allocation::AllocationMode::Clip, crate::allocation::AllocationMode::optimal()] {
            let p = ControllerParams { allocation, ..four_wheels(preset) };
            assert_eq!(closed_loop(preset, p, None).0, None, "{preset:?} {allocation:?}");
        }
    }
}

#[test]
fn a_dead_wheel_is_delivered_as_zero_torque() {
    let f = WheelFault { wheel: 1, effectiveness: 0.0, start: 1.0 };
    let p = plant(Preset::Omni4).with_fault(f).unwrap();
    let tau: Wheels<f64> = [1.0, 2.0, 3.0, 4.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(p.delivered(0.5, &tau), tau);
    assert_eq!(p.delivered(1.0, &tau)[..4], [1.0, 0.0, 3.0, 4.0]);
    assert_eq!(plant(Preset::Kiwi).with_fault(WheelFault { wheel: 3, ..f }).unwrap_err().field(), "faults.wheel.wheel");
    assert_eq!(
        plant(Preset::Kiwi).with_fault(WheelFault { effectiveness: 1.5, ..f }).unwrap_err().field(),
        "faults.wheel.effectiveness"
    );
}

/// A wheel dead from t = 5 s: four wheels track as well as with every wheel
/// sound (told of it or not); on three, the pose error grows ten-fold in x
/// and eight-fold in yaw within 15 s (measured 0.285 m and 0.215 rad against
/// 0.026 m and 0.028 rad); over a longer run it leaves the constraint set
/// (`docs/robots.md`).
#[test]
fn four_wheels_survive_a_dead_wheel_three_do_not() {
    let f = WheelFault { wheel: 0, effectiveness: 0.0, start: 5.0 };
    for preset in [Preset::Omni4, Preset::Mecanum4] {
        let (_, sound) = closed_loop(preset, four_wheels(preset), None);
        for known in [false, true] {
            let p = ControllerParams {
                allocation: crate::allocation::AllocationMode::optimal(),
                known_fault: known.then_some(f),
                ..four_wheels(preset)
            };
            let (violation, peak) = closed_loop(preset, p, Some(f));
            assert_eq!(violation, None, "{preset:?} known {known}");
            for i in 0..3 {
                assert!(peak[i] < 1.2 * sound[i], "{preset:?} known {known}: {peak:?} vs {sound:?}");
            }
        }
    }
    let (_, sound) = closed_loop(Preset::Kiwi, ControllerParams::paper(), None);
    let (_, dead) = closed_loop(Preset::Kiwi, ControllerParams::paper(), Some(f));
    assert!(dead[0] > 5.0 * sound[0] && dead[2] > 5.0 * sound[2], "{dead:?} vs {sound:?}");
}
