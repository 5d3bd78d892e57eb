//! The parameter vector p: layout, names, groups, bounds (docs/design.md §7) and the seeded
//! random initialisation the MHE starts from.

use super::LearnedModel;
use crate::model::mlp::Mlp;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Offsets of the parameter groups in p = [C, U_edges, U_amb, A, C_m, U_am, A_m, f_q,
/// cooling net, reheat nets]; the four mass groups are empty for the one-node zone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParamLayout {
    /// Number of zones n.
    pub n_zones: usize,
    /// Number of interior partitions.
    pub n_edges: usize,
    /// First zone capacitance C_i, MJ/K (n entries).
    pub c_mj_per_k: usize,
    /// First partition conductance U_ij, kW/K, in `edges` order (n_edges entries).
    pub u_edges_kw_per_k: usize,
    /// First zone–ambient conductance U_i0, kW/K (n entries).
    pub u_amb_kw_per_k: usize,
    /// First effective solar aperture A_i, m² (n entries): to the zone air.
    pub a_m2: usize,
    /// Mass nodes per zone form: n (two-node) or 0 (one-node).
    pub n_mass: usize,
    /// First mass capacitance C_m,i, MJ/K (`n_mass` entries).
    pub c_m_mj_per_k: usize,
    /// First air–mass conductance U_am,i, kW/K (`n_mass` entries).
    pub u_am_kw_per_k: usize,
    /// First solar aperture to the mass A_m,i, m² (`n_mass` entries).
    pub a_m_m2: usize,
    /// First share f_q,i of the internal gains that reaches the air (`n_mass` entries).
    pub f_q: usize,
    /// First weight of the cooling network.
    pub cooling_net: usize,
    /// Weights of the cooling network.
    pub cooling_params: usize,
    /// First weight of zone 0's reheat network; zone i's starts `i · reheat_params` later.
    pub reheat_nets: usize,
    /// Weights of one reheat network.
    pub reheat_params: usize,
    /// Total n_p.
    pub n_params: usize,
}

impl ParamLayout {
    pub(super) fn new(
        n: usize,
        n_edges: usize,
        mass: bool,
        cooling: &Mlp,
        reheat: &Mlp,
    ) -> ParamLayout {
        let n_mass = if mass { n } else { 0 };
        let c_mj_per_k = 0;
        let u_edges_kw_per_k = n;
        let u_amb_kw_per_k = n + n_edges;
        let a_m2 = 2 * n + n_edges;
        let c_m_mj_per_k = 3 * n + n_edges;
        let u_am_kw_per_k = c_m_mj_per_k + n_mass;
        let a_m_m2 = u_am_kw_per_k + n_mass;
        let f_q = a_m_m2 + n_mass;
        let cooling_net = f_q + n_mass;
        let reheat_nets = cooling_net + cooling.n_params();
        ParamLayout {
            n_zones: n,
            n_edges,
            c_mj_per_k,
            u_edges_kw_per_k,
            u_amb_kw_per_k,
            a_m2,
            n_mass,
            c_m_mj_per_k,
            u_am_kw_per_k,
            a_m_m2,
            f_q,
            cooling_net,
            cooling_params: cooling.n_params(),
            reheat_nets,
            reheat_params: reheat.n_params(),
            n_params: reheat_nets + n * reheat.n_params(),
        }
    }

    /// Number of RC parameters (C, U, A and the mass groups): 3n + n_edges (office5: 23) for
    /// the one-node zone, 7n + n_edges (43) for the two-node zone.
    pub fn n_rc(&self) -> usize {
        self.cooling_net
    }

    /// First weight of zone i's reheat network.
    pub fn reheat_net(&self, zone: usize) -> usize {
        self.reheat_nets + zone * self.reheat_params
    }

    /// Group of parameter j.
    pub fn group(&self, j: usize) -> ParamGroup {
        if j < self.u_edges_kw_per_k {
            ParamGroup::Capacitance
        } else if j < self.a_m2 {
            ParamGroup::Conductance
        } else if j < self.c_m_mj_per_k {
            ParamGroup::Aperture
        } else if j < self.u_am_kw_per_k {
            ParamGroup::MassCapacitance
        } else if j < self.a_m_m2 {
            ParamGroup::MassCoupling
        } else if j < self.f_q {
            ParamGroup::Aperture
        } else if j < self.cooling_net {
            ParamGroup::GainShare
        } else {
            ParamGroup::Network
        }
    }
}

