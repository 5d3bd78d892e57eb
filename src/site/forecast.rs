//! The known forecast every controller uses (as in the paper): weather, facade
//! irradiance, internal gains, comfort band and T_sc^u at the sample nodes
//! t_k + l·Δt, l = 0..=N.
//!
//! All nodes of a run are computed once into column vectors ([`Forecast`]); a sample's
//! forecast is a window into them ([`ForecastView`]), so no sample recomputes its horizon.

use crate::mpc::MpcForecast;
use crate::schedule::ComfortBand;

use super::Site;

/// Every sample node of a run, from t0_s in steps of dt_s.
#[derive(Debug, Clone, PartialEq)]
pub struct Forecast {
    t0_s: f64,
    dt_s: f64,
    n_zones: usize,
    t_amb_c: Vec<f64>,
    ghi_w_per_m2: Vec<f64>,
    dni_w_per_m2: Vec<f64>,
    dhi_w_per_m2: Vec<f64>,
    /// Node-major: node l, zone i at l·n + i.
    facade_w_per_m2: Vec<f64>,
    /// Node-major, W.
    q_occ_w: Vec<f64>,
    band: Vec<ComfortBand>,
    band_strict: Vec<ComfortBand>,
    t_sc_upper_strict_c: Vec<f64>,
    occupied: Vec<bool>,
}

impl Forecast {
    /// `n_nodes` nodes t0_s + l·dt_s of the site's weather and schedules.
    pub fn new(env: &Site, t0_s: f64, dt_s: f64, n_nodes: usize) -> Self {
        let n = env.n_zones();
        let mut f = Self {
            t0_s,
            dt_s,
            n_zones: n,
            t_amb_c: Vec::with_capacity(n_nodes),
            ghi_w_per_m2: Vec::with_capacity(n_nodes),
            dni_w_per_m2: Vec::with_capacity(n_nodes),
            dhi_w_per_m2: Vec::with_capacity(n_nodes),
            facade_w_per_m2: vec![0.0; n_nodes * n],
            q_occ_w: vec![0.0; n_nodes * n],
            band: Vec::with_capacity(n_nodes),
            band_strict: Vec::with_capacity(n_nodes),
            t_sc_upper_strict_c: Vec::with_capacity(n_nodes),
            occupied: Vec::with_capacity(n_nodes),
        };
        let sched = env.schedule();
        for l in 0..n_nodes {
            let t = t0_s + l as f64 * dt_s;
            let w = env.weather().at(t);
            f.t_amb_c.push(w.t_amb_c);
            f.ghi_w_per_m2.push(w.ghi_w_per_m2);
            f.dni_w_per_m2.push(w.dni_w_per_m2);
            f.dhi_w_per_m2.push(w.dhi_w_per_m2);
            env.facade_irradiances_into(t, &mut f.facade_w_per_m2[l * n..(l + 1) * n]);
            env.internal_gains_into(t, &mut f.q_occ_w[l * n..(l + 1) * n]);
            f.band.push(sched.comfort_band(t));
            f.band_strict.push(sched.comfort_band_strict(t, dt_s));
            f.t_sc_upper_strict_c
                .push(sched.t_sc_upper_strict_c(t, dt_s));
            f.occupied.push(sched.occupied(t));
        }
        f
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.t_amb_c.len()
    }
    /// True without nodes.
    pub fn is_empty(&self) -> bool {
        self.t_amb_c.is_empty()
    }
    /// Time of node `l`, s.
    pub fn t_s(&self, l: usize) -> f64 {
        self.t0_s + l as f64 * self.dt_s
    }
    /// Node spacing Δt, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// An owned copy of nodes `first..=first + horizon` (a forecast of `horizon + 1`
    /// nodes from t_first) with forecast errors: `t_amb_offset_c[l]` added to T_amb at
    /// node l and Q_occ,i at node l multiplied by `gain_factor(l, i)`. `None` if the nodes
    /// run past the end. Fault injection uses it; the schedule columns are copied as they
    /// are.
    pub fn perturbed_window(
        &self,
        first: usize,
        horizon: usize,
        t_amb_offset_c: &[f64],
        gain_factor: &dyn Fn(usize, usize) -> f64,
    ) -> Option<Forecast> {
        if first + horizon >= self.len() {
            return None;
        }
        let n = self.n_zones;
        let r = first..first + horizon + 1;
        let z = first * n..(first + horizon + 1) * n;
        let mut f = Forecast {
            t0_s: self.t_s(first),
            dt_s: self.dt_s,
            n_zones: n,
            t_amb_c: self.t_amb_c[r.clone()].to_vec(),
            ghi_w_per_m2: self.ghi_w_per_m2[r.clone()].to_vec(),
            dni_w_per_m2: self.dni_w_per_m2[r.clone()].to_vec(),
            dhi_w_per_m2: self.dhi_w_per_m2[r.clone()].to_vec(),
            facade_w_per_m2: self.facade_w_per_m2[z.clone()].to_vec(),
            q_occ_w: self.q_occ_w[z].to_vec(),
            band: self.band[r.clone()].to_vec(),
            band_strict: self.band_strict[r.clone()].to_vec(),
            t_sc_upper_strict_c: self.t_sc_upper_strict_c[r.clone()].to_vec(),
            occupied: self.occupied[r].to_vec(),
        };
        for (t, o) in f.t_amb_c.iter_mut().zip(t_amb_offset_c) {
            *t += o;
        }
        for l in 0..=horizon {
            for i in 0..n {
                f.q_occ_w[l * n + i] *= gain_factor(l, i);
            }
        }
        Some(f)
    }

