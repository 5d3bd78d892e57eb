//! The paper's comparison (docs/design.md §10): a pre-control phase up to the control start,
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
//! `--weather` takes any EnergyPlus file; the repository carries the Miami and Tampa TMY3
//! files in `data/weather/` (e.g. `--weather data/weather/USA_FL_Miami.Intl.AP.722020_TMY3.epw`).
//!
//! Fault injection (issue 9; every controller's control period, seeded by `--seed`, so
//! worker processes inject the same faults): `--faults moderate` switches every fault on
//! at a moderate rate, and each flag below sets (or overrides) one fault:
//!
//! | flag | fault | moderate |
//! |---|---|---|
//! | `--fault-dropout P` | each sensor reading missing (NaN) with probability P | 0.01 |
//! | `--fault-stuck P` `--fault-stuck-samples S` | a random sensor sticks at its value for S samples (default 24), P per sample | 1/576 |
//! | `--fault-spike P` `--fault-spike-k K` | each reading ±K (default 5 K) with probability P | 0.005 |
//! | `--fault-t-amb-bias K` `--fault-t-amb-noise K` | ambient forecast (nodes 1..N) bias and Gaussian noise | 1, 0.5 |
//! | `--fault-gains F` | internal-gain forecast ×(1 ± F) per zone and day | 0.3 |
//! | `--fault-valve P` `--fault-valve-samples S` | a random reheat valve seizes where it is for S samples (default 72), P per sample | 1/1152 |
//! | `--fault-solver P` `--fault-solver-iterations N` | each MHE and MPC solve limited to N Ipopt iterations (default 2) with probability P | 0.05 |
//!
//! `--mhe-defences auto|off|recommended|all` chooses the estimator's defences
//! (`recommended`: innovation gate, stuck-sensor detection and the parameter-update
//! guard; `all` adds the pseudo-Huber loss; `off`: none, bit-identical to the estimator
//! before them; `auto`, the default: `recommended` when a fault is injected, else `off`). The 30-day run of issue 9 is
//! `paper_comparison --controllers lbmpc --control-days 30 --faults moderate`.
//! `summary.json` then has a `faults` section per controller: what was injected and
//! what the defences did.
//!
//! Exit codes: 0 success, 1 a controller or the run failed (finished controllers are
//! still in the summary), 2 bad input (flags, files, controller names).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use lbmpc::adaptive::{
    control_pp_for, BackoffChoice, OfflineStart, CONTROL_PP_LEAD_SHARE_DEFAULT, HIDDEN_DEFAULT,
    LATE_HORIZON_DEFAULT, MONOTONE_SETPOINTS_DEFAULT,
};
use lbmpc::excitation::ExcitationRange;
use lbmpc::experiment::{
    run_experiment, BuildingSource, Console, ControllerSetup, EventSink, ExperimentConfig,
    ExperimentError, ExperimentHooks, FaultConfig, InstanceDump, LbmpcController,
    MheIdentification, MonthDay, Progress, ProgressEvent, SupervisoryController, Tee,
    WeatherSource, WorkerBoard, SUMMARY_FILE,
};
use lbmpc::identification::BmsLog;
use lbmpc::mhe::{IdleHold, MheDefences, MheSettings, TransitionMemory};
use lbmpc::model::learned::ParamGroup;
use lbmpc::model::{CoolingInput, MapForm, ZoneForm};
use lbmpc::mpc::MpcSettings;
use lbmpc::nlp::LinearSolver;

