//! The robot: parameters, model coefficients, wheel kinematics and dynamics,
//! paper eqs. (1)–(5) and (8), with the corrections listed in `docs/errata.md`.

use crate::allocation::right_inverse;
use crate::error::{positive, Error};
use crate::lanes::{Lane, V3};
use crate::linalg::{inverse, mat_vec, rotate, Mat3, Vec3};
use crate::real::cast;
use crate::real::Real;
pub use crate::robot::{Geometry, Preset, Wheel};
use crate::wheels::{apply, Allocation, InputMatrix, Wheels, MAX_WHEELS};

/// Physical parameters of an omnidirectional robot (SI units); its wheels
/// are a [`Layout`].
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

/// The robot model, built once from [`PlantParams`] and a wheel [`Layout`],
/// never changed.
///
/// `V' = A V + K (w vy, -w vx, 0) + B sat(tau) + d` (5)(8). For the paper's
/// three-wheeled robot `A = diag(a1, a1, a3)`, `K = diag(a2, a2, ·)` and
/// `B` are the closed forms of (5); for another layout they come from
/// [`Geometry::model`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(non_snake_case)]
pub struct Plant<T> {
    params: PlantParams<T>,
    geometry: Geometry<T>,
    fault: Option<WheelFault<T>>,
    /// The paper's robot, kept in the closed form of (5).
    closed_form: bool,
    /// Translational damping, 1/s (negative): `A[0][0]`.
    pub a1: T,
    /// Coriolis coupling, dimensionless: `K[0][0]`.
    pub a2: T,
    /// Rotational damping, 1/s (negative): `A[2][2]`.
    pub a3: T,
    /// Translational input gain of (5), 1/(kg m); 0 for a layout other than the paper's.
    pub b1: T,
    /// Rotational input gain of (5), 1/(kg m²); 0 for a layout other than the paper's.
    pub b2: T,
    /// Damping matrix `A`, 1/s.
    pub A: Mat3<T>,
    /// Coriolis coupling `K`: the drift has `K (w vy, -w vx, 0)`.
    pub K: Mat3<T>,
    /// Input matrix B, 3 × N (for the paper's robot: eq. (5), corrected second row).
    pub B: InputMatrix<T>,
    /// Its right inverse (`B^-1` for three wheels, `B^T (B B^T)^-1` for more),
    /// used by the torque law (25) before the allocation.
    pub B_inv: Allocation<T>,
}

/// Which layout a model is built for: a named one, sized by the parameters'
/// `L` and `r`, or wheels given one by one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layout<T> {
    /// A preset (the paper's robot is [`Preset::Kiwi`], the default).
    Preset(Preset),
    /// The wheels as given.
    Custom(Geometry<T>),
}

impl<T> Default for Layout<T> {
    fn default() -> Self {
        Layout::Preset(Preset::Kiwi)
    }
}

impl<T: Real> Layout<T> {
    /// The wheels of this layout for the parameters' `L` and `r`.
    pub fn geometry(&self, params: &PlantParams<T>) -> Result<Geometry<T>, Error> {
        match self {
            Layout::Preset(p) => Geometry::preset(*p, params.l, params.r),
            Layout::Custom(g) => Ok(*g),
        }
    }

    /// The same layout in another float type.
    pub fn cast<U: Real>(&self) -> Layout<U> {
        match self {
            Layout::Preset(p) => Layout::Preset(*p),
            Layout::Custom(g) => Layout::Custom(g.cast()),
        }
    }

    /// The number of wheels.
    pub fn n_wheels(&self) -> usize {
        match self {
            Layout::Preset(Preset::Kiwi) => 3,
            Layout::Preset(_) => 4,
            Layout::Custom(g) => g.n(),
        }
    }
}

/// A wheel that delivers only a fraction of its torque from some time on
/// (a worn gearbox, a failing driver, a wheel off the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelFault<T> {
    /// The wheel (0-based).
    pub wheel: usize,
    /// Fraction `lambda` of the commanded torque it delivers, from 0 (dead) to 1.
    pub effectiveness: T,
    /// Time from which it does, s.
    pub start: T,
}

