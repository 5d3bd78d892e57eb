//! Identification from random parameters under multisine excitation (docs/design.md §10).
//!
//! cargo run --release --example identify -- [--form bounded|zone-aware|paper] [--days 2]
//!     [--seed 1] [--plant-seed 7] [--excitation-seed 11] [--weather FILE.epw]
//!     [--start MM-DD] [--warmup-hours 24] [--missing 0.0] [--learned-plant]
//!     [--out report.json] [--records records.json]
//!     [--px 10] [--pw-zone 30] [--pw-sc 200] [--pw-sh 4] [--pp-c 1] [--pp-u 100]
//!     [--pp-a 1] [--pp-nn 100] [--horizon 24] [--threshold 0.75]
//!     [--offline-start LOG.csv [--offline-passes 2]]
//!
//! Prints the convergence step, the 4-hour prediction RMSE of zones, T_sc and T_sh after
//! convergence (or over the last 12 h), and the MHE solve statistics; `--out` writes the
//! report as JSON. `--learned-plant` replaces the plant by the learned model with the
//! reference parameters (an identifiability check). `--offline-start` fits the model to a
//! CSV of historical BMS samples first (a trajectory or identification CSV of an earlier
//! run; `identification::history`) and starts the MHE from the fitted parameters instead of
//! the random ones.
//!
//! `--weather` defaults to the embedded typical June, Miami; the repository carries the
//! Miami and Tampa TMY3 files in `data/weather/`.
//!
//! Exit codes: 0 success, 1 the run failed, 2 bad input (flags, values, the weather file).

use std::path::PathBuf;
use std::process::ExitCode;

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::identification::{
    offline_fit, reference_params, run_identification, warm_up, BmsLog, BuildingPlant,
    IdentificationConfig, IdentificationPlant, LearnedPlant, Site,
};
use lbmpc::mhe::{MheSettings, MovingHorizonEstimator};
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::plant::SimulatorConfig;
use lbmpc::weather::{Calendar, Weather};

struct Args {
    form: MapForm,
    days: f64,
    seed: u64,
    plant_seed: u64,
    excitation_seed: u64,
    weather: Option<String>,
    start: (u32, u32),
    warmup_hours: f64,
    missing: f64,
    learned_plant: bool,
    out: Option<String>,
    records: Option<String>,
    settings: MheSettings,
    threshold: f64,
    offline_start: Option<PathBuf>,
    offline_passes: usize,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        form: MapForm::Bounded,
        days: 2.0,
        seed: 1,
        plant_seed: 7,
        excitation_seed: 11,
        weather: None,
        start: (6, 1),
        warmup_hours: 24.0,
        missing: 0.0,
        learned_plant: false,
        out: None,
        records: None,
        settings: MheSettings::default(),
        threshold: 0.75,
        offline_start: None,
        offline_passes: 2,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "--learned-plant" {
            a.learned_plant = true;
            continue;
        }
        if flag == "-h" || flag == "--help" {
            return Err(HELP.into());
        }
        if !flag.starts_with("--") {
            return Err(format!("unexpected argument `{flag}`"));
        }
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        // Every number must be finite (NaN and inf parse as f64 but are never meant).
        let num = |v: &str| match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(format!("{flag} {v}: must be a finite number")),
            Err(e) => Err(format!("{flag} {v}: {e}")),
        };
        let int = |v: &str| v.parse::<u64>().map_err(|e| format!("{flag} {v}: {e}"));
        let s = &mut a.settings;
        match flag.as_str() {
            "--form" => {
                a.form = match value.as_str() {
                    "bounded" => MapForm::Bounded,
                    "zone-aware" => MapForm::ZoneAware,
                    "paper" => MapForm::Paper,
                    other => return Err(format!("unknown form {other}")),
                }
            }
            "--days" => a.days = num(&value)?,
            "--seed" => a.seed = int(&value)?,
            "--plant-seed" => a.plant_seed = int(&value)?,
            "--excitation-seed" => a.excitation_seed = int(&value)?,
            "--weather" => a.weather = Some(value),
            "--start" => {
                let d: lbmpc::experiment::MonthDay = value.parse().map_err(|_| {
                    format!("--start {value}: expected MM-DD, a date of a non-leap year")
                })?;
                a.start = (d.month, d.day);
            }
            "--warmup-hours" => a.warmup_hours = num(&value)?,
            "--missing" => a.missing = num(&value)?,
            "--out" => a.out = Some(value),
            "--records" => a.records = Some(value),
            "--threshold" => a.threshold = num(&value)?,
            "--offline-start" => a.offline_start = Some(PathBuf::from(value)),
            "--offline-passes" => a.offline_passes = int(&value)? as usize,
            "--horizon" => s.horizon = int(&value)? as usize,
            "--px" => s.px = lbmpc::mhe::StateWeights::uniform(num(&value)?),
            "--pw-zone" => s.pw.zone = num(&value)?,
            "--pw-sc" => s.pw.t_sc = num(&value)?,
            "--pw-sh" => s.pw.t_sh = num(&value)?,
            "--pp-c" => s.pp.capacitance = num(&value)?,
            "--pp-u" => s.pp.conductance = num(&value)?,
            "--pp-a" => s.pp.aperture = num(&value)?,
            "--pp-nn" => s.pp.network = num(&value)?,
            other => return Err(format!("unknown flag {other}")),
        }
    }
    let range = |flag: &str, v: f64, lo: f64, hi: f64, hi_open: bool| {
        let ok = v >= lo && if hi_open { v < hi } else { v <= hi };
        let close = if hi_open { ")" } else { "]" };
        if ok {
            Ok(())
        } else {
            Err(format!("{flag} {v}: must lie in [{lo}, {hi}{close}"))
        }
    };
    range("--days", a.days, 1.0 / 288.0, MAX_DAYS, false)?;
    range(
        "--warmup-hours",
        a.warmup_hours,
        0.0,
        24.0 * MAX_DAYS,
        false,
    )?;
    range("--missing", a.missing, 0.0, 1.0, true)?;
    range(
        "--threshold",
        a.threshold,
        f64::MIN_POSITIVE,
        f64::MAX,
        false,
    )?;
    range("--horizon", a.settings.horizon as f64, 1.0, 10_000.0, false)?;
    range(
        "--offline-passes",
        a.offline_passes as f64,
        1.0,
        20.0,
        false,
    )?;
    a.settings
        .validate()
        .map_err(|e| format!("MHE settings: {e}"))?;
    Ok(a)
}

