//! The parameter vector p: layout, names, groups, bounds (docs/design.md §7) and the seeded
//! random initialisation the MHE starts from.

use super::LearnedModel;
use crate::model::mlp::Mlp;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Offsets of the parameter groups in p = [C, U_edges, U_amb, A, cooling net, reheat nets].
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
    /// First effective solar aperture A_i, m² (n entries).
    pub a_m2: usize,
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
    pub(super) fn new(n: usize, n_edges: usize, cooling: &Mlp, reheat: &Mlp) -> ParamLayout {
        let c_mj_per_k = 0;
        let u_edges_kw_per_k = n;
        let u_amb_kw_per_k = n + n_edges;
        let a_m2 = 2 * n + n_edges;
        let cooling_net = 3 * n + n_edges;
        let reheat_nets = cooling_net + cooling.n_params();
        ParamLayout {
            n_zones: n,
            n_edges,
            c_mj_per_k,
            u_edges_kw_per_k,
            u_amb_kw_per_k,
            a_m2,
            cooling_net,
            cooling_params: cooling.n_params(),
            reheat_nets,
            reheat_params: reheat.n_params(),
            n_params: reheat_nets + n * reheat.n_params(),
        }
    }

    /// Number of RC parameters (C, U, A): 3n + n_edges (office5: 23).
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
        } else if j < self.cooling_net {
            ParamGroup::Aperture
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
}

impl ParamGroup {
    /// Bounds of §7: C ∈ [0.1, 500], U ∈ [0, 50], A ∈ [0, 100], NN ∈ [−20, 20].
    pub fn bounds(self) -> (f64, f64) {
        match self {
            ParamGroup::Capacitance => (0.1, 500.0),
            ParamGroup::Conductance => (0.0, 50.0),
            ParamGroup::Aperture => (0.0, 100.0),
            ParamGroup::Network => (-20.0, 20.0),
        }
    }

    /// One draw of the §7 initialisation: C log-uniform [1, 100], U log-uniform
    /// [0.01, 5], A uniform [0, 20], NN weights N(0, 0.5²).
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
        }
    }
}

impl LearnedModel {
    /// Group of every parameter, in p order.
    pub fn param_groups(&self) -> Vec<ParamGroup> {
        (0..self.layout.n_params)
            .map(|j| self.layout.group(j))
            .collect()
    }

    /// Lower and upper bounds of every parameter, in p order.
    pub fn param_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.param_groups().iter().map(|g| g.bounds()).unzip()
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

    /// The §7 random initial parameters drawn from a caller's generator.
    pub fn random_params_with<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        (0..self.layout.n_params)
            .map(|j| self.layout.group(j).sample(rng))
            .collect()
    }
}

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
