//! The accumulator and sampler on lanes against the scalar ones fed each
//! lane's log rows, bit for bit, lane by lane, on seeded pseudo-random runs
//! of 3 to 8 wheels.

use super::{Accumulator, LaneRow};
use crate::lanes::Lane;
use crate::log::{n_columns, MAX_COLUMNS};
use crate::metrics::{
    column, ErrorSampler, MetricsSpec, RunMetrics, CONSTRAINT_OK, E1, E2, INPUT_OK, MARGIN1, MARGIN2, Q, Q_REF, T,
    UNMET, V, VR,
};
use crate::wheels::{MAX_WHEELS, MIN_WHEELS};

/// A log row of any wheel count (the first `n_columns(wheels)` values used).
type Row = [f64; MAX_COLUMNS];

/// Index of the column `name` in the rows of `wheels` wheels.
fn col(name: &str, wheels: usize) -> usize {
    (0..n_columns(wheels)).find(|&i| crate::log::column(i, wheels) == Some(name)).unwrap()
}

/// Columns of wheel `k` (from 0): `(tau_cmd, tau, sat)`.
fn wheel_cols(k: usize, wheels: usize) -> (usize, usize, usize) {
    let n = k + 1;
    (col(&format!("tau_cmd_{n}"), wheels), col(&format!("tau_{n}"), wheels), col(&format!("sat_{n}"), wheels))
}

/// xorshift64*.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// Uniform in `[-scale, scale]`, or with probability `special` one of
    /// the values that exercise the branches (non-finite, signed zeros,
    /// huge and tiny).
    fn value(&mut self, scale: f64, special: f64) -> f64 {
        if self.chance(special) {
            [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e300, -1e-300, 1e16][self.below(8)]
        } else {
            (2.0 * self.unit() - 1.0) * scale
        }
    }
}

/// How one lane's run misbehaves.
struct Profile {
    err_scale: f64,
    special: f64,
    tau_special: f64,
    sat: f64,
    bad: f64,
    other_nan: f64,
}

/// A group of runs: the spec, the wheel count, each lane's bounds and each
/// lane's log rows.
struct Case {
    spec: MetricsSpec,
    wheels: usize,
    bounds: Vec<([f64; 3], [f64; 3])>,
    rows: Vec<Vec<Row>>,
}

fn case(rng: &mut Rng, width: usize, n: usize, wheels: usize) -> Case {
    // Times: a regular grid `k dt` (as the simulator computes it) or random steps.
    let regular = rng.chance(0.6);
    let dt = [0.01, 0.1, 0.25, 1e-3][rng.below(4)];
    let t0 = if rng.chance(0.7) { 0.0 } else { rng.value(5.0, 0.0) };
    let mut times = Vec::with_capacity(n);
    let mut t = t0;
    for k in 0..n {
        if regular {
            times.push(k as f64 * dt);
        } else {
            times.push(t);
            t += dt * (0.1 + 2.0 * rng.unit());
        }
    }
    let last = times.last().copied().unwrap_or(0.0);
    // Windows ending on a row's edge, longer than the run, shorter than a step.
    let rms_window = match rng.below(4) {
        0 => dt * rng.below(n + 1) as f64,
        1 => f64::INFINITY,
        2 => dt * 0.3,
        _ => (last - t0) * rng.unit(),
    };
    let rms_window = if rms_window > 0.0 { rms_window } else { dt };
    let t_end = if rng.chance(0.15) { last + dt } else { last };
    let b = [0.5, 0.4, 0.3];
    let spec = MetricsSpec { b1: b, b2: [1.0, 1.0, 0.8], t_end, rms_window };
    let per_lane = rng.chance(0.5);
    let mut bounds = Vec::new();
    let mut rows = Vec::new();
    for _ in 0..width {
        let p = Profile {
            err_scale: [0.2, 0.6, 1.5][rng.below(3)],
            special: [0.0, 0.0, 0.02, 0.1][rng.below(4)],
            tau_special: [0.0, 0.05, 0.3][rng.below(3)],
            sat: [0.0, 0.3, 0.9][rng.below(3)],
            bad: [0.0, 0.02, 0.3][rng.below(3)],
            other_nan: [0.0, 0.0, 0.05][rng.below(3)],
        };
        let (b1, b2) = if per_lane {
            (core::array::from_fn(|i| spec.b1[i] * (0.5 + rng.unit())), core::array::from_fn(|_| 0.2 + rng.unit()))
        } else {
            (spec.b1, spec.b2)
        };
        bounds.push((b1, b2));
        rows.push(times.iter().map(|&t| row(rng, &p, t, wheels)).collect());
    }
    Case { spec, wheels, bounds, rows }
}