impl<T: Real> WheelFault<T> {
    /// Checks the wheel index against `n` wheels, `0 <= lambda <= 1` and a
    /// finite start; errors name `faults.wheel.*`.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        if self.wheel >= n {
            return Err(Error::OutOfRange {
                field: "faults.wheel.wheel",
                index: None,
                value: (self.wheel + 1) as f64,
                allowed: "a wheel of the robot, from 1 to its number of wheels",
            });
        }
        let l = self.effectiveness.to_f64_lossless();
        if !(0.0..=1.0).contains(&l) {
            return Err(Error::OutOfRange {
                field: "faults.wheel.effectiveness",
                index: None,
                value: l,
                allowed: "from 0 to 1",
            });
        }
        crate::error::finite("faults.wheel.start", None, self.start.to_f64_lossless())
    }

    /// The per-wheel effectiveness at time `t`: `lambda` on the failing
    /// wheel from `start` on, 1 elsewhere.
    #[inline(always)]
    pub fn effectiveness_at(&self, t: T) -> Wheels<T> {
        let mut e = [T::one(); MAX_WHEELS];
        if t >= self.start {
            e[self.wheel.min(MAX_WHEELS - 1)] = self.effectiveness;
        }
        e
    }

    /// The same fault in another float type.
    pub fn cast<U: Real>(&self) -> WheelFault<U> {
        WheelFault { wheel: self.wheel, effectiveness: cast(self.effectiveness), start: cast(self.start) }
    }
}

impl<T: Real> Plant<T> {
    /// The paper's three-wheeled robot. Every parameter must be positive
    /// and finite, and the resulting B invertible; the error names the field
    /// (`plant.m`, …).
    pub fn new(params: PlantParams<T>, group: ParamGroup) -> Result<Self, Error> {
        Self::with_layout(params, &Layout::default(), group)
    }

    /// A robot of the given layout. The paper's robot keeps the closed forms
    /// of (5) (bit for bit); any other layout is derived from its wheels
    /// ([`Geometry::model`]).
    pub fn with_layout(params: PlantParams<T>, layout: &Layout<T>, group: ParamGroup) -> Result<Self, Error> {
        let names = group.names();
        let p = params;
        p.validate(group)?;
        let geometry = layout.geometry(&p)?;
        let n = geometry.n();
        let zero = T::zero();
        // The paper's robot, however it was named: its wheels are the kiwi's for these L and r.
        let closed_form = geometry == Geometry::kiwi(&p)?;
        let plant = if closed_form {
            let Coefficients { a1, a2, a3, b1, b2 } = p.coefficients();
            #[allow(non_snake_case)]
            let B3 = input_matrix(b1, b2);
            #[allow(non_snake_case)]
            let B_inv3 = invert_input_matrix(&B3).ok_or(Error::SingularInputMatrix {
                field: names[7],
                det: crate::linalg::det(&B3).to_f64_lossless(),
            })?;
            let mut plant = Self::blank(p, geometry);
            plant.closed_form = true;
            plant.A = [[a1, zero, zero], [zero, a1, zero], [zero, zero, a3]];
            plant.K = [[a2, zero, zero], [zero, a2, zero], [zero, zero, zero]];
            (plant.a1, plant.a2, plant.a3, plant.b1, plant.b2) = (a1, a2, a3, b1, b2);
            for r in 0..3 {
                plant.B[r][..3].copy_from_slice(&B3[r]);
                for w in 0..3 {
                    plant.B_inv[w][r] = B_inv3[w][r];
                }
            }
            plant
        } else {
            let model = geometry.model(&p)?;
            let mut plant = Self::blank(p, geometry);
            (plant.A, plant.K, plant.B) = (model.a, model.k, model.b);
            (plant.a1, plant.a2, plant.a3) = (model.a[0][0], model.k[0][0], model.a[2][2]);
            let (p_inv, full_rank) = right_inverse(&plant.B, n, T::zero()); // the allocation's own right inverse
            if !full_rank {
                return Err(Error::SingularInputMatrix { field: names[7], det: 0.0 });
            }
            plant.B_inv = p_inv;
            plant
        };
        Ok(plant)
    }

