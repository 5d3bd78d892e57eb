//! Solves Hock-Schittkowski problem 71 with the safe Ipopt layer and prints the result.
//!
//! Run with `cargo run --release --example hs071` (no arguments; any argument is an error,
//! exit code 2).

#[path = "../tests/common/mod.rs"]
mod common;

use std::process::ExitCode;

use clap::Parser;

use lbmpc::nlp::{IpoptOptions, IpoptSolver, SolveError};

/// Solves Hock-Schittkowski problem 71 with the safe Ipopt layer (takes no arguments).
#[derive(Debug, Parser)]
#[command(about)]
struct Args {}

fn main() -> ExitCode {
    // Any argument is a usage error (exit 2).
    Args::parse();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), SolveError> {
    let mut solver = IpoptSolver::new(common::Hs071::default(), IpoptOptions::new());
    let sol = solver.solve()?;
    let prov = lbmpc::Provenance::current();
    println!(
        "HS071 with Ipopt {} (lbmpc {}, commit {})",
        prov.ipopt_version, prov.crate_version, prov.git_commit
    );
    println!(
        "status      : {} (Ipopt code {})",
        sol.status, sol.ipopt_code
    );
    println!("iterations  : {}", sol.iterations);
    println!("solve time  : {:.3} ms", sol.solve_time.as_secs_f64() * 1e3);
    println!(
        "objective   : {:.7}   (known optimum {:.7})",
        sol.objective,
        common::HS071_F
    );
    for (i, (x, x_ref)) in sol.x.iter().zip(common::HS071_X).enumerate() {
        println!("x[{i}]        : {x:.8}   (known {x_ref:.8})");
    }
    println!("g(x)        : {:?}", sol.g);
    println!("lambda      : {:?}", sol.lambda);
    println!("z_L         : {:?}", sol.z_lower);
    println!("z_U         : {:?}", sol.z_upper);
    Ok(())
}
