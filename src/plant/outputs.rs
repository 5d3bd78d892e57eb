//! Air-side outputs of the plant as a `SmoothMap`: z = x (4n+2), c = d (3n+1),
//! y = [T_mix, T_sc, T_sh (n), P_c W, P_h W] (docs/design.md §4). EXMPC's objective and
//! constraints, the simulator's measurements and its energy meters all read these.

use crate::model::SmoothMap;

use super::{PlantLayout, PlantParams};

/// T_mix, T_sc, T_sh,i and the coil powers as functions of the plant state.
#[derive(Debug, Clone)]
pub struct PlantOutputs {
    p: PlantParams,
    l: PlantLayout,
    /// Flow weights w_i = m_i / m_tot.
    w: Vec<f64>,
    m_tot: f64,
}

impl PlantOutputs {
    /// Outputs of the plant described by `params` (η_c, η_h taken from it).
    pub fn new(params: PlantParams) -> Self {
        let m_tot = params.m_tot_kg_per_s();
        let w = params.m_kg_per_s.iter().map(|m| m / m_tot).collect();
        Self {
            l: params.layout(),
            p: params,
            w,
            m_tot,
        }
    }

    /// y index of T_mix.
    pub fn t_mix_index(&self) -> usize {
        0
    }
    /// y index of T_sc.
    pub fn t_sc_index(&self) -> usize {
        1
    }
    /// y index of T_sh,i.
    pub fn t_sh_index(&self, i: usize) -> usize {
        2 + i
    }
    /// y index of the cooling-coil power P_c (W).
    pub fn p_c_index(&self) -> usize {
        2 + self.l.n
    }
    /// y index of the total reheat power P_h (W).
    pub fn p_h_index(&self) -> usize {
        3 + self.l.n
    }

    /// Jacobian pattern in `jacobian` order (one function so the two cannot drift apart).
    fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (l, n) = (self.l, self.l.n);
        let ta = move |o: usize| (0..n).map(move |j| (o, l.t_a(j)));
        ta(0)
            .chain(ta(1))
            .chain([(1, l.v_c())])
            .chain((0..n).flat_map(move |i| ta(2 + i).chain([(2 + i, l.v_c()), (2 + i, l.v_h(i))])))
            .chain(ta(2 + n))
            .chain([(2 + n, l.v_c())])
            .chain((0..n).map(move |i| (3 + n, l.v_h(i))))
    }
}

impl SmoothMap for PlantOutputs {
    fn n_in(&self) -> usize {
        self.l.n_state()
    }

    fn n_out(&self) -> usize {
        self.l.n + 4
    }

    fn n_data(&self) -> usize {
        self.l.n_data()
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.entries().collect()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        (0..self.l.n)
            .map(|j| (self.l.v_c(), self.l.t_a(j)))
            .collect()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        let (p, l) = (&self.p, self.l);
        let t_ret: f64 = (0..l.n).map(|i| self.w[i] * z[l.t_a(i)]).sum();
        let t_mix = p.r_oa * c[l.t_amb()] + (1.0 - p.r_oa) * t_ret;
        let t_sc = t_mix - z[l.v_c()] * p.epsilon * (t_mix - p.t_chw_c);
        y[0] = t_mix;
        y[1] = t_sc;
        let mut p_h = 0.0;
        for i in 0..l.n {
            let rise = z[l.v_h(i)] * p.dt_max_k;
            y[2 + i] = t_sc + rise;
            p_h += p.m_kg_per_s[i] * p.c_pa_j_per_kgk * rise;
        }
        y[2 + l.n] = self.m_tot * p.c_pa_j_per_kgk * (t_mix - t_sc) / p.eta_c;
        y[3 + l.n] = p_h / p.eta_h;
    }

    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        let (p, l, n) = (&self.p, self.l, self.l.n);
        let t_ret: f64 = (0..n).map(|i| self.w[i] * z[l.t_a(i)]).sum();
        let t_mix = p.r_oa * c[l.t_amb()] + (1.0 - p.r_oa) * t_ret;
        let v_c = z[l.v_c()];
        let g = (1.0 - p.epsilon * v_c) * (1.0 - p.r_oa);
        let dtsc_dvc = -p.epsilon * (t_mix - p.t_chw_c);
        let mcp_c = self.m_tot * p.c_pa_j_per_kgk / p.eta_c;
        let mut k = 0;
        let mut put = |v: f64| {
            values[k] = v;
            k += 1;
        };
        for j in 0..n {
            put((1.0 - p.r_oa) * self.w[j]);
        }
        for j in 0..n {
            put(g * self.w[j]);
        }
        put(dtsc_dvc);
        for _ in 0..n {
            for j in 0..n {
                put(g * self.w[j]);
            }
            put(dtsc_dvc);
            put(p.dt_max_k);
        }
        for j in 0..n {
            put(mcp_c * p.epsilon * v_c * (1.0 - p.r_oa) * self.w[j]);
        }
        put(-mcp_c * dtsc_dvc);
        for i in 0..n {
            put(p.m_kg_per_s[i] * p.c_pa_j_per_kgk * p.dt_max_k / p.eta_h);
        }
    }

    fn hessian(&self, _z: &[f64], _c: &[f64], lambda: &[f64], values: &mut [f64]) {
        let (p, n) = (&self.p, self.l.n);
        // ∂²T_sc/∂v_c∂T_a,j = −ε(1−r_oa) w_j, shared by T_sc and every T_sh,i; P_c carries
        // the opposite sign times m_tot c_pa / η_c.
        let lam_sc: f64 = lambda[1] + lambda[2..2 + n].iter().sum::<f64>();
        let coef = -p.epsilon
            * (1.0 - p.r_oa)
            * (lam_sc - lambda[2 + n] * self.m_tot * p.c_pa_j_per_kgk / p.eta_c);
        for (v, w) in values.iter_mut().zip(&self.w) {
            *v = coef * w;
        }
    }
}
