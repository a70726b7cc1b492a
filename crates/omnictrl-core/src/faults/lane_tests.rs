//! The faults on lanes against the scalar ones, lane by lane, bit for bit:
//! each lane a run of its own plant and seed, the runs sharing one schedule.

use super::*;
use crate::lanes::simd::F64s;
use crate::lanes::V3;
use pulp::Simd;

const DT: f64 = 1e-3;

/// Lane `i`'s plant: the paper's with the mass, inertia, wheel radius and
/// arm spread over the lanes.
fn plant(i: usize) -> Plant<f64> {
    let f = 1.0 + 0.07 * i as f64;
    let p = PlantParams::<f64>::paper();
    Plant::new(
        PlantParams { m: p.m * f, iv: p.iv / f, r: p.r * (1.0 + 0.01 * i as f64), l: p.l * f, ..p },
        ParamGroup::Plant,
    )
    .unwrap()
}

fn seed(i: usize) -> u64 {
    0x5EED + 977 * i as u64
}

/// Every fault the sensors and the timing have, one at a time, then all at once.
fn schedules() -> std::vec::Vec<(&'static str, FaultSpec<f64>)> {
    let w = Window { start: 20.0 * DT, duration: 400.0 * DT };
    let r = |rate: f64| Random { rate, window: w };
    let none = FaultSpec::<f64>::default();
    let encoders = Encoders { counts_per_rev: 512.0, window: w };
    let outliers = Outliers { size: 0.2, events: r(0.2) };
    let bias = Bias { q: [0.01, -0.02, 0.03], v: [0.1, 0.0, -0.1], window: w };
    std::vec![
        ("delay", FaultSpec { delay: Some(Delay { periods: 5, window: w }), ..none }),
        ("missed", FaultSpec { missed: Some(r(0.4)), ..none }),
        ("jitter", FaultSpec { jitter: Some(Jitter { max: 0.9 * DT, window: w }), ..none }),
        ("encoders", FaultSpec { encoders: Some(encoders), ..none }),
        ("dropout", FaultSpec { dropout: Some(r(0.5)), ..none }),
        ("outliers", FaultSpec { outliers: Some(outliers), ..none }),
        ("stuck", FaultSpec { stuck: Some(Stuck { sensor: StuckSensor::Both, window: w }), ..none }),
        ("bias", FaultSpec { bias: Some(bias), ..none }),
        (
            "all",
            FaultSpec {
                delay: Some(Delay { periods: 2, window: w }),
                missed: Some(r(0.3)),
                jitter: Some(Jitter { max: 0.5 * DT, window: w }),
                encoders: Some(encoders),
                dropout: Some(r(0.3)),
                outliers: Some(outliers),
                stuck: Some(Stuck { sensor: StuckSensor::Velocity, window: Window { start: 0.2, duration: 0.1 } }),
                bias: Some(bias),
                ..none
            },
        ),
    ]
}

/// Lane `i`'s state at period `k`: a slow drift, different on every lane.
fn state(i: usize, k: usize) -> (Vec3<f64>, Vec3<f64>) {
    let (x, a) = (k as f64 * 1e-3, 1.0 + 0.1 * i as f64);
    ([a * x, -2.0 * x, 0.3 * a * x], [0.4 * a, -0.2, 0.5 * a * (x * 3.0).sin()])
}

/// Checks `width` lanes of `like` against the scalar faults of each run.
fn check<L: Lane<Scalar = f64>>(like: L) -> usize {
    let width = L::WIDTH;
    let plants: std::vec::Vec<_> = (0..width).map(plant).collect();
    let refs: std::vec::Vec<&Plant<f64>> = plants.iter().collect();
    let seeds: std::vec::Vec<u64> = (0..width).map(seed).collect();
    let lanes3 = |f: &dyn Fn(usize) -> Vec3<f64>| -> V3<L> { core::array::from_fn(|c| like.from_fn(|i| f(i)[c])) };
    for (name, spec) in schedules() {
        let alone: std::vec::Vec<_> =
            (0..width).map(|i| Faults::new(FaultSpec { seed: seeds[i], ..spec }, &plants[i], DT).unwrap()).collect();
        let shared = &alone[0];
        let mut scalar_states = std::vec![FaultState::new(); width];
        let mut lane_state = FaultState::on(like);
        let (mut dropped, mut spiked, mut missed) = (0, 0, 0);
        for k in 0..600 {
            let t = k as f64 * DT;
            let q = lanes3(&|i| state(i, k).0);
            let v = lanes3(&|i| state(i, k).1);
            let (qm, vm, sensed) = shared.measure_lanes(&mut lane_state, &PerLane(&refs), &seeds, k, t, DT, &v, &q, &v);
            let miss = shared.missed_lanes(like, &seeds, k, t);
            let late = shared.lateness_lanes(like, &seeds, k, t);
            for i in 0..width {
                let (q1, v1) = state(i, k);
                let (eq, ev, flags) = alone[i].measure(&mut scalar_states[i], &plants[i], k, t, DT, &v1, &q1, &v1);
                for c in 0..3 {
                    assert_eq!(qm[c].lane(i).to_bits(), eq[c].to_bits(), "{name} lane {i} period {k} q[{c}]");
                    assert_eq!(vm[c].lane(i).to_bits(), ev[c].to_bits(), "{name} lane {i} period {k} v[{c}]");
                }
                let lane_flags = sensed
                    .shared
                    .with(FaultFlags::DROPOUT, sensed.dropout.lane(i))
                    .with(FaultFlags::OUTLIER, sensed.outlier.lane(i));
                assert_eq!(lane_flags, flags, "{name} lane {i} period {k}");
                assert_eq!(miss.lane(i), alone[i].missed(k, t), "{name} lane {i} period {k}");
                let late_i = late.map_or(0.0, |l| l.lane(i));
                assert_eq!(late_i.to_bits(), alone[i].lateness(k, t).to_bits(), "{name} lane {i} period {k}");
                dropped += usize::from(flags.has(FaultFlags::DROPOUT));
                spiked += usize::from(flags.has(FaultFlags::OUTLIER));
                missed += usize::from(miss.lane(i));
            }
        }
        // The random faults fire, and not on every lane at once (the seeds differ).
        if spec.dropout.is_some() {
            assert!(dropped > 0, "{name}");
        }
        if spec.outliers.is_some() {
            assert!(spiked > 0, "{name}");
        }
        if spec.missed.is_some() {
            assert!(missed > 0, "{name}");
        }
    }
    width
}

