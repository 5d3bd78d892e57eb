//! `summary.json`: provenance, scenario, per-controller KPIs, savings against the RBC,
//! the identification report and the controllers that failed. The field names are read
//! by other tools: keep them.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::Provenance;

use super::{ExperimentError, IterationSpread, Spread};

/// What was run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Weather source (file path or the embedded generator's name).
    pub weather_source: String,
    /// Building name.
    pub building: String,
    /// Identification days before the control start (0: RBC warm-up instead).
    pub id_days: u32,
    /// Control-period days.
    pub control_days: u32,
    /// Plant seed.
    pub seed: u64,
    /// First control day, `MM-DD`.
    pub control_start: String,
    /// Its t_s, s since 1 January 00:00.
    pub control_start_t_s: f64,
    /// Sample time Δt, s.
    pub dt_s: f64,
    /// What drove the plant before the control start: `rbc-warmup` (id_days = 0),
    /// `rbc-stand-in` (the RBC in place of the identification phase not yet wired in),
    /// or the identification phase's name.
    pub pre_control: String,
    /// Days of that phase.
    pub pre_control_days: u32,
}

/// Per-sample solve times of an optimising controller, ms.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveMs {
    /// MPC solves.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mpc: Option<Spread>,
    /// MHE solves.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mhe: Option<Spread>,
}

/// Ipopt iterations per sample of an optimising controller.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IpoptIterations {
    /// MPC solves.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mpc: Option<IterationSpread>,
    /// MHE solves.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mhe: Option<IterationSpread>,
}

/// KPIs of one controller over the control period (docs/design.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// Cooling-coil energy, kWh.
    pub cooling_kwh: f64,
    /// Reheat energy, kWh.
    pub heating_kwh: f64,
    /// Their sum, kWh.
    pub total_kwh: f64,
    /// BOPTEST `tdis_tot`, K·h per zone.
    pub tdis_kh_per_zone: f64,
    /// Largest distance of a true zone temperature outside the band, K.
    pub max_violation_k: f64,
    /// Samples where a fallback input was applied.
    pub fallbacks: usize,
    /// Fallback reasons and how often each occurred.
    pub fallback_reasons: BTreeMap<String, usize>,
    /// Mean controller compute time per sample over Δt (BOPTEST `time_rat`).
    pub time_rat: f64,
    /// Solve-time spread, for optimising controllers.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub solve_ms: Option<SolveMs>,
    /// Iteration spread, for optimising controllers.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub ipopt_iterations: Option<IpoptIterations>,
    /// Samples run.
    pub samples: usize,
    /// Wall time of the whole run (controller and simulation), s.
    pub wall_s: f64,
    /// Trajectory file name (in the output directory).
    pub csv: String,
    /// Coil energy per day of the control period, split into occupied and unoccupied
    /// hours (where an MPC's excess lies: nights and weekends, or the working day).
    #[serde(default)]
    pub daily: Vec<DayEnergy>,
    /// The settings the controller ran with (`AdaptiveSettings` for LBMPC, `MpcSettings`
    /// for EXMPC; absent for the rules and in older summaries), so that a run can be
    /// repeated from its summary.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub settings: Option<serde_json::Value>,
}

/// One day's coil energy (cooling plus reheat), kWh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DayEnergy {
    /// Date, `MM-DD`.
    pub date: String,
    /// The whole day.
    pub total_kwh: f64,
    /// Samples in occupied hours (weekdays 07:00-19:00).
    pub occupied_kwh: f64,
    /// The other samples.
    pub unoccupied_kwh: f64,
}

/// Savings of one controller against the RBC, % (`None`: the RBC used none of it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Savings {
    /// Cooling coil.
    pub cooling: Option<f64>,
    /// Reheat coils.
    pub heating: Option<f64>,
    /// Total.
    pub total: Option<f64>,
}

