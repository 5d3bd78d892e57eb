//! HS071: the known solution, both derivative checkers, warm start.
mod common;

use common::{Hs071, HS071_F, HS071_X};
use lbmpc::nlp::{
    check_derivatives, ipopt_derivative_test, FdSettings, IpoptDerivativeTest, IpoptOptions,
    IpoptSolver, SolveStatus, StartPoint,
};

/// An interior point away from the optimum, with multipliers of both signs.
const X_CHECK: [f64; 4] = [1.5, 4.0, 3.5, 1.5];
const LAMBDA_CHECK: [f64; 2] = [0.3, -0.2];

#[test]
fn hs071_reaches_the_known_solution() {
    let mut solver = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let sol = solver.solve().expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved);
    assert_eq!(sol.ipopt_code, 0);
    assert!(
        (sol.objective - HS071_F).abs() < 1e-6,
        "f = {}",
        sol.objective
    );
    for (x, x_ref) in sol.x.iter().zip(HS071_X) {
        assert!((x - x_ref).abs() < 1e-6, "x = {:?}", sol.x);
    }
    // g(x) is returned and feasible; multipliers have Ipopt's signs at this optimum.
    assert!(sol.g[0] >= 25.0 - 1e-6 && (sol.g[1] - 40.0).abs() < 1e-6);
    assert!(
        sol.lambda[0] < 0.0,
        "active ≥ constraint has λ ≤ 0: {:?}",
        sol.lambda
    );
    assert!(
        sol.z_lower[0] > 0.1,
        "x1 at its lower bound: {:?}",
        sol.z_lower
    );
    assert!(sol.iterations > 0 && sol.iterations < 20);
    assert_eq!(
        sol.last_iteration.map(|it| it.iteration),
        Some(sol.iterations)
    );
    assert!(sol.eval_failures.is_empty());
}

#[test]
fn hs071_derivatives_pass_the_fd_checker() {
    let mut p = Hs071::default();
    let r = check_derivatives(&mut p, &X_CHECK, 0.7, &LAMBDA_CHECK, &FdSettings::default())
        .expect("check");
    assert!(r.gradient.ok(1e-6) && r.jacobian.ok(1e-6), "{r}");
    assert!(r.hessian.ok(1e-4), "{r}");
    assert_eq!(r.hessian.compared, 10);
    assert_eq!(r.jacobian.compared, 8);
}

#[test]
fn hs071_derivatives_pass_ipopt_second_order_test() {
    let mut p = Hs071::default();
    let r = ipopt_derivative_test(
        &mut p,
        &X_CHECK,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .expect("derivative test");
    assert_eq!(r.errors, 0, "{r:?}");
    assert!(r.flagged.is_empty());
    assert!(r.summary.starts_with("No errors"));
}

#[test]
fn a_wrong_hessian_entry_is_caught_by_both_checkers() {
    let mut p = Hs071 {
        wrong_hessian: true,
        ..Default::default()
    };
    let r = check_derivatives(&mut p, &X_CHECK, 0.7, &LAMBDA_CHECK, &FdSettings::default())
        .expect("check");
    assert!(r.gradient.ok(1e-6) && r.jacobian.ok(1e-6), "{r}");
    assert!(!r.hessian.ok(1e-4), "{r}");
    assert_eq!(r.hessian.max_rel_at, (2, 1));
    assert!((r.hessian.max_abs - 0.7).abs() < 1e-6, "{r}");

    let r = ipopt_derivative_test(
        &mut p,
        &X_CHECK,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .expect("derivative test");
    assert!(r.errors >= 1, "{r:?}");
    assert_eq!(r.flagged.len(), r.errors);
    assert!(
        r.flagged.iter().all(|l| l.contains("obj_hess")),
        "{:?}",
        r.flagged
    );
    assert!(
        r.flagged.iter().any(|l| l.contains("[    2,    1]")),
        "{:?}",
        r.flagged
    );
}

#[test]
fn a_hessian_entry_missing_from_the_pattern_is_an_error() {
    // Drop (3, 0) from the pattern: the FD Hessian has a nonzero there.
    struct Dropped(Hs071);
    impl lbmpc::nlp::Nlp for Dropped {
        fn dims(&self) -> lbmpc::nlp::NlpDims {
            self.0.dims()
        }
        fn bounds(&self) -> lbmpc::nlp::Bounds {
            self.0.bounds()
        }
        fn initial_point(&self) -> Vec<f64> {
            self.0.initial_point()
        }
        fn objective(&mut self, x: &[f64], n: bool) -> lbmpc::nlp::EvalResult<f64> {
            self.0.objective(x, n)
        }
        fn gradient(&mut self, x: &[f64], n: bool, g: &mut [f64]) -> lbmpc::nlp::EvalResult {
            self.0.gradient(x, n, g)
        }
        fn constraints(&mut self, x: &[f64], n: bool, g: &mut [f64]) -> lbmpc::nlp::EvalResult {
            self.0.constraints(x, n, g)
        }
        fn jacobian_sparsity(&self) -> lbmpc::nlp::Sparsity {
            self.0.jacobian_sparsity()
        }
        fn jacobian_values(&mut self, x: &[f64], n: bool, v: &mut [f64]) -> lbmpc::nlp::EvalResult {
            self.0.jacobian_values(x, n, v)
        }
        fn hessian_sparsity(&self) -> lbmpc::nlp::Sparsity {
            let mut s = self.0.hessian_sparsity();
            s.rows.remove(6);
            s.cols.remove(6);
            s
        }
        fn hessian_values(
            &mut self,
            x: &[f64],
            n: bool,
            sf: f64,
            l: &[f64],
            v: &mut [f64],
        ) -> lbmpc::nlp::EvalResult {
            let mut full = [0.0; 10];
            self.0.hessian_values(x, n, sf, l, &mut full)?;
            v[..6].copy_from_slice(&full[..6]);
            v[6..].copy_from_slice(&full[7..]);
            Ok(())
        }
    }
    let mut p = Dropped(Hs071::default());
    let r = check_derivatives(&mut p, &X_CHECK, 1.0, &LAMBDA_CHECK, &FdSettings::default())
        .expect("check");
    assert_eq!(r.hessian.missing, vec![(3, 0)], "{r}");
    assert!(!r.hessian.ok(1e-4));
}

#[test]
fn warm_start_from_a_perturbed_problem_needs_fewer_iterations() {
    let mut base = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let first = base.solve().expect("base solve");
    assert!(first.status.is_success());

    let perturbed = Hs071 {
        sum_sq: 40.5,
        ..Default::default()
    };
    let mut solver = IpoptSolver::new(perturbed, IpoptOptions::new());
    let cold = solver.solve().expect("cold");
    let warm = solver
        .solve_from(&StartPoint::Warm(first.warm_start()))
        .expect("warm");
    assert!(
        cold.status.is_success() && warm.status.is_success(),
        "{:?} {:?}",
        cold.status,
        warm.status
    );
    assert!((cold.objective - warm.objective).abs() < 1e-6);
    assert!(
        warm.iterations < cold.iterations,
        "warm {} vs cold {} iterations",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn a_primal_only_start_is_not_a_warm_start() {
    // warm_start_init_point without multipliers makes Ipopt 3.11 return -100; a primal
    // start must solve normally.
    let mut solver = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let sol = solver
        .solve_from(&StartPoint::Primal(HS071_X.to_vec()))
        .expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved, "code {}", sol.ipopt_code);
    assert!((sol.objective - HS071_F).abs() < 1e-6);
}
