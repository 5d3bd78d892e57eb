//! The learning-based MPC in the experiment: an adapter around
//! [`AdaptiveController`](crate::adaptive::AdaptiveController), the one implementation of
//! the paper's Algorithm 1. The identification phase drives the controller through its
//! multisine identification samples; LBMPC then feeds it the plant's samples and applies
//! its setpoints.

use super::mpc_controller::{fallback_reason, mpc_stats, InstanceRecorder};
use super::precontrol::drive_span;
use super::{
    ControllerError, ControllerSetup, Decision, ExperimentError, ForecastView, PreControl,
    PreControlOutcome, PreControlSpan, Progress, SampleContext, Site, SolveReport,
    SupervisoryController,
};
use crate::adaptive::{
    control_pp_for, AdaptiveController, AdaptiveSettings, BackoffRule, BmsSample, Excitation,
    Identification, IterationLimits, OfflineStart, CONTROL_PP_LEAD_SHARE_DEFAULT, HIDDEN_DEFAULT,
    LATE_HORIZON_DEFAULT, MONOTONE_SETPOINTS_DEFAULT,
};
use crate::excitation::MultisineSettings;
use crate::identification::{IdentificationConfig, IdentificationScorer, ScoredSample};
use crate::mhe::{DefenceCounts, GroupValues, MheEstimate, MheSettings};
use crate::model::{CoolingInput, MapForm, ZoneForm};
use crate::mpc::{ModelKind, MpcInput, MpcSettings};
use crate::plant::{PlantMeasurement, Simulator};

/// The BMS sample of a measurement, with the occupancy and comfort band in force at node 0.
pub fn bms_sample(m: &PlantMeasurement, view: &ForecastView<'_>) -> BmsSample {
    let band = view.comfort_band(0);
    BmsSample {
        t_s: m.t_s,
        t_zone_c: m.measured.t_a_c.clone(),
        t_sc_c: m.measured.t_sc_c,
        t_sh_c: m.measured.t_sh_c.clone(),
        occupied: view.occupied(0),
        comfort_c: (band.t_heat_c, band.t_cool_c),
    }
}

/// An MHE solve's figures for the per-sample statistics.
fn mhe_stats(est: &MheEstimate) -> SolveReport {
    SolveReport {
        wall_ms: est.wall_time.as_secs_f64() * 1e3,
        iterations: est.iterations,
        status: est
            .status
            .map_or_else(|| "none".to_string(), |s| format!("{s:?}")),
        warm: est.warm,
    }
}

/// The adaptive controller in its identification samples, as a supervisory controller in
/// the experiment's closed loop (the same loop every controller runs in): it gets the BMS
/// sample and node 0 of the forecast, applies the excitation, and scores the
/// identification as it goes.
struct IdentifyingController<'a> {
    ctl: &'a mut AdaptiveController,
    scorer: IdentificationScorer,
}

impl SupervisoryController for IdentifyingController<'_> {
    fn name(&self) -> &str {
        "mhe-identification"
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let sample = bms_sample(ctx.measurement, &ctx.forecast);
        let forecast = ctx.forecast.learned_mpc_forecast();
        let step = self
            .ctl
            .step(&sample, &forecast)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        let (measured, exact) = crate::identification::states_of(ctx.measurement);
        self.scorer.push(ScoredSample {
            t_s: ctx.t_s,
            measured: &measured,
            exact: &exact,
            estimate: &step.estimate,
            input: &step.u,
            disturbance: &forecast.disturbances[0],
        });
        Ok(Decision {
            mhe: Some(mhe_stats(&step.estimate)),
            ..Decision::input(step.u)
        })
    }
}

/// The multisine alone, open loop: the identification phase without its estimates.
struct Excite(crate::excitation::Multisine);

impl SupervisoryController for Excite {
    fn name(&self) -> &str {
        "identification (plant only)"
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        Ok(Decision::input(self.0.input(ctx.t_s)))
    }
}

/// Runs `controller` over the span (see [`drive_span`]) and measures again at its end: the
/// control period starts from that second measurement (its noise draw is part of every
/// run's seeded stream). Returns it with the last input applied.
fn run_phase(
    sim: &mut Simulator,
    env: &Site,
    span: &PreControlSpan,
    controller: &mut dyn SupervisoryController,
    progress: &mut dyn Progress,
) -> Result<(PlantMeasurement, Vec<f64>), ExperimentError> {
    let label = controller.name().to_string();
    let u_last = drive_span(sim, env, span, controller, &label, progress)?.u_prev;
    let last = sim
        .measure(env)
        .map_err(|source| ExperimentError::Simulator {
            context: "end of identification".into(),
            source,
        })?;
    Ok((last, u_last))
}

