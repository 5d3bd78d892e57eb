//! The zone energy balances of docs/design.md §5.2 as one smooth map (K/s). Air node of
//! zone i, in either zone form:
//!
//! C_i dT_z,i/dt = Σ_j U_ij (T_z,j − T_z,i) + U_i0 (T_amb − T_z,i) + m_i c_pa (T_sh,i(τ) − T_z,i)
//!                 + [one-node] Q_occ,i + A_i η
//!                 + [two-node] U_am,i (T_m,i − T_z,i) + f_q,i Q_occ,i + A_i I_i,
//!
//! and the two-node zone's mass node
//!
//! C_m,i dT_m,i/dt = U_am,i (T_z,i − T_m,i) + (1 − f_q,i) Q_occ,i + A_m,i I_i,
//!
//! with C in MJ/K (×1e6 J/K), U in kW/K (×1e3 W/K), η the GHI and I_i the zone's facade
//! irradiance, T_sh,i(τ) held to first or zero order.
//!
//! Writing N_r for a node's net heat flow in W, y_r = N_r / (1e6 C_r). Every N_r is a sum
//! of data terms, terms linear in one variable (times data) and conductance terms
//! 1e3 U (X − T), which are bilinear; C_r never appears in N_r. So the Hessian holds the
//! U–T terms over C, the C–(everything N_r depends on) terms and C–C from the division.

use super::pattern::PatternBuilder;
use super::{LearnedModel, SupplyHold};
use crate::model::SmoothMap;

/// W per kW.
const W_PER_KW: f64 = 1e3;
/// J/K per MJ/K.
const J_PER_MJ: f64 = 1e6;

/// Which part of the supply hold weights a linear term.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Hold {
    /// Weight 1.
    None,
    /// T_sh,i,k: (1 − τ) (first order) or 1 (zero order).
    Start,
    /// T_sh,i,k+1: τ (first order) or 0 (zero order).
    End,
}

/// The far side X of a conductance term 1e3 U (X − T).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Far {
    /// Another node's temperature, with the Jacobian slot and the (C, X) and (U, X) Hessian
    /// slots of that variable.
    Var {
        var: usize,
        jac: usize,
        hess_c: usize,
        hess_u: usize,
    },
    /// A data entry (T_amb).
    Data(usize),
}

/// One term of a node's net heat flow N_r, with its derivative slots.
#[derive(Debug, Clone, PartialEq)]
enum Term {
    /// coef · c[data].
    Data { data: usize, coef: f64 },
    /// coef · w_hold(τ) · z[var] · (c[data] or 1).
    Linear {
        var: usize,
        coef: f64,
        data: Option<usize>,
        hold: Hold,
        jac: usize,
        hess_c: usize,
    },
    /// 1e3 · z[u] · (X − z[t]).
    Conductance {
        u: usize,
        far: Far,
        t: usize,
        /// Jacobian and (C, ·) Hessian slots of U and T; the (U, T) Hessian slot.
        jac_u: usize,
        hess_c_u: usize,
        jac_t: usize,
        hess_c_t: usize,
        hess_ut: usize,
    },
}

/// One thermal node: its capacitance variable and the terms of its net heat flow.
#[derive(Debug, Clone, PartialEq)]
struct NodeRow {
    c_var: usize,
    c_jac: usize,
    c_c_hess: usize,
    terms: Vec<Term>,
}

/// A term before its slots are known.
enum Spec {
    Data(usize, f64),
    Linear(usize, f64, Option<usize>, Hold),
    /// (u, Some(far var) or None for data far, far data index, t).
    Conductance(usize, Option<usize>, usize, usize),
}

/// dT/dt in K/s of every continuous state (air nodes, then mass nodes) as a function of
/// z = [xc (n_c), xd_k (n+1), xd_{k+1} (n+1), u (n+1), p (n_p)], c = [d (2n+2), τ].
/// Independent of u, T_sc and the network weights.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedRhs {
    n_out: usize,
    n_in: usize,
    n_data: usize,
    hold: SupplyHold,
    rows: Vec<NodeRow>,
    jac_pattern: Vec<(usize, usize)>,
    hess_pattern: Vec<(usize, usize)>,
}

