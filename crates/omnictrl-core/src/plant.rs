//! The robot: parameters, model coefficients, wheel kinematics and dynamics,
//! paper eqs. (1)–(5) and (8), with the corrections listed in `docs/errata.md`.

use crate::error::{positive, Error};
use crate::linalg::{inverse, mat_vec, rotate, Mat3, Vec3};
use crate::real::cast;
use crate::real::Real;

/// Physical parameters of a three-wheeled omnidirectional robot (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams<T> {
    /// Mass of the robot, kg.
    pub m: T,
    /// Distance from the centre of mass to each wheel, m.
    pub l: T,
    /// Wheel radius, m.
    pub r: T,
    /// Yaw moment of inertia of the robot, kg m².
    pub iv: T,
    /// Moment of inertia of one wheel about its axle, kg m².
    pub iw: T,
    /// Viscous friction coefficient of a wheel, N m s / rad.
    pub c: T,
    /// Gear (reduction) ratio from motor to wheel, dimensionless.
    pub n: T,
}

impl<T: Real> PlantParams<T> {
    /// The robot of the paper's simulation: m = 9 kg, L = 0.4 m, r = 0.05 m,
    /// Iv = 11 kg m², Iw = 0.05 kg m², c = 0.02 N m s, n = 1.
    pub fn paper() -> Self {
        PlantParams {
            m: T::lit(9.0),
            l: T::lit(0.4),
            r: T::lit(0.05),
            iv: T::lit(11.0),
            iw: T::lit(0.05),
            c: T::lit(0.02),
            n: T::lit(1.0),
        }
    }
}

impl<T: Real> Default for PlantParams<T> {
    fn default() -> Self {
        Self::paper()
    }
}

/// The lumped coefficients of the model (5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients<T> {
    /// Translational damping `a1 = -3c / D1`, 1/s (negative).
    pub a1: T,
    /// Coriolis coupling `a2 = 2 m r² / D1`, dimensionless.
    pub a2: T,
    /// Rotational damping `a3 = -3 c L² / D2`, 1/s (negative).
    pub a3: T,
    /// Translational input gain `b1 = n r / D1`, 1/(kg m).
    pub b1: T,
    /// Rotational input gain `b2 = n r L / D2`, 1/(kg m²).
    pub b2: T,
}

impl<T: Real> PlantParams<T> {
    /// Checks that every parameter is positive and finite; the error names
    /// the field in `group` (`plant.m`, `model.Iv`, …).
    pub fn validate(&self, group: ParamGroup) -> Result<(), Error> {
        let p = self;
        let values = [p.m, p.l, p.r, p.iv, p.iw, p.c, p.n];
        for (name, v) in group.names().iter().zip(values) {
            positive(name, None, v.to_f64_lossless())?;
        }
        Ok(())
    }

    /// The coefficients of (5), with `D1 = 3 Iw + 2 m r²` and
    /// `D2 = 3 Iw L² + Iv r²` (no validation: see [`Plant::new`]).
    pub fn coefficients(&self) -> Coefficients<T> {
        let p = self;
        let three = T::lit(3.0);
        let two = T::lit(2.0);
        let d1 = three * p.iw + two * p.m * p.r * p.r; // D1 = 3 Iw + 2 m r²
        let d2 = three * p.iw * p.l * p.l + p.iv * p.r * p.r; // D2 = 3 Iw L² + Iv r²
        Coefficients {
            a1: -three * p.c / d1,             // (5) a1 = -3c / D1 (sign corrected)
            a2: two * p.m * p.r * p.r / d1,    // (5) a2 = 2 m r² / D1
            a3: -three * p.c * p.l * p.l / d2, // (5) a3 = -3 c L² / D2 (sign corrected)
            b1: p.n * p.r / d1,                // (5) b1 = n r / D1
            b2: p.n * p.r * p.l / d2,          // (5) b2 = n r L / D2 (paper's k = n)
        }
    }
}

/// The input matrix B of (5) for the gains `b1`, `b2`, second row corrected.
pub fn input_matrix<T: Real>(b1: T, b2: T) -> Mat3<T> {
    let s3 = T::lit(3.0).sqrt();
    [
        [-b1, -b1, T::lit(2.0) * b1],   // (5) row 1
        [s3 * b1, -s3 * b1, T::zero()], // (5) row 2, corrected: (√3 b1, -√3 b1, 0)
        [b2, b2, b2],                   // (5) row 3
    ]
}

/// `B^-1`, or `None` when the core counts B as singular: `det B` not finite
/// or `|det B| <= eps max|B_ij|³` (`eps` the float type's epsilon).
pub fn invert_input_matrix<T: Real>(b: &Mat3<T>) -> Option<Mat3<T>> {
    inverse(b, T::epsilon())
}

/// Which parameter group a [`Plant`] was built from; it prefixes field names
/// in errors (`plant.m` for the simulated robot, `model.m` for the
/// controller's nominal model).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamGroup {
    /// The simulated (true) robot.
    Plant,
    /// The controller's nominal model.
    Model,
}