    fn blank(params: PlantParams<T>, geometry: Geometry<T>) -> Self {
        let z = T::zero();
        Plant {
            params,
            geometry,
            fault: None,
            closed_form: false,
            a1: z,
            a2: z,
            a3: z,
            b1: z,
            b2: z,
            A: [[z; 3]; 3],
            K: [[z; 3]; 3],
            B: [[z; MAX_WHEELS]; 3],
            B_inv: [[z; 3]; MAX_WHEELS],
        }
    }

    /// This robot with a wheel that fails (see [`WheelFault`]).
    pub fn with_fault(mut self, fault: WheelFault<T>) -> Result<Self, Error> {
        fault.validate(self.n_wheels())?;
        self.fault = Some(fault);
        Ok(self)
    }

    /// The failing wheel, if any.
    pub fn fault(&self) -> Option<&WheelFault<T>> {
        self.fault.as_ref()
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &PlantParams<T> {
        &self.params
    }

    /// The wheels.
    pub fn geometry(&self) -> &Geometry<T> {
        &self.geometry
    }

    /// Whether this is the paper's robot in the closed form of (5) (the kiwi
    /// preset): its kinematics keep the paper's operations, bit for bit.
    #[inline(always)]
    pub(crate) fn closed_form(&self) -> bool {
        self.closed_form
    }

    /// The number of wheels N.
    #[inline(always)]
    pub fn n_wheels(&self) -> usize {
        self.geometry.n()
    }

    /// The torque the wheels deliver at time `t` for the applied `tau`: `tau`
    /// itself, or `lambda tau_i` on a failing wheel.
    #[inline(always)]
    pub fn delivered(&self, t: T, tau: &Wheels<T>) -> Wheels<T> {
        match &self.fault {
            None => *tau,
            Some(f) => {
                let e = f.effectiveness_at(t);
                core::array::from_fn(|i| e[i] * tau[i])
            }
        }
    }

    /// The input matrix of the first three wheels (the paper's robot's B).
    pub fn b3(&self) -> Mat3<T> {
        [
            [self.B[0][0], self.B[0][1], self.B[0][2]],
            [self.B[1][0], self.B[1][1], self.B[1][2]],
            [self.B[2][0], self.B[2][1], self.B[2][2]],
        ]
    }

    /// The right inverse's first three rows (the paper's robot's `B^-1`).
    pub fn b3_inv(&self) -> Mat3<T> {
        [self.B_inv[0], self.B_inv[1], self.B_inv[2]]
    }

    /// Known part of the dynamics `G(V) = A V + K (w vy, -w vx, 0)`
    /// (Assumption 3): the function the controller's RBF network learns.
    /// For the paper's robot, computed in that closed form of (5):
    /// `(a1 vx + a2 w vy, a1 vy - a2 w vx, a3 w)`.
    #[inline(always)]
    pub fn drift(&self, v: &Vec3<T>) -> Vec3<T> {
        if self.closed_form() {
            return drift_closed(self.a1, self.a2, self.a3, v);
        }
        drift_general(&self.A, &self.K, v)
    }

    /// `B tau_sat`: the body-frame force per unit inertia of the wheel
    /// torques (m/s², m/s², rad/s²), the input term of (5).
    #[inline(always)]
    pub fn input(&self, tau_sat: &Wheels<T>) -> Vec3<T> {
        apply(&self.B, tau_sat, self.n_wheels())
    }

    /// Body acceleration `V' = G(V) + B tau_sat + d` (5)(8).
    #[inline(always)]
    pub fn acceleration(&self, v: &Vec3<T>, tau_sat: &Wheels<T>, d: &Vec3<T>) -> Vec3<T> {
        self.acceleration_from(v, &self.input(tau_sat), d)
    }

    /// Time derivative of the full state `(q, V)`: `q' = S(theta) V` (1) and (8).
    #[inline(always)]
    pub fn derivative(&self, q: &Vec3<T>, v: &Vec3<T>, tau_sat: &Wheels<T>, d: &Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        let (s, c) = q[2].sin_cos_fast();
        self.derivative_at(s, c, v, tau_sat, d)
    }

    /// [`Plant::derivative`] with `(sin θ, cos θ)` of the pose given (the
    /// integrator carries them between its stages).
    #[inline(always)]
    pub fn derivative_at(&self, sin: T, cos: T, v: &Vec3<T>, tau_sat: &Wheels<T>, d: &Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        self.derivative_from(sin, cos, v, &self.input(tau_sat), d)
    }

    /// Wheel angular speeds (rad/s) for a body velocity `V`: `w = J V`
    /// ([`Geometry::jacobian`]); for the paper's robot
    /// `r w_i = d_i · (vx, vy) + L w` (from eq. 3; the paper's eq. 2 matrix
    /// is not the inverse of this map).
    pub fn wheel_speeds(&self, v: &Vec3<T>) -> Wheels<T> {
        let mut w = [T::zero(); MAX_WHEELS];
        if self.closed_form() {
            let p = &self.params;
            for (wi, di) in w.iter_mut().zip(drive_directions::<T>()) {
                *wi = (di[0] * v[0] + di[1] * v[1] + p.l * v[2]) / p.r; // (3)
            }
            return w;
        }
        for (wi, j) in w.iter_mut().zip(self.geometry.jacobian()).take(self.n_wheels()) {
            *wi = j[0] * v[0] + j[1] * v[1] + j[2] * v[2]; // w = J V
        }
        w
    }

    /// Body velocity for given wheel speeds: the least-squares inverse of
    /// [`Plant::wheel_speeds`], `V = (J^T J)^-1 J^T w` (exact for three
    /// wheels; for the paper's robot `V = r (2/3 Σ d_i w_i, 1/(3L) Σ w_i)`).
    pub fn body_velocity(&self, wheels: &Wheels<T>) -> Vec3<T> {
        let mut v = [T::zero(); 3];
        if self.closed_form() {
            let p = &self.params;
            let k = T::lit(2.0 / 3.0) * p.r;
            for (wi, di) in wheels.iter().zip(drive_directions::<T>()) {
                v[0] = v[0] + k * di[0] * *wi;
                v[1] = v[1] + k * di[1] * *wi;
                v[2] = v[2] + p.r * *wi / (T::lit(3.0) * p.l);
            }
            return v;
        }
        let j = self.geometry.jacobian();
        let mut jtw = [T::zero(); 3];
        for (jk, wk) in j.iter().zip(wheels).take(self.n_wheels()) {
            for c in 0..3 {
                jtw[c] = jtw[c] + jk[c] * *wk; // J^T w
            }
        }
        match inverse(&self.geometry.gram(), T::epsilon()) {
            Some(g) => mat_vec(&g, &jtw), // (J^T J)^-1 J^T w
            None => v,
        }
    }
}

/// The rigid body's equations (1) and (5)/(8), written once over lanes: a
/// robot ([`Plant`], one lane wide, `L = T`) or a chunk of robots, one per
/// lane (the batch simulator's). The integrator ([`crate::sim::rk4_lanes`])
/// steps any of them.
pub trait Dynamics<L: Lane> {
    /// Known part of the dynamics `G(V)` (5).
    fn drift(&self, v: &V3<L>) -> V3<L>;
    /// `B tau_sat`, the input term of (5).
    fn input(&self, tau_sat: &Wheels<L>) -> V3<L>;

