//! The paper's experiment (docs/design.md §10): one pre-control phase, then every controller
//! runs the control period from a clone of the same plant (state, disturbance and noise
//! streams), one after another. Each finished controller's figures go into
//! `summary.json` at once, so a failure later keeps them.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use crate::controller::RbcKind;
use crate::plant::Simulator;

use super::{
    run_closed_loop_with_faults, ControllerFailure, ControllerRegistry, ControllerSetup,
    ControllerSummary, DayEnergy, DiscomfortMeter, ExperimentConfig, ExperimentError, FaultConfig,
    FaultInjector, FaultReport, Forecast, IpoptIterations, IterationSpread, LoopStart, PreControl,
    PreControlOutcome, PreControlSpan, Progress, RbcPreControl, Scenario, Silent, Site, SolveLog,
    SolveMs, Spread, Summary, TrajectoryWriter,
};

/// File name of the report in the output directory.
pub const SUMMARY_FILE: &str = "summary.json";

/// What the runner plugs in: the controllers, the identification phase and progress.
pub struct ExperimentHooks {
    /// Controllers by name.
    pub registry: ControllerRegistry,
    /// Runs the `id_days` before the control start; `None` lets the RBC drive them.
    pub identification: Option<Box<dyn PreControl>>,
    /// Progress reporting.
    pub progress: Box<dyn Progress>,
}

impl Default for ExperimentHooks {
    /// The baselines and both MPCs, the MHE identification phase, silent.
    fn default() -> Self {
        Self {
            registry: ControllerRegistry::with_baselines(),
            identification: Some(Box::new(super::MheIdentification::default())),
            progress: Box::new(Silent),
        }
    }
}

/// Runs the experiment of `cfg` and writes `summary.json` and one `<name>.csv` per
/// controller into `cfg.out_dir`. Errors in the set-up (configuration, weather,
/// building, controller names, the pre-control phase) are returned; a controller that
/// fails is recorded under `errors` in the summary and the others still run.
pub fn run_experiment(
    cfg: &ExperimentConfig,
    hooks: &mut ExperimentHooks,
) -> Result<Summary, ExperimentError> {
    cfg.validate()?;
    for name in &cfg.controllers {
        hooks.registry.check(name)?;
    }
    let samples_per_day = cfg.samples_per_day()?;
    let env = Site::new(cfg.weather.load()?, cfg.building.load()?)?;
    std::fs::create_dir_all(&cfg.out_dir)
        .map_err(|e| ExperimentError::config("out_dir", cfg.out_dir.display(), e.to_string()))?;
    let summary_path = cfg.out_dir.join(SUMMARY_FILE);

    let params = env.plant_params().clone();
    let mut sim = Simulator::new(
        params.clone(),
        cfg.simulator_config(),
        params.initial_state(cfg.initial_temperature_c),
        cfg.pre_control_start_t_s(),
    )
    .map_err(|source| ExperimentError::Simulator {
        context: "initial state".into(),
        source,
    })?;

    let span = PreControlSpan {
        t_start_s: cfg.pre_control_start_t_s(),
        n_samples: cfg.pre_control_days() as usize * samples_per_day,
        dt_s: cfg.dt_s(),
        samples_per_day,
        seed: cfg.seed,
        drive_only: cfg.skip_unused_estimates
            && !cfg
                .controllers
                .iter()
                .any(|c| hooks.registry.uses_handoff(c)),
    };
    let mut warmup;
    let pre: &mut dyn PreControl = match (&mut hooks.identification, cfg.id_days) {
        (Some(id), d) if d > 0 => id.as_mut(),
        (_, 0) => {
            warmup = RbcPreControl::new(RbcKind::Paper, "rbc-warmup");
            &mut warmup
        }
        _ => {
            warmup = RbcPreControl::new(RbcKind::Paper, "rbc-stand-in");
            &mut warmup
        }
    };
    let pre_name = pre.name().to_string();
    let mut outcome = pre.run(&mut sim, &env, &span, hooks.progress.as_mut())?;
    if sim.samples() != span.n_samples as u64 {
        return Err(ExperimentError::PreControl {
            phase: pre_name,
            source: format!(
                "advanced the plant by {} samples, expected {}",
                sim.samples(),
                span.n_samples
            )
            .into(),
        });
    }

    let mut summary = Summary::new(Scenario {
        weather_source: env.weather().source().to_string(),
        building: env.building().name.clone(),
        id_days: cfg.id_days,
        control_days: cfg.control_days,
        seed: cfg.seed,
        control_start: cfg.control_start.to_string(),
        control_start_t_s: cfg.control_start_t_s(),
        dt_s: cfg.dt_s(),
        pre_control: pre_name,
        pre_control_days: cfg.pre_control_days(),
    });
    summary.identification = outcome.identification.take();
    summary.write(&summary_path)?;
    if !outcome.trace.is_empty() {
        let zone_names: Vec<String> = env
            .building()
            .zones
            .iter()
            .map(|z| z.name.clone())
            .collect();
        super::write_identification_csv(
            &cfg.out_dir.join(super::IDENTIFICATION_CSV),
            &env.weather().calendar(),
            &zone_names,
            &outcome.trace,
        )?;
    }

    let run = ControlRun {
        env: &env,
        sim_at_start: &sim,
        outcome: &outcome,
        n_samples: cfg.control_days as usize * samples_per_day,
        samples_per_day,
        out_dir: cfg.out_dir.clone(),
        seed: cfg.seed,
        dump_instances: cfg.dump_instances.clone(),
        faults: cfg.faults.clone(),
    };
    for name in &cfg.controllers {
        summary.run_order.push(name.clone());
        match run.controller(name, &mut hooks.registry, hooks.progress.as_mut()) {
            Ok((s, report)) => {
                summary.controllers.insert(name.clone(), s);
                if let Some(r) = report {
                    summary.faults.insert(name.clone(), r);
                }
            }
            Err((e, samples_done)) => {
                summary.errors.insert(
                    name.clone(),
                    ControllerFailure {
                        error: e.to_string(),
                        samples_done,
                    },
                );
            }
        }
        summary.update_savings();
        summary.write(&summary_path)?;
    }
    Ok(summary)
}

