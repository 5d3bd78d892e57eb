//! The assembled NLP: sparsity computed once, values scattered without allocation.

use std::collections::HashMap;

use super::layout::Layout;
use super::model::{ModelDims, SharedMap};
use super::spec::OcpSpec;
use super::terms::{Element, ElementId, Quad, QuadId, Tag, Target, Terms};
use super::Src;
use crate::nlp::{Bounds, EvalResult, Nlp, NlpDims, Sparsity};

/// The pseudo-Huber loss ρ_δ(r) = 2δ²(√(1 + (r/δ)²) − 1) and its first two derivatives.
///
/// Scaled by 2 against the usual δ²(√(1+(r/δ)²) − 1) so that ρ_δ(r) = r² + O(r⁴/δ²) for
/// small residuals: a term keeps its quadratic weight near zero and grows only linearly
/// (slope 2δ) beyond δ. It is C^∞, which Ipopt's Newton steps need (the plain Huber
/// function has a discontinuous second derivative at |r| = δ).
pub fn pseudo_huber(r: f64, delta: f64) -> (f64, f64, f64) {
    let t = r / delta;
    let s = (1.0 + t * t).sqrt();
    (
        2.0 * delta * delta * (s - 1.0),
        2.0 * r / s,
        2.0 / (s * s * s),
    )
}

/// Offsets of one element's slices in the flat work buffers.
#[derive(Debug, Clone, Copy)]
struct Slices {
    z: usize,
    y: usize,
    jac: usize,
    hess: (usize, usize),
}

/// A transcribed optimal-control problem; implements `Nlp`. Cloning copies the data and
/// shares the model's maps.
#[derive(Clone)]
pub struct CollocationNlp {
    spec: OcpSpec,
    radau: crate::collocation::Radau,
    dims: ModelDims,
    maps: Vec<SharedMap>,
    map_jac: Vec<Vec<(usize, usize)>>,
    map_hess_nnz: Vec<usize>,
    elements: Vec<Element>,
    slices: Vec<Slices>,
    layout: Layout,
    // Data.
    fixed: Vec<f64>,
    dist: Vec<f64>,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    x0: Vec<f64>,
    lin: Vec<(usize, Src, f64)>,
    quads: Vec<Quad>,
    obj_lin: Vec<(Src, f64)>,
    // Sparsity and scatter maps.
    jac: Sparsity,
    hess: Sparsity,
    lin_jac: Vec<(usize, f64)>,
    elem_jac: Vec<(usize, usize, f64)>,
    elem_grad: Vec<(usize, usize, f64)>,
    elem_hess: Vec<(usize, usize, f64)>,
    /// (slot, quad index, 2·coef_a·coef_b): times obj_factor·weight.
    quad_hess: Vec<(usize, usize, f64)>,
    // Work buffers.
    z_all: Vec<f64>,
    /// (z_all index, variable) of every variable source in the elements' inputs: a new x
    /// rewrites only these (the MPC's parameters, fixed, are most of z).
    z_vars: Vec<(usize, usize)>,
    /// (z_all index, fixed index) of every fixed source, rewritten when a value changes.
    z_fixed: Vec<(usize, usize)>,
    fixed_stale: bool,
    y_all: Vec<f64>,
    jac_all: Vec<f64>,
    hess_buf: Vec<f64>,
    c_buf: Vec<f64>,
    mu_buf: Vec<f64>,
    have_x: bool,
    y_valid: bool,
    jac_valid: bool,
    /// For warm starts: the variable (row) holding the same quantity one sample later.
    var_next: Vec<Option<usize>>,
    row_next: Vec<Option<usize>>,
}

/// For each tagged index, the index with the same tag one sample later.
fn successor_map(tags: &[Option<Tag>]) -> Vec<Option<usize>> {
    let index: HashMap<Tag, usize> = tags
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (t, i)))
        .collect();
    tags.iter()
        .map(|t| t.and_then(|(k, b, i)| index.get(&(k + 1, b, i)).copied()))
        .collect()
}

