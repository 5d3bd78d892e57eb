//! PI loops of the plant: the coil loop tracks a step in T_cs, leaves saturation promptly
//! after a long saturated stretch (back-calculation anti-windup), and a reheat loop heats
//! a cool zone to its setpoint.

mod plant_support;

use lbmpc::plant::{PlantDisturbance, Simulator, SimulatorConfig};
use plant_support::{constant, office5, DAY_S};

/// 30-s samples so the transients are resolved; no noise, no Q_other.
fn fine() -> SimulatorConfig {
    SimulatorConfig {
        dt_s: 30.0,
        q_other_std_w_per_m2: 0.0,
        noise_std_k: 0.0,
        ..SimulatorConfig::default()
    }
}

fn run(
    sim: &mut Simulator,
    u: &[f64],
    d: &PlantDisturbance,
    seconds: f64,
) -> Vec<(f64, f64, Vec<f64>)> {
    let dist = |_t: f64| d.clone();
    let steps = (seconds / sim.config().dt_s).round() as usize;
    (0..steps)
        .map(|_| {
            let m = sim.advance(u, &dist).unwrap();
            (m.t_s, m.exact.t_sc_c, m.state)
        })
        .collect()
}

fn warm_building() -> (Simulator, PlantDisturbance) {
    let p = office5();
    let d = constant(&p, 30.0, &[100.0, 200.0, 250.0, 100.0, 0.0], 20.0);
    let mut sim = Simulator::new(p.clone(), fine(), p.initial_state(24.0), 0.0).unwrap();
    run(
        &mut sim,
        &[16.0, 12.0, 12.0, 12.0, 12.0, 12.0],
        &d,
        0.5 * DAY_S,
    );
    (sim, d)
}

#[test]
fn coil_loop_tracks_a_step_in_the_supply_setpoint() {
    let (mut sim, d) = warm_building();
    let t0 = sim.time_s();
    let traj = run(&mut sim, &[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &d, 3600.0);
    let settle = traj
        .iter()
        .rposition(|(_, t_sc, _)| (t_sc - 13.0).abs() >= 0.1)
        .map_or(0.0, |k| traj[k].0 - t0 + 30.0);
    println!("T_cs 16 -> 13 °C: |T_sc - 13| < 0.1 K for good after {settle} s");
    let after_15_min = &traj[29..];
    let worst = after_15_min
        .iter()
        .map(|(_, t, _)| (t - 13.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.1, "T_sc off by {worst} K after 15 min");
}

#[test]
fn coil_loop_leaves_saturation_promptly_after_windup() {
    let (mut sim, d) = warm_building();
    let l = sim.layout();
    // Unreachable 2 °C for 3 h: the valve saturates fully open.
    let sat = run(
        &mut sim,
        &[2.0, 12.0, 12.0, 12.0, 12.0, 12.0],
        &d,
        3.0 * 3600.0,
    );
    let last = &sat.last().unwrap().2;
    let i_c_max = sat
        .iter()
        .map(|(_, _, x)| x[l.i_c()])
        .fold(f64::MIN, f64::max);
    println!(
        "saturated: v_c = {:.4}, I_c max = {i_c_max:.3} (plain PI would reach ~{:.1})",
        last[l.v_c()],
        0.15 / 300.0 * 3.0 * 3600.0 * (sat[10].1 - 2.0)
    );
    assert!(
        last[l.v_c()] > 0.98,
        "valve should be saturated open, v_c = {}",
        last[l.v_c()]
    );
    assert!(i_c_max < 2.0, "integrator wound up to {i_c_max}");
    // Back into range: the valve must come off its stop at once and T_sc settle.
    let t0 = sim.time_s();
    let back = run(&mut sim, &[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &d, 3600.0);
    let leave = back
        .iter()
        .find(|(_, _, x)| x[l.v_c()] < 0.95)
        .map(|(t, _, _)| t - t0)
        .unwrap();
    let settle = back
        .iter()
        .rposition(|(_, t_sc, _)| (t_sc - 13.0).abs() >= 0.1)
        .map_or(0.0, |k| back[k].0 - t0 + 30.0);
    // A wound-up integrator would hold the valve open and T_sc far below 13 °C; with
    // back-calculation the integrator instead sits low (≈ 1 − K_c e_sat) and climbs to its
    // new value from below at the integral rate K_c/Ti_c, so T_sc approaches from above.
    // (The first minute is the valve closing from its stop with τ = 60 s.)
    let undershoot = back[2..]
        .iter()
        .map(|(_, t, _)| 13.0 - t)
        .fold(f64::MIN, f64::max);
    println!(
        "after windup: v_c < 0.95 after {leave} s, max undershoot {undershoot:.3} K, \
         |T_sc - 13| < 0.1 K after {settle} s"
    );
    assert!(leave <= 60.0, "valve stayed saturated for {leave} s");
    assert!(
        undershoot < 0.1,
        "T_sc undershoots by {undershoot} K: windup"
    );
    assert!(settle <= 1500.0, "T_sc took {settle} s to settle");
}

#[test]
fn reheat_loop_heats_a_cool_zone_to_its_setpoint() {
    let p = office5();
    let l = p.layout();
    let d = constant(&p, 18.0, &[0.0; 5], 3.0);
    let mut sim = Simulator::new(p.clone(), fine(), p.initial_state(18.0), 0.0).unwrap();
    run(&mut sim, &[18.0, 12.0, 12.0, 12.0, 12.0, 12.0], &d, DAY_S);
    let start = sim.state()[l.t_a(1)];
    let traj = run(
        &mut sim,
        &[18.0, 12.0, 23.0, 12.0, 12.0, 12.0],
        &d,
        4.0 * 3600.0,
    );
    let t_east: Vec<f64> = traj.iter().map(|(_, _, x)| x[l.t_a(1)]).collect();
    let reach = t_east
        .iter()
        .position(|t| *t > 22.9)
        .map(|k| (k + 1) as f64 * 30.0);
    let last = traj.last().unwrap().2.clone();
    let z_h = p.k_h_per_k * (23.0 - last[l.t_a(1)]) + last[l.i_h(1)];
    println!(
        "east zone {start:.2} -> {:.3} °C (setpoint 23), reaches 22.9 after {reach:?} s, v_h = {:.3}, z_h = {z_h:.3}",
        last[l.t_a(1)], last[l.v_h(1)]
    );
    assert!(start < 20.0, "zone should start cool, at {start}");
    assert!(
        reach.is_some_and(|t| t < 3600.0),
        "zone never reached 22.9 °C"
    );
    assert!(
        (last[l.t_a(1)] - 23.0).abs() < 0.1,
        "zone at {} °C",
        last[l.t_a(1)]
    );
    assert!(
        last[l.v_h(1)] > 0.02 && last[l.v_h(1)] < 0.98,
        "reheat should be modulating"
    );
    // Other zones' valves stay shut.
    assert!(last[l.v_h(0)] < 1e-3 && last[l.v_h(4)] < 1e-3);
}
