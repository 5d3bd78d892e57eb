//! Solves one MPC problem instance written by a run (`--dump-instances`) or by hand.
//!
//! cargo run --release --example solve_instance -- FILE.json [--repeat R] [--warm]
//!     [--check-derivatives] [--linear-solver mumps|rust-ldl] [--option NAME=VALUE]...
//!
//! Prints the objective, status, iterations and the median wall time over R solves; with
//! `--warm` it starts from the instance's recorded warm start (if any); with
//! `--check-derivatives` it also checks the NLP's derivatives at the starting point with our
//! finite differences and with Ipopt's derivative checker, and prints the error counts;
//! `--option` sets an Ipopt option on top of the instance's own (an integer, a number or a
//! string, e.g. `--option print_level=5 --option print_timing_statistics=yes`);
//! `--linear-solver` picks Ipopt's linear solver over the instance's own (and over an
//! `--option linear_solver=...`): `mumps`, or `rust-ldl`, this crate's LDLᵀ, whose work
//! (factorisations, regularised pivots, time) is printed too.
//!
//! Exit codes: 0 success (whatever Ipopt's status), 1 a failure while solving or checking,
//! 2 bad input (flags, an unreadable, malformed or inconsistent instance file).

use std::process::ExitCode;

use clap::Parser;

use lbmpc::mpc::{InstanceError, MpcInstance};
use lbmpc::nlp::{
    check_derivatives, DerivativeTestOrder, FdSettings, LinearSolver, Nlp, OptionValue,
};

/// Solves one MPC problem instance written by a run (`--dump-instances`) or by hand, and
/// prints the objective, status, iterations and the median wall time over R solves.
#[derive(Debug, Parser)]
#[command(
    after_help = "Exit codes: 0 success (whatever Ipopt's status), 1 a failure while \
    solving or checking, 2 bad input (flags, an unreadable, malformed or inconsistent \
    instance file)."
)]
struct Args {
    /// The instance file (docs/instances.md).
    #[arg(value_name = "FILE.json")]
    file: String,
    /// Solves to time; the median wall time over them is printed.
    #[arg(long, value_name = "R", default_value_t = 1, value_parser = positive)]
    repeat: usize,
    /// Start from the instance's recorded warm start (if any).
    #[arg(long)]
    warm: bool,
    /// Also check the NLP's derivatives at the starting point with our finite differences
    /// and with Ipopt's derivative checker, and print the error counts.
    #[arg(long = "check-derivatives")]
    check: bool,
    /// Ipopt's linear solver, over the instance's own (and over an `--option
    /// linear_solver=...`): `mumps`, or `rust-ldl`, this crate's LDLᵀ, whose work
    /// (factorisations, regularised pivots, time) is printed too.
    #[arg(long, value_name = "NAME")]
    linear_solver: Option<LinearSolver>,
    /// An Ipopt option on top of the instance's own, NAME=VALUE with an integer, a number
    /// or a string (repeatable), e.g. `--option print_level=5 --option
    /// print_timing_statistics=yes`.
    #[arg(long = "option", value_name = "NAME=VALUE", value_parser = OptionValue::parse_assignment)]
    options: Vec<(String, OptionValue)>,
}

/// `--repeat`'s value: a positive integer.
fn positive(v: &str) -> Result<usize, String> {
    v.parse()
        .ok()
        .filter(|&r: &usize| r > 0)
        .ok_or(format!("`{v}` is not a positive integer"))
}