impl ParamGroup {
    fn names(self) -> [&'static str; 8] {
        match self {
            ParamGroup::Plant => {
                ["plant.m", "plant.L", "plant.r", "plant.Iv", "plant.Iw", "plant.c", "plant.n", "plant"]
            }
            ParamGroup::Model => {
                ["model.m", "model.L", "model.r", "model.Iv", "model.Iw", "model.c", "model.n", "model"]
            }
        }
    }
}

/// Drive directions `d_i` of the three wheels in the body frame (from
/// eq. 3): the force of wheel i on the chassis is `f_i d_i`.
/// `d1 = (-1/2, √3/2)`, `d2 = (-1/2, -√3/2)`, `d3 = (1, 0)`.
pub fn drive_directions<T: Real>() -> [[T; 2]; 3] {
    let h = T::lit(0.5);
    let s = T::lit(3.0).sqrt() * h;
    [[-h, s], [-h, -s], [T::one(), T::zero()]]
}

/// The robot model, built once from [`PlantParams`] and never changed.
///
/// `V' = A1 V + F(V) + B sat(tau) + d` (5)(8), with
/// `A1 = diag(a1, a1, a3)`, `F(V) = (a2 w vy, -a2 w vx, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(non_snake_case)]
pub struct Plant<T> {
    params: PlantParams<T>,
    /// Translational damping, 1/s (negative).
    pub a1: T,
    /// Coriolis coupling, dimensionless.
    pub a2: T,
    /// Rotational damping, 1/s (negative).
    pub a3: T,
    /// Translational input gain, 1/(kg m).
    pub b1: T,
    /// Rotational input gain, 1/(kg m²).
    pub b2: T,
    /// Input matrix B of eq. (5), corrected second row.
    pub B: Mat3<T>,
    /// Its inverse, used by the torque law (25).
    pub B_inv: Mat3<T>,
}

