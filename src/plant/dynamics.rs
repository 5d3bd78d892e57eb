//! The plant's right-hand side dx/dt = f(x, u, d) as a `SmoothMap` (docs/design.md §4), with
//! exact sparse Jacobian and contracted Hessian. Local variables z = [x (4n+2), u (n+1)],
//! data c = d (3n+1), output y = dx/dt per second in the layout of x.
//!
//! Nonlinear terms: the bilinear v_c·T_a products inside T_sc (and through it T_sh,i and
//! the cooling loop's error), and the smooth saturation s(z) of the PI loops.

use crate::model::SmoothMap;

use super::{PlantLayout, PlantParams, SmoothSaturation};

/// How the valve and integrator states evolve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ValveMode {
    /// The PI loops of docs/design.md §4 drive the valves (the plant).
    #[default]
    PiLoops,
    /// Valves and integrators are held at their state values (dv/dt = dI/dt = 0): the
    /// zone model becomes linear, which the energy-balance tests use.
    Held,
}

const NONE: usize = usize::MAX;

/// dx/dt of the plant for a given `PlantParams`.
#[derive(Debug, Clone)]
pub struct PlantDynamics {
    p: PlantParams,
    l: PlantLayout,
    mode: ValveMode,
    /// Reheat valves seized at their position (fault injection; `eval` only).
    frozen_v_h: Vec<bool>,
    sat: SmoothSaturation,
    /// Flow weights w_i = m_i / m_tot of the return air.
    w: Vec<f64>,
    /// Per zone: (neighbour, UA_ij in W/K).
    nbrs: Vec<Vec<(usize, f64)>>,
    jac_pattern: Vec<(usize, usize)>,
    jac_pos: Vec<usize>,
    hess_pattern: Vec<(usize, usize)>,
    hess_pos: Vec<usize>,
}

/// Air-side quantities shared by eval and the derivatives.
struct AirSide {
    t_sc: f64,
    /// ∂T_sc/∂T_a,j = g · w_j with g = (1 − ε v_c)(1 − r_oa).
    g: f64,
    /// ∂T_sc/∂v_c = −ε (T_mix − T_chw).
    dtsc_dvc: f64,
    /// ∂²T_sc/∂v_c∂T_a,j = q · w_j with q = −ε (1 − r_oa).
    q: f64,
}

impl PlantDynamics {
    /// The plant's right-hand side with PI loops.
    pub fn new(params: PlantParams) -> Self {
        Self::with_mode(params, ValveMode::PiLoops)
    }

    /// The right-hand side with the given valve mode.
    pub fn with_mode(params: PlantParams, mode: ValveMode) -> Self {
        let l = params.layout();
        let n = l.n;
        let m_tot = params.m_tot_kg_per_s();
        let w = params.m_kg_per_s.iter().map(|m| m / m_tot).collect();
        let mut nbrs = vec![Vec::new(); n];
        for &(i, j, ua) in &params.ua_partition_w_per_k {
            nbrs[i].push((j, ua));
            nbrs[j].push((i, ua));
        }
        let n_in = l.n_state() + l.n_input();
        let n_out = l.n_state();
        let (tcs, tzs) = (l.n_state() + l.t_cs(), |i: usize| l.n_state() + l.t_zs(i));

        let mut jac_pattern = Vec::new();
        let mut jac_pos = vec![NONE; n_out * n_in];
        let mut jpush = |o: usize, i: usize| {
            if jac_pos[o * n_in + i] == NONE {
                jac_pos[o * n_in + i] = jac_pattern.len();
                jac_pattern.push((o, i));
            }
        };
        for i in 0..n {
            for j in 0..n {
                jpush(l.t_a(i), l.t_a(j));
            }
            jpush(l.t_a(i), l.t_m(i));
            jpush(l.t_a(i), l.v_c());
            jpush(l.t_a(i), l.v_h(i));
            jpush(l.t_m(i), l.t_a(i));
            jpush(l.t_m(i), l.t_m(i));
        }
        for o in [l.i_c(), l.v_c()] {
            for j in 0..n {
                jpush(o, l.t_a(j));
            }
            jpush(o, l.v_c());
            jpush(o, l.i_c());
            jpush(o, tcs);
        }
        for i in 0..n {
            for o in [l.i_h(i), l.v_h(i)] {
                jpush(o, l.t_a(i));
                jpush(o, l.i_h(i));
                jpush(o, tzs(i));
            }
            jpush(l.v_h(i), l.v_h(i));
        }

        let mut hess_pattern = Vec::new();
        let mut hess_pos = vec![NONE; n_in * n_in];
        let mut hpush = |r: usize, c: usize| {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            if hess_pos[r * n_in + c] == NONE {
                hess_pos[r * n_in + c] = hess_pattern.len();
                hess_pattern.push((r, c));
            }
        };
        let cool_vars: Vec<usize> = (0..n)
            .map(|j| l.t_a(j))
            .chain([l.v_c(), l.i_c(), tcs])
            .collect();
        for (a, &ra) in cool_vars.iter().enumerate() {
            for &rb in &cool_vars[..=a] {
                hpush(ra, rb);
            }
        }
        for i in 0..n {
            let heat_vars = [l.t_a(i), l.i_h(i), tzs(i)];
            for (a, &ra) in heat_vars.iter().enumerate() {
                for &rb in &heat_vars[..=a] {
                    hpush(ra, rb);
                }
            }
        }

        Self {
            sat: params.saturation(),
            p: params,
            l,
            mode,
            frozen_v_h: vec![false; n],
            w,
            nbrs,
            jac_pattern,
            jac_pos,
            hess_pattern,
            hess_pos,
        }
    }

