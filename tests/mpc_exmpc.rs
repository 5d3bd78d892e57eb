//! The economic MPC with the plant's own equations (EXMPC) on realistic June states.

use std::sync::Arc;

use lbmpc::building::Building;
use lbmpc::controller::{Rbc, RbcKind, RbcObservation, RuleBasedController};
use lbmpc::mpc::{EconomicMpc, InputSource, MpcInput, MpcSettings};
use lbmpc::plant::{PlantModel, Simulator, SimulatorConfig};
use lbmpc::site::Site;
use lbmpc::weather::{Calendar, Weather};

/// The paper's RBC on the measured zones and the band in force at `t_s`.
fn rbc_input(site: &Site, rbc: &mut Rbc, t_s: f64, t_zone: &[f64]) -> Vec<f64> {
    let band = site.schedule().comfort_band(t_s);
    let n = t_zone.len();
    rbc.decide(&RbcObservation {
        t_s,
        t_zone_c: t_zone,
        t_heat_c: &vec![band.t_heat_c; n],
        t_cool_c: &vec![band.t_cool_c; n],
        occupied: site.schedule().occupied(t_s),
    })
    .unwrap()
}

fn office5() -> Site {
    Site::new(Weather::embedded_june_miami(), Building::office5()).unwrap()
}

/// The plant run by the RBC from 1 June 00:00 until `until_s`, noise-free measurements.
fn plant_under_rbc(site: &Site, until_s: f64) -> (Simulator, Vec<f64>) {
    let t0 = Calendar::t_s_of_date(6, 1).unwrap();
    let cfg = SimulatorConfig {
        seed: 3,
        ..SimulatorConfig::default()
    };
    let mut sim = Simulator::new(
        site.plant_params().clone(),
        cfg,
        site.plant_params().initial_state(24.0),
        t0,
    )
    .unwrap();
    let mut rbc = Rbc::new(RbcKind::Paper, 5);
    let mut u = vec![18.0, 12.0, 12.0, 12.0, 12.0, 12.0];
    while sim.time_s() < until_s - 1.0 {
        let t = sim.time_s();
        let tz = sim.state()[..5].to_vec();
        u = rbc_input(site, &mut rbc, t, &tz);
        sim.advance(&u, site).unwrap();
    }
    (sim, u)
}

#[test]
fn exmpc_solves_an_occupied_morning_and_warm_starts_faster() {
    let site = office5();
    let t_k = Calendar::t_s_of_date(6, 5).unwrap() + 8.0 * 3600.0;
    let (sim, u_prev) = plant_under_rbc(&site, t_k);
    let model = Arc::new(PlantModel::new(site.plant_params().clone()));
    let mut mpc = EconomicMpc::new(model, MpcSettings::default()).unwrap();
    let f = site.plant_forecast(t_k, 300.0, 48);
    let step = mpc
        .step(&MpcInput {
            xc: sim.state(),
            xd: &[],
            params: &[],
            u_prev: &u_prev,
            forecast: &f,
        })
        .unwrap();
    println!(
        "EXMPC cold: {:?}, {} iterations, {:.0} ms, objective {:.2}",
        step.status,
        step.iterations,
        step.wall_time.as_secs_f64() * 1e3,
        step.objective
    );
    assert_eq!(step.source, InputSource::Optimal, "{:?}", step.status);
    let u = step.u.clone().unwrap();
    assert!((11.0..=30.0).contains(&u[0]) && u[1..].iter().all(|v| (12.0..=26.0).contains(v)));
    // The plan keeps the zones in the occupied band (to a small slack) over the horizon.
    for (l, tz) in step.predicted_zones_c.iter().enumerate() {
        let (lo, hi) = f.comfort_c[l + 1];
        for &t in tz {
            assert!(
                t > lo - 0.05 && t < hi + 0.05,
                "node {} zone {t} outside [{lo}, {hi}]",
                l + 1
            );
        }
    }
    // Warm start on the next sample, after the plant moved under the first input.
    let mut sim2 = sim.clone();
    sim2.advance(&u, &site).unwrap();
    let f2 = site.plant_forecast(t_k + 300.0, 300.0, 48);
    let warm = mpc
        .step(&MpcInput {
            xc: sim2.state(),
            xd: &[],
            params: &[],
            u_prev: &u,
            forecast: &f2,
        })
        .unwrap();
    println!(
        "EXMPC warm: {:?}, {} iterations, {:.0} ms",
        warm.status,
        warm.iterations,
        warm.wall_time.as_secs_f64() * 1e3
    );
    assert!(warm.warm && warm.status.is_success());
    assert!(warm.iterations < step.iterations);
}