/// Longest identification (and warm-up) accepted, days.
const MAX_DAYS: f64 = 3650.0;

const HELP: &str = "usage: identify [--form bounded|zone-aware|paper] [--days D] [--seed S] \
[--plant-seed S] [--excitation-seed S] [--weather FILE.epw] [--start MM-DD] [--warmup-hours H] \
[--missing F] [--learned-plant] [--out FILE] [--records FILE] [--px W] [--pw-zone W] \
[--pw-sc W] [--pw-sh W] [--pp-c W] [--pp-u W] [--pp-a W] [--pp-nn W] [--horizon N] \
[--threshold K] [--offline-start LOG.csv] [--offline-passes N]";

fn run(a: Args, weather: Weather, log: Option<BmsLog>) -> Result<(), Box<dyn std::error::Error>> {
    let building = Building::office5();
    // The learned model's disturbances at any time, for the offline fit's replays.
    let site = Site::new(&building, weather.clone());
    let model = LearnedModel::new(LearnedModelSpec::from_building(&building, a.form))?;
    let dt_s = a.settings.dt_s;
    let t_start = Calendar::t_s_of_date(a.start.0, a.start.1).ok_or("bad --start date")?;
    let warm_samples = (a.warmup_hours * 3600.0 / dt_s).round() as usize;
    let t0 = t_start - warm_samples as f64 * dt_s;
    let excitation = Multisine::new(building.n_zones(), a.excitation_seed);
    println!(
        "identify: form {:?}, {} days from {:02}-{:02}, parameter seed {}, weather {}{}",
        a.form,
        a.days,
        a.start.0,
        a.start.1,
        a.seed,
        weather.source(),
        if a.learned_plant {
            ", learned model as plant"
        } else {
            ""
        }
    );
    let mut plant: Box<dyn IdentificationPlant> = if a.learned_plant {
        let site = Site::new(&building, weather);
        let p_true = reference_params(&model, &building)?;
        let n = building.n_zones();
        let mut x0 = vec![23.0; n];
        x0.push(16.0);
        x0.extend(vec![17.0; n]);
        Box::new(LearnedPlant::new(
            model.clone(),
            p_true,
            site,
            x0,
            t0,
            dt_s,
            0.2,
            a.plant_seed,
        )?)
    } else {
        let config = SimulatorConfig {
            seed: a.plant_seed,
            ..SimulatorConfig::default()
        };
        Box::new(BuildingPlant::new(&building, weather, config, t0, 23.0)?)
    };
    warm_up(plant.as_mut(), &excitation, warm_samples)?;
    let mut p0 = model.random_params(a.seed);
    if let Some(log) = &log {
        let d = |t_s: f64| site.model_disturbance(t_s);
        let fit = offline_fit(&model, &a.settings, &p0, log, &d, a.offline_passes)?;
        let last = fit.passes.last().map_or(f64::NAN, |p| p.replay_rmse_k);
        println!(
            "offline start: {} samples of {}, {} passes, 4-hour replay RMSE {:.3} K -> {:.3} K, {:.1} s",
            fit.samples,
            fit.log.display(),
            fit.passes.len(),
            fit.initial_replay_rmse_k,
            last,
            fit.wall_s
        );
        p0.clone_from(&fit.params);
    }
    let mut mhe = MovingHorizonEstimator::new(model, a.settings.clone(), p0)?;
    let config = IdentificationConfig {
        samples: (a.days * 86_400.0 / dt_s).round() as usize,
        convergence_threshold_k: a.threshold,
        missing_fraction: a.missing,
        record_samples: a.records.is_some(),
        ..IdentificationConfig::default()
    };
    let started = std::time::Instant::now();
    let run = run_identification(plant.as_mut(), &excitation, &mut mhe, &config)?;
    let r = &run.report;
    println!("wall time {:.1} s", started.elapsed().as_secs_f64());
    match r.convergence_step {
        Some(k) => println!(
            "convergence step: {k} (threshold {} K)",
            r.convergence_threshold_k
        ),
        None => println!(
            "convergence step: none (threshold {} K)",
            r.convergence_threshold_k
        ),
    }
    let p = &r.prediction_rmse_k;
    println!(
        "4-hour prediction RMSE from start {} ({} starts): zones+T_sc {:.3} K, zones {:.3} K, T_sc {:.3} K, T_sh {:.3} K",
        p.from_start, p.starts, p.mean, p.zones, p.t_sc, p.t_sh
    );
    println!(
        "MHE: {} solves, {} failed; wall median {:.1} ms, p95 {:.1} ms, max {:.1} ms; iterations median {}, max {}",
        r.mhe.solves,
        r.mhe.failures,
        r.mhe.median_ms,
        r.mhe.p95_ms,
        r.mhe.max_ms,
        r.mhe.iterations_median,
        r.mhe.iterations_max
    );
    let every = 36;
    for s in r.rmse_by_start.iter().step_by(every) {
        println!(
            "  start {:4}: 4-hour RMSE zones+T_sc {:.3} K, T_sh {:.3} K",
            s.start, s.zones_t_sc, s.t_sh
        );
    }
    if let Some(path) = &a.out {
        std::fs::write(path, serde_json::to_string_pretty(&run.report)?)?;
        println!("report written to {path}");
    }
    if let Some(path) = &a.records {
        std::fs::write(path, serde_json::to_string(&run.records)?)?;
        println!("records written to {path}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) if e == HELP => {
            println!("{HELP}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("identify: {e}");
            return ExitCode::from(2);
        }
    };
    // The weather file is input: a bad one exits with 2, like a bad flag.
    let weather = match &args.weather {
        Some(path) => match Weather::from_epw(path) {
            Ok(w) => w,
            Err(e) => {
                eprintln!("identify: {e}");
                return ExitCode::from(2);
            }
        },
        None => Weather::embedded_june_miami(),
    };
    // So is the offline-start log (its file, line and column are named).
    let log = match &args.offline_start {
        Some(path) => {
            let zones: Vec<String> = Building::office5()
                .zones
                .iter()
                .map(|z| z.name.clone())
                .collect();
            match BmsLog::read(path, &zones, args.settings.dt_s) {
                Ok(l) => Some(l),
                Err(e) => {
                    eprintln!("identify: {e}");
                    return ExitCode::from(2);
                }
            }
        }
        None => None,
    };
    match run(args, weather, log) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("identify: {e}");
            ExitCode::FAILURE
        }
    }
}
