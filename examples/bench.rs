//! Solve-time benchmark (issue 8): LBMPC MPC, EXMPC and MHE at the defaults, cold and warm,
//! on instances of a real closed-loop run; scaling in the horizon N, the collocation degree
//! d, the MHE window M and the zone count n; the fleet figure.
//!
//! cargo run --release --example bench -- --instances DIR [--only defaults,scaling]
//!     [--quick] [--repeat K] [--linear-solvers mumps,rust-ldl] [--out FILE.json]
//!
//! DIR holds `lbmpc-*.json` and `exmpc-*.json` MPC instances written by
//! `paper_comparison --dump-instances DIR --every K` (see the README). The MHE solves come
//! from an identification run (office5 plant, multisine excitation, random initial
//! parameters) done here. "Solve" times are the wall time of `lbmpc::nlp::solve` (set-up
//! plus `IpoptSolve`), split into our callbacks and the rest (Ipopt's own work); "step"
//! adds loading the data and extracting the plan. Every section runs once per linear solver
//! of `--linear-solvers` (default MUMPS, then this crate's LDLᵀ), and a side-by-side
//! table of the medians and their ratio ends the run.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use serde::Serialize;
use serde_json::{json, Value};

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::site::{Forecast, Site};

use lbmpc::identification::{reference_params, warm_up, BuildingPlant, IdentificationPlant};
use lbmpc::mhe::{MheSettings, MovingHorizonEstimator};
use lbmpc::model::{HvacModel, LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{EconomicMpc, ModelKind, MpcInput, MpcInstance, MpcSettings, MpcStep};
use lbmpc::nlp::{LinearSolver, OptionValue, SolveStats};
use lbmpc::plant::SimulatorConfig;
use lbmpc::transcription::{rk4_substeps, simulate};
use lbmpc::weather::{Calendar, Weather};

#[derive(Parser, Debug)]
#[command(about = "Solve-time benchmark of LBMPC MPC, EXMPC and MHE (issue 8)")]
struct Args {
    /// Directory of MPC instances from a closed-loop run (lbmpc-*.json, exmpc-*.json).
    #[arg(long, value_name = "DIR")]
    instances: PathBuf,
    /// Sections to run (comma-separated): lbmpc, exmpc, mhe (the three together:
    /// defaults), scaling.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "defaults,scaling",
        value_name = "SECTIONS"
    )]
    only: Vec<Section>,
    /// Solves of each instance and start kind at the defaults.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Fewer instances, samples and sizes (a smoke run of a minute or two).
    #[arg(long)]
    quick: bool,
    /// Extra Ipopt option for every MPC and MHE solve, NAME=VALUE (repeatable).
    #[arg(long = "ipopt", value_name = "NAME=VALUE", value_parser = OptionValue::parse_assignment)]
    ipopt: Vec<(String, OptionValue)>,
    /// Extra Ipopt option for the LBMPC MPC solves only, NAME=VALUE (repeatable), on top of
    /// `MpcSettings::learned()`'s (e.g. `mumps_scaling=77` to undo the defaults' choice).
    #[arg(long = "lbmpc-ipopt", value_name = "NAME=VALUE", value_parser = OptionValue::parse_assignment)]
    lbmpc_ipopt: Vec<(String, OptionValue)>,
    /// Start warm LBMPC solves from the shifted solution as it is (no re-simulation).
    #[arg(long)]
    no_warm_repair: bool,
    /// Zone counts of the n-scaling (generated buildings); default 5,10,20.
    #[arg(long, value_delimiter = ',')]
    zones: Vec<usize>,
    /// Linear solvers to run every section with, one after the other (comma-separated);
    /// with two or more a side-by-side table ends the run, with the ratio of the first
    /// one's median to each other's.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "mumps,rust-ldl",
        value_name = "NAMES"
    )]
    linear_solvers: Vec<LinearSolver>,
    /// Where to write the JSON report.
    #[arg(long, default_value = "results/bench.json")]
    out: PathBuf,
}

