//! The seam between the experiment loop and the supervisory controllers: each sample the
//! runner hands a controller the BMS measurement, the previous input and the known
//! forecast, and applies the input it decides for one sample Δt.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::controller::{Rbc, RbcError, RbcKind, RbcObservation, RuleBasedController};
use crate::plant::PlantMeasurement;

use super::ForecastView;

/// What a controller sees at sample k.
#[derive(Debug, Clone, Copy)]
pub struct SampleContext<'a> {
    /// Sample index within the control period (or the pre-control phase).
    pub k: usize,
    /// Time t_k, s since 1 January 00:00.
    pub t_s: f64,
    /// Sample time Δt, s.
    pub dt_s: f64,
    /// BMS data: controllers use `.measured`; only EXMPC may read the true `.state`.
    pub measurement: &'a PlantMeasurement,
    /// Input u_{k−1} = [T_cs, T_zs (n)] applied over the previous sample, °C.
    pub u_prev: &'a [f64],
    /// Forecast at nodes 0..=horizon from t_k.
    pub forecast: ForecastView<'a>,
    /// Iteration limits forced on this sample's solves (fault injection; usually none).
    pub solver_faults: super::SolverFaults,
}

/// What a controller reports of one optimisation (MPC or MHE) behind a decision, for the
/// per-sample statistics; Ipopt's own per-solve figures are [`crate::nlp::SolveStats`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// Wall time of the step (set-up, solve, extraction), ms.
    pub wall_ms: f64,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Solver status, e.g. `Solve_Succeeded`.
    pub status: String,
    /// Whether the solve was warm-started.
    pub warm: bool,
}

/// A controller's output for one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Input u_k = [T_cs, T_zs,1..n], °C, held over [t_k, t_k + Δt).
    pub u: Vec<f64>,
    /// MPC solve of this sample, for optimising controllers.
    pub mpc: Option<SolveReport>,
    /// MHE solve of this sample, for estimating controllers.
    pub mhe: Option<SolveReport>,
    /// Why a fallback input was applied, if one was.
    pub fallback: Option<String>,
}

impl Decision {
    /// A plain input with no solver figures and no fallback (rule-based controllers).
    pub fn input(u: Vec<f64>) -> Self {
        Self {
            u,
            mpc: None,
            mhe: None,
            fallback: None,
        }
    }
}

/// Why a controller could not decide (a solver that fails but falls back is not an error:
/// it reports the fallback in its `Decision`).
#[derive(Debug, Error)]
pub enum ControllerError {
    /// A rule-based controller refused its observation.
    #[error(transparent)]
    Rbc(#[from] RbcError),
    /// Any other controller's error.
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync>),
}

/// A supervisory controller in the closed loop of the experiment.
pub trait SupervisoryController {
    /// Name for reports, file names and the summary (e.g. `rbc`, `lbmpc`).
    fn name(&self) -> &str;
    /// Forecast nodes needed beyond t_k (the MPC's horizon N; 0 for rules).
    fn horizon(&self) -> usize {
        0
    }
    /// The input for sample k.
    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError>;
    /// What the estimator's defences did since the controller was built (estimating
    /// controllers; `None` for the others).
    fn defence_counts(&self) -> Option<crate::mhe::DefenceCounts> {
        None
    }
    /// The settings it runs with, for `summary.json`, so that a run can be repeated from
    /// its summary (`None` for the rules, whose only settings are their kind).
    fn settings_json(&self) -> Option<serde_json::Value> {
        None
    }
}

/// A rule-based baseline (docs/design.md §9) as a supervisory controller: it reads the
/// measured zone temperatures and the comfort band and occupancy in force at t_k.
#[derive(Debug, Clone)]
pub struct RbcController {
    rbc: Rbc,
    t_heat_c: Vec<f64>,
    t_cool_c: Vec<f64>,
}

impl RbcController {
    /// A baseline of `kind` with default settings for `n_zones` zones (`rbc` is the
    /// paper's rule, `rbc-reset` the supply-temperature-reset baseline).
    pub fn new(kind: RbcKind, n_zones: usize) -> Self {
        Self {
            rbc: Rbc::new(kind, n_zones),
            t_heat_c: vec![0.0; n_zones],
            t_cool_c: vec![0.0; n_zones],
        }
    }
}

impl SupervisoryController for RbcController {
    fn name(&self) -> &str {
        self.rbc.name()
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let band = ctx.forecast.comfort_band(0);
        self.t_heat_c.fill(band.t_heat_c);
        self.t_cool_c.fill(band.t_cool_c);
        let u = self.rbc.decide(&RbcObservation {
            t_s: ctx.t_s,
            t_zone_c: &ctx.measurement.measured.t_a_c,
            t_heat_c: &self.t_heat_c,
            t_cool_c: &self.t_cool_c,
            occupied: ctx.forecast.occupied(0),
        })?;
        Ok(Decision::input(u))
    }
}