/// Compare supervisory HVAC controllers on the paper's experiment.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// EnergyPlus weather file, e.g. data/weather/USA_FL_Miami.Intl.AP.722020_TMY3.epw
    /// (default: the embedded typical June, Miami).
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
    /// LBMPC's comfort back-off: K (it plans for the band narrowed by this on each side;
    /// default 0.05), or `earned` (per horizon step and side, the 90 % quantile of its own
    /// plans' zone-prediction errors over the last day, the constant until it knows enough;
    /// docs/design.md §10.4), `earned:Q` (the same at quantile Q) or `earned:Q:S` (nodes
    /// past step S take step S's errors; `earned:0.9:1` is one back-off from the one-step
    /// errors).
    #[arg(long, value_name = "K|earned[:Q[:S]]")]
    lbmpc_backoff: Option<BackoffChoice>,
    /// LBMPC's tie-break weight toward a high cooling setpoint, kWh per K per interval
    /// (`MpcSettings::t_cs_tiebreak_kwh_per_k`; docs/design.md §8.3).
    #[arg(long, value_name = "W", value_parser = parse_non_negative)]
    lbmpc_tcs_tiebreak: Option<f64>,
    /// LBMPC applies the highest cooling setpoint whenever its plan asks for the coil all but
    /// off: T_cs above the mixed air and the model's next T_sc within K of it
    /// (`AdaptiveSettings::coil_off_margin_k`; docs/design.md §8.1; default off).
    #[arg(long, value_name = "K", value_parser = parse_non_negative)]
    lbmpc_coil_off_margin: Option<f64>,
    /// Only redraw the figures from the results already in --out (no simulation).
    #[arg(long)]
    plot_only: bool,
    /// Worker processes, each running some of the controllers (default: the number of
    /// cores). Ipopt solves are serialised within a process, so parallel controllers need
    /// processes; every worker replays the same seeded pre-control phase.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    jobs: Option<u64>,
    /// Seconds between progress lines when stderr is not a terminal (a log, a pipe); in a
    /// terminal the bars are live.
    #[arg(long, default_value_t = 30.0, value_name = "S", value_parser = parse_seconds)]
    progress_every: f64,
    /// Internal: this process is a worker; progress events go to stdout for the parent.
    #[arg(long, hide = true)]
    progress_events: bool,
    /// Internal: another worker runs the identification's estimates; this one, if none of
    /// its controllers uses them, only drives the plant through the identification days.
    #[arg(long, hide = true)]
    skip_unused_estimates: bool,
    /// Fault preset: `none` (default) or `moderate` (every fault on; see above).
    #[arg(long, default_value = "none", value_parser = ["none", "moderate"])]
    faults: String,
    /// Probability per reading of a missing (NaN) sensor value.
    #[arg(long, value_name = "P")]
    fault_dropout: Option<f64>,
    /// Probability per sample that a random sensor sticks.
    #[arg(long, value_name = "P")]
    fault_stuck: Option<f64>,
    /// Length of a stuck-sensor episode, samples.
    #[arg(long, value_name = "S")]
    fault_stuck_samples: Option<usize>,
    /// Probability per reading of an outlier spike.
    #[arg(long, value_name = "P")]
    fault_spike: Option<f64>,
    /// Size of a spike, K (random sign).
    #[arg(long, value_name = "K")]
    fault_spike_k: Option<f64>,
    /// Bias of the ambient-temperature forecast, K.
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    fault_t_amb_bias: Option<f64>,
    /// Standard deviation of the ambient forecast's noise, K.
    #[arg(long, value_name = "K")]
    fault_t_amb_noise: Option<f64>,
    /// Internal-gain forecast off by this fraction (±, per zone and day).
    #[arg(long, value_name = "F")]
    fault_gains: Option<f64>,
    /// Probability per sample that a random reheat valve seizes.
    #[arg(long, value_name = "P")]
    fault_valve: Option<f64>,
    /// Length of a seized-valve episode, samples.
    #[arg(long, value_name = "S")]
    fault_valve_samples: Option<usize>,
    /// Fraction of the MHE and MPC solves run with a tiny iteration limit.
    #[arg(long, value_name = "P")]
    fault_solver: Option<f64>,
    /// That iteration limit.
    #[arg(long, value_name = "N")]
    fault_solver_iterations: Option<u32>,
    /// The learned model's supply-air maps (docs/design.md §5): bounded (default), zone-aware or
    /// paper.
    #[arg(long, default_value_t = MapForm::Bounded)]
    form: MapForm,
    /// The learned zone (docs/design.md §5.2): two-node (default; air plus an unmeasured
    /// thermal mass, facade irradiance) or one-node (the paper's).
    #[arg(long, default_value_t = ZoneForm::default())]
    zone: ZoneForm,
    /// What the cooling network sees of the setpoint (docs/design.md §5.4): setpoint
    /// (default, T_cs itself, the paper's) or capped-setpoint (smin(T_cs, T_mix): every
    /// setpoint above the mixed air means coil off; pair it with LBMPC's T_cs tie-break).
    #[arg(long, default_value_t = CoolingInput::default())]
    cooling_input: CoolingInput,
    /// Keep every network non-decreasing in its setpoint (docs/design.md §5.3): a higher
    /// T_cs never cools more, a higher T_zs,i never reheats less (the default; `false`:
    /// unconstrained weights, as in the paper).
    #[arg(long, default_value_t = MONOTONE_SETPOINTS_DEFAULT, action = clap::ArgAction::Set)]
    monotone_setpoints: bool,
    /// Hidden tanh neurons per network of the learned model (docs/design.md §5.3), 1-16
    /// (default 5; the paper's 3).
    #[arg(long, default_value_t = HIDDEN_DEFAULT as u16,
          value_parser = clap::value_parser!(u16).range(1..=lbmpc::model::mlp::MAX_HIDDEN as i64))]
    hidden: u16,
    /// The identification's T_cs excitation (docs/design.md §10.1), which is also LBMPC's
    /// T_cs range: wide (default, 11-30 °C, the MPC's whole range) or paper (11-24 °C).
    #[arg(long, default_value_t = ExcitationRange::Wide)]
    excitation: ExcitationRange,
    /// Offline start: fit the learned model to this CSV of historical BMS samples (a
    /// trajectory or identification CSV of an earlier run, or your own with the same
    /// columns) before identification, instead of starting from random parameters.
    #[arg(long, value_name = "FILE.csv")]
    offline_start: Option<PathBuf>,
    /// With --offline-start: replays of the log through the MHE.
    #[arg(long, default_value_t = 2, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=20))]
    offline_passes: u64,
    /// The estimator's defences: auto (recommended with faults, else off), off,
    /// recommended (gate, stuck detection, guard) or all (plus the pseudo-Huber loss).
    #[arg(long, value_enum, default_value_t = DefencesFlag::Auto)]
    mhe_defences: DefencesFlag,
    /// The MHE's arrival-cost weight on the mass temperatures T_m (two-node zone), K⁻²
    /// (default 10, docs/design.md §7.5).
    #[arg(long, value_name = "W", value_parser = px_weight)]
    mhe_px_mass: Option<f64>,
    /// The MHE's weight Pp on one parameter group's relative change per window,
    /// GROUP=W with GROUP c, u, a, nn, cm, uam or fq (zone capacitances, conductances,
    /// apertures, network weights, and the two-node zone's mass capacitances, air-mass
    /// conductances, gain shares; defaults in docs/design.md §7.5); repeatable.
    #[arg(long, value_name = "GROUP=W", value_parser = pp_assignment)]
    mhe_pp: Vec<(ParamGroup, f64)>,
    /// The same weights once LBMPC has taken over, GROUP=W, repeatable: they start as
    /// --mhe-pp's with c at 1000 (docs/design.md §7.5; `c=100` keeps the identification's).
    #[arg(long, value_name = "GROUP=W", value_parser = pp_assignment)]
    mhe_control_pp: Vec<(ParamGroup, f64)>,
    /// The share of identification, at its end, that already runs with --mhe-control-pp's
    /// weights, in [0, 1] (docs/design.md §7.5; 0: from the first LBMPC sample on).
    #[arg(long, value_name = "S", default_value_t = CONTROL_PP_LEAD_SHARE_DEFAULT, value_parser = unit_share)]
    mhe_control_pp_lead: f64,
    /// The MHE holds a network whose coil is idle over the window: its Pp times F (1: off),
    /// a coil being idle when its measured temperature change stays below K (default 1 K);
    /// F or F:K (docs/design.md §7.5).
    #[arg(long, value_name = "F[:K]")]
    mhe_idle_hold: Option<IdleHold>,
    /// The MHE also fits the cooling map to remembered past transitions, two per 1 K of
    /// T_cs from 11 to 30 °C, at weight W each, K⁻² (default 12.5; 0: off; docs/design.md
    /// §7.5).
    #[arg(long, value_name = "W", value_parser = px_weight)]
    mhe_memory: Option<f64>,
    /// The MHE's window M, samples (default 24, 2 h; docs/design.md §7.1).
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u64).range(1..=10_000))]
    mhe_horizon: Option<u64>,
    /// The MHE's window over the last --mhe-control-pp-lead of identification, samples
    /// (default 48, 4 h; the control phase runs --mhe-horizon; docs/design.md §7.1; give
    /// --mhe-horizon's value to keep one window throughout).
    #[arg(long, value_name = "M", default_value_t = LATE_HORIZON_DEFAULT as u64, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    mhe_late_horizon: u64,
    /// Ipopt's linear solver for the solves whose settings name none, i.e. the MPCs':
    /// rust-ldl (this crate's sparse LDLᵀ, the default) or mumps (Debian's Ipopt
    /// default); ma57, ma86, ma97 or pardiso where Ipopt finds them. The MHE's settings
    /// name MUMPS, faster on its dense parameter block.
    #[arg(long, default_value = "rust-ldl", value_name = "NAME")]
    linear_solver: LinearSolver,
}