/// A section of the benchmark, as `--only` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Section {
    /// lbmpc, exmpc and mhe together.
    Defaults,
    /// The LBMPC MPC on the run's instances.
    Lbmpc,
    /// The EXMPC MPC on the run's instances.
    Exmpc,
    /// The MHE of an identification run.
    Mhe,
    /// Scaling in N, d, M and n.
    Scaling,
}

impl Section {
    const ALL: [Section; 5] = [
        Section::Defaults,
        Section::Lbmpc,
        Section::Exmpc,
        Section::Mhe,
        Section::Scaling,
    ];

    fn name(self) -> &'static str {
        match self {
            Section::Defaults => "defaults",
            Section::Lbmpc => "lbmpc",
            Section::Exmpc => "exmpc",
            Section::Mhe => "mhe",
            Section::Scaling => "scaling",
        }
    }
}

impl std::str::FromStr for Section {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                format!("unknown section `{s}` (one of {})", names.join(", "))
            })
    }
}

/// One measured solve.
#[derive(Debug, Clone, Copy, Serialize)]
struct Sample {
    /// `nlp::solve` wall time (set-up + IpoptSolve), ms.
    solve_ms: f64,
    /// Whole step (load, solve, extraction), ms.
    step_ms: f64,
    /// Our callbacks, ms.
    callbacks_ms: f64,
    /// Set-up before IpoptSolve (structure, options, create), ms.
    setup_ms: f64,
    iterations: usize,
    success: bool,
    /// Hessian evaluations (one per iteration plus restoration).
    hessian_calls: usize,
}

impl Sample {
    fn of(stats: Option<SolveStats>, step_ms: f64, iterations: usize, success: bool) -> Self {
        let s = stats.unwrap_or_default();
        Self {
            solve_ms: s.total().as_secs_f64() * 1e3,
            step_ms,
            callbacks_ms: s.callback_time().as_secs_f64() * 1e3,
            setup_ms: s.setup.as_secs_f64() * 1e3,
            iterations,
            success,
            hessian_calls: s.hessian.calls,
        }
    }
    fn of_mpc(step: &MpcStep) -> Self {
        Self::of(
            step.stats,
            step.wall_time.as_secs_f64() * 1e3,
            step.iterations,
            step.status.is_success(),
        )
    }
}

/// Median, p95 and the callback share of a set of solves.
#[derive(Debug, Clone, Serialize)]
struct Summary {
    label: String,
    solves: usize,
    failures: usize,
    median_ms: f64,
    p95_ms: f64,
    step_median_ms: f64,
    iterations_median: f64,
    iterations_p95: f64,
    /// Sum of callback time over the sum of solve time.
    callback_share: f64,
    callbacks_median_ms: f64,
    ipopt_median_ms: f64,
    setup_median_ms: f64,
    per_iteration_ms: f64,
}

fn quantile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = p * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
}

fn summarise(label: &str, samples: &[Sample]) -> Summary {
    let col = |f: fn(&Sample) -> f64| samples.iter().map(f).collect::<Vec<f64>>();
    let solve = col(|s| s.solve_ms);
    let cb = col(|s| s.callbacks_ms);
    let it = col(|s| s.iterations as f64);
    let total: f64 = solve.iter().sum();
    let total_it: f64 = it.iter().sum();
    Summary {
        label: label.to_string(),
        solves: samples.len(),
        failures: samples.iter().filter(|s| !s.success).count(),
        median_ms: quantile(&solve, 0.5),
        p95_ms: quantile(&solve, 0.95),
        step_median_ms: quantile(&col(|s| s.step_ms), 0.5),
        iterations_median: quantile(&it, 0.5),
        iterations_p95: quantile(&it, 0.95),
        callback_share: cb.iter().sum::<f64>() / total.max(1e-12),
        callbacks_median_ms: quantile(&cb, 0.5),
        ipopt_median_ms: quantile(&col(|s| s.solve_ms - s.callbacks_ms - s.setup_ms), 0.5),
        setup_median_ms: quantile(&col(|s| s.setup_ms), 0.5),
        per_iteration_ms: total / total_it.max(1.0),
    }
}

