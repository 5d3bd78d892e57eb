//! The shape of a transcription (docs/design.md §6.2): what `OcpBuilder::new` is given and
//! the assembled NLP keeps. A leaf, so the builder and the assembly can both name it.

/// Whether a block of quantities is optimised or held as data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freedom {
    /// Decision variables.
    Free,
    /// Fixed data, set with the problem's setters; removed from the NLP.
    Fixed,
}

/// Shape of a transcription: horizon, sample time, degree and which blocks are free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcpSpec {
    /// Number of sample intervals K (nodes 0..=K).
    pub intervals: usize,
    /// Sample time Δt in seconds.
    pub dt_s: f64,
    /// Radau collocation degree d (1-5).
    pub degree: usize,
    /// Collocation elements per sample interval S (1 = one polynomial per sample). More
    /// elements follow fast dynamics (the plant's 60 s valve lags and PI loops) within a
    /// sample while the inputs stay held over the whole sample.
    pub elements_per_sample: usize,
    /// The states at node 0 (free in the MHE, the measured state in the MPC).
    pub initial_state: Freedom,
    /// The inputs u_0..u_{K−1} (free in the MPC, measured setpoints in the MHE).
    pub inputs: Freedom,
    /// The model parameters (free in the MHE, the current estimate in the MPC).
    pub parameters: Freedom,
    /// Additive process noise w_k on every state at each interval end (MHE).
    pub process_noise: bool,
    /// The continuous states of node k+1 *are* the last collocation point of interval k
    /// (Radau's last point is the interval's end), instead of variables of their own tied
    /// to it by continuity rows: n_xc fewer variables and rows per interval, the same NLP.
    /// Only without process noise (with it, the node jump is the noise). Faster with this
    /// crate's LDLᵀ, slower with MUMPS (docs/benchmarks.md); see `MpcSettings::node_states`.
    pub merged_nodes: bool,
}