/// Physical kind of a parameter: sets its bounds, MHE weight and initial distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParamGroup {
    /// Zone capacitance C_i, MJ/K.
    Capacitance,
    /// Partition or ambient conductance U, kW/K.
    Conductance,
    /// Effective solar aperture A_i, m².
    Aperture,
    /// Network weight (dimensionless).
    Network,
    /// Mass capacitance C_m,i of the two-node zone, MJ/K.
    MassCapacitance,
    /// Air–mass conductance U_am,i of the two-node zone, kW/K.
    MassCoupling,
    /// Share f_q,i of a zone's internal gains that reaches its air (the rest heats the mass).
    GainShare,
}

impl ParamGroup {
    /// Bounds of §7: C and C_m ∈ [0.1, 500], U ∈ [0, 50], A ∈ [0, 100], NN ∈ [−20, 20],
    /// f_q ∈ [0, 1]; U_am ∈ [0, 50] here, raised per zone by its floor area
    /// ([`LearnedModel::param_bounds`], so that the mass cannot decouple).
    pub fn bounds(self) -> (f64, f64) {
        match self {
            ParamGroup::Capacitance | ParamGroup::MassCapacitance => (0.1, 500.0),
            ParamGroup::Conductance | ParamGroup::MassCoupling => (0.0, 50.0),
            ParamGroup::Aperture => (0.0, 100.0),
            ParamGroup::Network => (-20.0, 20.0),
            ParamGroup::GainShare => (0.0, 1.0),
        }
    }

    /// Whether the group's draws and lower bound are per m² of the zone's floor.
    pub fn per_floor_area(self) -> bool {
        matches!(self, ParamGroup::MassCapacitance | ParamGroup::MassCoupling)
    }

    /// One draw of the §7 initialisation: C log-uniform [1, 100], U log-uniform
    /// [0.01, 5], A uniform [0, 20], NN weights N(0, 0.5²); per m² of floor, C_m
    /// log-uniform [0.02, 0.5] MJ/(m²K) and U_am log-uniform [2, 30] W/(m²K); f_q uniform
    /// [0.2, 0.8].
    pub fn sample<R: Rng + ?Sized>(self, rng: &mut R) -> f64 {
        let log_uniform = |rng: &mut R, lo: f64, hi: f64| {
            let u: f64 = rng.random();
            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
        };
        match self {
            ParamGroup::Capacitance => log_uniform(rng, 1.0, 100.0),
            ParamGroup::Conductance => log_uniform(rng, 0.01, 5.0),
            ParamGroup::Aperture => 20.0 * rng.random::<f64>(),
            ParamGroup::Network => 0.5 * rng.sample::<f64, _>(StandardNormal),
            ParamGroup::MassCapacitance => log_uniform(rng, 0.02, 0.5),
            ParamGroup::MassCoupling => log_uniform(rng, 2e-3, 30e-3),
            ParamGroup::GainShare => 0.2 + 0.6 * rng.random::<f64>(),
        }
    }
}

/// Lowest air–mass conductance per m² of floor, kW/(m²K): 1 W/(m²K), a ninth of a
/// concrete slab's film coefficient, so the two-node zone cannot fall into the one-node
/// minimum U_am = 0 (docs/design.md §5.6).
pub const U_AM_MIN_KW_PER_M2_K: f64 = 1e-3;

impl LearnedModel {
    /// Group of every parameter, in p order.
    pub fn param_groups(&self) -> Vec<ParamGroup> {
        (0..self.layout.n_params)
            .map(|j| self.layout.group(j))
            .collect()
    }

    /// The zone each parameter of a per-zone group belongs to (`None` for partitions and
    /// network weights).
    fn param_zone(&self, j: usize) -> Option<usize> {
        let l = &self.layout;
        let n = l.n_zones;
        let starts = [l.c_mj_per_k, l.u_amb_kw_per_k, l.a_m2];
        let mass_starts = [l.c_m_mj_per_k, l.u_am_kw_per_k, l.a_m_m2, l.f_q];
        starts
            .iter()
            .map(|&s| (s, n))
            .chain(mass_starts.iter().map(|&s| (s, l.n_mass)))
            .find(|&(s, len)| (s..s + len).contains(&j))
            .map(|(s, _)| j - s)
    }

    /// Floor area of the zone of parameter j, m² (1 where the spec has none).
    fn param_area_m2(&self, j: usize) -> f64 {
        self.param_zone(j)
            .and_then(|i| self.spec.floor_areas_m2.get(i).copied())
            .unwrap_or(1.0)
    }

