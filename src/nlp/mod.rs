//! Nonlinear programming through Ipopt: the `Nlp` trait, a safe solver, derivative checks.
//!
//! [`IpoptSolver`] (or the function [`solve`]) hands an [`Nlp`] to Ipopt 3.11 with typed
//! [`IpoptOptions`], cold or warm [`StartPoint`]s and a per-solve [`SolveControl`]
//! (intermediate callback, wall-clock deadline), and returns an owned [`Solution`] with a
//! grouped [`SolveStatus`]. All Ipopt calls are serialised by one process-wide lock (see
//! [`solver`]); use processes for parallel solves.

mod callbacks;
mod check;
mod error;
mod forward;
mod ipopt_check;
pub mod ldl;
mod options;
mod problem;
mod solution;
pub mod solver;
mod status;
mod structure;

pub use callbacks::IterationCallback;
pub use check::{check_derivatives, BlockErrors, DerivativeReport, FdSettings};
pub use error::{Matrix, SolveError, SparsityError};
pub use ipopt_check::{
    ipopt_derivative_test, parse_derivative_log, DerivativeTestOrder, IpoptDerivativeReport,
    IpoptDerivativeTest,
};
pub use ldl::ma27::{ma27_available, LdlStats};
pub use options::{
    HessianApproximation, IpoptOptions, LinearSolver, MuStrategy, OptionValue, OutputFile,
    WarmStartOptions, IPOPT_DEFAULT_BOUND_INF, SOLVER_OWNED_OPTIONS,
};
pub use problem::{Bounds, EvalError, EvalResult, Nlp, NlpDims, Sparsity};
pub use solution::{
    CallStats, Callback, EvalFailure, IterationInfo, Solution, SolveStats, StartPoint, WarmStart,
    MAX_RECORDED_FAILURES,
};
pub use solver::{solve, validate_options, IpoptSolver, SolveControl, IPOPT_LOCK};
pub use status::{Limit, SolveStatus, Stall};
