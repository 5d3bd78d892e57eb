//! The paper's comparison (DESIGN.md §10): a pre-control phase up to the control start,
//! then each controller over the control period from the same plant state and noise.
//! Prints a KPI table and writes `summary.json` and `<controller>.csv` into `--out`.
//!
//! ```text
//! cargo run --release --example paper_comparison -- [--weather FILE.epw]
//!     [--building FILE.json] [--controllers rbc,rbc-reset] [--id-days 4]
//!     [--control-days 7] [--control-start 06-05] [--seed 1] [--out results] [--jobs N]
//! ```
//!
//! With `--jobs N` (default: the number of cores) the controllers run in N worker
//! processes of this program, each replaying the same seeded pre-control phase; their
//! reports and CSVs are merged into `--out`.
//!
//! Exit codes: 0 success, 1 a controller or the run failed (finished controllers are
//! still in the summary), 2 bad input (flags, files, controller names).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use lbmpc::experiment::{
    run_experiment, BuildingSource, ExperimentConfig, ExperimentError, ExperimentHooks,
    InstanceDump, MonthDay, TerminalBar, WeatherSource, SUMMARY_FILE,
};

/// Compare supervisory HVAC controllers on the paper's experiment.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// EnergyPlus weather file (default: the embedded typical June, Miami).
    #[arg(long, value_name = "FILE.epw")]
    weather: Option<PathBuf>,
    /// Building description (default: the built-in office5).
    #[arg(long, value_name = "FILE.json")]
    building: Option<PathBuf>,
    /// Controllers to run, comma-separated (default: every available one).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    controllers: Option<Vec<String>>,
    /// Days of identification before the control start (0: a 4-day RBC warm-up instead;
    /// at most 365).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(..=365))]
    id_days: u32,
    /// Days of the control period (1-365).
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..=365))]
    control_days: u32,
    /// First day of the control period, MM-DD.
    #[arg(long, default_value = "06-05", value_parser = parse_month_day)]
    control_start: MonthDay,
    /// Seed of the plant's disturbance and measurement noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Write the MPCs' problem instances (JSON, see `solve_instance`) into this directory.
    #[arg(long, value_name = "DIR")]
    dump_instances: Option<PathBuf>,
    /// With --dump-instances: write every K-th sample's instance.
    #[arg(long, default_value_t = 1, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// Worker processes, each running some of the controllers (default: the number of
    /// cores). Ipopt solves are serialised within a process, so parallel controllers need
    /// processes; every worker replays the same seeded pre-control phase.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    jobs: Option<u64>,
}

/// Rough relative cost of a week of each controller, to balance the workers.
fn cost(name: &str) -> f64 {
    match name {
        "exmpc" => 10.0,
        "lbmpc" => 6.0,
        _ => 0.1,
    }
}

/// Splits `names` into at most `jobs` groups of similar cost (longest first).
fn partition(names: &[String], jobs: usize) -> Vec<Vec<String>> {
    let mut sorted = names.to_vec();
    sorted.sort_by(|a, b| cost(b).total_cmp(&cost(a)));
    let mut groups: Vec<(f64, Vec<String>)> = vec![(0.0, Vec::new()); jobs.min(names.len())];
    for n in sorted {
        let g = groups
            .iter_mut()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("at least one group");
        g.0 += cost(&n);
        g.1.push(n);
    }
    groups
        .into_iter()
        .map(|(_, g)| g)
        .filter(|g| !g.is_empty())
        .collect()
}

