//! Economic MPC (docs/design.md §8): one controller over the generic transcription, used with
//! the learned model and its estimated state (LBMPC) and with the plant model and the true
//! state (EXMPC).

mod instance;
mod problem;
mod settings;

use std::sync::Arc;
use std::time::{Duration, Instant};

pub use instance::{
    InstanceError, InstanceInput, InstanceSolution, ModelKind, MpcInstance, MPC_INSTANCE_SCHEMA,
};
pub use problem::{MpcProblem, OutputLimit, J_PER_KWH};
pub use settings::{narrow_band, MpcSettings, NodeStates, MAX_ELEMENTS_PER_SAMPLE};

use crate::model::HvacModel;
use crate::nlp::{self, SolveControl, SolveStats, SolveStatus, StartPoint, WarmStart};
use crate::transcription::{rk4_substeps, simulate, TranscriptionError};

/// Longest RK4 step of the simulated starting points (cold guess, warm-start repair), s;
/// also the step of a plant loop that simulates the model the way the MPC guesses.
pub const GUESS_MAX_STEP_S: f64 = 30.0;

/// How far below the coming T_sc limit a starting point's T_cs is put, K (the coil's
/// supply settles near its setpoint within a sample).
pub const GUESS_T_SC_MARGIN_K: f64 = 0.5;

/// What the MPC knows about the next N samples.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MpcForecast {
    /// The model's disturbance vector at nodes 0..=N.
    pub disturbances: Vec<Vec<f64>>,
    /// Comfort band (T_heat, T_cool) in °C at nodes 0..=N, the stricter of the two values
    /// at a node where the band changes.
    pub comfort_c: Vec<(f64, f64)>,
    /// Upper limit T_sc^u in °C at nodes 0..=N.
    pub t_sc_upper_c: Vec<f64>,
}

/// The state and model data of one MPC solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcInput<'a> {
    /// Continuous states at t_k (true plant state for EXMPC, estimate for LBMPC).
    pub xc: &'a [f64],
    /// Discrete states at t_k.
    pub xd: &'a [f64],
    /// Model parameters (empty for the plant model).
    pub params: &'a [f64],
    /// The input applied over the previous interval, u_{k−1}.
    pub u_prev: &'a [f64],
    /// Forecast over the horizon.
    pub forecast: &'a MpcForecast,
}

/// Where the input to apply came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputSource {
    /// The first input of this solve's optimal plan.
    Optimal,
    /// The solve failed: the previous plan, shifted by this many samples.
    ShiftedPlan(usize),
    /// The solve failed and no plan is left: the caller must apply its fallback (the RBC).
    NoPlan,
}

/// Outcome of one MPC step.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcStep {
    /// Input to apply, u_k = [T_cs, T_zs,1..n]; `None` with `InputSource::NoPlan`.
    pub u: Option<Vec<f64>>,
    /// Where `u` came from.
    pub source: InputSource,
    /// Ipopt's status of this solve.
    pub status: SolveStatus,
    /// Raw Ipopt code.
    pub ipopt_code: i32,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Wall time of the whole step (set-up, solve, extraction).
    pub wall_time: Duration,
    /// Objective value (kWh-equivalent).
    pub objective: f64,
    /// Whether the solve was warm-started.
    pub warm: bool,
    /// Planned inputs u_k..u_{k+N−1} (of this solve, successful or not).
    pub plan: Vec<Vec<f64>>,
    /// Predicted zone temperatures at nodes 1..=N.
    pub predicted_zones_c: Vec<Vec<f64>>,
    /// The solver's error when it could not run at all (a bad problem, a panic).
    pub error: Option<String>,
    /// Where the solve's time went (callbacks versus Ipopt), when it ran.
    pub stats: Option<SolveStats>,
}

