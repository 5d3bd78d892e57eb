//! Weather input (docs/design.md §3): hourly data from an EPW file or the embedded "typical June,
//! Miami" generator, interpolated to any time, with the sun position and facade irradiance.
//!
//! Time `t_s` is seconds since 1 January 00:00 local standard time of the weather year;
//! the year is periodic (t_s is taken modulo 8760 h for the weather, see [`interp`]). Both
//! sources produce the same [`Weather`]: 8760 hourly records (temperature at the end of
//! the hour, irradiance as the hour's mean) precomputed into interpolants, so `at` costs
//! a few flops.

pub mod calendar;
pub mod embedded;
pub mod epw;
pub mod interp;
pub mod sun;

pub use calendar::{Calendar, DayType, Weekday};
pub use epw::EpwError;
pub use sun::{facade_irradiance_from, sun_position, SunPosition};

use interp::{HourEndLinear, HourMeanLinear};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Hours in the (non-leap) weather year.
pub const HOURS_PER_YEAR: usize = 8760;
/// Site variable naming a directory searched for weather files before the bundled one.
pub const WEATHER_DIR_ENV: &str = "LBMPC_WEATHER_DIR";
/// File name of the Miami TMY3 file in `data/weather`.
pub const MIAMI_TMY3_EPW: &str = "USA_FL_Miami.Intl.AP.722020_TMY3.epw";
/// File name of the Tampa TMY3 file in `data/weather`.
pub const TAMPA_TMY3_EPW: &str = "USA_FL_Tampa.Intl.AP.722110_TMY3.epw";

/// Site of the weather data; the sun position needs all three numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Location {
    /// Latitude φ, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east (Miami is −80.30).
    pub longitude_deg: f64,
    /// Offset of local standard time from UTC, hours (Miami −5).
    pub utc_offset_h: f64,
}

/// One hour of data as an EPW row holds it (hour h covers [3600 h, 3600 (h + 1)) s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HourlyRecord {
    /// Dry-bulb temperature at the end of the hour, °C.
    pub t_amb_c: f64,
    /// Global horizontal irradiance, mean over the hour, W/m².
    pub ghi_w_per_m2: f64,
    /// Direct normal irradiance, mean over the hour, W/m².
    pub dni_w_per_m2: f64,
    /// Diffuse horizontal irradiance, mean over the hour, W/m².
    pub dhi_w_per_m2: f64,
}

/// The weather at one instant: the disturbances the models see.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeatherSample {
    /// Ambient dry-bulb temperature T_amb, °C.
    pub t_amb_c: f64,
    /// Global horizontal irradiance η, W/m².
    pub ghi_w_per_m2: f64,
    /// Direct normal irradiance, W/m².
    pub dni_w_per_m2: f64,
    /// Diffuse horizontal irradiance, W/m².
    pub dhi_w_per_m2: f64,
}

/// Errors building a [`Weather`].
#[derive(Debug, Error)]
pub enum WeatherError {
    /// The EPW file is unreadable or invalid.
    #[error(transparent)]
    Epw(#[from] EpwError),
    /// Hourly data of the wrong length.
    #[error("{source_name}: {found} hourly records, expected {expected}")]
    Length {
        /// Source description.
        source_name: String,
        /// Records given.
        found: usize,
        /// Records expected.
        expected: usize,
    },
    /// A record holds a value that is not finite or is negative irradiance.
    #[error("{source_name}: hour {hour}: {field} = {value} is not acceptable")]
    BadValue {
        /// Source description.
        source_name: String,
        /// 0-based hour of the year.
        hour: usize,
        /// Field name.
        field: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A weather file is in none of the directories searched.
    #[error("weather file not found; looked for {} (set {WEATHER_DIR_ENV} to a directory holding it)", display_paths(.searched))]
    MissingFile {
        /// Every path tried, in order.
        searched: Vec<PathBuf>,
    },
}

/// The weather files committed with the crate: `<crate>/data/weather` (the two TMY3 files,
/// with their source and checksums beside them).
pub fn bundled_weather_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/weather")
}

/// Directories searched for a weather file, in order: `$LBMPC_WEATHER_DIR` when it is set
/// and not empty (a user's own files, or replacements), then [`bundled_weather_dir`].
pub fn weather_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::with_capacity(2);
    if let Some(dir) = std::env::var_os(WEATHER_DIR_ENV).filter(|d| !d.is_empty()) {
        dirs.push(PathBuf::from(dir));
    }
    dirs.push(bundled_weather_dir());
    dirs
}

/// Path of the weather file `name` in the first of [`weather_dirs`] that holds it, or an
/// error naming every place it was looked for.
pub fn weather_file(name: &str) -> Result<PathBuf, WeatherError> {
    let searched: Vec<PathBuf> = weather_dirs().into_iter().map(|d| d.join(name)).collect();
    match searched.iter().find(|p| p.is_file()) {
        Some(path) => Ok(path.clone()),
        None => Err(WeatherError::MissingFile { searched }),
    }
}

fn display_paths(paths: &[PathBuf]) -> String {
    let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    shown.join(", ")
}

/// Weather over one periodic year, ready to be sampled at any time.
#[derive(Debug, Clone, PartialEq)]
pub struct Weather {
    source: String,
    location: Location,
    calendar: Calendar,
    records: Vec<HourlyRecord>,
    t_amb: HourEndLinear,
    ghi: HourMeanLinear,
    dni: HourMeanLinear,
    dhi: HourMeanLinear,
}