/// A controller whose run stopped with an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerFailure {
    /// The error, as displayed.
    pub error: String,
    /// Samples completed before it (their CSV rows are kept).
    pub samples_done: usize,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// What produced it.
    pub provenance: Provenance,
    /// What was run.
    pub scenario: Scenario,
    /// Controllers in the order they ran.
    pub run_order: Vec<String>,
    /// KPIs of every controller that finished.
    pub controllers: BTreeMap<String, ControllerSummary>,
    /// Savings against `rbc` of every other finished controller (empty without `rbc`).
    pub savings_vs_rbc_pct: BTreeMap<String, Savings>,
    /// The identification phase's report, when there was one.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub identification: Option<serde_json::Value>,
    /// Controllers that failed.
    #[serde(skip_serializing_if = "BTreeMap::is_empty", default)]
    pub errors: BTreeMap<String, ControllerFailure>,
    /// Per controller: the faults injected and what the estimator's defences did (only
    /// for runs with faults, or controllers with defences).
    #[serde(skip_serializing_if = "BTreeMap::is_empty", default)]
    pub faults: BTreeMap<String, super::FaultReport>,
}

/// The baseline of the savings.
pub const BASELINE: &str = "rbc";

impl Summary {
    /// An empty report for `scenario`.
    pub fn new(scenario: Scenario) -> Self {
        Self {
            provenance: Provenance::current(),
            scenario,
            run_order: Vec::new(),
            controllers: BTreeMap::new(),
            savings_vs_rbc_pct: BTreeMap::new(),
            identification: None,
            errors: BTreeMap::new(),
            faults: BTreeMap::new(),
        }
    }

    /// One report from the reports of worker processes that ran disjoint sets of
    /// controllers of the same scenario (`--jobs`): controllers, errors and the
    /// identification report are merged, `run_order` follows `order`, savings are
    /// recomputed. Empty input gives `None`.
    pub fn merge(parts: Vec<Summary>, order: &[String]) -> Option<Summary> {
        let mut it = parts.into_iter();
        let mut out = it.next()?;
        for p in it {
            out.controllers.extend(p.controllers);
            out.errors.extend(p.errors);
            out.faults.extend(p.faults);
            if out.identification.is_none() {
                out.identification = p.identification;
            }
        }
        out.run_order = order
            .iter()
            .filter(|n| out.controllers.contains_key(*n) || out.errors.contains_key(*n))
            .cloned()
            .collect();
        out.provenance = Provenance::current();
        out.update_savings();
        Some(out)
    }

    /// Recomputes the savings of every finished controller against `rbc`.
    pub fn update_savings(&mut self) {
        self.savings_vs_rbc_pct.clear();
        let Some(base) = self.controllers.get(BASELINE).cloned() else {
            return;
        };
        for (name, c) in &self.controllers {
            if name != BASELINE {
                let s = Savings {
                    cooling: super::savings_pct(base.cooling_kwh, c.cooling_kwh),
                    heating: super::savings_pct(base.heating_kwh, c.heating_kwh),
                    total: super::savings_pct(base.total_kwh, c.total_kwh),
                };
                self.savings_vs_rbc_pct.insert(name.clone(), s);
            }
        }
    }

    /// Writes pretty JSON to `path` through a temporary file and a rename, so a reader
    /// never sees half a report.
    pub fn write(&self, path: &Path) -> Result<(), ExperimentError> {
        let text = serde_json::to_string_pretty(self).map_err(|source| ExperimentError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text + "\n").map_err(|e| ExperimentError::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| ExperimentError::io(path, e))
    }

