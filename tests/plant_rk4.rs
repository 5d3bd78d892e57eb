//! RK4 step halving over one weekday of RBC operation on smooth synthetic weather: the RBC
//! runs closed-loop at the 15-s step, and its input sequence is replayed at 7.5 s and 30 s
//! from the same state and seed (docs/design.md §4). Measured: 15 s vs 7.5 s 3.6e-4 K; 30 s vs
//! 15 s 2.9e-3 K (fails the 1e-3 K bound, as docs/design.md says).

mod plant_support;

use lbmpc::controller::{Rbc, RbcKind, RbcObservation, RuleBasedController};
use lbmpc::plant::{Simulator, SimulatorConfig};
use plant_support::{band, occupied, office5, synthetic_day};

/// The last day of a closed-loop RBC run.
struct DayRun {
    /// Simulator at the start of the day (a fork point).
    start: Simulator,
    /// Inputs applied, one per sample.
    inputs: Vec<Vec<f64>>,
    /// Noise-free zone temperatures at the end of each sample.
    zones: Vec<Vec<f64>>,
    /// (cooling, heating) kWh over the day.
    energy: (f64, f64),
}

/// Runs `kind` closed-loop for `days` from 24 °C and returns the last day.
fn rbc_run(kind: RbcKind, days: usize) -> DayRun {
    let p = office5();
    let weather = synthetic_day(&p);
    let cfg = SimulatorConfig {
        seed: 42,
        ..SimulatorConfig::default()
    };
    let mut sim = Simulator::new(p.clone(), cfg, p.initial_state(24.0), 0.0).unwrap();
    let mut rbc = Rbc::new(kind, 5);
    let mut meas = sim.measure(&weather).unwrap();
    let mut day_start = sim.clone();
    let (mut inputs, mut zones) = (Vec::new(), Vec::new());
    let mut energy = (0.0, 0.0);
    for k in 0..days * 288 {
        if k == (days - 1) * 288 {
            day_start = sim.clone();
            energy = (sim.cooling_kwh_total(), sim.heating_kwh_total());
        }
        let t = sim.time_s();
        let (heat, cool) = band(t);
        let u = rbc
            .decide(&RbcObservation {
                t_s: t,
                t_zone_c: &meas.measured.t_a_c,
                t_heat_c: &[heat; 5],
                t_cool_c: &[cool; 5],
                occupied: occupied(t),
            })
            .unwrap();
        meas = sim.advance(&u, &weather).unwrap();
        if k >= (days - 1) * 288 {
            inputs.push(u);
            zones.push(meas.exact.t_a_c.clone());
        }
    }
    energy = (
        sim.cooling_kwh_total() - energy.0,
        sim.heating_kwh_total() - energy.1,
    );
    DayRun {
        start: day_start,
        inputs,
        zones,
        energy,
    }
}

/// Replays `inputs` from `start` with a different RK4 step; returns zone trajectories.
fn replay(start: &Simulator, inputs: &[Vec<f64>], rk4_step_s: f64) -> Vec<Vec<f64>> {
    let weather = synthetic_day(start.params());
    // A fork keeps the state, Q_other and both random streams.
    let mut sim = start.clone();
    sim.set_rk4_step_s(rk4_step_s).unwrap();
    inputs
        .iter()
        .map(|u| sim.advance(u, &weather).unwrap().exact.t_a_c)
        .collect()
}

fn max_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn halving_the_rk4_step_changes_zone_temperatures_by_less_than_a_millikelvin() {
    let DayRun {
        start,
        inputs,
        zones: zones_15,
        energy,
    } = rbc_run(RbcKind::Paper, 2);
    let zones_15_replayed = replay(&start, &inputs, 15.0);
    assert_eq!(
        max_diff(&zones_15, &zones_15_replayed),
        0.0,
        "replay must be exact"
    );
    let zones_7 = replay(&start, &inputs, 7.5);
    let zones_30 = replay(&start, &inputs, 30.0);
    let d_7 = max_diff(&zones_15, &zones_7);
    let d_30 = max_diff(&zones_15, &zones_30);
    println!(
        "RBC weekday: cooling {:.1} kWh, heating {:.1} kWh",
        energy.0, energy.1
    );
    println!(
        "max |T_a(15 s) - T_a(7.5 s)| = {d_7:.3e} K, max |T_a(30 s) - T_a(15 s)| = {d_30:.3e} K"
    );
    assert!(d_7 < 1e-3, "15 s vs 7.5 s: {d_7} K");
}

#[test]
fn rbc_keeps_occupied_comfort_and_the_reset_baseline_saves_energy() {
    let paper = rbc_run(RbcKind::Paper, 2);
    let reset = rbc_run(RbcKind::Reset, 2);
    let (inputs_p, zones_p, e_p) = (paper.inputs, paper.zones, paper.energy);
    let (zones_r, e_r) = (reset.zones, reset.energy);
    // Worst excursion outside [21, 24] from 08:00 (one hour after the band tightens) to 19:00.
    let worst = |zones: &[Vec<f64>]| {
        zones[96..228]
            .iter()
            .flat_map(|z| z.iter().map(|t| (21.0 - t).max(t - 24.0).max(0.0)))
            .fold(0.0, f64::max)
    };
    let engaged = inputs_p
        .iter()
        .flat_map(|u| &u[1..])
        .filter(|&&t| t > 12.0)
        .count();
    println!(
        "paper RBC: cooling {:.1} kWh, heating {:.1} kWh, worst occupied violation {:.2} K, \
         reheat engaged in {engaged} zone-samples",
        e_p.0,
        e_p.1,
        worst(&zones_p)
    );
    println!(
        "reset RBC: cooling {:.1} kWh, heating {:.1} kWh, worst occupied violation {:.2} K",
        e_r.0,
        e_r.1,
        worst(&zones_r)
    );
    // The paper's rule saw-tooths: a released zone is cooled by full-flow 12.8 °C air and
    // the dwell lets it dip below T_heat before reheat re-engages.
    assert!(
        worst(&zones_p) < 1.0,
        "paper RBC violation {}",
        worst(&zones_p)
    );
    assert!(
        worst(&zones_r) < 0.1,
        "reset RBC violation {}",
        worst(&zones_r)
    );
    assert!(
        e_r.0 + e_r.1 < e_p.0 + e_p.1,
        "reset baseline should use less coil energy"
    );
    assert!(e_p.0 > 0.0 && e_p.1 >= 0.0);
}
