//! The offline start (the paper's remedy for slow convergence): before going online, fit
//! the learned model's parameters to historical building-management data, a CSV of BMS
//! samples, and start the online MHE from that fit instead of random parameters.
//!
//! The fit replays the log through the MHE (same model, weights and bounds as online) for
//! a few passes, each starting from the previous pass's parameters: a batch estimate over
//! the whole record assembled from the MHE's own windows, with nothing new to tune or to
//! differentiate. docs/design.md does not say how the offline estimate is to be made.
//!
//! The log is read by column name, so the experiment's own files are valid logs: a
//! controller's trajectory (`rbc.csv`: `t_zone_meas_c_<zone>`, `t_sc_meas_c`,
//! `t_sh_meas_c_<zone>`, `t_cs_set_c`, `t_zs_set_c_<zone>`) or an identification trace
//! (`identification.csv`: `t_zone_<zone>_meas_c`, `t_sc_meas_c`, `t_sh_<zone>_meas_c` and
//! the same setpoint columns). Only `t_s`, the measured states and the setpoints are read;
//! an empty or `NaN` measurement is a missing value. The disturbances (weather and
//! internal gains) come from the caller at each sample's time, as online.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::metrics::{mhe_solve_spread, prediction_record, MheSolveSpread};
use super::IdentificationError;
use crate::mhe::{MheSettings, MovingHorizonEstimator};
use crate::model::LearnedModel;

/// A zone name as it appears in CSV column names (anything but `[A-Za-z0-9_-]` → `_`).
pub fn zone_column(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// What is wrong with a BMS log.
#[derive(Debug, Error)]
pub enum HistoryError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The CSV structure is broken (ragged row, bad UTF-8).
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// What the CSV reader said.
        message: String,
    },
    /// A column the fit needs is absent.
    #[error("{}: no column {} in the header", path.display(), names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(" or "))]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The names it may have (trajectory style first, then identification-trace style).
        names: Vec<String>,
    },
    /// A field is not a usable number.
    #[error("{}: line {line}, column `{column}`: `{value}` {reason}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The field as written.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// Consecutive rows are not one sample time apart.
    #[error(
        "{}: line {line}: t_s = {t_s} is not {dt_s} s after the previous row's {prev_t_s} \
         (the log must be one gap-free run at the sample time)",
        path.display()
    )]
    Gap {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// This row's time.
        t_s: f64,
        /// The previous row's time.
        prev_t_s: f64,
        /// The sample time.
        dt_s: f64,
    },
    /// Too few rows to fit anything.
    #[error("{}: {rows} samples; the offline fit needs at least {need}", path.display())]
    TooShort {
        /// The file.
        path: PathBuf,
        /// Rows read.
        rows: usize,
        /// Rows needed.
        need: usize,
    },
}

/// One BMS sample: the measurement at `t_s` and the setpoints applied from then on.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSample {
    /// Time, s since 1 January 00:00 of the weather year.
    pub t_s: f64,
    /// Measured [T_z (n), T_sc, T_sh (n)], °C; NaN where missing.
    pub y: Vec<f64>,
    /// Setpoints u = [T_cs, T_zs (n)] applied over [t_s, t_s + Δt], °C.
    pub u: Vec<f64>,
}

/// A gap-free run of BMS samples at the sample time.
#[derive(Debug, Clone, PartialEq)]
pub struct BmsLog {
    /// Where it was read from.
    pub path: PathBuf,
    /// The samples, in time order.
    pub samples: Vec<LogSample>,
}

