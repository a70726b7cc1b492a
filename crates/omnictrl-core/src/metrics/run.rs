//! A run that keeps its metrics and drops its rows.

use super::{Accumulator, ErrorSampler, MetricsSpec, RunMetrics};
use crate::controller::TrackingController;
use crate::error::Error;
use crate::faults::Faults;
use crate::linalg::Vec3;
use crate::log::{n_columns, write_row, MAX_COLUMNS};
use crate::plant::Plant;
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::sim::{simulate_faulty, Noise, SimSpec, Summary};

/// Runs the closed loop as [`crate::sim::simulate_faulty`] does and returns the run's metrics
/// instead of its rows: each row, as the log would record it
/// ([`write_row`] for the plant's wheel count, [`Plant::n_wheels`]), goes
/// to an [`Accumulator`] of that wheel count and, if given, to `sampler`
/// (the error envelope), then is dropped. Nothing is allocated; the metrics
/// equal those computed from the full log.
///
/// `metrics` gives the bounds and the RMS window; its `t_end` is replaced by
/// this run's last time, `n_steps dt`.
///
/// # Errors
///
/// [`Error::OutOfRange`] if `metrics.rms_window` is not positive (checked
/// before the run), or if the plant has more wheels than the log holds.
#[allow(clippy::too_many_arguments)]
pub fn simulate_metrics<T, C, R, D, M>(
    plant: &Plant<T>,
    controller: &C,
    reference: &R,
    disturbance: &D,
    noise: &M,
    faults: &Faults<T>,
    spec: &SimSpec<T>,
    q0: &Vec3<T>,
    v0: &Vec3<T>,
    state: &mut C::State,
    metrics: &MetricsSpec,
    mut sampler: Option<&mut ErrorSampler<'_>>,
) -> Result<(Summary, RunMetrics), Error>
where
    T: Real,
    C: TrackingController<T>,
    R: Trajectory<T>,
    D: Disturbance<T>,
    M: Noise<T>,
{
    let wheels = plant.n_wheels();
    let spec_run = MetricsSpec::for_run(spec, metrics.b1, metrics.b2, metrics.rms_window);
    let mut acc = Accumulator::with_wheels(spec_run, wheels)?;
    let width = n_columns(wheels);
    let mut row = [0.0; MAX_COLUMNS];
    let summary =
        simulate_faulty(plant, controller, reference, disturbance, noise, faults, spec, q0, v0, state, |rec| {
            let row = &mut row[..width];
            write_row(rec, wheels, row);
            acc.push(row);
            if let Some(s) = sampler.as_deref_mut() {
                s.push(row);
            }
        });
    if let Some(s) = sampler {
        s.finish();
    }
    Ok((summary, acc.finish()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::antiwindup::AuxState;
    use crate::controller::{Controller, ControllerParams};
    use crate::log::{column, N_COLUMNS};
    use crate::plant::{Layout, ParamGroup, PlantParams};
    use crate::reference::{Sinusoid, SinusoidDisturbance};
    use crate::robot::Preset;
    use crate::saturation::Saturation;
    use crate::sim::{simulate, NoNoise};

    /// What one 3 s run of the paper's reference gives, logged and streamed.
    struct Both {
        /// Every row, `n_columns(wheels)` values used.
        log: std::vec::Vec<[f64; MAX_COLUMNS]>,
        /// The simulator's summary, the metrics and error envelope accumulated from the rows.
        logged: (crate::sim::Summary, RunMetrics, [[f64; 3]; 5]),
        /// The same from `simulate_metrics`.
        streamed: (crate::sim::Summary, RunMetrics, [[f64; 3]; 5]),
    }

    const BOUNDS: MetricsSpec = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: f64::NAN, rms_window: 1.0 };
    const SPEC: SimSpec<f64> = SimSpec { dt: 1e-3, substeps: 1, n_steps: 3_000 };
    const TIMES: [f64; 5] = [0.0, 0.0105, 1.5, 3.0, 4.0];

    fn start(ctrl: &Controller<f64, 16>) -> ([f64; 3], [f64; 3], crate::controller::State<f64, 16>) {
        let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        (q0, v0, ctrl.init_state(&q0, &v0, &Sinusoid::paper().eval(0.0), &AuxState::default()))
    }

    fn both(plant: &Plant<f64>, ctrl: &Controller<f64, 16>) -> Both {
        let (reference, dist) = (Sinusoid::paper(), SinusoidDisturbance::paper());
        let (q0, v0, init) = start(ctrl);
        let wheels = plant.n_wheels();
        let width = n_columns(wheels);
        let mut log = std::vec::Vec::new();
        let summary = simulate(plant, ctrl, &reference, &dist, &NoNoise, &SPEC, &q0, &v0, &mut init.clone(), |r| {
            let mut row = [f64::NAN; MAX_COLUMNS];
            write_row(r, wheels, &mut row[..width]);
            log.push(row);
        });
        let mut acc = Accumulator::with_wheels(MetricsSpec::for_run(&SPEC, BOUNDS.b1, BOUNDS.b2, 1.0), wheels).unwrap();
        let mut env_rows = [[0.0; 3]; 5];
        let mut sampler = ErrorSampler::new(&TIMES, &mut env_rows).unwrap();
        for row in &log {
            acc.push(&row[..width]);
            sampler.push(&row[..width]);
        }
        sampler.finish();
        let mut env = [[0.0; 3]; 5];
        let mut streamed_sampler = ErrorSampler::new(&TIMES, &mut env).unwrap();
        let (streamed_summary, m) = simulate_metrics(
            plant,
            ctrl,
            &reference,
            &dist,
            &NoNoise,
            &Faults::none(),
            &SPEC,
            &q0,
            &v0,
            &mut init.clone(),
            &BOUNDS,
            Some(&mut streamed_sampler),
        )
        .unwrap();
        Both { log, logged: (summary, acc.finish(), env_rows), streamed: (streamed_summary, m, env) }
    }

    #[test]
    fn streamed_metrics_equal_those_of_the_recorded_rows() {
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let ctrl = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
        let run = both(&plant, &ctrl);
        assert_eq!(run.streamed, run.logged);
        let streamed = run.streamed.1;
        assert_eq!(streamed.rows, 3_001);
        assert_eq!(streamed.wheels, 3);
        assert!(streamed.tau_max_abs[3..].iter().all(|&x| x == 0.0));
        assert!(streamed.constraint_held && streamed.finite);
        assert!((streamed.rms_window_s - 1.0).abs() < 1e-12);
        let bad = MetricsSpec { rms_window: 0.0, ..BOUNDS };
        let (q0, v0, init) = start(&ctrl);
        let (reference, dist) = (Sinusoid::paper(), SinusoidDisturbance::paper());
        let result = simulate_metrics(
            &plant,
            &ctrl,
            &reference,
            &dist,
            &NoNoise,
            &Faults::none(),
            &SPEC,
            &q0,
            &v0,
            &mut init.clone(),
            &bad,
            None,
        );
        assert!(result.is_err());
    }

    /// A four-wheeled robot: the streamed metrics are those of its logged
    /// rows (all 69 columns), and wheel 4's figures are those of its columns.
    #[test]
    fn four_wheels_stream_every_wheel() {
        let layout = Layout::Preset(Preset::Omni4);
        let plant = Plant::with_layout(PlantParams::paper(), &layout, ParamGroup::Plant).unwrap();
        assert_eq!(plant.n_wheels(), 4);
        let limit = 0.6;
        let params = ControllerParams {
            robot: layout,
            saturation: Saturation::uniform(4, -limit, limit),
            ..ControllerParams::paper()
        };
        let ctrl = Controller::<f64, 16>::new(params).unwrap();
        let width = n_columns(4);
        assert_eq!(width, N_COLUMNS + 3);
        let run = both(&plant, &ctrl);
        assert_eq!(run.streamed, run.logged);
        let (log, m) = (&run.log, run.streamed.1);
        assert_eq!((m.rows, m.wheels), (3_001, 4));
        assert!(m.finite);

        // Wheel 4 from its own columns, found by name.
        let find = |name: &str| (0..width).find(|&i| column(i, 4) == Some(name)).unwrap();
        let (t, tau4, sat4) = (find("t"), find("tau_4"), find("sat_4"));
        let taus = [find("tau_1"), find("tau_2"), find("tau_3"), tau4];
        let peak4 = log.iter().map(|r| r[tau4].abs()).fold(0.0, f64::max);
        assert_eq!(m.tau_max_abs[3], peak4);
        assert!(peak4 > 0.0);
        assert_eq!(m.tau_min_observed[3], log.iter().map(|r| r[tau4]).fold(f64::INFINITY, f64::min));
        assert_eq!(m.tau_max_observed[3], log.iter().map(|r| r[tau4]).fold(f64::NEG_INFINITY, f64::max));
        assert!(m.tau_max_abs[4..].iter().all(|&x| x == 0.0) && m.sat_fraction_wheel[4..].iter().all(|&x| x == 0.0));
        assert_eq!(m.tau_peak, m.tau_max_abs[..4].iter().copied().fold(0.0, f64::max));
        let span = log[log.len() - 1][t] - log[0][t];
        let (mut sat_time, mut energy, mut variation) = (0.0, 0.0, 0.0);
        for k in 0..log.len() - 1 {
            let dt = log[k + 1][t] - log[k][t];
            if log[k][sat4] >= 0.5 {
                sat_time += dt;
            }
            energy += taus.iter().map(|&c| log[k][c] * log[k][c]).sum::<f64>() * dt;
            if k >= 1 {
                variation += taus.iter().map(|&c| (log[k][c] - log[k - 1][c]).abs()).sum::<f64>();
            }
        }
        assert!(sat_time > 0.0, "wheel 4 never saturated: {:?}", m.tau_max_abs);
        assert!((m.sat_fraction_wheel[3] - sat_time / span).abs() <= 1e-12);
        assert!((m.control_energy - energy).abs() <= 1e-9 * energy);
        assert!((m.chattering - variation / span).abs() <= 1e-9 * (variation / span));
        // Rows of the three-wheeled layout would miss wheel 4's torque.
        let mut three = Accumulator::new(MetricsSpec::for_run(&SPEC, BOUNDS.b1, BOUNDS.b2, 1.0)).unwrap();
        for row in log {
            three.push(&row[..N_COLUMNS]);
        }
        assert!(three.finish().control_energy < m.control_energy);
    }
}