fn print_header() {
    println!(
        "{:<34} {:>6} {:>9} {:>9} {:>7} {:>7} {:>9} {:>9} {:>8} {:>6}",
        "case", "solves", "median", "p95", "it med", "it p95", "callbk", "ipopt", "setup", "cb %"
    );
}

fn print_row(s: &Summary) {
    println!(
        "{:<34} {:>6} {:>7.1}ms {:>7.1}ms {:>7.0} {:>7.0} {:>7.1}ms {:>7.1}ms {:>6.1}ms {:>5.1}%{}",
        s.label,
        s.solves,
        s.median_ms,
        s.p95_ms,
        s.iterations_median,
        s.iterations_p95,
        s.callbacks_median_ms,
        s.ipopt_median_ms,
        s.setup_median_ms,
        100.0 * s.callback_share,
        if s.failures > 0 {
            format!("  ({} failed)", s.failures)
        } else {
            String::new()
        }
    );
}

/// Least-squares slope of log(time) against log(size).
fn growth_exponent(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn read_instances(
    dir: &Path,
    prefix: &str,
) -> Result<Vec<MpcInstance>, Box<dyn std::error::Error>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|f| f.to_str())
                .is_some_and(|f| f.starts_with(prefix) && f.ends_with(".json"))
        })
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| MpcInstance::read(f).map_err(Into::into))
        .collect()
}

/// Cold and warm solves of the instances (warm from each instance's recorded start).
/// Cold solves of every `cold_every`-th instance only.
fn bench_instances(
    insts: &[MpcInstance],
    repeat: usize,
    cold_every: usize,
) -> Result<(Vec<Sample>, Vec<Sample>), Box<dyn std::error::Error>> {
    let (mut cold, mut warm) = (Vec::new(), Vec::new());
    for (k, inst) in insts.iter().enumerate() {
        let mut mpc = inst.build_mpc()?;
        for _ in 0..repeat {
            if k % cold_every == 0 {
                mpc.reset();
                cold.push(Sample::of_mpc(&mpc.step(&inst.mpc_input())?));
            }
            if let Some(w) = &inst.warm_start {
                mpc.reset();
                mpc.set_warm_start(Some(w.clone()));
                warm.push(Sample::of_mpc(&mpc.step(&inst.mpc_input())?));
            }
        }
    }
    Ok((cold, warm))
}

/// MHE solves of an identification run: `samples` samples after a day's warm-up of the
/// plant, from random parameters (`p0 = None`) or the given ones. Returns the warm
/// full-window solves, and cold re-solves of every `cold_every`-th full-window sample.
fn bench_mhe(
    building: &Building,
    settings: MheSettings,
    samples: usize,
    skip: usize,
    cold_every: usize,
    reference: bool,
) -> Result<(Vec<Sample>, Vec<Sample>), Box<dyn std::error::Error>> {
    let model = LearnedModel::new(LearnedModelSpec::from_building(building, MapForm::Bounded))?;
    let dt_s = settings.dt_s;
    let t0 = Calendar::t_s_of_date(6, 1).ok_or("date")? - 86_400.0;
    let excitation = Multisine::new(building.n_zones(), 11);
    let config = SimulatorConfig {
        seed: 7,
        ..SimulatorConfig::default()
    };
    let mut plant = BuildingPlant::new(building, Weather::embedded_june_miami(), config, t0, 23.0)?;
    warm_up(&mut plant, &excitation, (86_400.0 / dt_s) as usize)?;
    let p0 = if reference {
        reference_params(&model, building)?
    } else {
        model.random_params(1)
    };
    let m = settings.horizon;
    let mut mhe = MovingHorizonEstimator::new(model, settings, p0)?;
    let (mut warm, mut cold) = (Vec::new(), Vec::new());
    let mut sample = plant.measure()?;
    let mut u_prev: Option<Vec<f64>> = None;
    for k in 0..samples {
        let d = plant.model_disturbance(plant.time_s());
        if k > m && k >= skip && (k - skip).is_multiple_of(cold_every) {
            let mut c = mhe.clone();
            c.forget_warm_start();
            let e = c.step(&sample.measured, &d, u_prev.as_deref())?;
            cold.push(Sample::of(
                e.stats,
                e.wall_time.as_secs_f64() * 1e3,
                e.iterations,
                e.accepted,
            ));
        }
        let e = mhe.step(&sample.measured, &d, u_prev.as_deref())?;
        if k > m && k >= skip && e.warm {
            warm.push(Sample::of(
                e.stats,
                e.wall_time.as_secs_f64() * 1e3,
                e.iterations,
                e.accepted,
            ));
        }
        let u = excitation.input(plant.time_s());
        sample = plant.advance(&u)?;
        u_prev = Some(u);
    }
    Ok((warm, cold))
}

