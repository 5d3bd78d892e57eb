//! Occupancy-driven schedules (docs/design.md §3, §8): internal gains, comfort band and the
//! cooling-supply upper limit T_sc^u, all piecewise constant in time.
//!
//! Internal gains follow the DOE/PNNL medium-office prototype shapes: hourly fractions of
//! the peak occupancy (0.0565 person/m² × 120 W), lights (10.55 W/m²) and plug loads
//! (10.33 W/m²) for weekdays, Saturdays and Sundays. Every range in docs/design.md §3 starts and
//! ends on a whole hour, so each profile is a 24-entry table (entry h holds on
//! [h:00, h+1:00)). Holidays are not modelled (the TMY3 headers declare none).
//!
//! Occupied hours are weekdays [07:00, 19:00). At a node that sits on a change time
//! (07:00, 19:00), the MPC applies the stricter of the values on the two sides
//! ([`Schedule::comfort_band_strict`], [`Schedule::t_sc_upper_strict_c`]).

use crate::weather::calendar::{Calendar, DayType, HOUR_S};
use serde::{Deserialize, Serialize};

/// Hourly fractions for one day: entry h holds on [h:00, h+1:00).
pub type DayProfile = [f64; 24];

/// Builds a day profile from the "hour ranges, value holds until the next" form (docs/design.md §3.6):
/// (start hour, value) steps, the first starting at 0.
const fn steps(s: &[(usize, f64)]) -> DayProfile {
    let mut p = [0.0; 24];
    let mut i = 0;
    while i < s.len() {
        let end = if i + 1 < s.len() { s[i + 1].0 } else { 24 };
        let mut h = s[i].0;
        while h < end {
            p[h] = s[i].1;
            h += 1;
        }
        i += 1;
    }
    p
}

/// Fractions of one gain type for the three day types.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeekProfile {
    /// Monday to Friday.
    pub weekday: DayProfile,
    /// Saturday.
    pub saturday: DayProfile,
    /// Sunday.
    pub sunday: DayProfile,
}

impl WeekProfile {
    /// Fraction at `hour` (0-23) of a day of type `day`.
    pub fn fraction(&self, day: DayType, hour: usize) -> f64 {
        let p = match day {
            DayType::Weekday => &self.weekday,
            DayType::Saturday => &self.saturday,
            DayType::Sunday => &self.sunday,
        };
        p[hour.min(23)]
    }
}

/// Occupancy, lights and plug fractions at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainFractions {
    /// Fraction of peak occupancy.
    pub occupancy: f64,
    /// Fraction of peak lighting power.
    pub lights: f64,
    /// Fraction of peak plug power.
    pub plugs: f64,
}

/// Internal-gain model: peaks per m² of floor and the weekly fraction profiles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InternalGains {
    /// Peak occupant density, persons/m².
    pub people_per_m2: f64,
    /// Heat gain per person (sensible + latent as in the prototype), W.
    pub w_per_person: f64,
    /// Peak lighting power density, W/m².
    pub lights_w_per_m2: f64,
    /// Peak plug-load power density, W/m².
    pub plugs_w_per_m2: f64,
    /// Occupancy fractions.
    pub occupancy: WeekProfile,
    /// Lighting fractions.
    pub lights: WeekProfile,
    /// Plug-load fractions.
    pub plugs: WeekProfile,
}

