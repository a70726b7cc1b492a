//! Structured fuzz values: a float is its nominal value, a raw bit pattern,
//! one of the values that break arithmetic (NaN, the infinities, zeros of
//! both signs, subnormals, the largest finite), or a decimal near the
//! nominal one, so that one input can move a single field of an otherwise
//! sensible step.

use arbitrary::Arbitrary;
use omnictrl_core::Real;

/// One floating-point input.
#[derive(Arbitrary, Debug, Clone, Copy, PartialEq)]
pub enum F {
    /// The field's nominal value (the variant of a zero or missing byte).
    Nominal,
    /// Any bit pattern: the `f64` of the bits, or the `f32` of the low 32 bits.
    Bits(u64),
    /// A value from [`SPECIAL`] (index modulo its length).
    Special(u8),
    /// `nominal * (1 + k / 1000)`: a small change of the nominal value.
    Near(i16),
    /// `m * 10^e`: any decimal magnitude, with either sign.
    Decimal(i16, i8),
}

/// Values that break arithmetic, plus a few at the edges of the paper's
/// bounds (b1 = b2 = 0.5) and torque limits (±300 N m).
pub const SPECIAL: [f64; 28] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324, // smallest f64 subnormal
    -5e-324,
    1e-45, // near the smallest f32 subnormal
    f64::MAX,
    f64::MIN,
    f64::EPSILON,
    3.4e38, // near f32::MAX
    1e300,
    -1e300,
    1e-300,
    0.5,
    0.4999999,
    0.5000001,
    -0.5,
    300.0,
    300.0000001,
    core::f64::consts::FRAC_PI_2,
    1e18,
];

impl F {
    /// The value as `T`, with `nominal` the field's nominal value.
    pub fn get<T: Real>(self, nominal: f64) -> T {
        match self {
            F::Bits(bits) => from_bits::<T>(bits),
            other => T::lit(other.to_f64(nominal)),
        }
    }

    /// The value as `f64` (raw bits read as an `f64`).
    pub fn to_f64(self, nominal: f64) -> f64 {
        match self {
            F::Nominal => nominal,
            F::Bits(bits) => f64::from_bits(bits),
            F::Special(k) => SPECIAL[k as usize % SPECIAL.len()],
            F::Near(k) => nominal * (1.0 + f64::from(k) / 1000.0),
            F::Decimal(m, e) => f64::from(m) * 10f64.powi(i32::from(e)),
        }
    }
}

/// `f64::from_bits`, or `f32::from_bits` of the low 32 bits.
fn from_bits<T: Real>(bits: u64) -> T {
    if core::mem::size_of::<T>() == 4 {
        // Exact: every f32 is an f64, so the round trip keeps the pattern
        // (a NaN stays a NaN, though its payload may change).
        T::lit(f64::from(f32::from_bits(bits as u32)))
    } else {
        T::lit(f64::from_bits(bits))
    }
}

/// Three fuzz values with one nominal vector.
pub fn vec3<T: Real>(v: &[F; 3], nominal: &[f64; 3]) -> [T; 3] {
    [v[0].get(nominal[0]), v[1].get(nominal[1]), v[2].get(nominal[2])]
}

/// One control period's inputs, each field around its nominal value.
#[derive(Arbitrary, Debug, Clone)]
pub struct Frame {
    /// Time `t`, s.
    pub t: F,
    /// Pose `q` (world frame).
    pub q: [F; 3],
    /// Body velocity `V`.
    pub v: [F; 3],
    /// Reference pose `q_r`.
    pub q_r: [F; 3],
    /// Reference rate `q_r'`.
    pub dq_r: [F; 3],
    /// Reference acceleration `q_r''`.
    pub ddq_r: [F; 3],
    /// Period `dt`, s.
    pub dt: F,
}

/// The inputs of one step in `T`.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<T> {
    /// Time, s.
    pub t: T,
    /// Pose.
    pub q: [T; 3],
    /// Body velocity.
    pub v: [T; 3],
    /// Reference.
    pub r: omnictrl_core::RefPoint<T>,
    /// Period, s.
    pub dt: T,
}

impl<T: Real> Inputs<T> {
    /// Whether every input is finite and `dt > 0`: the inputs a step must
    /// use (`report.input_ok`); otherwise it must refuse them.
    pub fn usable(&self) -> bool {
        let fin = |v: &[T; 3]| v.iter().all(|x| x.is_finite());
        self.t.is_finite()
            && fin(&self.q)
            && fin(&self.v)
            && fin(&self.r.q)
            && fin(&self.r.dq)
            && fin(&self.r.ddq)
            && self.dt.is_finite()
            && self.dt > T::zero()
    }
}

/// Nominal values of one step: where the closed loop would be.
#[derive(Debug, Clone, Copy)]
pub struct Nominal {
    /// Time, s.
    pub t: f64,
    /// Pose.
    pub q: [f64; 3],
    /// Body velocity.
    pub v: [f64; 3],
    /// Reference pose, rate and acceleration.
    pub r: omnictrl_core::RefPoint<f64>,
    /// Period, s.
    pub dt: f64,
}

impl Frame {
    /// Every field nominal.
    pub fn nominal() -> Self {
        let n = [F::Nominal; 3];
        Frame { t: F::Nominal, q: n, v: n, q_r: n, dq_r: n, ddq_r: n, dt: F::Nominal }
    }

    /// The step's inputs: the fuzz values over the nominal ones.
    pub fn inputs<T: Real>(&self, n: &Nominal) -> Inputs<T> {
        Inputs {
            t: self.t.get(n.t),
            q: vec3(&self.q, &n.q),
            v: vec3(&self.v, &n.v),
            r: omnictrl_core::RefPoint {
                q: vec3(&self.q_r, &n.r.q),
                dq: vec3(&self.dq_r, &n.r.dq),
                ddq: vec3(&self.ddq_r, &n.r.ddq),
            },
            dt: self.dt.get(n.dt),
        }
    }
}
