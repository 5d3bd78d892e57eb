//! This crate's LDLᵀ as Ipopt's linear solver (`LinearSolver::RustLdl`, Ipopt's MA27 slot)
//! against MUMPS on small problems: same solution, iterations and status.
mod common;

use common::{Hs071, HS071_F, HS071_X};
use lbmpc::nlp::{IpoptOptions, IpoptSolver, LinearSolver, SolveStatus};

fn options(ls: LinearSolver) -> IpoptOptions {
    IpoptOptions::new().linear_solver(ls)
}

#[test]
fn hs071_matches_mumps_iterate_for_iterate() {
    let mumps = IpoptSolver::new(Hs071::default(), options(LinearSolver::Mumps))
        .solve()
        .expect("mumps solve");
    let ours = IpoptSolver::new(Hs071::default(), options(LinearSolver::RustLdl))
        .solve()
        .expect("rust-ldl solve");
    assert_eq!(ours.status, SolveStatus::Solved);
    assert_eq!(ours.status, mumps.status);
    assert_eq!(ours.iterations, mumps.iterations);
    assert!(
        (ours.objective - HS071_F).abs() < 1e-6,
        "{}",
        ours.objective
    );
    for ((x, y), x_ref) in ours.x.iter().zip(&mumps.x).zip(HS071_X) {
        assert!((x - y).abs() < 1e-9, "{:?} vs {:?}", ours.x, mumps.x);
        assert!((x - x_ref).abs() < 1e-6);
    }
    for (l, m) in ours.lambda.iter().zip(&mumps.lambda) {
        assert!((l - m).abs() < 1e-8 * (1.0 + m.abs()), "{:?}", ours.lambda);
    }
    // The stats say which solver did the work, and ours did some.
    assert_eq!(mumps.stats.linear_solver, Some(LinearSolver::Mumps));
    assert_eq!(mumps.stats.ldl.factorizations, 0);
    let s = ours.stats;
    assert_eq!(s.linear_solver, Some(LinearSolver::RustLdl));
    assert_eq!(s.ldl.analyses, 1, "{s:?}");
    assert!(s.ldl.factorizations >= ours.iterations, "{s:?}");
    assert!(s.ldl.solves >= s.ldl.factorizations, "{s:?}");
    // The KKT system: 4 variables, 2 constraints and the slack of the inequality.
    assert_eq!(s.ldl.max_dim, 4 + 2 + 1, "{s:?}");
    assert!(s.ldl.max_backward_error < 1e-14, "{s:?}");
    assert!(lbmpc::nlp::ma27_available());
}