impl InternalGains {
    /// DOE/PNNL medium-office prototype values and shapes, exactly as docs/design.md §3 lists them.
    pub fn medium_office() -> Self {
        Self {
            people_per_m2: 0.0565,
            w_per_person: 120.0,
            lights_w_per_m2: 10.55,
            plugs_w_per_m2: 10.33,
            occupancy: WeekProfile {
                weekday: steps(&[
                    (0, 0.0),
                    (6, 0.1),
                    (7, 0.2),
                    (8, 0.95),
                    (12, 0.5),
                    (13, 0.95),
                    (17, 0.3),
                    (18, 0.1),
                    (22, 0.05),
                ]),
                saturday: steps(&[
                    (0, 0.0),
                    (6, 0.1),
                    (8, 0.3),
                    (12, 0.1),
                    (17, 0.05),
                    (19, 0.0),
                ]),
                sunday: steps(&[(0, 0.0), (6, 0.05), (18, 0.0)]),
            },
            lights: WeekProfile {
                weekday: steps(&[
                    (0, 0.05),
                    (5, 0.1),
                    (7, 0.3),
                    (8, 0.9),
                    (17, 0.5),
                    (18, 0.3),
                    (20, 0.2),
                    (22, 0.1),
                    (23, 0.05),
                ]),
                saturday: steps(&[(0, 0.05), (6, 0.1), (8, 0.3), (12, 0.15), (17, 0.05)]),
                sunday: steps(&[(0, 0.05)]),
            },
            plugs: WeekProfile {
                weekday: steps(&[
                    (0, 0.4),
                    (8, 0.9),
                    (12, 0.8),
                    (13, 0.9),
                    (17, 0.5),
                    (18, 0.4),
                ]),
                saturday: steps(&[(0, 0.3), (6, 0.4), (8, 0.5), (12, 0.35), (17, 0.3)]),
                sunday: steps(&[(0, 0.3)]),
            },
        }
    }

    /// Design peak gain, W/m²: people·W/person + lights + plugs (all fractions 1).
    pub fn design_peak_w_per_m2(&self) -> f64 {
        self.people_per_m2 * self.w_per_person + self.lights_w_per_m2 + self.plugs_w_per_m2
    }

    /// Total gain for the given fractions, W/m².
    pub fn total_w_per_m2(&self, f: &GainFractions) -> f64 {
        f.occupancy * self.people_per_m2 * self.w_per_person
            + f.lights * self.lights_w_per_m2
            + f.plugs * self.plugs_w_per_m2
    }
}

/// A comfort band [T_heat, T_cool], °C.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ComfortBand {
    /// Lower limit T_heat, °C.
    pub t_heat_c: f64,
    /// Upper limit T_cool, °C.
    pub t_cool_c: f64,
}

impl ComfortBand {
    /// The stricter band: the intersection [max T_heat, min T_cool].
    pub fn intersect(&self, other: &ComfortBand) -> ComfortBand {
        ComfortBand {
            t_heat_c: self.t_heat_c.max(other.t_heat_c),
            t_cool_c: self.t_cool_c.min(other.t_cool_c),
        }
    }

    /// Distance of `t_c` outside the band, K (0 inside): the integrand of BOPTEST `tdis`.
    pub fn violation_k(&self, t_c: f64) -> f64 {
        (self.t_heat_c - t_c).max(t_c - self.t_cool_c).max(0.0)
    }
}

/// Occupancy-dependent limits: comfort band and cooling-supply upper limit T_sc^u.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OccupancyLimits {
    /// First occupied hour of a weekday (inclusive), h.
    pub occupied_start_h: f64,
    /// End of the occupied period (exclusive), h.
    pub occupied_end_h: f64,
    /// Band while occupied.
    pub occupied_band: ComfortBand,
    /// Band otherwise.
    pub unoccupied_band: ComfortBand,
    /// T_sc^u while occupied (dehumidification stand-in), °C.
    pub t_sc_upper_occupied_c: f64,
    /// T_sc^u otherwise (the coil may rest), °C.
    pub t_sc_upper_unoccupied_c: f64,
}

impl OccupancyLimits {
    /// docs/design.md §3/§8: weekdays 07:00-19:00 21-24 °C and T_sc ≤ 20 °C, otherwise
    /// 15.6-26.7 °C and T_sc ≤ 30 °C.
    pub fn medium_office() -> Self {
        Self {
            occupied_start_h: 7.0,
            occupied_end_h: 19.0,
            occupied_band: ComfortBand {
                t_heat_c: 21.0,
                t_cool_c: 24.0,
            },
            unoccupied_band: ComfortBand {
                t_heat_c: 15.6,
                t_cool_c: 26.7,
            },
            t_sc_upper_occupied_c: 20.0,
            t_sc_upper_unoccupied_c: 30.0,
        }
    }
}

/// All schedules of a building on a weather year's calendar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Calendar that decides the day types (from the weather).
    pub calendar: Calendar,
    /// Internal gains.
    pub gains: InternalGains,
    /// Comfort band and T_sc^u.
    pub limits: OccupancyLimits,
}

impl Schedule {
    /// The medium-office schedules of docs/design.md §3 on `calendar`.
    pub fn medium_office(calendar: Calendar) -> Self {
        Self {
            calendar,
            gains: InternalGains::medium_office(),
            limits: OccupancyLimits::medium_office(),
        }
    }

