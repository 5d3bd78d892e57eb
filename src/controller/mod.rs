//! Supervisory controllers that need no model: the rule-based baselines of docs/design.md §9.
//! The model-based controllers (EXMPC, LBMPC) live elsewhere; all produce
//! u = [T_cs, T_zs (n)] in °C.

mod rbc;

pub use rbc::{PaperRbc, PaperRbcConfig, ResetRbc, ResetRbcConfig};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What a rule-based controller sees at a sample.
#[derive(Debug, Clone, Copy)]
pub struct RbcObservation<'a> {
    /// Time, s (any origin; only differences matter for the dwell).
    pub t_s: f64,
    /// Measured zone temperatures T_z,i, °C; NaN marks a missing measurement.
    pub t_zone_c: &'a [f64],
    /// Lower comfort bound T_heat,i, °C.
    pub t_heat_c: &'a [f64],
    /// Upper comfort bound T_cool,i, °C.
    pub t_cool_c: &'a [f64],
    /// Occupied hours (cooling supply setpoint 12.8 °C rather than the 18 °C setback).
    pub occupied: bool,
}

/// Why a rule-based controller refused an observation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RbcError {
    /// A per-zone slice has the wrong length.
    #[error("observation field `{field}` has length {got}, expected {expected} zones")]
    Length {
        /// Field name.
        field: &'static str,
        /// Number of zones of the controller.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A comfort bound or the time is NaN or infinite.
    #[error("observation field `{field}`[{zone}] is not finite ({value})")]
    NonFinite {
        /// Field name.
        field: &'static str,
        /// Zone index (0 for the time).
        zone: usize,
        /// The value.
        value: f64,
    },
    /// T_heat,i > T_cool,i.
    #[error("zone {zone}: comfort band [{t_heat_c}, {t_cool_c}] is empty")]
    EmptyBand {
        /// Zone index.
        zone: usize,
        /// Lower bound.
        t_heat_c: f64,
        /// Upper bound.
        t_cool_c: f64,
    },
}

/// A controller that maps an observation to the supervisory setpoints.
pub trait RuleBasedController {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// Number of zones n.
    fn n_zones(&self) -> usize;
    /// u = [T_cs, T_zs (n)] for this sample.
    fn decide(&mut self, obs: &RbcObservation<'_>) -> Result<Vec<f64>, RbcError>;
}

/// Which rule-based baseline to run (the experiment runner picks by name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RbcKind {
    /// The paper's deadband rule (reheat tracks the upper band).
    Paper,
    /// Reheat to the lower band plus warmest-zone supply-temperature reset.
    Reset,
}

/// Either baseline, behind one type so a run can hold, clone and save it (its state: the
/// reheat switches with their dwell timers and bands).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rbc {
    /// The paper's rule.
    Paper(PaperRbc),
    /// The stronger baseline.
    Reset(ResetRbc),
}

impl Rbc {
    /// A baseline of the given kind with default settings for `n_zones` zones.
    pub fn new(kind: RbcKind, n_zones: usize) -> Self {
        match kind {
            RbcKind::Paper => Self::Paper(PaperRbc::new(n_zones, PaperRbcConfig::default())),
            RbcKind::Reset => Self::Reset(ResetRbc::new(n_zones, ResetRbcConfig::default())),
        }
    }

    /// Which kind this is.
    pub fn kind(&self) -> RbcKind {
        match self {
            Self::Paper(_) => RbcKind::Paper,
            Self::Reset(_) => RbcKind::Reset,
        }
    }

    fn inner(&mut self) -> &mut dyn RuleBasedController {
        match self {
            Self::Paper(c) => c,
            Self::Reset(c) => c,
        }
    }
}

impl RuleBasedController for Rbc {
    fn name(&self) -> &'static str {
        match self {
            Self::Paper(c) => c.name(),
            Self::Reset(c) => c.name(),
        }
    }
    fn n_zones(&self) -> usize {
        match self {
            Self::Paper(c) => c.n_zones(),
            Self::Reset(c) => c.n_zones(),
        }
    }
    fn decide(&mut self, obs: &RbcObservation<'_>) -> Result<Vec<f64>, RbcError> {
        self.inner().decide(obs)
    }
}

/// Checks lengths and finiteness of an observation for `n` zones.
fn check_observation(obs: &RbcObservation<'_>, n: usize) -> Result<(), RbcError> {
    for (field, v) in [
        ("t_zone_c", obs.t_zone_c),
        ("t_heat_c", obs.t_heat_c),
        ("t_cool_c", obs.t_cool_c),
    ] {
        if v.len() != n {
            return Err(RbcError::Length {
                field,
                expected: n,
                got: v.len(),
            });
        }
    }
    if !obs.t_s.is_finite() {
        return Err(RbcError::NonFinite {
            field: "t_s",
            zone: 0,
            value: obs.t_s,
        });
    }
    for i in 0..n {
        for (field, v) in [("t_heat_c", obs.t_heat_c[i]), ("t_cool_c", obs.t_cool_c[i])] {
            if !v.is_finite() {
                return Err(RbcError::NonFinite {
                    field,
                    zone: i,
                    value: v,
                });
            }
        }
        if obs.t_heat_c[i] > obs.t_cool_c[i] {
            return Err(RbcError::EmptyBand {
                zone: i,
                t_heat_c: obs.t_heat_c[i],
                t_cool_c: obs.t_cool_c[i],
            });
        }
    }
    Ok(())
}