fn shift(v: &[f64], next: &[Option<usize>]) -> Vec<f64> {
    next.iter()
        .enumerate()
        .map(|(i, n)| n.map_or(v[i], |j| v[j]))
        .collect()
}

fn slot(map: &mut HashMap<(usize, usize), usize>, pat: &mut Sparsity, r: usize, c: usize) -> usize {
    *map.entry((r, c)).or_insert_with(|| {
        pat.push(r, c);
        pat.nnz() - 1
    })
}

impl CollocationNlp {
    pub(super) fn from_terms(b: Terms) -> Self {
        let map_jac: Vec<_> = b.maps.iter().map(|m| m.jacobian_pattern()).collect();
        let map_hess: Vec<_> = b.maps.iter().map(|m| m.hessian_pattern()).collect();
        let n_d = b.dims.n_d;

        let mut jac = Sparsity::default();
        let mut jac_slot = HashMap::new();
        let mut lin_jac = Vec::new();
        for &(row, src, coef) in &b.lin {
            if let Src::Var(v) = src {
                lin_jac.push((slot(&mut jac_slot, &mut jac, row, v), coef));
            }
        }

        let mut hess = Sparsity::default();
        let mut hess_slot = HashMap::new();
        let mut slices = Vec::with_capacity(b.elements.len());
        let (mut nz, mut ny, mut nj) = (0, 0, 0);
        let mut elem_jac = Vec::new();
        let mut elem_grad = Vec::new();
        let mut elem_hess = Vec::new();
        let (mut z_vars, mut z_fixed) = (Vec::new(), Vec::new());
        let mut max_hess = 0;
        let mut max_out = 0;
        let mut max_data = 0;
        for e in &b.elements {
            let m = &b.maps[e.map];
            let pat = &map_jac[e.map];
            for (q, &(o, i)) in pat.iter().enumerate() {
                let Src::Var(v) = e.z[i] else { continue };
                for &(to, target, coef) in &e.targets {
                    if to != o {
                        continue;
                    }
                    match target {
                        Target::Row(r) => {
                            elem_jac.push((nj + q, slot(&mut jac_slot, &mut jac, r, v), coef))
                        }
                        Target::Objective => elem_grad.push((nj + q, v, coef)),
                    }
                }
            }
            let h0 = elem_hess.len();
            if !e.targets.is_empty() {
                for (q, &(a, c)) in map_hess[e.map].iter().enumerate() {
                    let (Src::Var(i), Src::Var(j)) = (e.z[a], e.z[c]) else {
                        continue;
                    };
                    let factor = if a != c && i == j { 2.0 } else { 1.0 };
                    let s = slot(&mut hess_slot, &mut hess, i.max(j), i.min(j));
                    elem_hess.push((q, s, factor));
                }
            }
            for (i, &src) in e.z.iter().enumerate() {
                match src {
                    Src::Var(v) => z_vars.push((nz + i, v)),
                    Src::Fixed(j) => z_fixed.push((nz + i, j)),
                }
            }
            slices.push(Slices {
                z: nz,
                y: ny,
                jac: nj,
                hess: (h0, elem_hess.len()),
            });
            nz += m.n_in();
            ny += m.n_out();
            nj += pat.len();
            max_hess = max_hess.max(map_hess[e.map].len());
            max_out = max_out.max(m.n_out());
            max_data = max_data.max(m.n_data());
        }

        let mut quad_hess = Vec::new();
        for (qi, quad) in b.quads.iter().enumerate() {
            // Every ordered pair of terms: H_ij = Σ 2w·c_a·c_b over terms on (i, j).
            for &(sa, ca) in &quad.terms {
                for &(sb, cb) in &quad.terms {
                    let (Src::Var(i), Src::Var(j)) = (sa, sb) else {
                        continue;
                    };
                    if i < j {
                        continue;
                    }
                    let s = slot(&mut hess_slot, &mut hess, i, j);
                    quad_hess.push((s, qi, 2.0 * ca * cb));
                }
            }
        }

        Self {
            spec: b.spec,
            radau: b.radau,
            dims: b.dims,
            maps: b.maps,
            map_jac,
            map_hess_nnz: map_hess.iter().map(Vec::len).collect(),
            elements: b.elements,
            slices,
            layout: b.layout,
            fixed: vec![0.0; b.n_fixed],
            dist: vec![0.0; (b.spec.intervals + 1) * n_d],
            x0: vec![0.0; b.n_vars],
            x_lower: b.x_lower,
            x_upper: b.x_upper,
            g_lower: b.g_lower,
            g_upper: b.g_upper,
            lin: b.lin,
            quads: b.quads,
            obj_lin: b.obj_lin,
            jac,
            hess,
            lin_jac,
            elem_jac,
            elem_grad,
            elem_hess,
            quad_hess,
            z_all: vec![0.0; nz],
            z_vars,
            z_fixed,
            fixed_stale: true,
            y_all: vec![0.0; ny],
            jac_all: vec![0.0; nj],
            hess_buf: vec![0.0; max_hess],
            c_buf: vec![0.0; max_data],
            mu_buf: vec![0.0; max_out],
            have_x: false,
            y_valid: false,
            jac_valid: false,
            var_next: successor_map(&b.var_tag),
            row_next: successor_map(&b.row_tag),
        }
    }