/// The drives' lowered limits on lanes (of what each lane's wheels
/// deliver, one failing) against each run's own, lane by lane.
fn check_drives<L: Lane<Scalar = f64>>(like: L) {
    let width = L::WIDTH;
    let fault = |i: usize| crate::plant::WheelFault { wheel: i % 3, effectiveness: 0.1 * i as f64, start: 0.01 };
    let plants: std::vec::Vec<_> = (0..width).map(|i| plant(i).with_fault(fault(i)).unwrap()).collect();
    let refs: std::vec::Vec<&Plant<f64>> = plants.iter().collect();
    let limits = Saturation::uniform(3, -2.0, 1.0);
    let spec = FaultSpec {
        torque_limit: Some(TorqueLimit { limits, window: Window { start: 0.02, duration: 0.05 } }),
        ..Default::default()
    };
    let f = Faults::new(spec, &plants[0], DT).unwrap();
    for k in 0..100 {
        let t = k as f64 * DT;
        let tau_of = |i: usize| -> crate::wheels::Wheels<f64> {
            core::array::from_fn(|j| if j < 3 { 4.0 * ((k * 7 + i * 3 + j) as f64).sin() } else { 0.0 })
        };
        let delivered = |i: usize| plants[i].delivered(t, &tau_of(i));
        let tau: crate::wheels::Wheels<L> = core::array::from_fn(|j| like.from_fn(|i| delivered(i)[j]));
        let got = f.limit_lanes(t, &PerLane(&refs), &tau);
        for (i, p) in plants.iter().enumerate() {
            let want = f.limit(t, &p.delivered(t, &tau_of(i)));
            for j in 0..3 {
                assert_eq!(got[j].lane(i).to_bits(), want[j].to_bits(), "lane {i} period {k} wheel {j}");
            }
        }
    }
}

/// The random draws differ from lane to lane: a missed period on one lane
/// is not one on every lane.
#[test]
fn lanes_draw_their_own_events() {
    let spec = FaultSpec { missed: Some(Random { rate: 0.5, window: Window::from(0.0) }), ..Default::default() };
    let f = Faults::new(spec, &plant(0), DT).unwrap();
    struct Probe(Faults<f64>);
    impl pulp::WithSimd for Probe {
        type Output = (usize, usize);
        fn with_simd<S: Simd>(self, simd: S) -> (usize, usize) {
            let like = F64s::splat_in(simd, 0.0);
            let seeds: std::vec::Vec<u64> = (0..F64s::<S>::WIDTH).map(seed).collect();
            let mixed = (1..200).filter(|&k| {
                let m = self.0.missed_lanes(like, &seeds, k, k as f64 * DT);
                m.any() && !m.all()
            });
            (F64s::<S>::WIDTH, mixed.count())
        }
    }
    let (width, mixed) = pulp::Arch::new().dispatch(Probe(f));
    assert!(width == 1 || mixed > 50, "width {width}: {mixed} periods mixed");
}

struct Check;

impl pulp::WithSimd for Check {
    type Output = usize;
    fn with_simd<S: Simd>(self, simd: S) -> usize {
        check_drives(F64s::splat_in(simd, 0.0));
        check(F64s::splat_in(simd, 0.0))
    }
}

#[test]
fn the_sensor_faults_on_lanes_are_each_runs_own() {
    check_drives(0.0f64);
    assert_eq!(check(0.0f64), 1);
    let width = pulp::Arch::new().dispatch(Check);
    std::println!("width {width}");
    assert_eq!(pulp::Simd::vectorize(pulp::Scalar::new(), Check), 1);
    #[cfg(target_arch = "x86_64")]
    if let Some(v3) = pulp::x86::V3::try_new() {
        assert_eq!(pulp::Simd::vectorize(v3, Check), 4);
    }
}
