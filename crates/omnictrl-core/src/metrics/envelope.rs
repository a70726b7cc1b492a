//! The error envelope of a run, sampled at given times while it runs.

use super::{abs, diff3, head, Q, Q_REF, T};
use crate::error::Error;
use crate::log::N_COLUMNS;

/// Samples `|q_i - q_r,i|` of a run at given times while it runs, by the
/// linear interpolation of `numpy.interp(times, t, |q_i - q_r,i|)`: the
/// first row's value before the first row, the last row's at and after the
/// last row, the value of row `j` at `t_j`, and in between
/// `slope (x - t_j) + y_j` with `slope = (y_{j+1} - y_j) / (t_{j+1} - t_j)`
/// (from the right end if that is NaN).
#[derive(Debug)]
pub struct ErrorSampler<'a> {
    times: &'a [f64],
    out: &'a mut [[f64; 3]],
    next: usize,
    prev: Option<(f64, [f64; 3])>,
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
        Ok(ErrorSampler { times, out, next: 0, prev: None })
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
        let t = row[T];
        let e = diff3(row, Q, Q_REF);
        let y = [abs(e[0]), abs(e[1]), abs(e[2])];
        match self.prev {
            None => {
                // Before the first row: its value.
                while self.next < self.times.len() && self.times[self.next] < t {
                    self.out[self.next] = y;
                    self.next += 1;
                }
            }
            Some((tp, yp)) => {
                while self.next < self.times.len() && self.times[self.next] < t {
                    let x = self.times[self.next];
                    self.out[self.next] = if x == tp { yp } else { interpolate(x, tp, &yp, t, &y) };
                    self.next += 1;
                }
            }
        }
        self.prev = Some((t, y));
    }

    /// Fills the times at or after the last row with its value; returns how
    /// many samples were written (all of them once a row was pushed).
    pub fn finish(&mut self) -> usize {
        if let Some((_, y)) = self.prev {
            while self.next < self.times.len() {
                self.out[self.next] = y;
                self.next += 1;
            }
        }
        self.next
    }
}

/// Checks that the sample times are finite and non-decreasing.
pub(super) fn check_times(times: &[f64]) -> Result<(), Error> {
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
pub(super) fn interpolate(x: f64, x0: f64, y0: &[f64; 3], x1: f64, y1: &[f64; 3]) -> [f64; 3] {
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