fn row(rng: &mut Rng, p: &Profile, t: f64, wheels: usize) -> Row {
    let mut r = [0.25; MAX_COLUMNS];
    r[T] = t;
    for i in 0..3 {
        r[Q_REF + i] = rng.value(5.0, 0.0);
        r[Q + i] = r[Q_REF + i] + rng.value(p.err_scale, p.special);
        r[VR + i] = rng.value(2.0, 0.0);
        r[V + i] = r[VR + i] + rng.value(2.0 * p.err_scale, p.special);
        r[E1 + i] = rng.value(p.err_scale, p.special);
        r[E2 + i] = rng.value(p.err_scale, p.special);
        r[MARGIN1 + i] = rng.value(0.5, p.special);
        r[MARGIN2 + i] = rng.value(0.5, p.special);
        r[UNMET + i] = if rng.chance(p.other_nan) { f64::INFINITY } else { rng.value(1.0, 0.0) };
    }
    for k in 0..wheels {
        let (cmd, tau, sat) = wheel_cols(k, wheels);
        let scale = [1.0, 1e-8, 1e8][rng.below(3)];
        r[tau] = rng.value(scale, p.tau_special);
        r[cmd] = if rng.chance(p.other_nan) { f64::NAN } else { r[tau] };
        r[sat] = if rng.chance(p.sat) { 1.0 } else { 0.0 };
    }
    r[CONSTRAINT_OK] = if rng.chance(p.bad) { 0.0 } else { 1.0 };
    r[INPUT_OK] = if rng.chance(p.bad) { 0.0 } else { 1.0 };
    if rng.chance(p.other_nan) {
        r[column("alpha_y")] = f64::NAN;
    }
    r
}

/// The lanes' row `k` of a group of robots of `wheels` wheels (lane `l`
/// from `rows[l]`, the lanes past the group's from its last run). Its
/// `finite` covers the columns that are not its fields alone.
fn lane_row<A: Lane<Scalar = f64>>(like: A, rows: &[Vec<Row>], k: usize, wheels: usize) -> LaneRow<A> {
    let at = |l: usize| &rows[l.min(rows.len() - 1)][k];
    let col = |c: usize| like.from_fn(|l| at(l)[c]);
    let v3 = |c: usize| [col(c), col(c + 1), col(c + 2)];
    let half = like.lit(0.5);
    let flag = |c: usize| col(c).ge(half);
    let (mut tau, mut sat) = ([like.lit(0.0); MAX_WHEELS], [like.mask(false); MAX_WHEELS]);
    let mut fields = vec![T, CONSTRAINT_OK, INPUT_OK];
    for c in [Q, V, Q_REF, VR, E1, E2, MARGIN1, MARGIN2, UNMET] {
        fields.extend([c, c + 1, c + 2]);
    }
    for w in 0..wheels {
        let (_, t, s) = wheel_cols(w, wheels);
        (tau[w], sat[w]) = (col(t), flag(s));
        fields.extend([t, s]);
    }
    let rest_finite = |l: usize| (0..n_columns(wheels)).all(|c| fields.contains(&c) || at(l)[c].is_finite());
    LaneRow {
        t: at(0)[T],
        q: v3(Q),
        v: v3(V),
        q_ref: v3(Q_REF),
        vr: v3(VR),
        e1: v3(E1),
        e2: v3(E2),
        margin1: v3(MARGIN1),
        margin2: v3(MARGIN2),
        tau,
        sat,
        unmet: v3(UNMET),
        constraint_ok: flag(CONSTRAINT_OK),
        input_ok: flag(INPUT_OK),
        finite: like.from_fn(|l| if rest_finite(l) { 1.0 } else { 0.0 }).ge(half),
    }
}