fn main() -> ExitCode {
    // Bad flags: clap's message naming the flag, exit code 2.
    let args = Args::parse();
    let inst = match MpcInstance::read(&args.file) {
        Ok(mut i) => {
            i.settings.ipopt.set_all(&args.options);
            if let Some(ls) = args.linear_solver {
                i.settings.ipopt.set("linear_solver", ls.ipopt_name());
            }
            // Checked against Ipopt's registry now, so that a bad name, type or value is
            // bad input (exit 2), not a failed solve.
            if let Err(e) = lbmpc::nlp::validate_options(&i.settings.ipopt) {
                eprintln!("error: instance {}: Ipopt options: {e}", args.file);
                return ExitCode::from(2);
            }
            i
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&args, &inst) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: instance {}: {e}", args.file);
            let input = matches!(
                e.downcast_ref::<InstanceError>(),
                Some(
                    InstanceError::WarmStartShape { .. }
                        | InstanceError::Mpc(_)
                        | InstanceError::Building(_)
                        | InstanceError::Learned(_)
                )
            );
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

fn run(args: &Args, inst: &MpcInstance) -> Result<(), Box<dyn std::error::Error>> {
    let mut times = Vec::with_capacity(args.repeat);
    let mut last = None;
    for _ in 0..args.repeat {
        let step = inst.solve(args.warm)?;
        times.push(step.wall_time.as_secs_f64() * 1e3);
        last = Some(step);
    }
    let step = last.expect("at least one solve");
    times.sort_by(f64::total_cmp);
    let (jr, jc, jnnz) = {
        let mpc = inst.build_mpc()?;
        mpc.problem().nlp.jacobian_shape()
    };
    println!("instance      {}", args.file);
    println!("model         {:?}", inst.model_name());
    println!("NLP           {jc} variables, {jr} constraints, {jnnz} Jacobian nonzeros");
    println!(
        "status        {:?} (Ipopt code {})",
        step.status, step.ipopt_code
    );
    println!("objective     {:.9}", step.objective);
    println!("iterations    {}", step.iterations);
    println!(
        "wall time     median {:.1} ms over {} solve(s){}",
        times[times.len() / 2],
        times.len(),
        if step.warm { ", warm" } else { ", cold" }
    );
    let linear = inst.settings.ipopt.selected_linear_solver();
    match (linear, &step.stats) {
        (Some(LinearSolver::RustLdl), Some(stats)) => {
            let l = &stats.ldl;
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            println!(
                "linear solver rust-ldl (last solve): {} analyses ({} kept from an earlier \
                 solve), {} factorisations ({} \
                 singular), {} solves (+{} refinement steps), {:.0} regularised pivots per \
                 factorisation of n = {}, factor nnz {}",
                l.analyses,
                l.reused_analyses,
                l.factorizations,
                l.singular,
                l.solves,
                l.refinement_steps,
                l.regularized_pivots as f64 / l.factorizations.max(1) as f64,
                l.max_dim,
                l.max_factor_nnz
            );
            println!(
                "              time analyse {:.2} ms, factorise {:.2} ms, solve {:.2} ms of \
                 Ipopt's {:.2} ms; max backward error {:.1e}, max singularity ratio {:.1e}",
                ms(l.analyse_time),
                ms(l.factor_time),
                ms(l.solve_time),
                ms(stats.ipopt_time()),
                l.max_backward_error,
                l.max_singularity_ratio
            );
        }
        (Some(ls), _) => println!("linear solver {ls}"),
        (None, _) => println!("linear solver (unknown to this crate)"),
    }
    if let Some(s) = &inst.solution {
        println!(
            "recorded      objective {:.9}, {} iterations, {}",
            s.objective, s.iterations, s.status
        );
    }
    if args.check {
        let mut mpc = inst.build_mpc()?;
        mpc.load_with_cold_guess(&inst.mpc_input())?;
        let nlp = &mut mpc.problem_mut().nlp;
        let x = nlp.initial_point();
        let m = nlp.dims().n_cons;
        let lambda: Vec<f64> = (0..m).map(|i| ((i % 7) as f64 - 3.0) * 0.5).collect();
        let fd = check_derivatives(nlp, &x, 1.0, &lambda, &FdSettings::default())?;
        println!(
            "FD check      {}",
            fd.to_string().replace('\n', "\n              ")
        );
        let first =
            inst.ipopt_derivative_check(inst.settings.horizon, DerivativeTestOrder::FirstOrder)?;
        println!("Ipopt check   first order: {} error(s)", first.errors);
        // Ipopt's second-order checker is quadratic in the size (minutes at a few thousand
        // variables), so it runs on the same instance cut to a horizon of 2 samples.
        let second = inst.ipopt_derivative_check(2, DerivativeTestOrder::SecondOrder)?;
        println!(
            "Ipopt check   second order (horizon 2): {} error(s)",
            second.errors
        );
        for line in first.flagged.iter().chain(&second.flagged).take(10) {
            println!("              {line}");
        }
    }
    Ok(())
}
