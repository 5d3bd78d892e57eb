//! The comfort back-off the identified model earns (docs/design.md §10.4): per horizon step
//! l and side of the band, a quantile of the zone-prediction errors of the MPC's own recent
//! plans at that step, instead of one constant for every step.
//!
//! A plan made at sample k predicts the zones at nodes k+1..k+N; when sample k+l arrives,
//! its measured zones minus the plan's node-l prediction is one error at step l. The errors
//! above zero (warmer than planned) set the back-off from the upper band edge, those below
//! zero the one from the lower edge, so a model that errs one way is not penalised both.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

/// How LBMPC narrows the comfort band it plans against.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackoffRule {
    /// `MpcSettings::comfort_backoff_k` on both sides at every node.
    #[default]
    Constant,
    /// Per node and side, the quantile of the recent prediction errors at that step
    /// (the constant where too few errors are known yet).
    Earned(EarnedBackoff),
}

/// Settings of the earned back-off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EarnedBackoff {
    /// Quantile of the errors at a step (0.9: nine of ten predictions were no further off).
    pub quantile: f64,
    /// Samples of errors kept per step (288: the last day).
    pub window_samples: usize,
    /// With fewer samples of errors than this at a step, the constant back-off applies there.
    pub min_samples: usize,
    /// Largest back-off on a side, K.
    pub max_k: f64,
    /// Where set, node l takes the errors of step min(l, max_step) instead of its own: 1
    /// gives every node the one-step errors (one back-off for the whole horizon, as the
    /// plan is redone every sample). `None`: each step its own. Absent in older files.
    #[serde(default)]
    pub max_step: Option<usize>,
}

impl EarnedBackoff {
    /// The step whose errors node l's back-off is taken from: l, or `max_step` past it.
    pub fn step_for(&self, l: usize) -> usize {
        self.max_step.map_or(l, |m| l.min(m))
    }
}

impl Default for EarnedBackoff {
    fn default() -> Self {
        Self {
            quantile: 0.9,
            window_samples: 288,
            min_samples: 36,
            max_k: 1.5,
            max_step: None,
        }
    }
}

/// A back-off as a command line names it: a constant in K, `earned`, `earned:Q` (the
/// earned back-off at quantile Q instead of the default 0.9) or `earned:Q:S` (and every
/// node past step S takes step S's errors, `EarnedBackoff::max_step`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BackoffChoice {
    /// The constant back-off, K.
    Constant(f64),
    /// The earned back-off with its default settings but these.
    Earned {
        /// `EarnedBackoff::quantile`, in (0, 1).
        quantile: f64,
        /// `EarnedBackoff::max_step`, at least 1.
        max_step: Option<usize>,
    },
}

impl std::str::FromStr for BackoffChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "earned" {
            return Ok(Self::Earned {
                quantile: EarnedBackoff::default().quantile,
                max_step: None,
            });
        }
        if let Some(rest) = s.strip_prefix("earned:") {
            let (q, step) = match rest.split_once(':') {
                Some((q, step)) => (q, Some(step)),
                None => (rest, None),
            };
            let quantile = match q.parse::<f64>() {
                Ok(q) if q > 0.0 && q < 1.0 => q,
                _ => {
                    return Err(format!(
                        "`{s}`: the quantile after `earned:` must be a number in (0, 1)"
                    ))
                }
            };
            let max_step = match step.map(str::parse::<usize>) {
                None => None,
                Some(Ok(m)) if m >= 1 => Some(m),
                Some(_) => {
                    return Err(format!(
                        "`{s}`: the step after `earned:Q:` must be a whole number >= 1"
                    ))
                }
            };
            return Ok(Self::Earned { quantile, max_step });
        }
        match s.parse::<f64>() {
            Ok(k) if k.is_finite() && k >= 0.0 => Ok(Self::Constant(k)),
            _ => Err(format!(
                "`{s}` is neither a back-off in K (finite, >= 0) nor `earned[:Q[:S]]`"
            )),
        }
    }
}

impl BackoffChoice {
    /// The rule, and the MPC's `comfort_backoff_k` to go with it: the constant's own, or
    /// `default_k` (where the earned rule knows too few errors).
    pub fn rule_and_k(self, default_k: f64) -> (BackoffRule, f64) {
        match self {
            Self::Constant(k) => (BackoffRule::Constant, k),
            Self::Earned { quantile, max_step } => (
                BackoffRule::Earned(EarnedBackoff {
                    quantile,
                    max_step,
                    ..EarnedBackoff::default()
                }),
                default_k,
            ),
        }
    }
}

