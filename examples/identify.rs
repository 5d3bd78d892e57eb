//! Identification from random parameters under multisine excitation (docs/design.md §10).
//!
//! cargo run --release --example identify -- [--form bounded|zone-aware|paper]
//!     [--zone one-node|two-node] [--excitation wide|paper] [--days 2]
//!     [--seed 1] [--plant-seed 7] [--excitation-seed 11] [--weather FILE.epw]
//!     [--start MM-DD] [--warmup-hours 24] [--missing 0.0] [--learned-plant]
//!     [--out report.json] [--records records.json]
//!     [--px 10] [--px-mass 10] [--pw-mass 1000] [--pw-zone 300] [--pw-sc 200] [--pw-sh 4]
//!     [--pp-c 100] [--pp-cm 100] [--pp-u 100]
//!     [--pp-a 100] [--pp-fq 1] [--pp-nn 100] [--idle-hold F[:K]] [--memory W]
//!     [--horizon 24] [--threshold 0.75]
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

use clap::Parser;

use lbmpc::adaptive::{
    control_pp_start, CONTROL_PP_CAPACITANCE, CONTROL_PP_LEAD_SHARE_DEFAULT, HIDDEN_DEFAULT,
    LATE_HORIZON_DEFAULT, MONOTONE_SETPOINTS_DEFAULT,
};
use lbmpc::building::Building;
use lbmpc::excitation::{ExcitationRange, Multisine};
use lbmpc::experiment::MonthDay;
use lbmpc::identification::{
    offline_fit, reference_params, run_identification, warm_up, BmsLog, BuildingPlant,
    IdentificationConfig, IdentificationPlant, LearnedPlant,
};
use lbmpc::mhe::{GroupValues, MheSettings, MovingHorizonEstimator};
use lbmpc::model::{CoolingInput, LearnedModel, LearnedModelSpec, MapForm, ZoneForm};
use lbmpc::plant::SimulatorConfig;
use lbmpc::site::Site;
use lbmpc::weather::{Calendar, Weather};

/// Identification from random parameters under multisine excitation (docs/design.md §10).
#[derive(Debug, Parser)]
#[command(about)]
struct Cli {
    /// The learned model's supply-air maps (docs/design.md §5): bounded, zone-aware or paper.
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
    /// The T_cs range of the excitation (docs/design.md §10.1): wide (default, 11-30 °C) or
    /// paper (11-24 °C).
    #[arg(long, default_value_t = ExcitationRange::Wide)]
    excitation: ExcitationRange,
    /// Days of identification.
    #[arg(long, default_value_t = 2.0, value_parser = days, allow_negative_numbers = true)]
    days: f64,
    /// Seed of the run: the random initial parameters, and (unless the two flags below
    /// are given) the data too: plant seed 6 + SEED, excitation seed 10 + SEED, so seed 1
    /// is the plant seed 7 and excitation seed 11 of earlier runs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seed of the plant's measurement noise and unmeasured gains Q_other (default 6 + --seed).
    #[arg(long)]
    plant_seed: Option<u64>,
    /// Seed of the multisine's phases (default 10 + --seed).
    #[arg(long)]
    excitation_seed: Option<u64>,
    /// EnergyPlus weather file (default: the embedded typical June, Miami).
    #[arg(long, value_name = "FILE.epw")]
    weather: Option<String>,
    /// First day of identification, MM-DD.
    #[arg(long, default_value = "06-01", value_parser = month_day)]
    start: MonthDay,
    /// Hours of excitation without the estimator before identification.
    #[arg(long, default_value_t = 24.0, value_parser = warmup_hours, allow_negative_numbers = true)]
    warmup_hours: f64,
    /// Fraction of measurements replaced by NaN, in [0, 1).
    #[arg(long, default_value_t = 0.0, value_parser = fraction, allow_negative_numbers = true)]
    missing: f64,
    /// Replace the plant by the learned model with the reference parameters.
    #[arg(long)]
    learned_plant: bool,
    /// Write the report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    out: Option<String>,
    /// Write the per-sample records as JSON to this file.
    #[arg(long, value_name = "FILE")]
    records: Option<String>,
    /// MHE arrival-cost weight on every state.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    px: Option<f64>,
    /// MHE arrival-cost weight on the mass temperatures T_m (two-node zone; after --px).
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    px_mass: Option<f64>,
    /// MHE process-noise weight of the mass temperatures T_m (two-node zone).
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pw_mass: Option<f64>,
    /// MHE process-noise weight of the zones.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pw_zone: Option<f64>,
    /// MHE process-noise weight of T_sc.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pw_sc: Option<f64>,
    /// MHE process-noise weight of the T_sh.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pw_sh: Option<f64>,
    /// The MHE holds a network whose coil is idle over the window: its Pp times F, F or
    /// F:K (`MheSettings::idle_hold`, docs/design.md §7.5).
    #[arg(long, value_name = "F[:K]")]
    idle_hold: Option<lbmpc::mhe::IdleHold>,
    /// MHE memory of past cooling transitions: weight W per transition (default 12.5; 0:
    /// off).
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    memory: Option<f64>,
    /// MHE parameter weight of the capacitances.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_c: Option<f64>,
    /// MHE parameter weight of the mass capacitances C_m (two-node zone).
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_cm: Option<f64>,
    /// MHE parameter weight of the conductances.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_u: Option<f64>,
    /// MHE parameter weight of the apertures.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_a: Option<f64>,
    /// MHE parameter weight of the gain shares f_q (two-node zone).
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_fq: Option<f64>,
    /// MHE parameter weight of the networks.
    #[arg(long, value_name = "W", value_parser = finite, allow_negative_numbers = true)]
    pp_nn: Option<f64>,
    /// MHE window M, samples.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=10_000))]
    horizon: Option<u64>,
    /// The share of identification, at its end, run with the control phase's capacitance
    /// weight (--control-pp-c), as the adaptive controller's `control_pp_lead_share`
    /// (docs/design.md §7.5); 0: --pp-c throughout.
    #[arg(long, value_name = "S", default_value_t = CONTROL_PP_LEAD_SHARE_DEFAULT, value_parser = fraction)]
    control_pp_lead: f64,
    /// The capacitances' weight over that last share of identification.
    #[arg(long, value_name = "W", default_value_t = CONTROL_PP_CAPACITANCE, value_parser = finite, allow_negative_numbers = true)]
    control_pp_c: f64,
    /// The MHE window M over that last share of identification, as the adaptive
    /// controller's `late_horizon` (docs/design.md §7.1; give --horizon's value to keep one
    /// window throughout).
    #[arg(long, value_name = "N", default_value_t = LATE_HORIZON_DEFAULT as u64, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    late_horizon: u64,
    /// Convergence threshold on the zones-and-T_sc RMSE, K.
    #[arg(long, value_name = "K", default_value_t = 0.75, value_parser = positive, allow_negative_numbers = true)]
    threshold: f64,
    /// Fit the model to this CSV of historical BMS samples first.
    #[arg(long, value_name = "LOG.csv")]
    offline_start: Option<PathBuf>,
    /// With --offline-start: replays of the log through the MHE.
    #[arg(long, value_name = "N", default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=20))]
    offline_passes: u64,
}

