//! The identification experiment (docs/design.md §10): a plant under multisine excitation, the
//! MHE at every sample from random parameters, and the estimation metrics: per-sample
//! estimates and solve statistics, the 48-step open-loop prediction residuals from every
//! start, and the convergence step.
//!
//! The prediction from start k uses the MHE's state and parameters at k, the inputs applied
//! at k..k+H−1 and the measured disturbances, against the noise-free plant at k+1..k+H; it
//! is computed once sample k + H has happened, so the loop keeps H samples of history.

pub mod history;
mod metrics;
mod plant;
mod reference;

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use history::{
    offline_fit, zone_column, BmsLog, HistoryError, LogSample, OfflineFit, OfflinePass,
};
pub use metrics::{
    convergence_step, mhe_solve_spread, prediction_record, residual_stats, MheSolveSpread,
    OutputResiduals, PredictionRecord, PredictionRmse, DIVERGED_K, PREDICTION_SUBSTEPS,
};
pub(crate) use plant::states_of;
pub use plant::{BuildingPlant, IdentificationPlant, LearnedPlant, Site, StateSample};
pub use reference::reference_params;

use crate::building::BuildingError;
use crate::excitation::Multisine;
use crate::mhe::{MheError, MheEstimate, MovingHorizonEstimator};
use crate::model::learned::SimulationError;
use crate::model::{LearnedModel, MapForm};
use crate::plant::SimError;