    /// Lower and upper bounds of every parameter, in p order: the group's, with U_am's
    /// lower bound raised to [`U_AM_MIN_KW_PER_M2_K`] times the zone's floor area.
    pub fn param_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut lo, hi): (Vec<f64>, Vec<f64>) = (0..self.layout.n_params)
            .map(|j| {
                let g = self.layout.group(j);
                let (lo, hi) = g.bounds();
                if g == ParamGroup::MassCoupling {
                    (lo.max(U_AM_MIN_KW_PER_M2_K * self.param_area_m2(j)), hi)
                } else {
                    (lo, hi)
                }
            })
            .unzip();
        for j in self.monotone_params() {
            lo[j] = 0.0;
        }
        (lo, hi)
    }

    /// The network weights held ≥ 0 when the spec asks for monotone setpoint responses
    /// (`LearnedModelSpec::monotone_setpoints`; empty otherwise): for the cooling net and
    /// every reheat net, the weights that make it non-decreasing in its setpoint input
    /// ([`Mlp::monotone_weights`]), so that a higher T_cs never cools more and a higher
    /// T_zs,i never reheats less (docs/design.md §5.3).
    pub fn monotone_params(&self) -> Vec<usize> {
        if !self.spec.monotone_setpoints {
            return Vec::new();
        }
        let l = &self.layout;
        let mut idx: Vec<usize> = self
            .cooling_net
            .monotone_weights(SETPOINT_INPUT)
            .map(|w| l.cooling_net + w)
            .collect();
        for i in 0..l.n_zones {
            idx.extend(
                self.reheat_net
                    .monotone_weights(SETPOINT_INPUT)
                    .map(|w| l.reheat_net(i) + w),
            );
        }
        idx
    }

    /// Readable name of every parameter, e.g. `C[2]`, `U[0-4]`, `U_amb[1]`, `A[3]`,
    /// `net_c.W1[1,2]`, `net_h[4].b2`.
    pub fn param_names(&self) -> Vec<String> {
        let l = &self.layout;
        let mut names = Vec::with_capacity(l.n_params);
        names.extend((0..l.n_zones).map(|i| format!("C[{i}]")));
        names.extend(self.spec.edges.iter().map(|(i, j)| format!("U[{i}-{j}]")));
        names.extend((0..l.n_zones).map(|i| format!("U_amb[{i}]")));
        names.extend((0..l.n_zones).map(|i| format!("A[{i}]")));
        names.extend((0..l.n_mass).map(|i| format!("C_m[{i}]")));
        names.extend((0..l.n_mass).map(|i| format!("U_am[{i}]")));
        names.extend((0..l.n_mass).map(|i| format!("A_m[{i}]")));
        names.extend((0..l.n_mass).map(|i| format!("f_q[{i}]")));
        push_net_names(&mut names, "net_c", &self.cooling_net);
        for i in 0..l.n_zones {
            push_net_names(&mut names, &format!("net_h[{i}]"), &self.reheat_net);
        }
        names
    }

    /// The seeded random initial parameters of §7 (`ChaCha8Rng` from `seed`).
    pub fn random_params(&self, seed: u64) -> Vec<f64> {
        self.random_params_with(&mut ChaCha8Rng::seed_from_u64(seed))
    }

    /// The §7 random initial parameters drawn from a caller's generator (the mass groups
    /// scaled by each zone's floor area, then clamped into [`param_bounds`](Self::param_bounds)).
    pub fn random_params_with<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        let (lo, hi) = self.param_bounds();
        let mut p: Vec<f64> = (0..self.layout.n_params)
            .map(|j| {
                let g = self.layout.group(j);
                let v = g.sample(rng);
                if g.per_floor_area() {
                    (v * self.param_area_m2(j)).clamp(lo[j], hi[j])
                } else {
                    v
                }
            })
            .collect();
        // A sign-bounded weight keeps the magnitude of its draw.
        for j in self.monotone_params() {
            p[j] = p[j].abs();
        }
        p
    }
}

/// Position of the setpoint among every network's inputs: (T_mix, T_sc, T_cs) for the
/// cooling net, (T_sh,i, T_sc, T_zs,i[, T_z,i]) for a reheat net (docs/design.md §5.4).
pub const SETPOINT_INPUT: usize = 2;

fn push_net_names(names: &mut Vec<String>, prefix: &str, net: &Mlp) {
    for h in 0..net.hidden() {
        for m in 0..net.n_inputs() {
            names.push(format!("{prefix}.W1[{h},{m}]"));
        }
    }
    names.extend((0..net.hidden()).map(|h| format!("{prefix}.b1[{h}]")));
    names.extend((0..net.hidden()).map(|h| format!("{prefix}.w2[{h}]")));
    names.push(format!("{prefix}.b2"));
}