#[test]
fn an_instance_written_read_back_and_solved_gives_the_same_objective() {
    use lbmpc::mpc::{ModelKind, MpcInstance};
    let site = office5();
    let t_k = Calendar::t_s_of_date(6, 5).unwrap() + 14.0 * 3600.0;
    let (sim, u_prev) = plant_under_rbc(&site, t_k);
    let settings = MpcSettings {
        horizon: 12,
        ..MpcSettings::default()
    };
    let f = site.plant_forecast(t_k, 300.0, 12);
    let input = MpcInput {
        xc: sim.state(),
        xd: &[],
        params: &[],
        u_prev: &u_prev,
        forecast: &f,
    };
    let model = Arc::new(PlantModel::new(site.plant_params().clone()));
    let mut mpc = EconomicMpc::new(model, settings.clone()).unwrap();
    let step = mpc.step(&input).unwrap();
    assert!(step.status.is_success(), "{:?}", step.status);
    let inst = MpcInstance::new(
        site.building(),
        ModelKind::Plant,
        &settings,
        t_k,
        &input,
        None,
        Some(&step),
    );
    let path = std::env::temp_dir().join(format!("lbmpc-instance-{}.json", std::process::id()));
    inst.write(&path).unwrap();
    let back = MpcInstance::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(back, inst);
    let again = back.solve(false).unwrap();
    let rel = (again.objective - step.objective).abs() / step.objective.abs();
    assert!(
        rel < 1e-9,
        "objective {} vs {} (rel {rel:e})",
        again.objective,
        step.objective
    );

    // A damaged file is an error naming the line, not a panic.
    let text = serde_json::to_string_pretty(&inst)
        .unwrap()
        .replace("\"u_prev\"", "\"u_prevv\"");
    let err = MpcInstance::from_json(&text, "damaged.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("damaged.json") && err.contains("line"),
        "{err}"
    );
}

