//! A run that keeps its metrics and drops its rows.

use super::{Accumulator, ErrorSampler, MetricsSpec, RunMetrics};
use crate::controller::TrackingController;
use crate::error::Error;
use crate::linalg::Vec3;
use crate::log::{write_row, N_COLUMNS};
use crate::plant::Plant;
use crate::real::Real;
use crate::reference::{Disturbance, Trajectory};
use crate::sim::{simulate, MeasurementNoise, SimSpec, Summary};

/// Runs the closed loop as [`crate::sim::simulate`] does and returns the run's metrics
/// instead of its rows: each row, as the log would record it
/// ([`write_row`]), goes to an [`Accumulator`] and, if given, to `sampler`
/// (the error envelope), then is dropped. Nothing is allocated; the metrics
/// equal those computed from the full log.
///
/// `metrics` gives the bounds and the RMS window; its `t_end` is replaced by
/// this run's last time, `n_steps dt`.
///
/// # Errors
///
/// [`Error::OutOfRange`] if `metrics.rms_window` is not positive (checked
/// before the run).
#[allow(clippy::too_many_arguments)]
pub fn simulate_metrics<T, C, R, D, M>(
    plant: &Plant<T>,
    controller: &C,
    reference: &R,
    disturbance: &D,
    noise: &M,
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
    M: MeasurementNoise<T>,
{
    let mut acc = Accumulator::new(MetricsSpec::for_run(spec, metrics.b1, metrics.b2, metrics.rms_window))?;
    let mut row = [0.0; N_COLUMNS];
    let summary = simulate(plant, controller, reference, disturbance, noise, spec, q0, v0, state, |rec| {
        write_row(rec, 3, &mut row);
        acc.push(&row);
        if let Some(s) = sampler.as_deref_mut() {
            s.push(&row);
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
    use crate::plant::{ParamGroup, PlantParams};
    use crate::reference::{Sinusoid, SinusoidDisturbance};
    use crate::sim::NoNoise;

    #[test]
    fn streamed_metrics_equal_those_of_the_recorded_rows() {
        let plant = Plant::new(PlantParams::paper(), ParamGroup::Plant).unwrap();
        let ctrl = Controller::<f64, 16>::new(ControllerParams::paper()).unwrap();
        let reference = Sinusoid::paper();
        let (q0, v0) = ([0.4, -0.4, 0.3], [0.1, 0.1, 0.1]);
        let init = ctrl.init_state(&q0, &v0, &reference.eval(0.0), &AuxState::default());
        let spec = SimSpec { dt: 1e-3, substeps: 1, n_steps: 3_000 };
        let bounds = MetricsSpec { b1: [0.5; 3], b2: [0.5; 3], t_end: f64::NAN, rms_window: 1.0 };
        let dist = SinusoidDisturbance::paper();
        let mut acc = Accumulator::new(MetricsSpec::for_run(&spec, bounds.b1, bounds.b2, 1.0)).unwrap();
        let times = [0.0, 0.0105, 1.5, 3.0, 4.0];
        let (mut env, mut env_rows) = ([[0.0; 3]; 5], [[0.0; 3]; 5]);
        let mut sampler = ErrorSampler::new(&times, &mut env_rows).unwrap();
        let mut row = [0.0; N_COLUMNS];
        let logged = simulate(&plant, &ctrl, &reference, &dist, &NoNoise, &spec, &q0, &v0, &mut init.clone(), |r| {
            write_row(r, 3, &mut row);
            acc.push(&row);
            sampler.push(&row);
        });
        sampler.finish();
        let mut streamed_sampler = ErrorSampler::new(&times, &mut env).unwrap();
        let (summary, streamed) = simulate_metrics(
            &plant,
            &ctrl,
            &reference,
            &dist,
            &NoNoise,
            &spec,
            &q0,
            &v0,
            &mut init.clone(),
            &bounds,
            Some(&mut streamed_sampler),
        )
        .unwrap();
        assert_eq!(summary, logged);
        assert_eq!(streamed, acc.finish());
        assert_eq!(env, env_rows);
        assert_eq!(streamed.rows, 3_001);
        assert!(streamed.constraint_held && streamed.finite);
        assert!((streamed.rms_window_s - 1.0).abs() < 1e-12);
        let bad = MetricsSpec { rms_window: 0.0, ..bounds };
        let run = simulate_metrics(
            &plant,
            &ctrl,
            &reference,
            &dist,
            &NoNoise,
            &spec,
            &q0,
            &v0,
            &mut init.clone(),
            &bad,
            None,
        );
        assert!(run.is_err());
    }
}
