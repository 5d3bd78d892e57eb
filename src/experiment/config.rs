//! What one run of the paper's experiment (docs/design.md §10) is made of: weather, building,
//! controllers, the pre-control phase's length, the control period and the seed.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::building::Building;
use crate::plant::SimulatorConfig;
use crate::weather::calendar::DAY_S;
use crate::weather::{Calendar, Weather};

use super::ExperimentError;

/// A calendar date of the (non-leap) weather year, written `MM-DD` (e.g. `06-05`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct MonthDay {
    /// Month 1-12.
    pub month: u32,
    /// Day of the month 1-31.
    pub day: u32,
}

impl MonthDay {
    /// 5 June, the paper's control start (a Monday in TMY3 years).
    pub const JUNE_5: MonthDay = MonthDay { month: 6, day: 5 };

    /// A date that exists in a non-leap year, or an error naming it.
    pub fn new(month: u32, day: u32) -> Result<Self, ExperimentError> {
        match Calendar::day_of_year(month, day) {
            Some(_) => Ok(Self { month, day }),
            None => Err(ExperimentError::config(
                "control_start",
                format!("{month:02}-{day:02}"),
                "no such date in a non-leap year",
            )),
        }
    }

    /// t_s of 00:00 on this date (seconds since 1 January 00:00).
    pub fn t_s(&self) -> f64 {
        // `new` and `from_str` only build existing dates.
        Calendar::t_s_of_date(self.month, self.day).unwrap_or(0.0)
    }
}

impl fmt::Display for MonthDay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:02}-{:02}", self.month, self.day)
    }
}

impl FromStr for MonthDay {
    type Err = ExperimentError;

    /// Parses `MM-DD` (one or two digits each).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| ExperimentError::config("control_start", s, reason);
        let (m, d) = s
            .trim()
            .split_once('-')
            .ok_or_else(|| bad("expected MM-DD, e.g. 06-05"))?;
        let num = |t: &str| {
            (!t.is_empty() && t.len() <= 2 && t.bytes().all(|b| b.is_ascii_digit()))
                .then(|| t.parse::<u32>().ok())
                .flatten()
        };
        match (num(m), num(d)) {
            (Some(month), Some(day)) => {
                MonthDay::new(month, day).map_err(|_| bad("no such date in a non-leap year"))
            }
            _ => Err(bad("expected MM-DD, e.g. 06-05")),
        }
    }
}

impl TryFrom<String> for MonthDay {
    type Error = ExperimentError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<MonthDay> for String {
    fn from(d: MonthDay) -> String {
        d.to_string()
    }
}

/// Where the weather comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeatherSource {
    /// The built-in "typical June, Miami" generator (docs/design.md §3).
    Embedded,
    /// An EnergyPlus EPW file.
    Epw(PathBuf),
}

impl WeatherSource {
    /// Loads the weather (reads and validates the file for `Epw`).
    pub fn load(&self) -> Result<Weather, ExperimentError> {
        match self {
            Self::Embedded => Ok(Weather::embedded_june_miami()),
            Self::Epw(path) => Ok(Weather::from_epw(path)?),
        }
    }
}

/// Which building to simulate.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BuildingSource {
    /// The built-in five-zone office floor.
    Office5,
    /// A JSON building description.
    Json(PathBuf),
}

impl BuildingSource {
    /// Loads and validates the building.
    pub fn load(&self) -> Result<Building, ExperimentError> {
        match self {
            Self::Office5 => Ok(Building::office5()),
            Self::Json(path) => Ok(Building::from_json_file(path)?),
        }
    }
}

/// One experiment: every controller runs the control period from the same plant state
/// and noise seed, after a common pre-control phase. `Default` is docs/design.md §10 with the
/// controllers that exist today.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentConfig {
    /// Weather source.
    pub weather: WeatherSource,
    /// Building source.
    pub building: BuildingSource,
    /// Controller names, run in this order.
    pub controllers: Vec<String>,
    /// Days of identification just before the control start; 0 means a warm-up instead.
    pub id_days: u32,
    /// Days of the control period (288 samples each at Δt = 300 s).
    pub control_days: u32,
    /// First day of the control period (00:00).
    pub control_start: MonthDay,
    /// Seed of the plant's disturbance and noise streams.
    pub seed: u64,
    /// Directory for `summary.json` and the per-controller CSVs.
    pub out_dir: PathBuf,
    /// Days of RBC warm-up before the control start when `id_days` is 0 (4, docs/design.md §10).
    pub warmup_days: u32,
    /// Uniform temperature of every air and mass node at the start of the pre-control
    /// phase, °C (valves closed, loops at rest).
    pub initial_temperature_c: f64,
    /// Simulator settings (Δt, RK4 step, noise); its `seed` is replaced by `seed`.
    pub simulator: SimulatorConfig,
    /// Write the optimising controllers' problem instances here (`--dump-instances`).
    #[serde(default)]
    pub dump_instances: Option<InstanceDump>,
    /// Faults injected into every controller's control period (default: none).
    #[serde(default)]
    pub faults: super::FaultConfig,
    /// When none of `controllers` is built from the identification's hand-off, let the
    /// identification phase only drive the plant (no MHE solves, no identification report
    /// or trace). The paper comparison's workers without LBMPC set it: the plant reaches
    /// the control start in the same state, minutes sooner.
    #[serde(default)]
    pub skip_unused_estimates: bool,
}

