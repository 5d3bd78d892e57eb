//! A physically plausible "true" parameter vector of the learned model, built from the
//! building data, so that the learned model itself can serve as a plant with known
//! parameters (identifiability tests, docs/design.md §7).
//!
//! RC part from the plant's geometry (§4): C_i = C_a,i + 0.1 C_m,i (air plus the fast part
//! of the furniture), U_ij = UA_ij, U_i0 = UA_win,i + UA_wall,i (0.05 kW/K for interior
//! zones), A_i = 0.5 · SHGC · A_win,i. The two-node zone takes the plant's mass node as it
//! is: C_i = C_a,i, C_m,i, U_am,i = UA_am,i, A_i = f_s SHGC A_win,i,
//! A_m,i = (1 − f_s) SHGC A_win,i, f_q,i = f_q (its U_i0 keeps the wall, which the plant
//! couples to the mass instead). Networks hand-set to act like the PI loops: the
//! cooling net moves T_sc half-way to T_cs per sample, pulled slightly towards T_mix; each
//! reheat net opens σ(·) as T_zs,i exceeds T_z,i (`bounded` and `zone-aware` forms) or
//! T_sh,i (`paper`).

use crate::building::{Building, BuildingError};
use crate::model::{LearnedModel, MapForm};
use crate::plant::PlantParams;

/// The reference parameters of `model` (built for `building`).
pub fn reference_params(
    model: &LearnedModel,
    building: &Building,
) -> Result<Vec<f64>, BuildingError> {
    let pp = PlantParams::from_building(building)?;
    let l = *model.layout();
    let n = l.n_zones;
    let mut p = vec![0.0; l.n_params];
    let two_node = l.n_mass > 0;
    for i in 0..n {
        let u_amb = (pp.ua_win_w_per_k[i] + pp.ua_wall_w_per_k[i]) / 1e3;
        p[l.u_amb_kw_per_k + i] = if u_amb > 0.0 { u_amb } else { 0.05 };
        let q_sol_per_w_m2 = pp.shgc * pp.a_win_m2[i];
        if two_node {
            p[l.c_mj_per_k + i] = pp.c_a_j_per_k[i] / 1e6;
            p[l.a_m2 + i] = pp.solar_fraction_air * q_sol_per_w_m2;
            p[l.c_m_mj_per_k + i] = pp.c_m_j_per_k[i] / 1e6;
            p[l.u_am_kw_per_k + i] = pp.ua_am_w_per_k[i] / 1e3;
            p[l.a_m_m2 + i] = (1.0 - pp.solar_fraction_air) * q_sol_per_w_m2;
            p[l.f_q + i] = pp.gain_fraction_air;
        } else {
            p[l.c_mj_per_k + i] = (pp.c_a_j_per_k[i] + 0.1 * pp.c_m_j_per_k[i]) / 1e6;
            p[l.a_m2 + i] = 0.5 * q_sol_per_w_m2;
        }
    }
    for (e, &(a, b)) in model.spec().edges.iter().enumerate() {
        let ua = pp
            .ua_partition_w_per_k
            .iter()
            .find(|&&(i, j, _)| (i.min(j), i.max(j)) == (a, b))
            .map_or(0.01, |t| t.2 / 1e3);
        p[l.u_edges_kw_per_k + e] = ua;
    }
    let hidden = model.cooling_net().hidden();
    // Cooling net, inputs (T_mix, T_sc, T_cs); W1 row-major (hidden × 3), b1, w2, b2.
    let c = l.cooling_net;
    let w1 = |h: usize, m: usize| c + h * 3 + m;
    let b1 = c + hidden * 3;
    let w2 = b1 + hidden;
    let b2 = w2 + hidden;
    // Neuron 0: tanh((T_cs − T_sc)/10); neuron 1: tanh((T_mix − T_sc)/10).
    p[w1(0, 2)] = 1.0;
    p[w1(0, 1)] = -1.0;
    p[w1(1, 0)] = 1.0;
    p[w1(1, 1)] = -1.0;
    p[w2] = 0.5;
    p[w2 + 1] = 0.05;
    let form = model.spec().form;
    if form != MapForm::Bounded {
        // Absolute forms: T_sc,k+1 = 20 + 10 net, so add (T_sc − 20)/10 through a near-linear
        // neuron 2: tanh(0.2 (T_sc − 20)/10) ≈ 0.02 (T_sc − 20).
        p[w1(2, 1)] = 0.2;
        p[w2 + 2] = 5.0;
    }
    p[b2] = 0.0;
    let m_in = model.reheat_net().n_inputs();
    for i in 0..n {
        let r = l.reheat_net(i);
        let w1 = |h: usize, m: usize| r + h * m_in + m;
        let b1 = r + hidden * m_in;
        let w2 = b1 + hidden;
        let b2 = w2 + hidden;
        // Inputs (T_sh, T_sc, T_zs[, T_z]); the loop error e = T_zs − T_z (or − T_sh).
        let target = if m_in == 4 { 3 } else { 0 };
        p[w1(0, 2)] = 2.0;
        p[w1(0, target)] = -2.0;
        match form {
            MapForm::Bounded => {
                p[w2] = 6.0;
                p[b2] = -3.0;
            }
            _ => {
                // T_sh,k+1 = 20 + 10 net: follow T_sc plus a reheat rise of up to ~10 K.
                p[w1(1, 1)] = 0.2;
                p[w2] = 0.5;
                p[w2 + 1] = 5.0;
                p[b2] = 0.5;
            }
        }
    }
    Ok(p)
}
