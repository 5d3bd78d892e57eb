//! Internal gains, comfort band and T_sc^u schedules (docs/design.md §3, §8) on the TMY3 calendar.

use lbmpc::schedule::{ComfortBand, GainFractions, InternalGains, Schedule};
use lbmpc::weather::calendar::{Calendar, DAY_S, HOUR_S};
use lbmpc::weather::{DayType, Weekday};

const OCCUPIED: ComfortBand = ComfortBand {
    t_heat_c: 21.0,
    t_cool_c: 24.0,
};
const UNOCCUPIED: ComfortBand = ComfortBand {
    t_heat_c: 15.6,
    t_cool_c: 26.7,
};
/// office5 floor areas (north, east, south, west, core), m².
const AREAS_M2: [f64; 5] = [207.58, 131.42, 207.58, 131.42, 984.67];

fn sched() -> Schedule {
    Schedule::medium_office(Calendar::TMY3)
}

/// t_s of `hour` (may be fractional) on `day` June.
fn june(day: u32, hour: f64) -> f64 {
    Calendar::t_s_of_date(6, day).unwrap() + hour * HOUR_S
}

fn fr(occupancy: f64, lights: f64, plugs: f64) -> GainFractions {
    GainFractions {
        occupancy,
        lights,
        plugs,
    }
}

#[test]
fn june_calendar_days() {
    let cal = Calendar::TMY3;
    assert_eq!(cal.weekday(june(1, 0.0)), Weekday::Thursday);
    assert_eq!(cal.weekday(june(5, 0.0)), Weekday::Monday);
    assert_eq!(cal.day_type(june(9, 12.0)), DayType::Weekday); // Friday
    assert_eq!(cal.day_type(june(10, 12.0)), DayType::Saturday);
    assert_eq!(cal.day_type(june(11, 12.0)), DayType::Sunday);
    assert_eq!(cal.month_day(june(5, 23.99)), (6, 5));
}

#[test]
fn weekday_fractions_at_sample_hours() {
    let s = sched();
    let mon = |h: f64| s.fractions(june(5, h));
    assert_eq!(mon(0.5), fr(0.0, 0.05, 0.4));
    assert_eq!(mon(5.5), fr(0.0, 0.1, 0.4));
    assert_eq!(mon(6.5), fr(0.1, 0.1, 0.4));
    assert_eq!(mon(7.0), fr(0.2, 0.3, 0.4));
    assert_eq!(mon(10.0), fr(0.95, 0.9, 0.9));
    assert_eq!(mon(12.5), fr(0.5, 0.9, 0.8));
    assert_eq!(mon(16.99), fr(0.95, 0.9, 0.9));
    assert_eq!(mon(17.0), fr(0.3, 0.5, 0.5));
    assert_eq!(mon(19.0), fr(0.1, 0.3, 0.4));
    assert_eq!(mon(21.0), fr(0.1, 0.2, 0.4));
    assert_eq!(mon(22.5), fr(0.05, 0.1, 0.4));
    assert_eq!(mon(23.5), fr(0.05, 0.05, 0.4));
}

#[test]
fn weekend_fractions_at_sample_hours() {
    let s = sched();
    let sat = |h: f64| s.fractions(june(10, h));
    assert_eq!(sat(3.0), fr(0.0, 0.05, 0.3));
    assert_eq!(sat(7.0), fr(0.1, 0.1, 0.4));
    assert_eq!(sat(9.0), fr(0.3, 0.3, 0.5));
    assert_eq!(sat(13.0), fr(0.1, 0.15, 0.35));
    assert_eq!(sat(18.0), fr(0.05, 0.05, 0.3));
    assert_eq!(sat(20.0), fr(0.0, 0.05, 0.3));
    let sun = |h: f64| s.fractions(june(11, h));
    assert_eq!(sun(5.99), fr(0.0, 0.05, 0.3));
    assert_eq!(sun(6.0), fr(0.05, 0.05, 0.3));
    assert_eq!(sun(17.99), fr(0.05, 0.05, 0.3));
    assert_eq!(sun(18.0), fr(0.0, 0.05, 0.3));
}

