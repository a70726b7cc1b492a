//! Fixed-size 3-vector and 3x3-matrix helpers (stack only, no allocation).

use crate::lanes::Lane;
use crate::real::{cast, Real};

/// A 3-vector over the axes (x, y, theta), or over the wheels (1, 2, 3).
pub type Vec3<T> = [T; 3];
/// A 3x3 matrix, row major: `m[row][col]`.
pub type Mat3<T> = [[T; 3]; 3];

/// Matrix-vector product `m v`.
#[inline(always)]
pub fn mat_vec<L: Lane>(m: &Mat3<L>, v: &Vec3<L>) -> Vec3<L> {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Matrix product `a b`.
pub fn mat_mul<T: Real>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    let mut out = [[T::zero(); 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

/// Determinant of a 3x3 matrix.
pub fn det<T: Real>(m: &Mat3<T>) -> T {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Inverse by the adjugate, or `None` when `|det|` is not above
/// `rel_tol * max|m_ij|^3` (numerically singular) or not finite.
pub fn inverse<T: Real>(m: &Mat3<T>, rel_tol: T) -> Option<Mat3<T>> {
    let d = det(m);
    let mut scale = T::zero();
    for row in m {
        for &x in row {
            scale = scale.max(x.abs());
        }
    }
    if !d.is_finite() || d.abs() <= rel_tol * scale * scale * scale {
        return None;
    }
    let inv_d = T::one() / d;
    let c = |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    Some([
        [c(1, 1, 2, 2) * inv_d, -c(0, 1, 2, 2) * inv_d, c(0, 1, 1, 2) * inv_d],
        [-c(1, 0, 2, 2) * inv_d, c(0, 0, 2, 2) * inv_d, -c(0, 0, 1, 2) * inv_d],
        [c(1, 0, 2, 1) * inv_d, -c(0, 0, 2, 1) * inv_d, c(0, 0, 1, 1) * inv_d],
    ])
}

/// `true` when every component is finite.
#[inline(always)]
pub fn all_finite<T: Real>(v: &Vec3<T>) -> bool {
    v[0].is_finite() && v[1].is_finite() && v[2].is_finite()
}

/// Rotation `S(theta)` of eq. (1), applied to `v`: body frame to world frame.
#[inline(always)]
pub fn rotate<L: Lane>(sin: L, cos: L, v: &Vec3<L>) -> Vec3<L> {
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1], v[2]]
}

/// `S(theta)^T v`: world frame to body frame.
#[inline(always)]
pub fn rotate_t<L: Lane>(sin: L, cos: L, v: &Vec3<L>) -> Vec3<L> {
    [cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], v[2]]
}

/// A 3-vector in another float type.
#[inline(always)]
pub fn cast3<T: Real, U: Real>(v: &Vec3<T>) -> Vec3<U> {
    [cast(v[0]), cast(v[1]), cast(v[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m: Mat3<f64> = [[2.0, 1.0, 0.5], [-1.0, 3.0, 0.0], [0.25, 0.0, 1.5]];
        let inv = inverse(&m, 1e-12).unwrap();
        let p = mat_mul(&m, &inv);
        for (i, row) in p.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((x - want).abs() < 1e-14, "({i},{j}) = {x}");
            }
        }
    }

    #[test]
    fn singular_matrix_has_no_inverse() {
        let m = [[1.0, 1.0, 2.0], [3.0, 3.0, 0.0], [1.0, 1.0, 1.0]];
        assert!(inverse(&m, 1e-12).is_none());
    }

    #[test]
    fn rotation_round_trip() {
        let (s, c) = 0.7f64.sin_cos();
        let v = [0.3, -1.2, 0.5];
        let back = rotate_t(s, c, &rotate(s, c, &v));
        for i in 0..3 {
            assert!((back[i] - v[i]).abs() < 1e-15);
        }
    }
}