    /// Shifts a per-variable vector (x, z_L or z_U) by one sample: every time-tagged
    /// quantity takes its value one sample later; the last sample and untagged variables
    /// (parameters) keep theirs.
    pub fn shift_vars(&self, v: &[f64]) -> Vec<f64> {
        shift(v, &self.var_next)
    }

    /// Shifts the constraint multipliers λ by one sample, like `shift_vars`.
    pub fn shift_rows(&self, lambda: &[f64]) -> Vec<f64> {
        shift(lambda, &self.row_next)
    }

    /// The spec this problem was built with.
    pub fn spec(&self) -> OcpSpec {
        self.spec
    }

    /// The model's dimensions.
    pub fn model_dims(&self) -> ModelDims {
        self.dims
    }

    /// Number of NLP variables.
    pub fn n_vars(&self) -> usize {
        self.x0.len()
    }

    /// Number of NLP constraints.
    pub fn n_rows(&self) -> usize {
        self.g_lower.len()
    }

    // ----- data setters -------------------------------------------------------------

    /// Sets the disturbance vector d_k of node k (0..=K).
    pub fn set_disturbance(&mut self, k: usize, d: &[f64]) {
        let n = self.dims.n_d;
        assert_eq!(d.len(), n, "disturbance length");
        self.dist[k * n..(k + 1) * n].copy_from_slice(d);
        self.have_x = false;
    }

    /// Sets the value of a fixed source, or the starting value of a variable source.
    pub fn set_value(&mut self, src: Src, value: f64) {
        match src {
            Src::Fixed(j) => {
                self.fixed[j] = value;
                self.fixed_stale = true;
                self.have_x = false;
            }
            Src::Var(v) => self.x0[v] = value,
        }
    }

    /// Sets the bounds of a variable source (fixed sources are ignored).
    pub fn set_bounds(&mut self, src: Src, lower: f64, upper: f64) {
        if let Src::Var(v) = src {
            self.x_lower[v] = lower;
            self.x_upper[v] = upper;
        }
    }

    /// Sets the bounds of a constraint row.
    pub fn set_row_bounds(&mut self, row: usize, lower: f64, upper: f64) {
        self.g_lower[row] = lower;
        self.g_upper[row] = upper;
    }

    /// Sets the offset of a quadratic objective term (a measurement, a target).
    pub fn set_quad_offset(&mut self, q: QuadId, offset: f64) {
        self.quads[q.0].offset = offset;
    }

    /// Sets the weight of a quadratic objective term.
    pub fn set_quad_weight(&mut self, q: QuadId, weight: f64) {
        self.quads[q.0].weight = weight;
    }