/// A short closed loop of the MPC on its own model (the model as the plant), from `xc`,
/// `xd` at `t0_s`: the first solve cold, the rest warm-started from the shifted solution.
#[allow(clippy::too_many_arguments)]
fn mpc_model_loop(
    model: Arc<dyn HvacModel>,
    building: &Building,
    settings: &MpcSettings,
    params: &[f64],
    xc0: &[f64],
    xd0: &[f64],
    u_prev0: &[f64],
    t0_s: f64,
    steps: usize,
) -> Result<(Vec<Sample>, Vec<Sample>), Box<dyn std::error::Error>> {
    let env = Site::new(Weather::embedded_june_miami(), building.clone())?;
    let n_h = settings.horizon;
    let forecast = Forecast::new(&env, t0_s, settings.dt_s, n_h + steps + 1);
    let mut mpc = EconomicMpc::new(model.clone(), settings.clone())?;
    let (mut xc, mut xd, mut u_prev) = (xc0.to_vec(), xd0.to_vec(), u_prev0.to_vec());
    let (mut cold, mut warm) = (Vec::new(), Vec::new());
    let taus = mpc.problem().nlp.point_taus();
    for k in 0..steps {
        let view = forecast.view(k, n_h).ok_or("forecast too short")?;
        let f = view.learned_mpc_forecast();
        let step = mpc.step(&MpcInput {
            xc: &xc,
            xd: &xd,
            params,
            u_prev: &u_prev,
            forecast: &f,
        })?;
        let s = Sample::of_mpc(&step);
        if step.warm {
            warm.push(s);
        } else {
            cold.push(s);
        }
        let u = step.u.clone().unwrap_or_else(|| u_prev.clone());
        let traj = simulate(
            model.as_ref(),
            &xc,
            &xd,
            std::slice::from_ref(&u),
            params,
            &f.disturbances[..2],
            settings.dt_s,
            &taus,
            rk4_substeps(&taus, settings.dt_s, lbmpc::mpc::GUESS_MAX_STEP_S, 4),
        );
        xc = traj.xc[1].clone();
        xd = traj.xd[1].clone();
        u_prev = u;
    }
    Ok((cold, warm))
}

struct Ctx {
    quick: bool,
    report: serde_json::Map<String, Value>,
    /// Every row printed, and every fitted exponent, for the side-by-side table.
    rows: Vec<Summary>,
    exponents: Vec<(String, f64)>,
}

impl Ctx {
    fn new(quick: bool) -> Self {
        Self {
            quick,
            report: serde_json::Map::new(),
            rows: Vec::new(),
            exponents: Vec::new(),
        }
    }

    fn row(&mut self, s: &Summary) {
        print_row(s);
        self.rows.push(s.clone());
    }

    /// Prints and records a fitted growth exponent.
    fn exponent(&mut self, what: &str, value: f64) {
        println!("growth exponent of {what}: {value:.2}");
        self.exponents.push((what.to_string(), value));
    }
}

