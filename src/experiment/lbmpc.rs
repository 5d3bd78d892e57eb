//! The learning-based MPC in the experiment (the paper's Algorithm 1): an identification
//! phase (multisine excitation through the plant's PI loops, the MHE from random
//! parameters at every sample), then every control sample MHE on the newest window →
//! x̂_k, p̂_k → economic MPC on the learned model → u_k.

use std::sync::Arc;

use super::mpc_controller::{comfort_nodes, decision_from_step, RecordedMpc};
use super::{
    ControllerError, ControllerSetup, Decision, Environment, ExperimentError, ForecastView,
    PreControl, PreControlOutcome, PreControlSpan, Progress, RbcController, SampleContext,
    SolveStats, SupervisoryController,
};
use crate::controller::RbcKind;
use crate::excitation::Multisine;
use crate::identification::{
    offline_fit, run_identification_with, BmsLog, IdentificationConfig, IdentificationError,
    IdentificationPlant, StateSample,
};
use crate::mhe::{DefenceCounts, MheSettings, MovingHorizonEstimator};
use crate::model::{LearnedModel, LearnedModelSpec, MapForm};
use crate::mpc::{EconomicMpc, ModelKind, MpcForecast, MpcInput, MpcSettings};
use crate::plant::Simulator;

/// LBMPC's forecast: the learned model's data vector [T_amb, GHI, Q_occ] at every node.
pub fn learned_forecast(view: &ForecastView<'_>) -> MpcForecast {
    MpcForecast {
        disturbances: (0..view.n_nodes())
            .map(|l| {
                let mut d = vec![view.t_amb_c(l), view.ghi_w_per_m2(l)];
                d.extend_from_slice(view.q_occ_w(l));
                d
            })
            .collect(),
        comfort_c: comfort_nodes(view),
        t_sc_upper_c: view.t_sc_upper_strict_nodes_c().to_vec(),
    }
}

/// What identification hands to LBMPC: the running estimator and the input range its
/// data covered (LBMPC's trust region on the inputs).
#[derive(Clone)]
pub struct LbmpcHandoff {
    /// The MHE after the identification phase (window, parameters, warm start).
    pub mhe: MovingHorizonEstimator,
    /// T_cs range of the identification data, °C.
    pub t_cs_range_c: (f64, f64),
    /// T_zs range of the identification data, °C.
    pub t_zs_range_c: (f64, f64),
}

/// The plant of the experiment seen as the identification loop's plant.
struct ExperimentPlant<'a> {
    sim: &'a mut Simulator,
    env: &'a Environment,
}

impl IdentificationPlant for ExperimentPlant<'_> {
    fn n_zones(&self) -> usize {
        self.env.n_zones()
    }
    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }
    fn model_disturbance(&self, t_s: f64) -> Vec<f64> {
        self.env.learned_disturbance(t_s)
    }
    fn measure(&mut self) -> Result<StateSample, IdentificationError> {
        let m = self.sim.measure(self.env)?;
        let (measured, exact) = crate::identification::states_of(&m);
        Ok(StateSample {
            t_s: m.t_s,
            measured,
            exact,
        })
    }
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError> {
        let m = self.sim.advance(u, self.env)?;
        let (measured, exact) = crate::identification::states_of(&m);
        Ok(StateSample {
            t_s: m.t_s,
            measured,
            exact,
        })
    }
}

/// The identification phase: MHE from random parameters under multisine excitation.
#[derive(Debug, Clone)]
pub struct MheIdentification {
    /// The learned model's map form.
    pub form: MapForm,
    /// MHE settings.
    pub settings: MheSettings,
    /// Offline start: fit the parameters to this historical log first (instead of
    /// starting the identification from random parameters).
    pub offline: Option<OfflineStart>,
}

/// The offline start of the identification phase (module `identification::history`).
#[derive(Debug, Clone)]
pub struct OfflineStart {
    /// Historical BMS samples (their weather and gains are the environment's at their times).
    pub log: BmsLog,
    /// Replays of the log through the MHE.
    pub passes: usize,
}

impl Default for MheIdentification {
    fn default() -> Self {
        Self {
            form: MapForm::Bounded,
            settings: MheSettings::default(),
            offline: None,
        }
    }
}

fn pre_err(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::PreControl {
        phase: "mhe-identification".into(),
        source: e.to_string().into(),
    }
}

impl PreControl for MheIdentification {
    fn name(&self) -> &str {
        "mhe-identification"
    }

    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Environment,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        let n = env.n_zones();
        let model = LearnedModel::new(LearnedModelSpec::from_building(env.building(), self.form))
            .map_err(pre_err)?;
        let mut p0 = model.random_params(span.seed);
        let fit = match &self.offline {
            Some(o) => {
                let d = |t_s: f64| env.learned_disturbance(t_s);
                let fit = offline_fit(&model, &self.settings, &p0, &o.log, &d, o.passes)
                    .map_err(pre_err)?;
                p0.clone_from(&fit.params);
                Some(fit)
            }
            None => None,
        };
        let mut mhe =
            MovingHorizonEstimator::new(model, self.settings.clone(), p0).map_err(pre_err)?;
        let excitation = Multisine::new(n, span.seed);
        let config = IdentificationConfig {
            samples: span.n_samples,
            record_samples: true,
            ..IdentificationConfig::default()
        };
        progress.start(
            self.name(),
            span.n_samples as u64,
            span.samples_per_day as u64,
        );
        let run = run_identification_with(
            &mut ExperimentPlant { sim, env },
            &excitation,
            &mut mhe,
            &config,
            &mut |_| progress.advance(1),
        );
        progress.finish(run.is_ok());
        let run = run.map_err(pre_err)?;
        let last_measurement = sim
            .measure(env)
            .map_err(|source| ExperimentError::Simulator {
                context: "end of identification".into(),
                source,
            })?;
        let u_last = excitation.input(sim.time_s() - span.dt_s);
        let s = excitation.settings();
        let handoff = LbmpcHandoff {
            mhe,
            t_cs_range_c: s.t_cs_clip_c,
            t_zs_range_c: s.t_zs_clip_c,
        };
        Ok(PreControlOutcome {
            last_measurement,
            u_last,
            identification: Some(identification_json(&run.report, fit.as_ref())?),
            handoff: Some(Box::new(handoff)),
            trace: run.records,
        })
    }
}