    /// The parameters this map was built from.
    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    /// The vector layouts.
    pub fn layout(&self) -> PlantLayout {
        self.l
    }

    /// Seizes (`true`) or frees zone `zone`'s reheat valve: a seized valve and its
    /// integrator stop moving. A fault of the simulated plant: only `eval` honours it
    /// (the derivatives describe the healthy plant, which is what EXMPC models).
    pub fn set_reheat_valve_frozen(&mut self, zone: usize, frozen: bool) {
        self.frozen_v_h[zone] = frozen;
    }

    /// Whether zone `zone`'s reheat valve is seized.
    pub fn reheat_valve_frozen(&self, zone: usize) -> bool {
        self.frozen_v_h[zone]
    }

    /// The valve mode.
    pub fn mode(&self) -> ValveMode {
        self.mode
    }

    fn air_side(&self, z: &[f64], c: &[f64]) -> AirSide {
        let p = &self.p;
        let l = self.l;
        let t_ret: f64 = (0..l.n).map(|i| self.w[i] * z[l.t_a(i)]).sum();
        let t_mix = p.r_oa * c[l.t_amb()] + (1.0 - p.r_oa) * t_ret;
        let v_c = z[l.v_c()];
        AirSide {
            t_sc: t_mix - v_c * p.epsilon * (t_mix - p.t_chw_c),
            g: (1.0 - p.epsilon * v_c) * (1.0 - p.r_oa),
            dtsc_dvc: -p.epsilon * (t_mix - p.t_chw_c),
            q: -p.epsilon * (1.0 - p.r_oa),
        }
    }

    fn z_c(&self, z: &[f64], a: &AirSide) -> f64 {
        let l = self.l;
        self.p.k_c_per_k * (a.t_sc - z[l.n_state() + l.t_cs()]) + z[l.i_c()]
    }

    fn z_h(&self, z: &[f64], i: usize) -> f64 {
        let l = self.l;
        self.p.k_h_per_k * (z[l.n_state() + l.t_zs(i)] - z[l.t_a(i)]) + z[l.i_h(i)]
    }

    /// Index and value of entry k of ∇z_c over [T_a (n), v_c, I_c, T_cs].
    fn grad_z_c(&self, a: &AirSide, k: usize) -> (usize, f64) {
        let l = self.l;
        let kc = self.p.k_c_per_k;
        match k.checked_sub(l.n) {
            None => (l.t_a(k), kc * a.g * self.w[k]),
            Some(0) => (l.v_c(), kc * a.dtsc_dvc),
            Some(1) => (l.i_c(), 1.0),
            _ => (l.n_state() + l.t_cs(), -kc),
        }
    }

    fn add_j(&self, values: &mut [f64], o: usize, i: usize, v: f64) {
        values[self.jac_pos[o * (self.l.n_state() + self.l.n_input()) + i]] += v;
    }

