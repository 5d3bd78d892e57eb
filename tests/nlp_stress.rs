//! Two threads solving small problems at once must not crash Debian's Ipopt/MUMPS.
mod common;

use common::{Hs071, HS071_F};
use lbmpc::nlp::{IpoptOptions, IpoptSolver};

#[test]
fn two_threads_times_200_solves_do_not_crash() {
    let handles: Vec<_> = (0..2)
        .map(|t| {
            std::thread::spawn(move || {
                let mut solved = 0;
                for k in 0..200 {
                    // Vary the problem so that the solves are not all identical.
                    let sum_sq = 40.0 + 0.001 * (k % 7) as f64 + 0.01 * t as f64;
                    let p = Hs071 {
                        sum_sq,
                        ..Default::default()
                    };
                    let mut solver = IpoptSolver::new(p, IpoptOptions::new());
                    let sol = solver.solve().expect("solve");
                    assert!(
                        sol.status.is_success(),
                        "thread {t} solve {k}: {:?}",
                        sol.status
                    );
                    assert!((sol.objective - HS071_F).abs() < 0.5);
                    solved += 1;
                }
                solved
            })
        })
        .collect();
    let total: usize = handles.into_iter().map(|h| h.join().expect("thread")).sum();
    assert_eq!(total, 400);
}