#[test]
fn gains_total_peak_and_per_zone() {
    let s = sched();
    let g = InternalGains::medium_office();
    // Design peak: 0.0565·120 + 10.55 + 10.33 = 6.78 + 20.88 = 27.66 W/m².
    let peak = g.design_peak_w_per_m2();
    assert!((peak - 27.66).abs() < 1e-12, "{peak}");
    // Largest scheduled total: weekdays 08-12 and 13-17, 0.95·6.78 + 0.9·10.55 + 0.9·10.33.
    let week_max = (0..7 * 24)
        .map(|h| s.gain_w_per_m2(june(5, h as f64 + 0.5)))
        .fold(0.0, f64::max);
    assert!((week_max - 25.233).abs() < 1e-9, "{week_max}");
    assert!((s.gain_w_per_m2(june(5, 10.0)) - week_max).abs() < 1e-12);

    let t = june(5, 12.5); // Monday lunch: 0.5·6.78 + 0.9·10.55 + 0.8·10.33
    let per_m2 = 0.5 * 6.78 + 0.9 * 10.55 + 0.8 * 10.33;
    let q = s.internal_gains_w(t, &AREAS_M2);
    assert_eq!(q.len(), 5);
    for (qi, a) in q.iter().zip(AREAS_M2) {
        assert!((qi - per_m2 * a).abs() < 1e-9 * qi, "{qi}");
    }
    let mut out = [0.0; 5];
    s.internal_gains_into(t, &AREAS_M2, &mut out);
    assert_eq!(out.to_vec(), q);
}

#[test]
fn comfort_band_edges_on_a_weekday() {
    let s = sched();
    let mon = |h: f64| june(5, h);
    assert_eq!(s.comfort_band(mon(6.0 + 59.0 / 60.0)), UNOCCUPIED); // 06:59
    assert_eq!(s.comfort_band(mon(7.0)), OCCUPIED);
    assert_eq!(s.comfort_band(mon(18.0 + 59.0 / 60.0)), OCCUPIED); // 18:59
    assert_eq!(s.comfort_band(mon(19.0)), UNOCCUPIED);
    assert!(!s.occupied(mon(6.99)) && s.occupied(mon(7.0)) && !s.occupied(mon(19.0)));
    assert_eq!(s.t_sc_upper_c(mon(12.0)), 20.0);
    assert_eq!(s.t_sc_upper_c(mon(3.0)), 30.0);
}

#[test]
fn weekends_are_never_occupied() {
    let s = sched();
    for day in [10, 11] {
        for k in 0..288 {
            let t = june(day, 0.0) + k as f64 * 300.0;
            assert!(!s.occupied(t));
            assert_eq!(s.comfort_band(t), UNOCCUPIED);
        }
    }
    // Thursday 1 June is a working day.
    assert!(s.occupied(june(1, 12.0)));
}

#[test]
fn stricter_value_applies_on_change_nodes() {
    let s = sched();
    let dt = 300.0;
    let mon = |h: f64| june(5, h);
    // On the change times the occupied (stricter) band and T_sc limit apply.
    assert_eq!(s.comfort_band_strict(mon(7.0), dt), OCCUPIED);
    assert_eq!(s.comfort_band_strict(mon(19.0), dt), OCCUPIED);
    assert_eq!(s.t_sc_upper_strict_c(mon(7.0), dt), 20.0);
    assert_eq!(s.t_sc_upper_strict_c(mon(19.0), dt), 20.0);
    // One sample away the band is the one in force.
    assert_eq!(s.comfort_band_strict(mon(7.0) - dt, dt), UNOCCUPIED);
    assert_eq!(s.comfort_band_strict(mon(19.0) + dt, dt), UNOCCUPIED);
    assert_eq!(s.t_sc_upper_strict_c(mon(19.0) + dt, dt), 30.0);
    // Everywhere on the 5-minute grid of the week the strict band lies inside the band in
    // force, and equals it away from 07:00 and 19:00 on weekdays.
    for k in 0..7 * 288 {
        let t = mon(0.0) + k as f64 * dt;
        let strict = s.comfort_band_strict(t, dt);
        let here = s.comfort_band(t);
        assert!(strict.t_heat_c >= here.t_heat_c && strict.t_cool_c <= here.t_cool_c);
        let sec = t.rem_euclid(DAY_S);
        let change = s.calendar.day_type(t) == DayType::Weekday
            && (sec == 7.0 * HOUR_S || sec == 19.0 * HOUR_S);
        assert_eq!(strict != here, change && here == UNOCCUPIED, "t = {t}");
        assert!(s.t_sc_upper_strict_c(t, dt) <= s.t_sc_upper_c(t));
    }
    // Degenerate step: just the band at the node.
    assert_eq!(s.comfort_band_strict(mon(19.0), 0.0), UNOCCUPIED);
}

#[test]
fn violation_is_distance_outside_the_band() {
    assert_eq!(OCCUPIED.violation_k(22.0), 0.0);
    assert!((OCCUPIED.violation_k(24.5) - 0.5).abs() < 1e-12);
    assert!((OCCUPIED.violation_k(20.0) - 1.0).abs() < 1e-12);
    assert_eq!(OCCUPIED.intersect(&UNOCCUPIED), OCCUPIED);
}