/// Errors that stop an identification run.
#[derive(Debug, Error)]
pub enum IdentificationError {
    /// The estimator refused its data or could not be built.
    #[error(transparent)]
    Mhe(#[from] MheError),
    /// The plant simulator refused a call.
    #[error(transparent)]
    Plant(#[from] SimError),
    /// The building description is invalid.
    #[error(transparent)]
    Building(#[from] BuildingError),
    /// The learned-model plant could not be simulated.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// A vector has the wrong length.
    #[error("identification: `{what}` has length {got}, expected {want}")]
    Shape {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length required.
        want: usize,
    },
    /// The historical log of an offline start is unusable.
    #[error(transparent)]
    History(#[from] HistoryError),
    /// The identifier (e.g. the adaptive controller) failed.
    #[error("identifier: {0}")]
    Identifier(Box<dyn std::error::Error + Send + Sync>),
    /// A configuration value is unusable.
    #[error("identification config `{field}` = {value}: {reason}")]
    Config {
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

/// How long and how the loop runs and scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationConfig {
    /// Samples to run the MHE for.
    pub samples: usize,
    /// Prediction horizon H in samples (48 = 4 h).
    pub prediction_horizon: usize,
    /// Convergence threshold on the zones-and-T_sc RMSE, K (0.75 on the real plant).
    pub convergence_threshold_k: f64,
    /// Consecutive prediction starts that must stay below the threshold (144 = 12 h).
    pub convergence_window: usize,
    /// Fraction of measurements replaced by NaN (each value independently).
    pub missing_fraction: f64,
    /// Seed of the missing-measurement mask.
    pub missing_seed: u64,
    /// Keep the per-sample estimates, measurements and truths in the run.
    pub record_samples: bool,
}

impl Default for IdentificationConfig {
    fn default() -> Self {
        Self {
            samples: 4 * 288,
            prediction_horizon: 48,
            convergence_threshold_k: 0.75,
            convergence_window: 144,
            missing_fraction: 0.0,
            missing_seed: 0,
            record_samples: true,
        }
    }
}

/// One sample of an identification run: measured, true and estimated states (for the
/// estimation figure).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationSample {
    /// Sample index k.
    pub k: usize,
    /// Time, s.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub t_s: f64,
    /// Measured states (NaN where missing; serialised as null).
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub measured: Vec<f64>,
    /// Noise-free states.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub exact: Vec<f64>,
    /// MHE estimate of the states at k.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub estimate: Vec<f64>,
    /// Applied input u_k.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub input: Vec<f64>,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Wall time of the MHE step, ms.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub wall_ms: f64,
    /// Ipopt status (empty when nothing was solved).
    pub status: String,
    /// Whether the solve was adopted.
    pub accepted: bool,
}

/// 4-hour RMSEs of one prediction start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRmse {
    /// Start sample k.
    pub start: usize,
    /// Zones and T_sc together, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub zones_t_sc: f64,
    /// Zones only, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub zones: f64,
    /// T_sc only, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub t_sc: f64,
    /// Reheat supplies, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub t_sh: f64,
}

/// The serialisable summary of a run (the runner puts it under `identification`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationReport {
    /// Model form identified.
    pub form: MapForm,
    /// Samples run.
    pub samples: usize,
    /// Prediction horizon H.
    pub prediction_horizon: usize,
    /// Convergence threshold, K.
    pub convergence_threshold_k: f64,
    /// Window of the convergence criterion, prediction starts.
    pub convergence_window: usize,
    /// First prediction start after which the RMSE stays below the threshold for the
    /// window; `None` if it never did.
    pub convergence_step: Option<usize>,
    /// Prediction RMSE over the starts from the convergence step on (or, without
    /// convergence, over the last `convergence_window` starts).
    pub prediction_rmse_k: PredictionRmse,
    /// Residual mean and std per output and horizon step over the same starts.
    pub residuals: Vec<OutputResiduals>,
    /// 4-hour RMSE of every prediction start.
    pub rmse_by_start: Vec<StartRmse>,
    /// MHE solve statistics over all samples.
    pub mhe: MheSolveSpread,
    /// Final parameter estimate.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub final_params: Vec<f64>,
}

/// A full run: the report and, if recorded, every sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationRun {
    /// The summary.
    pub report: IdentificationReport,
    /// Per-sample records (empty unless `record_samples`).
    pub records: Vec<IdentificationSample>,
}

/// Runs the plant alone under the excitation for `samples` samples (no estimator), so the
/// thermal masses and PI loops are in a realistic state when identification starts.
pub fn warm_up(
    plant: &mut dyn IdentificationPlant,
    excitation: &Multisine,
    samples: usize,
) -> Result<(), IdentificationError> {
    for _ in 0..samples {
        let u = excitation.input(plant.time_s());
        plant.advance(&u)?;
    }
    Ok(())
}

/// What the loop keeps about a recent sample until its prediction can be scored.
struct Pending {
    estimate: Vec<f64>,
    params: Vec<f64>,
    input: Vec<f64>,
    dist: Vec<f64>,
}

/// What an identification run drives each sample: an estimator and the input it applies
/// until the next sample (the standalone study's MHE under a multisine, or the adaptive
/// controller in its identification phase).
pub trait Identifier {
    /// The model whose predictions are scored.
    fn model(&self) -> &LearnedModel;
    /// Sample time, s.
    fn dt_s(&self) -> f64;
    /// The current parameter estimate.
    fn params(&self) -> &[f64];
    /// The sample at `t_s`: estimates from `y` = [T_z (n), T_sc, T_sh (n)] (NaN where
    /// missing) and `d` = [T_amb, GHI, Q_occ (n)]; returns the estimate and the input.
    fn identify(
        &mut self,
        t_s: f64,
        y: &[f64],
        d: &[f64],
    ) -> Result<(MheEstimate, Vec<f64>), IdentificationError>;
}

/// The standalone study's identifier: the MHE, with the multisine as the input.
struct ExcitedMhe<'a> {
    mhe: &'a mut MovingHorizonEstimator,
    excitation: &'a Multisine,
    u_prev: Option<Vec<f64>>,
}

impl Identifier for ExcitedMhe<'_> {
    fn model(&self) -> &LearnedModel {
        self.mhe.model()
    }
    fn dt_s(&self) -> f64 {
        self.mhe.settings().dt_s
    }
    fn params(&self) -> &[f64] {
        self.mhe.params()
    }
    fn identify(
        &mut self,
        t_s: f64,
        y: &[f64],
        d: &[f64],
    ) -> Result<(MheEstimate, Vec<f64>), IdentificationError> {
        let est = self.mhe.step(y, d, self.u_prev.as_deref())?;
        let u = self.excitation.input(t_s);
        self.u_prev = Some(u.clone());
        Ok((est, u))
    }
}

/// Runs the MHE on `plant` under `excitation` for `config.samples` samples.
pub fn run_identification(
    plant: &mut dyn IdentificationPlant,
    excitation: &Multisine,
    mhe: &mut MovingHorizonEstimator,
    config: &IdentificationConfig,
) -> Result<IdentificationRun, IdentificationError> {
    let mut identifier = ExcitedMhe {
        mhe,
        excitation,
        u_prev: None,
    };
    run_identification_with(plant, &mut identifier, config, &mut |_| {})
}

