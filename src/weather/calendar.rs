//! The weather year's calendar: day index, weekday and month/day of a time `t_s`.
//!
//! Time `t_s` is seconds since 1 January 00:00 local standard time of the weather year.
//! The day index is ⌊t_s / 86400⌋; the weekday counts on from the EPW header's first
//! weekday (TMY3: 1 January is a Sunday, so 1 June is a Thursday). The year has 365 days
//! (TMY files have no 29 February); month/day wrap around the year like the weather does,
//! while the weekday keeps counting (day 365 is the weekday after day 364).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Seconds per day.
pub const DAY_S: f64 = 86_400.0;
/// Seconds per hour.
pub const HOUR_S: f64 = 3_600.0;
/// Days of the (non-leap) weather year.
pub const DAYS_PER_YEAR: usize = 365;
/// Days in each month of a non-leap year (TMY files skip 29 February).
pub const DAYS_IN_MONTH: [u32; 12] = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];

/// Day of the week; the schedules depend on it (weekday, Saturday, Sunday).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Weekday {
    /// Monday.
    Monday,
    /// Tuesday.
    Tuesday,
    /// Wednesday.
    Wednesday,
    /// Thursday.
    Thursday,
    /// Friday.
    Friday,
    /// Saturday.
    Saturday,
    /// Sunday.
    Sunday,
}

impl Weekday {
    /// All weekdays, Monday first (ISO order).
    pub const ALL: [Weekday; 7] = [
        Weekday::Monday,
        Weekday::Tuesday,
        Weekday::Wednesday,
        Weekday::Thursday,
        Weekday::Friday,
        Weekday::Saturday,
        Weekday::Sunday,
    ];

    /// Position in ISO order, Monday = 0.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The weekday `days` days after this one (negative counts back).
    pub fn plus_days(self, days: i64) -> Weekday {
        Weekday::ALL[(self.index() as i64 + days).rem_euclid(7) as usize]
    }

    /// Parses an English weekday name as written in EPW headers (case-insensitive).
    pub fn from_name(name: &str) -> Option<Weekday> {
        let n = name.trim().to_ascii_lowercase();
        Weekday::ALL
            .into_iter()
            .find(|d| d.to_string().to_ascii_lowercase() == n)
    }

    /// Which schedule column applies on this day.
    pub fn day_type(self) -> DayType {
        match self {
            Weekday::Saturday => DayType::Saturday,
            Weekday::Sunday => DayType::Sunday,
            _ => DayType::Weekday,
        }
    }
}

impl fmt::Display for Weekday {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// The three day types of the DOE/PNNL office schedules (holidays are not modelled: TMY3
/// headers declare none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DayType {
    /// Monday to Friday.
    Weekday,
    /// Saturday.
    Saturday,
    /// Sunday.
    Sunday,
}

/// Calendar of the weather year, fixed by the weekday of 1 January.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Calendar {
    /// Weekday of 1 January (day index 0).
    pub first_weekday: Weekday,
}

impl Calendar {
    /// The TMY3 calendar: 1 January is a Sunday.
    pub const TMY3: Calendar = Calendar {
        first_weekday: Weekday::Sunday,
    };

    /// Day index ⌊t_s / 86400⌋ (negative before 1 January).
    pub fn day_index(&self, t_s: f64) -> i64 {
        (t_s / DAY_S).floor() as i64
    }

    /// Seconds since local midnight of the day containing `t_s`, in [0, 86400).
    pub fn seconds_of_day(&self, t_s: f64) -> f64 {
        t_s - self.day_index(t_s) as f64 * DAY_S
    }

    /// Weekday of the day containing `t_s`.
    pub fn weekday(&self, t_s: f64) -> Weekday {
        self.first_weekday.plus_days(self.day_index(t_s))
    }

    /// Schedule day type of the day containing `t_s`.
    pub fn day_type(&self, t_s: f64) -> DayType {
        self.weekday(t_s).day_type()
    }

    /// (month 1-12, day 1-31) of the day containing `t_s`, wrapping around the year.
    pub fn month_day(&self, t_s: f64) -> (u32, u32) {
        let mut doy = self.day_index(t_s).rem_euclid(DAYS_PER_YEAR as i64) as u32;
        for (m, &len) in DAYS_IN_MONTH.iter().enumerate() {
            if doy < len {
                return (m as u32 + 1, doy + 1);
            }
            doy -= len;
        }
        // Unreachable: the month lengths sum to 365 and doy < 365.
        (12, 31)
    }

    /// Day index (0 = 1 January) of a date, or `None` if the date does not exist in a
    /// non-leap year.
    pub fn day_of_year(month: u32, day: u32) -> Option<usize> {
        if !(1..=12).contains(&month) {
            return None;
        }
        let m = month as usize - 1;
        if day == 0 || day > DAYS_IN_MONTH[m] {
            return None;
        }
        Some(DAYS_IN_MONTH[..m].iter().sum::<u32>() as usize + day as usize - 1)
    }

    /// `t_s` of 00:00 on a date (e.g. the control period's start, 5 June), or `None` for a
    /// date that does not exist in a non-leap year.
    pub fn t_s_of_date(month: u32, day: u32) -> Option<f64> {
        Calendar::day_of_year(month, day).map(|d| d as f64 * DAY_S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn month_day_round_trips_every_day_of_the_year() {
        let cal = Calendar::TMY3;
        for doy in 0..DAYS_PER_YEAR {
            let t = doy as f64 * DAY_S + 12.0 * HOUR_S;
            let (m, d) = cal.month_day(t);
            assert_eq!(Calendar::day_of_year(m, d), Some(doy));
        }
        assert_eq!(cal.month_day(0.0), (1, 1));
        assert_eq!(cal.month_day(364.5 * DAY_S), (12, 31));
        assert_eq!(cal.month_day(365.5 * DAY_S), (1, 1));
        assert_eq!(Calendar::day_of_year(2, 29), None);
        assert_eq!(Calendar::day_of_year(13, 1), None);
    }

    #[test]
    fn weekday_names_parse() {
        assert_eq!(Weekday::from_name(" sunday"), Some(Weekday::Sunday));
        assert_eq!(Weekday::from_name("MONDAY"), Some(Weekday::Monday));
        assert_eq!(Weekday::from_name("Sun"), None);
        assert_eq!(Weekday::Sunday.plus_days(-1), Weekday::Saturday);
    }
}
