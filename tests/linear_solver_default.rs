//! The process-wide default linear solver (`LinearSolver::default_for_process`): ours
//! unless a command line sets another, used by every solve whose options name none,
//! with its companion options, and recorded in the provenance of reports. One test, so
//! that changing the process default cannot race another test of this binary.
mod common;

use common::{Hs071, HS071_F};
use lbmpc::nlp::{IpoptOptions, IpoptSolver, LinearSolver, SolveStatus};
use lbmpc::Provenance;

fn solve_unset() -> lbmpc::nlp::Solution {
    let s = IpoptSolver::new(Hs071::default(), IpoptOptions::new())
        .solve()
        .expect("solve");
    assert_eq!(s.status, SolveStatus::Solved);
    assert!((s.objective - HS071_F).abs() < 1e-6, "{}", s.objective);
    s
}

#[test]
fn solves_that_name_no_linear_solver_use_the_process_default() {
    assert_eq!(LinearSolver::default_for_process(), LinearSolver::RustLdl);
    assert_eq!(Provenance::current().linear_solver, "rust-ldl");
    let ours = solve_unset();
    assert_eq!(ours.stats.linear_solver, Some(LinearSolver::RustLdl));
    assert!(
        ours.stats.ldl.factorizations >= ours.iterations,
        "{:?}",
        ours.stats
    );

    LinearSolver::Mumps.set_default();
    assert_eq!(Provenance::current().linear_solver, "mumps");
    let mumps = solve_unset();
    assert_eq!(mumps.stats.linear_solver, Some(LinearSolver::Mumps));
    assert_eq!(mumps.stats.ldl.factorizations, 0);
    assert_eq!(mumps.iterations, ours.iterations);

    // Options that name a solver are not affected by the default.
    let named = IpoptSolver::new(
        Hs071::default(),
        IpoptOptions::new().linear_solver(LinearSolver::RustLdl),
    )
    .solve()
    .expect("solve");
    assert_eq!(named.stats.linear_solver, Some(LinearSolver::RustLdl));

    // An explicit companion option wins over the solver's own: with
    // `perturb_always_cd no` the solve still succeeds.
    LinearSolver::RustLdl.set_default();
    let explicit = IpoptSolver::new(
        Hs071::default(),
        IpoptOptions::new().with("perturb_always_cd", "no"),
    )
    .solve()
    .expect("solve");
    assert_eq!(explicit.status, SolveStatus::Solved);
    assert_eq!(explicit.stats.linear_solver, Some(LinearSolver::RustLdl));
}
