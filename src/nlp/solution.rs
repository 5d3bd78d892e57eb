//! What a solve returns (an owned copy of Ipopt's final iterate) and how a solve starts.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::{LdlStats, LinearSolver, SolveStatus};

/// Which user callback an event came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Callback {
    /// `Nlp::objective`.
    Objective,
    /// `Nlp::gradient`.
    Gradient,
    /// `Nlp::constraints`.
    Constraints,
    /// `Nlp::jacobian_values`.
    Jacobian,
    /// `Nlp::hessian_values`.
    Hessian,
    /// The per-solve intermediate callback of [`SolveControl`](super::SolveControl).
    Intermediate,
}

impl std::fmt::Display for Callback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Callback::Objective => "objective",
            Callback::Gradient => "gradient",
            Callback::Constraints => "constraints",
            Callback::Jacobian => "jacobian",
            Callback::Hessian => "hessian",
            Callback::Intermediate => "intermediate callback",
        })
    }
}

/// One failed evaluation: an `Err` from the `Nlp`, or a non-finite value it returned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EvalFailure {
    /// The callback that failed.
    pub callback: Callback,
    /// The `Nlp`'s message, or which value was not finite.
    pub message: String,
    /// Last iteration reported before the failure (`None` before iteration 0).
    pub iteration: Option<usize>,
}

impl std::fmt::Display for EvalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.iteration {
            Some(k) => write!(
                f,
                "{} (after iteration {k}): {}",
                self.callback, self.message
            ),
            None => write!(f, "{} (at the start): {}", self.callback, self.message),
        }
    }
}

/// Progress of one Ipopt iteration, as passed to the intermediate callback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationInfo {
    /// Iteration number (0 is the starting point); counts restoration iterations too.
    pub iteration: usize,
    /// Unscaled objective f(x) (of the restoration problem while `restoration`).
    pub objective: f64,
    /// Primal infeasibility (scaled constraint violation).
    pub inf_pr: f64,
    /// Dual infeasibility (scaled).
    pub inf_du: f64,
    /// Barrier parameter μ.
    pub mu: f64,
    /// ‖d‖∞ of the primal step.
    pub d_norm: f64,
    /// Hessian regularisation δ_w (0 if none).
    pub regularization: f64,
    /// Dual step size.
    pub alpha_du: f64,
    /// Primal step size.
    pub alpha_pr: f64,
    /// Number of line-search trials.
    pub ls_trials: usize,
    /// True inside the feasibility restoration phase.
    pub restoration: bool,
}

/// Primal point and all multipliers, as returned by a solve, for warm-starting the next.
/// Serialisable because instance files and saved MPC/MHE states carry one
/// (`docs/instances.md`); the field names are that JSON's keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarmStart {
    /// Primal point x, length n.
    pub x: Vec<f64>,
    /// Constraint multipliers λ (Ipopt's `mult_g`), length m.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers z_L ≥ 0, length n.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers z_U ≥ 0, length n.
    pub z_upper: Vec<f64>,
}

/// How a solve starts.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum StartPoint {
    /// From `Nlp::initial_point`, multipliers initialised by Ipopt.
    #[default]
    Cold,
    /// From a given primal point, multipliers initialised by Ipopt (no warm-start options).
    Primal(Vec<f64>),
    /// From a primal point with all multipliers (`warm_start_init_point yes` and the
    /// [`WarmStartOptions`](super::WarmStartOptions)).
    Warm(WarmStart),
}