/// Bit for bit: the debug form of an `f64` is its shortest round trip, so
/// equal forms are equal values (NaN equal to NaN, `-0` not to `0`).
fn assert_same(a: &RunMetrics, b: &RunMetrics) {
    let (da, db) = (format!("{a:?}"), format!("{b:?}"));
    assert_eq!(da, db);
    if !da.contains("NaN") {
        assert_eq!(a, b);
    }
}

/// How many lanes of the cases checked show what the checks are about (to
/// show the cases are not trivial).
#[derive(Debug, Default)]
struct Seen {
    /// Lanes with a violation of the true bounds.
    violated: usize,
    /// Lanes of robots of 4 or more wheels with a wheel past the third
    /// saturated, with a non-finite value, with a NaN torque.
    wide_saturated: usize,
    wide_non_finite: usize,
    wide_nan_torque: usize,
}

/// Runs `c` through an accumulator on lanes `A` and each run through a
/// scalar one fed its log rows; returns what the lanes showed.
fn check_case<A: Lane<Scalar = f64>>(like: A, c: &Case) -> Seen {
    let width = c.rows.len();
    // Lane `k` has the bounds of run `k` (the spare lanes those of the last run).
    let bound = |pick: usize| -> [A; 3] {
        core::array::from_fn(|i| {
            like.from_fn(|k| {
                let (b1, b2) = c.bounds[k.min(width - 1)];
                [b1, b2][pick][i]
            })
        })
    };
    let mut lanes = Accumulator::with_bounds(c.spec, c.wheels, bound(0), bound(1)).unwrap();
    assert_eq!(lanes.wheels(), c.wheels);
    let n = c.rows[0].len();
    for k in 0..n {
        lanes.push_lanes(&lane_row(like, &c.rows, k, c.wheels));
    }
    assert_eq!(lanes.rows(), n);
    let mut seen = Seen::default();
    for l in 0..width {
        let (b1, b2) = c.bounds[l];
        let mut scalar = Accumulator::with_wheels(MetricsSpec { b1, b2, ..c.spec }, c.wheels).unwrap();
        for r in &c.rows[l] {
            scalar.push(&r[..n_columns(c.wheels)]);
        }
        // The whole state, then the figures.
        let lane = lanes.lane(l);
        assert_eq!(format!("{lane:?}"), format!("{scalar:?}"), "lane {l} of {width}, {n} rows, {} wheels", c.wheels);
        let m = scalar.finish();
        assert_same(&lane.finish(), &m);
        if c.spec.t_end != c.rows[l][n - 1][T] {
            assert!(m.rms_window_s.is_nan());
        }
        seen.violated += usize::from(!m.true_bounds_held);
        if c.wheels > MIN_WHEELS {
            seen.wide_saturated += usize::from(m.sat_fraction_wheel[MIN_WHEELS..].iter().any(|&f| f > 0.0));
            seen.wide_non_finite += usize::from(!m.finite);
            seen.wide_nan_torque += usize::from(m.tau_peak.is_nan());
        }
    }
    seen
}

