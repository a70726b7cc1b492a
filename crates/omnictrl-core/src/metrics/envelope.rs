//! The error envelope of a run, sampled at given times while it runs.

use super::{head, vec3, LaneRow, Q, Q_REF, T};
use crate::error::Error;
use crate::lanes::{Lane, V3};
use crate::log::N_COLUMNS;

/// Samples `|q_i - q_r,i|` of a run at given times while it runs, by the
/// linear interpolation of `numpy.interp(times, t, |q_i - q_r,i|)`: the
/// first row's value before the first row, the last row's at and after the
/// last row, the value of row `j` at `t_j`, and in between
/// `slope (x - t_j) + y_j` with `slope = (y_{j+1} - y_j) / (t_{j+1} - t_j)`
/// (from the right end if that is NaN).
///
/// On lanes `A` wider than `f64` it samples the first `lanes` runs of a
/// group in lockstep ([`for_lanes`](Self::for_lanes),
/// [`push_lanes`](Self::push_lanes)), with the results, lane by lane, of a
/// sampler fed that lane's run. Only a row that passes a sample time costs
/// per-lane work.
#[derive(Debug)]
pub struct ErrorSampler<'a, A: Lane<Scalar = f64> = f64> {
    times: &'a [f64],
    out: &'a mut [[f64; 3]],
    lanes: usize,
    next: usize,
    prev: Option<(f64, V3<A>)>,
}

impl<'a> ErrorSampler<'a> {
    /// A sampler writing the samples at `times` (finite, non-decreasing)
    /// into `out` (as many rows as times).
    pub fn new(times: &'a [f64], out: &'a mut [[f64; 3]]) -> Result<Self, Error> {
        if out.len() != times.len() {
            return Err(Error::WrongCount {
                field: "t_grid",
                given: out.len(),
                items: "output rows",
                per: "times",
                expected: times.len(),
            });
        }
        check_times(times)?;
        Ok(ErrorSampler { times, out, lanes: 1, next: 0, prev: None })
    }

    /// Takes the next row of the run (times strictly increasing), laid out
    /// as [`crate::log::column`] lays out the rows of any wheel count (only
    /// the first [`N_COLUMNS`] values, the same for every wheel count, are
    /// read; a shorter row's missing values are NaN).
    pub fn push(&mut self, row: &[f64]) {
        let padded;
        let row: &[f64; N_COLUMNS] = match row.first_chunk() {
            Some(h) => h,
            None => {
                padded = head(row);
                &padded
            }
        };
        self.push_error(row[T], &vec3(row, Q), &vec3(row, Q_REF));
    }
}

impl<'a, A: Lane<Scalar = f64>> ErrorSampler<'a, A> {
    /// A sampler of the first `lanes` lanes (at most `A::WIDTH`) writing the
    /// samples at `times` (finite, non-decreasing) into `out`
    /// (`lanes * times.len()` rows, lane after lane: the samples of lane `l`
    /// are `out[l * times.len()..(l + 1) * times.len()]`).
    pub fn for_lanes(times: &'a [f64], out: &'a mut [[f64; 3]], lanes: usize) -> Result<Self, Error> {
        if lanes > A::WIDTH {
            return Err(Error::OutOfRange {
                field: "lanes",
                index: None,
                value: lanes as f64,
                allowed: "at most the lane width",
            });
        }
        if Some(out.len()) != times.len().checked_mul(lanes) {
            return Err(Error::WrongCount {
                field: "t_grid",
                given: out.len(),
                items: "output rows",
                per: "time and lane",
                expected: times.len().saturating_mul(lanes),
            });
        }
        check_times(times)?;
        Ok(ErrorSampler { times, out, lanes, next: 0, prev: None })
    }

    /// Takes the next row of every lane (times strictly increasing).
    #[inline]
    pub fn push_lanes(&mut self, row: &LaneRow<A>) {
        self.push_error(row.t, &row.q, &row.q_ref);
    }

    /// Takes the pose `q` and reference pose `q_r` of the row at `t`.
    #[inline]
    fn push_error(&mut self, t: f64, q: &V3<A>, r: &V3<A>) {
        let y = [(q[0] - r[0]).abs(), (q[1] - r[1]).abs(), (q[2] - r[2]).abs()];
        let n = self.times.len();
        while self.next < n && self.times[self.next] < t {
            let x = self.times[self.next];
            for l in 0..self.lanes {
                let yl = lane3(&y, l);
                self.out[l * n + self.next] = match &self.prev {
                    // Before the first row: its value.
                    None => yl,
                    Some((tp, yp)) => {
                        let yp = lane3(yp, l);
                        if x == *tp {
                            yp
                        } else {
                            interpolate(x, *tp, &yp, t, &yl)
                        }
                    }
                };
            }
            self.next += 1;
        }
        self.prev = Some((t, y));
    }

    /// Fills the times at or after the last row with its value; returns how
    /// many sample times were written (all of them once a row was pushed).
    pub fn finish(&mut self) -> usize {
        let n = self.times.len();
        if let Some((_, y)) = &self.prev {
            while self.next < n {
                for l in 0..self.lanes {
                    self.out[l * n + self.next] = lane3(y, l);
                }
                self.next += 1;
            }
        }
        self.next
    }
}

/// Lane `l` of each axis.
#[inline(always)]
fn lane3<A: Lane<Scalar = f64>>(v: &V3<A>, l: usize) -> [f64; 3] {
    [v[0].lane(l), v[1].lane(l), v[2].lane(l)]
}

/// Checks that the sample times are finite and non-decreasing.
fn check_times(times: &[f64]) -> Result<(), Error> {
    let mut last = f64::NEG_INFINITY;
    for (i, &x) in times.iter().enumerate() {
        if !x.is_finite() || x < last {
            return Err(Error::OutOfRange {
                field: "t_grid",
                index: Some(i),
                value: x,
                allowed: "finite and non-decreasing",
            });
        }
        last = x;
    }
    Ok(())
}

/// `numpy.interp`'s value at `x` in `[x0, x1)`, per axis.
fn interpolate(x: f64, x0: f64, y0: &[f64; 3], x1: f64, y1: &[f64; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for i in 0..3 {
        let slope = (y1[i] - y0[i]) / (x1 - x0);
        let mut v = slope * (x - x0) + y0[i];
        if v.is_nan() {
            v = slope * (x - x1) + y1[i];
            if v.is_nan() && y0[i] == y1[i] {
                v = y0[i];
            }
        }
        out[i] = v;
    }
    out
}
