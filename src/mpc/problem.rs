//! The economic MPC's NLP over the generic transcription (docs/design.md §8).
//!
//! min Σ_{l=1..N} (P_c,l + P_h,l)·Δt/3.6e6 + Σ_{l=0..N−1} R‖u_l − u_{l−1}‖² + ρ Σ (s⁻ + s⁺)
//!     [+ w Σ_{l=0..N−1} (T_cs,hi − T_cs,l), the optional tie-break]
//!     [+ Σ_{l=1..N} m_tot c_pa s_mix,l·Δt/3.6e6 with T_sc − T_mix ≤ s_mix, s_mix ≥ 0, for a
//!      model whose coil-off plateau may sit above T_mix (`soft_mix_limit_w_per_k`)]
//! s.t. the model, T_heat − s⁻ ≤ T_z ≤ T_cool + s⁺, T_sc,min ≤ T_sc ≤ T_sc^u(t_l),
//! T_sc ≤ T_sh,i ≤ T_sh,max, T_sc ≤ T_mix (or priced, above) at nodes 1..N, the input
//! bounds, and T_cs,l ≤ T_mix,l (l = 0..N−1) for a model whose cooling input is an
//! effective setpoint (`setpoint_at_most_mix`). Limits on an output that is a state are variable bounds (no row), and
//! T_sc ≤ T_sh,i is left out for a model that keeps it by construction (the learned
//! model's bounded form): the same NLP with fewer KKT rows.

use super::MpcSettings;
use crate::model::{HvacModel, HvacOutputs};
use crate::transcription::{
    CollocationNlp, Freedom, OcpBuilder, OcpSpec, QuadId, Src, TranscriptionError,
};

/// Joules per kWh.
pub const J_PER_KWH: f64 = 3.6e6;

/// Where a node's limits on one model output live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputLimit {
    /// Bounds of the variable that is the output (`HvacModel::output_state`).
    Bound(Src),
    /// A constraint row on the output.
    Row(usize),
}

/// The MPC's NLP with handles to the data that change from sample to sample.
#[derive(Clone)]
pub struct MpcProblem {
    /// The transcribed NLP.
    pub nlp: CollocationNlp,
    /// Zone count n.
    pub n_zones: usize,
    /// Comfort rows (lower, upper) for node l = 1..N (index l−1), zone i.
    pub comfort_rows: Vec<Vec<(usize, usize)>>,
    /// The T_sc limits of node l = 1..N.
    pub t_sc_limits: Vec<OutputLimit>,
    /// Slack variables (s⁻, s⁺) per node l = 1..N, zone i.
    pub slacks: Vec<Vec<(usize, usize)>>,
    /// Move-penalty terms of the first interval, whose offsets are −u_{k−1}.
    pub first_moves: Vec<QuadId>,
}

