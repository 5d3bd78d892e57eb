//! Errors of the Ipopt layer: a problem that cannot be handed to Ipopt, an option Ipopt
//! rejects, or user code that panicked. A solve that Ipopt runs and ends badly is not an
//! error but a [`Solution`](super::Solution) with its [`SolveStatus`](super::SolveStatus).

use std::path::PathBuf;

use thiserror::Error;

use super::{Callback, EvalFailure, LinearSolver};

/// Which sparse matrix a pattern belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Matrix {
    /// The constraint Jacobian (m × n).
    Jacobian,
    /// The lower triangle of the Lagrangian Hessian (n × n).
    Hessian,
}

impl std::fmt::Display for Matrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Matrix::Jacobian => "Jacobian",
            Matrix::Hessian => "Hessian",
        })
    }
}

/// A declared sparsity pattern that Ipopt cannot take.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SparsityError {
    /// `rows` and `cols` differ in length.
    #[error("{matrix} pattern: {rows} row indices but {cols} column indices")]
    LengthMismatch {
        /// Matrix concerned.
        matrix: Matrix,
        /// Length of `rows`.
        rows: usize,
        /// Length of `cols`.
        cols: usize,
    },
    /// An index lies outside the matrix.
    #[error("{matrix} pattern: entry {entry} at ({row}, {col}) is outside the {n_rows} x {n_cols} matrix")]
    OutOfRange {
        /// Matrix concerned.
        matrix: Matrix,
        /// Position of the entry in the pattern.
        entry: usize,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
        /// Number of rows of the matrix.
        n_rows: usize,
        /// Number of columns of the matrix.
        n_cols: usize,
    },
    /// A Hessian entry above the diagonal (Ipopt wants the lower triangle only).
    #[error("Hessian pattern: entry {entry} at ({row}, {col}) is above the diagonal; give the lower triangle (row >= col)")]
    UpperTriangle {
        /// Position of the entry in the pattern.
        entry: usize,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
    },
    /// The same (row, col) appears twice.
    #[error("{matrix} pattern: entries {first} and {second} are both ({row}, {col})")]
    Duplicate {
        /// Matrix concerned.
        matrix: Matrix,
        /// Position of the first occurrence.
        first: usize,
        /// Position of the second occurrence.
        second: usize,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// Ipopt's C interface refuses an empty Jacobian when m > 0.
    #[error("Jacobian pattern is empty but there are {n_cons} constraints; Ipopt's C interface needs at least one nonzero")]
    EmptyJacobian {
        /// Number of constraints.
        n_cons: usize,
    },
    /// More nonzeros than Ipopt's 32-bit indices can count.
    #[error("{matrix} pattern has {nnz} nonzeros, more than Ipopt's 32-bit index allows")]
    TooLarge {
        /// Matrix concerned.
        matrix: Matrix,
        /// Number of nonzeros.
        nnz: usize,
    },
}

/// Why a problem could not be solved (or checked) at all.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    /// A sparsity pattern is malformed.
    #[error(transparent)]
    Sparsity(#[from] SparsityError),
    /// A vector has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    Dimension {
        /// Which vector, e.g. "x_lower" or "warm start lambda".
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// Ipopt needs at least one variable, and at most `i32::MAX` of anything.
    #[error(
        "problem size {what} = {value} is not supported by Ipopt (1 <= n, n and m <= i32::MAX)"
    )]
    Size {
        /// "n_vars" or "n_cons".
        what: &'static str,
        /// The size.
        value: usize,
    },
    /// A bound is NaN or lower > upper.
    #[error("bounds on {what}[{index}]: lower {lower} and upper {upper} are inconsistent")]
    InvalidBound {
        /// "x" or "g".
        what: &'static str,
        /// Index of the variable or constraint.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A start vector holds a NaN or infinity.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFiniteStart {
        /// Which vector.
        what: &'static str,
        /// Index of the entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Ipopt rejected an option (unknown name, wrong type, or value out of range).
    #[error(
        "Ipopt rejected option {name} = {value}: unknown name, wrong type or value out of range"
    )]
    Option {
        /// Option name.
        name: String,
        /// The value, as written.
        value: String,
    },
    /// An option name or string value contains a NUL byte.
    #[error("option {name} contains a NUL byte")]
    OptionNul {
        /// Option name (lossy).
        name: String,
    },
    /// An option the solver sets itself was given.
    #[error(
        "option {name} is set by the solver from the start point; pass a StartPoint::Warm instead"
    )]
    ReservedOption {
        /// Option name.
        name: String,
    },
    /// `CreateIpoptProblem` returned NULL.
    #[error("Ipopt could not create the problem (n = {n_vars}, m = {n_cons})")]
    CreateFailed {
        /// Number of variables.
        n_vars: usize,
        /// Number of constraints.
        n_cons: usize,
    },
    /// The requested Ipopt output file could not be opened.
    #[error("Ipopt could not open output file {path:?}")]
    OutputFile {
        /// The path.
        path: PathBuf,
    },
    /// User code panicked inside a callback; the solve was stopped.
    #[error("panic in {callback}: {message}")]
    Panic {
        /// The callback that panicked.
        callback: Callback,
        /// The panic message, if it was a string.
        message: String,
    },
    /// This crate's linear solver failed inside Ipopt (a panic, or factor state it could
    /// not find); Ipopt was told of a fatal error and the solve's result is not used.
    #[error("linear solver {solver}: {message}")]
    LinearSolver {
        /// Which linear solver.
        solver: LinearSolver,
        /// What went wrong.
        message: String,
    },
    /// An evaluation failed where the derivative checker needed it.
    #[error("evaluation failed: {0}")]
    Evaluation(EvalFailure),
    /// Ipopt's derivative checker did not produce the expected report.
    #[error("Ipopt derivative test: {reason}")]
    DerivativeTest {
        /// What went wrong.
        reason: String,
    },
}