fn read_adjusted(
    args: &Args,
    prefix: &str,
) -> Result<Vec<MpcInstance>, Box<dyn std::error::Error>> {
    let mut v = read_instances(&args.instances, prefix)?;
    for i in &mut v {
        // The experiment's current settings (`MpcSettings::learned()` for LBMPC, the
        // defaults for EXMPC: their Ipopt options; LBMPC's warm starts repaired), also on
        // instances of runs from before they were.
        let current = if prefix == "lbmpc-" {
            MpcSettings::learned()
        } else {
            MpcSettings::default()
        };
        i.settings.ipopt.set_all(current.ipopt.entries());
        i.settings.ipopt.set_all(&args.ipopt);
        if prefix == "lbmpc-" {
            i.settings.ipopt.set_all(&args.lbmpc_ipopt);
        }
        i.settings.warm_resimulate = prefix == "lbmpc-" && !args.no_warm_repair;
    }
    Ok(v)
}

fn mhe_settings(args: &Args, horizon: usize) -> MheSettings {
    let mut s = MheSettings {
        horizon,
        ..MheSettings::default()
    };
    // The pass's linear solver, also for the MHE, whose settings name MUMPS.
    s.ipopt.set(
        "linear_solver",
        LinearSolver::default_for_process().ipopt_name(),
    );
    s.ipopt.set_all(&args.ipopt);
    s
}

fn wants(args: &Args, section: Section) -> bool {
    args.only
        .iter()
        .any(|&s| s == section || (s == Section::Defaults && section != Section::Scaling))
}

fn defaults(
    args: &Args,
    ctx: &mut Ctx,
) -> Result<(Option<Summary>, Option<Summary>), Box<dyn std::error::Error>> {
    let mut lb = read_adjusted(args, "lbmpc-")?;
    let mut ex = read_adjusted(args, "exmpc-")?;
    if lb.is_empty() || ex.is_empty() {
        return Err(format!(
            "{} has no lbmpc-*.json or exmpc-*.json instances (see the README for the command)",
            args.instances.display()
        )
        .into());
    }
    if ctx.quick {
        lb.truncate(4);
        ex.truncate(3);
    }
    println!(
        "\n== defaults: office5, N = {}, d = {}, M = {}; {} LBMPC and {} EXMPC instances from {} ==",
        lb[0].settings.horizon,
        lb[0].settings.degree,
        MheSettings::default().horizon,
        lb.len(),
        ex.len(),
        args.instances.display()
    );
    print_header();
    let mut rows = Vec::new();
    let started = Instant::now();
    let mut lb_warm = None;
    if wants(args, Section::Lbmpc) {
        let (c, w) = bench_instances(&lb, args.repeat, 1)?;
        rows.push(summarise("LBMPC MPC cold", &c));
        ctx.row(rows.last().expect("row"));
        let s = summarise("LBMPC MPC warm", &w);
        ctx.row(&s);
        rows.push(s.clone());
        lb_warm = Some(s);
    }
    if wants(args, Section::Exmpc) {
        let (c, w) = bench_instances(&ex, args.repeat, 3)?;
        rows.push(summarise("EXMPC cold (every 3rd)", &c));
        ctx.row(rows.last().expect("row"));
        rows.push(summarise("EXMPC warm", &w));
        ctx.row(rows.last().expect("row"));
    }
    if !wants(args, Section::Mhe) {
        ctx.report
            .insert("defaults".into(), serde_json::to_value(&rows)?);
        return Ok((lb_warm, None));
    }
    let samples = if ctx.quick { 72 } else { 288 };
    let (w, c) = bench_mhe(
        &Building::office5(),
        mhe_settings(args, MheSettings::default().horizon),
        samples,
        samples / 2,
        if ctx.quick { 6 } else { 12 },
        false,
    )?;
    let mhe_warm = summarise("MHE warm (id. run, 2nd half)", &w);
    rows.push(mhe_warm.clone());
    ctx.row(&mhe_warm);
    rows.push(summarise("MHE cold (id. run, 2nd half)", &c));
    ctx.row(rows.last().expect("row"));
    println!("({:.0} s)", started.elapsed().as_secs_f64());
    ctx.report
        .insert("defaults".into(), serde_json::to_value(&rows)?);
    Ok((lb_warm, Some(mhe_warm)))
}

