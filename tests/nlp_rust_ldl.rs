//! This crate's LDLᵀ as Ipopt's linear solver (`LinearSolver::RustLdl`, Ipopt's MA27 slot)
//! against MUMPS on small problems: same solution, iterations and status, also on
//! degenerate problems (dependent constraints, a singular Hessian, an infeasible one that
//! goes through the restoration phase), and from several threads at once.
mod common;

use common::{HangingChain, Hs071, Infeasible, HS071_F, HS071_X};
use lbmpc::nlp::{
    Bounds, EvalResult, IpoptOptions, IpoptSolver, LinearSolver, Nlp, NlpDims, Solution,
    SolveStatus, Sparsity,
};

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

/// min ½ Σ q_i x_i² + Σ c_i x_i subject to A x = b, x free: a QP whose KKT matrix is
/// [diag(q) Aᵀ; A 0], singular when A has dependent rows or q vanishes on null(A).
#[derive(Debug, Clone)]
struct Qp {
    q: Vec<f64>,
    c: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
}

impl Nlp for Qp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: self.q.len(),
            n_cons: self.b.len(),
        }
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: vec![f64::NEG_INFINITY; self.q.len()],
            x_upper: vec![f64::INFINITY; self.q.len()],
            g_lower: self.b.clone(),
            g_upper: self.b.clone(),
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        (0..self.q.len()).map(|i| 0.3 + 0.1 * i as f64).collect()
    }
    fn objective(&mut self, x: &[f64], _: bool) -> EvalResult<f64> {
        Ok(x.iter()
            .zip(&self.q)
            .zip(&self.c)
            .map(|((x, q), c)| 0.5 * q * x * x + c * x)
            .sum())
    }
    fn gradient(&mut self, x: &[f64], _: bool, g: &mut [f64]) -> EvalResult {
        for (i, g) in g.iter_mut().enumerate() {
            *g = self.q[i] * x[i] + self.c[i];
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _: bool, g: &mut [f64]) -> EvalResult {
        for (g, row) in g.iter_mut().zip(&self.a) {
            *g = row.iter().zip(x).map(|(a, x)| a * x).sum();
        }
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::default();
        for (i, row) in self.a.iter().enumerate() {
            for j in 0..row.len() {
                s.push(i, j);
            }
        }
        s
    }
    fn jacobian_values(&mut self, _: &[f64], _: bool, v: &mut [f64]) -> EvalResult {
        for (v, a) in v.iter_mut().zip(self.a.iter().flatten()) {
            *v = *a;
        }
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::default();
        for i in 0..self.q.len() {
            s.push(i, i);
        }
        s
    }
    fn hessian_values(
        &mut self,
        _: &[f64],
        _: bool,
        obj_factor: f64,
        _: &[f64],
        v: &mut [f64],
    ) -> EvalResult {
        for (v, q) in v.iter_mut().zip(&self.q) {
            *v = obj_factor * q;
        }
        Ok(())
    }
}

/// Solves `problem` with MUMPS and with this crate's LDLᵀ.
fn both<P: Nlp + Clone>(problem: P) -> (Solution, Solution) {
    let solve = |ls| {
        IpoptSolver::new(problem.clone(), options(ls))
            .solve()
            .unwrap_or_else(|e| panic!("{ls}: {e}"))
    };
    (solve(LinearSolver::Mumps), solve(LinearSolver::RustLdl))
}

#[test]
fn dependent_equality_constraints_solve_as_with_mumps() {
    // Row 2 is twice row 1 (consistent): the Jacobian has rank 2 of 3, so the KKT matrix
    // is singular and Ipopt must perturb its constraint block.
    let qp = Qp {
        q: vec![1.0, 1.0, 1.0],
        c: vec![0.0, 0.0, 0.0],
        a: vec![
            vec![1.0, 1.0, 0.0],
            vec![2.0, 2.0, 0.0],
            vec![0.0, 1.0, 1.0],
        ],
        b: vec![1.0, 2.0, 1.0],
    };
    let (mumps, ours) = both(qp);
    assert_eq!(mumps.status, SolveStatus::Solved, "{mumps:?}");
    assert_eq!(ours.status, mumps.status);
    // The unique minimiser: x = (1/3, 2/3, 1/3).
    for (x, want) in ours.x.iter().zip([1.0 / 3.0, 2.0 / 3.0, 1.0 / 3.0]) {
        assert!((x - want).abs() < 1e-7, "{:?}", ours.x);
    }
    assert!((ours.objective - mumps.objective).abs() < 1e-9);
    assert!(ours.stats.ldl.singular >= 1, "{:?}", ours.stats.ldl);
}