    /// Body acceleration `V' = G(V) + B tau_sat + d` (5)(8), with the input
    /// term `B tau_sat` given ([`Dynamics::input`]: an integrator holding
    /// the torque over a period computes it once for all its stages).
    #[inline(always)]
    fn acceleration_from(&self, v: &V3<L>, b_tau: &V3<L>, d: &V3<L>) -> V3<L> {
        let g = self.drift(v);
        [g[0] + b_tau[0] + d[0], g[1] + b_tau[1] + d[1], g[2] + b_tau[2] + d[2]]
        // (5)(8)
    }

    /// `(q', V')` at the heading `(sin θ, cos θ)` with the input term given:
    /// `q' = S(theta) V` (1) and (5)/(8).
    #[inline(always)]
    fn derivative_from(&self, sin: L, cos: L, v: &V3<L>, b_tau: &V3<L>, d: &V3<L>) -> (V3<L>, V3<L>) {
        (rotate(sin, cos, v), self.acceleration_from(v, b_tau, d)) // (1), (5)/(8)
    }
}

impl<T: Real> Dynamics<T> for Plant<T> {
    #[inline(always)]
    fn drift(&self, v: &Vec3<T>) -> Vec3<T> {
        Plant::drift(self, v)
    }
    #[inline(always)]
    fn input(&self, tau_sat: &Wheels<T>) -> Vec3<T> {
        Plant::input(self, tau_sat)
    }
}

/// `G(V)` of the paper's robot in the closed form of (5), with `a1`, `a2`, `a3` of (5).
#[inline(always)]
pub fn drift_closed<L: Lane>(a1: L, a2: L, a3: L, v: &V3<L>) -> V3<L> {
    [
        a1 * v[0] + a2 * v[2] * v[1], // (5) a1 vx + a2 w vy
        a1 * v[1] - a2 * v[2] * v[0], // (5) a1 vy - a2 w vx
        a3 * v[2],                    // (5) a3 w
    ]
}

/// `G(V) = A V + K (w vy, -w vx, 0)` (5) of any layout's damping `A` and coupling `K`.
#[inline(always)]
pub fn drift_general<L: Lane>(a: &Mat3<L>, k: &Mat3<L>, v: &V3<L>) -> V3<L> {
    core::array::from_fn(|i| {
        let damping = a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2]; // (5) A V
        let coriolis = k[i][0] * v[2] * v[1] - k[i][1] * v[2] * v[0]; // (5) K (w vy, -w vx)
        damping + coriolis
    })
}