impl<T: Real> Plant<T> {
    /// Builds the model. Every parameter must be positive and finite, and the
    /// resulting B invertible; the error names the field (`plant.m`, …).
    pub fn new(params: PlantParams<T>, group: ParamGroup) -> Result<Self, Error> {
        let names = group.names();
        let p = params;
        p.validate(group)?;
        let Coefficients { a1, a2, a3, b1, b2 } = p.coefficients();
        #[allow(non_snake_case)]
        let B = input_matrix(b1, b2);
        #[allow(non_snake_case)]
        let B_inv = invert_input_matrix(&B)
            .ok_or(Error::SingularInputMatrix { field: names[7], det: crate::linalg::det(&B).to_f64_lossless() })?;
        Ok(Plant { params, a1, a2, a3, b1, b2, B, B_inv })
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &PlantParams<T> {
        &self.params
    }

    /// Known part of the dynamics `G(V) = A1 V + F(V)` (Assumption 3): the
    /// function the controller's RBF network learns.
    #[inline(always)]
    pub fn drift(&self, v: &Vec3<T>) -> Vec3<T> {
        [
            self.a1 * v[0] + self.a2 * v[2] * v[1], // (5) a1 vx + a2 w vy
            self.a1 * v[1] - self.a2 * v[2] * v[0], // (5) a1 vy - a2 w vx
            self.a3 * v[2],                         // (5) a3 w
        ]
    }

    /// Body acceleration `V' = A1 V + F(V) + B tau_sat + d` (5)(8).
    #[inline(always)]
    pub fn acceleration(&self, v: &Vec3<T>, tau_sat: &Vec3<T>, d: &Vec3<T>) -> Vec3<T> {
        let g = self.drift(v);
        let bt = mat_vec(&self.B, tau_sat);
        [g[0] + bt[0] + d[0], g[1] + bt[1] + d[1], g[2] + bt[2] + d[2]]
    }

    /// Time derivative of the full state `(q, V)`: `q' = S(theta) V` (1) and (8).
    #[inline(always)]
    pub fn derivative(&self, q: &Vec3<T>, v: &Vec3<T>, tau_sat: &Vec3<T>, d: &Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        let (s, c) = q[2].sin_cos_fast();
        self.derivative_at(s, c, v, tau_sat, d)
    }

    /// [`Plant::derivative`] with `(sin θ, cos θ)` of the pose given (the
    /// integrator carries them between its stages).
    #[inline(always)]
    pub fn derivative_at(&self, sin: T, cos: T, v: &Vec3<T>, tau_sat: &Vec3<T>, d: &Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        (rotate(sin, cos, v), self.acceleration(v, tau_sat, d)) // (1), (5)/(8)
    }

    /// Wheel angular speeds (rad/s) for a body velocity `V`:
    /// `r w_i = d_i · (vx, vy) + L w` (from eq. 3; the paper's eq. 2 matrix
    /// is not the inverse of this map).
    pub fn wheel_speeds(&self, v: &Vec3<T>) -> Vec3<T> {
        let d = drive_directions::<T>();
        let p = &self.params;
        let mut w = [T::zero(); 3];
        for (wi, di) in w.iter_mut().zip(d) {
            *wi = (di[0] * v[0] + di[1] * v[1] + p.l * v[2]) / p.r;
        }
        w
    }

    /// Body velocity for given wheel speeds, the inverse of
    /// [`Plant::wheel_speeds`]: `V = r (2/3 Σ d_i w_i, 1/(3L) Σ w_i)`.
    pub fn body_velocity(&self, wheels: &Vec3<T>) -> Vec3<T> {
        let d = drive_directions::<T>();
        let p = &self.params;
        let k = T::lit(2.0 / 3.0) * p.r;
        let mut v = [T::zero(); 3];
        for (wi, di) in wheels.iter().zip(d) {
            v[0] = v[0] + k * di[0] * *wi;
            v[1] = v[1] + k * di[1] * *wi;
            v[2] = v[2] + p.r * *wi / (T::lit(3.0) * p.l);
        }
        v
    }
}

impl<T: Real> PlantParams<T> {
    /// The same parameters in another float type.
    pub fn cast<U: Real>(&self) -> PlantParams<U> {
        PlantParams {
            m: cast(self.m),
            l: cast(self.l),
            r: cast(self.r),
            iv: cast(self.iv),
            iw: cast(self.iw),
            c: cast(self.c),
            n: cast(self.n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{mat_mul, Mat3};

    fn paper() -> Plant<f64> {
        Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap()
    }

    /// Builds B and A1 from the wheel geometry of eqs. (3)–(4) alone:
    /// wheel force f_i = (n tau_i - Iw w_i' - c w_i) / r with
    /// r w_i = d_i . v + L w, so M_eff V' = (n/r) J^T tau - (c/r²) J^T J V,
    /// M_eff = diag(m, m, Iv) + (Iw/r²) J^T J, J rows = (d_ix, d_iy, L).
    fn from_geometry(p: &PlantParams<f64>) -> (Mat3<f64>, Mat3<f64>) {
        let d = drive_directions::<f64>();
        let j: Mat3<f64> = [[d[0][0], d[0][1], p.l], [d[1][0], d[1][1], p.l], [d[2][0], d[2][1], p.l]];
        let mut jt = [[0.0; 3]; 3];
        for i in 0..3 {
            for k in 0..3 {
                jt[i][k] = j[k][i];
            }
        }
        let jtj = mat_mul(&jt, &j);
        let mut m_eff = [[0.0; 3]; 3];
        for i in 0..3 {
            for k in 0..3 {
                m_eff[i][k] = p.iw / (p.r * p.r) * jtj[i][k];
            }
        }
        m_eff[0][0] += p.m;
        m_eff[1][1] += p.m;
        m_eff[2][2] += p.iv;
        let m_inv = inverse(&m_eff, 1e-15).unwrap();
        let mut input = [[0.0; 3]; 3];
        let mut damp = [[0.0; 3]; 3];
        for i in 0..3 {
            for k in 0..3 {
                input[i][k] = p.n / p.r * jt[i][k];
                damp[i][k] = -p.c / (p.r * p.r) * jtj[i][k];
            }
        }
        (mat_mul(&m_inv, &input), mat_mul(&m_inv, &damp))
    }

    #[test]
    fn b_matches_wheel_geometry() {
        for p in [PlantParams::paper(), PlantParams { m: 3.0, l: 0.15, r: 0.03, iv: 0.2, iw: 0.001, c: 0.1, n: 19.0 }] {
            let plant = Plant::new(p, ParamGroup::Plant).unwrap();
            let (b, a) = from_geometry(&p);
            for i in 0..3 {
                for k in 0..3 {
                    assert!((plant.B[i][k] - b[i][k]).abs() < 1e-12 * plant.b1.max(1.0), "B[{i}][{k}]");
                }
            }
            assert!((a[0][0] - plant.a1).abs() < 1e-12);
            assert!((a[1][1] - plant.a1).abs() < 1e-12);
            assert!((a[2][2] - plant.a3).abs() < 1e-12);
            assert!(a[0][1].abs() < 1e-12 && a[0][2].abs() < 1e-12 && a[1][2].abs() < 1e-12);
        }
    }

    #[test]
    fn paper_coefficients() {
        let p = paper();
        let d1 = 0.15 + 2.0 * 9.0 * 0.0025;
        assert!((p.a1 + 0.06 / d1).abs() < 1e-15);
        assert!(p.a1 < 0.0 && p.a3 < 0.0);
        assert!((p.b1 - 0.05 / d1).abs() < 1e-15);
    }

    #[test]
    fn wheel_kinematics_round_trip() {
        let p = paper();
        let v = [0.3, -0.2, 0.7];
        let back = p.body_velocity(&p.wheel_speeds(&v));
        for i in 0..3 {
            assert!((back[i] - v[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let mut p = PlantParams::<f64>::paper();
        p.m = -1.0;
        let e = Plant::new(p, ParamGroup::Plant).unwrap_err();
        assert_eq!(e.field(), "plant.m");
        p.m = 9.0;
        p.iw = f64::NAN;
        assert_eq!(Plant::new(p, ParamGroup::Model).unwrap_err().field(), "model.Iw");
    }

    #[test]
    fn works_in_f32() {
        let p = Plant::<f32>::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        assert!((p.b1 - 0.256_410_26).abs() < 1e-6);
    }
}