fn check<A: Lane<Scalar = f64>>(like: A, seed: u64) {
    let mut rng = Rng(seed);
    let width = A::WIDTH;
    let (mut seen, mut lanes) = (Seen::default(), 0);
    for n in [1, 2, 3, 4, 7, 12, 40, 90] {
        for _ in 0..12 {
            let wheels = MIN_WHEELS + rng.below(MAX_WHEELS - MIN_WHEELS + 1);
            let c = case(&mut rng, width, n, wheels);
            let s = check_case(like, &c);
            seen.violated += s.violated;
            seen.wide_saturated += s.wide_saturated;
            seen.wide_non_finite += s.wide_non_finite;
            seen.wide_nan_torque += s.wide_nan_torque;
            lanes += width;
            // A group with fewer runs than lanes: the spare lanes repeat a run.
            if width > 1 {
                let mut c = c;
                c.rows.truncate(1 + rng.below(width - 1));
                c.bounds.truncate(c.rows.len());
                check_case(like, &c);
            }
        }
    }
    assert!(seen.violated > 0 && seen.violated < lanes, "{seen:?} of {lanes} lanes");
    assert!(seen.wide_saturated > 0 && seen.wide_non_finite > 0 && seen.wide_nan_torque > 0, "{seen:?}");
    // Nothing pushed: the empty run of every lane.
    let spec = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: 1.0, rms_window: 1.0 };
    for wheels in MIN_WHEELS..=MAX_WHEELS {
        let empty = Accumulator::for_lanes(spec, wheels, like).unwrap();
        let scalar = Accumulator::with_wheels(spec, wheels).unwrap();
        for l in 0..width {
            assert_same(&empty.lane(l).finish(), &scalar.finish());
        }
    }
    assert!(Accumulator::for_lanes(MetricsSpec { rms_window: 0.0, ..spec }, 3, like).is_err());
    assert!(Accumulator::for_lanes(spec, MIN_WHEELS - 1, like).is_err());
    assert!(Accumulator::for_lanes(spec, MAX_WHEELS + 1, like).is_err());
}

/// Lane `l` violates first at row `l`: its own constraint, its input and
/// the true bounds, each seen at its own time; lane 0 also has a NaN torque
/// on its last wheel, lane 1 an infinite unmet demand.
fn staggered<A: Lane<Scalar = f64>>(like: A, wheels: usize) {
    let width = A::WIDTH;
    let n = width + 3;
    let quiet = Profile { err_scale: 0.01, special: 0.0, tau_special: 0.0, sat: 0.5, bad: 0.0, other_nan: 0.0 };
    let mut rng = Rng(7);
    let last_tau = wheel_cols(wheels - 1, wheels).1;
    let rows: Vec<Vec<Row>> = (0..width)
        .map(|l| {
            (0..n)
                .map(|k| {
                    let mut r = row(&mut rng, &quiet, k as f64 * 0.1, wheels);
                    if k == l {
                        r[CONSTRAINT_OK] = 0.0;
                    }
                    if k == l + 1 {
                        r[INPUT_OK] = 0.0;
                        r[Q] = r[Q_REF] + 2.0;
                    }
                    if l == 0 && k == 2 {
                        r[last_tau] = f64::NAN;
                    }
                    if l == 1 && k == 1 {
                        r[UNMET + 2] = f64::INFINITY;
                    }
                    r
                })
                .collect()
        })
        .collect();
    let spec = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: (n - 1) as f64 * 0.1, rms_window: 0.35 };
    let c = Case { spec, wheels, bounds: vec![(spec.b1, spec.b2); width], rows };
    assert_eq!(check_case(like, &c).violated, width);
    let mut acc = Accumulator::for_lanes(spec, wheels, like).unwrap();
    for k in 0..n {
        acc.push_lanes(&lane_row(like, &c.rows, k, wheels));
    }
    for l in 0..width {
        let m = acc.lane(l).finish();
        assert_eq!(m.wheels, wheels);
        assert_eq!(m.first_violation_t, Some(l as f64 * 0.1));
        assert_eq!(m.first_invalid_t, Some((l + 1) as f64 * 0.1));
        assert_eq!(m.first_true_violation_t, Some((l + 1) as f64 * 0.1));
        assert_eq!((m.own_violation_rows, m.true_violation_rows), (1, 1));
        assert_eq!(m.tau_peak.is_nan(), l == 0);
        assert!(!m.tau_max_abs[wheels - 1].is_nan());
        assert_eq!(m.finite, l > 1);
    }
}

