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
    /// Process noise of intervals 0..K (continuous then discrete states).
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

    /// Inputs on interval k (0..K).
    pub fn input(&self, k: usize) -> &[Src] {
        let n = self.dims().n_u;
        &self.u[k * n..(k + 1) * n]
    }

    /// The parameters.
    pub fn params(&self) -> &[Src] {
        &self.p
    }

    /// Process-noise variables of interval k (continuous then discrete states).
    pub fn noise(&self, k: usize) -> &[usize] {
        let d = self.dims();
        let n = d.n_xc + d.n_xd;
        &self.w[k * n..(k + 1) * n]
    }

    /// Variable of continuous state o at collocation point q (0..S·d) of interval k.
    pub(super) fn point_var(&self, k: usize, q: usize, o: usize) -> usize {
        let n = self.dims().n_xc;
        self.xc_col[(k * self.points_per_sample + q) * n + o]
    }
}
