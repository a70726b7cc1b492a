//! The disturbance noise's low-pass filter: a Butterworth filter of order
//! [`ORDER`] as [`SECTIONS`] second-order sections in transposed direct
//! form II, designed by the bilinear transform with the cut-off pre-warped,
//! so that the digital filter is 3 dB down at exactly the cut-off.
//!
//! Besides the coefficients it computes, once, the filter's stationary
//! state covariance `P` (the solution of `P = A P Aᵀ + B Bᵀ` for its state
//! space form) and from it the output's stationary variance for a unit
//! white input: the noise is scaled by it, and a run's filter starts from a
//! state drawn from `N(0, P)`, so that the noise is stationary from `t = 0`
//! without a warm-up.

use crate::error::Error;

/// Order of the filter.
pub const ORDER: usize = 4;
/// Second-order sections of the filter.
pub const SECTIONS: usize = ORDER / 2;
/// Length of the filter's state: two registers per section.
pub const STATES: usize = 2 * SECTIONS;
/// Smallest cut-off the filter is designed for, in cycles per sample
/// (`bandwidth dt`): below it the poles lie so close to 1 that rounding the
/// coefficients in f64 moves the response measurably.
pub const MIN_CYCLES_PER_SAMPLE: f64 = 1e-5;
/// The stationary covariance sums the state's impulse response until the
/// slowest pole's envelope `r^k` has fallen by this factor (its energy by
/// the square: far below the rounding of the sum).
const DECAY: f64 = 1e-10;
/// Margin on that length for the transient growth of a non-normal `A` (the
/// envelope of a double pole is `k r^k`, not `r^k`).
const DECAY_MARGIN: f64 = 1.5;

/// One second-order section, `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b: [f64; 3],
    a: [f64; 2],
}

/// The designed filter. Never changes after [`Butterworth::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth {
    sections: [Section; SECTIONS],
    /// Stationary output variance for a unit white input: `C P Cᵀ + D²`.
    variance: f64,
    /// Lower Cholesky factor of the stationary state covariance `P`.
    start: [[f64; STATES]; STATES],
}

/// The registers of the filter, `[s1, s2]` per section.
pub type Registers = [f64; STATES];

type Matrix = [[f64; STATES]; STATES];

impl Butterworth {
    /// Designs the filter of cut-off `bandwidth` (Hz) at the sample period
    /// `dt` (s): `MIN_CYCLES_PER_SAMPLE <= bandwidth dt < 1/2`.
    pub fn new(bandwidth: f64, dt: f64) -> Result<Self, Error> {
        crate::error::positive("sim.dt", None, dt)?;
        let cycles = bandwidth * dt;
        if !(MIN_CYCLES_PER_SAMPLE..0.5).contains(&cycles) {
            return Err(Error::OutOfRange {
                field: "disturbance.noise_bandwidth",
                index: None,
                value: bandwidth,
                allowed: ">= 1e-5 / sim.dt and < 1 / (2 sim.dt) Hz",
            });
        }
        let warped = libm::tan(core::f64::consts::PI * cycles); // K = tan(pi fc dt), the pre-warped cut-off
        let mut sections = [Section { b: [0.0; 3], a: [0.0; 2] }; SECTIONS];
        for (j, s) in sections.iter_mut().enumerate() {
            // zeta_j = sin((2j + 1) pi / (2 ORDER)): the damping of the j-th pole pair.
            let zeta = libm::sin((2 * j + 1) as f64 * core::f64::consts::PI / (2 * ORDER) as f64);
            let k2 = warped * warped;
            let a0 = 1.0 + 2.0 * zeta * warped + k2; // s = (z - 1) / (z + 1) / K in s^2 + 2 zeta s + 1
            let b0 = k2 / a0;
            s.b = [b0, 2.0 * b0, b0];
            s.a = [2.0 * (k2 - 1.0) / a0, (1.0 - 2.0 * zeta * warped + k2) / a0];
        }
        let mut filter = Butterworth { sections, variance: 0.0, start: [[0.0; STATES]; STATES] };
        let (a, b, c, d) = filter.state_space();
        let p = stationary_covariance(&a, &b, filter.decay_samples());
        let mut variance = d * d;
        for i in 0..STATES {
            for j in 0..STATES {
                variance += c[i] * p[i][j] * c[j];
            }
        }
        if !(variance > 0.0 && variance.is_finite()) {
            return Err(Error::OutOfRange {
                field: "disturbance.noise_bandwidth",
                index: None,
                value: bandwidth,
                allowed: "a cut-off whose filter has a finite, positive gain at sim.dt",
            });
        }
        filter.variance = variance;
        filter.start = cholesky(&p);
        Ok(filter)
    }

