//! Building a transcribed problem: variable layout, dynamics elements, extra terms.

use std::ops::Range;

use thiserror::Error;

use super::assembly::{CollocationNlp, Element, Quad, Target};
use super::layout::Layout;
use super::model::{CollocationModel, ModelDims, SharedMap};
use super::Src;
use crate::collocation::Radau;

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
}

/// Errors in setting up a transcription.
#[derive(Debug, Error, PartialEq)]
pub enum TranscriptionError {
    /// The spec is inconsistent.
    #[error("invalid transcription spec: {0}")]
    Spec(String),
    /// A map's dimensions do not match the model's layout.
    #[error("model map `{map}`: {what} is {got}, the layout needs {want}")]
    MapShape {
        /// Which map.
        map: &'static str,
        /// Which dimension.
        what: &'static str,
        /// Its value.
        got: usize,
        /// The value the layout requires.
        want: usize,
    },
    /// Collocation coefficients could not be computed.
    #[error("collocation: {0}")]
    Collocation(String),
}

/// Handle of an element added with `OcpBuilder::add_outputs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ElementId(pub(super) usize);

/// Handle of a quadratic objective term, whose offset can be changed after building.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadId(pub(super) usize);

/// Builds a `CollocationNlp` for one model and one problem shape.
pub struct OcpBuilder {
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

/// Time tag of a variable or row: (sample index, block name, index within the block).
/// Shifting a warm start by one sample moves every tagged quantity from k+1 to k.
pub(super) type Tag = (usize, &'static str, usize);

const RHS: usize = 0;
const DISCRETE: usize = 1;
const OUTPUTS: usize = 2;

impl OcpBuilder {
    /// Lays out the variables and adds the collocation, continuity and discrete-map rows.
    pub fn new(model: &dyn CollocationModel, spec: OcpSpec) -> Result<Self, TranscriptionError> {
        if spec.elements_per_sample == 0 {
            return Err(TranscriptionError::Spec(
                "elements_per_sample must be at least 1".into(),
            ));
        }
        if spec.intervals == 0 {
            return Err(TranscriptionError::Spec(
                "intervals must be at least 1".into(),
            ));
        }
        if !(spec.dt_s.is_finite() && spec.dt_s > 0.0) {
            return Err(TranscriptionError::Spec(format!(
                "dt_s must be positive, got {}",
                spec.dt_s
            )));
        }
        let radau =
            Radau::new(spec.degree).map_err(|e| TranscriptionError::Collocation(e.to_string()))?;
        let dims = model.dims();
        let ModelDims {
            n_xc,
            n_xd,
            n_u,
            n_p,
            n_d,
        } = dims;
        let rhs = model.rhs();
        check_shape("rhs", &*rhs, n_xc + 2 * n_xd + n_u + n_p, n_xc, n_d + 1)?;
        let outputs = model.outputs();
        check_shape("outputs", &*outputs, n_xc + n_xd, outputs.n_out(), n_d)?;
        let discrete = match (model.discrete(), n_xd) {
            (Some(m), _) => {
                check_shape("discrete", &*m, n_xc + n_xd + n_u + n_p, n_xd, n_d)?;
                m
            }
            (None, 0) => rhs.clone(),
            (None, _) => {
                return Err(TranscriptionError::Spec(
                    "the model has discrete states but no discrete map".into(),
                ))
            }
        };

        let mut b = Self {
            spec,
            dims,
            radau,
            maps: vec![rhs, discrete, outputs],
            n_vars: 0,
            n_fixed: 0,
            x_lower: Vec::new(),
            x_upper: Vec::new(),
            g_lower: Vec::new(),
            g_upper: Vec::new(),
            layout: Layout::new(dims, spec.elements_per_sample * spec.degree),
            lin: Vec::new(),
            elements: Vec::new(),
            quads: Vec::new(),
            obj_lin: Vec::new(),
            var_tag: Vec::new(),
            row_tag: Vec::new(),
        };
        let k_n = spec.intervals;
        let d = spec.degree;
        let free0 = spec.initial_state == Freedom::Free;
        for k in 0..=k_n {
            let free = k > 0 || free0;
            for i in 0..n_xc {
                let s = b.new_src(free, Some((k, "xc", i)));
                b.layout.xc_node.push(s);
            }
            for i in 0..n_xd {
                let s = b.new_src(free, Some((k, "xd", i)));
                b.layout.xd_node.push(s);
            }
        }
        for k in 0..k_n {
            for i in 0..spec.elements_per_sample * d * n_xc {
                let v = b.new_var(Some((k, "col", i)));
                b.layout.xc_col.push(v);
            }
        }
        for k in 0..k_n {
            for i in 0..n_u {
                let s = b.new_src(spec.inputs == Freedom::Free, Some((k, "u", i)));
                b.layout.u.push(s);
            }
        }
        for _ in 0..n_p {
            let s = b.new_src(spec.parameters == Freedom::Free, None);
            b.layout.p.push(s);
        }
        if spec.process_noise {
            for k in 0..k_n {
                for i in 0..n_xd {
                    let v = b.new_var(Some((k, "w", i)));
                    b.layout.w.push(v);
                }
            }
        }
        b.add_dynamics();
        Ok(b)
    }

    fn new_var(&mut self, tag: Option<Tag>) -> usize {
        self.n_vars += 1;
        self.x_lower.push(f64::NEG_INFINITY);
        self.x_upper.push(f64::INFINITY);
        self.var_tag.push(tag);
        self.n_vars - 1
    }

    fn new_src(&mut self, free: bool, tag: Option<Tag>) -> Src {
        if free {
            Src::Var(self.new_var(tag))
        } else {
            self.n_fixed += 1;
            Src::Fixed(self.n_fixed - 1)
        }
    }

    fn new_row(&mut self, lower: f64, upper: f64, tag: Option<Tag>) -> usize {
        self.g_lower.push(lower);
        self.g_upper.push(upper);
        self.row_tag.push(tag);
        self.g_lower.len() - 1
    }

    fn add_dynamics(&mut self) {
        let ModelDims {
            n_xc,
            n_xd,
            n_u,
            n_p,
            ..
        } = self.dims;
        let d = self.spec.degree;
        let h = self.spec.dt_s;
        for k in 0..self.spec.intervals {
            let xd_k = self.xd_node(k).to_vec();
            let xd_k1 = self.xd_node(k + 1).to_vec();
            let u_k = self.input(k).to_vec();
            // Collocation on each element s: Σ_r D_jr x_{k,s,r} − h_s f(x_{k,s,j}, …, τ) = 0,
            // j = 1..d, with h_s = Δt/S and τ = (s + τ_j)/S the time fraction of the sample.
            let n_el = self.spec.elements_per_sample;
            let h_el = h / n_el as f64;
            for el in 0..n_el {
                for j in 1..=d {
                    let rows: Vec<usize> = (0..n_xc)
                        .map(|o| {
                            let tag = (k, "col", ((el * d) + j - 1) * n_xc + o);
                            self.new_row(0.0, 0.0, Some(tag))
                        })
                        .collect();
                    for (o, &row) in rows.iter().enumerate() {
                        for r in 0..=d {
                            let coef = self.radau.d[j - 1][r];
                            if coef != 0.0 {
                                let src = self.element_point(k, el, r)[o];
                                self.lin.push((row, src, coef));
                            }
                        }
                    }
                    let mut z: Vec<Src> = self.element_point(k, el, j);
                    z.extend(&xd_k);
                    z.extend(&xd_k1);
                    z.extend(&u_k);
                    z.extend(self.layout.p.iter().copied());
                    debug_assert_eq!(z.len(), n_xc + 2 * n_xd + n_u + n_p);
                    let targets = rows
                        .iter()
                        .enumerate()
                        .map(|(o, &row)| (o, Target::Row(row), -h_el))
                        .collect();
                    let tau = (el as f64 + self.radau.tau[j]) / n_el as f64;
                    self.elements
                        .push(Element::new(RHS, z, k, Some(tau), targets));
                }
            }
            // Continuity: x_c,{k+1,0} − x_c,{k,S−1,d} = 0. With process noise there is no
            // row: the jump x_c,{k+1,0} − x_c,{k,S−1,d} *is* the noise w_k, penalised through
            // `noise_terms` (the same NLP with 2·n_xc fewer KKT rows per interval). Without
            // noise the row stays: merging the node into the last point, the other way to
            // drop it, made EXMPC's stiff plant NLP take 2-3× longer per solve.
            if !self.spec.process_noise {
                let last = self.points_per_sample() - 1;
                for o in 0..n_xc {
                    let row = self.new_row(0.0, 0.0, Some((k, "cont", o)));
                    self.lin.push((row, self.xc_node(k + 1)[o], 1.0));
                    self.lin
                        .push((row, Src::Var(self.xc_point_var(k, last, o)), -1.0));
                }
            }
            // Discrete maps: x_d,k+1 − F(x_c,k, x_d,k, u_k, p) − w = 0.
            if n_xd > 0 {
                let rows: Vec<usize> = (0..n_xd)
                    .map(|o| self.new_row(0.0, 0.0, Some((k, "disc", o))))
                    .collect();
                for (o, &row) in rows.iter().enumerate() {
                    self.lin.push((row, xd_k1[o], 1.0));
                    if self.spec.process_noise {
                        self.lin
                            .push((row, Src::Var(self.discrete_noise(k)[o]), -1.0));
                    }
                }
                let mut z: Vec<Src> = self.xc_node(k).to_vec();
                z.extend(&xd_k);
                z.extend(&u_k);
                z.extend(self.layout.p.iter().copied());
                let targets = rows
                    .iter()
                    .enumerate()
                    .map(|(o, &row)| (o, Target::Row(row), -1.0))
                    .collect();
                self.elements
                    .push(Element::new(DISCRETE, z, k, None, targets));
            }
        }
    }

    /// The model's dimensions.
    pub fn dims(&self) -> ModelDims {
        self.dims
    }

    /// The spec this problem was built with.
    pub fn spec(&self) -> OcpSpec {
        self.spec
    }

    /// Where every quantity lives.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Continuous states at sample node k (0..=K).
    pub fn xc_node(&self, k: usize) -> &[Src] {
        self.layout.xc_node(k)
    }

    /// Discrete states at sample node k (0..=K).
    pub fn xd_node(&self, k: usize) -> &[Src] {
        self.layout.xd_node(k)
    }

    /// State j of node k, x = (x_c, x_d).
    pub fn node_state(&self, k: usize, j: usize) -> Src {
        self.layout.node_state(k, j)
    }

    /// All states of node k, x = (x_c, x_d).
    pub fn node_states(&self, k: usize) -> Vec<Src> {
        self.layout.node_states(k)
    }

    /// Inputs on interval k (0..K).
    pub fn input(&self, k: usize) -> &[Src] {
        self.layout.input(k)
    }

    /// The parameters.
    pub fn params(&self) -> &[Src] {
        self.layout.params()
    }

    /// Process-noise variables of interval k, one per discrete state.
    pub fn discrete_noise(&self, k: usize) -> &[usize] {
        self.layout.discrete_noise(k)
    }

    /// The process noise of interval k on state s as a linear expression (the continuous
    /// states' noise is the jump at node k+1; see `Layout::noise_terms`).
    pub fn noise_terms(&self, k: usize, s: usize) -> Vec<(Src, f64)> {
        self.layout.noise_terms(k, s)
    }

    /// Collocation points per sample interval, S·d.
    pub fn points_per_sample(&self) -> usize {
        self.spec.elements_per_sample * self.spec.degree
    }

    fn xc_point_var(&self, k: usize, q: usize, o: usize) -> usize {
        self.layout.point_var(k, q, o)
    }

    /// Continuous states at point r (0..=d) of element `el` of interval k; r = 0 is the
    /// element's start: the sample node for the first element, else the previous
    /// element's last point.
    fn element_point(&self, k: usize, el: usize, r: usize) -> Vec<Src> {
        let d = self.spec.degree;
        match (el, r) {
            (0, 0) => self.xc_node(k).to_vec(),
            (_, 0) => self.point_srcs(k, el * d - 1),
            _ => self.point_srcs(k, el * d + r - 1),
        }
    }

    fn point_srcs(&self, k: usize, q: usize) -> Vec<Src> {
        (0..self.dims.n_xc)
            .map(|o| Src::Var(self.xc_point_var(k, q, o)))
            .collect()
    }

    /// Adds `count` extra variables (slacks, say) with bounds; returns their indices.
    /// `tag` = (sample, block) makes them shift with the warm start.
    pub fn add_variables(
        &mut self,
        count: usize,
        lower: f64,
        upper: f64,
        tag: Option<(usize, &'static str)>,
    ) -> Range<usize> {
        let start = self.n_vars;
        for i in 0..count {
            let v = self.new_var(tag.map(|(k, b)| (k, b, i)));
            self.x_lower[v] = lower;
            self.x_upper[v] = upper;
        }
        start..self.n_vars
    }

    /// Adds a constraint row lower ≤ Σ coef·src (+ element outputs routed to it) ≤ upper.
    /// `tag` = (sample, block, index) makes its multiplier shift with the warm start.
    pub fn add_row(
        &mut self,
        terms: &[(Src, f64)],
        lower: f64,
        upper: f64,
        tag: Option<Tag>,
    ) -> usize {
        let row = self.new_row(lower, upper, tag);
        for &(src, coef) in terms {
            self.lin.push((row, src, coef));
        }
        row
    }

    /// Evaluates the model's output map at node k; route its outputs with `route_*`.
    pub fn add_outputs(&mut self, k: usize) -> ElementId {
        let mut z = self.xc_node(k).to_vec();
        z.extend(self.xd_node(k).iter().copied());
        self.elements
            .push(Element::new(OUTPUTS, z, k, None, Vec::new()));
        ElementId(self.elements.len() - 1)
    }

    /// Adds coef·y_o of an output element to a constraint row.
    pub fn route_to_row(&mut self, e: ElementId, output: usize, row: usize, coef: f64) {
        self.elements[e.0]
            .targets
            .push((output, Target::Row(row), coef));
    }

    /// Adds coef·y_o of an output element to the objective.
    pub fn route_to_objective(&mut self, e: ElementId, output: usize, coef: f64) {
        self.elements[e.0]
            .targets
            .push((output, Target::Objective, coef));
    }

    /// Adds coef·src to the objective.
    pub fn add_objective_linear(&mut self, src: Src, coef: f64) {
        self.obj_lin.push((src, coef));
    }

    /// Adds weight·(Σ coef·src + offset)² to the objective.
    pub fn add_objective_quadratic(
        &mut self,
        terms: &[(Src, f64)],
        offset: f64,
        weight: f64,
    ) -> QuadId {
        self.quads.push(Quad {
            terms: terms.to_vec(),
            offset,
            weight,
            huber: None,
        });
        QuadId(self.quads.len() - 1)
    }

    /// Sets the bounds of one variable source (fixed sources are ignored).
    pub fn set_bounds(&mut self, src: Src, lower: f64, upper: f64) {
        if let Src::Var(v) = src {
            self.x_lower[v] = lower;
            self.x_upper[v] = upper;
        }
    }

    /// Sets bounds on the continuous states at every collocation point (and node).
    pub fn set_xc_bounds_everywhere(&mut self, i: usize, lower: f64, upper: f64) {
        for k in 0..=self.spec.intervals {
            let s = self.xc_node(k)[i];
            self.set_bounds(s, lower, upper);
        }
        for k in 0..self.spec.intervals {
            for q in 0..self.points_per_sample() {
                let v = self.xc_point_var(k, q, i);
                self.set_bounds(Src::Var(v), lower, upper);
            }
        }
    }

    /// Builds the NLP: computes the sparsity patterns once.
    pub fn build(self) -> CollocationNlp {
        CollocationNlp::from_builder(self)
    }
}

fn check_shape(
    map: &'static str,
    m: &(dyn crate::model::SmoothMap + Send + Sync),
    n_in: usize,
    n_out: usize,
    n_data: usize,
) -> Result<(), TranscriptionError> {
    let err = |what, got, want| TranscriptionError::MapShape {
        map,
        what,
        got,
        want,
    };
    if m.n_in() != n_in {
        return Err(err("n_in", m.n_in(), n_in));
    }
    if m.n_out() != n_out {
        return Err(err("n_out", m.n_out(), n_out));
    }
    if m.n_data() != n_data {
        return Err(err("n_data", m.n_data(), n_data));
    }
    Ok(())
}
