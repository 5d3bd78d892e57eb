//! The adaptive controller, the one implementation of the paper's Algorithm 1: call
//! [`AdaptiveController::step`] once per sample with that sample's BMS measurements and
//! the forecast; it runs the MHE on the newest window (states and all parameters), then —
//! after its identification phase — the economic MPC on the freshly identified model, and
//! returns the setpoints to apply with what it did. While identifying it applies its
//! excitation (a multisine or the RBC); with no plan left it applies the RBC. It knows
//! nothing of the simulator (the experiment's LBMPC is an adapter around it). Its whole
//! state can be saved to a file and resumed, so a restarted service loses nothing.
//!
//! ```no_run
//! use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, BmsSample};
//! use lbmpc::building::Building;
//! use lbmpc::mpc::MpcForecast;
//!
//! let building = Building::office5();
//! let mut ctl = AdaptiveController::new(&building, AdaptiveSettings::default(), 1)?;
//! // Each sample (every 5 minutes) the service reads the BMS (NaN where a sensor is out)...
//! let sample = BmsSample {
//!     t_s: 0.0,
//!     t_zone_c: vec![23.1, 23.4, 23.9, 23.2, 22.8],
//!     t_sc_c: 13.2,
//!     t_sh_c: vec![13.5, 13.6, f64::NAN, 13.4, 13.3],
//!     occupied: true,
//!     comfort_c: (21.0, 24.0),
//! };
//! // ...and builds the forecast of the next N = 48 samples: [T_amb, GHI, Q_occ per zone]
//! // per node, the comfort band and the cooling-supply upper limit.
//! let forecast = MpcForecast {
//!     disturbances: vec![vec![30.0, 600.0, 5200.0, 3300.0, 5200.0, 3300.0, 24800.0]; 49],
//!     comfort_c: vec![(21.0, 24.0); 49],
//!     t_sc_upper_c: vec![20.0; 49],
//! };
//! let out = ctl.step(&sample, &forecast)?;
//! println!("apply T_cs = {:.1} °C, T_zs = {:?}", out.u[0], &out.u[1..]);
//! ctl.save("controller-state.json")?; // a restarted service resumes with load()
//! # Ok::<(), lbmpc::adaptive::AdaptiveError>(())
//! ```

mod backoff;
mod settings;
mod state;
mod trust_region;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

pub use backoff::{BackoffChoice, BackoffRule, EarnedBackoff, PredictionErrors};
pub use settings::{
    control_pp_for, control_pp_start, AdaptiveSettings, Excitation, Identification,
    IterationLimits, CONTROL_PP_CAPACITANCE, CONTROL_PP_LEAD_SHARE_DEFAULT, HIDDEN_DEFAULT,
    LATE_HORIZON_DEFAULT, MONOTONE_SETPOINTS_DEFAULT,
};
pub use state::{AdaptiveState, ADAPTIVE_STATE_SCHEMA};
pub use trust_region::InputRange;

use crate::building::Building;
use crate::controller::{PaperRbcConfig, Rbc, RbcKind, RbcObservation, RuleBasedController};
use crate::excitation::{ExcitationError, Multisine};
use crate::identification::{offline_fit, BmsLog, IdentificationError, OfflineFit};
use crate::mhe::{DefenceCounts, MheError, MheEstimate, MheSettings, MovingHorizonEstimator};
use crate::model::learned::Measured;
use crate::model::{
    capped_setpoint_c, setpoint_for_capped_c, CoolingInput, LearnedModel, MapForm, ZoneForm,
};
use crate::mpc::{
    narrow_band, EconomicMpc, InputSource, MpcError, MpcForecast, MpcInput, MpcSettings, MpcStep,
};
use crate::nlp::WarmStart;

