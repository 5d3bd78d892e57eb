//! An LBMPC instance of the capped cooling input (docs/design.md §5.4) at 01:15 on a Miami
//! night (data/instances/README.md): the zones far inside the band, the model's coil off
//! for every setpoint above the mixed air, and its coil-off plateau a little above T_mix
//! later in the horizon. With T_sc ≤ T_mix a hard row the run's solve took 228 iterations;
//! priced (§8.1) it takes 15, and the tie-break closes the valve the model cannot see.
//! And one at 04:40 the next morning, where the coil has to come back on before 07:00:
//! planned on the plateau it ran out of iterations; planned in the effective setpoint, as
//! the adaptive controller now plans, both solve at once.

use lbmpc::model::{
    capped_setpoint_c, setpoint_for_capped_c, CoolingInput, HvacModel, HvacOutputs, LearnedModel,
    SmoothMap,
};
use lbmpc::mpc::{ModelKind, MpcInstance};

fn read(name: &str) -> MpcInstance {
    let path = format!("{}/data/instances/{name}", env!("CARGO_MANIFEST_DIR"));
    MpcInstance::read(&path).unwrap()
}

fn instance() -> MpcInstance {
    read("lbmpc-capped-night-0115.json")
}

fn dawn() -> MpcInstance {
    read("lbmpc-capped-dawn-0440.json")
}

/// T_mix at node 0 of the instance.
fn t_mix0_c(inst: &MpcInstance) -> f64 {
    let m = model(inst);
    let n = m.n_zones();
    m.t_mix_c(&inst.input.xc[..n], inst.input.forecast.disturbances[0][0])
}

/// The instance as the adaptive controller poses it (docs/design.md §8.1): the planning
/// model's effective setpoint, u_{k−1} capped at T_mix,0, no tie-break.
fn effective(inst: &MpcInstance) -> MpcInstance {
    let t_mix0 = t_mix0_c(inst);
    let mut eff = inst.clone();
    let ModelKind::Learned { spec } = &mut eff.model else {
        panic!("the instance holds the learned model");
    };
    assert_eq!(spec.cooling_input, CoolingInput::CappedSetpoint);
    let planning = LearnedModel::new(spec.clone()).unwrap().planning_model();
    *spec = planning.spec().clone();
    eff.input.u_prev[0] = capped_setpoint_c(eff.input.u_prev[0], t_mix0);
    eff.settings.t_cs_tiebreak_kwh_per_k = 0.0;
    eff.warm_start = None;
    eff
}

/// T_mix,l − T_cs,l along a plan (the model simulated under it), l = 0..N−1.
fn mix_margins_k(inst: &MpcInstance, plan: &[Vec<f64>]) -> Vec<f64> {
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
    plan.iter()
        .enumerate()
        .map(|(l, u)| m.t_mix_c(&traj.xc[l][..n], d[l][0]) - u[0])
        .collect()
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

#[test]
fn the_effective_setpoint_plan_rests_at_the_mixed_air_and_asks_for_the_closed_valve() {
    let inst = effective(&instance());
    assert!(model(&inst).setpoint_at_most_mix());
    let step = inst.solve(false).unwrap();
    assert!(step.status.is_success(), "{:?}", step.status);
    assert!(step.iterations <= 40, "{} iterations", step.iterations);
    // A quiet night: the plan's coil is off, T̂_cs = T_mix (the row binds), and the
    // setpoint applied is the highest, where the plant's valve is shut.
    let t_mix0 = t_mix0_c(&inst);
    let margins = mix_margins_k(&inst, &step.plan);
    assert!(
        margins.iter().all(|&m| m > -1e-4),
        "T_cs above T_mix: {margins:?}"
    );
    assert!(
        margins[..12].iter().all(|&m| m < 2e-3),
        "first hour {:?}",
        &margins[..12]
    );
    let bounds = inst.settings.t_cs_bounds_c;
    assert_eq!(
        setpoint_for_capped_c(step.plan[0][0], t_mix0, bounds),
        bounds.1
    );
}

#[test]
fn the_effective_setpoint_solves_the_dawn_restart_that_the_plateau_could_not() {
    let capped = dawn();
    let recorded = capped.solution.as_ref().unwrap();
    assert_eq!(
        (recorded.status.as_str(), recorded.iterations),
        ("LimitReached(Iterations)", 500)
    );
    // On the plateau: the coil's way back on is flat until T_cs reaches T_mix.
    let mut on_plateau = capped.clone();
    on_plateau.settings.ipopt = on_plateau.settings.ipopt.clone().max_iter(150);
    let step = on_plateau.solve(false).unwrap();
    assert!(
        !step.status.is_success(),
        "{:?} after {}",
        step.status,
        step.iterations
    );

    let inst = effective(&capped);
    let step = inst.solve(false).unwrap();
    assert!(step.status.is_success(), "{:?}", step.status);
    assert!(step.iterations <= 80, "{} iterations", step.iterations);
    let margins = mix_margins_k(&inst, &step.plan);
    assert!(
        margins.iter().all(|&m| m > -1e-4),
        "T_cs above T_mix: {margins:?}"
    );
    // Coil off now, on again before 07:00 (node l is 04:40 + 5 l min; 07:00 is l = 28).
    assert!(margins[0] < 2e-3, "now: {}", margins[0]);
    let cooling = margins[..28].iter().filter(|&&m| m > 1.0).count();
    assert!(cooling >= 3, "no pull-down before 07:00: {margins:?}");
}

#[test]
fn the_effective_setpoint_instance_passes_ipopts_derivative_checker() {
    use lbmpc::nlp::{DerivativeTestOrder, Nlp};
    let capped = dawn();
    let inst = effective(&capped);
    // One T_cs,l ≤ T_mix,l row per interval on top of the capped problem's rows.
    let rows = |i: &MpcInstance| i.build_mpc().unwrap().problem().nlp.dims().n_cons;
    assert_eq!(rows(&inst), rows(&capped) + inst.settings.horizon);
    // Cut to 12 intervals (1 h, through the rows' node-0 and later forms), 2 for the second
    // order: the checker's cost is quadratic in the size.
    for (horizon, order) in [
        (12, DerivativeTestOrder::FirstOrder),
        (2, DerivativeTestOrder::SecondOrder),
    ] {
        let r = inst.ipopt_derivative_check(horizon, order).unwrap();
        assert_eq!(r.errors, 0, "{order:?}: {:#?}", r.flagged);
    }
}