    /// One sample: the output for the input `x`, the registers advanced.
    #[inline]
    pub fn step(&self, registers: &mut Registers, x: f64) -> f64 {
        let mut u = x;
        for (j, s) in self.sections.iter().enumerate() {
            let (s1, s2) = (registers[2 * j], registers[2 * j + 1]);
            let y = s.b[0] * u + s1; // y = b0 u + s1
            registers[2 * j] = s.b[1] * u - s.a[0] * y + s2; // s1' = b1 u - a1 y + s2
            registers[2 * j + 1] = s.b[2] * u - s.a[1] * y; // s2' = b2 u - a2 y
            u = y;
        }
        u
    }

    /// Stationary standard deviation of the output for a unit white input.
    pub fn gain(&self) -> f64 {
        libm::sqrt(self.variance)
    }

    /// Registers drawn from the stationary distribution `N(0, P)`, given
    /// `STATES` independent standard normal numbers `z`: `L z`.
    pub fn stationary_registers(&self, z: &[f64; STATES]) -> Registers {
        let mut r = [0.0; STATES];
        for i in 0..STATES {
            for j in 0..=i {
                r[i] += self.start[i][j] * z[j];
            }
        }
        r
    }

    /// `|H(e^{i 2 pi f dt})|²`, the power gain at the frequency `f dt`
    /// (cycles per sample).
    pub fn power_gain(&self, cycles: f64) -> f64 {
        let w = core::f64::consts::TAU * cycles;
        let mut gain = 1.0;
        for s in &self.sections {
            // |b0 + b1 z^-1 + b2 z^-2|^2 / |1 + a1 z^-1 + a2 z^-2|^2 at z = e^{i w}
            let power = |c: [f64; 3]| {
                let re = c[0] + c[1] * libm::cos(w) + c[2] * libm::cos(2.0 * w);
                let im = -c[1] * libm::sin(w) - c[2] * libm::sin(2.0 * w);
                re * re + im * im
            };
            gain *= power(s.b) / power([1.0, s.a[0], s.a[1]]);
        }
        gain
    }

    /// Samples for the slowest pole's envelope `r^k` to fall by [`DECAY`]
    /// (with [`DECAY_MARGIN`]): each section's poles have `r² = a2`.
    fn decay_samples(&self) -> usize {
        let slowest = self.sections.iter().map(|s| s.a[1]).fold(0.0, f64::max); // r^2 of the slowest pair
        let samples = DECAY_MARGIN * 2.0 * libm::log(DECAY) / libm::log(slowest); // r^k = DECAY at k = ln DECAY / ln r
        if samples.is_finite() && samples > 0.0 {
            samples as usize + 1
        } else {
            1
        }
    }

    /// `(A, B, C, D)` of the filter with the registers as its state, read
    /// off [`Butterworth::step`] itself (it is linear): column `i` of `A` is
    /// the next state from the unit state `e_i` with no input.
    fn state_space(&self) -> (Matrix, Registers, Registers, f64) {
        let mut a = [[0.0; STATES]; STATES];
        let mut c = [0.0; STATES];
        for i in 0..STATES {
            let mut r = [0.0; STATES];
            r[i] = 1.0;
            c[i] = self.step(&mut r, 0.0);
            for (row, next) in a.iter_mut().zip(r) {
                row[i] = next;
            }
        }
        let mut b = [0.0; STATES];
        let d = self.step(&mut b, 1.0);
        (a, b, c, d)
    }
}

/// `P = sum_i x_i x_iᵀ` over the state's impulse response `x_0 = B`,
/// `x_{i+1} = A x_i`, for `samples` terms. Summed term by term: repeated
/// squaring of `A` (Smith's doubling) loses digits when the poles lie near
/// 1, while this sum is of the filter as it runs, with its rounded
/// coefficients.
fn stationary_covariance(a: &Matrix, b: &Registers, samples: usize) -> Matrix {
    let mut p = [[0.0; STATES]; STATES];
    let mut x = *b;
    for _ in 0..samples {
        for i in 0..STATES {
            for j in 0..=i {
                p[i][j] += x[i] * x[j];
            }
        }
        let mut next = [0.0; STATES];
        for i in 0..STATES {
            for j in 0..STATES {
                next[i] += a[i][j] * x[j];
            }
        }
        x = next;
    }
    for i in 0..STATES {
        for j in i + 1..STATES {
            p[i][j] = p[j][i];
        }
    }
    p
}

/// Lower Cholesky factor `L` of a symmetric positive semi-definite `P`
/// (`P = L Lᵀ`); a pivot that rounding made non-positive gives a zero
/// column (that direction has no variance to draw).
fn cholesky(p: &Matrix) -> Matrix {
    let mut l = [[0.0; STATES]; STATES];
    for j in 0..STATES {
        let mut pivot = p[j][j];
        for k in 0..j {
            pivot -= l[j][k] * l[j][k];
        }
        if !(pivot > 0.0) {
            continue;
        }
        let root = libm::sqrt(pivot);
        l[j][j] = root;
        for i in j + 1..STATES {
            let mut x = p[i][j];
            for k in 0..j {
                x -= l[i][k] * l[j][k];
            }
            l[i][j] = x / root;
        }
    }
    l
}