/// One sample of building-management data (NaN marks a missing value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BmsSample {
    /// Time, s (any origin; the multisine's clock and the RBC's dwell).
    pub t_s: f64,
    /// Zone temperatures T_z,i, °C.
    pub t_zone_c: Vec<f64>,
    /// Cooling-coil supply temperature T_sc, °C.
    pub t_sc_c: f64,
    /// Reheat supply temperatures T_sh,i, °C.
    pub t_sh_c: Vec<f64>,
    /// Occupied hours (the RBC's supply setpoint).
    pub occupied: bool,
    /// The comfort band (T_heat, T_cool) in force now, °C (the RBC's setpoints).
    pub comfort_c: (f64, f64),
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveStep {
    /// Setpoints to apply over the next sample, [T_cs, T_zs,1..n], °C.
    pub u: Vec<f64>,
    /// True while identifying: `u` is the excitation's.
    pub identifying: bool,
    /// Where the MPC's input came from; `None` while identifying.
    pub source: Option<InputSource>,
    /// True when the MPC had no plan left and the RBC's input was applied.
    pub rbc_fallback: bool,
    /// The estimator's step: state, parameters, status, iterations, wall time.
    pub estimate: MheEstimate,
    /// The MPC's step, once the MPC runs. Its inputs are the planning model's
    /// ([`LearnedModel::planning_model`]): for the capped cooling input the effective
    /// setpoint, which `u` turns back into T_cs.
    pub mpc: Option<MpcStep>,
    /// The u_{k−1} the MPC's first move penalty started from, in the planning model's
    /// inputs (for the capped cooling input T_cs capped at this sample's T_mix).
    pub mpc_u_prev: Option<Vec<f64>>,
}