/// An arrival-cost weight: finite and >= 0.
fn px_weight(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(w) if w.is_finite() && w >= 0.0 => Ok(w),
        _ => Err(format!("`{v}` is not a weight (finite, >= 0)")),
    }
}

/// A share in [0, 1].
fn unit_share(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(s) if (0.0..=1.0).contains(&s) => Ok(s),
        _ => Err(format!("`{v}` is not a share in [0, 1]")),
    }
}

/// `--mhe-pp GROUP=W`: a parameter group by its short name and a weight (finite, >= 0).
fn pp_assignment(v: &str) -> Result<(ParamGroup, f64), String> {
    let (name, w) = v
        .split_once('=')
        .ok_or_else(|| format!("`{v}` is not GROUP=W"))?;
    let group = match name {
        "c" => ParamGroup::Capacitance,
        "u" => ParamGroup::Conductance,
        "a" => ParamGroup::Aperture,
        "nn" => ParamGroup::Network,
        "cm" => ParamGroup::MassCapacitance,
        "uam" => ParamGroup::MassCoupling,
        "fq" => ParamGroup::GainShare,
        _ => {
            return Err(format!(
                "`{name}` is not a parameter group (c, u, a, nn, cm, uam or fq)"
            ))
        }
    };
    Ok((group, px_weight(w)?))
}