    /// Nodes `first..=first + horizon`, or `None` if they run past the end.
    pub fn view(&self, first: usize, horizon: usize) -> Option<ForecastView<'_>> {
        (first + horizon < self.len()).then_some(ForecastView {
            f: self,
            first,
            len: horizon + 1,
        })
    }
}

/// The forecast of one sample: nodes l = 0..=N from t_k. Indexing past N panics, as a
/// slice does.
#[derive(Debug, Clone, Copy)]
pub struct ForecastView<'a> {
    f: &'a Forecast,
    first: usize,
    len: usize,
}

impl<'a> ForecastView<'a> {
    fn node(&self, l: usize) -> usize {
        assert!(
            l < self.len,
            "forecast node {l} beyond horizon {}",
            self.len - 1
        );
        self.first + l
    }
    fn zones(&self, v: &'a [f64], l: usize) -> &'a [f64] {
        let (j, n) = (self.node(l), self.f.n_zones);
        &v[j * n..(j + 1) * n]
    }
    fn range<T>(&self, v: &'a [T]) -> &'a [T] {
        &v[self.first..self.first + self.len]
    }

    /// Horizon N (the view has N + 1 nodes).
    pub fn horizon(&self) -> usize {
        self.len - 1
    }
    /// Number of nodes N + 1.
    pub fn n_nodes(&self) -> usize {
        self.len
    }
    /// Number of zones n.
    pub fn n_zones(&self) -> usize {
        self.f.n_zones
    }
    /// Time of node l, s.
    pub fn t_s(&self, l: usize) -> f64 {
        self.f.t_s(self.node(l))
    }
    /// Outdoor dry-bulb T_amb at node l, °C.
    pub fn t_amb_c(&self, l: usize) -> f64 {
        self.f.t_amb_c[self.node(l)]
    }
    /// Global horizontal irradiance η at node l, W/m².
    pub fn ghi_w_per_m2(&self, l: usize) -> f64 {
        self.f.ghi_w_per_m2[self.node(l)]
    }
    /// Direct normal irradiance at node l, W/m².
    pub fn dni_w_per_m2(&self, l: usize) -> f64 {
        self.f.dni_w_per_m2[self.node(l)]
    }
    /// Diffuse horizontal irradiance at node l, W/m².
    pub fn dhi_w_per_m2(&self, l: usize) -> f64 {
        self.f.dhi_w_per_m2[self.node(l)]
    }
    /// Irradiance on each zone's facade at node l, W/m² (0 for interior zones).
    pub fn facade_w_per_m2(&self, l: usize) -> &'a [f64] {
        self.zones(&self.f.facade_w_per_m2, l)
    }
    /// Internal gains Q_occ,i at node l, W.
    pub fn q_occ_w(&self, l: usize) -> &'a [f64] {
        self.zones(&self.f.q_occ_w, l)
    }
    /// Comfort band in force at node l (on [t_l, t_l + Δt)).
    pub fn comfort_band(&self, l: usize) -> ComfortBand {
        self.f.band[self.node(l)]
    }
    /// Comfort band for a constraint at node l: the stricter one where it changes (§8).
    pub fn comfort_band_strict(&self, l: usize) -> ComfortBand {
        self.f.band_strict[self.node(l)]
    }
    /// T_sc^u for a constraint at node l, the stricter value where it changes, °C.
    pub fn t_sc_upper_strict_c(&self, l: usize) -> f64 {
        self.f.t_sc_upper_strict_c[self.node(l)]
    }
    /// Occupied hours at node l.
    pub fn occupied(&self, l: usize) -> bool {
        self.f.occupied[self.node(l)]
    }
    /// T_amb at all nodes 0..=N, °C.
    pub fn t_amb_nodes_c(&self) -> &'a [f64] {
        self.range(&self.f.t_amb_c)
    }
    /// GHI at all nodes 0..=N, W/m².
    pub fn ghi_nodes_w_per_m2(&self) -> &'a [f64] {
        self.range(&self.f.ghi_w_per_m2)
    }
    /// Strict comfort bands at all nodes 0..=N.
    pub fn comfort_band_strict_nodes(&self) -> &'a [ComfortBand] {
        self.range(&self.f.band_strict)
    }
    /// Strict T_sc^u at all nodes 0..=N, °C.
    pub fn t_sc_upper_strict_nodes_c(&self) -> &'a [f64] {
        self.range(&self.f.t_sc_upper_strict_c)
    }
}