    /// Makes a quadratic term robust: `Some(δ)` replaces r² by the pseudo-Huber ρ_δ(r)
    /// (same weight), `None` restores the plain square. δ must be finite and > 0.
    pub fn set_quad_huber(&mut self, q: QuadId, delta: Option<f64>) {
        self.quads[q.0].huber = delta;
    }

    /// The residual r = Σ coef·src + offset of a quadratic term at `x`.
    pub fn quad_residual_at(&self, q: QuadId, x: &[f64]) -> f64 {
        self.quad_residual(&self.quads[q.0], x)
    }

    /// Replaces the whole starting point.
    pub fn set_initial_point(&mut self, x0: &[f64]) {
        self.x0.copy_from_slice(x0);
    }

    /// Starting point from node values: node states, inputs and parameters as given, the
    /// collocation points interpolated linearly between nodes, process noise zero.
    pub fn set_guess_from_nodes(&mut self, xc: &[Vec<f64>], xd: &[Vec<f64>]) {
        let (n_xc, n_xd) = (self.dims.n_xc, self.dims.n_xd);
        for k in 0..=self.spec.intervals {
            for (i, &v) in xc[k].iter().enumerate().take(n_xc) {
                self.set_value_if_var(self.layout.xc_node[k * n_xc + i], v);
            }
            for (i, &v) in xd[k].iter().enumerate().take(n_xd) {
                self.set_value_if_var(self.layout.xd_node[k * n_xd + i], v);
            }
        }
        let taus = self.point_taus();
        for k in 0..self.spec.intervals {
            for (q, &tau) in taus.iter().enumerate() {
                for (i, (a, b)) in xc[k].iter().zip(&xc[k + 1]).enumerate().take(n_xc) {
                    self.x0[self.layout.point_var(k, q, i)] = (1.0 - tau) * a + tau * b;
                }
            }
        }
        for &v in &self.layout.w {
            self.x0[v] = 0.0;
        }
    }

    /// Times of the collocation points within a sample, as fractions τ ∈ (0, 1], in the
    /// order of the variables (element by element); the last is 1.
    pub fn point_taus(&self) -> Vec<f64> {
        let n_el = self.spec.elements_per_sample;
        (0..n_el)
            .flat_map(|el| {
                self.radau.tau[1..]
                    .iter()
                    .map(move |t| (el as f64 + t) / n_el as f64)
            })
            .collect()
    }

    /// Starting point from a trajectory simulated at `point_taus` (nodes and points).
    pub fn set_guess_from_trajectory(&mut self, t: &super::Trajectory) {
        self.set_guess_from_nodes(&t.xc, &t.xd);
        let n_pts = self.layout.points_per_sample;
        for (k, pts) in t.points.iter().enumerate().take(self.spec.intervals) {
            for (q, p) in pts.iter().enumerate().take(n_pts) {
                for (i, &v) in p.iter().enumerate() {
                    self.x0[self.layout.point_var(k, q, i)] = v;
                }
            }
        }
    }

    fn set_value_if_var(&mut self, s: Src, value: f64) {
        if let Src::Var(v) = s {
            self.x0[v] = value;
        }
    }

    // ----- layout and values -----------------------------------------------------------

    /// Where every quantity lives.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The value of a source at the point x.
    pub fn value(&self, src: Src, x: &[f64]) -> f64 {
        match src {
            Src::Var(v) => x[v],
            Src::Fixed(j) => self.fixed[j],
        }
    }

    /// Values of a list of sources at x.
    pub fn values(&self, srcs: &[Src], x: &[f64]) -> Vec<f64> {
        srcs.iter().map(|&s| self.value(s, x)).collect()
    }

    /// Evaluates an output element at x (outside the solver, e.g. for reports).
    pub fn eval_outputs(&self, e: ElementId, x: &[f64]) -> Vec<f64> {
        let el = &self.elements[e.0];
        let m = &self.maps[el.map];
        let z: Vec<f64> = self.values(&el.z, x);
        let n_d = self.dims.n_d;
        let c = &self.dist[el.node * n_d..(el.node + 1) * n_d];
        let mut y = vec![0.0; m.n_out()];
        m.eval(&z, c, &mut y);
        y
    }

