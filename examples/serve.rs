//! The adaptive controller as a service: JSON lines on stdin (one BMS sample every
//! 5 minutes), JSON lines on stdout (one reply each: setpoints, their source, the solves,
//! warnings), its whole state in `--state FILE` after every answer, so that it resumes after
//! a crash or a `kill -9` without losing its model or answering a sample differently.
//! The protocol and the crash rules are in docs/service.md.
//!
//! ```text
//! cargo run --release --example serve -- --state controller.json < requests.jsonl
//! ```
//!
//! Exit codes: 0 at the end of the input, 2 for a bad flag, building, weather or state
//! file (corrupt, another version, another building; the file is kept), 1 if standard
//! output fails.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, BackoffChoice};
use lbmpc::building::Building;
use lbmpc::excitation::ExcitationRange;
use lbmpc::mhe::MheDefences;
use lbmpc::model::ZoneForm;
use lbmpc::nlp::LinearSolver;
use lbmpc::service::{Service, Start};
use lbmpc::site::Site;
use lbmpc::weather::Weather;

#[derive(Parser, Debug)]
#[command(about = "The adaptive controller as a JSON-lines service (docs/service.md)")]
struct Args {
    /// The state file: loaded at start when it exists, replaced after every answer.
    /// Without it nothing survives the process.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// The building description (default: the built-in five-zone office).
    #[arg(long, value_name = "FILE.json")]
    building: Option<PathBuf>,
    /// The weather (EPW) the forecasts are built from when a request brings none
    /// (default: the embedded typical June, Miami).
    #[arg(long, value_name = "FILE.epw")]
    weather: Option<PathBuf>,
    /// Seed of the random starting parameters and of the multisine's phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Identification samples (the multisine) before the MPC takes over; 1152 = 4 days.
    #[arg(long, default_value_t = 1152, value_name = "N")]
    identify_samples: usize,
    /// The learned zone model.
    #[arg(long, default_value_t = ZoneForm::default())]
    zone: ZoneForm,
    /// The identification's excitation range.
    #[arg(long, default_value_t = ExcitationRange::Wide)]
    excitation: ExcitationRange,
    /// The comfort back-off: a constant in K, or `earned[:Q[:S]]` (from the plans' own
    /// errors, at quantile Q, default 0.9; nodes past step S take step S's errors).
    #[arg(long, value_name = "K|earned[:Q[:S]]")]
    backoff: Option<BackoffChoice>,
    /// The estimator's defences against bad data (docs/design.md §7): recommended (the
    /// default here: a service meets stuck, spiking and missing sensors, and over 30 June
    /// days they halved LBMPC's discomfort even without faults; docs/results.md), off (the
    /// MHE as the paper writes it) or all.
    #[arg(long, default_value = "recommended", value_parser = ["off", "recommended", "all"])]
    mhe_defences: String,
    /// Ipopt's linear solver.
    #[arg(long, default_value = "rust-ldl", value_name = "NAME")]
    linear_solver: LinearSolver,
}

impl Args {
    /// The settings of a fresh controller (a resumed one keeps its own).
    fn settings(&self) -> AdaptiveSettings {
        let mut s = AdaptiveSettings {
            zone: self.zone,
            ..AdaptiveSettings::default()
        };
        s.identification.samples = self.identify_samples;
        s.mhe.defences = match self.mhe_defences.as_str() {
            "off" => MheDefences::off(),
            "all" => MheDefences::all(),
            _ => MheDefences::recommended(),
        };
        s.identification.excitation =
            lbmpc::adaptive::Excitation::Multisine(self.excitation.settings());
        if let Some(b) = self.backoff {
            (s.backoff, s.mpc.comfort_backoff_k) = b.rule_and_k(s.mpc.comfort_backoff_k);
        }
        s
    }
}

/// glibc keeps freed memory at the top of its heap: over a month of samples the resident
/// set climbed 118.6 → 131.7 MiB in steps while nothing leaked (valgrind: 0 bytes lost),
/// and with these two thresholds it held at 102-104 MiB over the same first week with
/// identical setpoints (docs/results.md, "The service"). Trim at every free, and give
/// blocks over 64 KiB their own mapping so that freeing them returns them.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn return_freed_memory() {
    const M_TRIM_THRESHOLD: i32 = -1;
    const M_MMAP_THRESHOLD: i32 = -3;
    extern "C" {
        fn mallopt(param: i32, value: i32) -> i32;
    }
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts.
    unsafe {
        mallopt(M_TRIM_THRESHOLD, 0);
        mallopt(M_MMAP_THRESHOLD, 64 * 1024);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn return_freed_memory() {}

fn main() -> ExitCode {
    return_freed_memory();
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    args.linear_solver.set_default();
    let building = match &args.building {
        Some(path) => match Building::from_json_file(path) {
            Ok(b) => b,
            Err(e) => return refuse(e),
        },
        None => Building::office5(),
    };
    let weather = match &args.weather {
        Some(path) => match Weather::from_epw(path) {
            Ok(w) => w,
            Err(e) => return refuse(e),
        },
        None => Weather::embedded_june_miami(),
    };
    let site = match Site::new(weather, building.clone()) {
        Ok(s) => s,
        Err(e) => return refuse(e),
    };
    let fresh = || AdaptiveController::new(&building, args.settings(), args.seed);
    let mut service = match &args.state {
        Some(path) => match Service::open(site, path, fresh) {
            Ok((service, start)) => {
                match start {
                    Start::Fresh => eprintln!("serve: no {}: a fresh controller", path.display()),
                    Start::Resumed {
                        samples,
                        last_t_s,
                        removed_temp,
                    } => eprintln!(
                        "serve: resumed from {} after {samples} samples (last answered t_s = \
                         {last_t_s:?}){}",
                        path.display(),
                        if removed_temp {
                            "; removed the temporary file of an interrupted write"
                        } else {
                            ""
                        }
                    ),
                }
                service
            }
            Err(e) => return refuse(e),
        },
        None => match fresh()
            .map_err(Into::into)
            .and_then(|c| Service::new(site, c))
        {
            Ok(s) => s,
            Err(e) => return refuse::<lbmpc::service::ServiceError>(e),
        },
    };
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut buf = Vec::new();
    loop {
        buf.clear();
        match input.read_until(b'\n', &mut buf) {
            Ok(0) => return ExitCode::SUCCESS,
            Ok(_) => {}
            Err(e) => {
                eprintln!("serve: reading standard input: {e}");
                return ExitCode::FAILURE;
            }
        }
        // Not UTF-8 is malformed JSON like any other (the replacement characters fail it).
        let line = String::from_utf8_lossy(&buf);
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let reply = service.handle_line(line);
        if writeln!(out, "{reply}").and_then(|_| out.flush()).is_err() {
            eprintln!("serve: standard output closed");
            return ExitCode::FAILURE;
        }
    }
}

/// Refuses to start: the message (naming the file) on stderr, exit 2.
fn refuse<E: std::fmt::Display>(e: E) -> ExitCode {
    eprintln!("serve: {e}");
    ExitCode::from(2)
}