#[test]
fn a_failed_solve_falls_back_to_the_shifted_plan_then_reports_no_plan() {
    let site = office5();
    let t_k = Calendar::t_s_of_date(6, 5).unwrap() + 10.0 * 3600.0;
    let (mut sim, u_prev) = plant_under_rbc(&site, t_k);
    let model = Arc::new(PlantModel::new(site.plant_params().clone()));
    let mut mpc = EconomicMpc::new(
        model,
        MpcSettings {
            horizon: 4,
            ..MpcSettings::default()
        },
    )
    .unwrap();
    let f = site.plant_forecast(t_k, 300.0, 4);
    let input = MpcInput {
        xc: sim.state(),
        xd: &[],
        params: &[],
        u_prev: &u_prev,
        forecast: &f,
    };
    let ok = mpc.step(&input).unwrap();
    assert_eq!(ok.source, InputSource::Optimal);
    // Force failures: one iteration is never enough (and never warm).
    let mut failing = mpc.settings().clone();
    failing.ipopt = failing.ipopt.max_iter(1);
    failing.warm_start = false;
    mpc.set_settings(failing).unwrap();
    let mut u = ok.u.clone().unwrap();
    let mut sources = Vec::new();
    for k in 1..=4 {
        sim.advance(&u, &site).unwrap();
        let f = site.plant_forecast(t_k + 300.0 * k as f64, 300.0, 4);
        let step = mpc
            .step(&MpcInput {
                xc: sim.state(),
                xd: &[],
                params: &[],
                u_prev: &u,
                forecast: &f,
            })
            .unwrap();
        assert!(!step.status.is_success());
        sources.push(step.source);
        match (&step.u, step.source) {
            (Some(v), InputSource::ShiftedPlan(age)) => {
                assert_eq!(v, &ok.plan[age], "the plan entry {age} samples later");
                u = v.clone();
            }
            (None, InputSource::NoPlan) => {}
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(
        sources,
        vec![
            InputSource::ShiftedPlan(1),
            InputSource::ShiftedPlan(2),
            InputSource::ShiftedPlan(3),
            InputSource::NoPlan
        ]
    );
}

#[test]
fn from_far_outside_the_band_the_problem_stays_solvable_and_recovers_comfort() {
    let site = office5();
    let t_k = Calendar::t_s_of_date(6, 5).unwrap() + 9.0 * 3600.0;
    let (sim, u_prev) = plant_under_rbc(&site, t_k);
    let mut x = sim.state().to_vec();
    let l = site.plant_params().layout();
    for i in 0..5 {
        x[l.t_a(i)] = 30.0;
    }
    let model = Arc::new(PlantModel::new(site.plant_params().clone()));
    let mut mpc = EconomicMpc::new(
        model,
        MpcSettings {
            horizon: 24,
            ..MpcSettings::default()
        },
    )
    .unwrap();
    let f = site.plant_forecast(t_k, 300.0, 24);
    let step = mpc
        .step(&MpcInput {
            xc: &x,
            xd: &[],
            params: &[],
            u_prev: &u_prev,
            forecast: &f,
        })
        .unwrap();
    assert!(step.status.is_success(), "{:?}", step.status);
    let first = &step.predicted_zones_c[0];
    let last = step.predicted_zones_c.last().unwrap();
    println!("from 30 °C: after one sample {first:.2?}, after 2 h {last:.2?}");
    assert!(
        first.iter().any(|&t| t > 24.0),
        "one sample cannot cool 6 K"
    );
    assert!(
        last.iter().all(|&t| t <= 24.05),
        "back in the band within 2 h: {last:?}"
    );
    assert!(step.u.unwrap()[0] < 14.0, "full cooling first");
}

#[test]
fn warm_starts_take_fewer_iterations_than_cold_over_24_samples() {
    let site = office5();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + 7.0 * 3600.0;
    let (mut sim, mut u) = plant_under_rbc(&site, t0);
    let model = Arc::new(PlantModel::new(site.plant_params().clone()));
    let settings = MpcSettings {
        horizon: 12,
        ..MpcSettings::default()
    };
    let mut warm = EconomicMpc::new(model.clone(), settings.clone()).unwrap();
    let mut cold = EconomicMpc::new(
        model,
        MpcSettings {
            warm_start: false,
            ..settings
        },
    )
    .unwrap();
    let (mut it_warm, mut it_cold) = (Vec::new(), Vec::new());
    for k in 0..24 {
        let f = site.plant_forecast(t0 + 300.0 * k as f64, 300.0, 12);
        let input = MpcInput {
            xc: sim.state(),
            xd: &[],
            params: &[],
            u_prev: &u,
            forecast: &f,
        };
        let w = warm.step(&input).unwrap();
        let c = cold.step(&input).unwrap();
        assert!(w.status.is_success() && c.status.is_success());
        if k > 0 {
            assert!(w.warm);
            it_warm.push(w.iterations as f64);
            it_cold.push(c.iterations as f64);
        }
        u = w.u.unwrap();
        sim.advance(&u, &site).unwrap();
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "iterations over 23 samples: warm mean {:.1} (max {}), cold mean {:.1}",
        mean(&it_warm),
        it_warm.iter().cloned().fold(0.0, f64::max),
        mean(&it_cold)
    );
    assert!(mean(&it_warm) < mean(&it_cold) / 2.0);
}