/// Owned result of one solve: Ipopt's final iterate whatever the status.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Grouped outcome.
    pub status: SolveStatus,
    /// Ipopt's raw `ApplicationReturnStatus` code.
    pub ipopt_code: i32,
    /// Final primal point x.
    pub x: Vec<f64>,
    /// Constraint multipliers λ (`mult_g`); Ipopt's sign convention: ∇f + Jᵀλ − z_L + z_U = 0.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers z_L.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers z_U.
    pub z_upper: Vec<f64>,
    /// Constraint values g(x).
    pub g: Vec<f64>,
    /// Objective f(x) (NaN if Ipopt never evaluated one, e.g. an invalid option).
    pub objective: f64,
    /// Iterations, from the last intermediate-callback report (0 if none came).
    pub iterations: usize,
    /// The last iteration's report, if any.
    pub last_iteration: Option<IterationInfo>,
    /// Wall time of `IpoptSolve` itself.
    pub solve_time: Duration,
    /// Time spent waiting for the process-wide Ipopt lock before the solve.
    pub lock_wait: Duration,
    /// The first failed evaluations (at most [`MAX_RECORDED_FAILURES`]).
    pub eval_failures: Vec<EvalFailure>,
    /// Number of failed evaluations in total.
    pub eval_failure_count: usize,
    /// Callback counts and times, set-up and solve time.
    pub stats: SolveStats,
}

/// Calls of one user callback during a solve and the wall time spent in them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CallStats {
    /// Number of calls (structure calls of the Jacobian and Hessian included).
    pub calls: usize,
    /// Wall time inside the callback (our code, not Ipopt's).
    pub time: Duration,
}

/// Where the time of one solve went: our evaluation callbacks versus Ipopt's own work.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveStats {
    /// `Nlp::objective`.
    pub objective: CallStats,
    /// `Nlp::gradient`.
    pub gradient: CallStats,
    /// `Nlp::constraints`.
    pub constraints: CallStats,
    /// `Nlp::jacobian_values` (and the structure call).
    pub jacobian: CallStats,
    /// `Nlp::hessian_values` (and the structure call).
    pub hessian: CallStats,
    /// Before `IpoptSolve`: reading and validating the structure, copying the start,
    /// creating the Ipopt problem and applying the options (lock wait excluded).
    pub setup: Duration,
    /// Wall time of `IpoptSolve` (callbacks included).
    pub solve: Duration,
    /// The linear solver Ipopt was asked to use (`None` for a `linear_solver` value this
    /// crate does not know, and in a default-constructed value).
    pub linear_solver: Option<LinearSolver>,
    /// The work of this crate's LDLᵀ when it was the linear solver (zero otherwise): part
    /// of [`ipopt_time`](Self::ipopt_time).
    pub ldl: LdlStats,
}

impl SolveStats {
    /// The five evaluation callbacks as (name, stats).
    pub fn callbacks(&self) -> [(&'static str, CallStats); 5] {
        [
            ("objective", self.objective),
            ("gradient", self.gradient),
            ("constraints", self.constraints),
            ("jacobian", self.jacobian),
            ("hessian", self.hessian),
        ]
    }

    /// Total time in our evaluation callbacks.
    pub fn callback_time(&self) -> Duration {
        self.callbacks().iter().map(|(_, c)| c.time).sum()
    }

    /// Time inside `IpoptSolve` that was not spent in our callbacks (Ipopt's linear
    /// algebra, line search, the trampolines' checks).
    pub fn ipopt_time(&self) -> Duration {
        self.solve.saturating_sub(self.callback_time())
    }

    /// Set-up plus solve: the wall time of the `solve` call without the lock wait.
    pub fn total(&self) -> Duration {
        self.setup + self.solve
    }

    pub(crate) fn slot(&mut self, cb: Callback) -> Option<&mut CallStats> {
        match cb {
            Callback::Objective => Some(&mut self.objective),
            Callback::Gradient => Some(&mut self.gradient),
            Callback::Constraints => Some(&mut self.constraints),
            Callback::Jacobian => Some(&mut self.jacobian),
            Callback::Hessian => Some(&mut self.hessian),
            Callback::Intermediate => None,
        }
    }
}

/// How many evaluation failures a [`Solution`] keeps verbatim.
pub const MAX_RECORDED_FAILURES: usize = 32;

impl Solution {
    /// The primal point and multipliers, to warm-start a related solve.
    pub fn warm_start(&self) -> WarmStart {
        WarmStart {
            x: self.x.clone(),
            lambda: self.lambda.clone(),
            z_lower: self.z_lower.clone(),
            z_upper: self.z_upper.clone(),
        }
    }
}