/// The identification phase: the adaptive controller from random parameters (or an
/// offline start) through `span.n_samples` multisine identification samples.
#[derive(Debug, Clone)]
pub struct MheIdentification {
    /// The learned model's map form.
    pub form: MapForm,
    /// The learned model's zone form.
    pub zone: ZoneForm,
    /// The cooling network's setpoint input (docs/design.md §5.4).
    pub cooling_input: CoolingInput,
    /// Whether the networks are kept monotone in their setpoints (docs/design.md §5.3).
    pub monotone_setpoints: bool,
    /// Hidden tanh neurons per network.
    pub hidden: usize,
    /// MHE settings.
    pub settings: MheSettings,
    /// The MHE's parameter weights of the control phase, from the last
    /// `control_pp_lead_share` of this phase on (`AdaptiveSettings::control_pp`).
    pub control_pp: Option<GroupValues>,
    /// The share of the phase, at its end, run with `control_pp`
    /// (`AdaptiveSettings::control_pp_lead_share`).
    pub control_pp_lead_share: f64,
    /// The MHE's window over that same last share (`AdaptiveSettings::late_horizon`).
    pub late_horizon: Option<usize>,
    /// The multisine of the phase (its T_cs range is also LBMPC's trust region).
    pub excitation: MultisineSettings,
    /// Offline start: fit the parameters to this historical log first (its weather and
    /// gains are the environment's at its times).
    pub offline: Option<OfflineStart>,
}