/// Runs `identifier` on `plant` for `config.samples` samples and scores it, calling
/// `on_sample(k)` after sample `k` is done (progress of a long run; it cannot change the
/// result).
pub fn run_identification_with(
    plant: &mut dyn IdentificationPlant,
    identifier: &mut dyn Identifier,
    config: &IdentificationConfig,
    on_sample: &mut dyn FnMut(usize),
) -> Result<IdentificationRun, IdentificationError> {
    if !(0.0..=1.0).contains(&config.missing_fraction) {
        return Err(IdentificationError::Config {
            field: "missing_fraction",
            value: config.missing_fraction,
            reason: "must lie in [0, 1]",
        });
    }
    if config.prediction_horizon == 0 {
        return Err(IdentificationError::Config {
            field: "prediction_horizon",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    let n = plant.n_zones();
    let dt_s = identifier.dt_s();
    let h = config.prediction_horizon;
    let model = identifier.model().clone();
    let mut mask_rng = ChaCha8Rng::seed_from_u64(config.missing_seed);
    let mut pending: VecDeque<Pending> = VecDeque::with_capacity(h + 1);
    let mut exact_hist: VecDeque<Vec<f64>> = VecDeque::with_capacity(h + 1);
    let mut predictions = Vec::new();
    let mut records = Vec::new();
    let mut solves = Vec::new();
    let mut sample = plant.measure()?;
    for k in 0..config.samples {
        let t_s = plant.time_s();
        let d = plant.model_disturbance(t_s);
        let mut y = sample.measured.clone();
        if config.missing_fraction > 0.0 {
            for v in &mut y {
                if mask_rng.random::<f64>() < config.missing_fraction {
                    *v = f64::NAN;
                }
            }
        }
        let (est, u) = identifier.identify(t_s, &y, &d)?;
        if est.status.is_some() {
            solves.push((
                est.wall_time.as_secs_f64() * 1e3,
                est.iterations,
                est.accepted,
            ));
        }
        if config.record_samples {
            records.push(IdentificationSample {
                k,
                t_s,
                measured: y,
                exact: sample.exact.clone(),
                estimate: est.state(),
                input: u.clone(),
                iterations: est.iterations,
                wall_ms: est.wall_time.as_secs_f64() * 1e3,
                status: est.status.map(|s| s.to_string()).unwrap_or_default(),
                accepted: est.accepted,
            });
        }
        // Score the prediction from k − H: its truths k − H + 1..k are now known.
        exact_hist.push_back(sample.exact.clone());
        if exact_hist.len() > h {
            exact_hist.pop_front();
        }
        if pending.len() == h {
            let first = pending.pop_front().expect("non-empty");
            let inputs: Vec<Vec<f64>> = std::iter::once(first.input.clone())
                .chain(pending.iter().map(|p| p.input.clone()))
                .collect();
            let dists: Vec<Vec<f64>> = std::iter::once(first.dist.clone())
                .chain(pending.iter().map(|p| p.dist.clone()))
                .collect();
            let exact: Vec<Vec<f64>> = exact_hist.iter().cloned().collect();
            predictions.push(prediction_record(
                &model,
                k - h,
                &first.params,
                &first.estimate,
                &inputs,
                &dists,
                &exact,
                dt_s,
            ));
        }
        pending.push_back(Pending {
            estimate: est.state(),
            params: est.params.clone(),
            input: u.clone(),
            dist: d,
        });
        sample = plant.advance(&u)?;
        on_sample(k);
    }
    let rmse: Vec<f64> = predictions.iter().map(|r| r.rmse_zones_t_sc_k).collect();
    let conv = convergence_step(
        &rmse,
        config.convergence_threshold_k,
        config.convergence_window,
    );
    let from = conv.unwrap_or_else(|| predictions.len().saturating_sub(config.convergence_window));
    let (prediction_rmse_k, residuals) = residual_stats(&predictions, from, n, h);
    let report = IdentificationReport {
        form: model.spec().form,
        samples: config.samples,
        prediction_horizon: h,
        convergence_threshold_k: config.convergence_threshold_k,
        convergence_window: config.convergence_window,
        convergence_step: conv,
        prediction_rmse_k,
        residuals,
        rmse_by_start: predictions
            .iter()
            .map(|r| StartRmse {
                start: r.start,
                zones_t_sc: r.rmse_zones_t_sc_k,
                zones: r.rmse_zones_k,
                t_sc: r.rmse_t_sc_k,
                t_sh: r.rmse_t_sh_k,
            })
            .collect(),
        mhe: mhe_solve_spread(&solves),
        final_params: identifier.params().to_vec(),
    };
    Ok(IdentificationRun { report, records })
}
