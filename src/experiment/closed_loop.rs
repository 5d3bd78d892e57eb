//! The closed loop of one phase: measurement → decide → advance, sample after sample,
//! with each step handed to a callback (CSV row, KPI meters, progress).

use std::time::Instant;

use crate::plant::{PlantMeasurement, Simulator};

use super::{
    Decision, ExperimentError, FaultInjector, Forecast, SampleContext, Site, SolverFaults,
    SupervisoryController, TrajectoryRow,
};

/// Where a loop starts: the measurement at its first sample and the input applied before.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopStart {
    /// Measurement at the first sample's time.
    pub measurement: PlantMeasurement,
    /// Input applied over the sample before, [T_cs, T_zs (n)].
    pub u_prev: Vec<f64>,
}

/// One finished sample as the callback sees it.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// The row: state at t_k, input, energy over the sample.
    pub record: TrajectoryRow<'a>,
    /// The controller's full decision (solver figures, fallback).
    pub decision: &'a Decision,
    /// The measurement at t_k + Δt.
    pub next: &'a PlantMeasurement,
}

/// Runs `controller` on `sim` for `n_samples` samples from `start`. `forecast` must begin
/// at the simulator's current time and hold `n_samples + controller.horizon()` nodes.
/// Returns where the loop ended (the start of whatever follows).
pub fn run_closed_loop(
    sim: &mut Simulator,
    env: &Site,
    forecast: &Forecast,
    controller: &mut dyn SupervisoryController,
    start: LoopStart,
    n_samples: usize,
    on_step: &mut dyn FnMut(&Step<'_>) -> Result<(), ExperimentError>,
) -> Result<LoopStart, ExperimentError> {
    run_closed_loop_with_faults(
        sim, env, forecast, controller, start, n_samples, None, on_step,
    )
}

/// As [`run_closed_loop`], with `faults` injected (see `faults.rs`): the controller sees
/// the faulted measurement and forecast and the forced iteration limits, the plant gets
/// the seized valves; the record (CSV, KPIs) keeps the true values.
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop_with_faults(
    sim: &mut Simulator,
    env: &Site,
    forecast: &Forecast,
    controller: &mut dyn SupervisoryController,
    start: LoopStart,
    n_samples: usize,
    mut faults: Option<&mut FaultInjector>,
    on_step: &mut dyn FnMut(&Step<'_>) -> Result<(), ExperimentError>,
) -> Result<LoopStart, ExperimentError> {
    let name = controller.name().to_string();
    let horizon = controller.horizon();
    let dt_s = sim.config().dt_s;
    let n_u = sim.layout().n_input();
    let LoopStart {
        mut measurement,
        mut u_prev,
    } = start;
    for k in 0..n_samples {
        let t_s = sim.time_s();
        let view = forecast
            .view(k, horizon)
            .ok_or_else(|| ExperimentError::Config {
                field: "forecast",
                value: format!("{} nodes", forecast.len()),
                reason: format!("sample {k} of `{name}` needs nodes up to {}", k + horizon),
            })?;
        let faulted_measurement;
        let faulted_forecast;
        let mut solver_faults = SolverFaults::default();
        let (seen, seen_view) = match faults.as_deref_mut() {
            None => (&measurement, view),
            Some(f) => {
                let mut m = measurement.clone();
                m.measured = f.sensors(k, &measurement.measured);
                faulted_measurement = m;
                let v = if f.forecast_active() {
                    let offsets = f.t_amb_offsets(k, horizon);
                    let t0 = view.t_s(0);
                    let dt = forecast.dt_s();
                    let fref: &FaultInjector = f;
                    let gains = |l: usize, i: usize| fref.gain_factor(t0 + l as f64 * dt, i);
                    faulted_forecast = forecast
                        .perturbed_window(k, horizon, &offsets, &gains)
                        .expect("the view exists");
                    faulted_forecast.view(0, horizon).expect("whole window")
                } else {
                    view
                };
                f.valves(k, sim);
                solver_faults = f.solver(k);
                (&faulted_measurement, v)
            }
        };
        let ctx = SampleContext {
            k,
            t_s,
            dt_s,
            measurement: seen,
            u_prev: &u_prev,
            forecast: seen_view,
            solver_faults,
        };
        let clock = Instant::now();
        let decision = controller
            .decide(&ctx)
            .map_err(|source| ExperimentError::Controller {
                controller: name.clone(),
                k,
                t_s,
                source,
            })?;
        let compute_ms = clock.elapsed().as_secs_f64() * 1e3;
        check_decision(&name, k, &decision.u, n_u)?;
        if let Some(f) = faults.as_deref_mut() {
            f.count_solves(
                solver_faults,
                decision.mhe.is_some(),
                decision.mpc.is_some(),
            );
        }
        let next = sim
            .advance(&decision.u, env)
            .map_err(|source| ExperimentError::Simulator {
                context: format!("{name}, sample {k}"),
                source,
            })?;
        on_step(&Step {
            record: TrajectoryRow {
                t_s,
                forecast: view,
                measurement: &measurement,
                u: &decision.u,
                cooling_kwh: next.cooling_kwh,
                heating_kwh: next.heating_kwh,
                compute_ms,
                fallback: decision.fallback.is_some(),
            },
            decision: &decision,
            next: &next,
        })?;
        measurement = next;
        u_prev = decision.u;
    }
    Ok(LoopStart {
        measurement,
        u_prev,
    })
}

fn check_decision(name: &str, k: usize, u: &[f64], n_u: usize) -> Result<(), ExperimentError> {
    let bad = |reason: String| ExperimentError::BadDecision {
        controller: name.into(),
        k,
        reason,
    };
    if u.len() != n_u {
        return Err(bad(format!("u has {} entries, expected {n_u}", u.len())));
    }
    match u.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad(format!("u[{i}] = {} is not finite", u[i]))),
        None => Ok(()),
    }
}