fn scaling(
    args: &Args,
    ctx: &mut Ctx,
) -> Result<Option<(Summary, Summary)>, Box<dyn std::error::Error>> {
    let lb = read_adjusted(args, "lbmpc-")?;
    // The instance nearest to noon of the run's first day: a typical occupied-hours solve.
    let inst = lb
        .iter()
        .min_by_key(|i| {
            let day_s = (i.input.t_s.rem_euclid(86_400.0) - 12.0 * 3600.0).abs();
            day_s as i64
        })
        .ok_or("no lbmpc instances")?;
    let ModelKind::Learned { spec } = &inst.model else {
        return Err("lbmpc instance without a learned model".into());
    };
    let model: Arc<dyn HvacModel> = Arc::new(LearnedModel::new(spec.clone())?);
    let steps = if ctx.quick { 3 } else { 6 };
    let started = Instant::now();
    let mut out = serde_json::Map::new();
    let run = |settings: MpcSettings| {
        mpc_model_loop(
            model.clone(),
            &inst.building,
            &settings,
            &inst.input.params,
            &inst.input.xc,
            &inst.input.xd,
            &inst.input.u_prev,
            inst.input.t_s,
            steps,
        )
    };
    println!(
        "\n== scaling: LBMPC MPC from the instance at t = {} s, {} samples of a loop on its own model (1 cold + warm) ==",
        inst.input.t_s, steps
    );
    print_header();
    let horizons: &[usize] = if ctx.quick {
        &[12, 24, 48, 96]
    } else {
        &[12, 24, 48, 96, 192]
    };
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    let mut pts_it = Vec::new();
    for &n_h in horizons {
        let (c, w) = run(MpcSettings {
            horizon: n_h,
            ..inst.settings.clone()
        })?;
        let (sc, sw) = (
            summarise(&format!("MPC N={n_h} cold"), &c),
            summarise(&format!("MPC N={n_h} warm"), &w),
        );
        ctx.row(&sc);
        ctx.row(&sw);
        pts.push((n_h as f64, sw.median_ms));
        rows.push(json!({"horizon": n_h, "cold": sc, "warm": sw}));
    }
    let exp_n = growth_exponent(&pts);
    ctx.exponent("the warm MPC solve time in N", exp_n);
    out.insert(
        "mpc_horizon".into(),
        json!({"rows": rows, "exponent": exp_n}),
    );

    let mut rows = Vec::new();
    for d in 1..=5 {
        let (c, w) = run(MpcSettings {
            degree: d,
            ..inst.settings.clone()
        })?;
        let (sc, sw) = (
            summarise(&format!("MPC d={d} cold"), &c),
            summarise(&format!("MPC d={d} warm"), &w),
        );
        ctx.row(&sc);
        ctx.row(&sw);
        rows.push(json!({"degree": d, "cold": sc, "warm": sw}));
    }
    out.insert("mpc_degree".into(), json!({"rows": rows}));

    // 40 zones only on request (`--zones 5,10,20,40`): it alone takes minutes.
    let zone_counts: &[usize] = if args.zones.is_empty() {
        &[5, 10, 20]
    } else {
        &args.zones
    };
    let zone_settings = inst.settings.clone();
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    let mut n20 = None;
    for &n in zone_counts {
        let b = Building::generated_with_zones(n).ok_or("zone count")?;
        let lm = LearnedModel::new(LearnedModelSpec::from_building(&b, spec.form))?;
        let p = reference_params(&lm, &b)?;
        let xc = vec![23.0; n];
        let mut xd = vec![14.0];
        xd.extend(vec![14.0; n]);
        let mut u_prev = vec![14.0];
        u_prev.extend(vec![12.0; n]);
        let (c, w) = mpc_model_loop(
            Arc::new(lm),
            &b,
            &zone_settings,
            &p,
            &xc,
            &xd,
            &u_prev,
            inst.input.t_s,
            steps,
        )?;
        let (sc, sw) = (
            summarise(&format!("MPC n={n} cold"), &c),
            summarise(&format!("MPC n={n} warm"), &w),
        );
        ctx.row(&sc);
        ctx.row(&sw);
        pts.push((n as f64, sw.median_ms));
        pts_it.push((n as f64, sw.per_iteration_ms));
        if n == 20 {
            n20 = Some(sw.clone());
        }
        rows.push(json!({"zones": n, "cold": sc, "warm": sw}));
    }
    let exp_mpc_n = growth_exponent(&pts);
    let exp_mpc_n_it = growth_exponent(&pts_it);
    ctx.exponent("the warm MPC solve time in n", exp_mpc_n);
    ctx.exponent("the warm MPC time per iteration in n", exp_mpc_n_it);
    out.insert(
        "mpc_zones".into(),
        json!({"rows": rows, "exponent": exp_mpc_n, "exponent_per_iteration": exp_mpc_n_it, "note": "generated buildings, reference parameters"}),
    );

    println!("\n== scaling: MHE on an identification run from reference parameters ==");
    print_header();
    let fill_extra = if ctx.quick { 4 } else { 8 };
    let windows: &[usize] = if ctx.quick {
        &[6, 12, 24]
    } else {
        &[6, 12, 24, 48]
    };
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    for &m in windows {
        let settings = mhe_settings(args, m);
        let (w, _) = bench_mhe(
            &Building::office5(),
            settings,
            m + 1 + fill_extra,
            0,
            usize::MAX,
            true,
        )?;
        let sw = summarise(&format!("MHE M={m} warm"), &w);
        ctx.row(&sw);
        pts.push((m as f64, sw.median_ms));
        rows.push(json!({"window": m, "warm": sw}));
    }
    let exp_m = growth_exponent(&pts);
    ctx.exponent("the warm MHE solve time in M", exp_m);
    out.insert(
        "mhe_window".into(),
        json!({"rows": rows, "exponent": exp_m}),
    );
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    let mut mhe20 = None;
    let m = MheSettings::default().horizon;
    for &n in zone_counts {
        let b = Building::generated_with_zones(n).ok_or("zone count")?;
        let (w, _) = bench_mhe(
            &b,
            mhe_settings(args, m),
            m + 1 + fill_extra,
            0,
            usize::MAX,
            true,
        )?;
        let sw = summarise(&format!("MHE n={n} warm"), &w);
        ctx.row(&sw);
        pts.push((n as f64, sw.median_ms));
        if n == 20 {
            mhe20 = Some(sw.clone());
        }
        rows.push(json!({"zones": n, "warm": sw}));
    }
    let exp_mhe_n = growth_exponent(&pts);
    ctx.exponent("the warm MHE solve time in n", exp_mhe_n);
    out.insert(
        "mhe_zones".into(),
        json!({"rows": rows, "exponent": exp_mhe_n}),
    );
    println!("({:.0} s)", started.elapsed().as_secs_f64());
    ctx.report.insert("scaling".into(), Value::Object(out));
    Ok(n20.zip(mhe20))
}

