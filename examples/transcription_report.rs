//! Sizes of the office5 MPC transcriptions and the time to evaluate their derivatives once.
//!
//! cargo run --release --example transcription_report -- [--horizon N] [--degree D]
//!
//! For the learned model (LBMPC) and the plant model (EXMPC) at the MPC's shape: variables,
//! constraints, Jacobian and Hessian nonzeros, and the median time of one constraint
//! Jacobian and one Lagrangian Hessian evaluation over 200 repetitions. Exit code 2 on a
//! bad argument (clap's usage error).

use std::process::ExitCode;

use clap::Parser;
use std::sync::Arc;
use std::time::Instant;

use lbmpc::building::Building;
use lbmpc::model::{HvacModel, LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{MpcProblem, MpcSettings};
use lbmpc::nlp::Nlp;
use lbmpc::plant::{PlantModel, PlantParams};

/// Sizes of the office5 MPC transcriptions and the time to evaluate their derivatives.
#[derive(Debug, Parser)]
#[command(about)]
struct Args {
    /// MPC horizon N, samples.
    #[arg(long, default_value_t = 48, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    horizon: u64,
    /// Radau collocation degree d.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=5))]
    degree: u64,
}

fn median_us(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..200)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn report(
    name: &str,
    model: Arc<dyn HvacModel>,
    settings: &MpcSettings,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut p = MpcProblem::new(model.as_ref(), settings)?;
    let dims = p.nlp.dims();
    let (_, _, jnnz) = p.nlp.jacobian_shape();
    let (_, hnnz) = p.nlp.hessian_shape();
    let x: Vec<f64> = (0..dims.n_vars).map(|i| 15.0 + (i % 11) as f64).collect();
    let lambda: Vec<f64> = (0..dims.n_cons).map(|i| (i % 5) as f64 - 2.0).collect();
    let mut jac = vec![0.0; jnnz];
    let mut hess = vec![0.0; hnnz];
    p.nlp.jacobian_values(&x, true, &mut jac)?;
    p.nlp.hessian_values(&x, true, 1.0, &lambda, &mut hess)?;
    // Evaluated once above: the timed repetitions cannot fail.
    let t_jac = median_us(|| {
        let _ = p.nlp.jacobian_values(&x, true, &mut jac);
    });
    let t_hess = median_us(|| {
        let _ = p.nlp.hessian_values(&x, true, 1.0, &lambda, &mut hess);
    });
    println!(
        "| {name} | {} | {} | {jnnz} | {hnnz} | {t_jac:.0} | {t_hess:.0} |",
        dims.n_vars, dims.n_cons
    );
    Ok(())
}

fn main() -> ExitCode {
    // A bad flag or value exits with 2 (clap's usage error).
    let args = Args::parse();
    match run(args.horizon as usize, args.degree as usize) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(horizon: usize, degree: usize) -> Result<(), Box<dyn std::error::Error>> {
    let settings = MpcSettings {
        horizon,
        degree,
        ..MpcSettings::default()
    };
    let b = Building::office5();
    println!(
        "office5 MPC, N = {}, d = {}\n",
        settings.horizon, settings.degree
    );
    println!("| model | variables | constraints | Jacobian nnz | Hessian nnz (lower) | Jacobian µs | Hessian µs |");
    println!("|---|---|---|---|---|---|---|");
    let learned = LearnedModel::new(LearnedModelSpec::from_building(&b, MapForm::Bounded))?;
    report("learned (bounded)", Arc::new(learned), &settings)?;
    let plant = PlantModel::new(PlantParams::from_building(&b)?);
    report("plant", Arc::new(plant), &settings)
}
