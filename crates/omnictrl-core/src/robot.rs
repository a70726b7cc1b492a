//! The robot's wheels: where they are, which way they drive, their radius
//! and the angle of their rollers, and the body-frame model that follows
//! from them (`docs/robots.md` has the derivation and the figures).
//!
//! Wheel `i` sits at `p_i = (px, py)` in the body frame (m, from the centre
//! of mass), drives along the unit vector `d_i` (a positive wheel speed
//! moves the chassis along `+d_i`), has radius `r_i`, and its rollers'
//! axles make the angle `gamma_i` with `d_i`, towards the wheel's axle
//! `a_i = z × d_i` (0 for an omni wheel, ±45° for a mecanum wheel). Rolling
//! without slip along the roller's axle gives the wheel speed
//!
//! ```text
//! r_i w_i = e_i · (vx - w py, vy + w px),   e_i = d_i + tan(gamma_i) a_i
//! ```
//!
//! so `w = J V` with `J_i = (e_ix, e_iy, px e_iy - py e_ix) / r_i`. With the
//! wheels' axle inertia `Iw`, viscous friction `c` and gear `n` (the same on
//! every wheel), Lagrange's equations of the chassis (mass `m`, yaw inertia
//! `Iv`, both of the whole robot) give
//!
//! ```text
//! M V' = n J^T tau - c J^T J V + m w (vy, -vx, 0),   M = diag(m, m, Iv) + Iw J^T J
//! ```
//!
//! hence `B = n M^-1 J^T`, the damping `A = -c M^-1 J^T J` and the Coriolis
//! coupling `K = m M^-1` (its first two columns act on `w (vy, -vx)`), which
//! [`crate::plant`] derives from the geometry here. For the paper's
//! three-wheeled robot this is its model (5), which the [`crate::Plant`]
//! keeps in the paper's closed form, bit for bit.

use crate::error::{positive, Error};
use crate::linalg::{det, Mat3};
use crate::real::{cast, Real};
use crate::wheels::{MAX_WHEELS, MIN_WHEELS};

/// One wheel of the robot (SI units, body frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wheel<T> {
    /// Contact point's position `p_i = (px, py)` from the centre of mass, m.
    pub position: [T; 2],
    /// Unit drive direction `d_i`: a positive wheel speed moves the chassis along it.
    pub direction: [T; 2],
    /// Radius `r_i`, m.
    pub radius: T,
    /// Angle `gamma_i` of the rollers' axles from `d_i` towards `a_i = z × d_i`, rad
    /// (0 for an omni wheel, ±π/4 for a mecanum wheel).
    pub roller_angle: T,
}

/// The wheel layouts the core knows by name; their sizes come from the
/// robot's parameters (`L`, the distance from the centre of mass to every
/// wheel, and `r`, the wheel radius).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preset {
    /// The paper's robot: three omni wheels at 30°, 150° and 270°.
    #[default]
    Kiwi,
    /// Four omni wheels at 45°, 135°, 225° and 315°.
    Omni4,
    /// Four mecanum wheels at the corners of a square (`lx = ly = L/√2`),
    /// driving forward, rollers at ∓45° so that they form an X seen from above.
    Mecanum4,
}

impl Preset {
    /// The preset's name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Kiwi => "kiwi",
            Preset::Omni4 => "omni4",
            Preset::Mecanum4 => "mecanum4",
        }
    }
}

/// Largest roller angle the kinematics accept, rad (the factor `tan(gamma)`
/// grows without bound at 90°, where a roller no longer transmits torque).
pub const MAX_ROLLER_ANGLE: f64 = 80.0 * core::f64::consts::PI / 180.0;

/// Smallest distance between two wheels' contact points, relative to the
/// robot's size (the largest `|p_i|`), below which they count as one place.
pub const MIN_WHEEL_SEPARATION: f64 = 1e-6;

/// The wheels of a robot: from [`MIN_WHEELS`] to [`MAX_WHEELS`], checked and
/// with unit drive directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry<T> {
    wheels: [Wheel<T>; MAX_WHEELS],
    n: usize,
    preset: Option<Preset>,
}

impl<T: Real> Geometry<T> {
    /// A robot with the given wheels. Errors name the scenario field
    /// (`robot.wheels`, `robot.wheels.radius`, …) and the wheel (0-based).
    pub fn new(wheels: &[Wheel<T>]) -> Result<Self, Error> {
        let n = wheels.len();
        if !(MIN_WHEELS..=MAX_WHEELS).contains(&n) {
            return Err(Error::OutOfRange {
                field: "robot.wheels",
                index: None,
                value: n as f64,
                allowed: "from 3 to 8 wheels",
            });
        }
        let mut out = [Wheel::default(); MAX_WHEELS];
        let mut size = T::zero();
        for (i, (o, w)) in out.iter_mut().zip(wheels).enumerate() {
            for x in w.position {
                if !x.is_finite() {
                    return Err(out_of_range("robot.wheels.position", i, x, "finite"));
                }
            }
            positive("robot.wheels.radius", Some(i), w.radius.to_f64_lossless())?;
            let [dx, dy] = w.direction;
            let norm = (dx * dx + dy * dy).sqrt();
            if !(norm.is_finite() && norm > T::zero()) {
                return Err(out_of_range("robot.wheels.direction", i, norm, "a finite, non-zero vector"));
            }
            let g = w.roller_angle.to_f64_lossless();
            if !(g.is_finite() && g.abs() <= MAX_ROLLER_ANGLE) {
                return Err(Error::OutOfRange {
                    field: "robot.wheels.roller_angle_deg",
                    index: Some(i),
                    value: g.to_degrees(),
                    allowed: "from -80 to 80 degrees",
                });
            }
            *o = Wheel { direction: [dx / norm, dy / norm], ..*w };
            size = size.max((w.position[0] * w.position[0] + w.position[1] * w.position[1]).sqrt());
        }
        let close = T::lit(MIN_WHEEL_SEPARATION) * size;
        for i in 0..n {
            for j in 0..i {
                let (a, b) = (out[i].position, out[j].position);
                let (ex, ey) = (a[0] - b[0], a[1] - b[1]);
                if (ex * ex + ey * ey).sqrt() <= close {
                    return Err(Error::OutOfRange {
                        field: "robot.wheels.position",
                        index: Some(i),
                        value: (ex * ex + ey * ey).sqrt().to_f64_lossless(),
                        allowed: "a place of its own (distinct from every other wheel's)",
                    });
                }
            }
        }
        let geometry = Geometry { wheels: out, n, preset: None };
        let jtj = geometry.gram();
        let scale = jtj[0][0].max(jtj[1][1]).max(jtj[2][2]);
        let d = det(&jtj);
        if !(d.is_finite() && d > T::epsilon() * T::lit(1e3) * scale * scale * scale) {
            return Err(Error::SingularInputMatrix { field: "robot.wheels", det: d.to_f64_lossless() });
        }
        Ok(geometry)
    }

