//! The Rust LDLᵀ keeps the analyses of the last few KKT patterns across solves
//! (`lbmpc::nlp::ldl::ma27::CACHED_PATTERNS`): a second solve of the same NLP reuses its
//! analysis and takes the same iterates; once more distinct patterns than the cache holds
//! have been solved, the first is analysed afresh, with the same result again. One test
//! in its own binary, so that no other solve runs between the ones it counts.
mod common;

use common::HangingChain;
use lbmpc::nlp::ldl::ma27::CACHED_PATTERNS;
use lbmpc::nlp::{IpoptOptions, IpoptSolver, LinearSolver, Solution, SolveStatus};

fn solve(intervals: usize) -> Solution {
    let options = IpoptOptions::new().linear_solver(LinearSolver::RustLdl);
    let sol = IpoptSolver::new(HangingChain::new(intervals, 0.5), options)
        .solve()
        .expect("solve");
    assert_eq!(sol.status, SolveStatus::Solved, "{intervals} intervals");
    sol
}

#[test]
fn the_same_pattern_is_analysed_once_and_solves_identically() {
    let first = solve(200);
    assert_eq!(first.stats.ldl.analyses, 1, "{:?}", first.stats.ldl);
    assert_eq!(
        first.stats.ldl.reused_analyses, 0,
        "a fresh process has none kept"
    );

    let again = solve(200);
    assert_eq!(again.stats.ldl.analyses, 1);
    assert_eq!(again.stats.ldl.reused_analyses, 1, "{:?}", again.stats.ldl);
    assert_eq!(again.iterations, first.iterations);
    assert_eq!(
        again.x, first.x,
        "the same analysis gives the same iterates"
    );

    // As many other patterns as the cache holds push the first one out.
    for k in 1..=CACHED_PATTERNS {
        let other = solve(200 + k);
        assert_eq!(other.stats.ldl.reused_analyses, 0, "{} intervals", 200 + k);
    }
    let evicted = solve(200);
    assert_eq!(
        evicted.stats.ldl.reused_analyses, 0,
        "evicted, analysed again"
    );
    assert_eq!(evicted.x, first.x);
}
