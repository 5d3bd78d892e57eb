//! `SmoothMap`: the contract between a model and the generic transcription.
//!
//! Every piece of model physics (a right-hand side, a discrete map, an output map) is a
//! twice-differentiable vector function y = φ(z; c) of a short *local* vector z of decision
//! variables and constant data c (disturbances, the collocation time τ). It declares its
//! Jacobian and Hessian patterns once, over local indices; the transcription maps them to
//! global NLP indices. The simulator and the NLP both call the same `eval`, so each model's
//! physics exists once.

/// A twice-differentiable vector function y = φ(z; c) with sparse analytic derivatives.
///
/// Implementations must not allocate on the heap in `eval`, `jacobian` or `hessian`: they
/// run inside Ipopt's callbacks for every interval and collocation point.
pub trait SmoothMap {
    /// Length of the local variable vector z.
    fn n_in(&self) -> usize;
    /// Length of the output y.
    fn n_out(&self) -> usize;
    /// Length of the data vector c.
    fn n_data(&self) -> usize;
    /// Structural nonzeros of ∂y/∂z as (output, input) pairs, each once.
    fn jacobian_pattern(&self) -> Vec<(usize, usize)>;
    /// Structural nonzeros of Σ_o λ_o ∇²_z y_o as (row, col) pairs with row ≥ col, each once.
    fn hessian_pattern(&self) -> Vec<(usize, usize)>;
    /// y = φ(z; c).
    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]);
    /// ∂y/∂z at the nonzeros of `jacobian_pattern`, in that order.
    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]);
    /// Σ_o λ_o ∇²_z y_o at the nonzeros of `hessian_pattern`, in that order.
    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]);
}
