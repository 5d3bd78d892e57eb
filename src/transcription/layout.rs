//! Where each quantity of a transcribed problem lives: NLP variables or fixed data, by
//! sample node, collocation point and interval. Shared by the builder and the NLP.

use super::model::ModelDims;
use super::Src;

/// The variable layout of one transcription.
#[derive(Debug, Clone, Default)]
pub struct Layout {
    pub(super) dims: Option<ModelDims>,
    /// Collocation points per sample interval S·d.
    pub(super) points_per_sample: usize,
    /// Continuous states at nodes 0..=K, node-major.
    pub(super) xc_node: Vec<Src>,
    /// Continuous states at the collocation points, (interval, point, state)-major.
    pub(super) xc_col: Vec<usize>,
    /// Discrete states at nodes 0..=K.
    pub(super) xd_node: Vec<Src>,
    /// Inputs of intervals 0..K.
    pub(super) u: Vec<Src>,
    /// Parameters.
    pub(super) p: Vec<Src>,
    /// Process noise on the discrete states of intervals 0..K. The continuous states' noise
    /// is not a variable: it is the jump x_c,k+1 − x_c,{k,S−1,d} (see `noise_terms`).
    pub(super) w: Vec<usize>,
}

impl Layout {
    pub(super) fn new(dims: ModelDims, points_per_sample: usize) -> Self {
        Self {
            dims: Some(dims),
            points_per_sample,
            ..Self::default()
        }
    }

    fn dims(&self) -> ModelDims {
        self.dims.expect("a layout is built with its dimensions")
    }

    /// Continuous states at sample node k (0..=K).
    pub fn xc_node(&self, k: usize) -> &[Src] {
        let n = self.dims().n_xc;
        &self.xc_node[k * n..(k + 1) * n]
    }

    /// Discrete states at sample node k (0..=K).
    pub fn xd_node(&self, k: usize) -> &[Src] {
        let n = self.dims().n_xd;
        &self.xd_node[k * n..(k + 1) * n]
    }

    /// State j of node k in the node order x = (x_c, x_d).
    pub fn node_state(&self, k: usize, j: usize) -> Src {
        let n_xc = self.dims().n_xc;
        if j < n_xc {
            self.xc_node(k)[j]
        } else {
            self.xd_node(k)[j - n_xc]
        }
    }

    /// All states of node k, x = (x_c, x_d).
    pub fn node_states(&self, k: usize) -> Vec<Src> {
        let mut x = self.xc_node(k).to_vec();
        x.extend_from_slice(self.xd_node(k));
        x
    }

    /// Inputs on interval k (0..K).
    pub fn input(&self, k: usize) -> &[Src] {
        let n = self.dims().n_u;
        &self.u[k * n..(k + 1) * n]
    }

    /// The parameters.
    pub fn params(&self) -> &[Src] {
        &self.p
    }

    /// Process-noise variables of interval k, one per discrete state.
    pub fn discrete_noise(&self, k: usize) -> &[usize] {
        let n = self.dims().n_xd;
        &self.w[k * n..(k + 1) * n]
    }

    /// The process noise w_k,s of interval k on state s (continuous states first, then
    /// discrete) as a linear expression: for a continuous state the jump
    /// x_c,{k+1} − x_c,{k,S−1,d} between the node and the interval's last point (so no
    /// variable and no continuity row), for a discrete state its noise variable. Only for
    /// transcriptions with process noise (`OcpSpec::process_noise`).
    pub fn noise_terms(&self, k: usize, s: usize) -> Vec<(Src, f64)> {
        let n_xc = self.dims().n_xc;
        if s < n_xc {
            let last = self.points_per_sample - 1;
            vec![
                (self.xc_node(k + 1)[s], 1.0),
                (Src::Var(self.point_var(k, last, s)), -1.0),
            ]
        } else {
            vec![(Src::Var(self.discrete_noise(k)[s - n_xc]), 1.0)]
        }
    }

    /// Variable of continuous state o at collocation point q (0..S·d) of interval k.
    pub(super) fn point_var(&self, k: usize, q: usize, o: usize) -> usize {
        let n = self.dims().n_xc;
        self.xc_col[(k * self.points_per_sample + q) * n + o]
    }
}