impl Default for MheIdentification {
    fn default() -> Self {
        Self {
            form: MapForm::Bounded,
            zone: ZoneForm::default(),
            cooling_input: CoolingInput::default(),
            monotone_setpoints: MONOTONE_SETPOINTS_DEFAULT,
            hidden: HIDDEN_DEFAULT,
            settings: MheSettings::learned(),
            control_pp: Some(control_pp_for(&MheSettings::learned().pp)),
            control_pp_lead_share: CONTROL_PP_LEAD_SHARE_DEFAULT,
            late_horizon: Some(LATE_HORIZON_DEFAULT),
            excitation: MultisineSettings::default(),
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

impl MheIdentification {
    /// The adaptive controller's settings for this phase: identification over the span's
    /// samples under the phase's multisine.
    fn adaptive_settings(&self, span: &PreControlSpan) -> AdaptiveSettings {
        AdaptiveSettings {
            form: self.form,
            zone: self.zone,
            cooling_input: self.cooling_input,
            monotone_setpoints: self.monotone_setpoints,
            hidden: self.hidden,
            mhe: self.settings.clone(),
            control_pp: self.control_pp,
            control_pp_lead_share: self.control_pp_lead_share,
            late_horizon: self.late_horizon,
            mpc: LbmpcController::default_settings(),
            identification: Identification {
                samples: span.n_samples,
                excitation: Excitation::Multisine(self.excitation.clone()),
            },
            backoff: BackoffRule::Constant,
            coil_off_margin_k: None,
        }
    }
}

/// The phase without its estimates: the same multisine, applied open loop, so the plant
/// is driven through the same calls (measure, `n_samples` advances, measure) to the same
/// state as with the MHE running. No report, trace or hand-off.
fn drive_excitation(
    sim: &mut Simulator,
    env: &Site,
    span: &PreControlSpan,
    settings: &AdaptiveSettings,
    progress: &mut dyn Progress,
) -> Result<PreControlOutcome, ExperimentError> {
    let Excitation::Multisine(ms) = &settings.identification.excitation else {
        return Err(pre_err(
            "only a multisine identification can run without its estimates",
        ));
    };
    let multisine =
        crate::excitation::Multisine::with_settings(env.n_zones(), span.seed, ms.clone())
            .map_err(pre_err)?;
    let (last_measurement, u_last) = run_phase(sim, env, span, &mut Excite(multisine), progress)?;
    Ok(PreControlOutcome {
        last_measurement,
        u_last,
        identification: None,
        handoff: None,
        trace: Vec::new(),
    })
}

impl PreControl for MheIdentification {
    fn name(&self) -> &str {
        "mhe-identification"
    }

    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        let settings = self.adaptive_settings(span);
        if span.drive_only {
            return drive_excitation(sim, env, span, &settings, progress);
        }
        let (mut ctl, fit) = match &self.offline {
            Some(o) => {
                let d = |t_s: f64| env.learned_disturbance(t_s);
                let (ctl, fit) = AdaptiveController::with_offline_start(
                    env.building(),
                    settings,
                    span.seed,
                    o,
                    &d,
                )
                .map_err(pre_err)?;
                (ctl, Some(fit))
            }
            None => (
                AdaptiveController::new(env.building(), settings, span.seed).map_err(pre_err)?,
                None,
            ),
        };
        let config = IdentificationConfig {
            samples: span.n_samples,
            record_samples: true,
            ..IdentificationConfig::default()
        };
        let scorer = IdentificationScorer::new(ctl.model(), span.dt_s, &config).map_err(pre_err)?;
        let mut identifying = IdentifyingController {
            ctl: &mut ctl,
            scorer,
        };
        let (last_measurement, u_last) = run_phase(sim, env, span, &mut identifying, progress)?;
        let run = identifying.scorer.finish(ctl.params().to_vec());
        Ok(PreControlOutcome {
            last_measurement,
            u_last,
            identification: Some(identification_json(&run.report, fit.as_ref())?),
            handoff: Some(ctl),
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

/// The learning-based MPC: the handed-over adaptive controller on the plant's samples.
pub struct LbmpcController {
    ctl: AdaptiveController,
    /// The defence counters at the hand-off (the identification phase's share).
    defences_at_start: DefenceCounts,
    recorder: InstanceRecorder,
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
        AdaptiveSettings::default().mpc
    }

    /// LBMPC from the identification phase's hand-off, its MPC with `settings` (narrowed
    /// by the controller to its trust region).
    pub fn new(
        setup: &ControllerSetup<'_>,
        settings: MpcSettings,
    ) -> Result<Self, ControllerError> {
        let handoff = setup.handoff.ok_or_else(|| {
            ControllerError::Other(
                "lbmpc needs the MHE identification phase (run with --id-days > 0)".into(),
            )
        })?;
        let ctl = handoff
            .clone()
            .with_mpc_settings(settings)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        // The instances are the MPC's: on the model it plans with.
        let spec = ctl.model().planning_model().spec().clone();
        Ok(Self {
            defences_at_start: ctl.defence_counts().clone(),
            recorder: InstanceRecorder::new(setup, ModelKind::Learned { spec }, "lbmpc")?,
            ctl,
        })
    }

    /// The same LBMPC closing the coil whenever its plan asks for it all but off (see
    /// [`AdaptiveController::with_coil_off_margin`]).
    pub fn with_coil_off_margin(mut self, margin_k: f64) -> Result<Self, ControllerError> {
        self.ctl = self
            .ctl
            .with_coil_off_margin(margin_k)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        Ok(self)
    }

    /// The same LBMPC narrowing its comfort band by `rule` (see
    /// [`AdaptiveController::with_backoff`]).
    pub fn with_backoff(mut self, rule: BackoffRule) -> Result<Self, ControllerError> {
        self.ctl = self
            .ctl
            .with_backoff(rule)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        Ok(self)
    }
}

impl SupervisoryController for LbmpcController {
    fn name(&self) -> &str {
        "lbmpc"
    }

    fn horizon(&self) -> usize {
        self.ctl.mpc_settings().horizon
    }

    /// The adaptive controller's whole settings: model form, the MHE's weights and windows
    /// by phase, the MPC's and the back-off rule.
    fn settings_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(self.ctl.settings()).ok()
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let view = &ctx.forecast;
        let sample = bms_sample(ctx.measurement, view);
        let forecast = view.learned_mpc_forecast();
        let warm_start = self
            .recorder
            .due(ctx.k)
            .then(|| self.ctl.next_mpc_warm_start())
            .flatten();
        let limits = IterationLimits {
            mhe_max_iter: ctx.solver_faults.mhe_max_iter,
            mpc_max_iter: ctx.solver_faults.mpc_max_iter,
        };
        let step = self
            .ctl
            .step_with(&sample, &forecast, limits)
            .map_err(|e| ControllerError::Other(Box::new(e)))?;
        if let Some(mpc) = &step.mpc {
            let input = MpcInput {
                xc: &step.estimate.xc,
                xd: &step.estimate.xd,
                params: &step.estimate.params,
                u_prev: step.mpc_u_prev.as_deref().unwrap_or(ctx.u_prev),
                forecast: &forecast,
            };
            self.recorder.record(
                ctx.k,
                ctx.t_s,
                self.ctl.mpc_settings(),
                &input,
                warm_start.as_ref(),
                mpc,
            )?;
        }
        let est = &step.estimate;
        Ok(Decision {
            mpc: step.mpc.as_ref().map(mpc_stats),
            mhe: Some(mhe_stats(est)),
            fallback: step.mpc.as_ref().and_then(fallback_reason),
            u: step.u,
        })
    }

    fn defence_counts(&self) -> Option<DefenceCounts> {
        Some(self.ctl.defence_counts().since(&self.defences_at_start))
    }
}