/// Errors that stop an MPC from being built or stepped (not solver failures: those are
/// handled by the fallback and reported in `MpcStep`).
#[derive(Debug, thiserror::Error)]
pub enum MpcError {
    /// The transcription could not be built.
    #[error(transparent)]
    Transcription(#[from] TranscriptionError),
    /// An input has the wrong shape.
    #[error("MPC input `{what}` has length {got}, expected {want}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length expected.
        want: usize,
    },
    /// A setting is out of range.
    #[error("MPC setting `{field}` = {value}: {reason}")]
    Setting {
        /// Which setting.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        reason: String,
    },
    /// A settings change would change the NLP's shape (build a new MPC for that).
    #[error(
        "MPC settings change (horizon, degree, elements per sample, merged nodes) {built:?} -> \
         {asked:?}: \
         the problem shape is fixed when the MPC is built"
    )]
    ShapeChange {
        /// The shape the MPC was built with.
        built: (usize, usize, usize, bool),
        /// The shape asked for.
        asked: (usize, usize, usize, bool),
    },
    /// An input is not finite.
    #[error("MPC input `{what}` is not finite at index {index}")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// The first bad index.
        index: usize,
    },
}

/// What an MPC carries from one sample to the next (warm start and fallback plan).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MpcSnapshot {
    /// The last solution (or a start to use as it is, if `unshifted`).
    pub warm: Option<WarmStart>,
    /// True when `warm` is a start rather than a solution to shift.
    pub unshifted: bool,
    /// The last successful plan.
    pub plan: Vec<Vec<f64>>,
    /// Samples since that plan was made.
    pub plan_age: usize,
}

/// The economic MPC with its warm start and fallback plan (a clone continues exactly
/// like the original: the adaptive controller is handed over that way).
#[derive(Clone)]
pub struct EconomicMpc {
    model: Arc<dyn HvacModel>,
    settings: MpcSettings,
    problem: MpcProblem,
    warm: Option<WarmStart>,
    /// True when `warm` is a start to use as it is rather than a solution to shift.
    unshifted: bool,
    plan: Vec<Vec<f64>>,
    plan_age: usize,
}

