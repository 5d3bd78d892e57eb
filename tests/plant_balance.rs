//! Energy balance: with valves held and constant disturbances the plant settles to the
//! solution of the linear heat balance; with PI loops it settles with T_sc = T_cs and the
//! whole-building balance closes, and the energy meters agree with the powers.

mod plant_support;

use lbmpc::model::SmoothMap;
use lbmpc::plant::{PlantParams, Simulator, SimulatorConfig, ValveMode};
use nalgebra::{DMatrix, DVector};
use plant_support::{constant, office5, DAY_S};

fn quiet() -> SimulatorConfig {
    SimulatorConfig {
        q_other_std_w_per_m2: 0.0,
        noise_std_k: 0.0,
        ..SimulatorConfig::default()
    }
}

const I_FACADE: [f64; 5] = [120.0, 250.0, 300.0, 90.0, 0.0];

#[test]
fn office5_parameters_follow_the_geometry() {
    let p = office5();
    let rho_cp = 1.2 * 1006.0;
    let a_fac = 45.4 * 2.74;
    let a_win = 0.33 * a_fac;
    assert!((p.c_a_j_per_k[0] - 5.0 * rho_cp * 568.77).abs() < 1e-6);
    assert!((p.c_m_j_per_k[0] - 100e3 * 207.58).abs() < 1e-6);
    assert!((p.ua_am_w_per_k[0] - 9.0 * 207.58).abs() < 1e-9);
    let infiltration = 0.2 * 568.77 * rho_cp / 3600.0;
    assert!((p.ua_win_w_per_k[0] - (3.0 * a_win + infiltration)).abs() < 1e-9);
    assert!((p.ua_wall_w_per_k[0] - 0.5 * (a_fac - a_win)).abs() < 1e-9);
    assert!((p.a_win_m2[0] - a_win).abs() < 1e-12);
    // Core: no facade, no infiltration.
    assert_eq!(
        (p.ua_win_w_per_k[4], p.ua_wall_w_per_k[4], p.a_win_m2[4]),
        (0.0, 0.0, 0.0)
    );
    let core_north = p
        .ua_partition_w_per_k
        .iter()
        .find(|(i, j, _)| (*i, *j) == (0, 4))
        .unwrap();
    assert!((core_north.2 - 1.5 * 45.4 * 2.74).abs() < 1e-9);
}

/// Steady state of the §4 zone equations for fixed valves, written out from docs/design.md
/// (not from the code's Jacobian): unknowns [T_a (n), T_m (n)].
fn linear_steady_state(
    p: &PlantParams,
    v_c: f64,
    v_h: &[f64],
    t_amb: f64,
    gains: f64,
) -> DVector<f64> {
    let n = p.n_zones;
    let m_tot = p.m_tot_kg_per_s();
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    let mut b = DVector::<f64>::zeros(2 * n);
    // T_sc = (1 − ε v_c)(r T_amb + (1 − r) Σ w_j T_a,j) + ε v_c T_chw.
    let g = 1.0 - p.epsilon * v_c;
    let t_sc_const = g * p.r_oa * t_amb + p.epsilon * v_c * p.t_chw_c;
    for i in 0..n {
        let q_occ = gains * p.floor_area_m2[i];
        let q_sol = p.shgc * p.a_win_m2[i] * I_FACADE[i];
        let mc = p.m_kg_per_s[i] * p.c_pa_j_per_kgk;
        // Air node i (row i).
        for &(k, j, ua) in &p.ua_partition_w_per_k {
            if k == i || j == i {
                let other = if k == i { j } else { k };
                a[(i, other)] += ua;
                a[(i, i)] -= ua;
            }
        }
        a[(i, i)] -= p.ua_win_w_per_k[i] + p.ua_am_w_per_k[i] + mc;
        a[(i, n + i)] += p.ua_am_w_per_k[i];
        for j in 0..n {
            a[(i, j)] += mc * g * (1.0 - p.r_oa) * p.m_kg_per_s[j] / m_tot;
        }
        b[i] = -(p.ua_win_w_per_k[i] * t_amb
            + 0.5 * q_occ
            + 0.3 * q_sol
            + mc * (t_sc_const + v_h[i] * p.dt_max_k));
        // Mass node i (row n + i).
        a[(n + i, i)] = p.ua_am_w_per_k[i];
        a[(n + i, n + i)] = -(p.ua_am_w_per_k[i] + p.ua_wall_w_per_k[i]);
        b[n + i] = -(p.ua_wall_w_per_k[i] * t_amb + 0.5 * q_occ + 0.7 * q_sol);
    }
    a.lu().solve(&b).expect("heat balance is regular")
}