impl BmsLog {
    /// Reads `path` for the zones `zone_names` at sample time `dt_s`.
    pub fn read(path: &Path, zone_names: &[String], dt_s: f64) -> Result<Self, HistoryError> {
        let text = std::fs::read(path).map_err(|source| HistoryError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(path, &text, zone_names, dt_s)
    }

    /// Parses CSV `text` (the file's bytes; `path` names it in errors).
    pub fn parse(
        path: &Path,
        text: &[u8],
        zone_names: &[String],
        dt_s: f64,
    ) -> Result<Self, HistoryError> {
        let csv_err = |e: csv::Error| HistoryError::Csv {
            path: path.to_path_buf(),
            line: e.position().map_or(0, |p| p.line()),
            message: match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => format!("{len} fields, the header has {expected_len}"),
                _ => e.to_string(),
            },
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text);
        let header: Vec<String> = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        // A column under any of its names; errors then quote the name the file uses.
        let find = |names: Vec<String>| {
            header
                .iter()
                .position(|h| names.contains(h))
                .map(|i| (i, header[i].clone()))
                .ok_or(HistoryError::MissingColumn {
                    path: path.to_path_buf(),
                    names,
                })
        };
        let zones: Vec<String> = zone_names.iter().map(|z| zone_column(z)).collect();
        let t_col = find(vec!["t_s".into()])?;
        let mut y_cols = Vec::new();
        for z in &zones {
            y_cols.push(find(vec![
                format!("t_zone_meas_c_{z}"),
                format!("t_zone_{z}_meas_c"),
            ])?);
        }
        y_cols.push(find(vec!["t_sc_meas_c".into()])?);
        for z in &zones {
            y_cols.push(find(vec![
                format!("t_sh_meas_c_{z}"),
                format!("t_sh_{z}_meas_c"),
            ])?);
        }
        let mut u_cols = vec![find(vec!["t_cs_set_c".into()])?];
        for z in &zones {
            u_cols.push(find(vec![format!("t_zs_set_c_{z}")])?);
        }
        let mut samples: Vec<LogSample> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(csv_err)?;
            let line = record.position().map_or(0, |p| p.line());
            let field = |(i, name): &(usize, String), missing_ok: bool| {
                let raw = record.get(*i).unwrap_or("");
                let bad = |reason| HistoryError::Value {
                    path: path.to_path_buf(),
                    line,
                    column: name.clone(),
                    value: raw.to_string(),
                    reason,
                };
                if raw.is_empty() || raw.eq_ignore_ascii_case("nan") {
                    return if missing_ok {
                        Ok(f64::NAN)
                    } else {
                        Err(bad("is missing (only measurements may be)"))
                    };
                }
                match raw.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(_) => Err(bad("is not finite")),
                    Err(_) => Err(bad("is not a number")),
                }
            };
            let t_s = field(&t_col, false)?;
            let y = y_cols
                .iter()
                .map(|c| field(c, true))
                .collect::<Result<Vec<_>, _>>()?;
            let u = u_cols
                .iter()
                .map(|c| field(c, false))
                .collect::<Result<Vec<_>, _>>()?;
            if let Some(prev) = samples.last() {
                if ((t_s - prev.t_s) - dt_s).abs() > 1e-6 * dt_s {
                    return Err(HistoryError::Gap {
                        path: path.to_path_buf(),
                        line,
                        t_s,
                        prev_t_s: prev.t_s,
                        dt_s,
                    });
                }
            }
            samples.push(LogSample { t_s, y, u });
        }
        Ok(Self {
            path: path.to_path_buf(),
            samples,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether the log has no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

/// One replay of the log through the MHE.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OfflinePass {
    /// MHE solve statistics of the pass.
    pub mhe: MheSolveSpread,
    /// 4-hour open-loop prediction RMSE of zones and T_sc against the log's measurements,
    /// from the MHE's state estimates every hour, with the pass's final parameters, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub replay_rmse_k: f64,
}

/// The offline fit: the parameters the online MHE starts from, and how each pass went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OfflineFit {
    /// The log it was fitted on.
    pub log: PathBuf,
    /// Samples in the log.
    pub samples: usize,
    /// Replay RMSE with the starting parameters (the "before"), K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub initial_replay_rmse_k: f64,
    /// The passes, in order.
    pub passes: Vec<OfflinePass>,
    /// Wall time of the whole fit, s.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub wall_s: f64,
    /// The fitted parameters.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub params: Vec<f64>,
}

/// Samples between scored prediction starts in the replay RMSE (one hour at 5 min).
const REPLAY_STRIDE: usize = 12;
/// Prediction horizon of the replay RMSE (4 hours at 5 min).
const REPLAY_HORIZON: usize = 48;

