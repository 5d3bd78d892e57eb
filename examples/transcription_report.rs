//! Sizes of the office5 MPC transcriptions and the time to evaluate their derivatives once.
//!
//! cargo run --release --example transcription_report -- [--horizon N] [--degree D]
//!
//! For the learned model (LBMPC) and the plant model (EXMPC) at the MPC's shape: variables,
//! constraints, Jacobian and Hessian nonzeros, and the median time of one constraint
//! Jacobian and one Lagrangian Hessian evaluation over 200 repetitions.

use std::sync::Arc;
use std::time::Instant;

use lbmpc::building::Building;
use lbmpc::model::{HvacModel, LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{MpcProblem, MpcSettings};
use lbmpc::nlp::Nlp;
use lbmpc::plant::{PlantModel, PlantParams};

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| {
            v.parse().unwrap_or_else(|_| {
                eprintln!("error: {name} needs a positive integer, got `{v}`");
                std::process::exit(2)
            })
        })
        .unwrap_or(default)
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

fn report(name: &str, model: Arc<dyn HvacModel>, settings: &MpcSettings) {
    let mut p = MpcProblem::new(model.as_ref(), settings).expect("valid shape");
    let dims = p.nlp.dims();
    let (_, _, jnnz) = p.nlp.jacobian_shape();
    let (_, hnnz) = p.nlp.hessian_shape();
    let x: Vec<f64> = (0..dims.n_vars).map(|i| 15.0 + (i % 11) as f64).collect();
    let lambda: Vec<f64> = (0..dims.n_cons).map(|i| (i % 5) as f64 - 2.0).collect();
    let mut jac = vec![0.0; jnnz];
    let mut hess = vec![0.0; hnnz];
    let t_jac = median_us(|| p.nlp.jacobian_values(&x, true, &mut jac).unwrap());
    let t_hess = median_us(|| {
        p.nlp
            .hessian_values(&x, true, 1.0, &lambda, &mut hess)
            .unwrap()
    });
    println!(
        "| {name} | {} | {} | {jnnz} | {hnnz} | {t_jac:.0} | {t_hess:.0} |",
        dims.n_vars, dims.n_cons
    );
}

fn main() {
    let settings = MpcSettings::default()
        .horizon(arg("--horizon", 48))
        .degree(arg("--degree", 4));
    let b = Building::office5();
    println!(
        "office5 MPC, N = {}, d = {}\n",
        settings.horizon, settings.degree
    );
    println!("| model | variables | constraints | Jacobian nnz | Hessian nnz (lower) | Jacobian µs | Hessian µs |");
    println!("|---|---|---|---|---|---|---|");
    let learned = LearnedModel::new(LearnedModelSpec::from_building(&b, MapForm::Bounded)).unwrap();
    report("learned (bounded)", Arc::new(learned), &settings);
    let plant = PlantModel::new(PlantParams::from_building(&b).unwrap());
    report("plant", Arc::new(plant), &settings);
}
