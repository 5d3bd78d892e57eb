//! Multisine excitation of the supervisory setpoints for identification (docs/design.md §10).
//!
//! T_cs(t) = clip(20 + Σ_q 2 sin(2πt/P_q + φ_q), 11, 30) with P = 40 min, 70 min, 2 h,
//! 5 h, 11 h (the paper's 17.5 ± 1.6, clipped at 24, is `MultisineSettings::paper`); T_zs,i(t) = clip(21 + Σ_q 1.2 sin(2πt/(P_q (1 + 0.17 (i + 1))) + φ_q,i), 14, 26)
//! with each zone's own phases. The phases are uniform on [0, 2π), drawn from a seeded
//! `ChaCha8Rng`, so a seed fixes the whole signal. The setpoints go through the plant's PI
//! loops, which is what lets the supply-air networks see the ranges the MPC will use.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Shape of the multisine; `Default` is docs/design.md §10.1: T_cs covers the MPC's whole
/// range [11, 30] °C, because LBMPC may only use the inputs its data covered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultisineSettings {
    /// Centre of the cooling-coil setpoint T_cs, °C.
    pub t_cs_center_c: f64,
    /// Amplitude of each T_cs sine, K.
    pub t_cs_amplitude_k: f64,
    /// Clipping range of T_cs, °C.
    pub t_cs_clip_c: (f64, f64),
    /// Centre of the zone reheat setpoints T_zs,i, °C (21: the reheat loops are active
    /// about a third of the time; at 19 identification stalled, docs/design.md §10).
    pub t_zs_center_c: f64,
    /// Amplitude of each T_zs sine, K.
    pub t_zs_amplitude_k: f64,
    /// Clipping range of T_zs, °C.
    pub t_zs_clip_c: (f64, f64),
    /// Base periods P_q, s.
    pub periods_s: Vec<f64>,
    /// Zone i's periods are P_q (1 + scale (i + 1)), so the zones are not in lock-step.
    pub zone_period_scale: f64,
}

impl Default for MultisineSettings {
    fn default() -> Self {
        Self {
            t_cs_center_c: 20.0,
            t_cs_amplitude_k: 2.0,
            t_cs_clip_c: (11.0, 30.0),
            ..Self::paper()
        }
    }
}

impl MultisineSettings {
    /// The paper's excitation: T_cs = 17.5 + Σ 1.6 sin, clipped to [11, 24] °C. With LBMPC
    /// held to the inputs its data covered, the coil can then never rest at night (T_cs
    /// at most 24 °C against mixed air of about 25 °C; docs/design.md §10.1).
    pub fn paper() -> Self {
        Self {
            t_cs_center_c: 17.5,
            t_cs_amplitude_k: 1.6,
            t_cs_clip_c: (11.0, 24.0),
            t_zs_center_c: 21.0,
            t_zs_amplitude_k: 1.2,
            t_zs_clip_c: (14.0, 26.0),
            periods_s: vec![2400.0, 4200.0, 7200.0, 18_000.0, 39_600.0],
            zone_period_scale: 0.17,
        }
    }
}

/// Which T_cs range the identification excites (`--excitation` in the examples).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExcitationRange {
    /// T_cs over the MPC's whole range, 20 ± 2 K per sine clipped to [11, 30] °C.
    #[default]
    Wide,
    /// The paper's 17.5 ± 1.6 K per sine clipped to [11, 24] °C.
    Paper,
}

impl ExcitationRange {
    /// Both, in the order of their names' listing.
    pub const ALL: [ExcitationRange; 2] = [ExcitationRange::Wide, ExcitationRange::Paper];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ExcitationRange::Wide => "wide",
            ExcitationRange::Paper => "paper",
        }
    }

    /// The multisine of this range.
    pub fn settings(self) -> MultisineSettings {
        match self {
            ExcitationRange::Wide => MultisineSettings::default(),
            ExcitationRange::Paper => MultisineSettings::paper(),
        }
    }
}

impl std::fmt::Display for ExcitationRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An excitation-range name that is none of [`ExcitationRange::ALL`]'s.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown excitation range `{given}`: expected wide or paper")]
pub struct UnknownExcitationRange {
    /// The name given.
    pub given: String,
}

impl std::str::FromStr for ExcitationRange {
    type Err = UnknownExcitationRange;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ExcitationRange::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| UnknownExcitationRange { given: s.into() })
    }
}