impl EarnedBackoff {
    /// Checks the ranges; names the field that is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.quantile > 0.0 && self.quantile < 1.0) {
            return Err(format!(
                "backoff quantile = {}: must lie in (0, 1)",
                self.quantile
            ));
        }
        if self.window_samples == 0 || self.min_samples > self.window_samples {
            return Err(format!(
                "backoff window_samples = {}, min_samples = {}: need 0 < min <= window",
                self.window_samples, self.min_samples
            ));
        }
        if !(self.max_k.is_finite() && self.max_k >= 0.0) {
            return Err(format!(
                "backoff max_k = {}: must be finite and >= 0",
                self.max_k
            ));
        }
        if self.max_step == Some(0) {
            return Err("backoff max_step = 0: must be >= 1 (or none)".into());
        }
        Ok(())
    }
}

/// The recent plans and their errors per step.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictionErrors {
    /// `plans[a]`: the zones the plan made a + 1 samples ago predicted at its nodes 1..=N
    /// (empty where that sample had no plan: identification, a failed solve).
    plans: VecDeque<Vec<Vec<f64>>>,
    /// `errors[l − 1]`: measured minus predicted zone temperature at step l, one entry per
    /// zone and sample, oldest first.
    errors: Vec<VecDeque<f64>>,
}

impl PredictionErrors {
    /// Scores the stored plans against the zones measured now (NaN: missing, skipped), then
    /// stores `plan` (the zones of this sample's plan at nodes 1..=N, if it has one).
    pub fn record(
        &mut self,
        measured_zone_c: &[f64],
        plan: Option<&[Vec<f64>]>,
        horizon: usize,
        window_samples: usize,
    ) {
        if self.errors.len() != horizon {
            self.errors = vec![VecDeque::new(); horizon];
            self.plans.clear();
        }
        let keep = window_samples * measured_zone_c.len().max(1);
        for (a, p) in self.plans.iter().enumerate() {
            let Some(predicted) = p.get(a) else { continue };
            let errors = &mut self.errors[a];
            for (&y, &y_hat) in measured_zone_c.iter().zip(predicted) {
                if y.is_finite() && y_hat.is_finite() {
                    errors.push_back(y - y_hat);
                }
            }
            while errors.len() > keep {
                errors.pop_front();
            }
        }
        self.plans
            .push_front(plan.map(<[Vec<f64>]>::to_vec).unwrap_or_default());
        self.plans.truncate(horizon);
    }

    /// Errors known at step l (1..=N).
    pub fn count(&self, l: usize) -> usize {
        self.errors.get(l.wrapping_sub(1)).map_or(0, VecDeque::len)
    }

    /// The back-off (from the lower edge, from the upper edge) in K at step l (1..=N):
    /// the `quantile` of how much colder, and how much warmer, the zones were than planned
    /// at step l (or `max_step`, if that comes first), in [0, max_k]; `fallback_k` on both
    /// sides with fewer than `min_samples` samples of errors (`n_zones` per sample).
    pub fn backoff_k(
        &self,
        l: usize,
        rule: &EarnedBackoff,
        n_zones: usize,
        fallback_k: f64,
    ) -> (f64, f64) {
        let l = rule.step_for(l);
        let Some(errors) = self.errors.get(l.wrapping_sub(1)) else {
            return (fallback_k, fallback_k);
        };
        if errors.len() < rule.min_samples * n_zones.max(1) {
            return (fallback_k, fallback_k);
        }
        let mut sorted: Vec<f64> = errors.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let clamp = |v: f64| v.clamp(0.0, rule.max_k);
        // The q-quantile of how much colder is minus the (1 − q)-quantile of the errors.
        (
            clamp(-quantile_sorted(&sorted, 1.0 - rule.quantile)),
            clamp(quantile_sorted(&sorted, rule.quantile)),
        )
    }
}

/// The q-quantile of `v` (linear interpolation between order statistics); NaN if empty.
#[cfg(test)]
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    quantile_sorted(&v, q)
}