impl MpcProblem {
    /// Builds the NLP for `model` with the shape of `settings`.
    pub fn new(model: &dyn HvacModel, settings: &MpcSettings) -> Result<Self, TranscriptionError> {
        let n = model.n_zones();
        let out = HvacOutputs { n };
        let spec = OcpSpec {
            intervals: settings.horizon,
            dt_s: settings.dt_s,
            degree: settings.degree,
            elements_per_sample: settings.elements_per_sample,
            initial_state: Freedom::Fixed,
            inputs: Freedom::Free,
            parameters: Freedom::Fixed,
            process_noise: false,
            merged_nodes: settings.node_states.merged(&settings.ipopt),
        };
        let mut b = OcpBuilder::new(model, spec)?;
        let n_u = b.dims().n_u;
        if n_u != n + 1 {
            return Err(TranscriptionError::Spec(format!(
                "an HVAC model with {n} zones needs {} inputs, it has {n_u}",
                n + 1
            )));
        }
        let energy_coef = settings.dt_s / J_PER_KWH;
        let inf = f64::INFINITY;
        let mut comfort_rows = Vec::new();
        let mut t_sc_limits = Vec::new();
        let mut slacks = Vec::new();
        let mut node_outputs = Vec::with_capacity(settings.horizon);
        for l in 1..=settings.horizon {
            let s = b.add_variables(2 * n, 0.0, inf, Some((l, "slack")));
            let mut rows_l = Vec::with_capacity(n);
            let mut slack_l = Vec::with_capacity(n);
            for i in 0..n {
                let tz = b.layout().xc_node(l)[i];
                let (s_lo, s_hi) = (s.start + 2 * i, s.start + 2 * i + 1);
                let lo = b.add_row(
                    &[(tz, 1.0), (Src::Var(s_lo), 1.0)],
                    -inf,
                    inf,
                    Some((l, "comfort_lo", i)),
                );
                let hi = b.add_row(
                    &[(tz, 1.0), (Src::Var(s_hi), -1.0)],
                    -inf,
                    inf,
                    Some((l, "comfort_hi", i)),
                );
                b.add_objective_linear(Src::Var(s_lo), settings.rho_kwh_per_k);
                b.add_objective_linear(Src::Var(s_hi), settings.rho_kwh_per_k);
                rows_l.push((lo, hi));
                slack_l.push((s_lo, s_hi));
            }
            comfort_rows.push(rows_l);
            slacks.push(slack_l);

            let e = b.add_outputs(l);
            node_outputs.push(e);
            b.route_to_objective(e, out.p_c(), energy_coef);
            b.route_to_objective(e, out.p_h(), energy_coef);
            // Limits on outputs that are states are bounds; the others are rows.
            t_sc_limits.push(match model.output_state(HvacOutputs::T_SC) {
                Some(j) => {
                    let src = b.layout().node_state(l, j);
                    b.set_bounds(src, settings.t_sc_min_c, inf);
                    OutputLimit::Bound(src)
                }
                None => {
                    let r = b.add_row(&[], settings.t_sc_min_c, inf, Some((l, "t_sc", 0)));
                    b.route_to_row(e, HvacOutputs::T_SC, r, 1.0);
                    OutputLimit::Row(r)
                }
            });
            // T_sc − T_mix ≤ 0, or ≤ s priced at m_tot c_pa s Δt (P_c + that = the coil's
            // energy m_tot c_pa max(T_mix − T_sc, 0)) for a model with a coil-off plateau.
            let mix_slack: Vec<(Src, f64)> = match model.soft_mix_limit_w_per_k() {
                Some(mc) => {
                    let s = b.add_variables(1, 0.0, inf, Some((l, "mix_slack")));
                    b.add_objective_linear(Src::Var(s.start), mc * energy_coef);
                    vec![(Src::Var(s.start), -1.0)]
                }
                None => Vec::new(),
            };
            let r_mix = b.add_row(&mix_slack, -inf, 0.0, Some((l, "t_mix", 0)));
            b.route_to_row(e, HvacOutputs::T_SC, r_mix, 1.0);
            b.route_to_row(e, HvacOutputs::T_MIX, r_mix, -1.0);
            for i in 0..n {
                if !model.reheat_at_least_cooling() {
                    let r = b.add_row(&[], 0.0, inf, Some((l, "t_sh_lo", i)));
                    b.route_to_row(e, out.t_sh(i), r, 1.0);
                    b.route_to_row(e, HvacOutputs::T_SC, r, -1.0);
                }
                match model.output_state(out.t_sh(i)) {
                    Some(j) => b.set_bounds(b.layout().node_state(l, j), -inf, settings.t_sh_max_c),
                    None => {
                        let r = b.add_row(&[], -inf, settings.t_sh_max_c, Some((l, "t_sh_hi", i)));
                        b.route_to_row(e, out.t_sh(i), r, 1.0);
                    }
                }
            }
        }
        if model.setpoint_at_most_mix() {
            // T_cs,l − T_mix,l ≤ 0 on interval l = 0..N−1 (T_mix,0 is data): the effective
            // setpoint of a capped cooling input (§8.1).
            for l in 0..settings.horizon {
                let e = if l == 0 {
                    b.add_outputs(0)
                } else {
                    node_outputs[l - 1]
                };
                let t_cs = b.layout().input(l)[0];
                let r = b.add_row(&[(t_cs, 1.0)], -inf, 0.0, Some((l, "t_cs_mix", 0)));
                b.route_to_row(e, HvacOutputs::T_MIX, r, -1.0);
            }
        }
        let r = settings.r_kwh_per_k2;
        let mut first_moves = Vec::with_capacity(n_u);
        for k in 0..settings.horizon {
            let u_k = b.layout().input(k).to_vec();
            for (i, &u) in u_k.iter().enumerate() {
                if i == 0 && settings.t_cs_tiebreak_kwh_per_k > 0.0 {
                    // w (T_cs,hi − T_cs,l) without its constant.
                    b.add_objective_linear(u, -settings.t_cs_tiebreak_kwh_per_k);
                }
                if k == 0 {
                    first_moves.push(b.add_objective_quadratic(&[(u, 1.0)], 0.0, r));
                } else {
                    let prev = b.layout().input(k - 1)[i];
                    b.add_objective_quadratic(&[(u, 1.0), (prev, -1.0)], 0.0, r);
                }
            }
        }
        Ok(Self {
            nlp: b.build(),
            n_zones: n,
            comfort_rows,
            t_sc_limits,
            slacks,
            first_moves,
        })
    }

    /// Sets the input bounds on every interval.
    pub fn set_input_bounds(&mut self, t_cs_c: (f64, f64), t_zs_c: (f64, f64)) {
        for k in 0..self.nlp.spec().intervals {
            let u = self.nlp.layout().input(k).to_vec();
            self.nlp.set_bounds(u[0], t_cs_c.0, t_cs_c.1);
            for &s in &u[1..] {
                self.nlp.set_bounds(s, t_zs_c.0, t_zs_c.1);
            }
        }
    }

    /// Sets the comfort band and the T_sc upper limit of node l (1..=N).
    pub fn set_node_limits(
        &mut self,
        l: usize,
        band_c: (f64, f64),
        t_sc_upper_c: f64,
        t_sc_min_c: f64,
    ) {
        let inf = f64::INFINITY;
        for &(lo, hi) in &self.comfort_rows[l - 1] {
            self.nlp.set_row_bounds(lo, band_c.0, inf);
            self.nlp.set_row_bounds(hi, -inf, band_c.1);
        }
        match self.t_sc_limits[l - 1] {
            OutputLimit::Bound(src) => self.nlp.set_bounds(src, t_sc_min_c, t_sc_upper_c),
            OutputLimit::Row(r) => self.nlp.set_row_bounds(r, t_sc_min_c, t_sc_upper_c),
        }
    }

    /// Sets the previous input u_{k−1} of the first move penalty.
    pub fn set_previous_input(&mut self, u_prev: &[f64]) {
        for (q, &u) in self.first_moves.iter().zip(u_prev) {
            self.nlp.set_quad_offset(*q, -u);
        }
    }
}