impl ForecastView<'_> {
    /// The strict comfort band (T_heat, T_cool) at every node.
    pub fn comfort_nodes(&self) -> Vec<(f64, f64)> {
        self.comfort_band_strict_nodes()
            .iter()
            .map(|b| (b.t_heat_c, b.t_cool_c))
            .collect()
    }

    /// LBMPC's forecast: the learned model's data vector [T_amb, GHI, Q_occ, I_facade] at
    /// every node.
    pub fn learned_mpc_forecast(&self) -> MpcForecast {
        MpcForecast {
            disturbances: (0..self.n_nodes())
                .map(|l| {
                    crate::model::learned::Disturbances::pack(
                        self.t_amb_c(l),
                        self.ghi_w_per_m2(l),
                        self.q_occ_w(l),
                        self.facade_w_per_m2(l),
                    )
                })
                .collect(),
            comfort_c: self.comfort_nodes(),
            t_sc_upper_c: self.t_sc_upper_strict_nodes_c().to_vec(),
        }
    }

    /// EXMPC's forecast: the plant's data vector [T_amb, I_facade, Q_occ, Q_other = 0] at
    /// every node (Q_other is unmeasured, so the exact-model MPC does not know it either).
    pub fn plant_mpc_forecast(&self) -> MpcForecast {
        MpcForecast {
            disturbances: (0..self.n_nodes())
                .map(|l| {
                    let mut d = vec![self.t_amb_c(l)];
                    d.extend_from_slice(self.facade_w_per_m2(l));
                    d.extend_from_slice(self.q_occ_w(l));
                    d.resize(d.len() + self.n_zones(), 0.0);
                    d
                })
                .collect(),
            comfort_c: self.comfort_nodes(),
            t_sc_upper_c: self.t_sc_upper_strict_nodes_c().to_vec(),
        }
    }
}
