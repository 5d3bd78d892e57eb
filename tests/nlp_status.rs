//! Every way a solve can end badly comes back as a status or an error, never an abort.
mod common;

use std::time::{Duration, Instant};

use common::{Fault, Faulty, Hs071, Infeasible};
use lbmpc::nlp::{
    validate_options, Callback, IpoptOptions, IpoptSolver, IterationInfo, Limit, Matrix,
    SolveControl, SolveError, SolveStatus, SparsityError, StartPoint, WarmStart,
};

fn faulty(fault: Fault) -> IpoptSolver<Faulty<Hs071>> {
    IpoptSolver::new(
        Faulty {
            inner: Hs071::default(),
            fault,
        },
        IpoptOptions::new(),
    )
}

#[test]
fn an_infeasible_problem_is_reported_infeasible() {
    let sol = IpoptSolver::new(Infeasible, IpoptOptions::new())
        .solve()
        .expect("solve");
    assert_eq!(
        sol.status,
        SolveStatus::Infeasible,
        "code {}",
        sol.ipopt_code
    );
    assert_eq!(sol.ipopt_code, 2);
}

#[test]
fn the_iteration_limit_is_a_limit() {
    let mut s = IpoptSolver::new(Hs071::default(), IpoptOptions::new().max_iter(3));
    let sol = s.solve().expect("solve");
    assert_eq!(sol.status, SolveStatus::LimitReached(Limit::Iterations));
    assert_eq!(sol.ipopt_code, -1);
    assert_eq!(sol.iterations, 3);
}

#[test]
fn a_deadline_stops_the_solve_with_its_own_status() {
    let mut s = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    // Each iteration takes at least 20 ms, the deadline is 50 ms away.
    let mut slow = |_: &IterationInfo| {
        std::thread::sleep(Duration::from_millis(20));
        true
    };
    let t0 = Instant::now();
    let control = SolveControl::new()
        .time_limit(Duration::from_millis(50))
        .on_iteration(&mut slow);
    let sol = s.solve_with(&StartPoint::Cold, control).expect("solve");
    assert_eq!(sol.status, SolveStatus::LimitReached(Limit::Deadline));
    assert_eq!(sol.ipopt_code, 5);
    // The deadline counts from `time_limit` (lock waits and scheduling delays on a loaded
    // machine eat into it), so only the upper bound is firm: HS071 needs 8 iterations.
    assert!(sol.iterations <= 4, "{} iterations", sol.iterations);
    assert!(t0.elapsed() < Duration::from_millis(2000));

    // A deadline already past stops at the starting point.
    let control = SolveControl::new().deadline(Instant::now());
    let sol = s.solve_with(&StartPoint::Cold, control).expect("solve");
    assert_eq!(sol.status, SolveStatus::LimitReached(Limit::Deadline));
    assert_eq!(sol.iterations, 0);
}

#[test]
fn the_intermediate_callback_can_stop_the_solve() {
    let mut s = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let mut seen = Vec::new();
    let mut stop_at_2 = |it: &IterationInfo| {
        seen.push(it.iteration);
        it.iteration < 2
    };
    let sol = s
        .solve_with(
            &StartPoint::Cold,
            SolveControl::new().on_iteration(&mut stop_at_2),
        )
        .expect("solve");
    assert_eq!(sol.status, SolveStatus::UserStop);
    assert_eq!(sol.iterations, 2);
    assert_eq!(seen, vec![0, 1, 2]);
    // A far deadline does not turn a user stop into a deadline stop.
    let mut stop = |_: &IterationInfo| false;
    let control = SolveControl::new()
        .time_limit(Duration::from_secs(60))
        .on_iteration(&mut stop);
    let sol = s.solve_with(&StartPoint::Cold, control).expect("solve");
    assert_eq!(sol.status, SolveStatus::UserStop);
}

#[test]
fn a_nan_objective_is_an_evaluation_failure() {
    let sol = faulty(Fault::NanObjective)
        .solve()
        .expect("solve returns a status");
    assert!(!sol.status.is_success());
    assert_eq!(
        sol.status,
        SolveStatus::EvaluationError,
        "code {}",
        sol.ipopt_code
    );
    assert!(sol.eval_failure_count >= 1);
    let first = &sol.eval_failures[0];
    assert_eq!(first.callback, Callback::Objective);
    assert!(first.message.contains("NaN"), "{first}");
}

#[test]
fn a_failed_trial_point_is_backtracked_and_recorded() {
    let sol = faulty(Fault::ObjectiveFailsFarFromStart)
        .solve()
        .expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!((sol.objective - common::HS071_F).abs() < 1e-6);
    assert!(sol.eval_failure_count >= 1);
    let first = &sol.eval_failures[0];
    assert_eq!(
        (first.callback, first.iteration),
        (Callback::Objective, Some(0))
    );
    assert!(first.message.contains("out of range"), "{first}");
}

#[test]
fn an_err_from_the_gradient_is_recorded_with_its_message() {
    let sol = faulty(Fault::GradientError)
        .solve()
        .expect("solve returns a status");
    assert!(!sol.status.is_success(), "{:?}", sol.status);
    let first = &sol.eval_failures[0];
    assert_eq!(first.callback, Callback::Gradient);
    assert_eq!(first.message, "gradient: model data missing");
}

#[test]
fn a_panic_in_a_callback_comes_back_as_an_error() {
    let mut s = faulty(Fault::HessianPanics);
    let err = s.solve().expect_err("panic must be an error");
    assert_eq!(
        err,
        SolveError::Panic {
            callback: Callback::Hessian,
            message: "hessian: deliberate test panic".into()
        }
    );
    // The process and Ipopt are fine afterwards.
    let sol = IpoptSolver::new(Hs071::default(), IpoptOptions::new())
        .solve()
        .expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved);
}

