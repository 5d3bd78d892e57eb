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