/// Longest identification (and warm-up) accepted, days.
const MAX_DAYS: f64 = 3650.0;

/// A finite number (NaN and inf parse as f64 but are never meant).
fn finite(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("must be a finite number".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// A finite number in [lo, hi] (or [lo, hi) with `hi_open`).
fn in_range(v: &str, lo: f64, hi: f64, hi_open: bool) -> Result<f64, String> {
    let x = finite(v)?;
    let ok = x >= lo && if hi_open { x < hi } else { x <= hi };
    let close = if hi_open { ")" } else { "]" };
    if ok {
        Ok(x)
    } else {
        Err(format!("must lie in [{lo}, {hi}{close}"))
    }
}

fn days(v: &str) -> Result<f64, String> {
    in_range(v, 1.0 / 288.0, MAX_DAYS, false)
}

fn warmup_hours(v: &str) -> Result<f64, String> {
    in_range(v, 0.0, 24.0 * MAX_DAYS, false)
}

fn fraction(v: &str) -> Result<f64, String> {
    in_range(v, 0.0, 1.0, true)
}

fn positive(v: &str) -> Result<f64, String> {
    in_range(v, f64::MIN_POSITIVE, f64::MAX, false)
}

fn month_day(v: &str) -> Result<MonthDay, String> {
    v.parse::<MonthDay>().map_err(|e| e.to_string())
}

/// What the run uses: the flags, with the MHE settings they set (validated).
struct Args {
    form: MapForm,
    zone: ZoneForm,
    cooling_input: CoolingInput,
    monotone_setpoints: bool,
    hidden: usize,
    excitation: ExcitationRange,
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
    /// From this sample on, these parameter weights (the control phase's lead).
    late_pp: Option<(usize, GroupValues)>,
    /// From this sample on, this MHE window (the control phase's lead).
    late_horizon: Option<(usize, usize)>,
    threshold: f64,
    offline_start: Option<PathBuf>,
    offline_passes: usize,
}

impl TryFrom<Cli> for Args {
    type Error = String;

    fn try_from(c: Cli) -> Result<Self, String> {
        let mut settings = MheSettings::learned();
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        if let Some(m) = c.horizon {
            settings.horizon = m as usize;
        }
        if let Some(w) = c.px {
            settings.px = lbmpc::mhe::StateWeights::uniform(w);
        }
        set(&mut settings.px.mass, c.px_mass);
        set(&mut settings.pw.mass, c.pw_mass);
        set(&mut settings.pw.zone, c.pw_zone);
        set(&mut settings.pw.t_sc, c.pw_sc);
        set(&mut settings.pw.t_sh, c.pw_sh);
        set(&mut settings.pp.capacitance, c.pp_c);
        set(&mut settings.pp.mass_capacitance, c.pp_cm);
        set(&mut settings.pp.conductance, c.pp_u);
        set(&mut settings.pp.aperture, c.pp_a);
        set(&mut settings.pp.network, c.pp_nn);
        set(&mut settings.pp.gain_share, c.pp_fq);
        if let Some(hold) = c.idle_hold {
            settings.idle_hold = hold;
        }
        if let Some(w) = c.memory {
            settings.memory = lbmpc::mhe::TransitionMemory::with_weight(w);
        }
        settings
            .validate()
            .map_err(|e| format!("MHE settings: {e}"))?;
        let samples = (c.days * 86_400.0 / settings.dt_s).round() as usize;
        let from = control_pp_start(samples, c.control_pp_lead);
        let late_pp = if from == samples {
            None
        } else {
            let pp = GroupValues {
                capacitance: c.control_pp_c,
                ..settings.pp
            };
            settings
                .with_param_weights(pp)
                .map_err(|e| format!("--control-pp-c {}: {e}", c.control_pp_c))?;
            Some((from, pp))
        };
        let late_horizon = (from < samples && c.late_horizon as usize != settings.horizon)
            .then_some((from, c.late_horizon as usize));
        Ok(Self {
            form: c.form,
            zone: c.zone,
            cooling_input: c.cooling_input,
            monotone_setpoints: c.monotone_setpoints,
            hidden: usize::from(c.hidden),
            excitation: c.excitation,
            days: c.days,
            seed: c.seed,
            plant_seed: c.plant_seed.unwrap_or(6 + c.seed),
            excitation_seed: c.excitation_seed.unwrap_or(10 + c.seed),
            weather: c.weather,
            start: (c.start.month, c.start.day),
            warmup_hours: c.warmup_hours,
            missing: c.missing,
            learned_plant: c.learned_plant,
            out: c.out,
            records: c.records,
            settings,
            late_pp,
            late_horizon,
            threshold: c.threshold,
            offline_start: c.offline_start,
            offline_passes: c.offline_passes as usize,
        })
    }
}

fn run(a: Args, weather: Weather, log: Option<BmsLog>) -> Result<(), Box<dyn std::error::Error>> {
    let building = Building::office5();
    // The learned model's disturbances at any time, for the offline fit's replays.
    let site = Site::new(weather.clone(), building.clone())?;
    let model = LearnedModel::new(
        LearnedModelSpec::from_building_with(&building, a.form, a.zone)
            .with_cooling_input(a.cooling_input)
            .with_monotone_setpoints(a.monotone_setpoints)
            .with_hidden(a.hidden),
    )?;
    let dt_s = a.settings.dt_s;
    let t_start = Calendar::t_s_of_date(a.start.0, a.start.1).ok_or("bad --start date")?;
    let warm_samples = (a.warmup_hours * 3600.0 / dt_s).round() as usize;
    let t0 = t_start - warm_samples as f64 * dt_s;
    let excitation = Multisine::with_settings(
        building.n_zones(),
        a.excitation_seed,
        a.excitation.settings(),
    )?;
    println!(
        "identify: form {:?}, zone {}, cooling input {}, monotone setpoints {}, {} neurons, excitation {}, {} days from {:02}-{:02}, parameter seed {}, plant seed {}, excitation seed {}, weather {}{}",
        a.form,
        a.zone,
        a.cooling_input,
        a.monotone_setpoints,
        a.hidden,
        a.excitation,
        a.days,
        a.start.0,
        a.start.1,
        a.seed,
        a.plant_seed,
        a.excitation_seed,
        weather.source(),
        if a.learned_plant {
            ", learned model as plant"
        } else {
            ""
        }
    );
    if let Some((from, pp)) = a.late_pp {
        println!(
            "MHE Pp on C: {} until sample {from}, then {} (the control phase's)",
            a.settings.pp.capacitance, pp.capacitance
        );
    }
    if let Some((from, m)) = a.late_horizon {
        println!(
            "MHE window: {} samples until sample {from}, then {m}",
            a.settings.horizon
        );
    }
    let mut plant: Box<dyn IdentificationPlant> = if a.learned_plant {
        let p_true = reference_params(&model, &building)?;
        let n = building.n_zones();
        let mut x0 = vec![23.0; n];
        x0.push(16.0);
        x0.extend(vec![17.0; n]);
        let x0 = model.measured().state_from(&x0, None);
        Box::new(LearnedPlant::new(
            model.clone(),
            p_true,
            site.clone(),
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
        let d = |t_s: f64| site.learned_disturbance(t_s);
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
        late_pp: a.late_pp,
        late_horizon: a.late_horizon,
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
    for d in &r.daily {
        println!(
            "day {}: {} starts, median 4-hour RMSE zones+T_sc {:.3} K, {:.1} % under {} K",
            d.day + 1,
            d.starts,
            d.median_rmse_k,
            100.0 * d.share_below_threshold,
            r.convergence_threshold_k
        );
    }
    let hours: Vec<String> = r.rmse_by_hour_k.iter().map(|v| format!("{v:.2}")).collect();
    println!(
        "median RMSE by hour of day (00-23 h), K: {}",
        hours.join(" ")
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
    // Bad flags and values exit with 2 (clap's usage errors), as do the checks after it.
    let args = match Args::try_from(Cli::parse()) {
        Ok(a) => a,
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
