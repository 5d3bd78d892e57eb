//! An LBMPC instance dumped at 03:05 on a weekday night (data/instances/README.md): the
//! horizon reaches the 07:00 supply limit T_sc ≤ 20 °C while the night's T_cs of 29.3 °C
//! holds the coil off. From a start that kept that T_cs, Ipopt's restoration phase returned
//! `Infeasible` here (and at 51 of 576 samples of the run it came from); the start now keeps
//! T_cs under the coming limit (docs/design.md §8.5).

use lbmpc::mpc::MpcInstance;

fn night_instance() -> MpcInstance {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/instances/lbmpc-night-0305.json"
    );
    MpcInstance::read(path).unwrap()
}

#[test]
fn the_instance_is_the_night_before_the_supply_limit() {
    let inst = night_instance();
    let upper = &inst.input.forecast.t_sc_upper_c;
    assert!(
        inst.input.u_prev[0] > 29.0,
        "T_cs held {}",
        inst.input.u_prev[0]
    );
    assert_eq!(upper[upper.len() - 2..], [20.0, 20.0]);
    assert!(upper[..upper.len() - 2].iter().all(|&u| u == 30.0));
    let recorded = inst.solution.as_ref().unwrap();
    assert_eq!(recorded.status, "Infeasible");
}

#[test]
fn the_first_horizon_to_reach_the_supply_limit_solves_from_cold() {
    let inst = night_instance();
    let step = inst.solve(false).unwrap();
    assert!(
        step.status.is_success(),
        "{:?} after {} iterations",
        step.status,
        step.iterations
    );
    // The plan brings T_cs down to the limit by 07:00 (nodes 47 and 48, 07:00 and 07:05,
    // are limited to 20 °C; the last input leads to node 48).
    let last = step.plan.last().unwrap()[0];
    assert!(last <= 20.0 + 1e-6, "last planned T_cs {last}");
    // And keeps the coil off while the limit is 30 °C: the first input stays high.
    let first = step.plan[0][0];
    assert!(first > 24.0, "first planned T_cs {first}");
}

#[test]
fn a_warm_start_of_the_other_node_form_is_dropped_on_restore() {
    use lbmpc::mpc::NodeStates;
    // The instance was dumped before node forms existed: its settings read as separate
    // nodes, the layout of its warm start.
    let inst = night_instance();
    assert_eq!(inst.settings.node_states, NodeStates::Separate);
    let mut separate = inst.build_mpc().unwrap();
    let first = separate.step(&inst.mpc_input()).unwrap();
    assert!(first.status.is_success(), "{:?}", first.status);
    let snapshot = separate.snapshot();
    assert!(snapshot.warm.is_some());

    // The same snapshot restored into the separate form is used; into the merged form,
    // whose NLP has fewer variables and rows, it is dropped and the solve starts cold.
    let mut again = inst.build_mpc().unwrap();
    again.restore(snapshot.clone());
    assert!(again.step(&inst.mpc_input()).unwrap().warm);
    let mut merged_inst = inst.clone();
    merged_inst.settings.node_states = NodeStates::Merged;
    let mut merged = merged_inst.build_mpc().unwrap();
    merged.restore(snapshot);
    let step = merged.step(&inst.mpc_input()).unwrap();
    assert!(
        !step.warm,
        "a warm start of the other layout must not be used"
    );
    assert!(step.status.is_success(), "{:?}", step.status);
}