    fn add_h(&self, values: &mut [f64], r: usize, c: usize, v: f64) {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        values[self.hess_pos[r * (self.l.n_state() + self.l.n_input()) + c]] += v;
    }
}

impl SmoothMap for PlantDynamics {
    fn n_in(&self) -> usize {
        self.l.n_state() + self.l.n_input()
    }

    fn n_out(&self) -> usize {
        self.l.n_state()
    }

    fn n_data(&self) -> usize {
        self.l.n_data()
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        let (p, l) = (&self.p, self.l);
        let a = self.air_side(z, c);
        let t_amb = c[l.t_amb()];
        for i in 0..l.n {
            let (t_a, t_m) = (z[l.t_a(i)], z[l.t_m(i)]);
            let t_sh = a.t_sc + z[l.v_h(i)] * p.dt_max_k;
            let q_sol = p.shgc * p.a_win_m2[i] * c[l.i_facade(i)];
            let q_occ = c[l.q_occ(i)];
            let partitions: f64 = self.nbrs[i]
                .iter()
                .map(|&(j, ua)| ua * (z[l.t_a(j)] - t_a))
                .sum();
            y[l.t_a(i)] = (partitions
                + p.ua_win_w_per_k[i] * (t_amb - t_a)
                + p.ua_am_w_per_k[i] * (t_m - t_a)
                + p.gain_fraction_air * q_occ
                + p.solar_fraction_air * q_sol
                + p.m_kg_per_s[i] * p.c_pa_j_per_kgk * (t_sh - t_a)
                + c[l.q_other(i)])
                / p.c_a_j_per_k[i];
            y[l.t_m(i)] = (p.ua_am_w_per_k[i] * (t_a - t_m)
                + p.ua_wall_w_per_k[i] * (t_amb - t_m)
                + (1.0 - p.gain_fraction_air) * q_occ
                + (1.0 - p.solar_fraction_air) * q_sol)
                / p.c_m_j_per_k[i];
        }
        match self.mode {
            ValveMode::Held => {
                y[2 * l.n..l.n_state()].fill(0.0);
            }
            ValveMode::PiLoops => {
                let e_c = a.t_sc - z[l.n_state() + l.t_cs()];
                let z_c = self.z_c(z, &a);
                let s_c = self.sat.value(z_c);
                y[l.i_c()] = p.k_c_per_k / p.ti_c_s * e_c + (s_c - z_c) / p.t_aw_s;
                y[l.v_c()] = (s_c - z[l.v_c()]) / p.tau_s;
                for i in 0..l.n {
                    let e_h = z[l.n_state() + l.t_zs(i)] - z[l.t_a(i)];
                    let z_h = self.z_h(z, i);
                    let s_h = self.sat.value(z_h);
                    y[l.i_h(i)] = p.k_h_per_k / p.ti_h_s * e_h + (s_h - z_h) / p.t_aw_s;
                    y[l.v_h(i)] = (s_h - z[l.v_h(i)]) / p.tau_s;
                    if self.frozen_v_h[i] {
                        y[l.i_h(i)] = 0.0;
                        y[l.v_h(i)] = 0.0;
                    }
                }
            }
        }
    }

    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        let (p, l) = (&self.p, self.l);
        values.fill(0.0);
        let a = self.air_side(z, c);
        for i in 0..l.n {
            let (ca, mc) = (p.c_a_j_per_k[i], p.m_kg_per_s[i] * p.c_pa_j_per_kgk);
            let o = l.t_a(i);
            for j in 0..l.n {
                self.add_j(values, o, l.t_a(j), mc * a.g * self.w[j] / ca);
            }
            let mut diag = p.ua_win_w_per_k[i] + p.ua_am_w_per_k[i] + mc;
            for &(j, ua) in &self.nbrs[i] {
                self.add_j(values, o, l.t_a(j), ua / ca);
                diag += ua;
            }
            self.add_j(values, o, l.t_a(i), -diag / ca);
            self.add_j(values, o, l.t_m(i), p.ua_am_w_per_k[i] / ca);
            self.add_j(values, o, l.v_c(), mc * a.dtsc_dvc / ca);
            self.add_j(values, o, l.v_h(i), mc * p.dt_max_k / ca);
            let cm = p.c_m_j_per_k[i];
            self.add_j(values, l.t_m(i), l.t_a(i), p.ua_am_w_per_k[i] / cm);
            self.add_j(
                values,
                l.t_m(i),
                l.t_m(i),
                -(p.ua_am_w_per_k[i] + p.ua_wall_w_per_k[i]) / cm,
            );
        }
        if self.mode == ValveMode::Held {
            return;
        }
        let z_c = self.z_c(z, &a);
        let s1 = self.sat.slope(z_c);
        let (ki, kc) = (p.k_c_per_k / p.ti_c_s, p.k_c_per_k);
        for k in 0..l.n + 3 {
            let (idx, dz) = self.grad_z_c(&a, k);
            // ∇e_c = ∇z_c / K_c except for I_c, which enters z_c only.
            let de = if idx == l.i_c() { 0.0 } else { dz / kc };
            self.add_j(values, l.i_c(), idx, ki * de + (s1 - 1.0) / p.t_aw_s * dz);
            self.add_j(values, l.v_c(), idx, s1 * dz / p.tau_s);
        }
        self.add_j(values, l.v_c(), l.v_c(), -1.0 / p.tau_s);
        let kh = p.k_h_per_k;
        let kih = kh / p.ti_h_s;
        for i in 0..l.n {
            let s1 = self.sat.slope(self.z_h(z, i));
            let tzs = l.n_state() + l.t_zs(i);
            for (idx, dz, de) in [(l.t_a(i), -kh, -1.0), (l.i_h(i), 1.0, 0.0), (tzs, kh, 1.0)] {
                self.add_j(values, l.i_h(i), idx, kih * de + (s1 - 1.0) / p.t_aw_s * dz);
                self.add_j(values, l.v_h(i), idx, s1 * dz / p.tau_s);
            }
            self.add_j(values, l.v_h(i), l.v_h(i), -1.0 / p.tau_s);
        }
    }

    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        let (p, l) = (&self.p, self.l);
        values.fill(0.0);
        let a = self.air_side(z, c);
        // Coefficient of ∂²T_sc/∂v_c∂T_a,j = q w_j collected over every output using T_sc.
        let mut coef: f64 = (0..l.n)
            .map(|i| lambda[l.t_a(i)] * p.m_kg_per_s[i] * p.c_pa_j_per_kgk / p.c_a_j_per_k[i])
            .sum();
        if self.mode == ValveMode::PiLoops {
            let z_c = self.z_c(z, &a);
            let (_, s1, s2) = self.sat.all(z_c);
            let (lam_i, lam_v) = (lambda[l.i_c()], lambda[l.v_c()]);
            let kc = p.k_c_per_k;
            // dI_c = (K_c/Ti_c) e_c + (s − z_c)/T_aw, dv_c = (s − v_c)/τ; ∇²z_c = K_c ∇²T_sc.
            coef +=
                lam_i * (kc / p.ti_c_s + (s1 - 1.0) / p.t_aw_s * kc) + lam_v * s1 / p.tau_s * kc;
            let outer = s2 * (lam_i / p.t_aw_s + lam_v / p.tau_s);
            if outer != 0.0 {
                for ka in 0..l.n + 3 {
                    let (ia, ga) = self.grad_z_c(&a, ka);
                    for kb in 0..=ka {
                        let (ib, gb) = self.grad_z_c(&a, kb);
                        self.add_h(values, ia, ib, outer * ga * gb);
                    }
                }
            }
            let kh = p.k_h_per_k;
            for i in 0..l.n {
                let s2 = self.sat.curvature(self.z_h(z, i));
                let outer = s2 * (lambda[l.i_h(i)] / p.t_aw_s + lambda[l.v_h(i)] / p.tau_s);
                let g = [
                    (l.t_a(i), -kh),
                    (l.i_h(i), 1.0),
                    (l.n_state() + l.t_zs(i), kh),
                ];
                for (ka, &(ia, ga)) in g.iter().enumerate() {
                    for &(ib, gb) in &g[..=ka] {
                        self.add_h(values, ia, ib, outer * ga * gb);
                    }
                }
            }
        }
        for j in 0..l.n {
            self.add_h(values, l.v_c(), l.t_a(j), coef * a.q * self.w[j]);
        }
    }
}