impl LearnedRhs {
    pub(super) fn new(model: &LearnedModel) -> LearnedRhs {
        let n = model.n_zones();
        let l = model.layout();
        let xs = model.states();
        let dl = model.disturbances();
        let n_c = xs.continuous().len();
        let two_node = xs.mass;
        let (sh_k, sh_k1) = (|i: usize| n_c + 1 + i, |i: usize| n_c + n + 2 + i);
        let p0 = n_c + 3 * (n + 1);
        let hold = model.spec().hold;
        let mc = model.flow_capacity_w_per_k();
        let t_amb = super::Disturbances::T_AMB;
        let mut specs: Vec<(usize, Vec<Spec>)> = Vec::with_capacity(n_c);
        for (i, &mc_i) in mc.iter().enumerate() {
            let t = xs.t_z().start + i;
            let q = dl.q_occ().start + i;
            let mut terms = Vec::new();
            for (e, &(a, b)) in model.spec().edges.iter().enumerate() {
                if a == i || b == i {
                    let j = if a == i { b } else { a };
                    terms.push(Spec::Conductance(
                        p0 + l.u_edges_kw_per_k + e,
                        Some(j),
                        0,
                        t,
                    ));
                }
            }
            terms.push(Spec::Conductance(p0 + l.u_amb_kw_per_k + i, None, t_amb, t));
            terms.push(Spec::Linear(t, -mc_i, None, Hold::None));
            terms.push(Spec::Linear(sh_k(i), mc_i, None, Hold::Start));
            if hold == SupplyHold::FirstOrder {
                terms.push(Spec::Linear(sh_k1(i), mc_i, None, Hold::End));
            }
            let a = p0 + l.a_m2 + i;
            if two_node {
                let t_m = xs.t_m().start + i;
                let f_q = p0 + l.f_q + i;
                terms.push(Spec::Conductance(p0 + l.u_am_kw_per_k + i, Some(t_m), 0, t));
                terms.push(Spec::Linear(f_q, 1.0, Some(q), Hold::None));
                terms.push(Spec::Linear(
                    a,
                    1.0,
                    Some(dl.facade().start + i),
                    Hold::None,
                ));
            } else {
                terms.push(Spec::Data(q, 1.0));
                terms.push(Spec::Linear(
                    a,
                    1.0,
                    Some(super::Disturbances::GHI),
                    Hold::None,
                ));
            }
            specs.push((p0 + l.c_mj_per_k + i, terms));
        }
        if two_node {
            for i in 0..n {
                let (t, t_m) = (xs.t_z().start + i, xs.t_m().start + i);
                let q = dl.q_occ().start + i;
                let terms = vec![
                    Spec::Conductance(p0 + l.u_am_kw_per_k + i, Some(t), 0, t_m),
                    Spec::Data(q, 1.0),
                    Spec::Linear(p0 + l.f_q + i, -1.0, Some(q), Hold::None),
                    Spec::Linear(
                        p0 + l.a_m_m2 + i,
                        1.0,
                        Some(dl.facade().start + i),
                        Hold::None,
                    ),
                ];
                specs.push((p0 + l.c_m_mj_per_k + i, terms));
            }
        }

        let mut jac = PatternBuilder::default();
        let mut hess = PatternBuilder::default();
        let rows = specs
            .into_iter()
            .enumerate()
            .map(|(r, (c_var, terms))| {
                let terms = terms
                    .into_iter()
                    .map(|s| match s {
                        Spec::Data(data, coef) => Term::Data { data, coef },
                        Spec::Linear(var, coef, data, hold) => Term::Linear {
                            var,
                            coef,
                            data,
                            hold,
                            jac: jac.entry(r, var),
                            hess_c: hess.lower(c_var, var),
                        },
                        Spec::Conductance(u, far_var, far_data, t) => Term::Conductance {
                            u,
                            far: match far_var {
                                Some(var) => Far::Var {
                                    var,
                                    jac: jac.entry(r, var),
                                    hess_c: hess.lower(c_var, var),
                                    hess_u: hess.lower(u, var),
                                },
                                None => Far::Data(far_data),
                            },
                            t,
                            jac_u: jac.entry(r, u),
                            hess_c_u: hess.lower(c_var, u),
                            jac_t: jac.entry(r, t),
                            hess_c_t: hess.lower(c_var, t),
                            hess_ut: hess.lower(u, t),
                        },
                    })
                    .collect();
                NodeRow {
                    c_var,
                    c_jac: jac.entry(r, c_var),
                    c_c_hess: hess.lower(c_var, c_var),
                    terms,
                }
            })
            .collect();
        LearnedRhs {
            n_out: n_c,
            n_in: p0 + l.n_params,
            n_data: dl.len() + 1,
            hold,
            rows,
            jac_pattern: jac.finish(),
            hess_pattern: hess.finish(),
        }
    }