/// Fits the parameters of `model` to `log` by `passes` replays through an MHE with
/// `settings`, from `p0`; `disturbance(t_s)` gives d = [T_amb, GHI, Q_occ (n)].
pub fn offline_fit(
    model: &LearnedModel,
    settings: &MheSettings,
    p0: &[f64],
    log: &BmsLog,
    disturbance: &dyn Fn(f64) -> Vec<f64>,
    passes: usize,
) -> Result<OfflineFit, IdentificationError> {
    let need = settings.horizon + REPLAY_HORIZON + 1;
    if log.len() < need {
        return Err(IdentificationError::History(HistoryError::TooShort {
            path: log.path.clone(),
            rows: log.len(),
            need,
        }));
    }
    if passes == 0 {
        return Err(IdentificationError::Config {
            field: "offline passes",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    let started = Instant::now();
    let dists: Vec<Vec<f64>> = log.samples.iter().map(|s| disturbance(s.t_s)).collect();
    let mut params = p0.to_vec();
    let ys = model.measured();
    let mut estimates: Vec<Vec<f64>> = log
        .samples
        .iter()
        .map(|s| ys.state_from(&s.y, None))
        .collect();
    let initial_replay_rmse_k = replay_rmse(model, &params, log, &estimates, &dists, settings);
    let mut out = Vec::with_capacity(passes);
    for _ in 0..passes {
        let mut mhe = MovingHorizonEstimator::new(model.clone(), settings.clone(), params)?;
        let mut solves = Vec::with_capacity(log.len());
        let mut u_prev: Option<&[f64]> = None;
        for (k, s) in log.samples.iter().enumerate() {
            let est = mhe.step(&s.y, &dists[k], u_prev)?;
            if est.status.is_some() {
                solves.push((
                    est.wall_time.as_secs_f64() * 1e3,
                    est.iterations,
                    est.accepted,
                ));
            }
            estimates[k] = est.state();
            u_prev = Some(&s.u);
        }
        params = mhe.params().to_vec();
        out.push(OfflinePass {
            mhe: mhe_solve_spread(&solves),
            replay_rmse_k: replay_rmse(model, &params, log, &estimates, &dists, settings),
        });
    }
    Ok(OfflineFit {
        log: log.path.clone(),
        samples: log.len(),
        initial_replay_rmse_k,
        passes: out,
        wall_s: started.elapsed().as_secs_f64(),
        params,
    })
}

/// RMSE of zones and T_sc over 4-hour predictions from every hour's state estimate,
/// against the measurements (missing ones skipped); residuals are capped at
/// [`super::DIVERGED_K`], and a prediction that left the finite numbers counts as that.
fn replay_rmse(
    model: &LearnedModel,
    params: &[f64],
    log: &BmsLog,
    estimates: &[Vec<f64>],
    dists: &[Vec<f64>],
    settings: &MheSettings,
) -> f64 {
    let n = model.n_zones();
    let (mut sum, mut count) = (0.0, 0usize);
    let last_start = log.len() - REPLAY_HORIZON - 1;
    for k in (settings.horizon..=last_start).step_by(REPLAY_STRIDE) {
        let x0 = &estimates[k];
        if x0.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let span = k..k + REPLAY_HORIZON;
        let inputs: Vec<Vec<f64>> = span.clone().map(|j| log.samples[j].u.clone()).collect();
        let ds: Vec<Vec<f64>> = span.map(|j| dists[j].clone()).collect();
        let measured: Vec<Vec<f64>> = (k + 1..=k + REPLAY_HORIZON)
            .map(|j| log.samples[j].y.clone())
            .collect();
        let rec = prediction_record(model, k, params, x0, &inputs, &ds, &measured, settings.dt_s);
        let diverged = rec.residuals.iter().flatten().all(|v| v.is_nan());
        for r in &rec.residuals {
            for v in &r[..n + 1] {
                if diverged {
                    sum += super::DIVERGED_K * super::DIVERGED_K;
                    count += 1;
                } else if v.is_finite() {
                    sum += v.abs().min(super::DIVERGED_K).powi(2);
                    count += 1;
                }
            }
        }
    }
    (sum / count.max(1) as f64).sqrt()
}