impl EconomicMpc {
    /// Builds the MPC's NLP once for `model` and `settings`.
    pub fn new(model: Arc<dyn HvacModel>, mut settings: MpcSettings) -> Result<Self, MpcError> {
        settings.validate()?;
        // Fixed now, so that the settings (and instances written from them) name the form.
        settings.node_states = settings.node_states.resolve(&settings.ipopt);
        let mut problem = MpcProblem::new(model.as_ref(), &settings)?;
        problem.set_input_bounds(settings.t_cs_bounds_c, settings.t_zs_bounds_c);
        Ok(Self {
            model,
            settings,
            problem,
            warm: None,
            unshifted: false,
            plan: Vec::new(),
            plan_age: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// Replaces the settings that can change between solves (weights and bounds are
    /// loaded each step). The shape — horizon, degree, elements, node form — is fixed when
    /// the MPC is built: a change of it is an error, and the settings stay as they were.
    pub fn set_settings(&mut self, mut settings: MpcSettings) -> Result<(), MpcError> {
        settings.validate()?;
        settings.node_states = settings.node_states.resolve(&settings.ipopt);
        if settings.shape() != self.settings.shape() {
            return Err(MpcError::ShapeChange {
                built: self.settings.shape(),
                asked: settings.shape(),
            });
        }
        self.problem
            .set_input_bounds(settings.t_cs_bounds_c, settings.t_zs_bounds_c);
        self.settings = settings;
        Ok(())
    }

    /// The underlying problem (for instance files, derivative checks and sizes).
    pub fn problem(&self) -> &MpcProblem {
        &self.problem
    }

    /// Mutable access to the problem, e.g. to narrow input bounds (a trust region).
    pub fn problem_mut(&mut self) -> &mut MpcProblem {
        &mut self.problem
    }

    /// The warm start the next step will begin from (already shifted to it), if any.
    pub fn next_warm_start(&self) -> Option<WarmStart> {
        let w = self.warm.as_ref()?;
        let nlp = &self.problem.nlp;
        Some(WarmStart {
            x: nlp.shift_vars(&w.x),
            lambda: nlp.shift_rows(&w.lambda),
            z_lower: nlp.shift_vars(&w.z_lower),
            z_upper: nlp.shift_vars(&w.z_upper),
        })
    }

    /// Replaces the stored solution the next warm start is shifted from. The given start is
    /// used as it is by the next step (it is not shifted again).
    pub fn set_warm_start(&mut self, start: Option<WarmStart>) {
        self.warm = start;
        self.unshifted = self.warm.is_some();
    }

    /// The state carried between samples.
    pub fn snapshot(&self) -> MpcSnapshot {
        MpcSnapshot {
            warm: self.warm.clone(),
            unshifted: self.unshifted,
            plan: self.plan.clone(),
            plan_age: self.plan_age,
        }
    }

    /// Continues from a snapshot taken of an MPC with the same model and settings. A warm
    /// start whose sizes do not fit this MPC's NLP (taken in another layout, e.g. the other
    /// [`NodeStates`] form after the linear solver changed) is dropped: the next solve
    /// starts cold.
    pub fn restore(&mut self, s: MpcSnapshot) {
        let dims = crate::nlp::Nlp::dims(&self.problem.nlp);
        let fits = |w: &WarmStart| {
            w.x.len() == dims.n_vars
                && w.lambda.len() == dims.n_cons
                && w.z_lower.len() == dims.n_vars
                && w.z_upper.len() == dims.n_vars
        };
        self.warm = s.warm.filter(fits);
        self.unshifted = s.unshifted;
        self.plan = s.plan;
        self.plan_age = s.plan_age;
    }

    /// Forgets the warm start and the fallback plan.
    pub fn reset(&mut self) {
        self.warm = None;
        self.plan.clear();
        self.plan_age = 0;
    }

    /// Loads the data of one sample into the NLP.
    pub fn load(&mut self, input: &MpcInput<'_>) -> Result<(), MpcError> {
        let dims = self.model.dims();
        let n_nodes = self.settings.horizon + 1;
        check("xc", input.xc, dims.n_xc)?;
        check("xd", input.xd, dims.n_xd)?;
        check("params", input.params, dims.n_p)?;
        check("u_prev", input.u_prev, dims.n_u)?;
        let f = input.forecast;
        for (what, len) in [
            ("forecast.disturbances", f.disturbances.len()),
            ("forecast.comfort_c", f.comfort_c.len()),
            ("forecast.t_sc_upper_c", f.t_sc_upper_c.len()),
        ] {
            if len != n_nodes {
                return Err(MpcError::Shape {
                    what,
                    got: len,
                    want: n_nodes,
                });
            }
        }
        let p = &mut self.problem;
        for (s, &v) in p.nlp.layout().xc_node(0).to_vec().iter().zip(input.xc) {
            p.nlp.set_value(*s, v);
        }
        for (s, &v) in p.nlp.layout().xd_node(0).to_vec().iter().zip(input.xd) {
            p.nlp.set_value(*s, v);
        }
        for (s, &v) in p.nlp.layout().params().to_vec().iter().zip(input.params) {
            p.nlp.set_value(*s, v);
        }
        for (k, d) in f.disturbances.iter().enumerate() {
            check("forecast.disturbances[k]", d, dims.n_d)?;
            p.nlp.set_disturbance(k, d);
        }
        for l in 1..n_nodes {
            p.set_node_limits(
                l,
                self.settings.planned_band(f.comfort_c[l]),
                f.t_sc_upper_c[l],
                self.settings.t_sc_min_c,
            );
        }
        p.set_previous_input(input.u_prev);
        Ok(())
    }

    /// Loads a sample's data and sets the cold-start point (for derivative checks and
    /// inspection of the NLP at a realistic point).
    pub fn load_with_cold_guess(&mut self, input: &MpcInput<'_>) -> Result<(), MpcError> {
        self.load(input)?;
        self.cold_guess(input);
        Ok(())
    }

    /// Cold-start guess: the model simulated with u_{k−1} held (T_cs kept under the
    /// horizon's T_sc limits, see `guess_from_inputs`), slacks at the violations.
    fn cold_guess(&mut self, input: &MpcInput<'_>) {
        let n_h = self.settings.horizon;
        let inputs = vec![input.u_prev.to_vec(); n_h];
        self.guess_from_inputs(input, &inputs);
    }

    /// Repairs the primal part of a warm start: states simulated under its planned
    /// inputs from the loaded initial state, slacks at the violations (inputs kept, but for
    /// T_cs above a T_sc limit, see `guess_from_inputs`).
    fn repair_warm_start(&mut self, input: &MpcInput<'_>, w: &mut WarmStart) {
        let n_h = self.settings.horizon;
        let nlp = &self.problem.nlp;
        let inputs: Vec<Vec<f64>> = (0..n_h)
            .map(|k| nlp.values(nlp.layout().input(k), &w.x))
            .collect();
        self.problem.nlp.set_initial_point(&w.x);
        self.guess_from_inputs(input, &inputs);
        w.x = crate::nlp::Nlp::initial_point(&self.problem.nlp);
    }

    /// Sets the starting point's inputs to `inputs`, with T_cs,l lowered to
    /// `T_sc^u(t_{l+1}) − GUESS_T_SC_MARGIN_K` where it is above, its states to a
    /// simulation under them, and the slacks at the resulting comfort violations.
    ///
    /// Why the T_cs cap: at 03:00 the horizon first reaches the 07:00 limit T_sc ≤ 20 °C;
    /// a start holding the night's T_cs of 29 °C has the coil off at every node, where an
    /// identified coil network is nearly flat in T_cs, and Ipopt's restoration phase gave
    /// up (`Infeasible`) on an NLP that has feasible points (docs/design.md §8.5).
    fn guess_from_inputs(&mut self, input: &MpcInput<'_>, inputs: &[Vec<f64>]) {
        let n_h = self.settings.horizon;
        let t_cs_lo = self.settings.t_cs_bounds_c.0;
        let inputs: Vec<Vec<f64>> = inputs
            .iter()
            .enumerate()
            .map(|(l, u)| {
                let mut u = u.clone();
                let cap = (input.forecast.t_sc_upper_c[l + 1] - GUESS_T_SC_MARGIN_K).max(t_cs_lo);
                if let Some(t_cs) = u.first_mut() {
                    *t_cs = t_cs.min(cap);
                }
                u
            })
            .collect();
        let taus = self.problem.nlp.point_taus();
        let substeps = rk4_substeps(&taus, self.settings.dt_s, GUESS_MAX_STEP_S, 4);
        let traj = simulate(
            self.model.as_ref(),
            input.xc,
            input.xd,
            &inputs,
            input.params,
            &input.forecast.disturbances,
            self.settings.dt_s,
            &taus,
            substeps,
        );
        let p = &mut self.problem;
        p.nlp.set_guess_from_trajectory(&traj);
        for (k, u) in inputs.iter().enumerate() {
            for (s, &v) in p.nlp.layout().input(k).to_vec().iter().zip(u) {
                p.nlp.set_value(*s, v);
            }
        }
        for l in 1..=n_h {
            let (lo, hi) = self.settings.planned_band(input.forecast.comfort_c[l]);
            for (i, &(s_lo, s_hi)) in p.slacks[l - 1].clone().iter().enumerate() {
                let tz = traj.xc[l][i];
                p.nlp.set_value(
                    crate::transcription::Src::Var(s_lo),
                    (lo - tz).max(0.0) + 1e-3,
                );
                p.nlp.set_value(
                    crate::transcription::Src::Var(s_hi),
                    (tz - hi).max(0.0) + 1e-3,
                );
            }
        }
    }

    /// As [`step`](Self::step), with Ipopt's iteration limit replaced by `max_iter` for
    /// this solve only (fault injection: forced solver failures).
    pub fn step_limited(
        &mut self,
        input: &MpcInput<'_>,
        max_iter: Option<u32>,
    ) -> Result<MpcStep, MpcError> {
        let Some(m) = max_iter else {
            return self.step(input);
        };
        let saved = self.settings.ipopt.clone();
        self.settings.ipopt = saved.clone().max_iter(m);
        let step = self.step(input);
        self.settings.ipopt = saved;
        step
    }

    /// One MPC step: load the data, solve (warm or cold), and choose the input to apply.
    pub fn step(&mut self, input: &MpcInput<'_>) -> Result<MpcStep, MpcError> {
        let started = Instant::now();
        self.load(input)?;
        let warm = self.settings.warm_start && self.warm.is_some();
        let options = self.settings.ipopt.clone();
        let start = match (&self.warm, warm) {
            (Some(w), true) => {
                let mut w = if self.unshifted {
                    w.clone()
                } else {
                    self.next_warm_start().expect("warm is set")
                };
                if self.settings.warm_resimulate {
                    self.repair_warm_start(input, &mut w);
                }
                StartPoint::Warm(w)
            }
            _ => {
                self.cold_guess(input);
                StartPoint::Cold
            }
        };
        let mut control = SolveControl::new();
        // A deadline too far to represent (e.g. from an instance file) is no deadline.
        if let Some(at) = self.settings.deadline.and_then(|d| started.checked_add(d)) {
            control = control.deadline(at);
        }
        let result = nlp::solve(&mut self.problem.nlp, &options, &start, control);
        let n_h = self.settings.horizon;
        let n = self.problem.n_zones;
        let error = result.as_ref().err().map(|e| e.to_string());
        let stats = result.as_ref().ok().map(|s| s.stats);
        let (status, code, iterations, objective, x) = match result {
            Ok(sol) => {
                let ok = sol.status.is_success();
                let out = (
                    sol.status,
                    sol.ipopt_code,
                    sol.iterations,
                    sol.objective,
                    sol.x.clone(),
                );
                self.warm = ok.then(|| sol.warm_start());
                self.unshifted = false;
                out
            }
            Err(_) => {
                self.warm = None;
                (
                    SolveStatus::InternalError,
                    i32::MIN,
                    0,
                    f64::NAN,
                    Vec::new(),
                )
            }
        };
        let nlp = &self.problem.nlp;
        let (plan, predicted) = if x.is_empty() {
            (Vec::new(), Vec::new())
        } else {
            let plan: Vec<Vec<f64>> = (0..n_h)
                .map(|k| nlp.values(nlp.layout().input(k), &x))
                .collect();
            let pred = (1..=n_h)
                .map(|l| nlp.values(&nlp.layout().xc_node(l)[..n], &x))
                .collect();
            (plan, pred)
        };
        let (u, source) = if status.is_success() {
            self.plan = plan.clone();
            self.plan_age = 0;
            (Some(plan[0].clone()), InputSource::Optimal)
        } else if self.plan_age + 1 < self.plan.len() {
            self.plan_age += 1;
            (
                Some(self.plan[self.plan_age].clone()),
                InputSource::ShiftedPlan(self.plan_age),
            )
        } else {
            (None, InputSource::NoPlan)
        };
        Ok(MpcStep {
            u,
            source,
            status,
            ipopt_code: code,
            iterations,
            wall_time: started.elapsed(),
            objective,
            warm,
            plan,
            predicted_zones_c: predicted,
            error,
            stats,
        })
    }
}

fn check(what: &'static str, v: &[f64], want: usize) -> Result<(), MpcError> {
    if v.len() != want {
        return Err(MpcError::Shape {
            what,
            got: v.len(),
            want,
        });
    }
    if let Some(index) = v.iter().position(|x| !x.is_finite()) {
        return Err(MpcError::NotFinite { what, index });
    }
    Ok(())
}
