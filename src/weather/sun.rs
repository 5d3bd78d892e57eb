//! Sun position and the irradiance on a vertical facade (docs/design.md §3, used by the plant).
//!
//! Declination δ and equation of time E are Spencer's (1971) Fourier series in the
//! fractional year γ, as given in NOAA's "General Solar Position Calculations" (Global
//! Monitoring Laboratory) and Iqbal (1983), with γ = 2π/365 · (day − 1 + (hour − 12)/24):
//!
//! ```text
//! δ = 0.006918 − 0.399912 cos γ + 0.070257 sin γ − 0.006758 cos 2γ + 0.000907 sin 2γ
//!     − 0.002697 cos 3γ + 0.00148 sin 3γ                                  [rad]
//! E = 229.18 (0.000075 + 0.001868 cos γ − 0.032077 sin γ − 0.014615 cos 2γ
//!     − 0.040849 sin 2γ)                                                  [min]
//! true solar time = local standard time + E + 4·(longitude − 15·UTC offset)  [min]
//! hour angle ω = 15°·(true solar time / 60 − 12)          (negative in the morning)
//! ```
//!
//! The sun's direction in the local (south, west, up) frame is
//! (sin φ cos δ cos ω − cos φ sin δ, cos δ sin ω, sin φ sin δ + cos φ cos δ cos ω), which
//! gives the altitude α and the azimuth γ_s from south, west positive (Duffie & Beckman's
//! convention, the facades' convention). The altitude is geometric (no refraction): the
//! published sunrise is where it crosses −0.833°.

use super::{Location, WeatherSample};
use crate::weather::calendar::DAY_S;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Fraction of the diffuse horizontal irradiance seen by a vertical facade (isotropic sky:
/// view factor (1 + cos 90°)/2).
pub const FACADE_SKY_VIEW: f64 = 0.5;
/// Fraction of the global horizontal irradiance reflected onto a vertical facade (ground
/// albedo 0.2 times the ground view factor 0.5).
pub const FACADE_GROUND_REFLECTED: f64 = 0.1;

/// Where the sun is at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SunPosition {
    /// Geometric altitude above the horizon α (negative below it), degrees.
    pub altitude_deg: f64,
    /// Azimuth γ_s from south, west positive (morning sun in the east is negative), degrees
    /// in (−180, 180].
    pub azimuth_deg: f64,
    /// Declination δ, degrees.
    pub declination_deg: f64,
    /// Hour angle ω, degrees (0 at solar noon, negative in the morning).
    pub hour_angle_deg: f64,
    /// Equation of time E (apparent minus mean solar time), minutes.
    pub equation_of_time_min: f64,
}

impl SunPosition {
    /// True when the sun's centre is above the geometric horizon.
    pub fn is_up(&self) -> bool {
        self.altitude_deg > 0.0
    }

    /// cos θ of the angle of incidence on a vertical surface facing azimuth `azimuth_deg`
    /// (from south, west positive): cos θ = cos α · cos(γ_s − γ). Negative when the sun is
    /// behind the facade.
    pub fn cos_incidence_vertical(&self, azimuth_deg: f64) -> f64 {
        self.altitude_deg.to_radians().cos() * (self.azimuth_deg - azimuth_deg).to_radians().cos()
    }
}

/// Sun position at `t_s` (seconds since 1 January 00:00 local standard time) at `location`.
pub fn sun_position(location: &Location, t_s: f64) -> SunPosition {
    let day = t_s / DAY_S; // days since 1 January 00:00, fractional
    let g = 2.0 * PI / 365.0 * (day - 0.5);
    let (s1, c1) = g.sin_cos();
    let (s2, c2) = (2.0 * g).sin_cos();
    let (s3, c3) = (3.0 * g).sin_cos();
    let decl = 0.006918 - 0.399912 * c1 + 0.070257 * s1 - 0.006758 * c2 + 0.000907 * s2
        - 0.002697 * c3
        + 0.00148 * s3;
    let eot_min =
        229.18 * (0.000075 + 0.001868 * c1 - 0.032077 * s1 - 0.014615 * c2 - 0.040849 * s2);
    let minutes_of_day = (day - day.floor()) * 1440.0;
    let offset_min = eot_min + 4.0 * (location.longitude_deg - 15.0 * location.utc_offset_h);
    let true_solar_min = minutes_of_day + offset_min;
    // Hour angle wrapped into [−180, 180).
    let omega_deg = (true_solar_min / 4.0).rem_euclid(360.0) - 180.0;

    let phi = location.latitude_deg.to_radians();
    let omega = omega_deg.to_radians();
    let (sp, cp) = phi.sin_cos();
    let (sd, cd) = decl.sin_cos();
    let (so, co) = omega.sin_cos();
    let south = sp * cd * co - cp * sd;
    let west = cd * so;
    let up = (sp * sd + cp * cd * co).clamp(-1.0, 1.0);
    SunPosition {
        altitude_deg: up.asin().to_degrees(),
        azimuth_deg: west.atan2(south).to_degrees(),
        declination_deg: decl.to_degrees(),
        hour_angle_deg: omega_deg,
        equation_of_time_min: eot_min,
    }
}

/// Irradiance on a vertical facade of azimuth γ = `azimuth_deg` (from south, west positive):
/// I = DNI·max(0, cos θ) + 0.5·DHI + 0.1·GHI with cos θ = cos α · cos(γ_s − γ), and no beam
/// term while the sun is below the horizon (docs/design.md §3). Lets a caller that needs several
/// facades compute the sun and the weather sample once.
pub fn facade_irradiance_from(sun: &SunPosition, sample: &WeatherSample, azimuth_deg: f64) -> f64 {
    let beam = if sun.is_up() {
        sample.dni_w_per_m2 * sun.cos_incidence_vertical(azimuth_deg).max(0.0)
    } else {
        0.0
    };
    beam + FACADE_SKY_VIEW * sample.dhi_w_per_m2 + FACADE_GROUND_REFLECTED * sample.ghi_w_per_m2
}
