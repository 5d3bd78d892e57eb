//! The estimator's defences against bad data and bad solves (issue 9): a robust loss and
//! an innovation gate on the measurement residuals, stuck-sensor detection, and a guard
//! on parameter updates that rejects an update whose predictions explode and restores the
//! last good parameters after repeated failures.
//!
//! # Outliers: gate first, pseudo-Huber behind it
//!
//! Both are implemented. `MheDefences::default()` is every defence off (the estimator as
//! it was: a one-day LBMPC run with the gate, stuck detection and guard on during
//! identification and control came out at 721.3 kWh, tdis 0.182 K·h, worst 0.404 K
//! against 722.0 kWh, 0.152 K·h, 0.266 K without them, fault-free, Miami, seed 1: not
//! neutral, so not the default). [`MheDefences::recommended`] (gate, stuck detection,
//! guard) is what fault-injection runs use; [`MheDefences::all`] adds the pseudo-Huber
//! loss.
//!
//! * **Gate** ([`MheDefences::gate_k`]): a new measurement whose innovation against the
//!   one-step prediction from the previous estimate exceeds the group's threshold is
//!   stored as missing (its residual is dropped in every window it is part of). It costs
//!   nothing, changes nothing while the data are clean (the default thresholds are 7.5σ_v
//!   on the zones, where the one-step prediction is good, and wider on the supplies), and
//!   removes a ±5 K spike entirely. A gate can lock an estimator out of its own data if
//!   the estimate is wrong rather than the sensor, so a sensor is gated at most
//!   `gate_max_consecutive` samples in a row (a spike is one sample; a step that persists
//!   is real and is let through), and never while identification has not converged (no
//!   accepted solve yet).
//! * **Pseudo-Huber** ([`MheDefences::huber_delta_k`]): ρ_δ(r) = 2δ²(√(1+(r/δ)²) − 1) in
//!   place of r² (equal to r² near zero, linear beyond δ, C^∞ for Ipopt), derivatives in
//!   the transcription, checked by finite differences. It bounds the pull of whatever the
//!   gate lets through (e.g. spikes smaller than the gate, or on a sensor whose prediction
//!   is poor), but it also reweights ordinary residuals of a model with a 0.5 K error
//!   floor, so it changes estimation on clean data; off by default, see the report in
//!   the README for the measured effect.
//!
//! # Stuck sensors
//!
//! A measurement unchanged (within `stuck_tolerance_k`) for `stuck_samples` consecutive
//! samples while the one-step prediction differs from the held value by more than
//! `stuck_min_change_k` is declared stuck and treated as missing until its value changes.
//! Real sensors with σ_v = 0.2 K noise never repeat a value bit for bit.
//!
//! # Guard
//!
//! After every accepted solve the new parameters are checked on two open-loop predictions
//! from the new window's estimates: a replay of the window (its inputs and disturbances,
//! from the estimate at its first node) against the measured zones and T_sc, and a
//! `prediction_steps`-step prediction from the newest estimate with the last input and
//! disturbances held. The update is rejected (the previous p̂ is kept, the state is the
//! one-step prediction, as for a failed solve) if the prediction leaves the physical
//! bounds while the previous parameters' does not, or if the replay RMSE exceeds both
//! `max_replay_rmse_k` and `replay_growth` times that of the previous parameters. The
//! `bounded` form's integrator cooling map that once ran to 1e35 K is the case this is
//! for. After `max_consecutive_failures` failed or rejected solves in a row the
//! parameters are restored to the last checkpoint (the last accepted parameters whose
//! replay RMSE was below `good_replay_rmse_k`) and the warm start and previous estimates
//! are dropped, so the next window starts cold from its measurements.

use serde::{Deserialize, Serialize};

use super::groups::StateWeights;

/// Settings of the defences; serde-able. `Default` is every defence off (bit-identical to
/// the estimator before them); [`recommended`](Self::recommended) for faulty data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MheDefences {
    /// Pseudo-Huber δ on the measurement residuals, K (`None`: quadratic, the default).
    pub huber_delta_k: Option<f64>,
    /// Innovation gate per state group, K (`None`: no gate).
    pub gate_k: Option<StateWeights>,
    /// Most consecutive samples one sensor may be gated.
    pub gate_max_consecutive: usize,
    /// Samples S a value must repeat to be suspected stuck (0: no detection).
    pub stuck_samples: usize,
    /// Two values within this are "unchanged", K.
    pub stuck_tolerance_k: f64,
    /// The prediction must differ from the held value by more than this, K.
    pub stuck_min_change_k: f64,
    /// Whether the parameter-update guard runs.
    pub guard: bool,
    /// Steps of the guard's forward prediction (48 = 4 h).
    pub prediction_steps: usize,
    /// Replay RMSE below which an update is never rejected for its replay, K.
    pub max_replay_rmse_k: f64,
    /// An update is rejected if its replay RMSE exceeds this factor times the old one.
    pub replay_growth: f64,
    /// Replay RMSE below which accepted parameters become the restore checkpoint, K.
    pub good_replay_rmse_k: f64,
    /// Failed or rejected solves in a row that trigger a restore (0: never).
    pub max_consecutive_failures: usize,
}