    // ----- evaluation -------------------------------------------------------------------

    fn gather(&mut self, x: &[f64], new_x: bool) {
        if new_x || !self.have_x {
            if self.fixed_stale {
                for &(i, j) in &self.z_fixed {
                    self.z_all[i] = self.fixed[j];
                }
                self.fixed_stale = false;
            }
            for &(i, v) in &self.z_vars {
                self.z_all[i] = x[v];
            }
            self.have_x = true;
            self.y_valid = false;
            self.jac_valid = false;
        }
    }

    fn fill_c(&mut self, e: usize) -> usize {
        let el = &self.elements[e];
        let n_d = self.dims.n_d;
        self.c_buf[..n_d].copy_from_slice(&self.dist[el.node * n_d..(el.node + 1) * n_d]);
        match el.tau {
            Some(t) => {
                self.c_buf[n_d] = t;
                n_d + 1
            }
            None => n_d,
        }
    }

    fn ensure_outputs(&mut self, x: &[f64], new_x: bool) {
        self.gather(x, new_x);
        if self.y_valid {
            return;
        }
        for e in 0..self.elements.len() {
            let nc = self.fill_c(e);
            let (el, s) = (&self.elements[e], self.slices[e]);
            let m = &self.maps[el.map];
            let (n_in, n_out) = (el.z.len(), m.n_out());
            m.eval(
                &self.z_all[s.z..s.z + n_in],
                &self.c_buf[..nc],
                &mut self.y_all[s.y..s.y + n_out],
            );
        }
        self.y_valid = true;
    }

    fn ensure_jacobians(&mut self, x: &[f64], new_x: bool) {
        self.gather(x, new_x);
        if self.jac_valid {
            return;
        }
        for e in 0..self.elements.len() {
            let nc = self.fill_c(e);
            let (el, s) = (&self.elements[e], self.slices[e]);
            let nnz = self.map_jac[el.map].len();
            self.maps[el.map].jacobian(
                &self.z_all[s.z..s.z + el.z.len()],
                &self.c_buf[..nc],
                &mut self.jac_all[s.jac..s.jac + nnz],
            );
        }
        self.jac_valid = true;
    }

    fn src_value(&self, src: Src, x: &[f64]) -> f64 {
        match src {
            Src::Var(v) => x[v],
            Src::Fixed(j) => self.fixed[j],
        }
    }

    fn quad_residual(&self, q: &Quad, x: &[f64]) -> f64 {
        q.terms
            .iter()
            .map(|&(s, c)| c * self.src_value(s, x))
            .sum::<f64>()
            + q.offset
    }

    /// The Jacobian's shape as (rows, columns, nonzeros).
    pub fn jacobian_shape(&self) -> (usize, usize, usize) {
        (self.n_rows(), self.n_vars(), self.jac.nnz())
    }

    /// The Hessian's shape as (dimension, lower-triangle nonzeros).
    pub fn hessian_shape(&self) -> (usize, usize) {
        (self.n_vars(), self.hess.nnz())
    }
}