/// The values of `--mhe-defences`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum DefencesFlag {
    Auto,
    Off,
    Recommended,
    All,
}

impl Args {
    /// The fault configuration of the flags.
    fn fault_config(&self) -> FaultConfig {
        let mut f = if self.faults == "moderate" {
            FaultConfig::moderate()
        } else {
            FaultConfig::default()
        };
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut f.dropout_rate, self.fault_dropout);
        set(&mut f.stuck_rate, self.fault_stuck);
        set(&mut f.spike_rate, self.fault_spike);
        set(&mut f.spike_k, self.fault_spike_k);
        set(&mut f.forecast_t_amb_bias_k, self.fault_t_amb_bias);
        set(&mut f.forecast_t_amb_noise_k, self.fault_t_amb_noise);
        set(&mut f.forecast_gains_error, self.fault_gains);
        set(&mut f.valve_stuck_rate, self.fault_valve);
        set(&mut f.solver_failure_rate, self.fault_solver);
        if let Some(v) = self.fault_stuck_samples {
            f.stuck_samples = v;
        }
        if let Some(v) = self.fault_valve_samples {
            f.valve_stuck_samples = v;
        }
        if let Some(v) = self.fault_solver_iterations {
            f.solver_failure_iterations = v;
        }
        f
    }

    /// The estimator's defences of `--mhe-defences`.
    fn defences(&self) -> MheDefences {
        match self.mhe_defences {
            DefencesFlag::Off => MheDefences::off(),
            DefencesFlag::Recommended => MheDefences::recommended(),
            DefencesFlag::All => MheDefences::all(),
            DefencesFlag::Auto if self.fault_config().is_active() => MheDefences::recommended(),
            DefencesFlag::Auto => MheDefences::off(),
        }
    }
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

