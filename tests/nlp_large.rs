//! A sparse problem of 10,002 variables with an analytic optimum: the hanging chain.
mod common;

use common::HangingChain;
use lbmpc::nlp::{
    check_derivatives, ipopt_derivative_test, FdSettings, IpoptDerivativeTest, IpoptOptions,
    IpoptSolver, Nlp, SolveStatus,
};

#[test]
fn hanging_chain_derivatives_pass_both_checkers() {
    // Ipopt's second-order test grows roughly with n³ (9.6 s at n = 402), so it gets a
    // smaller chain than the column-wise FD checker.
    for (intervals, ipopt_too) in [(1000, false), (40, true)] {
        let mut chain = HangingChain::new(intervals, 0.5);
        let x = perturbed_start(&chain);
        let m = chain.dims().n_cons;
        let lambda: Vec<f64> = (0..m).map(|i| 0.3 + 0.1 * (i as f64).cos()).collect();
        let r =
            check_derivatives(&mut chain, &x, 0.8, &lambda, &FdSettings::default()).expect("check");
        assert!(r.ok(1e-6, 1e-4), "{r}");
        if ipopt_too {
            let test = IpoptDerivativeTest::default();
            let r = ipopt_derivative_test(&mut chain, &x, &IpoptOptions::new(), &test)
                .expect("derivative test");
            assert_eq!(r.errors, 0, "{:?}", r.flagged);
        }
    }
}

/// The initial guess moved off its symmetry, so that no derivative vanishes by accident.
fn perturbed_start(chain: &HangingChain) -> Vec<f64> {
    let mut x = chain.initial_point();
    for (k, v) in x.iter_mut().enumerate() {
        *v += 0.01 * (k as f64 * 0.37).sin();
    }
    x
}

#[test]
fn a_10002_variable_hanging_chain_solves_to_the_catenary() {
    let chain = HangingChain::new(5000, 0.5);
    assert_eq!(chain.dims().n_vars, 10_002);
    let mut solver = IpoptSolver::new(chain, IpoptOptions::new().tol(1e-10));
    let sol = solver.solve().expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved);
    let chain = solver.problem();
    // Trapezoid discretisation error is O(h²) = O(4e-8).
    let energy_err = (sol.objective - chain.exact_energy()).abs();
    assert!(
        energy_err < 1e-6,
        "energy {} vs {}",
        sol.objective,
        chain.exact_energy()
    );
    let n1 = chain.intervals + 1;
    let worst = (0..n1)
        .map(|k| (sol.x[2 * k] - chain.exact_x(k as f64 / chain.intervals as f64)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "max |x - catenary| = {worst:e}");
    // The slope variables match the catenary's derivative too.
    let k_quarter = chain.intervals / 4;
    let slope = ((0.25 - 0.5) / chain.c).sinh();
    assert!((sol.x[2 * k_quarter + 1] - slope).abs() < 1e-5);
    assert!(sol.iterations < 30, "{} iterations", sol.iterations);
    eprintln!(
        "hanging chain n = 10002: {} iterations, IpoptSolve wall time {:.1} ms",
        sol.iterations,
        sol.solve_time.as_secs_f64() * 1e3
    );
}
