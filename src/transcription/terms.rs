//! The pieces a transcription is made of (docs/design.md §6.3): elements, linear rows,
//! quadratic terms, bounds and time tags, with the handles users keep. `OcpBuilder` lays
//! them out and `CollocationNlp` assembles them; both import this leaf, so the builder
//! depends on the assembly and never the other way round.

use super::layout::Layout;
use super::model::{ModelDims, SharedMap};
use super::spec::OcpSpec;
use super::Src;
use crate::collocation::Radau;

/// Handle of an element added with `OcpBuilder::add_outputs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ElementId(pub(super) usize);

/// Handle of a quadratic objective term, whose offset can be changed after building.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadId(pub(super) usize);

/// Time tag of a variable or row: (sample index, block name, index within the block).
/// Shifting a warm start by one sample moves every tagged quantity from k+1 to k.
pub(super) type Tag = (usize, &'static str, usize);

/// Where an element output goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Target {
    /// A constraint row.
    Row(usize),
    /// The objective.
    Objective,
}

/// A smooth map evaluated on a few sources, its outputs routed with coefficients.
#[derive(Debug, Clone)]
pub(super) struct Element {
    pub(super) map: usize,
    pub(super) z: Vec<Src>,
    /// Sample node whose disturbance vector is the map's data.
    pub(super) node: usize,
    /// Collocation time τ, appended to the data of right-hand-side elements.
    pub(super) tau: Option<f64>,
    /// (output, target, coefficient).
    pub(super) targets: Vec<(usize, Target, f64)>,
}

impl Element {
    pub(super) fn new(
        map: usize,
        z: Vec<Src>,
        node: usize,
        tau: Option<f64>,
        targets: Vec<(usize, Target, f64)>,
    ) -> Self {
        Self {
            map,
            z,
            node,
            tau,
            targets,
        }
    }
}

/// weight·(Σ coef·src + offset)² in the objective, or with `huber = Some(δ)` the
/// pseudo-Huber weight·ρ_δ(r) of the same residual r (see [`pseudo_huber`](super::pseudo_huber)).
#[derive(Debug, Clone)]
pub(super) struct Quad {
    pub(super) terms: Vec<(Src, f64)>,
    pub(super) offset: f64,
    pub(super) weight: f64,
    pub(super) huber: Option<f64>,
}

/// Everything a builder has laid out, handed whole to the assembly.
pub(super) struct Terms {
    pub(super) spec: OcpSpec,
    pub(super) dims: ModelDims,
    pub(super) radau: Radau,
    pub(super) maps: Vec<SharedMap>,
    pub(super) n_vars: usize,
    pub(super) n_fixed: usize,
    pub(super) x_lower: Vec<f64>,
    pub(super) x_upper: Vec<f64>,
    pub(super) g_lower: Vec<f64>,
    pub(super) g_upper: Vec<f64>,
    pub(super) layout: Layout,
    pub(super) lin: Vec<(usize, Src, f64)>,
    pub(super) elements: Vec<Element>,
    pub(super) quads: Vec<Quad>,
    pub(super) obj_lin: Vec<(Src, f64)>,
    pub(super) var_tag: Vec<Option<Tag>>,
    pub(super) row_tag: Vec<Option<Tag>>,
}