/// Moves the CSV files of a worker's directory into `out` (every worker writes the same
/// identification trace, up to its timing column; the last one moved stays).
fn move_csvs(dir: &std::path::Path, out: &std::path::Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "csv") {
            let _ = std::fs::rename(&p, out.join(e.file_name()));
        }
    }
}

/// Runs the controllers in worker processes and merges their reports into `out`.
fn run_workers(
    controllers: &[String],
    uses_handoff: &dyn Fn(&str) -> bool,
    jobs: usize,
    out: &std::path::Path,
    every: Duration,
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
        if [
            "--controllers",
            "--out",
            "--jobs",
            "--progress-events",
            "--skip-unused-estimates",
        ]
        .contains(&flag.as_str())
        {
            if flag == "--progress-events" || flag == "--skip-unused-estimates" {
                continue;
            }
            if !inline {
                it.next();
            }
            continue;
        }
        base.push(a);
    }
    let groups = partition(controllers, jobs);
    // One worker identifies; the others drive the plant through the same days without the
    // MHE (the excitation is open loop, so they reach the same control start).
    let skip = controllers.iter().any(|c| uses_handoff(c));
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
            .arg("--progress-events")
            .args(skip.then_some("--skip-unused-estimates"))
            .stdout(std::process::Stdio::piped())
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
    let statuses = watch_workers(&mut children, &groups, every)?;
    let mut parts = Vec::new();
    let mut worst = 0u8;
    for ((i, dir, _), status) in children.into_iter().zip(statuses) {
        let code = status.code().unwrap_or(1) as u8;
        worst = worst.max(code);
        let path = dir.join(SUMMARY_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let s: lbmpc::experiment::Summary = serde_json::from_str(&text)
                    .map_err(|e| fail(format!("{}: {e}", path.display())))?;
                // Every CSV the worker wrote, finished or not (a worker that died keeps
                // the rows it had).
                move_csvs(&dir, out);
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
        if status.success() {
            let _ = std::fs::remove_dir_all(&dir);
        } else {
            move_csvs(&dir, out);
            eprintln!(
                "worker {i} failed; what it wrote stays in {}",
                dir.display()
            );
        }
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

/// Shows the workers' progress (one line or bar each) until every one has exited, and
/// returns their exit statuses in order. Each worker's stdout is read by a thread of its
/// own; the lines that are not progress events are dropped.
fn watch_workers(
    children: &mut [(usize, PathBuf, std::process::Child)],
    groups: &[Vec<String>],
    every: Duration,
) -> Result<Vec<std::process::ExitStatus>, (String, u8)> {
    use std::io::BufRead;
    let names: Vec<(String, usize)> = groups
        .iter()
        .enumerate()
        .map(|(i, g)| (format!("worker {i} ({})", g.join(", ")), g.len() + 1))
        .collect();
    let mut board = WorkerBoard::stderr(&names, every);
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Option<ProgressEvent>)>();
    for (i, _, child) in children.iter_mut() {
        let Some(stdout) = child.stdout.take() else {
            continue;
        };
        let (tx, i) = (tx.clone(), *i);
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(e) = ProgressEvent::from_line(&line) {
                    if tx.send((i, Some(e))).is_err() {
                        return;
                    }
                }
            }
            // End of the worker's output: it exited (or closed stdout).
            let _ = tx.send((i, None));
        });
    }
    drop(tx);
    let mut statuses: Vec<Option<std::process::ExitStatus>> = vec![None; children.len()];
    loop {
        match rx.recv_timeout(Duration::from_millis(500)) {
            Ok((i, Some(e))) => board.update(i, e),
            Ok((i, None)) => {
                let status = children[i].2.wait().map_err(|e| (e.to_string(), 1))?;
                board.exited(i, status.success());
                statuses[i] = Some(status);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => board.tick(),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    // A worker whose reader thread could not start (no stdout) is waited for here.
    statuses
        .into_iter()
        .zip(children.iter_mut())
        .map(|(s, (_, _, child))| match s {
            Some(s) => Ok(s),
            None => child.wait().map_err(|e| (e.to_string(), 1)),
        })
        .collect()
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v < 1e6 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds in (0, 1e6)")),
    }
}

fn parse_non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a finite number >= 0")),
    }
}