#[test]
fn held_valves_settle_to_the_linear_heat_balance() {
    let p = office5();
    let l = p.layout();
    let (t_amb, gains, v_c) = (31.0, 15.0, 0.5);
    let v_h = [0.1, 0.0, 0.05, 0.2, 0.0];
    let mut x0 = p.initial_state(20.0);
    x0[l.v_c()] = v_c;
    for i in 0..5 {
        x0[l.v_h(i)] = v_h[i];
    }
    let mut sim =
        Simulator::with_valve_mode(p.clone(), quiet(), x0.clone(), 0.0, ValveMode::Held).unwrap();
    let d = constant(&p, t_amb, &I_FACADE, gains);
    let dist = |_t: f64| d.clone();
    let u = [13.0, 12.0, 12.0, 12.0, 12.0, 12.0];
    for _ in 0..(20.0 * DAY_S / 300.0) as usize {
        sim.advance(&u, &dist).unwrap();
    }
    let expect = linear_steady_state(&p, v_c, &v_h, t_amb, gains);
    let x = sim.state();
    let worst = (0..10)
        .map(|k| (x[k] - expect[k]).abs())
        .fold(0.0, f64::max);
    println!(
        "held valves: worst |T - T_ss| = {worst:.2e} K, T_a = {:?}",
        &x[..5]
    );
    assert!(worst < 1e-6, "worst deviation {worst} K");
    assert_eq!(
        &x[2 * 5..],
        &x0[2 * 5..],
        "valves and integrators must stay held"
    );
}

#[test]
fn pi_loops_settle_and_the_building_balance_closes() {
    let p = office5();
    let l = p.layout();
    let (t_amb, gains) = (30.0, 15.0);
    let mut sim = Simulator::new(p.clone(), quiet(), p.initial_state(22.0), 0.0).unwrap();
    let d = constant(&p, t_amb, &I_FACADE, gains);
    let dist = |_t: f64| d.clone();
    // Cooling supply at 13 °C; the north zone's reheat holds it at 22 °C.
    let u = [13.0, 22.0, 12.0, 12.0, 12.0, 12.0];
    let mut m = sim.measure(&dist).unwrap();
    for _ in 0..(20.0 * DAY_S / 300.0) as usize {
        m = sim.advance(&u, &dist).unwrap();
    }
    let x = sim.state().to_vec();
    println!(
        "PI steady state: T_sc = {}, T_a = {:?}, v_c = {}, v_h0 = {}",
        m.exact.t_sc_c,
        &x[..5],
        x[l.v_c()],
        x[l.v_h(0)]
    );
    assert!(
        x[l.v_c()] > 0.05 && x[l.v_c()] < 0.95,
        "cooling valve should be modulating"
    );
    assert!(
        x[l.v_h(0)] > 0.05 && x[l.v_h(0)] < 0.95,
        "north reheat should be modulating"
    );
    // Integral action with smooth back-calculation: dI/dt = 0 leaves the offset
    // e = −Ti (s(z) − z)/(K T_aw), since s(z) ≠ z even mid-range (docs/design.md §4 as written).
    let sat = p.saturation();
    let e_c = m.exact.t_sc_c - 13.0;
    let z_c = p.k_c_per_k * e_c + x[l.i_c()];
    let e_c_pred = -p.ti_c_s * (sat.value(z_c) - z_c) / (p.k_c_per_k * p.t_aw_s);
    let e_h = 22.0 - x[l.t_a(0)];
    let z_h = p.k_h_per_k * e_h + x[l.i_h(0)];
    let e_h_pred = -p.ti_h_s * (sat.value(z_h) - z_h) / (p.k_h_per_k * p.t_aw_s);
    println!("offsets: cooling {e_c:.3e} K (predicted {e_c_pred:.3e}), reheat {e_h:.3e} K (predicted {e_h_pred:.3e})");
    assert!((e_c - e_c_pred).abs() < 1e-8 && (e_h - e_h_pred).abs() < 1e-8);
    assert!(e_c.abs() < 0.01 && e_h.abs() < 0.05, "offsets {e_c} {e_h}");
    assert!(
        (x[l.v_c()] - sat.value(z_c)).abs() < 1e-10 && (x[l.v_h(0)] - sat.value(z_h)).abs() < 1e-10
    );

    // Whole building: envelope + gains + ventilation + reheat = cooling.
    let m_tot = p.m_tot_kg_per_s();
    let t_ret: f64 = (0..5).map(|i| p.m_kg_per_s[i] * x[l.t_a(i)]).sum::<f64>() / m_tot;
    let mut loads = m_tot * p.c_pa_j_per_kgk * p.r_oa * (t_amb - t_ret) + m.p_h_w;
    for i in 0..5 {
        loads += p.ua_win_w_per_k[i] * (t_amb - x[l.t_a(i)])
            + p.ua_wall_w_per_k[i] * (t_amb - x[l.t_m(i)])
            + gains * p.floor_area_m2[i]
            + p.shgc * p.a_win_m2[i] * I_FACADE[i];
    }
    println!("P_c = {:.3} W, loads = {:.3} W", m.p_c_w, loads);
    assert!(
        (loads - m.p_c_w).abs() < 1e-6 * m.p_c_w,
        "balance residual {} W",
        loads - m.p_c_w
    );

    // Meters: one steady sample's energy equals power × Δt.
    let next = sim.advance(&u, &dist).unwrap();
    assert!((next.cooling_kwh - m.p_c_w * 300.0 / 3.6e6).abs() < 1e-9 * next.cooling_kwh);
    assert!((next.heating_kwh - m.p_h_w * 300.0 / 3.6e6).abs() < 1e-9 * next.heating_kwh);
    let out = sim.outputs();
    assert_eq!(out.n_out(), 9);
}