/// The dynamics of a robot's wheels ([`crate::robot`]) on a body of the
/// given mass, inertias, friction and gear.
impl<T: Real> Geometry<T> {
    /// The paper's robot for the parameters' `L` and `r`.
    pub fn kiwi(params: &PlantParams<T>) -> Result<Self, Error> {
        Self::preset(Preset::Kiwi, params.l, params.r)
    }

    /// The body-frame model of these wheels on a robot of the given mass,
    /// inertias, friction and gear (`params.l` and `params.r` are not used:
    /// the wheels carry their own positions and radii).
    pub fn model(&self, params: &PlantParams<T>) -> Result<Model<T>, Error> {
        let jtj = self.gram();
        let mut mass = [[T::zero(); 3]; 3];
        for (a, row) in mass.iter_mut().enumerate() {
            for (b, cell) in row.iter_mut().enumerate() {
                *cell = params.iw * jtj[a][b]; // Iw J^T J
            }
        }
        mass[0][0] = mass[0][0] + params.m; // M = diag(m, m, Iv) + Iw J^T J
        mass[1][1] = mass[1][1] + params.m;
        mass[2][2] = mass[2][2] + params.iv;
        let m_inv = inverse(&mass, T::epsilon()).ok_or(Error::SingularInputMatrix {
            field: "robot.wheels",
            det: crate::linalg::det(&mass).to_f64_lossless(),
        })?;
        let j = self.jacobian();
        let mut b = [[T::zero(); MAX_WHEELS]; 3];
        let mut a = [[T::zero(); 3]; 3];
        let mut k = [[T::zero(); 3]; 3];
        for r in 0..3 {
            for (w, jw) in j.iter().enumerate().take(self.n()) {
                let mj = m_inv[r][0] * jw[0] + m_inv[r][1] * jw[1] + m_inv[r][2] * jw[2];
                b[r][w] = params.n * mj; // B = n M^-1 J^T
            }
            for c in 0..3 {
                let mg = m_inv[r][0] * jtj[0][c] + m_inv[r][1] * jtj[1][c] + m_inv[r][2] * jtj[2][c];
                a[r][c] = -params.c * mg; // A = -c M^-1 J^T J
                k[r][c] = params.m * m_inv[r][c]; // K = m M^-1
            }
        }
        Ok(Model { mass, b, a, k })
    }
}

/// The body-frame model derived from a [`Geometry`]:
/// `V' = A V + K (w vy, -w vx, 0) + B tau + d`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(non_snake_case)]
pub struct Model<T> {
    /// The mass matrix `M = diag(m, m, Iv) + Iw J^T J` (kg; kg m for the
    /// cross terms; kg m² for yaw).
    pub mass: Mat3<T>,
    /// The input matrix `B = n M^-1 J^T`, 3 × N.
    pub b: InputMatrix<T>,
    /// The damping `A = -c M^-1 J^T J`, 1/s.
    pub a: Mat3<T>,
    /// The Coriolis coupling `K = m M^-1` (dimensionless in its
    /// translational block).
    pub k: Mat3<T>,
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
