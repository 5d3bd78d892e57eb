//! The phase before the control period (docs/design.md §10): identification over the `id_days`
//! days just before the control start, or, with `id_days` = 0, an RBC warm-up over the 4
//! days before it that no controller's figures include. It brings the plant to the
//! control start; the state it leaves is the same for every controller.
//!
//! [`PreControl`] is the hook: the identification phase (the adaptive controller's
//! multisine identification) implements it and hands its report (for `summary.json` under
//! `identification`) and the identified controller to the controllers' constructors.

use crate::adaptive::AdaptiveController;
use crate::controller::{PaperRbcConfig, RbcKind};
use crate::plant::{PlantMeasurement, Simulator};

use super::{
    run_closed_loop, ExperimentError, Forecast, LoopStart, Progress, RbcController, Site,
    SupervisoryController,
};

/// The time span of the phase: `n_samples` samples of `dt_s` from `t_start_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreControlSpan {
    /// First sample, s since 1 January 00:00 (the simulator's current time).
    pub t_start_s: f64,
    /// Samples to run; the control period starts right after them.
    pub n_samples: usize,
    /// Sample time, s.
    pub dt_s: f64,
    /// Samples per day.
    pub samples_per_day: usize,
    /// The experiment's seed (random initial parameters, excitation phases).
    pub seed: u64,
    /// No controller after the phase uses its estimates, report or hand-off: the phase
    /// may only drive the plant exactly as it would have (an open-loop excitation can).
    pub drive_only: bool,
}

/// What the phase leaves for the control period.
pub struct PreControlOutcome {
    /// Measurement at the control start (the last sample's end).
    pub last_measurement: PlantMeasurement,
    /// Input applied over the last sample.
    pub u_last: Vec<f64>,
    /// Report for `summary.json` under `identification`.
    pub identification: Option<serde_json::Value>,
    /// The adaptive controller after its identification samples, for LBMPC (each run
    /// continues a clone of it).
    pub handoff: Option<AdaptiveController>,
    /// Per-sample estimates of an identification phase (measured, true and estimated
    /// states), written to `identification.csv` for the estimation figure; empty otherwise.
    pub trace: Vec<crate::identification::IdentificationSample>,
}

/// Drives the plant from the simulation start to the control start.
pub trait PreControl {
    /// Name for the summary's `scenario.pre_control`.
    fn name(&self) -> &str;
    /// Advances `sim` by exactly `span.n_samples` samples.
    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError>;
}

/// A rule-based baseline drives the phase (the warm-up, and for now also the place of
/// identification).
#[derive(Debug, Clone)]
pub struct RbcPreControl {
    kind: RbcKind,
    name: String,
}

impl RbcPreControl {
    /// The phase driven by `kind`, reported as `name` (e.g. `rbc-warmup`).
    pub fn new(kind: RbcKind, name: impl Into<String>) -> Self {
        Self {
            kind,
            name: name.into(),
        }
    }
}

impl PreControl for RbcPreControl {
    fn name(&self) -> &str {
        &self.name
    }

    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        let mut rbc = RbcController::new(self.kind, env.n_zones());
        let end = drive_span(sim, env, span, &mut rbc, &self.name, progress);
        let end = end?;
        Ok(PreControlOutcome {
            last_measurement: end.measurement,
            u_last: end.u_prev,
            identification: None,
            handoff: None,
            trace: Vec::new(),
        })
    }
}

/// Drives `controller` over the span in the experiment's closed loop from a fresh
/// measurement, with the input "before" the phase at rest (coil at its setback, reheat
/// closed), reporting progress as `label`. Every pre-control phase runs through it.
pub(super) fn drive_span(
    sim: &mut Simulator,
    env: &Site,
    span: &PreControlSpan,
    controller: &mut dyn SupervisoryController,
    label: &str,
    progress: &mut dyn Progress,
) -> Result<LoopStart, ExperimentError> {
    let measurement = sim
        .measure(env)
        .map_err(|source| ExperimentError::Simulator {
            context: format!("{label}, start"),
            source,
        })?;
    let u_prev = PaperRbcConfig::default().rest_input(env.n_zones());
    let forecast = Forecast::new(env, span.t_start_s, span.dt_s, span.n_samples + 1);
    progress.start(label, span.n_samples as u64, span.samples_per_day as u64);
    let end = run_closed_loop(
        sim,
        env,
        &forecast,
        controller,
        LoopStart {
            measurement,
            u_prev,
        },
        span.n_samples,
        &mut |_| {
            progress.advance(1);
            Ok(())
        },
    );
    progress.finish(end.is_ok());
    end
}