/// The lane sampler against a scalar sampler per lane.
fn sampler<A: Lane<Scalar = f64>>(like: A, seed: u64) {
    let mut rng = Rng(seed);
    let width = A::WIDTH;
    let times = [-1.0, 0.0, 0.05, 0.1, 0.1, 0.23, 0.3, 0.9, 2.0];
    for n in [1, 2, 5, 9] {
        let p = Profile { err_scale: 1.0, special: 0.2, tau_special: 0.0, sat: 0.0, bad: 0.0, other_nan: 0.0 };
        let wheels = MIN_WHEELS + n % 2;
        let rows: Vec<Vec<Row>> =
            (0..width).map(|_| (0..n).map(|k| row(&mut rng, &p, k as f64 * 0.1, wheels)).collect()).collect();
        for lanes in [width, 1] {
            let mut out = vec![[0.0; 3]; times.len() * lanes];
            let mut s = ErrorSampler::<A>::for_lanes(&times, &mut out, lanes).unwrap();
            for k in 0..n {
                s.push_lanes(&lane_row(like, &rows, k, wheels));
            }
            assert_eq!(s.finish(), times.len());
            for l in 0..lanes {
                let mut want = vec![[0.0; 3]; times.len()];
                let mut e = ErrorSampler::new(&times, &mut want).unwrap();
                for r in &rows[l] {
                    e.push(&r[..n_columns(wheels)]);
                }
                assert_eq!(e.finish(), times.len());
                let got = &out[l * times.len()..(l + 1) * times.len()];
                assert_eq!(format!("{got:?}"), format!("{want:?}"), "lane {l}, {n} rows");
            }
        }
    }
    let mut out = vec![[0.0; 3]; 2 * (width + 1)];
    assert!(ErrorSampler::<A>::for_lanes(&[0.0, 1.0], &mut out, width + 1).is_err());
    assert!(ErrorSampler::<A>::for_lanes(&[0.0, 1.0, 2.0], &mut out, width).is_err());
    assert!(ErrorSampler::<A>::for_lanes(&[1.0, 0.0], &mut out[..2], 1).is_err());
}

#[test]
fn one_lane_is_the_scalar_accumulator() {
    for seed in [1, 0x9e37_79b9_7f4a_7c15, 42] {
        check(0.0f64, seed);
    }
    for wheels in [MIN_WHEELS, 5, MAX_WHEELS] {
        staggered(0.0f64, wheels);
    }
    sampler(0.0f64, 3);
}

#[cfg(feature = "simd")]
mod simd {
    use super::*;
    use crate::lanes::simd::F64s;
    use pulp::Simd;

    struct Check(u64);
    impl pulp::WithSimd for Check {
        type Output = usize;
        fn with_simd<S: Simd>(self, simd: S) -> usize {
            let like = F64s::splat_in(simd, 0.0);
            check(like, self.0);
            for wheels in MIN_WHEELS..=MAX_WHEELS {
                staggered(like, wheels);
            }
            sampler(like, self.0);
            F64s::<S>::WIDTH
        }
    }

    /// Rows of 3 to 8 wheels, with non-finite values, NaN torques and
    /// saturated wheels past the third among them (`check` counts them).
    #[test]
    fn every_instruction_set_is_the_scalar_accumulator_lane_by_lane() {
        for seed in [5, 0xdead_beef, 0x1234_5678_9abc] {
            let width = pulp::Arch::new().dispatch(Check(seed));
            assert!(width >= 1);
            assert_eq!(pulp::Scalar::new().vectorize(Check(seed)), 1);
            #[cfg(target_arch = "x86_64")]
            if let Some(v3) = pulp::x86::V3::try_new() {
                assert_eq!(v3.vectorize(|| pulp::WithSimd::with_simd(Check(seed), v3)), 4);
            }
        }
    }
}