/// The control period's shared starting point.
struct ControlRun<'a> {
    env: &'a Site,
    sim_at_start: &'a Simulator,
    outcome: &'a PreControlOutcome,
    n_samples: usize,
    samples_per_day: usize,
    out_dir: PathBuf,
    seed: u64,
    dump_instances: Option<super::InstanceDump>,
    faults: FaultConfig,
}

/// Meters of one controller's run.
struct Meters {
    cooling_kwh: f64,
    heating_kwh: f64,
    discomfort: DiscomfortMeter,
    compute_s: f64,
    fallbacks: BTreeMap<String, usize>,
    mpc: SolveLog,
    mhe: SolveLog,
    samples: usize,
    daily: Vec<DayEnergy>,
}

impl ControlRun<'_> {
    /// Runs controller `name` over the control period; on failure, the error and the
    /// samples completed.
    fn controller(
        &self,
        name: &str,
        registry: &mut ControllerRegistry,
        progress: &mut dyn Progress,
    ) -> Result<(ControllerSummary, Option<FaultReport>), (ExperimentError, usize)> {
        let clock = Instant::now();
        let setup = ControllerSetup {
            env: self.env,
            plant_params: self.env.plant_params(),
            dt_s: self.sim_at_start.config().dt_s,
            seed: self.seed,
            handoff: self.outcome.handoff.as_ref(),
            dump_instances: self.dump_instances.as_ref(),
        };
        let mut controller = registry.create(name, &setup).map_err(|e| (e, 0))?;
        let dt_s = setup.dt_s;
        let mut sim = self.sim_at_start.clone();
        let forecast = Forecast::new(
            self.env,
            sim.time_s(),
            dt_s,
            self.n_samples + controller.horizon() + 1,
        );
        let csv_name = format!("{name}.csv");
        let zone_names: Vec<String> = self
            .env
            .building()
            .zones
            .iter()
            .map(|z| z.name.clone())
            .collect();
        let mut csv = TrajectoryWriter::create(
            &self.out_dir.join(&csv_name),
            self.env.weather().calendar(),
            &zone_names,
            self.samples_per_day,
        )
        .map_err(|e| (e, 0))?;
        let mut m = Meters {
            cooling_kwh: 0.0,
            heating_kwh: 0.0,
            discomfort: DiscomfortMeter::new(self.env.n_zones()),
            compute_s: 0.0,
            fallbacks: BTreeMap::new(),
            mpc: SolveLog::default(),
            mhe: SolveLog::default(),
            samples: 0,
            daily: Vec::new(),
        };
        let calendar = self.env.weather().calendar();
        progress.start(name, self.n_samples as u64, self.samples_per_day as u64);
        let mut injector = self
            .faults
            .is_active()
            .then(|| FaultInjector::new(self.faults.clone(), self.seed, self.env.n_zones()));
        let result = run_closed_loop_with_faults(
            &mut sim,
            self.env,
            &forecast,
            controller.as_mut(),
            LoopStart {
                measurement: self.outcome.last_measurement.clone(),
                u_prev: self.outcome.u_last.clone(),
            },
            self.n_samples,
            injector.as_mut(),
            &mut |step| {
                let r = &step.record;
                csv.write(r)?;
                m.cooling_kwh += r.cooling_kwh;
                m.heating_kwh += r.heating_kwh;
                let day = m.samples / self.samples_per_day;
                if m.daily.len() == day {
                    let (month, dom) = calendar.month_day(r.t_s);
                    m.daily.push(DayEnergy {
                        date: format!("{month:02}-{dom:02}"),
                        total_kwh: 0.0,
                        occupied_kwh: 0.0,
                        unoccupied_kwh: 0.0,
                    });
                }
                let e = &mut m.daily[day];
                let kwh = r.cooling_kwh + r.heating_kwh;
                e.total_kwh += kwh;
                if r.forecast.occupied(0) {
                    e.occupied_kwh += kwh;
                } else {
                    e.unoccupied_kwh += kwh;
                }
                m.discomfort.add_interval(
                    &r.measurement.exact.t_a_c,
                    &step.next.exact.t_a_c,
                    r.forecast.comfort_band(0),
                    dt_s,
                );
                m.compute_s += r.compute_ms / 1e3;
                if let Some(reason) = &step.decision.fallback {
                    *m.fallbacks.entry(reason.clone()).or_default() += 1;
                }
                if let Some(s) = &step.decision.mpc {
                    m.mpc.push(s.wall_ms, s.iterations);
                }
                if let Some(s) = &step.decision.mhe {
                    m.mhe.push(s.wall_ms, s.iterations);
                }
                m.samples += 1;
                progress.advance(1);
                Ok(())
            },
        );
        progress.finish(result.is_ok());
        let flushed = csv.flush();
        result.map_err(|e| (e, m.samples))?;
        flushed.map_err(|e| (e, m.samples))?;
        let defences = controller.defence_counts();
        let report = (injector.is_some() || defences.is_some()).then(|| FaultReport {
            config: self.faults.clone(),
            injected: injector.map(|f| f.counts().clone()).unwrap_or_default(),
            defences,
        });
        let summary = ControllerSummary {
            settings: controller.settings_json(),
            ..m.summary(dt_s, clock.elapsed().as_secs_f64(), csv_name)
        };
        Ok((summary, report))
    }
}

impl Meters {
    fn summary(self, dt_s: f64, wall_s: f64, csv: String) -> ControllerSummary {
        let optimising = !(self.mpc.is_empty() && self.mhe.is_empty());
        ControllerSummary {
            cooling_kwh: self.cooling_kwh,
            heating_kwh: self.heating_kwh,
            total_kwh: self.cooling_kwh + self.heating_kwh,
            tdis_kh_per_zone: self.discomfort.tdis_kh_per_zone(),
            max_violation_k: self.discomfort.max_violation_k(),
            fallbacks: self.fallbacks.values().sum(),
            fallback_reasons: self.fallbacks,
            time_rat: if self.samples == 0 {
                0.0
            } else {
                self.compute_s / self.samples as f64 / dt_s
            },
            solve_ms: optimising.then(|| SolveMs {
                mpc: Spread::of(&self.mpc.wall_ms),
                mhe: Spread::of(&self.mhe.wall_ms),
            }),
            ipopt_iterations: optimising.then(|| IpoptIterations {
                mpc: IterationSpread::of(&self.mpc.iterations),
                mhe: IterationSpread::of(&self.mhe.iterations),
            }),
            samples: self.samples,
            wall_s,
            csv,
            daily: self.daily,
            settings: None,
        }
    }
}