fn fleet(label: &str, mpc: &Summary, mhe: &Summary) -> Value {
    let per = mpc.median_ms + mhe.median_ms;
    let buildings = 300e3 / per;
    println!(
        "fleet {label}: 300 s / ({:.1} ms MHE + {:.1} ms MPC) = {buildings:.0} buildings per core",
        mhe.median_ms, mpc.median_ms
    );
    json!({"label": label, "mhe_median_ms": mhe.median_ms, "mpc_median_ms": mpc.median_ms, "buildings_per_core": buildings})
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    if args.linear_solvers.is_empty() {
        return Err("--linear-solvers: name at least one".into());
    }
    let started = Instant::now();
    let mut report = serde_json::Map::new();
    report.insert(
        "provenance".into(),
        serde_json::to_value(lbmpc::Provenance::current())?,
    );
    report.insert(
        "command".into(),
        json!(std::env::args().collect::<Vec<_>>().join(" ")),
    );
    let mut runs: Vec<(LinearSolver, Ctx)> = Vec::new();
    for &ls in &args.linear_solvers {
        // Every solve of this pass that names no linear solver (all, unless `--ipopt
        // linear_solver=...`) uses `ls`.
        ls.set_default();
        println!("\n######## linear solver: {ls} ########");
        let mut ctx = Ctx::new(args.quick);
        let mut fleets = Vec::new();
        if [Section::Lbmpc, Section::Exmpc, Section::Mhe]
            .into_iter()
            .any(|s| wants(args, s))
        {
            if let (Some(mpc), Some(mhe)) = defaults(args, &mut ctx)? {
                fleets.push(("defaults (office5)", mpc, mhe));
            }
        }
        if wants(args, Section::Scaling) {
            if let Some((mpc, mhe)) = scaling(args, &mut ctx)? {
                fleets.push(("n = 20", mpc, mhe));
            }
        }
        if !fleets.is_empty() {
            println!(
                "\n== fleet ({ls}): buildings one core controls in real time at a 5-minute sample =="
            );
            let f: Vec<Value> = fleets.iter().map(|(l, a, b)| fleet(l, a, b)).collect();
            ctx.report.insert("fleet".into(), Value::Array(f));
        }
        report.insert(ls.name().into(), Value::Object(ctx.report.clone()));
        runs.push((ls, ctx));
    }
    if runs.len() > 1 {
        report.insert("side_by_side".into(), side_by_side(&runs));
    }
    let total = started.elapsed().as_secs_f64();
    report.insert("total_s".into(), json!(total));
    if let Some(dir) = args.out.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    std::fs::write(
        &args.out,
        serde_json::to_string_pretty(&Value::Object(report))?,
    )?;
    println!("\nwrote {} ({total:.0} s in all)", args.out.display());
    Ok(())
}

