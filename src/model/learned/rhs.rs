//! The zone energy balance of docs/design.md §5 as a smooth map (K/s):
//!
//! C_i dT_z,i/dt = Σ_j U_ij (T_z,j − T_z,i) + U_i0 (T_amb − T_z,i) + Q_occ,i + A_i η
//!                 + m_i c_pa (T_sh,i(τ) − T_z,i),
//!
//! with C in MJ/K (×1e6 J/K), U in kW/K (×1e3 W/K) and T_sh,i(τ) held to first or zero
//! order. Writing N_i for the right side in W, y_i = N_i / (1e6 C_i); N_i is bilinear in
//! (U, T_z) and linear elsewhere, so the Hessian holds the U–T_z terms over C and the
//! C–(everything N_i depends on) and C–C terms from the division.

use super::pattern::PatternBuilder;
use super::{LearnedModel, SupplyHold};
use crate::model::SmoothMap;

/// W per kW.
const W_PER_KW: f64 = 1e3;
/// J/K per MJ/K.
const J_PER_MJ: f64 = 1e6;

/// What one variable of N_i is and how N_i depends on it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Dep {
    /// T_z,i itself: ∂N/∂T_i = −1e3 (Σ U_ij + U_i0) − m_i c_pa.
    OwnZone,
    /// A neighbour's T_z,j: ∂N/∂T_j = 1e3 U_ij (the variable holding U_ij given).
    Neighbour { u_var: usize },
    /// T_sh,i,k: weight (1 − τ) (first order) or 1 (zero order) times m_i c_pa.
    SupplyStart,
    /// T_sh,i,k+1: weight τ times m_i c_pa (first order only).
    SupplyEnd,
    /// Partition U_ij: ∂N/∂U = 1e3 (T_j − T_i) (the variable holding T_j given).
    Partition { other_var: usize },
    /// Ambient U_i0: ∂N/∂U = 1e3 (T_amb − T_i).
    Ambient,
    /// Aperture A_i: ∂N/∂A = η.
    Aperture,
}

#[derive(Debug, Clone, PartialEq)]
struct ZoneDep {
    var: usize,
    dep: Dep,
    jac: usize,
    /// Hessian slot of (C_i, var).
    hess_c: usize,
}

#[derive(Debug, Clone, PartialEq)]
struct ZoneRows {
    t_var: usize,
    c_var: usize,
    c_jac: usize,
    c_c_hess: usize,
    deps: Vec<ZoneDep>,
    /// Hessian slots of the bilinear N terms with ∂²N = ±1e3: (slot, sign).
    bilinear: Vec<(usize, f64)>,
}

/// dT_z/dt in K/s of z = [xc (n), xd_k (n+1), xd_{k+1} (n+1), u (n+1), p (n_p)],
/// c = [T_amb, η, Q_occ (n), τ]. Independent of u, T_sc and the network weights.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedRhs {
    n: usize,
    n_in: usize,
    hold: SupplyHold,
    mc_w_per_k: Vec<f64>,
    zones: Vec<ZoneRows>,
    jac_pattern: Vec<(usize, usize)>,
    hess_pattern: Vec<(usize, usize)>,
}

impl LearnedRhs {
    pub(super) fn new(model: &LearnedModel) -> LearnedRhs {
        let n = model.n_zones();
        let l = model.layout();
        let p0 = 4 * n + 3;
        let sh_k = |i: usize| n + 1 + i;
        let sh_k1 = |i: usize| 2 * n + 2 + i;
        let hold = model.spec().hold;
        let mut jac = PatternBuilder::default();
        let mut hess = PatternBuilder::default();
        let mut zones = Vec::with_capacity(n);
        for i in 0..n {
            let t_var = i;
            let c_var = p0 + l.c_mj_per_k + i;
            let mut vars: Vec<(usize, Dep)> = vec![(t_var, Dep::OwnZone)];
            let mut partitions = Vec::new();
            for (e, &(a, b)) in model.spec().edges.iter().enumerate() {
                if a == i || b == i {
                    let j = if a == i { b } else { a };
                    let u_var = p0 + l.u_edges_kw_per_k + e;
                    vars.push((j, Dep::Neighbour { u_var }));
                    partitions.push((u_var, j));
                }
            }
            vars.push((sh_k(i), Dep::SupplyStart));
            if hold == SupplyHold::FirstOrder {
                vars.push((sh_k1(i), Dep::SupplyEnd));
            }
            for &(u_var, j) in &partitions {
                vars.push((u_var, Dep::Partition { other_var: j }));
            }
            let u_amb = p0 + l.u_amb_kw_per_k + i;
            vars.push((u_amb, Dep::Ambient));
            vars.push((p0 + l.a_m2 + i, Dep::Aperture));

            let deps = vars
                .into_iter()
                .map(|(var, dep)| ZoneDep {
                    var,
                    dep,
                    jac: jac.entry(i, var),
                    hess_c: hess.lower(c_var, var),
                })
                .collect();
            let c_jac = jac.entry(i, c_var);
            let c_c_hess = hess.lower(c_var, c_var);
            let mut bilinear = Vec::new();
            for &(u_var, j) in &partitions {
                bilinear.push((hess.lower(u_var, j), 1.0));
                bilinear.push((hess.lower(u_var, t_var), -1.0));
            }
            bilinear.push((hess.lower(u_amb, t_var), -1.0));
            zones.push(ZoneRows {
                t_var,
                c_var,
                c_jac,
                c_c_hess,
                deps,
                bilinear,
            });
        }
        LearnedRhs {
            n,
            n_in: p0 + l.n_params,
            hold,
            mc_w_per_k: model.flow_capacity_w_per_k(),
            zones,
            jac_pattern: jac.finish(),
            hess_pattern: hess.finish(),
        }
    }

