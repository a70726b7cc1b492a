//! Per-wheel values with a fixed capacity: a robot has from [`MIN_WHEELS`]
//! to [`MAX_WHEELS`] wheels, and every per-wheel quantity (torques, limits,
//! the columns of the input matrix B) is stored in an array of
//! [`MAX_WHEELS`] entries of which the first `n` are used and the rest are
//! zero. Nothing is allocated, whatever the robot.

use crate::lanes::Lane;
use crate::real::Real;

/// Fewest wheels a planar robot needs to be fully actuated (x, y, yaw).
pub const MIN_WHEELS: usize = 3;
/// Most wheels the core holds (the fixed capacity of every per-wheel array).
pub const MAX_WHEELS: usize = 8;

/// One value per wheel; entries past the robot's wheel count are zero.
pub type Wheels<T> = [T; MAX_WHEELS];

/// One flag per wheel; entries past the robot's wheel count are `false`.
pub type WheelFlags = [bool; MAX_WHEELS];

/// The input matrix B of `V' = A(V) + B tau + d`: 3 rows (x, y, yaw), one
/// column per wheel; columns past the robot's wheel count are zero.
pub type InputMatrix<T> = [[T; MAX_WHEELS]; 3];

/// A right inverse of B: one row per wheel, 3 columns (x, y, yaw); rows past
/// the robot's wheel count are zero.
pub type Allocation<T> = [[T; 3]; MAX_WHEELS];

/// `B tau` over the first `n` wheels (the body-frame generalised force per
/// unit inertia that the wheel torques `tau` produce).
#[inline(always)]
pub fn apply<L: Lane>(b: &InputMatrix<L>, tau: &Wheels<L>, n: usize) -> [L; 3] {
    let mut out = [tau[0]; 3];
    for (o, row) in out.iter_mut().zip(b) {
        let mut s = row[0] * tau[0];
        for k in 1..n.min(MAX_WHEELS) {
            s = s + row[k] * tau[k]; // summed in wheel order, as `mat_vec` does for n = 3
        }
        *o = s;
    }
    out
}

/// `P u` for a right inverse `P` of B: the wheel torques of a body-frame
/// demand `u` over the first `n` wheels.
#[inline(always)]
pub fn distribute<L: Lane>(p: &Allocation<L>, u: &[L; 3], n: usize) -> Wheels<L> {
    let mut out = [u[0].lit(0.0); MAX_WHEELS];
    for (o, row) in out.iter_mut().zip(p).take(n) {
        *o = row[0] * u[0] + row[1] * u[1] + row[2] * u[2];
    }
    out
}

/// The first three entries of a per-wheel array (a three-wheeled robot's).
#[inline(always)]
pub fn first3<T: Copy>(w: &[T; MAX_WHEELS]) -> [T; 3] {
    [w[0], w[1], w[2]]
}

/// A per-wheel array holding `v` in its first three entries, zero past them.
#[inline(always)]
pub fn from3<T: Real>(v: &[T; 3]) -> Wheels<T> {
    let mut out = [T::zero(); MAX_WHEELS];
    out[..3].copy_from_slice(v);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_and_distribute_use_the_first_n_wheels() {
        let mut b: InputMatrix<f64> = [[0.0; MAX_WHEELS]; 3];
        for (i, row) in b.iter_mut().enumerate() {
            for (k, x) in row.iter_mut().enumerate() {
                *x = (i * 10 + k) as f64;
            }
        }
        let tau = [1.0, 2.0, 3.0, 4.0, 100.0, 100.0, 100.0, 100.0];
        assert_eq!(apply(&b, &tau, 4), [20.0, 120.0, 220.0]);
        let mut p: Allocation<f64> = [[1.0; 3]; MAX_WHEELS];
        p[1] = [0.0, 1.0, 0.0];
        let w = distribute(&p, &[1.0, 2.0, 3.0], 3);
        assert_eq!(w, [6.0, 2.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(first3(&from3(&[1.0, 2.0, 3.0])), [1.0, 2.0, 3.0]);
    }
}