    /// A plain-text table of the KPIs, one row per controller in run order.
    pub fn table(&self) -> String {
        let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:+.1}"));
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<10} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>9} {:>8}",
            "controller",
            "cool kWh",
            "heat kWh",
            "total kWh",
            "sav c %",
            "sav h %",
            "sav t %",
            "tdis Kh",
            "max K",
            "fallb",
            "time_rat",
            "wall s"
        );
        for name in &self.run_order {
            if let Some(c) = self.controllers.get(name) {
                let sv = self.savings_vs_rbc_pct.get(name);
                let _ = writeln!(
                    s,
                    "{:<10} {:>9.1} {:>9.1} {:>9.1} {:>8} {:>8} {:>8} {:>8.3} {:>8.3} {:>6} {:>9.2e} {:>8.1}",
                    name,
                    c.cooling_kwh,
                    c.heating_kwh,
                    c.total_kwh,
                    pct(sv.and_then(|s| s.cooling)),
                    pct(sv.and_then(|s| s.heating)),
                    pct(sv.and_then(|s| s.total)),
                    c.tdis_kh_per_zone,
                    c.max_violation_k,
                    c.fallbacks,
                    c.time_rat,
                    c.wall_s,
                );
            } else if let Some(f) = self.errors.get(name) {
                let _ = writeln!(
                    s,
                    "{name:<10} FAILED after {} samples: {}",
                    f.samples_done, f.error
                );
            }
        }
        s
    }

    /// Energy per day and controller (total / occupied / unoccupied hours, kWh), in
    /// Markdown; empty when no controller has a daily split.
    pub fn daily_markdown(&self) -> String {
        let runs: Vec<(&String, &ControllerSummary)> = self
            .run_order
            .iter()
            .filter_map(|n| self.controllers.get(n).map(|c| (n, c)))
            .filter(|(_, c)| !c.daily.is_empty())
            .collect();
        let Some((_, first)) = runs.first() else {
            return String::new();
        };
        let mut s = String::from(
            "\nEnergy per day, kWh (whole day / occupied hours / unoccupied hours):\n\n| day |",
        );
        for (name, _) in &runs {
            let _ = write!(s, " {name} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(runs.len()));
        s.push('\n');
        for (d, day) in first.daily.iter().enumerate() {
            let _ = write!(s, "| {} |", day.date);
            for (_, c) in &runs {
                match c.daily.get(d) {
                    Some(e) => {
                        let _ = write!(
                            s,
                            " {:.1} / {:.1} / {:.1} |",
                            e.total_kwh, e.occupied_kwh, e.unoccupied_kwh
                        );
                    }
                    None => s.push_str(" — |"),
                }
            }
            s.push('\n');
        }
        s
    }

    /// The KPI table in Markdown, the columns of the paper's comparison (issue 7):
    /// energies, savings against the RBC, discomfort, solve times and fallbacks; the
    /// identification figures follow when there was an identification phase.
    pub fn markdown(&self) -> String {
        let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.1}"));
        let ms = |v: Option<Spread>| v.map_or("—".to_string(), |v| format!("{:.0}", v.median));
        let mut s = String::from(
            "| controller | cooling kWh | heating kWh | total kWh | savings vs RBC % (cool / heat / total) \
             | tdis K·h/zone | max violation K | MPC ms (median / p95) | MHE ms (median) | fallbacks |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
        );
        for name in &self.run_order {
            let Some(c) = self.controllers.get(name) else {
                if let Some(f) = self.errors.get(name) {
                    let _ = writeln!(
                        s,
                        "| {name} | failed after {} samples: {} |",
                        f.samples_done, f.error
                    );
                }
                continue;
            };
            let sv = self.savings_vs_rbc_pct.get(name);
            let savings = if name == BASELINE {
                "—".to_string()
            } else {
                format!(
                    "{} / {} / {}",
                    pct(sv.and_then(|s| s.cooling)),
                    pct(sv.and_then(|s| s.heating)),
                    pct(sv.and_then(|s| s.total))
                )
            };
            let t = c.solve_ms.as_ref();
            let mpc = t.and_then(|t| t.mpc).map_or("—".to_string(), |m| {
                format!("{:.0} / {:.0}", m.median, m.p95)
            });
            let mhe = ms(t.and_then(|t| t.mhe));
            let _ = writeln!(
                s,
                "| {name} | {:.1} | {:.1} | {:.1} | {savings} | {:.3} | {:.3} | {mpc} | {mhe} | {} |",
                c.cooling_kwh,
                c.heating_kwh,
                c.total_kwh,
                c.tdis_kh_per_zone,
                c.max_violation_k,
                c.fallbacks,
            );
        }
        s.push_str(&self.daily_markdown());
        if let Some(id) = &self.identification {
            let conv = id
                .get("convergence_step")
                .and_then(|v| v.as_u64())
                .map_or("not reached".to_string(), |v| format!("sample {v}"));
            let rmse = id
                .pointer("/prediction_rmse_k/mean")
                .and_then(|v| v.as_f64())
                .map_or("—".to_string(), |v| format!("{v:.3} K"));
            let mhe = id
                .pointer("/mhe/median_ms")
                .and_then(|v| v.as_f64())
                .map_or("—".to_string(), |v| format!("{v:.0} ms"));
            let _ = writeln!(
                s,
                "\nIdentification: convergence {conv}; 4-hour prediction RMSE (zones and T_sc) {rmse}; MHE median {mhe}."
            );
        }
        s
    }
}