/// Errors of the adaptive controller (solver failures are not errors: they fall back).
#[derive(Debug, thiserror::Error)]
pub enum AdaptiveError {
    /// The learned model could not be built for the building.
    #[error(transparent)]
    Model(#[from] crate::model::learned::LearnedModelError),
    /// The estimator refused its input.
    #[error(transparent)]
    Mhe(#[from] MheError),
    /// The MPC refused its input.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// The multisine's settings are invalid.
    #[error(transparent)]
    Excitation(#[from] ExcitationError),
    /// The offline start failed (log too short, estimator refused it).
    #[error("offline start: {0}")]
    OfflineStart(#[from] IdentificationError),
    /// A measurement vector has the wrong length.
    #[error("`{what}` has {got} values, the building has {want} zones")]
    Shape {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The zone count.
        want: usize,
    },
    /// An input vector has the wrong length.
    #[error("the input in force has {got} values, the building needs {want} (T_cs and one T_zs per zone)")]
    InputShape {
        /// Its length.
        got: usize,
        /// n + 1.
        want: usize,
    },
    /// The MPC's input bounds and the trust region do not overlap.
    #[error("{what}: the MPC's bounds {bounds:?} °C and the identification's range {range:?} °C do not overlap")]
    TrustRegion {
        /// Which input.
        what: &'static str,
        /// The MPC's bounds.
        bounds: (f64, f64),
        /// The trust region.
        range: (f64, f64),
    },
    /// The RBC refused its input.
    #[error(transparent)]
    Rbc(#[from] crate::controller::RbcError),
    /// The settings name another map or zone form than the model given with them.
    #[error("the settings say form `{settings_form}` with zone `{settings_zone}`, the model is `{model_form}` with `{model_zone}`")]
    ModelMismatch {
        /// `AdaptiveSettings::form`.
        settings_form: MapForm,
        /// `AdaptiveSettings::zone`.
        settings_zone: ZoneForm,
        /// The model's map form.
        model_form: MapForm,
        /// The model's zone form.
        model_zone: ZoneForm,
    },
    /// The settings name another cooling-network input than the model given with them.
    #[error("the settings say cooling input `{settings}`, the model has `{model}`")]
    CoolingInputMismatch {
        /// `AdaptiveSettings::cooling_input`.
        settings: CoolingInput,
        /// The model's.
        model: CoolingInput,
    },
    /// The settings and the model disagree on a network setting of the spec.
    #[error("the settings say {field} = {settings}, the model has {model}")]
    SpecMismatch {
        /// The field, as named in `AdaptiveSettings` and `LearnedModelSpec`.
        field: &'static str,
        /// The settings' value.
        settings: String,
        /// The model's.
        model: String,
    },
    /// The model's cooling input is the MPC's planning input, which measured setpoints
    /// are not (identify with `capped-setpoint`).
    #[error("cooling input `{0}` is the MPC's planning input, not one to identify with: use capped-setpoint")]
    PlanningInput(CoolingInput),
    /// The control phase's parameter weights cannot work with the estimator's settings.
    #[error("adaptive settings: control_pp: {0}")]
    ControlPp(crate::mhe::SettingsError),
    /// A setting is out of its range.
    #[error("adaptive settings: {field} = {value}: {reason}")]
    Setting {
        /// The field of `AdaptiveSettings`.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The state file could not be read or written.
    #[error("adaptive state {path}: {message}")]
    State {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// The offline start: fit the parameters to a historical log before the first sample
/// (module `identification::history`).
#[derive(Debug, Clone)]
pub struct OfflineStart {
    /// Historical BMS samples.
    pub log: BmsLog,
    /// Replays of the log through the MHE.
    pub passes: usize,
}

fn spec_mismatch(
    field: &'static str,
    settings: impl std::fmt::Display,
    model: impl std::fmt::Display,
) -> AdaptiveError {
    AdaptiveError::SpecMismatch {
        field,
        settings: settings.to_string(),
        model: model.to_string(),
    }
}

/// MHE + economic MPC on the learned model, one call per sample. A clone continues
/// exactly like the original.
#[derive(Clone)]
pub struct AdaptiveController {
    model: LearnedModel,
    settings: AdaptiveSettings,
    seed: u64,
    multisine: Option<Multisine>,
    input_range: InputRange,
    mhe: MovingHorizonEstimator,
    mpc: EconomicMpc,
    rbc: Rbc,
    samples: usize,
    u_prev: Option<Vec<f64>>,
    prediction_errors: PredictionErrors,
}

impl AdaptiveController {
    /// A controller for `building` whose parameters start random; `seed` draws them
    /// (docs/design.md §7) and the multisine's phases.
    pub fn new(
        building: &Building,
        settings: AdaptiveSettings,
        seed: u64,
    ) -> Result<Self, AdaptiveError> {
        let model = LearnedModel::new(settings.model_spec(building))?;
        let p0 = model.random_params(seed);
        Self::from_parts(model, settings, p0, seed)
    }

    /// As [`new`](Self::new), with the random parameters first fitted to `offline.log`;
    /// `disturbance(t_s)` gives the learned model's d = [T_amb, GHI, Q_occ (n)] at the log's
    /// times. Returns the fit's report too.
    pub fn with_offline_start(
        building: &Building,
        settings: AdaptiveSettings,
        seed: u64,
        offline: &OfflineStart,
        disturbance: &dyn Fn(f64) -> Vec<f64>,
    ) -> Result<(Self, OfflineFit), AdaptiveError> {
        let model = LearnedModel::new(settings.model_spec(building))?;
        let p0 = model.random_params(seed);
        let fit = offline_fit(
            &model,
            &settings.mhe,
            &p0,
            &offline.log,
            disturbance,
            offline.passes,
        )?;
        let ctl = Self::from_parts(model, settings, fit.params.clone(), seed)?;
        Ok((ctl, fit))
    }

    /// A controller whose parameters start at `p0` (an offline estimate, say); `seed`
    /// draws the multisine's phases. The settings' form and zone must be the model's (a
    /// saved state records them).
    pub fn from_parts(
        model: LearnedModel,
        settings: AdaptiveSettings,
        p0: Vec<f64>,
        seed: u64,
    ) -> Result<Self, AdaptiveError> {
        let spec = model.spec();
        if (settings.form, settings.zone) != (spec.form, spec.zone) {
            return Err(AdaptiveError::ModelMismatch {
                settings_form: settings.form,
                settings_zone: settings.zone,
                model_form: spec.form,
                model_zone: spec.zone,
            });
        }
        if settings.cooling_input != spec.cooling_input {
            return Err(AdaptiveError::CoolingInputMismatch {
                settings: settings.cooling_input,
                model: spec.cooling_input,
            });
        }
        if settings.monotone_setpoints != spec.monotone_setpoints {
            return Err(spec_mismatch(
                "monotone_setpoints",
                settings.monotone_setpoints,
                spec.monotone_setpoints,
            ));
        }
        if settings.hidden != spec.hidden {
            return Err(spec_mismatch("hidden", settings.hidden, spec.hidden));
        }
        let mhe = MovingHorizonEstimator::new(model.clone(), settings.mhe.clone(), p0)?;
        let input_range = initial_range(&settings);
        Self::assemble(model, settings, seed, input_range, mhe, 0, None)
    }

    /// Builds the parts that follow from the settings; the MPC starts cold.
    fn assemble(
        model: LearnedModel,
        settings: AdaptiveSettings,
        seed: u64,
        input_range: InputRange,
        mhe: MovingHorizonEstimator,
        samples: usize,
        u_prev: Option<Vec<f64>>,
    ) -> Result<Self, AdaptiveError> {
        if model.spec().cooling_input == CoolingInput::EffectiveSetpoint {
            return Err(AdaptiveError::PlanningInput(model.spec().cooling_input));
        }
        let share = settings.control_pp_lead_share;
        if !(0.0..=1.0).contains(&share) {
            return Err(AdaptiveError::Setting {
                field: "control_pp_lead_share",
                value: share,
                reason: "must lie in [0, 1]",
            });
        }
        if settings.late_horizon == Some(0) {
            return Err(AdaptiveError::Setting {
                field: "late_horizon",
                value: 0.0,
                reason: "must be at least 1 sample",
            });
        }
        if let Some(pp) = settings.control_pp {
            settings
                .mhe
                .with_param_weights(pp)
                .map_err(AdaptiveError::ControlPp)?;
        }
        let n = model.n_zones();
        let multisine = match &settings.identification.excitation {
            Excitation::Multisine(s) => Some(Multisine::with_settings(n, seed, s.clone())?),
            Excitation::Rbc => None,
        };
        let mpc_settings = effective_mpc(&settings, &input_range, samples)?;
        let mpc = EconomicMpc::new(Arc::new(model.planning_model()), mpc_settings)?;
        Ok(Self {
            rbc: Rbc::new(RbcKind::Paper, n),
            model,
            settings,
            seed,
            multisine,
            input_range,
            mhe,
            mpc,
            samples,
            u_prev,
            prediction_errors: PredictionErrors::default(),
        })
    }

    /// The same controller with other MPC settings (a new MPC, cold, narrowed to the trust
    /// region): e.g. the experiment choosing LBMPC's tuning after identification.
    pub fn with_mpc_settings(mut self, mpc: MpcSettings) -> Result<Self, AdaptiveError> {
        self.settings.mpc = mpc;
        let settings = effective_mpc(&self.settings, &self.input_range, self.samples)?;
        self.mpc = EconomicMpc::new(Arc::new(self.model.planning_model()), settings)?;
        Ok(self)
    }

    /// The same controller narrowing its comfort band by `rule` (a new MPC, cold): the
    /// earned back-off plans with the MPC's own back-off at 0 and narrows the band per node
    /// instead, falling back to `comfort_backoff_k` where it knows too few errors.
    pub fn with_backoff(mut self, rule: BackoffRule) -> Result<Self, AdaptiveError> {
        if let BackoffRule::Earned(e) = &rule {
            e.validate().map_err(|reason| {
                AdaptiveError::Mpc(MpcError::Setting {
                    field: "backoff",
                    value: format!("{e:?}"),
                    reason,
                })
            })?;
        }
        self.settings.backoff = rule;
        let settings = effective_mpc(&self.settings, &self.input_range, self.samples)?;
        self.mpc = EconomicMpc::new(Arc::new(self.model.planning_model()), settings)?;
        Ok(self)
    }

    /// The same controller applying the highest cooling setpoint whenever its plan asks for
    /// the coil all but off: T_cs above the mixed air and the model's next T_sc within
    /// `margin_k` of it (`AdaptiveSettings::coil_off_margin_k`).
    pub fn with_coil_off_margin(mut self, margin_k: f64) -> Result<Self, AdaptiveError> {
        if !(margin_k.is_finite() && margin_k >= 0.0) {
            return Err(AdaptiveError::Mpc(MpcError::Setting {
                field: "coil_off_margin_k",
                value: format!("{margin_k}"),
                reason: "must be a finite number ≥ 0 K".into(),
            }));
        }
        self.settings.coil_off_margin_k = Some(margin_k);
        Ok(self)
    }

    /// The recent plans' prediction errors (what the earned back-off is made of).
    pub fn prediction_errors(&self) -> &PredictionErrors {
        &self.prediction_errors
    }

    /// The comfort band per node 0..=N that the MPC plans against with `forecast` now:
    /// the forecast's band narrowed on each side by the constant `comfort_backoff_k`, or
    /// under the earned back-off by each node's and side's own (node 0 is data and keeps
    /// the forecast's band).
    pub fn planned_comfort_c(&self, forecast: &MpcForecast) -> Vec<(f64, f64)> {
        let n = self.model.n_zones();
        let constant = self.settings.mpc.comfort_backoff_k;
        // One back-off per step whose errors are used (a capped rule shares a few among all
        // nodes; each costs a sort of the step's errors).
        let mut by_step: Vec<Option<(f64, f64)>> = vec![None; forecast.comfort_c.len()];
        forecast
            .comfort_c
            .iter()
            .enumerate()
            .map(|(l, &band)| {
                let (b_lo, b_hi) = match &self.settings.backoff {
                    _ if l == 0 => (0.0, 0.0),
                    BackoffRule::Constant => (constant, constant),
                    BackoffRule::Earned(rule) => {
                        *by_step[rule.step_for(l)].get_or_insert_with(|| {
                            self.prediction_errors.backoff_k(l, rule, n, constant)
                        })
                    }
                };
                narrow_band(band, b_lo, b_hi)
            })
            .collect()
    }

    /// The same controller taking over from setpoints `u` already in force (a service
    /// starting beside a running BMS): the MPC's first move penalty starts from them.
    pub fn with_input_in_force(mut self, u: Vec<f64>) -> Result<Self, AdaptiveError> {
        let want = self.model.n_zones() + 1;
        if u.len() != want {
            return Err(AdaptiveError::InputShape { got: u.len(), want });
        }
        self.u_prev = Some(u);
        Ok(self)
    }

    /// The current parameter estimate.
    pub fn params(&self) -> &[f64] {
        self.mhe.params()
    }

    /// The learned model.
    pub fn model(&self) -> &LearnedModel {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &AdaptiveSettings {
        &self.settings
    }

    /// The estimator's settings in force: `settings().mhe` with the parameter weights and
    /// window of the phase (`AdaptiveSettings::mhe_pp_at`, `mhe_horizon_at`) from the first
    /// sample of that phase on.
    pub fn mhe_settings(&self) -> &MheSettings {
        self.mhe.settings()
    }

    /// The MPC's settings in force (input bounds narrowed to the trust region once the MPC
    /// runs).
    pub fn mpc_settings(&self) -> &MpcSettings {
        self.mpc.settings()
    }

    /// The trust region so far.
    pub fn input_range(&self) -> &InputRange {
        &self.input_range
    }

    /// The warm start the next MPC step will begin from, if any (for instance files).
    pub fn next_mpc_warm_start(&self) -> Option<WarmStart> {
        self.mpc.next_warm_start()
    }

    /// How often each of the estimator's defences has acted so far.
    pub fn defence_counts(&self) -> &DefenceCounts {
        self.mhe.defence_counts()
    }

    /// Samples processed so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Whether the next sample is still an identification sample.
    pub fn identifying(&self) -> bool {
        self.samples < self.settings.identification.samples
    }

    /// The input applied over the last sample (or the one in force before the first).
    pub fn last_input(&self) -> Option<&[f64]> {
        self.u_prev.as_deref()
    }

    /// One sample: estimate, then excite (identification) or optimise; `forecast` holds the
    /// learned model's disturbances [T_amb, GHI, Q_occ (n)] at nodes 0..=N from now, the
    /// comfort band and T_sc^u per node (while identifying only node 0 is read).
    pub fn step(
        &mut self,
        sample: &BmsSample,
        forecast: &MpcForecast,
    ) -> Result<AdaptiveStep, AdaptiveError> {
        self.step_with(sample, forecast, IterationLimits::default())
    }

    /// As [`step`](Self::step), with the solves' iteration limits forced by `limits`.
    pub fn step_with(
        &mut self,
        sample: &BmsSample,
        forecast: &MpcForecast,
        limits: IterationLimits,
    ) -> Result<AdaptiveStep, AdaptiveError> {
        let n = self.model.n_zones();
        for (what, got) in [
            ("t_zone_c", sample.t_zone_c.len()),
            ("t_sh_c", sample.t_sh_c.len()),
        ] {
            if got != n {
                return Err(AdaptiveError::Shape { what, got, want: n });
            }
        }
        let y = Measured::pack(&sample.t_zone_c, sample.t_sc_c, &sample.t_sh_c);
        let d0 = forecast.disturbances.first().ok_or(MpcError::Shape {
            what: "forecast.disturbances",
            got: 0,
            want: self.settings.mpc.horizon + 1,
        })?;
        let pp = self.settings.mhe_pp_at(self.samples);
        if pp != self.mhe.settings().pp {
            self.mhe.set_param_weights(pp)?;
        }
        let horizon = self.settings.mhe_horizon_at(self.samples);
        if horizon != self.mhe.settings().horizon {
            self.mhe.set_horizon(horizon)?;
        }
        let estimate =
            self.mhe
                .step_limited(&y, d0, self.u_prev.as_deref(), limits.mhe_max_iter)?;
        let identifying = self.identifying();
        let (u, mpc) = if identifying {
            (self.excite(sample)?, None)
        } else {
            if self.samples == self.settings.identification.samples {
                // The first MPC sample: the trust region is complete now.
                let settings = effective_mpc(&self.settings, &self.input_range, self.samples)?;
                if &settings != self.mpc.settings() {
                    self.mpc.set_settings(settings)?;
                }
            }
            let u_prev = self.u_prev.clone().unwrap_or_else(|| self.rest_input());
            // The capped input plans in the effective setpoint smin(T_cs, T_mix) (§8.1).
            let t_mix0 = self.model.t_mix_c(&estimate.xc[..n], d0[0]);
            let capped = self.model.spec().cooling_input == CoolingInput::CappedSetpoint;
            let mut u_prev = u_prev;
            if capped {
                u_prev[0] = capped_setpoint_c(u_prev[0], t_mix0);
            }
            // Under the earned back-off the MPC's own is 0 and the band comes narrowed.
            let earned = match &self.settings.backoff {
                BackoffRule::Earned(_) => Some(MpcForecast {
                    comfort_c: self.planned_comfort_c(forecast),
                    ..forecast.clone()
                }),
                BackoffRule::Constant => None,
            };
            let step = self.mpc.step_limited(
                &MpcInput {
                    xc: &estimate.xc,
                    xd: &estimate.xd,
                    params: &estimate.params,
                    u_prev: &u_prev,
                    forecast: earned.as_ref().unwrap_or(forecast),
                },
                limits.mpc_max_iter,
            )?;
            let u = match &step.u {
                Some(u) => {
                    let mut u = u.clone();
                    let bounds = self.mpc.settings().t_cs_bounds_c;
                    u[0] = match (capped, self.settings.coil_off_margin_k) {
                        (true, _) => setpoint_for_capped_c(u[0], t_mix0, bounds),
                        (false, None) => u[0],
                        (false, Some(m)) => {
                            let t_sc_next = self.next_t_sc_c(&estimate, &u, d0);
                            coil_off_setpoint_c(u[0], t_mix0, t_sc_next, m, bounds)
                        }
                    };
                    u
                }
                None => self.rbc_input(sample)?,
            };
            (u, Some((step, u_prev)))
        };
        let (mpc, mpc_u_prev) = match mpc {
            Some((step, u_prev)) => (Some(step), Some(u_prev)),
            None => (None, None),
        };
        // Only the earned back-off reads the errors: with the constant they would only grow
        // the saved state (up to N × 288 × n numbers).
        if let BackoffRule::Earned(rule) = &self.settings.backoff {
            let plan = mpc
                .as_ref()
                .filter(|s| s.source == InputSource::Optimal)
                .map(|s| s.predicted_zones_c.as_slice());
            self.prediction_errors.record(
                &sample.t_zone_c,
                plan,
                self.settings.mpc.horizon,
                rule.window_samples,
            );
        }
        self.samples += 1;
        self.u_prev = Some(u.clone());
        Ok(AdaptiveStep {
            u,
            identifying,
            source: mpc.as_ref().map(|s| s.source),
            rbc_fallback: mpc.as_ref().is_some_and(|s| s.u.is_none()),
            estimate,
            mpc,
            mpc_u_prev,
        })
    }

    /// The model's T_sc,k+1 under input `u` from the estimate (the discrete map is explicit in
    /// sample-k quantities).
    fn next_t_sc_c(&self, estimate: &MheEstimate, u: &[f64], d0: &[f64]) -> f64 {
        let z: Vec<f64> = [&estimate.xc[..], &estimate.xd, u, &estimate.params].concat();
        let mut y = vec![0.0; self.model.n_zones() + 1];
        crate::model::SmoothMap::eval(&self.model.discrete(), &z, d0, &mut y);
        y[0]
    }

    /// The excitation's input at this sample; the RBC's also widens the trust region.
    fn excite(&mut self, sample: &BmsSample) -> Result<Vec<f64>, AdaptiveError> {
        match &self.multisine {
            Some(m) => Ok(m.input(sample.t_s)),
            None => {
                let u = self.rbc_input(sample)?;
                self.input_range.cover(&u);
                Ok(u)
            }
        }
    }

    /// The paper's RBC on the measured zones and the band in force.
    fn rbc_input(&mut self, sample: &BmsSample) -> Result<Vec<f64>, AdaptiveError> {
        let n = self.model.n_zones();
        Ok(self.rbc.decide(&RbcObservation {
            t_s: sample.t_s,
            t_zone_c: &sample.t_zone_c,
            t_heat_c: &vec![sample.comfort_c.0; n],
            t_cool_c: &vec![sample.comfort_c.1; n],
            occupied: sample.occupied,
        })?)
    }

    /// Coil at its setback, reheat closed: the input assumed before the first sample.
    fn rest_input(&self) -> Vec<f64> {
        PaperRbcConfig::default().rest_input(self.model.n_zones())
    }

    /// The whole state, for `save` or a database.
    pub fn state(&self) -> AdaptiveState {
        AdaptiveState {
            schema: ADAPTIVE_STATE_SCHEMA.to_string(),
            provenance: crate::Provenance::current(),
            spec: self.model.spec().clone(),
            settings: self.settings.clone(),
            seed: self.seed,
            input_range: self.input_range,
            mhe: self.mhe.snapshot(),
            mpc: self.mpc.snapshot(),
            samples: self.samples,
            u_prev: self.u_prev.clone(),
            rbc: self.rbc.clone(),
            prediction_errors: self.prediction_errors.clone(),
        }
    }

    /// A controller that continues from `state` exactly as the one that saved it.
    pub fn from_state(state: AdaptiveState) -> Result<Self, AdaptiveError> {
        let model = LearnedModel::new(state.spec)?;
        let rbc_zones = crate::controller::RuleBasedController::n_zones(&state.rbc);
        if rbc_zones != model.n_zones() {
            return Err(AdaptiveError::Shape {
                what: "rbc",
                got: rbc_zones,
                want: model.n_zones(),
            });
        }
        let mhe =
            MovingHorizonEstimator::restore(model.clone(), state.settings.mhe.clone(), state.mhe)?;
        let mut ctl = Self::assemble(
            model,
            state.settings,
            state.seed,
            state.input_range,
            mhe,
            state.samples,
            state.u_prev,
        )?;
        ctl.mpc.restore(state.mpc);
        ctl.rbc = state.rbc;
        ctl.prediction_errors = state.prediction_errors;
        Ok(ctl)
    }
}

/// The cooling setpoint to apply for a plan's `t_cs_c` with mixed air `t_mix_c`, under which
/// the model's next T_sc is `t_sc_next_c`: the highest of `bounds_c` when the plan asks for
/// the coil all but off (T_cs ≥ T_mix and T_sc,k+1 within `margin_k` of T_mix; the plant's
/// coil loop closes its valve only well above its entering air, docs/design.md §8.1), else
/// the plan's.
pub fn coil_off_setpoint_c(
    t_cs_c: f64,
    t_mix_c: f64,
    t_sc_next_c: f64,
    margin_k: f64,
    bounds_c: (f64, f64),
) -> f64 {
    if t_cs_c >= t_mix_c && t_mix_c - t_sc_next_c <= margin_k {
        bounds_c.1
    } else {
        t_cs_c
    }
}

/// The trust region before the first sample: a multisine's clipping range, or (the RBC)
/// nothing yet.
fn initial_range(settings: &AdaptiveSettings) -> InputRange {
    match &settings.identification.excitation {
        Excitation::Multisine(s) => InputRange::of_multisine(s),
        Excitation::Rbc => InputRange::nothing(),
    }
}

/// The MPC settings in force after `samples` samples: narrowed to the trust region, except
/// while an RBC identification has not finished covering it (and with no RBC samples at
/// all, where there is none).
fn effective_mpc(
    settings: &AdaptiveSettings,
    range: &InputRange,
    samples: usize,
) -> Result<MpcSettings, AdaptiveError> {
    let id = &settings.identification;
    let mut mpc = match id.excitation {
        Excitation::Rbc if id.samples == 0 || samples < id.samples => settings.mpc.clone(),
        _ => range.narrow(&settings.mpc)?,
    };
    if matches!(settings.backoff, BackoffRule::Earned(_)) {
        // The controller narrows the band per node itself (`planned_comfort_c`).
        mpc.comfort_backoff_k = 0.0;
    }
    Ok(mpc)
}
