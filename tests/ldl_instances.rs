//! Small MPC instances solved cold with MUMPS and with this crate's LDLᵀ.
//!
//! On the cold EXMPC instances the two linear solvers do not take the same path: ours
//! cannot pivot, so it regularises the pivots of constraint rows met before their primal
//! partners (and runs with Ipopt's `perturb_always_cd`, its companion option), and the
//! solve ends at the same optimum to Ipopt's tolerance after more iterations (horizon 4:
//! 36 against 28 when this was written; the bench's cold EXMPC instances: 47 against 36).
//! What is asserted is the optimum (to 10× Ipopt's `tol`) and the plan; the iteration count only has to stay
//! within 1.5× of MUMPS's, a bound against a breakdown, not a performance target (those
//! are the bench's). The warm solves of dumped LBMPC instances take the same iterations
//! (see docs/benchmarks.md).
mod bad_input_support;

use bad_input_support::{learned_instance, plant_instance};
use lbmpc::mpc::{MpcInstance, MpcStep};
use lbmpc::nlp::{LinearSolver, SolveStatus};

fn solve(instance: &MpcInstance, ls: LinearSolver) -> MpcStep {
    let mut i = instance.clone();
    i.settings.ipopt.set("linear_solver", ls.ipopt_name());
    let step = i.solve(false).unwrap_or_else(|e| panic!("{ls}: {e}"));
    assert_eq!(
        step.stats.map(|s| s.linear_solver),
        Some(Some(ls)),
        "the stats name the solver"
    );
    step
}

#[test]
fn a_small_exmpc_instance_reaches_the_same_optimum_as_with_mumps() {
    let instance = plant_instance(4);
    let mumps = solve(&instance, LinearSolver::Mumps);
    let ours = solve(&instance, LinearSolver::RustLdl);
    assert_eq!(mumps.status, SolveStatus::Solved);
    assert_eq!(ours.status, mumps.status);
    let (a, b) = (ours.iterations as f64, mumps.iterations as f64);
    assert!(a <= 1.5 * b, "{a} vs {b} iterations");
    // The MPC solves to Ipopt's `tol` 1e-6: two points that both meet it may differ by
    // about that much in the objective (1.4e-6 here when this was written).
    let rel = (ours.objective - mumps.objective).abs() / mumps.objective.abs();
    assert!(
        rel <= 1e-5,
        "objective {} vs {} ({rel:e})",
        ours.objective,
        mumps.objective
    );
    // The first inputs agree to far below what a BMS resolves (0.1 K): the reheat
    // setpoints sit where the objective is flat, so within Ipopt's tol they moved by
    // 5e-3 K when this was written (T_cs by 1e-8 K).
    let (u, v) = (ours.u.expect("plan"), mumps.u.expect("plan"));
    for (x, y) in u.iter().zip(&v) {
        assert!((x - y).abs() < 2e-2, "{u:?} vs {v:?}");
    }
    let ldl = ours.stats.expect("stats").ldl;
    assert!(ldl.factorizations >= ours.iterations, "{ldl:?}");
}

#[test]
fn a_small_lbmpc_instance_ends_with_the_same_status_as_with_mumps() {
    // Random learned parameters make this instance infeasible: both solvers must say so
    // (the point where each stops is not unique, so only the status is compared).
    let instance = learned_instance(4);
    let mumps = solve(&instance, LinearSolver::Mumps);
    let ours = solve(&instance, LinearSolver::RustLdl);
    assert_eq!(mumps.status, SolveStatus::Infeasible);
    assert_eq!(ours.status, mumps.status);
}
