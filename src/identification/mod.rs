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
mod scorer;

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
pub use plant::{BuildingPlant, IdentificationPlant, LearnedPlant, StateSample};
pub use reference::reference_params;
pub use scorer::{IdentificationScorer, ScoredSample};

use crate::building::BuildingError;
use crate::excitation::Multisine;
use crate::mhe::{GroupValues, MheError, MovingHorizonEstimator};
use crate::model::learned::SimulationError;
use crate::model::MapForm;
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
    /// From sample k on, the MHE's parameter weights become these (the adaptive
    /// controller's `control_pp` from `control_pp_from()`, docs/design.md §7.5); `None`:
    /// the estimator's own throughout.
    pub late_pp: Option<(usize, GroupValues)>,
    /// From sample k on, the MHE's window becomes M intervals (`(k, M)`; the adaptive
    /// controller's `late_horizon` from `control_pp_from()`, docs/design.md §7.1); `None`:
    /// the estimator's own throughout.
    pub late_horizon: Option<(usize, usize)>,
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
            late_pp: None,
            late_horizon: None,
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
    /// MHE estimate of the measured states at k (the layout of `measured`).
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub estimate: Vec<f64>,
    /// MHE estimate of the unmeasured mass temperatures at k, °C (two-node zone; empty
    /// for the one-node zone).
    #[serde(default, deserialize_with = "crate::nan_as_null::vec")]
    pub estimate_mass_c: Vec<f64>,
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

/// One day of prediction starts, scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DayScore {
    /// Day of the run, 0 for the first.
    pub day: usize,
    /// Prediction starts scored that day.
    pub starts: usize,
    /// Median zones-and-T_sc RMSE over them, K (a start whose prediction left the finite
    /// numbers counts as infinite).
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub median_rmse_k: f64,
    /// Share of them under the convergence threshold.
    pub share_below_threshold: f64,
}

/// Per day, the median RMSE and the share under `threshold_k` of `rmse` (one per start,
/// `starts_per_day` to a day); NaN counts as above any threshold.
pub fn daily_scores(rmse: &[f64], starts_per_day: usize, threshold_k: f64) -> Vec<DayScore> {
    rmse.chunks(starts_per_day.max(1))
        .enumerate()
        .map(|(day, c)| DayScore {
            day,
            starts: c.len(),
            median_rmse_k: median(c),
            share_below_threshold: c.iter().filter(|&&r| r < threshold_k).count() as f64
                / c.len() as f64,
        })
        .collect()
}

/// Median with NaN as +∞ (NaN for an empty slice).
fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s: Vec<f64> = v
        .iter()
        .map(|&x| if x.is_nan() { f64::INFINITY } else { x })
        .collect();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

/// Median RMSE of the starts in each hour of the day, from each start's time of day in s.
pub fn rmse_by_hour(rmse: &[f64], start_time_of_day_s: impl Fn(usize) -> f64) -> Vec<f64> {
    let mut hours: Vec<Vec<f64>> = vec![Vec::new(); 24];
    for (k, &r) in rmse.iter().enumerate() {
        let h = (start_time_of_day_s(k).rem_euclid(86_400.0) / 3600.0) as usize;
        hours[h.min(23)].push(r);
    }
    hours.iter().map(|h| median(h)).collect()
}

/// The serialisable summary of a run (the runner puts it under `identification`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentificationReport {
    /// Model form identified.
    pub form: MapForm,
    /// Zone form identified (absent in reports written before it: one-node).
    #[serde(default)]
    pub zone: crate::model::ZoneForm,
    /// The cooling network's setpoint input (absent in older reports: the setpoint).
    #[serde(default)]
    pub cooling_input: crate::model::CoolingInput,
    /// Whether the networks were kept monotone in their setpoints (absent in older
    /// reports: no).
    #[serde(default)]
    pub monotone_setpoints: bool,
    /// Hidden neurons per network (absent in older reports: 3).
    #[serde(default = "crate::model::learned::default_hidden")]
    pub hidden: usize,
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
    /// Per day of prediction starts (every start scored): the median 4-hour RMSE of the
    /// zones and T_sc, and the share of starts under the convergence threshold. Absent in
    /// reports written before it.
    #[serde(default)]
    pub daily: Vec<DayScore>,
    /// Median zones-and-T_sc RMSE of the starts in each hour of the day (24 entries, local
    /// standard time; NaN, serialised as null, where an hour has no start).
    #[serde(default, deserialize_with = "crate::nan_as_null::vec")]
    pub rmse_by_hour_k: Vec<f64>,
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

/// Runs the MHE on `plant` under `excitation` for `config.samples` samples and scores it
/// (the standalone study; the experiment runs its identification in its closed loop and
/// feeds the same [`IdentificationScorer`]).
pub fn run_identification(
    plant: &mut dyn IdentificationPlant,
    excitation: &Multisine,
    mhe: &mut MovingHorizonEstimator,
    config: &IdentificationConfig,
) -> Result<IdentificationRun, IdentificationError> {
    if !(0.0..=1.0).contains(&config.missing_fraction) {
        return Err(IdentificationError::Config {
            field: "missing_fraction",
            value: config.missing_fraction,
            reason: "must lie in [0, 1]",
        });
    }
    let mut scorer = IdentificationScorer::new(mhe.model(), mhe.settings().dt_s, config)?;
    let mut mask_rng = ChaCha8Rng::seed_from_u64(config.missing_seed);
    let mut sample = plant.measure()?;
    let mut u_prev: Option<Vec<f64>> = None;
    for k in 0..config.samples {
        if let Some((from, pp)) = config.late_pp {
            if k == from {
                mhe.set_param_weights(pp)?;
            }
        }
        if let Some((from, horizon)) = config.late_horizon {
            if k == from {
                mhe.set_horizon(horizon)?;
            }
        }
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
        let est = mhe.step(&y, &d, u_prev.as_deref())?;
        let u = excitation.input(t_s);
        scorer.push(ScoredSample {
            t_s,
            measured: &y,
            exact: &sample.exact,
            estimate: &est,
            input: &u,
            disturbance: &d,
        });
        sample = plant.advance(&u)?;
        u_prev = Some(u);
    }
    Ok(scorer.finish(mhe.params().to_vec()))
}
