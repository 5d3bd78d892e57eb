//! One generic transcription: a model, a horizon and data become a sparse `Nlp`.
//!
//! Continuous states are Lagrange polynomials through the Radau IIA points on each sample
//! interval (docs/design.md §6); discrete states (the supply-air maps) live on the sample nodes.
//! Everything that is not linear, the model's right-hand side at each collocation point, its
//! discrete map on each interval and its output map at any node, is an *element*: a
//! `SmoothMap` evaluated on a few NLP variables whose outputs feed constraint rows or the
//! objective with coefficients. Costs and extra constraints of the MPC and the MHE are
//! added through the same elements, linear rows and quadratic terms, so there is one
//! assembly of the Jacobian and Hessian. Sparsity is computed once when the problem is
//! built; data (disturbances, fixed values, bounds, targets) can be changed afterwards
//! without rebuilding.

mod assembly;
mod builder;
mod layout;
mod model;
mod simulate;
mod spec;
mod terms;

pub use assembly::{pseudo_huber, CollocationNlp};
pub use builder::{OcpBuilder, TranscriptionError};
pub use layout::Layout;
pub use model::{CollocationModel, ModelDims, SharedMap};
pub use simulate::{rk4_substeps, simulate, Trajectory, MAX_SUBSTEPS, SAMPLE_TIME_RANGE_S};
pub use spec::{Freedom, OcpSpec};
pub use terms::{ElementId, QuadId};

/// Where a local quantity comes from: an NLP variable, or a fixed value held as data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Src {
    /// Index into the NLP variable vector x.
    Var(usize),
    /// Index into the problem's fixed-value buffer (fixed states, inputs or parameters).
    Fixed(usize),
}
