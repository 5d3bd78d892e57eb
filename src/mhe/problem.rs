//! The MHE's NLP over the generic transcription (docs/design.md §7), for one window length.
//!
//! min ‖x_0 − x̄‖²_Px + Σ_j Pp_j ((p_j − p̂_j)/s_j)² + Σ_{l=0..M} ‖y_l − h(x_l)‖²_Pv
//!     + Σ_{l=0..M−1} ‖w_l‖²_Pw
//! (h(x) picks the measured states: all of them for the one-node zone, all but the mass
//! temperatures for the two-node zone)
//! s.t. the model with additive noise w_l on every state at each interval end,
//!      zone and mass 5-45 °C (nodes and collocation points), supply 0-60 °C (nodes),
//!      T_sc,l ≤ T_mix,l and T_sc,l ≤ T_sh,i,l at every node, the parameter bounds of §7.
//!
//! Every term is a quadratic objective term, a linear row or a routed model output; the data
//! that change from sample to sample (measurements, x̄, p̂, inputs, disturbances) are
//! offsets, weights and fixed values set without rebuilding.

use std::sync::Arc;

use super::memory::{ScaledNet, COOLING_NET_SCALE_K};
use super::settings::MheSettings;
use crate::model::{HvacOutputs, LearnedModel};
use crate::transcription::{
    CollocationNlp, Freedom, OcpBuilder, OcpSpec, QuadId, Src, TranscriptionError,
};

/// The MHE's NLP for a window of `intervals` intervals, with handles to its data.
#[derive(Clone)]
pub struct MheProblem {
    /// The transcribed NLP.
    pub nlp: CollocationNlp,
    /// Window length in intervals (the number of nodes is one more).
    pub intervals: usize,
    /// Zone count n.
    pub n_zones: usize,
    /// Measurement terms `meas[l][j]` of node l and measured quantity j of
    /// y = [T_z, T_sc, T_sh].
    pub meas: Vec<Vec<QuadId>>,
    /// Arrival-cost terms of the first node's states (every state, mass nodes included).
    pub arrival: Vec<QuadId>,
    /// Parameter-regularisation terms, one per parameter.
    pub param_reg: Vec<QuadId>,
    /// The memory's slots (`MheSettings::memory`; empty when off).
    pub memory: Vec<MemorySlot>,
}

/// One remembered transition's term w·(s − t)² with s = 10·net_c(v; θ) (a slack tied to
/// the network by an equality row): its fixed inputs v, target t and the term.
#[derive(Debug, Clone)]
pub struct MemorySlot {
    /// The network's inputs v (fixed sources).
    pub inputs: Vec<Src>,
    /// The target t (a fixed source).
    pub target: Src,
    /// The objective term, whose weight is 0 while the slot is empty.
    pub quad: QuadId,
    /// The slack s (a variable).
    pub slack: Src,
}

impl MheProblem {
    /// Builds the NLP for `model` and a window of `intervals` intervals.
    pub fn new(
        model: &LearnedModel,
        settings: &MheSettings,
        intervals: usize,
    ) -> Result<Self, TranscriptionError> {
        let n = model.n_zones();
        let spec = OcpSpec {
            intervals,
            dt_s: settings.dt_s,
            degree: settings.degree,
            elements_per_sample: 1,
            initial_state: Freedom::Free,
            inputs: Freedom::Fixed,
            parameters: Freedom::Free,
            process_noise: true,
            merged_nodes: false,
        };
        let mut b = OcpBuilder::new(model, spec)?;
        let inf = f64::INFINITY;
        let (z_lo, z_hi) = settings.zone_bounds_c;
        let (s_lo, s_hi) = settings.supply_bounds_c;
        let xs = model.states();
        let ys = model.measured();
        // Zone air and mass temperatures share the zone bounds.
        for i in xs.continuous() {
            b.set_xc_bounds_everywhere(i, z_lo, z_hi);
        }
        let mut meas = Vec::with_capacity(intervals + 1);
        for l in 0..=intervals {
            let x = b.layout().node_states(l);
            for &s in &x[xs.discrete()] {
                b.set_bounds(s, s_lo, s_hi);
            }
            // One term per measured quantity y_j = x_{state_of(j)}; mass nodes have none.
            meas.push(
                (0..ys.len())
                    .map(|j| {
                        let src = x[ys.state_of(j)];
                        b.add_objective_quadratic(
                            &[(src, 1.0)],
                            0.0,
                            settings.pv.for_measured(j, n),
                        )
                    })
                    .collect(),
            );
            // T_sc ≤ T_mix (paper 5e) through the output map, T_sc ≤ T_sh,i (5f) linear.
            let e = b.add_outputs(l);
            let r = b.add_row(&[], -inf, 0.0, Some((l, "t_mix", 0)));
            b.route_to_row(e, HvacOutputs::T_SC, r, 1.0);
            b.route_to_row(e, HvacOutputs::T_MIX, r, -1.0);
            for (i, sh) in xs.t_sh().enumerate() {
                b.add_row(
                    &[(x[sh], 1.0), (x[xs.t_sc()], -1.0)],
                    0.0,
                    inf,
                    Some((l, "t_sh_lo", i)),
                );
            }
        }
        let x0 = b.layout().node_states(0);
        let arrival = x0
            .iter()
            .enumerate()
            .map(|(s, &src)| {
                b.add_objective_quadratic(&[(src, 1.0)], 0.0, settings.px.for_kind(xs.kind(s)))
            })
            .collect();
        for k in 0..intervals {
            for s in 0..xs.len() {
                let w = b.layout().noise_terms(k, s);
                b.add_objective_quadratic(&w, 0.0, settings.pw.for_kind(xs.kind(s)));
            }
        }
        let (p_lo, p_hi) = model.param_bounds();
        let params = b.layout().params().to_vec();
        let mut param_reg = Vec::with_capacity(params.len());
        for (j, &src) in params.iter().enumerate() {
            b.set_bounds(src, p_lo[j], p_hi[j]);
            param_reg.push(b.add_objective_quadratic(&[(src, 1.0)], 0.0, 0.0));
        }
        let mut memory = Vec::with_capacity(settings.memory.slots());
        if settings.memory.is_on() {
            let l = model.layout();
            let net = ScaledNet::new(*model.cooling_net(), COOLING_NET_SCALE_K, model.n_d());
            let map = b.add_map(Arc::new(net))?;
            let theta = &params[l.cooling_net..l.cooling_net + l.cooling_params];
            for _ in 0..settings.memory.slots() {
                let inputs = b.add_fixed(model.cooling_net().n_inputs());
                let target = b.add_fixed(1)[0];
                let mut z = inputs.clone();
                z.extend_from_slice(theta);
                let e = b.add_element(map, z, 0)?;
                let s = Src::Var(b.add_variables(1, -inf, inf, None).start);
                let row = b.add_row(&[(s, -1.0)], 0.0, 0.0, None);
                b.route_to_row(e, 0, row, 1.0);
                let quad = b.add_objective_quadratic(&[(s, 1.0), (target, -1.0)], 0.0, 0.0);
                memory.push(MemorySlot {
                    inputs,
                    target,
                    quad,
                    slack: s,
                });
            }
        }
        Ok(Self {
            nlp: b.build(),
            intervals,
            n_zones: n,
            meas,
            arrival,
            param_reg,
            memory,
        })
    }

    /// The state sources of node l, in the model's state layout.
    pub fn node_states(&self, l: usize) -> Vec<Src> {
        self.nlp.layout().node_states(l)
    }
}