/// Prints every case's median (and iterations) under each linear solver, and the ratio of
/// the first solver's median to each other's (> 1: the other is faster); the exponents
/// likewise. Returns the same as JSON.
fn side_by_side(runs: &[(LinearSolver, Ctx)]) -> Value {
    let (first, base) = (&runs[0].0, &runs[0].1);
    println!("\n== side by side: median solve time (iterations), and {first} / other ==");
    let mut header = format!("{:<34}", "case");
    for (ls, _) in runs {
        header += &format!(" {:>18}", ls.name());
    }
    for (ls, _) in &runs[1..] {
        header += &format!(" {:>16}", format!("{first}/{ls}"));
    }
    println!("{header}");
    let mut rows = Vec::new();
    for row in &base.rows {
        let found: Vec<Option<&Summary>> = runs
            .iter()
            .map(|(_, c)| c.rows.iter().find(|r| r.label == row.label))
            .collect();
        let mut line = format!("{:<34}", row.label);
        for f in &found {
            line += &match f {
                Some(s) => format!(" {:>9.1}ms ({:>3.0})", s.median_ms, s.iterations_median),
                None => format!(" {:>18}", "-"),
            };
        }
        let mut ratios = Vec::new();
        for f in &found[1..] {
            let r = f.map_or(f64::NAN, |s| row.median_ms / s.median_ms);
            line += &format!(" {:>15.2}x", r);
            ratios.push(r);
        }
        println!("{line}");
        rows.push(json!({
            "case": row.label,
            "median_ms": found.iter().map(|f| f.map(|s| s.median_ms)).collect::<Vec<_>>(),
            "p95_ms": found.iter().map(|f| f.map(|s| s.p95_ms)).collect::<Vec<_>>(),
            "iterations_median": found.iter().map(|f| f.map(|s| s.iterations_median)).collect::<Vec<_>>(),
            "ratio_first_over_other": ratios,
        }));
    }
    let mut exponents = Vec::new();
    for (what, v) in &base.exponents {
        let all: Vec<Option<f64>> = runs
            .iter()
            .map(|(_, c)| c.exponents.iter().find(|(w, _)| w == what).map(|e| e.1))
            .collect();
        let shown: Vec<String> = runs
            .iter()
            .zip(&all)
            .map(|((ls, _), e)| format!("{ls} {}", e.map_or("-".into(), |e| format!("{e:.2}"))))
            .collect();
        println!("growth exponent of {what}: {}", shown.join(", "));
        exponents.push(json!({"what": what, "first": v, "all": all}));
    }
    json!({
        "solvers": runs.iter().map(|(ls, _)| ls.name()).collect::<Vec<_>>(),
        "rows": rows,
        "exponents": exponents,
    })
}
