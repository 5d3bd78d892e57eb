//! Metrics of an identification run (docs/design.md §10): open-loop prediction residuals from
//! every prediction start, the convergence step, and MHE solve statistics.

use serde::{Deserialize, Serialize};

use crate::model::LearnedModel;

/// RK4 steps per sample of the open-loop predictions (30 s steps at Δt = 300 s).
pub const PREDICTION_SUBSTEPS: usize = 10;

/// The open-loop prediction from one start k against the noise-free plant.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionRecord {
    /// Start sample k.
    pub start: usize,
    /// Residuals predicted − exact at k + 1..k + H, each [T_z (n), T_sc, T_sh (n)]; NaN
    /// when the prediction left the finite numbers.
    pub residuals: Vec<Vec<f64>>,
    /// RMSE over the horizon of the zones and T_sc together (the convergence criterion).
    pub rmse_zones_t_sc_k: f64,
    /// RMSE of the zone temperatures.
    pub rmse_zones_k: f64,
    /// RMSE of T_sc.
    pub rmse_t_sc_k: f64,
    /// RMSE of the reheat supply temperatures (reported apart).
    pub rmse_t_sh_k: f64,
}

/// Predicts H = `inputs.len()` samples from the state x0 (the model's layout) with `params`,
/// the applied inputs and the measured disturbances, and compares the measured part
/// [T_z, T_sc, T_sh] with `exact` (H rows).
#[allow(clippy::too_many_arguments)]
pub fn prediction_record(
    model: &LearnedModel,
    start: usize,
    params: &[f64],
    x0: &[f64],
    inputs: &[Vec<f64>],
    dists: &[Vec<f64>],
    exact: &[Vec<f64>],
    dt_s: f64,
) -> PredictionRecord {
    let n = model.n_zones();
    let (xs, ys) = (model.states(), model.measured());
    let h = inputs.len();
    let residuals: Vec<Vec<f64>> = match model.simulate(
        params,
        &x0[xs.continuous()],
        &x0[xs.discrete()],
        inputs,
        dists,
        dt_s,
        PREDICTION_SUBSTEPS,
    ) {
        Ok(traj) => (1..=h)
            .map(|l| {
                let mut x = traj.xc[l].clone();
                x.extend_from_slice(&traj.xd[l]);
                ys.of_state(&x)
                    .iter()
                    .zip(&exact[l - 1])
                    .map(|(p, e)| p - e)
                    .collect()
            })
            .collect(),
        Err(_) => vec![vec![f64::NAN; 2 * n + 1]; h],
    };
    let rmse = |range: std::ops::Range<usize>| {
        let mut s = 0.0;
        let mut c = 0usize;
        for r in &residuals {
            for v in &r[range.clone()] {
                s += v * v;
                c += 1;
            }
        }
        (s / c.max(1) as f64).sqrt()
    };
    PredictionRecord {
        start,
        rmse_zones_t_sc_k: rmse(0..n + 1),
        rmse_zones_k: rmse(0..n),
        rmse_t_sc_k: rmse(n..n + 1),
        rmse_t_sh_k: rmse(n + 1..2 * n + 1),
        residuals,
    }
}

/// The first start k from which `rmse[k..k + window]` all lie below `threshold` (NaN counts
/// as above); `None` if no such run of `window` starts exists.
pub fn convergence_step(rmse: &[f64], threshold: f64, window: usize) -> Option<usize> {
    let window = window.max(1);
    let mut run = 0usize;
    for (k, &r) in rmse.iter().enumerate() {
        if r < threshold {
            run += 1;
            if run == window {
                return Some(k + 1 - window);
            }
        } else {
            run = 0;
        }
    }
    None
}

/// 4-hour (H-step) prediction RMSE over a set of prediction starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRmse {
    /// RMSE of the zones and T_sc together over all starts and steps, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub mean: f64,
    /// The same per horizon step 1..H, K (H values).
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub by_horizon: Vec<f64>,
    /// Zones only, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub zones: f64,
    /// T_sc only, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub t_sc: f64,
    /// Reheat supplies T_sh, K.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub t_sh: f64,
    /// First prediction start included.
    pub from_start: usize,
    /// Number of starts included (starts whose prediction failed are left out).
    pub starts: usize,
    /// Starts left out because the prediction was not finite.
    pub failed_starts: usize,
    /// Starts left out because the open-loop prediction diverged (a residual above
    /// `DIVERGED_K`): one such start would otherwise dominate every mean.
    #[serde(default)]
    pub diverged_starts: usize,
}

/// A 48-step prediction with a residual larger than this has gone unstable, K.
pub const DIVERGED_K: f64 = 50.0;

/// Mean and standard deviation of one output's residuals per horizon step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputResiduals {
    /// Output name, e.g. `T_z[2]`, `T_sc`, `T_sh[0]`.
    pub name: String,
    /// Mean residual (predicted − exact) per horizon step, K.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub mean: Vec<f64>,
    /// Standard deviation per horizon step, K.
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub std: Vec<f64>,
}