    /// Day type and hour of day (0-23) at `t_s`.
    fn day_and_hour(&self, t_s: f64) -> (DayType, usize) {
        let hour = (self.calendar.seconds_of_day(t_s) / HOUR_S).floor();
        (
            self.calendar.day_type(t_s),
            (hour.max(0.0) as usize).min(23),
        )
    }

    /// Occupancy, lights and plug fractions at `t_s`.
    pub fn fractions(&self, t_s: f64) -> GainFractions {
        let (day, hour) = self.day_and_hour(t_s);
        GainFractions {
            occupancy: self.gains.occupancy.fraction(day, hour),
            lights: self.gains.lights.fraction(day, hour),
            plugs: self.gains.plugs.fraction(day, hour),
        }
    }

    /// Total internal gain at `t_s`, W/m² of floor.
    pub fn gain_w_per_m2(&self, t_s: f64) -> f64 {
        self.gains.total_w_per_m2(&self.fractions(t_s))
    }

    /// Q_occ,i at `t_s` for zones of the given floor areas, W.
    pub fn internal_gains_w(&self, t_s: f64, floor_areas_m2: &[f64]) -> Vec<f64> {
        let g = self.gain_w_per_m2(t_s);
        floor_areas_m2.iter().map(|a| g * a).collect()
    }

    /// As [`Schedule::internal_gains_w`], written into `out` (no allocation, for inner
    /// loops); `out` is filled up to the shorter of the two lengths.
    pub fn internal_gains_into(&self, t_s: f64, floor_areas_m2: &[f64], out: &mut [f64]) {
        let g = self.gain_w_per_m2(t_s);
        for (o, a) in out.iter_mut().zip(floor_areas_m2) {
            *o = g * a;
        }
    }

    /// True in occupied hours: weekdays [07:00, 19:00).
    pub fn occupied(&self, t_s: f64) -> bool {
        let h = self.calendar.seconds_of_day(t_s) / HOUR_S;
        self.calendar.day_type(t_s) == DayType::Weekday
            && h >= self.limits.occupied_start_h
            && h < self.limits.occupied_end_h
    }

    /// Comfort band in force at `t_s`.
    pub fn comfort_band(&self, t_s: f64) -> ComfortBand {
        if self.occupied(t_s) {
            self.limits.occupied_band
        } else {
            self.limits.unoccupied_band
        }
    }

    /// Comfort band for a constraint at the sample node `t_s` (docs/design.md §8): the intersection
    /// of the bands in force on the two sample intervals that meet at the node,
    /// [t_s − dt_s, t_s) and [t_s, t_s + dt_s), each read at its midpoint. Away from a
    /// change it is the band at t_s; on 07:00 and 19:00 it is the occupied band, so the
    /// zones may not leave it inside the last occupied sample. A non-positive dt_s gives
    /// the band at t_s.
    pub fn comfort_band_strict(&self, t_s: f64, dt_s: f64) -> ComfortBand {
        let here = self.comfort_band(t_s);
        if dt_s > 0.0 {
            let before = self.comfort_band(t_s - 0.5 * dt_s);
            let after = self.comfort_band(t_s + 0.5 * dt_s);
            here.intersect(&before).intersect(&after)
        } else {
            here
        }
    }

    /// Upper limit T_sc^u at `t_s`, °C (20 occupied, 30 otherwise).
    pub fn t_sc_upper_c(&self, t_s: f64) -> f64 {
        if self.occupied(t_s) {
            self.limits.t_sc_upper_occupied_c
        } else {
            self.limits.t_sc_upper_unoccupied_c
        }
    }

    /// T_sc^u for a constraint at the node `t_s`: the smaller of the values on the two
    /// intervals meeting there (same rule as [`Schedule::comfort_band_strict`]).
    pub fn t_sc_upper_strict_c(&self, t_s: f64, dt_s: f64) -> f64 {
        let here = self.t_sc_upper_c(t_s);
        if dt_s > 0.0 {
            here.min(self.t_sc_upper_c(t_s - 0.5 * dt_s))
                .min(self.t_sc_upper_c(t_s + 0.5 * dt_s))
        } else {
            here
        }
    }
}
