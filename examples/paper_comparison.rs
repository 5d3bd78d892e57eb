//! The paper's comparison (DESIGN.md §10): a pre-control phase up to the control start,
//! then each controller over the control period from the same plant state and noise.
//! Prints a KPI table and writes `summary.json` and `<controller>.csv` into `--out`.
//!
//! ```text
//! cargo run --release --example paper_comparison -- [--weather FILE.epw]
//!     [--building FILE.json] [--controllers rbc,rbc-reset] [--id-days 4]
//!     [--control-days 7] [--control-start 06-05] [--seed 1] [--out results]
//! ```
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
    /// Days of identification before the control start (0: a 4-day RBC warm-up instead).
    #[arg(long, default_value_t = 4)]
    id_days: u32,
    /// Days of the control period.
    #[arg(long, default_value_t = 7)]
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
    match run_experiment(&cfg, &mut hooks) {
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