#[test]
fn a_singular_hessian_block_solves_as_with_mumps() {
    // x1 and x2 appear only in the constraint: the Hessian vanishes on the direction
    // x1 − x2, which the constraint leaves free, so Ipopt needs its inertia correction.
    let qp = Qp {
        q: vec![0.0, 0.0, 2.0],
        c: vec![0.0, 0.0, 1.0],
        a: vec![vec![1.0, 1.0, 1.0]],
        b: vec![1.0],
    };
    let (mumps, ours) = both(qp);
    assert_eq!(mumps.status, SolveStatus::Solved, "{mumps:?}");
    assert_eq!(ours.status, mumps.status);
    // The minimiser has x3 = −1/2 and x1 + x2 = 3/2; objective −1/4.
    assert!((ours.x[2] + 0.5).abs() < 1e-7, "{:?}", ours.x);
    assert!((ours.x[0] + ours.x[1] - 1.5).abs() < 1e-7, "{:?}", ours.x);
    assert!((ours.objective + 0.25).abs() < 1e-9);
    assert!((ours.objective - mumps.objective).abs() < 1e-9);
}

#[test]
fn an_infeasible_problem_ends_as_with_mumps_through_the_restoration_phase() {
    let (mumps, ours) = (
        IpoptSolver::new(Infeasible, options(LinearSolver::Mumps))
            .solve()
            .expect("mumps"),
        IpoptSolver::new(Infeasible, options(LinearSolver::RustLdl))
            .solve()
            .expect("rust-ldl"),
    );
    assert_eq!(mumps.status, SolveStatus::Infeasible);
    assert_eq!(ours.status, mumps.status);
    let restoration = |s: &Solution| s.last_iteration.is_some_and(|it| it.restoration);
    assert_eq!(restoration(&ours), restoration(&mumps));
    assert!(ours.stats.ldl.factorizations > 0);
}

#[test]
fn a_larger_nonlinear_problem_matches_mumps() {
    // 200 intervals: a KKT matrix of 601 rows with a zero constraint block.
    let chain = HangingChain::new(200, 0.5);
    let (mumps, ours) = both(chain.clone());
    assert_eq!(mumps.status, SolveStatus::Solved);
    assert_eq!(ours.status, mumps.status);
    assert_eq!(ours.iterations, mumps.iterations);
    let rel = (ours.objective - mumps.objective).abs() / mumps.objective.abs();
    assert!(rel < 1e-8, "{} vs {}", ours.objective, mumps.objective);
    assert!((ours.objective - chain.exact_energy()).abs() < 1e-4);
    let l = ours.stats.ldl;
    assert!(l.max_dim > 600, "{l:?}");
    assert!(l.max_backward_error < 1e-12, "{l:?}");
}

#[test]
fn solves_from_several_threads_at_once_all_succeed() {
    // Both solvers, interleaved from four threads: every solve takes the process-wide
    // lock, so each MA27 session sees only its own calls.
    let reference = IpoptSolver::new(Hs071::default(), options(LinearSolver::RustLdl))
        .solve()
        .expect("reference");
    let handles: Vec<_> = (0..4)
        .map(|t| {
            std::thread::spawn(move || {
                (0..3)
                    .map(|k| {
                        let ls = if (t + k) % 2 == 0 {
                            LinearSolver::RustLdl
                        } else {
                            LinearSolver::Mumps
                        };
                        let sol = IpoptSolver::new(Hs071::default(), options(ls))
                            .solve()
                            .expect("solve");
                        (ls, sol)
                    })
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    let mut ours = 0;
    for h in handles {
        for (ls, sol) in h.join().expect("no panic") {
            assert_eq!(sol.status, SolveStatus::Solved, "{ls}");
            assert_eq!(sol.iterations, reference.iterations, "{ls}");
            for (x, y) in sol.x.iter().zip(&reference.x) {
                assert!((x - y).abs() < 1e-9, "{ls}");
            }
            assert_eq!(sol.stats.linear_solver, Some(ls));
            if ls == LinearSolver::RustLdl {
                ours += 1;
                // Each session counts only its own solve's calls.
                assert_eq!(sol.stats.ldl.analyses, 1);
                assert_eq!(
                    sol.stats.ldl.factorizations,
                    reference.stats.ldl.factorizations
                );
            } else {
                assert_eq!(sol.stats.ldl.factorizations, 0);
            }
        }
    }
    assert_eq!(ours, 6);
}
