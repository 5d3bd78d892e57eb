//! The adaptive controller for embedding in a building-automation service (the paper's
//! Algorithm 1): call [`AdaptiveController::step`] once per sample with that sample's BMS
//! measurements and the forecast; it runs the MHE on the newest window (states and all
//! parameters), then the economic MPC on the freshly identified model, and returns the
//! setpoints to apply with what it did. It knows nothing of the simulator. Its whole state
//! can be saved to a file and resumed, so a restarted service loses nothing.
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

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::building::Building;
use crate::controller::{PaperRbcConfig, Rbc, RbcKind, RbcObservation, RuleBasedController};
use crate::mhe::{MheError, MheEstimate, MheSettings, MheSnapshot, MovingHorizonEstimator};
use crate::model::{LearnedModel, LearnedModelSpec, MapForm};
use crate::mpc::{
    EconomicMpc, InputSource, MpcError, MpcForecast, MpcInput, MpcSettings, MpcSnapshot, MpcStep,
};

/// Version tag of the saved state.
pub const ADAPTIVE_STATE_SCHEMA: &str = "lbmpc.adaptive-state/1";

/// Settings of the adaptive controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveSettings {
    /// The learned model's map form.
    pub form: MapForm,
    /// The estimator.
    pub mhe: MheSettings,
    /// The economic MPC (its input bounds act as the trust region of the identified model:
    /// keep them within the range the identification data covered).
    pub mpc: MpcSettings,
    /// Samples to run the estimator before the MPC takes over (identification); until then
    /// `step` applies the RBC's input. 0 starts the MPC at once.
    pub identification_samples: usize,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        Self {
            form: MapForm::Bounded,
            mhe: MheSettings::default(),
            mpc: MpcSettings::learned()
                .comfort_backoff(MpcSettings::LEARNED_COMFORT_BACKOFF_K)
                .t_cs_bounds(11.0, 24.0)
                .t_zs_bounds(14.0, 26.0),
            identification_samples: 0,
        }
    }
}