    /// Weight of a linear term at τ.
    fn hold_weight(&self, h: Hold, tau: f64) -> f64 {
        match (h, self.hold) {
            (Hold::None, _) => 1.0,
            (Hold::Start, SupplyHold::FirstOrder) => 1.0 - tau,
            (Hold::End, SupplyHold::FirstOrder) => tau,
            (Hold::Start, SupplyHold::ZeroOrder) => 1.0,
            (Hold::End, SupplyHold::ZeroOrder) => 0.0,
        }
    }

    fn tau(&self, c: &[f64]) -> f64 {
        c[self.n_data - 1]
    }

    /// N_r in W.
    fn net_heat_w(&self, row: &NodeRow, z: &[f64], c: &[f64]) -> f64 {
        let tau = self.tau(c);
        row.terms
            .iter()
            .map(|t| match *t {
                Term::Data { data, coef } => coef * c[data],
                Term::Linear {
                    var,
                    coef,
                    data,
                    hold,
                    ..
                } => coef * self.hold_weight(hold, tau) * z[var] * data.map_or(1.0, |j| c[j]),
                Term::Conductance { u, far, t, .. } => {
                    W_PER_KW * z[u] * (far_value(far, z, c) - z[t])
                }
            })
            .sum()
    }

    /// Calls `f(jacobian slot, (C, var) Hessian slot, ∂N/∂var)` for every first
    /// derivative of N_r (a variable can appear in several terms: the calls add up).
    fn for_each_partial(
        &self,
        row: &NodeRow,
        z: &[f64],
        c: &[f64],
        mut f: impl FnMut(usize, usize, f64),
    ) {
        let tau = self.tau(c);
        for t in &row.terms {
            match *t {
                Term::Data { .. } => {}
                Term::Linear {
                    coef,
                    data,
                    hold,
                    jac,
                    hess_c,
                    ..
                } => f(
                    jac,
                    hess_c,
                    coef * self.hold_weight(hold, tau) * data.map_or(1.0, |j| c[j]),
                ),
                Term::Conductance {
                    u,
                    far,
                    t,
                    jac_u,
                    hess_c_u,
                    jac_t,
                    hess_c_t,
                    ..
                } => {
                    f(jac_u, hess_c_u, W_PER_KW * (far_value(far, z, c) - z[t]));
                    f(jac_t, hess_c_t, -W_PER_KW * z[u]);
                    if let Far::Var { jac, hess_c, .. } = far {
                        f(jac, hess_c, W_PER_KW * z[u]);
                    }
                }
            }
        }
    }
}

fn far_value(far: Far, z: &[f64], c: &[f64]) -> f64 {
    match far {
        Far::Var { var, .. } => z[var],
        Far::Data(j) => c[j],
    }
}

impl SmoothMap for LearnedRhs {
    fn n_in(&self) -> usize {
        self.n_in
    }

    fn n_out(&self) -> usize {
        self.n_out
    }

    fn n_data(&self) -> usize {
        self.n_data
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        for (yr, row) in y.iter_mut().zip(&self.rows) {
            *yr = self.net_heat_w(row, z, c) / (J_PER_MJ * z[row.c_var]);
        }
    }

    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        for row in &self.rows {
            let cap = J_PER_MJ * z[row.c_var];
            self.for_each_partial(row, z, c, |jac, _, d| values[jac] += d / cap);
            values[row.c_jac] = -self.net_heat_w(row, z, c) / (cap * z[row.c_var]);
        }
    }

    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        for (row, &lam) in self.rows.iter().zip(lambda) {
            let c_r = z[row.c_var];
            let s = lam / (J_PER_MJ * c_r);
            values[row.c_c_hess] += 2.0 * s * self.net_heat_w(row, z, c) / (c_r * c_r);
            self.for_each_partial(row, z, c, |_, hess_c, d| values[hess_c] -= s * d / c_r);
            for t in &row.terms {
                if let Term::Conductance { far, hess_ut, .. } = *t {
                    values[hess_ut] -= s * W_PER_KW;
                    if let Far::Var { hess_u, .. } = far {
                        values[hess_u] += s * W_PER_KW;
                    }
                }
            }
        }
    }
}
