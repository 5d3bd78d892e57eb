//! The embedded default weather, "typical June, Miami" (docs/design.md §3): deterministic, no file.
//!
//! Built for the whole (non-leap, TMY3-calendar) year so that any control period from May
//! to early July (and beyond) has data, but every day has the June climate; it is not a
//! climate model for other months.
//!
//! * **Dry-bulb**: the same every day, a piecewise cosine between the daily minimum
//!   T_min = 24.85 °C at 06:00 and maximum T_max = 30.55 °C at 15:00 (rising over 9 h,
//!   falling over 15 h; C¹ with zero slope at both extremes). The hourly records hold the
//!   hour-end values of this curve, so the linear interpolation of [`super::Weather`]
//!   passes through the extremes exactly.
//! * **Clear sky**: the ASHRAE clear-sky model with the June coefficients (ASHRAE Handbook
//!   of Fundamentals, A = 1088 W/m², B = 0.205, C = 0.134) from the sun position of
//!   [`super::sun`]: DNI_cs = A·exp(−B / sin α), DHI_cs = C·DNI_cs,
//!   GHI_cs = DNI_cs·sin α + DHI_cs (zero when α ≤ 0).
//! * **Cloudiness**: a daily clearness factor k_d for day index d, quasi-periodic from two
//!   incommensurate periods (a 6.1-day synoptic cycle and a 2.3-day one):
//!   k_d = clamp(0.68 + 0.15 sin(2π d / 6.1) + 0.08 sin(2π d / 2.3 + 1.3), 0.3, 1).
//!   Clouds remove beam light faster than global light: GHI = S·k_d·GHI_cs,
//!   DNI = S·k_d^p·DNI_cs and DHI = GHI − DNI·sin α = S·(k_d·DHI_cs + (k_d − k_d^p)·DNI_cs·sin α),
//!   so GHI = DNI·sin α + DHI holds at every instant and all three are ≥ 0 (k_d^p ≤ k_d).
//!   The beam exponent p = 2.75 makes June's mean daily DNI 3.53 kWh/m² (Miami TMY3:
//!   3.54) and DHI 2.97 kWh/m² (TMY3: 2.90); with p = 2 the beam share was 28 % too high,
//!   which would overstate the facade loads.
//! * **Scale** S: one factor for the year, chosen so that the mean daily GHI over June
//!   (1-30 June) is exactly 5.54 kWh/m² (the Miami TMY3 June mean).
//!
//! The hourly records hold each hour's mean irradiance, integrated with the midpoint rule
//! on 60 one-minute sub-intervals, so the embedded weather goes through the same hourly
//! representation and interpolation as an EPW file.

use super::sun::sun_position;
use super::{HourlyRecord, Location, HOURS_PER_YEAR};
use crate::weather::calendar::{Calendar, DAY_S, HOUR_S};
use std::f64::consts::PI;

/// Description of this source, as `Weather::source` reports it.
pub const EMBEDDED_SOURCE: &str = "embedded typical June, Miami";

/// Miami International Airport (the TMY3 station's coordinates).
pub const MIAMI: Location = Location {
    latitude_deg: 25.82,
    longitude_deg: -80.30,
    utc_offset_h: -5.0,
};

/// Daily minimum dry-bulb, °C.
pub const T_MIN_C: f64 = 24.85;
/// Hour of the daily minimum.
pub const T_MIN_HOUR: f64 = 6.0;
/// Daily maximum dry-bulb, °C.
pub const T_MAX_C: f64 = 30.55;
/// Hour of the daily maximum.
pub const T_MAX_HOUR: f64 = 15.0;
/// Target mean daily global horizontal irradiation over June, kWh/m².
pub const JUNE_MEAN_DAILY_GHI_KWH_PER_M2: f64 = 5.54;

/// ASHRAE June clear-sky coefficients: apparent extraterrestrial irradiance A (W/m²),
/// optical depth B, diffuse ratio C.
const ASHRAE_JUNE: (f64, f64, f64) = (1088.0, 0.205, 0.134);

/// Beam exponent p: DNI = S·k_d^p·DNI_cs (see the module documentation).
pub const BEAM_EXPONENT: f64 = 2.75;

/// Sub-intervals per hour for the hour-mean integration.
const SUBSTEPS: usize = 60;

