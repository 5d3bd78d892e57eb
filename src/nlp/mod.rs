//! Nonlinear programming through Ipopt: the `Nlp` trait, a safe solver, derivative checks.

mod problem;

pub use problem::{Bounds, EvalError, EvalResult, Nlp, NlpDims, Sparsity};
