//! Building a transcribed problem: variable layout, dynamics elements, extra terms.

use std::ops::Range;

use thiserror::Error;

use super::assembly::CollocationNlp;
use super::layout::Layout;
use super::model::{CollocationModel, ModelDims, SharedMap};
use super::spec::{Freedom, OcpSpec};
use super::terms::{Element, ElementId, Quad, QuadId, Tag, Target, Terms};
use super::Src;
use crate::collocation::Radau;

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

/// Builds a `CollocationNlp` for one model and one problem shape. What it lays out are
/// `Terms`, which `build` hands whole to the assembly (so the assembly never needs it).
pub struct OcpBuilder {
    terms: Terms,
}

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
        if !super::SAMPLE_TIME_RANGE_S.contains(&spec.dt_s) {
            let (lo, hi) = super::SAMPLE_TIME_RANGE_S.into_inner();
            return Err(TranscriptionError::Spec(format!(
                "dt_s must lie in {lo}..={hi} s, got {}",
                spec.dt_s
            )));
        }
        if spec.merged_nodes && spec.process_noise {
            return Err(TranscriptionError::Spec(
                "merged node states need a transcription without process noise".into(),
            ));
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
            terms: Terms {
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
            },
        };
        let k_n = spec.intervals;
        let d = spec.degree;
        let free0 = spec.initial_state == Freedom::Free;
        for k in 0..=k_n {
            let free = k > 0 || free0;
            for i in 0..n_xc {
                // Merged: a placeholder until the collocation points exist (below).
                let s = if spec.merged_nodes && k > 0 {
                    Src::Fixed(usize::MAX)
                } else {
                    b.new_src(free, Some((k, "xc", i)))
                };
                b.terms.layout.xc_node.push(s);
            }
            for i in 0..n_xd {
                let s = b.new_src(free, Some((k, "xd", i)));
                b.terms.layout.xd_node.push(s);
            }
        }
        for k in 0..k_n {
            for i in 0..spec.elements_per_sample * d * n_xc {
                let v = b.new_var(Some((k, "col", i)));
                b.terms.layout.xc_col.push(v);
            }
        }
        if spec.merged_nodes {
            let last = spec.elements_per_sample * d - 1;
            for k in 1..=k_n {
                for i in 0..n_xc {
                    b.terms.layout.xc_node[k * n_xc + i] =
                        Src::Var(b.terms.layout.point_var(k - 1, last, i));
                }
            }
        }
        for k in 0..k_n {
            for i in 0..n_u {
                let s = b.new_src(spec.inputs == Freedom::Free, Some((k, "u", i)));
                b.terms.layout.u.push(s);
            }
        }
        for _ in 0..n_p {
            let s = b.new_src(spec.parameters == Freedom::Free, None);
            b.terms.layout.p.push(s);
        }
        if spec.process_noise {
            for k in 0..k_n {
                for i in 0..n_xd {
                    let v = b.new_var(Some((k, "w", i)));
                    b.terms.layout.w.push(v);
                }
            }
        }
        b.add_dynamics();
        Ok(b)
    }

    fn new_var(&mut self, tag: Option<Tag>) -> usize {
        self.terms.n_vars += 1;
        self.terms.x_lower.push(f64::NEG_INFINITY);
        self.terms.x_upper.push(f64::INFINITY);
        self.terms.var_tag.push(tag);
        self.terms.n_vars - 1
    }

    fn new_src(&mut self, free: bool, tag: Option<Tag>) -> Src {
        if free {
            Src::Var(self.new_var(tag))
        } else {
            self.terms.n_fixed += 1;
            Src::Fixed(self.terms.n_fixed - 1)
        }
    }

    fn new_row(&mut self, lower: f64, upper: f64, tag: Option<Tag>) -> usize {
        self.terms.g_lower.push(lower);
        self.terms.g_upper.push(upper);
        self.terms.row_tag.push(tag);
        self.terms.g_lower.len() - 1
    }

    fn add_dynamics(&mut self) {
        let ModelDims {
            n_xc,
            n_xd,
            n_u,
            n_p,
            ..
        } = self.terms.dims;
        let d = self.terms.spec.degree;
        let h = self.terms.spec.dt_s;
        for k in 0..self.terms.spec.intervals {
            let xd_k = self.terms.layout.xd_node(k).to_vec();
            let xd_k1 = self.terms.layout.xd_node(k + 1).to_vec();
            let u_k = self.terms.layout.input(k).to_vec();
            // Collocation on each element s: Σ_r D_jr x_{k,s,r} − h_s f(x_{k,s,j}, …, τ) = 0,
            // j = 1..d, with h_s = Δt/S and τ = (s + τ_j)/S the time fraction of the sample.
            let n_el = self.terms.spec.elements_per_sample;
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
                            let coef = self.terms.radau.d[j - 1][r];
                            if coef != 0.0 {
                                let src = self.element_point(k, el, r)[o];
                                self.terms.lin.push((row, src, coef));
                            }
                        }
                    }
                    let mut z: Vec<Src> = self.element_point(k, el, j);
                    z.extend(&xd_k);
                    z.extend(&xd_k1);
                    z.extend(&u_k);
                    z.extend(self.terms.layout.p.iter().copied());
                    debug_assert_eq!(z.len(), n_xc + 2 * n_xd + n_u + n_p);
                    let targets = rows
                        .iter()
                        .enumerate()
                        .map(|(o, &row)| (o, Target::Row(row), -h_el))
                        .collect();
                    let tau = (el as f64 + self.terms.radau.tau[j]) / n_el as f64;
                    self.terms
                        .elements
                        .push(Element::new(RHS, z, k, Some(tau), targets));
                }
            }
            // Continuity: x_c,{k+1,0} − x_c,{k,S−1,d} = 0. With process noise there is no
            // row: the jump x_c,{k+1,0} − x_c,{k,S−1,d} *is* the noise w_k, penalised through
            // `noise_terms` (the same NLP with 2·n_xc fewer KKT rows per interval). With
            // merged nodes there is none either: the node is the last point.
            if !self.terms.spec.process_noise && !self.terms.spec.merged_nodes {
                let last = self.points_per_sample() - 1;
                for o in 0..n_xc {
                    let row = self.new_row(0.0, 0.0, Some((k, "cont", o)));
                    self.terms
                        .lin
                        .push((row, self.terms.layout.xc_node(k + 1)[o], 1.0));
                    self.terms
                        .lin
                        .push((row, Src::Var(self.xc_point_var(k, last, o)), -1.0));
                }
            }
            // Discrete maps: x_d,k+1 − F(x_c,k, x_d,k, u_k, p) − w = 0.
            if n_xd > 0 {
                let rows: Vec<usize> = (0..n_xd)
                    .map(|o| self.new_row(0.0, 0.0, Some((k, "disc", o))))
                    .collect();
                for (o, &row) in rows.iter().enumerate() {
                    self.terms.lin.push((row, xd_k1[o], 1.0));
                    if self.terms.spec.process_noise {
                        self.terms.lin.push((
                            row,
                            Src::Var(self.terms.layout.discrete_noise(k)[o]),
                            -1.0,
                        ));
                    }
                }
                let mut z: Vec<Src> = self.terms.layout.xc_node(k).to_vec();
                z.extend(&xd_k);
                z.extend(&u_k);
                z.extend(self.terms.layout.p.iter().copied());
                let targets = rows
                    .iter()
                    .enumerate()
                    .map(|(o, &row)| (o, Target::Row(row), -1.0))
                    .collect();
                self.terms
                    .elements
                    .push(Element::new(DISCRETE, z, k, None, targets));
            }
        }
    }

    /// The model's dimensions.
    pub fn dims(&self) -> ModelDims {
        self.terms.dims
    }

    /// The spec this problem was built with.
    pub fn spec(&self) -> OcpSpec {
        self.terms.spec
    }

    /// Where every quantity lives.
    pub fn layout(&self) -> &Layout {
        &self.terms.layout
    }

    /// Collocation points per sample interval, S·d.
    pub fn points_per_sample(&self) -> usize {
        self.terms.spec.elements_per_sample * self.terms.spec.degree
    }

    fn xc_point_var(&self, k: usize, q: usize, o: usize) -> usize {
        self.terms.layout.point_var(k, q, o)
    }

    /// Continuous states at point r (0..=d) of element `el` of interval k; r = 0 is the
    /// element's start: the sample node for the first element, else the previous
    /// element's last point.
    fn element_point(&self, k: usize, el: usize, r: usize) -> Vec<Src> {
        let d = self.terms.spec.degree;
        match (el, r) {
            (0, 0) => self.terms.layout.xc_node(k).to_vec(),
            (_, 0) => self.point_srcs(k, el * d - 1),
            _ => self.point_srcs(k, el * d + r - 1),
        }
    }

    fn point_srcs(&self, k: usize, q: usize) -> Vec<Src> {
        (0..self.terms.dims.n_xc)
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
        let start = self.terms.n_vars;
        for i in 0..count {
            let v = self.new_var(tag.map(|(k, b)| (k, b, i)));
            self.terms.x_lower[v] = lower;
            self.terms.x_upper[v] = upper;
        }
        start..self.terms.n_vars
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
            self.terms.lin.push((row, src, coef));
        }
        row
    }

    /// Adds `count` fixed sources (data the user sets per solve with `set_value`).
    pub fn add_fixed(&mut self, count: usize) -> Vec<Src> {
        (0..count).map(|_| self.new_src(false, None)).collect()
    }

    /// Registers a map beyond the model's three (a term of the user's own); its data
    /// vector is the disturbance vector of the node an element names, so it must take
    /// exactly the model's n_d data.
    pub fn add_map(&mut self, map: SharedMap) -> Result<usize, TranscriptionError> {
        let n_d = self.terms.dims.n_d;
        if map.n_data() != n_d {
            return Err(TranscriptionError::MapShape {
                map: "user map",
                what: "n_data",
                got: map.n_data(),
                want: n_d,
            });
        }
        self.terms.maps.push(map);
        Ok(self.terms.maps.len() - 1)
    }

    /// Evaluates map `map` (from `add_map`) on the sources `z` with node k's data; route its
    /// outputs with `route_*`.
    pub fn add_element(
        &mut self,
        map: usize,
        z: Vec<Src>,
        k: usize,
    ) -> Result<ElementId, TranscriptionError> {
        if map <= OUTPUTS || map >= self.terms.maps.len() {
            return Err(TranscriptionError::Spec(format!(
                "map {map} is not one added with add_map"
            )));
        }
        if z.len() != self.terms.maps[map].n_in() || k > self.terms.spec.intervals {
            return Err(TranscriptionError::Spec(format!(
                "an element of map {map} needs {} sources and a node 0..={}, got {} and {k}",
                self.terms.maps[map].n_in(),
                self.terms.spec.intervals,
                z.len()
            )));
        }
        self.terms
            .elements
            .push(Element::new(map, z, k, None, Vec::new()));
        Ok(ElementId(self.terms.elements.len() - 1))
    }

    /// Evaluates the model's output map at node k; route its outputs with `route_*`.
    pub fn add_outputs(&mut self, k: usize) -> ElementId {
        let mut z = self.terms.layout.xc_node(k).to_vec();
        z.extend(self.terms.layout.xd_node(k).iter().copied());
        self.terms
            .elements
            .push(Element::new(OUTPUTS, z, k, None, Vec::new()));
        ElementId(self.terms.elements.len() - 1)
    }

    /// Adds coef·y_o of an output element to a constraint row.
    pub fn route_to_row(&mut self, e: ElementId, output: usize, row: usize, coef: f64) {
        self.terms.elements[e.0]
            .targets
            .push((output, Target::Row(row), coef));
    }

    /// Adds coef·y_o of an output element to the objective.
    pub fn route_to_objective(&mut self, e: ElementId, output: usize, coef: f64) {
        self.terms.elements[e.0]
            .targets
            .push((output, Target::Objective, coef));
    }

    /// Adds coef·src to the objective.
    pub fn add_objective_linear(&mut self, src: Src, coef: f64) {
        self.terms.obj_lin.push((src, coef));
    }

    /// Adds weight·(Σ coef·src + offset)² to the objective.
    pub fn add_objective_quadratic(
        &mut self,
        terms: &[(Src, f64)],
        offset: f64,
        weight: f64,
    ) -> QuadId {
        self.terms.quads.push(Quad {
            terms: terms.to_vec(),
            offset,
            weight,
            huber: None,
        });
        QuadId(self.terms.quads.len() - 1)
    }

    /// Sets the bounds of one variable source (fixed sources are ignored).
    pub fn set_bounds(&mut self, src: Src, lower: f64, upper: f64) {
        if let Src::Var(v) = src {
            self.terms.x_lower[v] = lower;
            self.terms.x_upper[v] = upper;
        }
    }

    /// Sets bounds on the continuous states at every collocation point (and node).
    pub fn set_xc_bounds_everywhere(&mut self, i: usize, lower: f64, upper: f64) {
        for k in 0..=self.terms.spec.intervals {
            let s = self.terms.layout.xc_node(k)[i];
            self.set_bounds(s, lower, upper);
        }
        for k in 0..self.terms.spec.intervals {
            for q in 0..self.points_per_sample() {
                let v = self.xc_point_var(k, q, i);
                self.set_bounds(Src::Var(v), lower, upper);
            }
        }
    }

    /// Builds the NLP: computes the sparsity patterns once.
    pub fn build(self) -> CollocationNlp {
        CollocationNlp::from_terms(self.terms)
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