/// Why a multisine could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExcitationError {
    /// A scalar setting is not finite (or not positive where it must be).
    #[error("multisine setting `{field}` = {value} is invalid: {reason}")]
    Setting {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// A clipping range is empty.
    #[error("multisine setting `{field}` = ({lo}, {hi}) is not a range")]
    Range {
        /// Field name.
        field: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// No period given.
    #[error("multisine setting `periods_s` is empty")]
    NoPeriods,
}

/// A seeded multisine for T_cs and every zone's T_zs.
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    settings: MultisineSettings,
    n_zones: usize,
    phases_cs: Vec<f64>,
    /// `phases_zs[i][q]`.
    phases_zs: Vec<Vec<f64>>,
}

impl Multisine {
    /// The docs/design.md §10 multisine for `n_zones` zones with phases from `seed`.
    pub fn new(n_zones: usize, seed: u64) -> Self {
        Self::with_settings(n_zones, seed, MultisineSettings::default())
            .expect("the default settings are valid")
    }

    /// A multisine of the given shape; validates the settings.
    pub fn with_settings(
        n_zones: usize,
        seed: u64,
        settings: MultisineSettings,
    ) -> Result<Self, ExcitationError> {
        let s = &settings;
        for (field, value) in [
            ("t_cs_center_c", s.t_cs_center_c),
            ("t_cs_amplitude_k", s.t_cs_amplitude_k),
            ("t_zs_center_c", s.t_zs_center_c),
            ("t_zs_amplitude_k", s.t_zs_amplitude_k),
            ("zone_period_scale", s.zone_period_scale),
        ] {
            if !value.is_finite() {
                return Err(ExcitationError::Setting {
                    field,
                    value,
                    reason: "must be finite",
                });
            }
        }
        for (field, (lo, hi)) in [
            ("t_cs_clip_c", s.t_cs_clip_c),
            ("t_zs_clip_c", s.t_zs_clip_c),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(ExcitationError::Range { field, lo, hi });
            }
        }
        if s.periods_s.is_empty() {
            return Err(ExcitationError::NoPeriods);
        }
        if let Some(&value) = s.periods_s.iter().find(|p| !(p.is_finite() && **p > 0.0)) {
            return Err(ExcitationError::Setting {
                field: "periods_s",
                value,
                reason: "every period must be finite and > 0",
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let nq = s.periods_s.len();
        let mut draw = |count: usize| -> Vec<f64> {
            (0..count).map(|_| 2.0 * PI * rng.random::<f64>()).collect()
        };
        let phases_cs = draw(nq);
        let phases_zs = (0..n_zones).map(|_| draw(nq)).collect();
        Ok(Self {
            settings,
            n_zones,
            phases_cs,
            phases_zs,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MultisineSettings {
        &self.settings
    }

    /// Number of zones n.
    pub fn n_zones(&self) -> usize {
        self.n_zones
    }

    /// Cooling-coil setpoint T_cs at `t_s`, °C.
    pub fn t_cs_c(&self, t_s: f64) -> f64 {
        let s = &self.settings;
        let sum: f64 = s
            .periods_s
            .iter()
            .zip(&self.phases_cs)
            .map(|(p, phi)| (2.0 * PI * t_s / p + phi).sin())
            .sum();
        (s.t_cs_center_c + s.t_cs_amplitude_k * sum).clamp(s.t_cs_clip_c.0, s.t_cs_clip_c.1)
    }

    /// Reheat setpoint T_zs,i of zone `i` at `t_s`, °C.
    pub fn t_zs_c(&self, i: usize, t_s: f64) -> f64 {
        let s = &self.settings;
        let scale = 1.0 + s.zone_period_scale * (i + 1) as f64;
        let sum: f64 = s
            .periods_s
            .iter()
            .zip(&self.phases_zs[i])
            .map(|(p, phi)| (2.0 * PI * t_s / (p * scale) + phi).sin())
            .sum();
        (s.t_zs_center_c + s.t_zs_amplitude_k * sum).clamp(s.t_zs_clip_c.0, s.t_zs_clip_c.1)
    }

    /// u = [T_cs, T_zs,1..n] at `t_s` (held over the sample that starts there).
    pub fn input(&self, t_s: f64) -> Vec<f64> {
        let mut u = Vec::with_capacity(self.n_zones + 1);
        u.push(self.t_cs_c(t_s));
        u.extend((0..self.n_zones).map(|i| self.t_zs_c(i, t_s)));
        u
    }
}
