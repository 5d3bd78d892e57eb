//! Plant parameters derived from the building's geometry and construction constants
//! (docs/design.md §4).

use serde::{Deserialize, Serialize};

use crate::building::{Building, BuildingError};

use super::{PlantLayout, SmoothSaturation};

/// Every number the plant equations use, per zone where it varies by zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// Number of zones n.
    pub n_zones: usize,
    /// Air-node capacity C_a,i = multiplier · ρc_p · V_i, J/K.
    pub c_a_j_per_k: Vec<f64>,
    /// Mass-node capacity C_m,i = c_m · A_f,i, J/K.
    pub c_m_j_per_k: Vec<f64>,
    /// Air-mass conductance UA_am,i, W/K.
    pub ua_am_w_per_k: Vec<f64>,
    /// Window conductance plus infiltration (perimeter only) UA_win,i, W/K.
    pub ua_win_w_per_k: Vec<f64>,
    /// Opaque wall conductance to the mass node UA_wall,i, W/K.
    pub ua_wall_w_per_k: Vec<f64>,
    /// Partitions (i, j, UA_ij in W/K), each unordered pair once.
    pub ua_partition_w_per_k: Vec<(usize, usize, f64)>,
    /// Window area A_win,i, m².
    pub a_win_m2: Vec<f64>,
    /// Window SHGC.
    pub shgc: f64,
    /// Internal-gain fraction to the air node (the rest goes to the mass node).
    pub gain_fraction_air: f64,
    /// Solar fraction to the air node (the rest goes to the mass node).
    pub solar_fraction_air: f64,
    /// Supply air flow m_i, kg/s.
    pub m_kg_per_s: Vec<f64>,
    /// Floor area A_f,i, m² (scales Q_other).
    pub floor_area_m2: Vec<f64>,
    /// Outdoor-air fraction r_oa.
    pub r_oa: f64,
    /// Specific heat of air c_pa, J/(kg K).
    pub c_pa_j_per_kgk: f64,
    /// Chilled-water temperature T_chw, °C.
    pub t_chw_c: f64,
    /// Cooling-coil effectiveness ε.
    pub epsilon: f64,
    /// Reheat temperature rise at a fully open valve ΔT_max, K.
    pub dt_max_k: f64,
    /// Cooling PI gain K_c, 1/K.
    pub k_c_per_k: f64,
    /// Cooling PI integral time Ti_c, s.
    pub ti_c_s: f64,
    /// Reheat PI gain K_h, 1/K.
    pub k_h_per_k: f64,
    /// Reheat PI integral time Ti_h, s.
    pub ti_h_s: f64,
    /// Saturation sharpness β.
    pub beta: f64,
    /// Anti-windup time T_aw, s.
    pub t_aw_s: f64,
    /// Valve time constant τ, s.
    pub tau_s: f64,
    /// Cooling-coil efficiency η_c.
    pub eta_c: f64,
    /// Heating-coil efficiency η_h.
    pub eta_h: f64,
}

impl PlantParams {
    /// Derives the parameters from a building (validated first).
    pub fn from_building(b: &Building) -> Result<Self, BuildingError> {
        b.validate()?;
        let c = &b.construction;
        let h = b.height_m;
        let mut p = Self {
            n_zones: b.n_zones(),
            c_a_j_per_k: Vec::new(),
            c_m_j_per_k: Vec::new(),
            ua_am_w_per_k: Vec::new(),
            ua_win_w_per_k: Vec::new(),
            ua_wall_w_per_k: Vec::new(),
            ua_partition_w_per_k: b
                .adjacency_indices()
                .into_iter()
                .map(|(i, j, len)| (i, j, c.u_partition_w_per_m2k * len * h))
                .collect(),
            a_win_m2: Vec::new(),
            shgc: c.shgc,
            gain_fraction_air: c.gain_fraction_air,
            solar_fraction_air: c.solar_fraction_air,
            m_kg_per_s: Vec::new(),
            floor_area_m2: Vec::new(),
            r_oa: b.outdoor_air_fraction,
            c_pa_j_per_kgk: c.c_pa_j_per_kgk,
            t_chw_c: c.t_chw_c,
            epsilon: c.coil_effectiveness,
            dt_max_k: c.reheat_dt_max_k,
            k_c_per_k: c.k_c_per_k,
            ti_c_s: c.ti_c_s,
            k_h_per_k: c.k_h_per_k,
            ti_h_s: c.ti_h_s,
            beta: c.saturation_beta,
            t_aw_s: c.t_aw_s,
            tau_s: c.tau_valve_s,
            eta_c: c.eta_c,
            eta_h: c.eta_h,
        };
        for z in &b.zones {
            let a_fac = z.facade_length_m * h;
            let a_win = c.window_ratio * a_fac;
            let infiltration = if z.is_perimeter() {
                c.infiltration_ach * z.volume_m3 * c.rho_cp_air_j_per_m3k / 3600.0
            } else {
                0.0
            };
            p.c_a_j_per_k
                .push(c.air_capacity_multiplier * c.rho_cp_air_j_per_m3k * z.volume_m3);
            p.c_m_j_per_k
                .push(c.mass_capacity_j_per_m2k * z.floor_area_m2);
            p.ua_am_w_per_k
                .push(c.u_air_mass_w_per_m2k * z.floor_area_m2);
            p.ua_win_w_per_k
                .push(c.u_window_w_per_m2k * a_win + infiltration);
            p.ua_wall_w_per_k.push(c.u_wall_w_per_m2k * (a_fac - a_win));
            p.a_win_m2.push(a_win);
            p.m_kg_per_s.push(z.design_air_flow_kg_per_s);
            p.floor_area_m2.push(z.floor_area_m2);
        }
        Ok(p)
    }

    /// The vector layouts for this plant.
    pub fn layout(&self) -> PlantLayout {
        PlantLayout::new(self.n_zones)
    }

    /// Total supply air flow m_tot = Σ m_i, kg/s.
    pub fn m_tot_kg_per_s(&self) -> f64 {
        self.m_kg_per_s.iter().sum()
    }

    /// The PI loops' smooth saturation.
    pub fn saturation(&self) -> SmoothSaturation {
        SmoothSaturation { beta: self.beta }
    }

    /// A quiescent state: every air and mass node at `temperature_c`, valves closed
    /// (v = 0) and integrators at −0.25, where s(−0.25) = e^{−5}/β ≈ 3e-4 holds the
    /// valves closed while the loops start from rest.
    pub fn initial_state(&self, temperature_c: f64) -> Vec<f64> {
        let l = self.layout();
        let mut x = vec![0.0; l.n_state()];
        for i in 0..self.n_zones {
            x[l.t_a(i)] = temperature_c;
            x[l.t_m(i)] = temperature_c;
            x[l.i_h(i)] = -0.25;
        }
        x[l.i_c()] = -0.25;
        x
    }
}
