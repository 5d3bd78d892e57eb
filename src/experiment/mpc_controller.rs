//! The economic MPC as a supervisory controller of the experiment: EXMPC (the plant's own
//! equations and the true state), and what LBMPC's adapter shares with it: the instance
//! recorder, the solve figures and the fallback reasons.

use std::sync::Arc;

use super::{
    ControllerError, ControllerSetup, Decision, InstanceDump, RbcController, SampleContext,
    SolveReport, SupervisoryController,
};
use crate::building::Building;
use crate::controller::RbcKind;
use crate::mpc::{
    EconomicMpc, InputSource, ModelKind, MpcInput, MpcInstance, MpcSettings, MpcStep,
};
use crate::nlp::WarmStart;
use crate::plant::PlantModel;

fn other(e: impl std::error::Error + Send + Sync + 'static) -> ControllerError {
    ControllerError::Other(Box::new(e))
}

/// Writes an MPC's problem instances during a run (`--dump-instances`): every K-th step,
/// with the warm start it began from and its result.
pub(super) struct InstanceRecorder {
    building: Building,
    model: ModelKind,
    prefix: &'static str,
    dump: Option<InstanceDump>,
}

impl InstanceRecorder {
    pub(super) fn new(
        setup: &ControllerSetup<'_>,
        model: ModelKind,
        prefix: &'static str,
    ) -> Result<Self, ControllerError> {
        if let Some(d) = setup.dump_instances {
            std::fs::create_dir_all(&d.dir).map_err(other)?;
        }
        Ok(Self {
            building: setup.env.building().clone(),
            model,
            prefix,
            dump: setup.dump_instances.cloned(),
        })
    }

    /// Whether sample `k`'s instance is to be written (then take the warm start first).
    pub(super) fn due(&self, k: usize) -> bool {
        self.dump
            .as_ref()
            .is_some_and(|d| k.is_multiple_of(d.every.max(1)))
    }

    /// Writes sample `k`'s instance if it is due; `warm_start` is the one the step began
    /// from (taken before it).
    pub(super) fn record(
        &self,
        k: usize,
        t_s: f64,
        settings: &MpcSettings,
        input: &MpcInput<'_>,
        warm_start: Option<&WarmStart>,
        step: &MpcStep,
    ) -> Result<(), ControllerError> {
        let Some(d) = self.dump.as_ref().filter(|_| self.due(k)) else {
            return Ok(());
        };
        let inst = MpcInstance::new(
            &self.building,
            self.model.clone(),
            settings,
            t_s,
            input,
            warm_start.filter(|_| step.warm),
            Some(step),
        );
        inst.write(d.dir.join(format!("{}-{k:05}.json", self.prefix)))
            .map_err(other)
    }
}

/// The exact-model MPC: plant equations, true plant state, RBC as the last fallback.
pub struct ExmpcController {
    mpc: EconomicMpc,
    recorder: InstanceRecorder,
    fallback: RbcController,
}

impl ExmpcController {
    /// EXMPC for the experiment's plant with `settings`.
    pub fn new(
        setup: &ControllerSetup<'_>,
        settings: MpcSettings,
    ) -> Result<Self, ControllerError> {
        let model = Arc::new(PlantModel::new(setup.plant_params.clone()));
        Ok(Self {
            mpc: EconomicMpc::new(model, settings).map_err(other)?,
            recorder: InstanceRecorder::new(setup, ModelKind::Plant, "exmpc")?,
            fallback: RbcController::new(RbcKind::Paper, setup.env.n_zones()),
        })
    }
}

impl SupervisoryController for ExmpcController {
    fn name(&self) -> &str {
        "exmpc"
    }

    fn horizon(&self) -> usize {
        self.mpc.settings().horizon
    }

    fn settings_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(self.mpc.settings()).ok()
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let forecast = ctx.forecast.plant_mpc_forecast();
        let input = MpcInput {
            xc: &ctx.measurement.state,
            xd: &[],
            params: &[],
            u_prev: ctx.u_prev,
            forecast: &forecast,
        };
        let warm_start = self
            .recorder
            .due(ctx.k)
            .then(|| self.mpc.next_warm_start())
            .flatten();
        let step = self
            .mpc
            .step_limited(&input, ctx.solver_faults.mpc_max_iter)
            .map_err(other)?;
        self.recorder.record(
            ctx.k,
            ctx.t_s,
            self.mpc.settings(),
            &input,
            warm_start.as_ref(),
            &step,
        )?;
        let fallback = fallback_reason(&step);
        let stats = mpc_stats(&step);
        let u = match step.u {
            Some(u) => u,
            None => self.fallback.decide(ctx)?.u,
        };
        Ok(Decision {
            u,
            mpc: Some(stats),
            mhe: None,
            fallback,
        })
    }
}

/// An MPC step's figures for the per-sample statistics.
pub(super) fn mpc_stats(step: &MpcStep) -> SolveReport {
    SolveReport {
        wall_ms: step.wall_time.as_secs_f64() * 1e3,
        iterations: step.iterations,
        status: format!("{:?}", step.status),
        warm: step.warm,
    }
}

/// Why an MPC step's input is a fallback (the shifted previous plan, or with no plan left
/// the RBC's input), or `None` for its optimal input.
pub(super) fn fallback_reason(step: &MpcStep) -> Option<String> {
    match step.source {
        InputSource::Optimal => None,
        InputSource::ShiftedPlan(age) => Some(format!(
            "{:?}: previous plan, {age} sample(s) old",
            step.status
        )),
        InputSource::NoPlan => Some(format!("{:?}: no plan left, RBC input", step.status)),
    }
}