/// Residual statistics over the records with `start >= from`.
pub fn residual_stats(
    records: &[PredictionRecord],
    from: usize,
    n_zones: usize,
    horizon: usize,
) -> (PredictionRmse, Vec<OutputResiduals>) {
    let n_x = 2 * n_zones + 1;
    let finite: Vec<&PredictionRecord> = records
        .iter()
        .filter(|r| r.start >= from && r.residuals.iter().flatten().all(|v| v.is_finite()))
        .collect();
    let failed = records
        .iter()
        .filter(|r| r.start >= from)
        .count()
        .saturating_sub(finite.len());
    let used: Vec<&PredictionRecord> = finite
        .iter()
        .copied()
        .filter(|r| r.residuals.iter().flatten().all(|v| v.abs() <= DIVERGED_K))
        .collect();
    let diverged = finite.len() - used.len();
    // No usable start: every statistic is NaN (null in JSON), never a perfect-looking 0.
    let count = if used.is_empty() {
        f64::NAN
    } else {
        used.len() as f64
    };
    let mut sum = vec![vec![0.0; n_x]; horizon];
    let mut sum_sq = vec![vec![0.0; n_x]; horizon];
    for r in &used {
        for (h, row) in r.residuals.iter().enumerate() {
            for (s, &v) in row.iter().enumerate() {
                sum[h][s] += v;
                sum_sq[h][s] += v * v;
            }
        }
    }
    let ms = |range: std::ops::Range<usize>, hs: std::ops::Range<usize>| {
        let mut t = 0.0;
        let mut c = 0.0;
        for h in hs {
            for s in range.clone() {
                t += sum_sq[h][s];
                c += count;
            }
        }
        (t / c).sqrt()
    };
    let rmse = PredictionRmse {
        mean: ms(0..n_zones + 1, 0..horizon),
        by_horizon: (0..horizon).map(|h| ms(0..n_zones + 1, h..h + 1)).collect(),
        zones: ms(0..n_zones, 0..horizon),
        t_sc: ms(n_zones..n_zones + 1, 0..horizon),
        t_sh: ms(n_zones + 1..n_x, 0..horizon),
        from_start: from,
        starts: used.len(),
        failed_starts: failed,
        diverged_starts: diverged,
    };
    let outputs = (0..n_x)
        .map(|s| {
            let name = if s < n_zones {
                format!("T_z[{s}]")
            } else if s == n_zones {
                "T_sc".to_string()
            } else {
                format!("T_sh[{}]", s - n_zones - 1)
            };
            let mean: Vec<f64> = (0..horizon).map(|h| sum[h][s] / count).collect();
            // Rounding can leave a tiny negative variance; NaN (no usable start) stays
            // NaN, which `f64::max(0.0)` would turn into a perfect-looking 0.
            let std = (0..horizon)
                .map(|h| {
                    let var = sum_sq[h][s] / count - mean[h] * mean[h];
                    if var < 0.0 {
                        0.0
                    } else {
                        var.sqrt()
                    }
                })
                .collect();
            OutputResiduals { name, mean, std }
        })
        .collect();
    (rmse, outputs)
}

/// Spread (median, p95, max) of wall time and iterations over an identification's MHE
/// solves; one solve's figures are [`crate::nlp::SolveStats`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MheSolveSpread {
    /// Number of NLP solves.
    pub solves: usize,
    /// Solves whose result was not adopted (Ipopt failure).
    pub failures: usize,
    /// Median wall time per sample, ms.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub median_ms: f64,
    /// 95th percentile, ms.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub p95_ms: f64,
    /// Maximum, ms.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub max_ms: f64,
    /// Median Ipopt iterations.
    #[serde(deserialize_with = "crate::nan_as_null::f64")]
    pub iterations_median: f64,
    /// Maximum Ipopt iterations.
    pub iterations_max: usize,
}

/// Nearest-rank percentile of a sorted slice (q in [0, 1]).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// The spread of (wall time ms, iterations, adopted) per MHE solve.
pub fn mhe_solve_spread(solves: &[(f64, usize, bool)]) -> MheSolveSpread {
    let mut t: Vec<f64> = solves.iter().map(|s| s.0).collect();
    t.sort_by(f64::total_cmp);
    let mut it: Vec<f64> = solves.iter().map(|s| s.1 as f64).collect();
    it.sort_by(f64::total_cmp);
    MheSolveSpread {
        solves: solves.len(),
        failures: solves.iter().filter(|s| !s.2).count(),
        median_ms: percentile(&t, 0.5),
        p95_ms: percentile(&t, 0.95),
        max_ms: t.last().copied().unwrap_or(f64::NAN),
        iterations_median: percentile(&it, 0.5),
        iterations_max: solves.iter().map(|s| s.1).max().unwrap_or(0),
    }
}