/// The q-quantile of the ascending `v` (linear interpolation between order statistics);
/// NaN if empty.
fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    match v.get(i + 1) {
        Some(&next) => v[i] + frac * (next - v[i]),
        None => v[i],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_backoff_flag_is_a_constant_or_earned_and_nothing_else() {
        assert_eq!("0.25".parse(), Ok(BackoffChoice::Constant(0.25)));
        assert_eq!(
            "earned".parse(),
            Ok(BackoffChoice::Earned {
                quantile: 0.9,
                max_step: None
            })
        );
        assert_eq!(
            "earned:0.75".parse(),
            Ok(BackoffChoice::Earned {
                quantile: 0.75,
                max_step: None
            })
        );
        assert_eq!(
            "earned:0.9:1".parse(),
            Ok(BackoffChoice::Earned {
                quantile: 0.9,
                max_step: Some(1)
            })
        );
        for bad in [
            "-0.1",
            "inf",
            "NaN",
            "Earned",
            "",
            "earned:",
            "earned:1",
            "earned:0",
            "earned:x",
            "earned:0.9:",
            "earned:0.9:0",
            "earned:0.9:1.5",
            "earned:0.9:1:2",
        ] {
            let e = bad.parse::<BackoffChoice>().unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{e}");
        }
        assert_eq!(
            BackoffChoice::Constant(0.3).rule_and_k(0.4),
            (BackoffRule::Constant, 0.3)
        );
        assert_eq!(
            BackoffChoice::Earned {
                quantile: 0.9,
                max_step: None
            }
            .rule_and_k(0.4),
            (BackoffRule::Earned(EarnedBackoff::default()), 0.4)
        );
        let (rule, _) = BackoffChoice::Earned {
            quantile: 0.75,
            max_step: Some(2),
        }
        .rule_and_k(0.4);
        assert_eq!(
            rule,
            BackoffRule::Earned(EarnedBackoff {
                quantile: 0.75,
                max_step: Some(2),
                ..EarnedBackoff::default()
            })
        );
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        assert_eq!(quantile(vec![3.0, 1.0, 2.0], 0.5), 2.0);
        assert!((quantile((0..=10).map(f64::from).collect(), 0.9) - 9.0).abs() < 1e-12);
        assert!((quantile(vec![0.0, 1.0], 0.25) - 0.25).abs() < 1e-12);
        assert!(quantile(Vec::new(), 0.5).is_nan());
    }

    #[test]
    fn errors_are_matched_to_the_step_they_were_predicted_for() {
        // One zone; every plan predicts 20 + l °C at node l; the zone always measures 21.
        let mut e = PredictionErrors::default();
        let plan: Vec<Vec<f64>> = (1..=3).map(|l| vec![20.0 + l as f64]).collect();
        for _ in 0..5 {
            e.record(&[21.0], Some(&plan), 3, 10);
        }
        // Step 1 predicted 21 (error 0), step 2 predicted 22 (−1), step 3 predicted 23 (−2).
        let rule = EarnedBackoff {
            min_samples: 1,
            ..EarnedBackoff::default()
        };
        assert_eq!(e.count(1), 4);
        assert_eq!(e.count(3), 2);
        assert_eq!(e.backoff_k(1, &rule, 1, 0.4), (0.0, 0.0));
        assert_eq!(e.backoff_k(2, &rule, 1, 0.4), (1.0, 0.0));
        assert_eq!(
            e.backoff_k(3, &rule, 1, 0.4),
            (1.5, 0.0),
            "clamped at max_k"
        );
        // Capped at step 1, every node takes the one-step errors; at step 2, node 3 takes
        // step 2's.
        let capped = |m| EarnedBackoff {
            max_step: Some(m),
            ..rule
        };
        assert_eq!(e.backoff_k(3, &capped(1), 1, 0.4), (0.0, 0.0));
        assert_eq!(e.backoff_k(3, &capped(2), 1, 0.4), (1.0, 0.0));
        assert_eq!(e.backoff_k(1, &capped(2), 1, 0.4), (0.0, 0.0));
        // A step with too few errors gets the constant.
        let strict = EarnedBackoff {
            min_samples: 3,
            ..rule
        };
        assert_eq!(e.backoff_k(3, &strict, 1, 0.4), (0.4, 0.4));
    }

    #[test]
    fn samples_without_a_plan_and_missing_readings_add_no_error() {
        let mut e = PredictionErrors::default();
        let plan = vec![vec![20.0, 20.0]; 2];
        e.record(&[20.5, 20.5], Some(&plan), 2, 10);
        e.record(&[f64::NAN, 19.0], None, 2, 10);
        assert_eq!(e.count(1), 1, "one zone missing");
        e.record(&[21.0, 21.0], None, 2, 10);
        // The plan made two samples ago scores at step 2; the sample without a plan none.
        assert_eq!(e.count(1), 1);
        assert_eq!(e.count(2), 2);
    }

    #[test]
    fn the_window_keeps_the_newest_errors() {
        let mut e = PredictionErrors::default();
        let plan = vec![vec![20.0]];
        for k in 0..50 {
            e.record(&[20.0 + k as f64 * 0.01], Some(&plan), 1, 8);
        }
        assert_eq!(e.count(1), 8);
        let rule = EarnedBackoff {
            min_samples: 8,
            window_samples: 8,
            quantile: 0.5,
            max_k: 5.0,
            max_step: None,
        };
        // The newest 8 errors are 0.42..0.49 K warmer: median 0.455.
        let (lo, hi) = e.backoff_k(1, &rule, 1, 0.4);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.455).abs() < 1e-9, "{hi}");
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = EarnedBackoff {
            quantile: 1.0,
            ..EarnedBackoff::default()
        };
        assert!(bad.validate().unwrap_err().contains("quantile"));
        let bad = EarnedBackoff {
            max_step: Some(0),
            ..EarnedBackoff::default()
        };
        assert!(bad.validate().unwrap_err().contains("max_step"));
        assert!(EarnedBackoff::default().validate().is_ok());
    }
}
