//! The `Nlp` trait: what a nonlinear program must supply for Ipopt to solve it.
//!
//! minimise f(x) subject to g_L ≤ g(x) ≤ g_U, x_L ≤ x ≤ x_U, with a sparse constraint
//! Jacobian and the lower triangle of the sparse Hessian of the Lagrangian
//! σ_f ∇²f(x) + Σ_i λ_i ∇²g_i(x). Infinite bounds are written as `f64::INFINITY`.

use std::fmt;

/// Why an evaluation failed; Ipopt then backtracks (or stops, if at the starting point).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EvalError {
    /// What could not be evaluated and why, e.g. "objective: NaN at x\[12\]".
    pub message: String,
}

impl EvalError {
    /// An evaluation failure with a message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for EvalError {}

/// Result of one evaluation callback.
pub type EvalResult<T = ()> = Result<T, EvalError>;

/// Structural nonzeros of a sparse matrix as parallel (row, column) index vectors, 0-based.
///
/// For the Hessian only the lower triangle (row ≥ column) is given. Duplicate entries are
/// rejected by the solver's validation: every nonzero appears exactly once.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Sparsity {
    /// Row index of each nonzero.
    pub rows: Vec<usize>,
    /// Column index of each nonzero.
    pub cols: Vec<usize>,
}

impl Sparsity {
    /// An empty pattern with room for `nnz` entries.
    pub fn with_capacity(nnz: usize) -> Self {
        Self {
            rows: Vec::with_capacity(nnz),
            cols: Vec::with_capacity(nnz),
        }
    }

    /// Appends one nonzero.
    pub fn push(&mut self, row: usize, col: usize) {
        self.rows.push(row);
        self.cols.push(col);
    }

    /// Number of nonzeros.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }
}

/// Dimensions of an NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NlpDims {
    /// Number of variables n.
    pub n_vars: usize,
    /// Number of constraints m.
    pub n_cons: usize,
}

/// Variable and constraint bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// x_L, length n (−∞ allowed).
    pub x_lower: Vec<f64>,
    /// x_U, length n (+∞ allowed).
    pub x_upper: Vec<f64>,
    /// g_L, length m; equal to g_U for an equality.
    pub g_lower: Vec<f64>,
    /// g_U, length m.
    pub g_upper: Vec<f64>,
}

/// A nonlinear program with exact first and second derivatives.
///
/// `new_x` is Ipopt's flag: false when `x` is the same as in the previous callback of any
/// kind, so an implementation may cache work shared between callbacks (model evaluations
/// reused by the constraints and their Jacobian, say). Callbacks return `Err` instead of
/// panicking; a panic is caught by the solver and reported, but stops the solve.
pub trait Nlp {
    /// Numbers of variables and constraints.
    fn dims(&self) -> NlpDims;
    /// Variable and constraint bounds.
    fn bounds(&self) -> Bounds;
    /// Starting point for a cold start, length n.
    fn initial_point(&self) -> Vec<f64>;
    /// Objective f(x).
    fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64>;
    /// Gradient ∇f(x) into `grad` (length n, overwritten).
    fn gradient(&mut self, x: &[f64], new_x: bool, grad: &mut [f64]) -> EvalResult;
    /// Constraints g(x) into `g` (length m, overwritten).
    fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult;
    /// Jacobian pattern of g; asked once per solve.
    fn jacobian_sparsity(&self) -> Sparsity;
    /// Jacobian values in the order of `jacobian_sparsity` (overwritten).
    fn jacobian_values(&mut self, x: &[f64], new_x: bool, values: &mut [f64]) -> EvalResult;
    /// Lower-triangle pattern of the Hessian of the Lagrangian; asked once per solve.
    fn hessian_sparsity(&self) -> Sparsity;
    /// Hessian of σ_f f + λᵀg in the order of `hessian_sparsity` (overwritten).
    /// `obj_factor` (σ_f) may be 0, and `lambda` has length m.
    fn hessian_values(
        &mut self,
        x: &[f64],
        new_x: bool,
        obj_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> EvalResult;
}
