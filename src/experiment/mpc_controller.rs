//! The economic MPC as a supervisory controller of the experiment: EXMPC (the plant's own
//! equations and the true state). The learned-model variant (LBMPC) plugs in the same way
//! with the MHE's estimate.

use std::sync::Arc;

use super::{
    ControllerError, ControllerSetup, Decision, ForecastView, InstanceDump, RbcController,
    SampleContext, SolveStats, SupervisoryController,
};
use crate::building::Building;
use crate::controller::RbcKind;
use crate::mpc::{
    EconomicMpc, InputSource, ModelKind, MpcForecast, MpcInput, MpcInstance, MpcSettings, MpcStep,
};
use crate::plant::PlantModel;

/// EXMPC's forecast: the plant's data vector [T_amb, I_facade, Q_occ, Q_other = 0] at every
/// node (Q_other is unmeasured, so the exact-model MPC does not know it either).
pub fn plant_forecast(view: &ForecastView<'_>) -> MpcForecast {
    let nodes = 0..view.n_nodes();
    MpcForecast {
        disturbances: nodes
            .clone()
            .map(|l| {
                let mut d = vec![view.t_amb_c(l)];
                d.extend_from_slice(view.facade_w_per_m2(l));
                d.extend_from_slice(view.q_occ_w(l));
                d.resize(d.len() + view.n_zones(), 0.0);
                d
            })
            .collect(),
        comfort_c: comfort_nodes(view),
        t_sc_upper_c: view.t_sc_upper_strict_nodes_c().to_vec(),
    }
}

/// The strict comfort band (T_heat, T_cool) at every node of a forecast.
pub fn comfort_nodes(view: &ForecastView<'_>) -> Vec<(f64, f64)> {
    view.comfort_band_strict_nodes()
        .iter()
        .map(|b| (b.t_heat_c, b.t_cool_c))
        .collect()
}

fn other(e: impl std::error::Error + Send + Sync + 'static) -> ControllerError {
    ControllerError::Other(Box::new(e))
}

/// An economic MPC that writes its problem instances during a run (`--dump-instances`):
/// every K-th step, with the warm start it began from and its result.
pub(super) struct RecordedMpc {
    pub(super) mpc: EconomicMpc,
    building: Building,
    model: ModelKind,
    prefix: &'static str,
    dump: Option<InstanceDump>,
}

impl RecordedMpc {
    pub(super) fn new(
        mpc: EconomicMpc,
        setup: &ControllerSetup<'_>,
        model: ModelKind,
        prefix: &'static str,
    ) -> Result<Self, ControllerError> {
        if let Some(d) = setup.dump_instances {
            std::fs::create_dir_all(&d.dir).map_err(other)?;
        }
        Ok(Self {
            mpc,
            building: setup.env.building().clone(),
            model,
            prefix,
            dump: setup.dump_instances.cloned(),
        })
    }

    /// One MPC step at sample `k` (time `t_s`), recorded if it is due.
    pub(super) fn step(
        &mut self,
        k: usize,
        t_s: f64,
        input: &MpcInput<'_>,
        max_iter: Option<u32>,
    ) -> Result<MpcStep, ControllerError> {
        let dump = self
            .dump
            .as_ref()
            .filter(|d| k.is_multiple_of(d.every.max(1)));
        let warm_start = dump.and_then(|_| self.mpc.next_warm_start());
        let step = match max_iter {
            None => self.mpc.step(input).map_err(other)?,
            Some(m) => {
                // A forced solver failure: this solve only, with a tiny iteration limit.
                let saved = self.mpc.settings().clone();
                let mut limited = saved.clone();
                limited.ipopt = limited.ipopt.max_iter(m);
                self.mpc.set_settings(limited);
                let step = self.mpc.step(input);
                self.mpc.set_settings(saved);
                step.map_err(other)?
            }
        };
        if let Some(d) = dump {
            let inst = MpcInstance::new(
                &self.building,
                self.model.clone(),
                self.mpc.settings(),
                t_s,
                input,
                warm_start.as_ref().filter(|_| step.warm),
                Some(&step),
            );
            inst.write(d.dir.join(format!("{}-{k:05}.json", self.prefix)))
                .map_err(other)?;
        }
        Ok(step)
    }
}

/// The exact-model MPC: plant equations, true plant state, RBC as the last fallback.
pub struct ExmpcController {
    mpc: RecordedMpc,
    fallback: RbcController,
}

impl ExmpcController {
    /// EXMPC for the experiment's plant with `settings`.
    pub fn new(
        setup: &ControllerSetup<'_>,
        settings: MpcSettings,
    ) -> Result<Self, ControllerError> {
        let model = Arc::new(PlantModel::new(setup.plant_params.clone()));
        let mpc = EconomicMpc::new(model, settings).map_err(other)?;
        Ok(Self {
            mpc: RecordedMpc::new(mpc, setup, ModelKind::Plant, "exmpc")?,
            fallback: RbcController::new(RbcKind::Paper, setup.env.n_zones()),
        })
    }
}

impl SupervisoryController for ExmpcController {
    fn name(&self) -> &str {
        "exmpc"
    }

    fn horizon(&self) -> usize {
        self.mpc.mpc.settings().horizon
    }

    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let forecast = plant_forecast(&ctx.forecast);
        let input = MpcInput {
            xc: &ctx.measurement.state,
            xd: &[],
            params: &[],
            u_prev: ctx.u_prev,
            forecast: &forecast,
        };
        let step = self
            .mpc
            .step(ctx.k, ctx.t_s, &input, ctx.solver_faults.mpc_max_iter)?;
        decision_from_step(step, &mut self.fallback, ctx)
    }
}

/// The input to apply after an MPC step: its optimal input, the shifted previous plan, or
/// (with no plan left) the RBC's input; with the solve's statistics and the reason for any
/// fallback.
pub(super) fn decision_from_step(
    step: MpcStep,
    rbc: &mut RbcController,
    ctx: &SampleContext<'_>,
) -> Result<Decision, ControllerError> {
    let stats = SolveStats {
        wall_ms: step.wall_time.as_secs_f64() * 1e3,
        iterations: step.iterations,
        status: format!("{:?}", step.status),
        warm: step.warm,
    };
    let (u, fallback) = match (step.u, step.source) {
        (Some(u), InputSource::Optimal) => (u, None),
        (Some(u), InputSource::ShiftedPlan(age)) => (
            u,
            Some(format!(
                "{:?}: previous plan, {age} sample(s) old",
                step.status
            )),
        ),
        _ => {
            let d = rbc.decide(ctx)?;
            (
                d.u,
                Some(format!("{:?}: no plan left, RBC input", step.status)),
            )
        }
    };
    Ok(Decision {
        u,
        mpc: Some(stats),
        mhe: None,
        fallback,
    })
}