    /// A named layout, sized by `L` (distance from the centre of mass to
    /// every wheel, m) and `r` (wheel radius, m).
    pub fn preset(preset: Preset, l: T, r: T) -> Result<Self, Error> {
        let deg = |x: f64| T::lit(x.to_radians());
        let at = |phi: T, gamma: T| {
            let (s, c) = (phi.sin(), phi.cos());
            Wheel { position: [l * c, l * s], direction: [-s, c], radius: r, roller_angle: gamma }
        };
        let mut g = match preset {
            Preset::Kiwi => {
                // The paper's d_i = (-1/2, √3/2), (-1/2, -√3/2), (1, 0) exactly, at L (d_iy, -d_ix).
                let h = T::lit(0.5);
                let s = T::lit(3.0).sqrt() * h;
                let d = [[-h, s], [-h, -s], [T::one(), T::zero()]];
                let w = d.map(|d| Wheel {
                    position: [l * d[1], -l * d[0]],
                    direction: d,
                    radius: r,
                    roller_angle: T::zero(),
                });
                Self::new(&w)?
            }
            Preset::Omni4 => Self::new(&[45.0, 135.0, 225.0, 315.0].map(|a| at(deg(a), T::zero())))?,
            Preset::Mecanum4 => {
                let h = l / T::lit(2.0).sqrt();
                let q = T::lit(core::f64::consts::FRAC_PI_4);
                let w = [(h, h, -q), (h, -h, q), (-h, h, q), (-h, -h, -q)].map(|(x, y, gamma)| Wheel {
                    position: [x, y],
                    direction: [T::one(), T::zero()],
                    radius: r,
                    roller_angle: gamma,
                });
                Self::new(&w)?
            }
        };
        g.preset = Some(preset);
        Ok(g)
    }

    /// The number of wheels.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The wheels.
    pub fn wheels(&self) -> &[Wheel<T>] {
        &self.wheels[..self.n]
    }

    /// The preset this geometry was built from, if any.
    pub fn preset_kind(&self) -> Option<Preset> {
        self.preset
    }

    /// The wheel-speed Jacobian `J` (`w = J V`), one row per wheel, 1/m for
    /// the translational columns and dimensionless for the yaw column.
    pub fn jacobian(&self) -> [[T; 3]; MAX_WHEELS] {
        let mut j = [[T::zero(); 3]; MAX_WHEELS];
        for (row, w) in j.iter_mut().zip(self.wheels()) {
            let [dx, dy] = w.direction;
            let t = w.roller_angle.tan();
            let (ex, ey) = (dx - t * dy, dy + t * dx); // e_i = d_i + tan(gamma_i) (z × d_i)
            let [px, py] = w.position;
            *row = [ex / w.radius, ey / w.radius, (px * ey - py * ex) / w.radius];
            // J_i
        }
        j
    }

    /// `J^T J`, the Gram matrix of the wheel-speed Jacobian.
    pub fn gram(&self) -> Mat3<T> {
        let j = self.jacobian();
        let mut g = [[T::zero(); 3]; 3];
        for (a, row) in g.iter_mut().enumerate() {
            for (b, cell) in row.iter_mut().enumerate() {
                let mut s = T::zero();
                for jk in &j[..self.n] {
                    s = s + jk[a] * jk[b];
                }
                *cell = s;
            }
        }
        g
    }

    /// The same wheels in another float type.
    pub fn cast<U: Real>(&self) -> Geometry<U> {
        let mut wheels = [Wheel::default(); MAX_WHEELS];
        for (o, w) in wheels.iter_mut().zip(&self.wheels) {
            *o = Wheel {
                position: [cast(w.position[0]), cast(w.position[1])],
                direction: [cast(w.direction[0]), cast(w.direction[1])],
                radius: cast(w.radius),
                roller_angle: cast(w.roller_angle),
            };
        }
        Geometry { wheels, n: self.n, preset: self.preset }
    }
}

fn out_of_range<T: Real>(field: &'static str, i: usize, x: T, allowed: &'static str) -> Error {
    Error::OutOfRange { field, index: Some(i), value: x.to_f64_lossless(), allowed }
}

#[cfg(test)]
mod tests;