impl Weather {
    /// Builds from 8760 hourly records (temperatures at hour ends, irradiance hour means).
    pub fn from_hourly(
        source: impl Into<String>,
        location: Location,
        calendar: Calendar,
        records: Vec<HourlyRecord>,
    ) -> Result<Self, WeatherError> {
        let source = source.into();
        if records.len() != HOURS_PER_YEAR {
            return Err(WeatherError::Length {
                source_name: source,
                found: records.len(),
                expected: HOURS_PER_YEAR,
            });
        }
        for (hour, r) in records.iter().enumerate() {
            let checks = [
                ("t_amb_c", r.t_amb_c, r.t_amb_c.is_finite()),
                ("ghi_w_per_m2", r.ghi_w_per_m2, r.ghi_w_per_m2 >= 0.0),
                ("dni_w_per_m2", r.dni_w_per_m2, r.dni_w_per_m2 >= 0.0),
                ("dhi_w_per_m2", r.dhi_w_per_m2, r.dhi_w_per_m2 >= 0.0),
            ];
            for (field, value, ok) in checks {
                if !ok || !value.is_finite() {
                    return Err(WeatherError::BadValue {
                        source_name: source,
                        hour,
                        field,
                        value,
                    });
                }
            }
        }
        let column = |f: fn(&HourlyRecord) -> f64| records.iter().map(f).collect::<Vec<_>>();
        // The checks above guarantee the constructors' preconditions (non-empty, finite,
        // non-negative irradiance).
        let build = |v: Vec<f64>| HourMeanLinear::new(v).expect("validated hour means");
        Ok(Self {
            t_amb: HourEndLinear::new(column(|r| r.t_amb_c)).expect("validated temperatures"),
            ghi: build(column(|r| r.ghi_w_per_m2)),
            dni: build(column(|r| r.dni_w_per_m2)),
            dhi: build(column(|r| r.dhi_w_per_m2)),
            source,
            location,
            calendar,
            records,
        })
    }

    /// Reads an EPW file (docs/design.md §3); the source description is the file's path.
    pub fn from_epw(path: impl AsRef<Path>) -> Result<Self, WeatherError> {
        let path = path.as_ref();
        let data = epw::read_epw(path)?;
        Self::from_hourly(
            path.display().to_string(),
            data.location,
            data.calendar,
            data.records,
        )
    }

    /// The embedded default "typical June, Miami" weather (see [`embedded`]).
    pub fn embedded_june_miami() -> Self {
        Self::from_hourly(
            embedded::EMBEDDED_SOURCE,
            embedded::MIAMI,
            Calendar::TMY3,
            embedded::hourly_records(),
        )
        .expect("the embedded generator produces a valid year")
    }

    /// Where the data came from: the file path or "embedded typical June, Miami".
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Site (latitude, longitude, UTC offset).
    pub fn location(&self) -> Location {
        self.location
    }

    /// Calendar of the weather year (weekday of 1 January).
    pub fn calendar(&self) -> Calendar {
        self.calendar
    }

    /// The 8760 hourly records as read or generated.
    pub fn hourly(&self) -> &[HourlyRecord] {
        &self.records
    }

    /// Interpolated weather at `t_s` (docs/design.md §3: temperature linear between hour-end
    /// values; irradiance mean-preserving, ≥ 0, zero in dark hours).
    pub fn at(&self, t_s: f64) -> WeatherSample {
        WeatherSample {
            t_amb_c: self.t_amb.at(t_s),
            ghi_w_per_m2: self.ghi.at(t_s),
            dni_w_per_m2: self.dni.at(t_s),
            dhi_w_per_m2: self.dhi.at(t_s),
        }
    }

    /// Sun position at `t_s` for this weather's location.
    pub fn sun_position(&self, t_s: f64) -> SunPosition {
        sun_position(&self.location, t_s)
    }

    /// Irradiance on a vertical facade of azimuth `azimuth_deg` (from south, west
    /// positive) at `t_s`, W/m²: DNI·max(0, cos θ) + 0.5·DHI + 0.1·GHI.
    pub fn facade_irradiance_w_per_m2(&self, t_s: f64, azimuth_deg: f64) -> f64 {
        facade_irradiance_from(&self.sun_position(t_s), &self.at(t_s), azimuth_deg)
    }

    /// Irradiance on several facades at once (one sun position and one weather sample),
    /// written into `out` (filled up to the shorter length; no allocation, for the plant's
    /// integrator).
    pub fn facade_irradiances_into(&self, t_s: f64, azimuths_deg: &[f64], out: &mut [f64]) {
        let sun = self.sun_position(t_s);
        let sample = self.at(t_s);
        for (o, az) in out.iter_mut().zip(azimuths_deg) {
            *o = facade_irradiance_from(&sun, &sample, *az);
        }
    }

    /// `n` point samples at t0_s, t0_s + dt_s, … (e.g. the models' 5-minute inputs).
    pub fn sample(&self, t0_s: f64, n: usize, dt_s: f64) -> Vec<WeatherSample> {
        (0..n).map(|k| self.at(t0_s + k as f64 * dt_s)).collect()
    }
}
