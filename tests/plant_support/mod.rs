//! Helpers shared by the plant tests: office5 parameters and smooth synthetic weather.
#![allow(dead_code)]

use std::f64::consts::PI;

use lbmpc::building::Building;
use lbmpc::plant::{PlantDisturbance, PlantParams};

pub const DAY_S: f64 = 86_400.0;

pub fn office5() -> PlantParams {
    PlantParams::from_building(&Building::office5()).unwrap()
}

/// Constant disturbances: ambient, per-zone facade irradiance, gains in W/m² of floor.
pub fn constant(
    p: &PlantParams,
    t_amb_c: f64,
    i_facade: &[f64],
    gains_w_per_m2: f64,
) -> PlantDisturbance {
    PlantDisturbance {
        t_amb_c,
        i_facade_w_per_m2: i_facade.to_vec(),
        q_occ_w: p.floor_area_m2.iter().map(|a| gains_w_per_m2 * a).collect(),
    }
}

/// Occupied hours of the synthetic weekday (07:00-19:00).
pub fn occupied(t_s: f64) -> bool {
    let h = (t_s.rem_euclid(DAY_S)) / 3600.0;
    (7.0..19.0).contains(&h)
}

/// Comfort band of the synthetic weekday (docs/design.md §3).
pub fn band(t_s: f64) -> (f64, f64) {
    if occupied(t_s) {
        (21.0, 24.0)
    } else {
        (15.6, 26.7)
    }
}

/// Smooth synthetic June weekday: T_amb a daily sine between 25 and 31 °C (minimum at
/// 06:00), half-sine sun 06:00-18:00 with facade-dependent peaks and phases, gains 27.7
/// W/m² × a smooth occupancy bump 07:00-19:00 on top of 4 W/m².
pub fn synthetic_day(p: &PlantParams) -> impl Fn(f64) -> PlantDisturbance + '_ {
    move |t_s: f64| {
        let h = t_s.rem_euclid(DAY_S) / 3600.0;
        let t_amb_c = 28.0 - 3.0 * (2.0 * PI * (h - 6.0) / 24.0).cos();
        let sun = if (6.0..18.0).contains(&h) {
            (PI * (h - 6.0) / 12.0).sin()
        } else {
            0.0
        };
        let morning = if (6.0..12.0).contains(&h) {
            (PI * (h - 6.0) / 6.0).sin()
        } else {
            0.0
        };
        let afternoon = if (12.0..18.0).contains(&h) {
            (PI * (h - 12.0) / 6.0).sin()
        } else {
            0.0
        };
        let i_facade_w_per_m2 = vec![
            80.0 * sun,
            100.0 * sun + 350.0 * morning,
            250.0 * sun,
            100.0 * sun + 350.0 * afternoon,
            0.0,
        ];
        let occupancy = if (7.0..19.0).contains(&h) {
            0.1 + 0.85 * (PI * (h - 7.0) / 12.0).sin()
        } else {
            0.0
        };
        let gains = 4.0 + 23.7 * occupancy;
        PlantDisturbance {
            t_amb_c,
            i_facade_w_per_m2,
            q_occ_w: p.floor_area_m2.iter().map(|a| gains * a).collect(),
        }
    }
}
