//! What the faults need of a chunk of runs, one per lane: each lane's
//! plant and seed.
//!
//! The runs share the faults' schedule (kinds, sizes, windows); what they
//! do not share is looked up lane by lane here. The wheel kinematics of the
//! encoders and the random draws are scalar operations evaluated for each
//! lane, so every lane computes bit for bit what its run computes alone.

use crate::batch::MAX_WIDTH as MAX_LANES;
use crate::lanes::{Lane, V3};
use crate::plant::Plant;
use crate::real::Real;
use crate::wheels::{Wheels, MAX_WHEELS};

/// The plants of a chunk of runs, lane `i` the `i`-th (the lanes past them
/// repeat the last). They share their number of wheels (the batch checks it).
#[derive(Debug, Clone, Copy)]
pub struct PerLane<'a, T>(pub &'a [&'a Plant<T>]);

/// The entry of `items` for lane `i`: the `i`-th, or the last past them.
#[inline(always)]
pub(crate) fn of_lane<X: Copy>(items: &[X], i: usize) -> X {
    items[i.min(items.len().saturating_sub(1))]
}

impl<T: Real> PerLane<'_, T> {
    /// The plant of lane `i`.
    #[inline(always)]
    fn plant(&self, i: usize) -> &Plant<T> {
        of_lane(self.0, i)
    }

    /// The number of wheels N.
    #[inline(always)]
    pub fn n_wheels(&self) -> usize {
        self.plant(0).n_wheels()
    }

    /// `f(plant, tau)` of each lane's plant and wheel torques: a scalar map
    /// of the wheels, evaluated lane by lane.
    #[inline(always)]
    pub fn map_wheels<L: Lane<Scalar = T>>(
        &self,
        tau: &Wheels<L>,
        f: impl Fn(&Plant<T>, &Wheels<T>) -> Wheels<T>,
    ) -> Wheels<L> {
        let like = tau[0];
        let lane = |i: usize| -> Wheels<T> { core::array::from_fn(|j| tau[j].lane(i)) };
        if L::WIDTH == 1 {
            return f(self.plant(0), &lane(0)).map(|x| like.splat(x));
        }
        let mut each = [[T::zero(); MAX_WHEELS]; MAX_LANES];
        for (i, w) in each.iter_mut().enumerate().take(L::WIDTH.min(MAX_LANES)) {
            *w = f(self.plant(i), &lane(i));
        }
        core::array::from_fn(|j| like.from_fn(|i| each[i.min(MAX_LANES - 1)][j]))
    }

    /// [`Plant::wheel_speeds`] of each lane's plant at its body velocity.
    #[inline(always)]
    pub fn wheel_speeds<L: Lane<Scalar = T>>(&self, v: &V3<L>) -> Wheels<L> {
        let like = v[0];
        let mut out = [like.lit(0.0); MAX_WHEELS];
        let n = self.n_wheels().min(MAX_WHEELS);
        if L::WIDTH == 1 {
            let w = self.plant(0).wheel_speeds(&v.map(|x| x.lane(0)));
            for (o, w) in out.iter_mut().zip(w).take(n) {
                *o = like.splat(w);
            }
            return out;
        }
        let mut each = [[T::zero(); MAX_WHEELS]; MAX_LANES];
        for (i, w) in each.iter_mut().enumerate().take(L::WIDTH.min(MAX_LANES)) {
            *w = self.plant(i).wheel_speeds(&v.map(|x| x.lane(i)));
        }
        for (j, o) in out.iter_mut().enumerate().take(n) {
            *o = like.from_fn(|i| each[i.min(MAX_LANES - 1)][j]);
        }
        out
    }

    /// [`Plant::body_velocity`] of each lane's plant from its wheel speeds.
    #[inline(always)]
    pub fn body_velocity<L: Lane<Scalar = T>>(&self, w: &Wheels<L>) -> V3<L> {
        let like = w[0];
        let lane = |i: usize| -> Wheels<T> { core::array::from_fn(|j| w[j].lane(i)) };
        if L::WIDTH == 1 {
            return self.plant(0).body_velocity(&lane(0)).map(|x| like.splat(x));
        }
        let mut each = [[T::zero(); 3]; MAX_LANES];
        for (i, v) in each.iter_mut().enumerate().take(L::WIDTH.min(MAX_LANES)) {
            *v = self.plant(i).body_velocity(&lane(i));
        }
        core::array::from_fn(|c| like.from_fn(|i| each[i.min(MAX_LANES - 1)][c]))
    }
}
