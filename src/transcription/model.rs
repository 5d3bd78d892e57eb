//! What a model must supply to be transcribed.

use std::sync::Arc;

use crate::model::SmoothMap;

/// A smooth map shared between the model and the problems built from it.
pub type SharedMap = Arc<dyn SmoothMap + Send + Sync>;

/// Explicit dimensions of a collocation model (acados style).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelDims {
    /// Continuous (collocated) states.
    pub n_xc: usize,
    /// Discrete states, defined on the sample nodes by a map.
    pub n_xd: usize,
    /// Inputs, held over each sample interval.
    pub n_u: usize,
    /// Parameters (decision variables in the MHE, data in the MPC).
    pub n_p: usize,
    /// Disturbance values per sample node.
    pub n_d: usize,
}

/// A hybrid continuous/discrete model in the local layouts the transcription uses.
///
/// - `rhs`: z = [x_c(τ), x_d,k, x_d,k+1, u_k, p], c = [d_k, τ], y = dx_c/dt (per second);
/// - `discrete`: z = [x_c,k, x_d,k, u_k, p], c = d_k, y = x_d,k+1 (needed when n_xd > 0);
/// - `outputs`: z = [x_c, x_d], c = d, y = model outputs at a node (for costs, constraints).
pub trait CollocationModel {
    /// The model's dimensions.
    fn dims(&self) -> ModelDims;
    /// Right-hand side of the continuous states.
    fn rhs(&self) -> SharedMap;
    /// Map from node k to the discrete states at node k+1.
    fn discrete(&self) -> Option<SharedMap>;
    /// Output map at a node.
    fn outputs(&self) -> SharedMap;
    /// The longest explicit (RK4) step, s, that keeps the forward simulation with these
    /// parameters stable, if the model can bound it (`None`: no bound known). The
    /// collocation itself is implicit and needs none; the simulations for starting points
    /// and predictions take at least as many steps as this asks.
    fn stable_step_s(&self, _params: &[f64]) -> Option<f64> {
        None
    }
}