impl Nlp for CollocationNlp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: self.n_vars(),
            n_cons: self.n_rows(),
        }
    }

    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: self.x_lower.clone(),
            x_upper: self.x_upper.clone(),
            g_lower: self.g_lower.clone(),
            g_upper: self.g_upper.clone(),
        }
    }

    fn initial_point(&self) -> Vec<f64> {
        self.x0.clone()
    }

    fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64> {
        self.ensure_outputs(x, new_x);
        let mut f = 0.0;
        for &(s, c) in &self.obj_lin {
            f += c * self.src_value(s, x);
        }
        for q in &self.quads {
            let r = self.quad_residual(q, x);
            match q.huber {
                None => f += q.weight * r * r,
                Some(delta) => f += q.weight * pseudo_huber(r, delta).0,
            }
        }
        for (el, s) in self.elements.iter().zip(&self.slices) {
            for &(o, t, coef) in &el.targets {
                if t == Target::Objective {
                    f += coef * self.y_all[s.y + o];
                }
            }
        }
        Ok(f)
    }

    fn gradient(&mut self, x: &[f64], new_x: bool, grad: &mut [f64]) -> EvalResult {
        self.ensure_jacobians(x, new_x);
        grad.fill(0.0);
        for &(s, c) in &self.obj_lin {
            if let Src::Var(v) = s {
                grad[v] += c;
            }
        }
        for q in &self.quads {
            let r = self.quad_residual(q, x);
            match q.huber {
                None => {
                    for &(s, c) in &q.terms {
                        if let Src::Var(v) = s {
                            grad[v] += 2.0 * q.weight * r * c;
                        }
                    }
                }
                Some(delta) => {
                    let d1 = pseudo_huber(r, delta).1;
                    for &(s, c) in &q.terms {
                        if let Src::Var(v) = s {
                            grad[v] += q.weight * d1 * c;
                        }
                    }
                }
            }
        }
        for &(q, v, coef) in &self.elem_grad {
            grad[v] += coef * self.jac_all[q];
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult {
        self.ensure_outputs(x, new_x);
        g.fill(0.0);
        for &(row, s, coef) in &self.lin {
            g[row] += coef * self.src_value(s, x);
        }
        for (el, s) in self.elements.iter().zip(&self.slices) {
            for &(o, t, coef) in &el.targets {
                if let Target::Row(r) = t {
                    g[r] += coef * self.y_all[s.y + o];
                }
            }
        }
        Ok(())
    }

    fn jacobian_sparsity(&self) -> Sparsity {
        self.jac.clone()
    }

    fn jacobian_values(&mut self, x: &[f64], new_x: bool, values: &mut [f64]) -> EvalResult {
        self.ensure_jacobians(x, new_x);
        values.fill(0.0);
        for &(s, c) in &self.lin_jac {
            values[s] += c;
        }
        for &(q, s, c) in &self.elem_jac {
            values[s] += c * self.jac_all[q];
        }
        Ok(())
    }

    fn hessian_sparsity(&self) -> Sparsity {
        self.hess.clone()
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        new_x: bool,
        obj_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> EvalResult {
        self.gather(x, new_x);
        values.fill(0.0);
        for e in 0..self.elements.len() {
            let s = self.slices[e];
            if s.hess.0 == s.hess.1 {
                continue;
            }
            let el = &self.elements[e];
            let m = &self.maps[el.map];
            let n_out = m.n_out();
            let mu = &mut self.mu_buf[..n_out];
            mu.fill(0.0);
            for &(o, t, coef) in &el.targets {
                mu[o] += coef
                    * match t {
                        Target::Row(r) => lambda[r],
                        Target::Objective => obj_factor,
                    };
            }
            if mu.iter().all(|&v| v == 0.0) {
                continue;
            }
            let nc = self.fill_c(e);
            let el = &self.elements[e];
            let m = &self.maps[el.map];
            let nnz = self.map_hess_nnz[el.map];
            m.hessian(
                &self.z_all[s.z..s.z + el.z.len()],
                &self.c_buf[..nc],
                &self.mu_buf[..n_out],
                &mut self.hess_buf[..nnz],
            );
            for &(q, slot, factor) in &self.elem_hess[s.hess.0..s.hess.1] {
                values[slot] += factor * self.hess_buf[q];
            }
        }
        if obj_factor != 0.0 {
            for &(slot, qi, coef) in &self.quad_hess {
                let q = &self.quads[qi];
                match q.huber {
                    None => values[slot] += obj_factor * q.weight * coef,
                    Some(delta) => {
                        // coef = 2·c_a·c_b; ρ'' replaces the square's 2.
                        let d2 = pseudo_huber(self.quad_residual(q, x), delta).2;
                        values[slot] += obj_factor * q.weight * coef * 0.5 * d2;
                    }
                }
            }
        }
        Ok(())
    }
}