#[test]
fn a_panic_in_the_intermediate_callback_comes_back_as_an_error() {
    let mut s = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let mut boom = |it: &IterationInfo| {
        assert!(
            it.iteration < 1,
            "deliberate panic at iteration {}",
            it.iteration
        );
        true
    };
    let err = s
        .solve_with(
            &StartPoint::Cold,
            SolveControl::new().on_iteration(&mut boom),
        )
        .expect_err("panic must be an error");
    match err {
        SolveError::Panic {
            callback: Callback::Intermediate,
            message,
        } => {
            assert!(message.contains("iteration 1"), "{message}")
        }
        e => panic!("unexpected {e:?}"),
    }
}

#[test]
fn an_unknown_option_name_is_an_error_naming_it() {
    let opts = IpoptOptions::new().num_option("no_such_option", 1.0);
    let err = IpoptSolver::new(Hs071::default(), opts.clone())
        .solve()
        .expect_err("unknown");
    assert!(
        matches!(&err, SolveError::Option { name, .. } if name == "no_such_option"),
        "{err}"
    );
    assert_eq!(validate_options(&opts), Err(err));
}

#[test]
fn a_wrong_option_type_or_value_is_an_error() {
    let opts = IpoptOptions::new().int_option("tol", 1);
    let err = validate_options(&opts).expect_err("tol is a real option");
    assert!(
        matches!(&err, SolveError::Option { name, .. } if name == "tol"),
        "{err}"
    );
    let opts = IpoptOptions::new().str_option("mu_strategy", "sideways");
    assert!(
        matches!(validate_options(&opts), Err(SolveError::Option { name, .. }) if name == "mu_strategy")
    );
    let opts = IpoptOptions::new().tol(-1.0);
    assert!(
        matches!(validate_options(&opts), Err(SolveError::Option { name, .. }) if name == "tol")
    );
    assert_eq!(
        validate_options(&IpoptOptions::new().tol(1e-10).max_iter(50)),
        Ok(())
    );
}

#[test]
fn the_warm_start_switch_belongs_to_the_solver() {
    let opts = IpoptOptions::new().str_option("warm_start_init_point", "yes");
    let err = IpoptSolver::new(Hs071::default(), opts)
        .solve()
        .expect_err("reserved");
    assert!(matches!(err, SolveError::ReservedOption { .. }), "{err}");
}

#[test]
fn bad_sparsity_patterns_are_rejected_before_solving() {
    let err = faulty(Fault::DuplicateJacobianEntry)
        .solve()
        .expect_err("duplicate");
    assert_eq!(
        err,
        SolveError::Sparsity(SparsityError::Duplicate {
            matrix: Matrix::Jacobian,
            first: 0,
            second: 8,
            row: 0,
            col: 0
        })
    );
    let err = faulty(Fault::UpperTriangleHessian)
        .solve()
        .expect_err("upper");
    assert_eq!(
        err,
        SolveError::Sparsity(SparsityError::UpperTriangle {
            entry: 10,
            row: 0,
            col: 1
        })
    );
    let err = faulty(Fault::JacobianColumnOutOfRange)
        .solve()
        .expect_err("range");
    assert!(
        matches!(
            err,
            SolveError::Sparsity(SparsityError::OutOfRange {
                entry: 8,
                row: 0,
                col: 4,
                ..
            })
        ),
        "{err}"
    );
}

#[test]
fn wrong_start_vectors_are_rejected() {
    let mut s = IpoptSolver::new(Hs071::default(), IpoptOptions::new());
    let err = s
        .solve_from(&StartPoint::Primal(vec![1.0; 3]))
        .expect_err("length");
    assert_eq!(
        err,
        SolveError::Dimension {
            what: "start x",
            expected: 4,
            found: 3
        }
    );
    let err = s
        .solve_from(&StartPoint::Primal(vec![1.0, f64::NAN, 1.0, 1.0]))
        .expect_err("nan");
    assert!(
        matches!(err, SolveError::NonFiniteStart { index: 1, .. }),
        "{err}"
    );
    let warm = WarmStart {
        x: vec![1.0; 4],
        lambda: vec![0.0; 1],
        z_lower: vec![0.0; 4],
        z_upper: vec![0.0; 4],
    };
    let err = s
        .solve_from(&StartPoint::Warm(warm))
        .expect_err("lambda length");
    assert_eq!(
        err,
        SolveError::Dimension {
            what: "warm start lambda",
            expected: 2,
            found: 1
        }
    );
}

#[test]
fn the_solver_is_send_when_the_problem_is_and_can_borrow_or_box_it() {
    fn assert_send<T: Send>() {}
    assert_send::<IpoptSolver<Hs071>>();
    assert_send::<IpoptSolver<&mut Hs071>>();
    assert_send::<IpoptSolver<Box<dyn lbmpc::nlp::Nlp + Send>>>();

    let mut problem = Hs071::default();
    let sol = IpoptSolver::new(&mut problem, IpoptOptions::new())
        .solve()
        .expect("borrowed");
    assert_eq!(sol.status, SolveStatus::Solved);
    let boxed: Box<dyn lbmpc::nlp::Nlp + Send> = Box::new(problem);
    let handle = std::thread::spawn(move || IpoptSolver::new(boxed, IpoptOptions::new()).solve());
    let sol = handle.join().expect("thread").expect("boxed");
    assert_eq!(sol.status, SolveStatus::Solved);
}