impl Default for MheDefences {
    fn default() -> Self {
        Self::off()
    }
}

impl MheDefences {
    /// The innovation gate, stuck-sensor detection and the guard (no pseudo-Huber).
    pub fn recommended() -> Self {
        Self {
            huber_delta_k: None,
            gate_k: Some(StateWeights {
                zone: 1.5,
                mass: 1.0, // unmeasured: never gated
                t_sc: 3.0,
                t_sh: 4.0,
            }),
            gate_max_consecutive: 2,
            stuck_samples: 6,
            stuck_tolerance_k: 1e-9,
            stuck_min_change_k: 0.05,
            guard: true,
            prediction_steps: 48,
            max_replay_rmse_k: 3.0,
            replay_growth: 3.0,
            good_replay_rmse_k: 1.5,
            max_consecutive_failures: 6,
        }
    }

    /// Every defence off: the estimator as it was before issue 9 (the default).
    pub fn off() -> Self {
        Self {
            huber_delta_k: None,
            gate_k: None,
            stuck_samples: 0,
            guard: false,
            max_consecutive_failures: 0,
            ..Self::recommended()
        }
    }

    /// Every defence on, with the pseudo-Huber loss at δ = 1 K (5σ_v).
    pub fn all() -> Self {
        Self {
            huber_delta_k: Some(1.0),
            ..Self::recommended()
        }
    }

    pub(super) fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        if let Some(d) = self.huber_delta_k {
            if !(d.is_finite() && d > 0.0) {
                return Err(("defences.huber_delta_k", d, "must be finite and > 0"));
            }
        }
        if let Some(g) = &self.gate_k {
            for v in [g.zone, g.t_sc, g.t_sh] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(("defences.gate_k", v, "thresholds must be finite and > 0"));
                }
            }
        }
        for (field, v) in [
            ("defences.stuck_tolerance_k", self.stuck_tolerance_k),
            ("defences.stuck_min_change_k", self.stuck_min_change_k),
            ("defences.max_replay_rmse_k", self.max_replay_rmse_k),
            ("defences.good_replay_rmse_k", self.good_replay_rmse_k),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((field, v, "must be finite and >= 0"));
            }
        }
        if !(self.replay_growth.is_finite() && self.replay_growth >= 1.0) {
            return Err(("defences.replay_growth", self.replay_growth, "must be >= 1"));
        }
        if self.guard && self.prediction_steps == 0 {
            return Err(("defences.prediction_steps", 0.0, "must be >= 1"));
        }
        Ok(())
    }
}

/// How often each defence acted (cumulative; part of the estimator's snapshot).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct DefenceCounts {
    /// Solves that did not return an acceptable solution.
    pub failed_solves: usize,
    /// Parameter updates the guard rejected.
    pub rejected_updates: usize,
    /// Restores of the checkpoint parameters after repeated failures.
    pub restores: usize,
    /// Measurements dropped by the innovation gate.
    pub gated_residuals: usize,
    /// Newest-node residuals beyond the pseudo-Huber δ at an accepted solution.
    pub robustified_residuals: usize,
    /// Stuck-sensor episodes detected.
    pub stuck_detections: usize,
    /// Measurements treated as missing because their sensor was stuck.
    pub stuck_samples: usize,
}

impl DefenceCounts {
    /// The counts since `base` (an earlier copy of the same counters).
    pub fn since(&self, base: &DefenceCounts) -> DefenceCounts {
        DefenceCounts {
            failed_solves: self.failed_solves - base.failed_solves,
            rejected_updates: self.rejected_updates - base.rejected_updates,
            restores: self.restores - base.restores,
            gated_residuals: self.gated_residuals - base.gated_residuals,
            robustified_residuals: self.robustified_residuals - base.robustified_residuals,
            stuck_detections: self.stuck_detections - base.stuck_detections,
            stuck_samples: self.stuck_samples - base.stuck_samples,
        }
    }