/// The report for `summary.json`, with the offline fit (without its parameter vector)
/// under `offline_start` when there was one.
fn identification_json(
    report: &crate::identification::IdentificationReport,
    fit: Option<&crate::identification::OfflineFit>,
) -> Result<serde_json::Value, ExperimentError> {
    let mut v = serde_json::to_value(report).map_err(pre_err)?;
    if let (Some(fit), Some(map)) = (fit, v.as_object_mut()) {
        let mut f = serde_json::to_value(fit).map_err(pre_err)?;
        if let Some(m) = f.as_object_mut() {
            m.remove("params");
        }
        map.insert("offline_start".into(), f);
    }
    Ok(v)
}

/// The learning-based MPC: MHE estimate and parameters, learned-model economic MPC.
pub struct LbmpcController {
    mhe: MovingHorizonEstimator,
    /// The defence counters at the hand-off (the identification phase's share).
    defences_at_start: DefenceCounts,
    mpc: RecordedMpc,
    fallback: RbcController,
}

impl LbmpcController {
    /// Comfort back-off of the experiment's LBMPC, K (see `MpcSettings::comfort_backoff_k`).
    pub const COMFORT_BACKOFF_K: f64 = MpcSettings::LEARNED_COMFORT_BACKOFF_K;

    /// The experiment's LBMPC settings: docs/design.md §8 as [`MpcSettings::learned`] tunes it
    /// for a learned model, with [`Self::COMFORT_BACKOFF_K`]. Against the plain defaults
    /// over 3 days (Miami, 7-9 June after 2 identification days, seed 1): 2794.4 vs
    /// 2796.3 kWh, discomfort 0.004 vs 0.010 K·h/zone, no fallbacks either way, MPC p95
    /// 601 vs 1301 ms (README, Benchmarks).
    pub fn default_settings() -> MpcSettings {
        MpcSettings::learned().comfort_backoff(Self::COMFORT_BACKOFF_K)
    }

    /// LBMPC from the identification phase's hand-off; `settings` is narrowed to the input
    /// range of the identification data.
    pub fn new(
        setup: &ControllerSetup<'_>,
        settings: MpcSettings,
    ) -> Result<Self, ControllerError> {
        let handoff = setup
            .handoff
            .and_then(|h| h.downcast_ref::<LbmpcHandoff>())
            .ok_or_else(|| {
                ControllerError::Other(
                    "lbmpc needs the MHE identification phase (run with --id-days > 0)".into(),
                )
            })?;
        let (lo, hi) = settings.t_cs_bounds_c;
        let (zlo, zhi) = settings.t_zs_bounds_c;
        let settings = settings
            .t_cs_bounds(
                lo.max(handoff.t_cs_range_c.0),
                hi.min(handoff.t_cs_range_c.1),
            )
            .t_zs_bounds(
                zlo.max(handoff.t_zs_range_c.0),
                zhi.min(handoff.t_zs_range_c.1),
            );
        let model = Arc::new(handoff.mhe.model().clone());
        let spec = model.spec().clone();
        let mpc =
            EconomicMpc::new(model, settings).map_err(|e| ControllerError::Other(Box::new(e)))?;
        Ok(Self {
            defences_at_start: handoff.mhe.defence_counts().clone(),
            mhe: handoff.mhe.clone(),
            mpc: RecordedMpc::new(mpc, setup, ModelKind::Learned { spec }, "lbmpc")?,
            fallback: RbcController::new(RbcKind::Paper, setup.env.n_zones()),
        })
    }
}

impl SupervisoryController for LbmpcController {
    fn name(&self) -> &str {
        "lbmpc"
    }

    fn horizon(&self) -> usize {
        self.mpc.mpc.settings().horizon
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let m = &ctx.measurement.measured;
        let mut y = m.t_a_c.clone();
        y.push(m.t_sc_c);
        y.extend_from_slice(&m.t_sh_c);
        let view = &ctx.forecast;
        let mut d = vec![view.t_amb_c(0), view.ghi_w_per_m2(0)];
        d.extend_from_slice(view.q_occ_w(0));
        let est = self
            .mhe
            .step_limited(&y, &d, Some(ctx.u_prev), ctx.solver_faults.mhe_max_iter)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        let forecast = learned_forecast(view);
        let input = MpcInput {
            xc: &est.xc,
            xd: &est.xd,
            params: &est.params,
            u_prev: ctx.u_prev,
            forecast: &forecast,
        };
        let step = self
            .mpc
            .step(ctx.k, ctx.t_s, &input, ctx.solver_faults.mpc_max_iter)?;
        let mut decision = decision_from_step(step, &mut self.fallback, ctx)?;
        decision.mhe = Some(SolveStats {
            wall_ms: est.wall_time.as_secs_f64() * 1e3,
            iterations: est.iterations,
            status: est
                .status
                .map_or_else(|| "none".to_string(), |s| format!("{s:?}")),
            warm: est.warm,
        });
        Ok(decision)
    }

    fn defence_counts(&self) -> Option<DefenceCounts> {
        Some(self.mhe.defence_counts().since(&self.defences_at_start))
    }
}
