//! The embedded "typical June, Miami" weather: climate statistics, determinism, calendar.

use lbmpc::weather::calendar::{Calendar, DAY_S, HOUR_S};
use lbmpc::weather::embedded::{EMBEDDED_SOURCE, T_MAX_C, T_MIN_C};
use lbmpc::weather::{Weather, Weekday};

const DT_S: f64 = 300.0;

/// Daily GHI totals (kWh/m²) of the 30 June days from 5-minute samples (trapezoid rule).
fn june_daily_ghi_kwh(w: &Weather) -> Vec<f64> {
    let june0 = Calendar::t_s_of_date(6, 1).unwrap();
    let per_day = (DAY_S / DT_S) as usize;
    (0..30)
        .map(|d| {
            let s = w.sample(june0 + d as f64 * DAY_S, per_day + 1, DT_S);
            let sum: f64 = s.iter().map(|x| x.ghi_w_per_m2).sum::<f64>()
                - 0.5 * (s[0].ghi_w_per_m2 + s[per_day].ghi_w_per_m2);
            sum * DT_S / 3.6e6
        })
        .collect()
}

#[test]
fn june_mean_daily_ghi_is_5_54_kwh() {
    let w = Weather::embedded_june_miami();
    let daily = june_daily_ghi_kwh(&w);
    let mean = daily.iter().sum::<f64>() / daily.len() as f64;
    let (lo, hi) = daily
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &d| (l.min(d), h.max(d)));
    println!("embedded June daily GHI: mean {mean:.4}, range {lo:.2}-{hi:.2} kWh/m²");
    assert!((mean - 5.54).abs() < 0.01 * 5.54, "mean daily GHI {mean}");
    // The cloudiness pattern makes the days differ.
    assert!(hi - lo > 1.5, "days too alike: {lo}-{hi}");
    assert!(lo > 1.5, "a day darker than a June overcast day: {lo}");
}

#[test]
fn dry_bulb_daily_extremes_and_times() {
    let w = Weather::embedded_june_miami();
    let june0 = Calendar::t_s_of_date(6, 1).unwrap();
    for d in 0..30 {
        let day0 = june0 + d as f64 * DAY_S;
        let s = w.sample(day0, (DAY_S / DT_S) as usize, DT_S);
        let (imin, tmin) = s.iter().enumerate().fold((0, f64::INFINITY), |a, (i, x)| {
            if x.t_amb_c < a.1 {
                (i, x.t_amb_c)
            } else {
                a
            }
        });
        let (imax, tmax) = s
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |a, (i, x)| {
                if x.t_amb_c > a.1 {
                    (i, x.t_amb_c)
                } else {
                    a
                }
            });
        assert!(
            (tmin - 24.85).abs() < 1e-9 && (tmin - T_MIN_C).abs() < 1e-12,
            "{tmin}"
        );
        assert!(
            (tmax - 30.55).abs() < 1e-9 && (tmax - T_MAX_C).abs() < 1e-12,
            "{tmax}"
        );
        assert_eq!(imin as f64 * DT_S, 6.0 * HOUR_S, "minimum time on day {d}");
        assert_eq!(imax as f64 * DT_S, 15.0 * HOUR_S, "maximum time on day {d}");
    }
}

#[test]
fn deterministic_and_described() {
    let a = Weather::embedded_june_miami();
    let b = Weather::embedded_june_miami();
    assert_eq!(a, b);
    assert_eq!(a.source(), EMBEDDED_SOURCE);
    assert_eq!(a.source(), "embedded typical June, Miami");
    let loc = a.location();
    assert_eq!(
        (loc.latitude_deg, loc.longitude_deg, loc.utc_offset_h),
        (25.82, -80.30, -5.0)
    );
    assert_eq!(a.hourly().len(), 8760);
}

#[test]
fn calendar_is_tmy3() {
    let w = Weather::embedded_june_miami();
    let cal = w.calendar();
    assert_eq!(cal.weekday(0.0), Weekday::Sunday);
    assert_eq!(
        cal.weekday(Calendar::t_s_of_date(6, 1).unwrap()),
        Weekday::Thursday
    );
    assert_eq!(
        cal.weekday(Calendar::t_s_of_date(6, 5).unwrap()),
        Weekday::Monday
    );
}

#[test]
fn covers_may_to_july_with_daylight_and_dark_nights() {
    let w = Weather::embedded_june_miami();
    for (m, d) in [(5, 1), (6, 15), (7, 15), (7, 31)] {
        let day0 = Calendar::t_s_of_date(m, d).unwrap();
        let noon = w.at(day0 + 12.5 * HOUR_S);
        let night = w.at(day0 + 1.0 * HOUR_S);
        assert!(noon.ghi_w_per_m2 > 300.0, "{m}/{d} noon {noon:?}");
        assert!(noon.dni_w_per_m2 > 0.0 && noon.dhi_w_per_m2 > 0.0);
        assert_eq!(night.ghi_w_per_m2, 0.0);
        assert_eq!(night.dni_w_per_m2, 0.0);
        // Closure GHI ≈ DNI·sin α + DHI holds for the hourly means to within the
        // variation of sin α over the hour.
        let h = (day0 / HOUR_S) as usize + 12;
        let r = w.hourly()[h];
        let sin_alt = w
            .sun_position((h as f64 + 0.5) * HOUR_S)
            .altitude_deg
            .to_radians()
            .sin();
        let closure = r.dni_w_per_m2 * sin_alt + r.dhi_w_per_m2;
        assert!(
            (closure - r.ghi_w_per_m2).abs() < 0.02 * r.ghi_w_per_m2,
            "{r:?}"
        );
    }
}

#[test]
fn june_beam_and_diffuse_split_is_miami_like() {
    // Miami TMY3 June means: DNI 3.54, DHI 2.90 kWh/m² per day.
    let w = Weather::embedded_june_miami();
    let june0 = Calendar::day_of_year(6, 1).unwrap() * 24;
    let june = &w.hourly()[june0..june0 + 30 * 24];
    let dni = june.iter().map(|r| r.dni_w_per_m2).sum::<f64>() / 30.0 / 1000.0;
    let dhi = june.iter().map(|r| r.dhi_w_per_m2).sum::<f64>() / 30.0 / 1000.0;
    println!("embedded June daily DNI {dni:.3}, DHI {dhi:.3} kWh/m²");
    assert!((dni - 3.54).abs() < 0.1, "{dni}");
    assert!((dhi - 2.90).abs() < 0.15, "{dhi}");
}