/// Runs the controllers in worker processes and merges their reports into `out`.
fn run_workers(
    controllers: &[String],
    jobs: usize,
    out: &std::path::Path,
) -> Result<lbmpc::experiment::Summary, (String, u8)> {
    let fail = |m: String| (m, 1u8);
    std::fs::create_dir_all(out).map_err(|e| (format!("--out {}: {e}", out.display()), 2))?;
    let exe = std::env::current_exe().map_err(|e| fail(e.to_string()))?;
    // The worker arguments: ours without --controllers, --out and --jobs.
    let mut base = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let (flag, inline) = match a.split_once('=') {
            Some((f, _)) => (f.to_string(), true),
            None => (a.clone(), false),
        };
        if ["--controllers", "--out", "--jobs"].contains(&flag.as_str()) {
            if !inline {
                it.next();
            }
            continue;
        }
        base.push(a);
    }
    let groups = partition(controllers, jobs);
    let mut children = Vec::new();
    for (i, g) in groups.iter().enumerate() {
        let dir = out.join(format!(".worker-{i}"));
        let log = std::fs::File::create(out.join(format!(".worker-{i}.log")))
            .map_err(|e| fail(e.to_string()))?;
        let child = std::process::Command::new(&exe)
            .args(&base)
            .arg("--controllers")
            .arg(g.join(","))
            .arg("--out")
            .arg(&dir)
            .arg("--jobs")
            .arg("1")
            .stdout(std::process::Stdio::null())
            .stderr(log)
            .spawn()
            .map_err(|e| fail(format!("starting worker {i}: {e}")))?;
        eprintln!(
            "worker {i}: {} (log {})",
            g.join(", "),
            out.join(format!(".worker-{i}.log")).display()
        );
        children.push((i, dir, child));
    }
    let mut parts = Vec::new();
    let mut worst = 0u8;
    for (i, dir, mut child) in children {
        let status = child.wait().map_err(|e| fail(e.to_string()))?;
        let code = status.code().unwrap_or(1) as u8;
        worst = worst.max(code);
        let path = dir.join(SUMMARY_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let s: lbmpc::experiment::Summary = serde_json::from_str(&text)
                    .map_err(|e| fail(format!("{}: {e}", path.display())))?;
                for c in s.controllers.values() {
                    let _ = std::fs::rename(dir.join(&c.csv), out.join(&c.csv));
                }
                for name in s.errors.keys() {
                    let csv = format!("{name}.csv");
                    let _ = std::fs::rename(dir.join(&csv), out.join(&csv));
                }
                parts.push(s);
            }
            Err(e) if code == 2 => {
                return Err((
                    format!("worker {i} refused its input ({e}); see its log"),
                    2,
                ))
            }
            Err(e) => return Err(fail(format!("worker {i}: {}: {e}", path.display()))),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let summary = lbmpc::experiment::Summary::merge(parts, controllers)
        .ok_or_else(|| fail("no worker ran".into()))?;
    summary
        .write(&out.join(SUMMARY_FILE))
        .map_err(|e| fail(e.to_string()))?;
    if worst == 2 {
        return Err(("a worker refused its input; see its log".into(), 2));
    }
    Ok(summary)
}

fn parse_month_day(s: &str) -> Result<MonthDay, String> {
    s.parse::<MonthDay>().map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut hooks = ExperimentHooks {
        progress: Box::new(TerminalBar::new()),
        ..ExperimentHooks::default()
    };
    let cfg = ExperimentConfig {
        weather: args
            .weather
            .map_or(WeatherSource::Embedded, WeatherSource::Epw),
        building: args
            .building
            .map_or(BuildingSource::Office5, BuildingSource::Json),
        controllers: args
            .controllers
            .unwrap_or_else(|| hooks.registry.names())
            .into_iter()
            .map(|c| c.trim().to_string())
            .collect(),
        id_days: args.id_days,
        control_days: args.control_days,
        control_start: args.control_start,
        seed: args.seed,
        out_dir: args.out,
        dump_instances: args.dump_instances.map(|dir| InstanceDump {
            dir,
            every: args.every as usize,
        }),
        ..ExperimentConfig::default()
    };
    let clock = Instant::now();
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |j| j as usize,
    );
    let result = if jobs > 1 && cfg.controllers.len() > 1 {
        // Check the names and the scenario here, so bad input fails before any worker runs.
        for name in &cfg.controllers {
            if let Err(e) = hooks.registry.check(name) {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
        if let Err(e) = cfg.validate() {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        // And the files: a worker's refusal could only point at its log.
        if let Err(e) = cfg.weather.load().and_then(|_| cfg.building.load()) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        match run_workers(&cfg.controllers, jobs, &cfg.out_dir) {
            Ok(s) => Ok(s),
            Err((msg, code)) => {
                eprintln!("error: {msg}");
                return ExitCode::from(code);
            }
        }
    } else {
        run_experiment(&cfg, &mut hooks)
    };
    match result {
        Ok(summary) => {
            let sc = &summary.scenario;
            println!(
                "{} on {}; pre-control `{}` over the {} d before {}; control {} d; seed {}",
                sc.building,
                sc.weather_source,
                sc.pre_control,
                sc.pre_control_days,
                sc.control_start,
                sc.control_days,
                sc.seed
            );
            print!("{}", summary.table());
            println!(
                "wrote {} and {} CSV file(s) in {:.1} s",
                cfg.out_dir.join(SUMMARY_FILE).display(),
                summary.controllers.len(),
                clock.elapsed().as_secs_f64()
            );
            if summary.errors.is_empty() {
                ExitCode::SUCCESS
            } else {
                for (name, f) in &summary.errors {
                    eprintln!("error: controller `{name}` failed: {}", f.error);
                }
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if is_input(&e) { 2 } else { 1 })
        }
    }
}

fn is_input(e: &ExperimentError) -> bool {
    e.is_input_error()
}