/// Where and how often the MPCs write their problem instances during a run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InstanceDump {
    /// Directory (created if missing); files are `<controller>-<sample>.json`.
    pub dir: PathBuf,
    /// Every K-th sample (1 = all).
    pub every: usize,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            weather: WeatherSource::Embedded,
            building: BuildingSource::Office5,
            controllers: vec!["rbc".into(), "rbc-reset".into()],
            id_days: 4,
            control_days: 7,
            control_start: MonthDay::JUNE_5,
            seed: 1,
            out_dir: PathBuf::from("results"),
            warmup_days: 4,
            initial_temperature_c: 24.0,
            simulator: SimulatorConfig::default(),
            dump_instances: None,
            faults: super::FaultConfig::default(),
            skip_unused_estimates: false,
        }
    }
}

impl ExperimentConfig {
    /// Checks the numbers and names that do not need files; loading checks the rest.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.control_days == 0 {
            return Err(ExperimentError::config(
                "control_days",
                0,
                "must be at least 1",
            ));
        }
        if self.controllers.is_empty() {
            return Err(ExperimentError::config(
                "controllers",
                "",
                "name at least one controller",
            ));
        }
        for (i, name) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(name) {
                return Err(ExperimentError::config("controllers", name, "listed twice"));
            }
        }
        if self.id_days == 0 && self.controllers.iter().any(|c| c == "lbmpc") {
            return Err(ExperimentError::config(
                "id_days",
                0,
                "lbmpc identifies its model first: give at least one identification day",
            ));
        }
        self.faults.validate()?;
        if !self.initial_temperature_c.is_finite() {
            return Err(ExperimentError::config(
                "initial_temperature_c",
                self.initial_temperature_c,
                "must be finite",
            ));
        }
        self.samples_per_day().map(|_| ())
    }

    /// Sample time Δt, s.
    pub fn dt_s(&self) -> f64 {
        self.simulator.dt_s
    }

    /// Samples per day (86400 / Δt); Δt must divide a day.
    pub fn samples_per_day(&self) -> Result<usize, ExperimentError> {
        let dt = self.simulator.dt_s;
        let ratio = DAY_S / dt;
        if dt.is_finite() && dt > 0.0 && (ratio - ratio.round()).abs() < 1e-9 {
            Ok(ratio.round() as usize)
        } else {
            Err(ExperimentError::config(
                "simulator.dt_s",
                dt,
                "must be > 0 and divide 86400 s",
            ))
        }
    }

    /// Days of the phase before the control start: `id_days`, or the warm-up's length.
    pub fn pre_control_days(&self) -> u32 {
        if self.id_days > 0 {
            self.id_days
        } else {
            self.warmup_days
        }
    }

    /// t_s of the control start.
    pub fn control_start_t_s(&self) -> f64 {
        self.control_start.t_s()
    }

    /// t_s where the plant simulation starts (the pre-control phase's first sample).
    pub fn pre_control_start_t_s(&self) -> f64 {
        self.control_start_t_s() - f64::from(self.pre_control_days()) * DAY_S
    }

    /// The simulator settings with the experiment's seed.
    pub fn simulator_config(&self) -> SimulatorConfig {
        SimulatorConfig {
            seed: self.seed,
            ..self.simulator.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn month_day_parses_and_rejects() {
        assert_eq!("06-05".parse::<MonthDay>().unwrap(), MonthDay::JUNE_5);
        assert_eq!("6-5".parse::<MonthDay>().unwrap(), MonthDay::JUNE_5);
        assert_eq!(MonthDay::JUNE_5.to_string(), "06-05");
        assert_eq!(MonthDay::JUNE_5.t_s(), 155.0 * DAY_S);
        for bad in ["02-29", "13-01", "06", "06-5x", "", "-", "06-00", "006-05"] {
            let e = bad.parse::<MonthDay>().unwrap_err();
            assert!(e.is_input_error(), "{bad}");
            assert!(e.to_string().contains("control_start"), "{e}");
        }
    }

    #[test]
    fn pre_control_span_follows_id_days() {
        let mut c = ExperimentConfig::default();
        assert_eq!(c.pre_control_start_t_s(), 151.0 * DAY_S);
        c.id_days = 0;
        c.warmup_days = 4;
        assert_eq!(c.pre_control_days(), 4);
        c.id_days = 1;
        assert_eq!(c.pre_control_start_t_s(), 154.0 * DAY_S);
        assert_eq!(c.samples_per_day().unwrap(), 288);
    }

    #[test]
    fn validate_names_the_field() {
        let mut c = ExperimentConfig {
            control_days: 0,
            ..Default::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("control_days"));
        c.control_days = 1;
        c.controllers = vec!["rbc".into(), "rbc".into()];
        assert!(c.validate().unwrap_err().to_string().contains("twice"));
        c.controllers = vec!["rbc".into()];
        c.simulator.dt_s = 7.0;
        assert!(c.validate().unwrap_err().to_string().contains("dt_s"));
    }
}