/// Dry-bulb temperature of the embedded day at `seconds_of_day` ∈ [0, 86400).
pub fn dry_bulb_c(seconds_of_day: f64) -> f64 {
    let h = seconds_of_day / HOUR_S;
    let amplitude = T_MAX_C - T_MIN_C;
    if (T_MIN_HOUR..T_MAX_HOUR).contains(&h) {
        let x = (h - T_MIN_HOUR) / (T_MAX_HOUR - T_MIN_HOUR);
        T_MIN_C + amplitude * 0.5 * (1.0 - (PI * x).cos())
    } else {
        // Falling branch from 15:00 to 06:00 the next day (24 − 9 = 15 h).
        let fall_h = 24.0 - (T_MAX_HOUR - T_MIN_HOUR);
        let x = (h - T_MAX_HOUR).rem_euclid(24.0) / fall_h;
        T_MAX_C - amplitude * 0.5 * (1.0 - (PI * x).cos())
    }
}

/// Daily clearness factor k_d of day index `day` (see the module documentation).
pub fn clearness(day: i64) -> f64 {
    let d = day as f64;
    (0.68 + 0.15 * (2.0 * PI * d / 6.1).sin() + 0.08 * (2.0 * PI * d / 2.3 + 1.3).sin())
        .clamp(0.3, 1.0)
}

/// Unscaled (S = 1) instantaneous (GHI, DNI, DHI) in W/m² at `t_s`.
fn unscaled_irradiance(t_s: f64) -> [f64; 3] {
    let sun = sun_position(&MIAMI, t_s);
    if !sun.is_up() {
        return [0.0; 3];
    }
    let (a, b, c) = ASHRAE_JUNE;
    let sin_alt = sun.altitude_deg.to_radians().sin();
    let dni_cs = a * (-b / sin_alt).exp();
    let dhi_cs = c * dni_cs;
    let k = clearness((t_s / DAY_S).floor() as i64);
    let ghi = k * (dni_cs * sin_alt + dhi_cs);
    let dni = k.powf(BEAM_EXPONENT) * dni_cs;
    [ghi, dni, ghi - dni * sin_alt]
}

/// The 8760 hourly records of the embedded year (hour-end dry-bulb, hour-mean irradiance).
pub fn hourly_records() -> Vec<HourlyRecord> {
    let mut means: Vec<[f64; 3]> = (0..HOURS_PER_YEAR)
        .map(|h| {
            let mut acc = [0.0; 3];
            for s in 0..SUBSTEPS {
                let t = (h as f64 + (s as f64 + 0.5) / SUBSTEPS as f64) * HOUR_S;
                let v = unscaled_irradiance(t);
                for (a, v) in acc.iter_mut().zip(v) {
                    *a += v / SUBSTEPS as f64;
                }
            }
            acc
        })
        .collect();

    // Scale S so that June's mean daily GHI is the target.
    let june_start = Calendar::day_of_year(6, 1).unwrap_or(151) * 24;
    let june_hours = 30 * 24;
    let june_wh: f64 = means[june_start..june_start + june_hours]
        .iter()
        .map(|m| m[0])
        .sum();
    let scale = JUNE_MEAN_DAILY_GHI_KWH_PER_M2 * 1000.0 * 30.0 / june_wh;
    for m in &mut means {
        for v in m.iter_mut() {
            *v *= scale;
        }
    }

    means
        .into_iter()
        .enumerate()
        .map(|(h, m)| HourlyRecord {
            t_amb_c: dry_bulb_c(((h + 1) % 24) as f64 * HOUR_S),
            ghi_w_per_m2: m[0],
            dni_w_per_m2: m[1],
            dhi_w_per_m2: m[2].max(0.0),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dry_bulb_profile_is_continuous_with_exact_extremes() {
        assert_eq!(dry_bulb_c(6.0 * HOUR_S), T_MIN_C);
        assert_eq!(dry_bulb_c(15.0 * HOUR_S), T_MAX_C);
        let eps = 1e-6;
        for h in [0.0, 6.0, 15.0] {
            let t = h * HOUR_S;
            let before = dry_bulb_c((t - eps).rem_euclid(DAY_S));
            assert!((before - dry_bulb_c(t)).abs() < 1e-6, "jump at {h} h");
        }
        for s in 0..1440 {
            let v = dry_bulb_c(s as f64 * 60.0);
            assert!((T_MIN_C..=T_MAX_C).contains(&v));
        }
    }

    #[test]
    fn clearness_stays_in_range() {
        let k: Vec<f64> = (0..365).map(clearness).collect();
        assert!(k.iter().all(|v| (0.3..=1.0).contains(v)));
        let mean = k.iter().sum::<f64>() / k.len() as f64;
        assert!((0.6..0.76).contains(&mean), "mean clearness {mean}");
    }
}
