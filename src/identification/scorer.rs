//! Scoring an identification as it runs (docs/design.md §10): per-sample records, the MHE's
//! solve figures, and the H-step open-loop prediction from every start, scored against the
//! noise-free truth once sample k + H has happened. Any loop can feed it: the standalone
//! study's own loop over an [`IdentificationPlant`](super::IdentificationPlant), or the
//! experiment's closed loop over the plant simulator.

use std::collections::VecDeque;

use super::{
    convergence_step, mhe_solve_spread, prediction_record, residual_stats, IdentificationConfig,
    IdentificationError, IdentificationReport, IdentificationRun, IdentificationSample, StartRmse,
};
use crate::mhe::MheEstimate;
use crate::model::LearnedModel;

/// What the scorer keeps about a recent sample until its prediction can be scored.
struct Pending {
    estimate: Vec<f64>,
    params: Vec<f64>,
    input: Vec<f64>,
    dist: Vec<f64>,
}

/// One sample as an identification loop saw it.
#[derive(Debug, Clone, Copy)]
pub struct ScoredSample<'a> {
    /// Time t_k, s.
    pub t_s: f64,
    /// The measurement the estimator got (NaN where missing).
    pub measured: &'a [f64],
    /// The noise-free states at t_k.
    pub exact: &'a [f64],
    /// The estimate at k.
    pub estimate: &'a MheEstimate,
    /// The input applied over [t_k, t_k + Δt).
    pub input: &'a [f64],
    /// The model's disturbance data at t_k.
    pub disturbance: &'a [f64],
}

/// Accumulates an identification's records, solve figures and prediction scores.
pub struct IdentificationScorer {
    model: LearnedModel,
    dt_s: f64,
    config: IdentificationConfig,
    k: usize,
    /// Time of the first sample, s.
    t0_s: f64,
    pending: VecDeque<Pending>,
    exact_hist: VecDeque<Vec<f64>>,
    predictions: Vec<super::PredictionRecord>,
    records: Vec<IdentificationSample>,
    solves: Vec<(f64, usize, bool)>,
}

impl IdentificationScorer {
    /// A scorer for `model` at sample time `dt_s` with `config`'s horizon, threshold,
    /// window and recording.
    pub fn new(
        model: &LearnedModel,
        dt_s: f64,
        config: &IdentificationConfig,
    ) -> Result<Self, IdentificationError> {
        if config.prediction_horizon == 0 {
            return Err(IdentificationError::Config {
                field: "prediction_horizon",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        let h = config.prediction_horizon;
        Ok(Self {
            model: model.clone(),
            dt_s,
            config: config.clone(),
            k: 0,
            t0_s: 0.0,
            pending: VecDeque::with_capacity(h + 1),
            exact_hist: VecDeque::with_capacity(h + 1),
            predictions: Vec::new(),
            records: Vec::new(),
            solves: Vec::new(),
        })
    }

    /// Samples scored so far.
    pub fn samples(&self) -> usize {
        self.k
    }

    /// Sample k (the next one): records it and scores the prediction from k − H, whose
    /// truths k − H + 1..k are now known.
    pub fn push(&mut self, s: ScoredSample<'_>) {
        let (k, h) = (self.k, self.config.prediction_horizon);
        let est = s.estimate;
        let state = est.state();
        if k == 0 {
            self.t0_s = s.t_s;
        }
        if est.status.is_some() {
            self.solves.push((
                est.wall_time.as_secs_f64() * 1e3,
                est.iterations,
                est.accepted,
            ));
        }
        if self.config.record_samples {
            self.records.push(IdentificationSample {
                k,
                t_s: s.t_s,
                measured: s.measured.to_vec(),
                exact: s.exact.to_vec(),
                estimate: self.model.measured().of_state(&state),
                estimate_mass_c: state[self.model.states().t_m()].to_vec(),
                input: s.input.to_vec(),
                iterations: est.iterations,
                wall_ms: est.wall_time.as_secs_f64() * 1e3,
                status: est.status.map(|s| s.to_string()).unwrap_or_default(),
                accepted: est.accepted,
            });
        }
        self.exact_hist.push_back(s.exact.to_vec());
        if self.exact_hist.len() > h {
            self.exact_hist.pop_front();
        }
        if self.pending.len() == h {
            let first = self.pending.pop_front().expect("non-empty");
            let inputs: Vec<Vec<f64>> = std::iter::once(first.input.clone())
                .chain(self.pending.iter().map(|p| p.input.clone()))
                .collect();
            let dists: Vec<Vec<f64>> = std::iter::once(first.dist.clone())
                .chain(self.pending.iter().map(|p| p.dist.clone()))
                .collect();
            let exact: Vec<Vec<f64>> = self.exact_hist.iter().cloned().collect();
            self.predictions.push(prediction_record(
                &self.model,
                k - h,
                &first.params,
                &first.estimate,
                &inputs,
                &dists,
                &exact,
                self.dt_s,
            ));
        }
        self.pending.push_back(Pending {
            estimate: state,
            params: est.params.clone(),
            input: s.input.to_vec(),
            dist: s.disturbance.to_vec(),
        });
        self.k += 1;
    }

    /// The report (with `final_params`, the estimate after the last sample) and the
    /// records.
    pub fn finish(self, final_params: Vec<f64>) -> IdentificationRun {
        let c = &self.config;
        let n = self.model.n_zones();
        let rmse: Vec<f64> = self
            .predictions
            .iter()
            .map(|r| r.rmse_zones_t_sc_k)
            .collect();
        let conv = convergence_step(&rmse, c.convergence_threshold_k, c.convergence_window);
        let from =
            conv.unwrap_or_else(|| self.predictions.len().saturating_sub(c.convergence_window));
        let (prediction_rmse_k, residuals) =
            residual_stats(&self.predictions, from, n, c.prediction_horizon);
        let report = IdentificationReport {
            form: self.model.spec().form,
            zone: self.model.spec().zone,
            cooling_input: self.model.spec().cooling_input,
            monotone_setpoints: self.model.spec().monotone_setpoints,
            hidden: self.model.spec().hidden,
            samples: self.k,
            prediction_horizon: c.prediction_horizon,
            convergence_threshold_k: c.convergence_threshold_k,
            convergence_window: c.convergence_window,
            convergence_step: conv,
            prediction_rmse_k,
            residuals,
            rmse_by_start: self
                .predictions
                .iter()
                .map(|r| StartRmse {
                    start: r.start,
                    zones_t_sc: r.rmse_zones_t_sc_k,
                    zones: r.rmse_zones_k,
                    t_sc: r.rmse_t_sc_k,
                    t_sh: r.rmse_t_sh_k,
                })
                .collect(),
            daily: super::daily_scores(
                &rmse,
                (86_400.0 / self.dt_s).round() as usize,
                c.convergence_threshold_k,
            ),
            rmse_by_hour_k: super::rmse_by_hour(&rmse, |k| {
                self.t0_s + self.predictions[k].start as f64 * self.dt_s
            }),
            mhe: mhe_solve_spread(&self.solves),
            final_params,
        };
        IdentificationRun {
            report,
            records: self.records,
        }
    }
}