    /// Adds another run's counts (for merged reports).
    pub fn add(&mut self, o: &DefenceCounts) {
        self.failed_solves += o.failed_solves;
        self.rejected_updates += o.rejected_updates;
        self.restores += o.restores;
        self.gated_residuals += o.gated_residuals;
        self.robustified_residuals += o.robustified_residuals;
        self.stuck_detections += o.stuck_detections;
        self.stuck_samples += o.stuck_samples;
    }
}

/// What the defences carry from sample to sample (serialised with the estimator).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DefenceState {
    /// Counters.
    pub counts: DefenceCounts,
    /// The restore checkpoint.
    pub last_good: Option<Vec<f64>>,
    /// Failed or rejected solves in a row.
    pub consecutive_failures: usize,
    /// Whether any solve has been accepted (the gate waits for it).
    pub any_accepted: bool,
    /// Per measured state: the last raw value (NaN if none; saved as `null`, read back as
    /// NaN).
    #[serde(deserialize_with = "crate::nan_as_null::vec")]
    pub last_raw: Vec<f64>,
    /// Per measured state: samples the value has repeated.
    pub repeats: Vec<usize>,
    /// Per measured state: currently declared stuck.
    pub stuck: Vec<bool>,
    /// Per measured state: consecutive samples gated.
    pub gated_run: Vec<usize>,
}

impl DefenceState {
    fn ensure(&mut self, n_x: usize) {
        if self.last_raw.len() != n_x {
            self.last_raw = vec![f64::NAN; n_x];
            self.repeats = vec![0; n_x];
            self.stuck = vec![false; n_x];
            self.gated_run = vec![0; n_x];
        }
    }

    /// Stuck detection on the raw measurement `y`: returns `y` with stuck sensors NaN.
    /// `prediction` is the one-step prediction of this sample, if there is one.
    pub fn screen_stuck(
        &mut self,
        s: &MheDefences,
        y: &[f64],
        prediction: Option<&[f64]>,
    ) -> Vec<f64> {
        let mut out = y.to_vec();
        if s.stuck_samples == 0 {
            return out;
        }
        self.ensure(y.len());
        for (i, &v) in y.iter().enumerate() {
            let same = v.is_finite()
                && self.last_raw[i].is_finite()
                && (v - self.last_raw[i]).abs() <= s.stuck_tolerance_k;
            if same {
                self.repeats[i] += 1;
            } else {
                self.repeats[i] = 0;
                self.stuck[i] = false;
            }
            self.last_raw[i] = v;
            if same && !self.stuck[i] && self.repeats[i] + 1 >= s.stuck_samples {
                let moving = prediction.is_some_and(|p| (p[i] - v).abs() > s.stuck_min_change_k);
                if moving {
                    self.stuck[i] = true;
                    self.counts.stuck_detections += 1;
                }
            }
            if self.stuck[i] {
                out[i] = f64::NAN;
                self.counts.stuck_samples += 1;
            }
        }
        out
    }

    /// The innovation gate on `y` against `prediction`, in place.
    pub fn gate(
        &mut self,
        s: &MheDefences,
        y: &mut [f64],
        prediction: Option<&[f64]>,
        n_zones: usize,
    ) {
        let (Some(g), Some(p)) = (&s.gate_k, prediction) else {
            return;
        };
        if !self.any_accepted {
            return;
        }
        self.ensure(y.len());
        for (i, v) in y.iter_mut().enumerate() {
            if !v.is_finite() {
                continue;
            }
            if (*v - p[i]).abs() <= g.for_measured(i, n_zones) {
                self.gated_run[i] = 0;
            } else if self.gated_run[i] < s.gate_max_consecutive {
                *v = f64::NAN;
                self.gated_run[i] += 1;
                self.counts.gated_residuals += 1;
            }
            // At the limit the run stays saturated: a deviation that persists is let
            // through until the innovation is small again.
        }
    }
}

/// Root-mean-square of the finite differences between `pred` and `meas` over the zone
/// states and T_sc (indices 0..=n), NaN if there is none.
pub(super) fn rmse_zones_tsc(pred: &[Vec<f64>], meas: &[Vec<f64>], n: usize) -> f64 {
    let (mut s, mut c) = (0.0, 0usize);
    for (p, m) in pred.iter().zip(meas) {
        for i in 0..=n {
            if m[i].is_finite() {
                let e = p[i] - m[i];
                s += e * e;
                c += 1;
            }
        }
    }
    if c == 0 {
        f64::NAN
    } else {
        (s / c as f64).sqrt()
    }
}