fn parse_month_day(s: &str) -> Result<MonthDay, String> {
    s.parse::<MonthDay>().map_err(|e| e.to_string())
}

/// Writes `table.md` and draws the figures of `summary` into `out`; a failure is
/// reported, the results stay.
fn figures(out: &std::path::Path, summary: &lbmpc::experiment::Summary) -> bool {
    let table = out.join("table.md");
    if let Err(e) = std::fs::write(&table, summary.markdown()) {
        eprintln!("error: {}: {e}", table.display());
        return false;
    }
    println!("wrote {}", table.display());
    match lbmpc::graphics::write_figures(out, summary) {
        Ok(paths) => {
            for p in paths {
                println!("wrote {}", p.display());
            }
            true
        }
        Err(e) => {
            eprintln!("error: figures: {e}");
            false
        }
    }
}

/// `--plot-only`: redraws the figures of the run in `out`.
fn plot_only(out: &std::path::Path) -> ExitCode {
    let path = out.join(SUMMARY_FILE);
    let summary: lbmpc::experiment::Summary = match std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    if figures(out, &summary) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.linear_solver.set_default();
    if args.plot_only {
        return plot_only(&args.out);
    }
    let faults = args.fault_config();
    let defences = args.defences();
    let form = args.form;
    let (offline_path, offline_passes) = (args.offline_start.clone(), args.offline_passes);
    let every = Duration::from_secs_f64(args.progress_every);
    let progress: Box<dyn Progress> = if args.progress_events {
        // A worker: plain lines into its log, events to the parent (at most one a second).
        Box::new(Tee(
            Console::plain(every),
            EventSink::new(std::io::stdout(), Duration::from_secs(1)),
        ))
    } else {
        Box::new(Console::new().every(every))
    };
    let mut hooks = ExperimentHooks {
        progress,
        ..ExperimentHooks::default()
    };
    if args.lbmpc_backoff.is_some()
        || args.lbmpc_tcs_tiebreak.is_some()
        || args.lbmpc_coil_off_margin.is_some()
    {
        let defaults = LbmpcController::default_settings();
        let (rule, k) = args
            .lbmpc_backoff
            .unwrap_or(BackoffChoice::Constant(defaults.comfort_backoff_k))
            .rule_and_k(defaults.comfort_backoff_k);
        let settings = MpcSettings {
            comfort_backoff_k: k,
            t_cs_tiebreak_kwh_per_k: args
                .lbmpc_tcs_tiebreak
                .unwrap_or(defaults.t_cs_tiebreak_kwh_per_k),
            ..defaults
        };
        let coil_off_margin = args.lbmpc_coil_off_margin;
        hooks.registry.register_using_handoff(
            "lbmpc",
            Box::new(move |s: &ControllerSetup<'_>| {
                let mut lbmpc = LbmpcController::new(s, settings.clone())?.with_backoff(rule)?;
                if let Some(m) = coil_off_margin {
                    lbmpc = lbmpc.with_coil_off_margin(m)?;
                }
                Ok(Box::new(lbmpc) as Box<dyn SupervisoryController>)
            }),
        );
    }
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
        faults,
        skip_unused_estimates: args.skip_unused_estimates,
        ..ExperimentConfig::default()
    };
    let offline = match offline_start(offline_path.as_deref(), offline_passes, &cfg) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mhe = {
        let mut mhe = MheSettings {
            defences,
            ..MheSettings::learned()
        };
        if let Some(w) = args.mhe_px_mass {
            mhe.px.mass = w;
        }
        for &(group, w) in &args.mhe_pp {
            *mhe.pp.get_mut(group) = w;
        }
        if let Some(hold) = args.mhe_idle_hold {
            mhe.idle_hold = hold;
        }
        if let Some(m) = args.mhe_horizon {
            mhe.horizon = m as usize;
        }
        if let Some(w) = args.mhe_memory {
            mhe.memory = TransitionMemory::with_weight(w);
        }
        mhe
    };
    let mut control_pp = control_pp_for(&mhe.pp);
    for &(group, w) in &args.mhe_control_pp {
        *control_pp.get_mut(group) = w;
    }
    hooks.identification = Some(Box::new(MheIdentification {
        form,
        zone: args.zone,
        cooling_input: args.cooling_input,
        monotone_setpoints: args.monotone_setpoints,
        hidden: usize::from(args.hidden),
        settings: mhe,
        control_pp: Some(control_pp),
        control_pp_lead_share: args.mhe_control_pp_lead,
        late_horizon: Some(args.mhe_late_horizon as usize),
        excitation: args.excitation.settings(),
        offline,
    }));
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
        let uses_handoff = |c: &str| hooks.registry.uses_handoff(c);
        match run_workers(&cfg.controllers, &uses_handoff, jobs, &cfg.out_dir, every) {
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
            // Only what happened: a fault-free run prints no fault or defence lines.
            for (name, f) in &summary.faults {
                if f.injected != Default::default() {
                    println!(
                        "{name} faults: {}",
                        serde_json::to_string(&f.injected).unwrap_or_default()
                    );
                }
                if let Some(d) = f.defences.as_ref().filter(|d| **d != Default::default()) {
                    println!(
                        "{name} defences: {}",
                        serde_json::to_string(d).unwrap_or_default()
                    );
                }
            }
            println!(
                "wrote {} and {} CSV file(s) in {:.1} s",
                cfg.out_dir.join(SUMMARY_FILE).display(),
                summary.controllers.len(),
                clock.elapsed().as_secs_f64()
            );
            let drawn = figures(&cfg.out_dir, &summary);
            if summary.errors.is_empty() && drawn {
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

/// Reads the `--offline-start` log for the building of `cfg` (bad input: exit 2).
fn offline_start(
    path: Option<&std::path::Path>,
    passes: u64,
    cfg: &ExperimentConfig,
) -> Result<Option<OfflineStart>, String> {
    let Some(path) = path else {
        return Ok(None);
    };
    let building = cfg.building.load().map_err(|e| e.to_string())?;
    let zones: Vec<String> = building.zones.iter().map(|z| z.name.clone()).collect();
    let log = BmsLog::read(path, &zones, cfg.dt_s()).map_err(|e| e.to_string())?;
    Ok(Some(OfflineStart {
        log,
        passes: passes as usize,
    }))
}

fn is_input(e: &ExperimentError) -> bool {
    e.is_input_error()
}