/// One sample of building-management data (NaN marks a missing value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BmsSample {
    /// Time, s (any origin; used for the RBC fallback's dwell).
    pub t_s: f64,
    /// Zone temperatures T_z,i, °C.
    pub t_zone_c: Vec<f64>,
    /// Cooling-coil supply temperature T_sc, °C.
    pub t_sc_c: f64,
    /// Reheat supply temperatures T_sh,i, °C.
    pub t_sh_c: Vec<f64>,
    /// Occupied hours (for the RBC fallback's supply setpoint).
    pub occupied: bool,
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveStep {
    /// Setpoints to apply over the next sample, [T_cs, T_zs,1..n], °C.
    pub u: Vec<f64>,
    /// Where `u` came from; `None` while identifying (RBC input).
    pub source: Option<InputSource>,
    /// True when the RBC's input was applied (identification, or no plan left).
    pub rbc_fallback: bool,
    /// The estimator's step: state, parameters, status, iterations, wall time.
    pub estimate: MheEstimate,
    /// The MPC's step, once the MPC runs.
    pub mpc: Option<MpcStep>,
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
    /// A measurement vector has the wrong length.
    #[error("BMS sample: `{what}` has {got} values, the building has {want} zones")]
    Shape {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The zone count.
        want: usize,
    },
    /// The RBC fallback refused its input.
    #[error(transparent)]
    Rbc(#[from] crate::controller::RbcError),
    /// The state file could not be read or written.
    #[error("adaptive state {path}: {message}")]
    State {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// The saved state: everything `step` carries from one sample to the next.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveState {
    /// Always `ADAPTIVE_STATE_SCHEMA`.
    pub schema: String,
    /// What wrote it.
    pub provenance: crate::Provenance,
    /// The learned model's structure.
    pub spec: LearnedModelSpec,
    /// The settings.
    pub settings: AdaptiveSettings,
    /// The estimator's state.
    pub mhe: MheSnapshot,
    /// The MPC's warm start and plan.
    pub mpc: MpcSnapshot,
    /// Samples processed.
    pub samples: usize,
    /// The input applied over the last sample.
    pub u_prev: Option<Vec<f64>>,
}

/// MHE + economic MPC on the learned model, one call per sample.
pub struct AdaptiveController {
    model: LearnedModel,
    settings: AdaptiveSettings,
    mhe: MovingHorizonEstimator,
    mpc: EconomicMpc,
    rbc: Rbc,
    samples: usize,
    u_prev: Option<Vec<f64>>,
}

impl AdaptiveController {
    /// A controller for `building` whose parameters start random (docs/design.md §7, `seed`).
    pub fn new(
        building: &Building,
        settings: AdaptiveSettings,
        seed: u64,
    ) -> Result<Self, AdaptiveError> {
        let model = LearnedModel::new(LearnedModelSpec::from_building(building, settings.form))?;
        let p0 = model.random_params(seed);
        Self::from_parts(model, settings, p0)
    }

    /// A controller whose parameters start at `p0` (an offline estimate, say).
    pub fn from_parts(
        model: LearnedModel,
        settings: AdaptiveSettings,
        p0: Vec<f64>,
    ) -> Result<Self, AdaptiveError> {
        let mhe = MovingHorizonEstimator::new(model.clone(), settings.mhe.clone(), p0)?;
        let mpc = EconomicMpc::new(Arc::new(model.clone()), settings.mpc.clone())?;
        Ok(Self {
            rbc: Rbc::new(RbcKind::Paper, model.n_zones()),
            model,
            settings,
            mhe,
            mpc,
            samples: 0,
            u_prev: None,
        })
    }

    /// The current parameter estimate.
    pub fn params(&self) -> &[f64] {
        self.mhe.params()
    }

    /// Samples processed so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// One sample: estimate, then (after identification) optimise; `forecast` holds the
    /// learned model's disturbances [T_amb, GHI, Q_occ (n)] at nodes 0..=N from now, the
    /// comfort band and T_sc^u per node.
    pub fn step(
        &mut self,
        sample: &BmsSample,
        forecast: &MpcForecast,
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
        let mut y = sample.t_zone_c.clone();
        y.push(sample.t_sc_c);
        y.extend_from_slice(&sample.t_sh_c);
        let d0 = forecast.disturbances.first().ok_or(MpcError::Shape {
            what: "forecast.disturbances",
            got: 0,
            want: self.settings.mpc.horizon + 1,
        })?;
        let estimate = self.mhe.step(&y, d0, self.u_prev.as_deref())?;
        let identifying = self.samples < self.settings.identification_samples;
        let (u, source, mpc) = if identifying {
            (None, None, None)
        } else {
            let u_prev = self.u_prev.clone().unwrap_or_else(|| self.rest_input());
            let step = self.mpc.step(&MpcInput {
                xc: &estimate.xc,
                xd: &estimate.xd,
                params: &estimate.params,
                u_prev: &u_prev,
                forecast,
            })?;
            (step.u.clone(), Some(step.source), Some(step))
        };
        let rbc_fallback = u.is_none();
        let u = match u {
            Some(u) => u,
            None => {
                let band = forecast.comfort_c.first().copied().unwrap_or((21.0, 24.0));
                self.rbc.decide(&RbcObservation {
                    t_s: sample.t_s,
                    t_zone_c: &sample.t_zone_c,
                    t_heat_c: &vec![band.0; n],
                    t_cool_c: &vec![band.1; n],
                    occupied: sample.occupied,
                })?
            }
        };
        self.samples += 1;
        self.u_prev = Some(u.clone());
        Ok(AdaptiveStep {
            u,
            source,
            rbc_fallback,
            estimate,
            mpc,
        })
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
            mhe: self.mhe.snapshot(),
            mpc: self.mpc.snapshot(),
            samples: self.samples,
            u_prev: self.u_prev.clone(),
        }
    }

    /// A controller that continues from `state` exactly as the one that saved it.
    pub fn from_state(state: AdaptiveState) -> Result<Self, AdaptiveError> {
        let model = LearnedModel::new(state.spec)?;
        let mhe =
            MovingHorizonEstimator::restore(model.clone(), state.settings.mhe.clone(), state.mhe)?;
        let mut mpc = EconomicMpc::new(Arc::new(model.clone()), state.settings.mpc.clone())?;
        mpc.restore(state.mpc);
        Ok(Self {
            rbc: Rbc::new(RbcKind::Paper, model.n_zones()),
            model,
            settings: state.settings,
            mhe,
            mpc,
            samples: state.samples,
            u_prev: state.u_prev,
        })
    }

    /// Writes the state as JSON (to a temporary file first, then renamed: a crash while
    /// writing never leaves a half-written state).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), AdaptiveError> {
        let path = path.as_ref();
        let err = |message: String| AdaptiveError::State {
            path: path.display().to_string(),
            message,
        };
        let json = serde_json::to_string(&self.state()).map_err(|e| err(e.to_string()))?;
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, json).map_err(|e| err(e.to_string()))?;
        std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
    }

    /// Resumes from a file written by `save`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, AdaptiveError> {
        let path = path.as_ref();
        let err = |message: String| AdaptiveError::State {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let state: AdaptiveState = serde_json::from_str(&text)
            .map_err(|e| err(format!("line {}, column {}: {e}", e.line(), e.column())))?;
        if state.schema != ADAPTIVE_STATE_SCHEMA {
            return Err(err(format!(
                "schema `{}`, this build reads `{ADAPTIVE_STATE_SCHEMA}`",
                state.schema
            )));
        }
        Self::from_state(state)
    }
}
