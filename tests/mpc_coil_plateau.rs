//! An LBMPC instance of the capped cooling input (docs/design.md §5.4) at 01:15 on a Miami
//! night (data/instances/README.md): the zones far inside the band, the model's coil off
//! for every setpoint above the mixed air, and its coil-off plateau a little above T_mix
//! later in the horizon. With T_sc ≤ T_mix a hard row the run's solve took 228 iterations;
//! priced (§8.1) it takes 15, and the tie-break closes the valve the model cannot see.

use lbmpc::model::{HvacModel, HvacOutputs, LearnedModel, SmoothMap};
use lbmpc::mpc::{ModelKind, MpcInstance};

fn instance() -> MpcInstance {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/instances/lbmpc-capped-night-0115.json"
    );
    MpcInstance::read(path).unwrap()
}

/// The learned model of the instance.
fn model(inst: &MpcInstance) -> LearnedModel {
    let ModelKind::Learned { spec } = &inst.model else {
        panic!("the instance holds the learned model");
    };
    LearnedModel::new(spec.clone()).unwrap()
}

/// Model coil energy over the plan's first hour, kWh: the model's own P_c output per node.
fn first_hour_coil_kwh(inst: &MpcInstance, plan: &[Vec<f64>]) -> f64 {
    let m = model(inst);
    let n = m.n_zones();
    let d = &inst.input.forecast.disturbances;
    let traj = m
        .simulate(
            &inst.input.params,
            &inst.input.xc,
            &inst.input.xd,
            plan,
            d,
            inst.settings.dt_s,
            20,
        )
        .unwrap();
    let outputs = m.outputs();
    let mut y = vec![0.0; outputs.n_out()];
    (1..=12)
        .map(|k| {
            let z = [traj.xc[k].as_slice(), traj.xd[k].as_slice()].concat();
            outputs.eval(&z, &d[k], &mut y);
            y[HvacOutputs { n }.p_c()] * inst.settings.dt_s / 3.6e6
        })
        .sum()
}

#[test]
fn the_instance_is_a_capped_night_with_a_priced_mix_limit() {
    let inst = instance();
    let m = model(&inst);
    let mc = m
        .soft_mix_limit_w_per_k()
        .expect("the capped input prices T_sc > T_mix");
    let m_tot: f64 = m.spec().flows_kg_per_s.iter().sum();
    assert!((mc - 1006.0 * m_tot).abs() < 1e-6, "m_tot c_pa {mc}");
    assert!(inst.settings.t_cs_tiebreak_kwh_per_k > 0.0);
    let recorded = inst.solution.as_ref().unwrap();
    assert_eq!(
        (recorded.status.as_str(), recorded.iterations),
        ("Solved", 228)
    );
}

#[test]
fn the_priced_mix_limit_solves_the_plateau_quickly() {
    let inst = instance();
    let step = inst.solve(false).unwrap();
    assert!(step.status.is_success(), "{:?}", step.status);
    // 15 at the commit that priced it, from a cold start (the run's hard row: 228, warm).
    assert!(step.iterations <= 40, "{} iterations", step.iterations);
}

#[test]
fn the_tiebreak_closes_the_valve_where_the_model_sees_no_cost() {
    // Take over from T_cs = 27 °C, above the mixed air (about 25 °C): on the model's
    // plateau only the moves and the tie-break tell setpoints apart.
    let mut inst = instance();
    inst.input.u_prev[0] = 27.0;
    let t_cs_hi = inst.settings.t_cs_bounds_c.1;
    let with = inst.solve(false).unwrap();
    assert!(with.status.is_success());
    let mut without = inst.clone();
    without.settings.t_cs_tiebreak_kwh_per_k = 0.0;
    let step = without.solve(false).unwrap();
    assert!(step.status.is_success());
    let first_hour = |plan: &[Vec<f64>]| plan[..12].iter().map(|u| u[0]).collect::<Vec<_>>();
    let (up, held) = (first_hour(&with.plan), first_hour(&step.plan));
    assert!(up[11] > t_cs_hi - 0.5, "with the tie-break: {up:?}");
    assert!(
        held.iter().all(|t| (t - 27.0).abs() < 0.3),
        "without: {held:?}"
    );
    // Either way the model's coil energy of the first hour is the same (the plant's is
    // not: its valve leaks more the nearer T_cs is to T_mix, docs/design.md §4.5).
    let (e_with, e_without) = (
        first_hour_coil_kwh(&inst, &with.plan),
        first_hour_coil_kwh(&inst, &step.plan),
    );
    assert!(
        (e_with - e_without).abs() < 0.05,
        "first hour: {e_with} kWh with the tie-break, {e_without} without"
    );
}