    /// Weights of T_sh,i,k and T_sh,i,k+1 at τ.
    fn hold_weights(&self, tau: f64) -> (f64, f64) {
        match self.hold {
            SupplyHold::FirstOrder => (1.0 - tau, tau),
            SupplyHold::ZeroOrder => (1.0, 0.0),
        }
    }

    /// ∂N_i/∂(dep variable), W per unit of the variable.
    fn dn(&self, zone: usize, d: &ZoneDep, z: &[f64], c: &[f64]) -> f64 {
        let zr = &self.zones[zone];
        let t_i = z[zr.t_var];
        let mc = self.mc_w_per_k[zone];
        let (w0, w1) = self.hold_weights(c[self.n + 2]);
        match d.dep {
            Dep::OwnZone => {
                let u_sum: f64 = zr
                    .deps
                    .iter()
                    .filter(|x| matches!(x.dep, Dep::Partition { .. } | Dep::Ambient))
                    .map(|x| z[x.var])
                    .sum();
                -W_PER_KW * u_sum - mc
            }
            Dep::Neighbour { u_var } => W_PER_KW * z[u_var],
            Dep::SupplyStart => mc * w0,
            Dep::SupplyEnd => mc * w1,
            Dep::Partition { other_var } => W_PER_KW * (z[other_var] - t_i),
            Dep::Ambient => W_PER_KW * (c[0] - t_i),
            Dep::Aperture => c[1],
        }
    }

    /// N_i in W.
    fn net_heat_w(&self, zone: usize, z: &[f64], c: &[f64]) -> f64 {
        let zr = &self.zones[zone];
        let t_i = z[zr.t_var];
        let mc = self.mc_w_per_k[zone];
        let (w0, w1) = self.hold_weights(c[self.n + 2]);
        let mut q = c[2 + zone] - mc * t_i;
        for d in &zr.deps {
            q += match d.dep {
                Dep::OwnZone | Dep::Neighbour { .. } => 0.0,
                Dep::SupplyStart => mc * w0 * z[d.var],
                Dep::SupplyEnd => mc * w1 * z[d.var],
                Dep::Partition { other_var } => W_PER_KW * z[d.var] * (z[other_var] - t_i),
                Dep::Ambient => W_PER_KW * z[d.var] * (c[0] - t_i),
                Dep::Aperture => z[d.var] * c[1],
            };
        }
        q
    }
}

impl SmoothMap for LearnedRhs {
    fn n_in(&self) -> usize {
        self.n_in
    }

    fn n_out(&self) -> usize {
        self.n
    }

    fn n_data(&self) -> usize {
        self.n + 3
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        for (i, zr) in self.zones.iter().enumerate() {
            y[i] = self.net_heat_w(i, z, c) / (J_PER_MJ * z[zr.c_var]);
        }
    }

    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        for (i, zr) in self.zones.iter().enumerate() {
            let cap = J_PER_MJ * z[zr.c_var];
            for d in &zr.deps {
                values[d.jac] = self.dn(i, d, z, c) / cap;
            }
            values[zr.c_jac] = -self.net_heat_w(i, z, c) / (cap * z[zr.c_var]);
        }
    }

    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        for (i, zr) in self.zones.iter().enumerate() {
            let c_i = z[zr.c_var];
            let s = lambda[i] / (J_PER_MJ * c_i);
            values[zr.c_c_hess] += 2.0 * s * self.net_heat_w(i, z, c) / (c_i * c_i);
            for d in &zr.deps {
                values[d.hess_c] -= s * self.dn(i, d, z, c) / c_i;
            }
            for &(slot, sign) in &zr.bilinear {
                values[slot] += s * sign * W_PER_KW;
            }
        }
    }
}
