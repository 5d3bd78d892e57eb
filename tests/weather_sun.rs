//! Sun position against published values for Miami and the facade-irradiance formula.

use lbmpc::weather::calendar::{Calendar, HOUR_S};
use lbmpc::weather::embedded::MIAMI;
use lbmpc::weather::{facade_irradiance_from, sun_position, weather_file, Weather, MIAMI_TMY3_EPW};

/// Facade azimuths (from south, west positive) of office5: north, east, south, west.
const NORTH: f64 = 180.0;
const EAST: f64 = -90.0;
const SOUTH: f64 = 0.0;
const WEST: f64 = 90.0;

fn june(day: u32, hour: f64) -> f64 {
    Calendar::t_s_of_date(6, day).unwrap() + hour * HOUR_S
}

/// Minutes of local standard time of day at which the altitude first (or last) exceeds
/// `threshold_deg` on `day` of June, to 1 s by bisection.
fn crossing_min(day: u32, threshold_deg: f64, rising: bool) -> f64 {
    let f = |h: f64| sun_position(&MIAMI, june(day, h)).altitude_deg - threshold_deg;
    let (mut a, mut b) = if rising { (0.0, 12.0) } else { (24.0, 12.5) };
    assert!(f(a) < 0.0 && f(b) > 0.0);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if f(m) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b) * 60.0
}

#[test]
fn solar_noon_altitude_at_miami_on_21_june() {
    // Published (NOAA / timeanddate, Miami 21 June): solar noon 13:23 EDT = 12:23 EST,
    // altitude 87.6°.
    let (mut best_t, mut best_alt) = (0.0, f64::NEG_INFINITY);
    for s in 0..=(4 * 3600) {
        let t = june(21, 10.0) + s as f64;
        let alt = sun_position(&MIAMI, t).altitude_deg;
        if alt > best_alt {
            (best_t, best_alt) = (t, alt);
        }
    }
    assert!((best_alt - 87.6).abs() < 0.3, "noon altitude {best_alt}");
    let noon_min = (best_t - june(21, 0.0)) / 60.0;
    assert!(
        (noon_min - (12.0 * 60.0 + 23.0)).abs() < 3.0,
        "solar noon at {noon_min} min"
    );
    let sun = sun_position(&MIAMI, best_t);
    assert!(sun.hour_angle_deg.abs() < 0.1, "{sun:?}");
    assert!((sun.declination_deg - 23.44).abs() < 0.05, "{sun:?}");
}

#[test]
fn sunrise_and_sunset_at_miami_on_21_june() {
    // Published: sunrise 06:30 EDT, sunset 20:15 EDT, i.e. 05:30 and 19:15 EST, with the
    // standard −0.833° altitude for refraction and the solar semi-diameter.
    let rise = crossing_min(21, -0.833, true);
    let set = crossing_min(21, -0.833, false);
    println!("sunrise {:.1} min, sunset {:.1} min (EST)", rise, set);
    assert!((rise - 330.0).abs() < 10.0, "sunrise {rise} min");
    assert!((set - 1155.0).abs() < 10.0, "sunset {set} min");
    // Sunrise azimuth: 63° east of north, i.e. −117° from south.
    let az = sun_position(&MIAMI, june(21, rise / 60.0)).azimuth_deg;
    assert!((az + 117.0).abs() < 1.0, "sunrise azimuth {az}");
}

#[test]
fn equation_of_time_extremes() {
    // Published extremes: about −14.2 min around 11 February, +16.4 min around 3 November.
    let feb = sun_position(
        &MIAMI,
        Calendar::t_s_of_date(2, 11).unwrap() + 12.0 * HOUR_S,
    );
    let nov = sun_position(
        &MIAMI,
        Calendar::t_s_of_date(11, 3).unwrap() + 12.0 * HOUR_S,
    );
    assert!((feb.equation_of_time_min + 14.2).abs() < 0.5, "{feb:?}");
    assert!((nov.equation_of_time_min - 16.4).abs() < 0.5, "{nov:?}");
    let dec = sun_position(
        &MIAMI,
        Calendar::t_s_of_date(12, 21).unwrap() + 12.0 * HOUR_S,
    );
    assert!((dec.declination_deg + 23.44).abs() < 0.05, "{dec:?}");
}

#[test]
fn azimuth_is_east_negative_in_the_morning_and_west_positive_after_noon() {
    for day in [1, 9, 21, 30] {
        let morning = sun_position(&MIAMI, june(day, 9.0));
        let afternoon = sun_position(&MIAMI, june(day, 16.0));
        assert!(morning.is_up() && afternoon.is_up());
        assert!(morning.azimuth_deg < -60.0, "{morning:?}");
        assert!(afternoon.azimuth_deg > 60.0, "{afternoon:?}");
        assert!(morning.hour_angle_deg < 0.0 && afternoon.hour_angle_deg > 0.0);
    }
    let night = sun_position(&MIAMI, june(9, 1.0));
    assert!(!night.is_up() && night.altitude_deg < -30.0, "{night:?}");
}

#[test]
fn facade_irradiance_follows_the_sun() {
    let path = weather_file(MIAMI_TMY3_EPW).unwrap_or_else(|e| panic!("test fixture missing: {e}"));
    let w = Weather::from_epw(path).expect("Miami parses");
    // 9 June is the sunniest June day of the file (GHI 993 W/m² in hour 13).
    let (am, pm) = (june(9, 9.0), june(9, 16.0));
    let e_am = w.facade_irradiance_w_per_m2(am, EAST);
    let w_am = w.facade_irradiance_w_per_m2(am, WEST);
    let e_pm = w.facade_irradiance_w_per_m2(pm, EAST);
    let w_pm = w.facade_irradiance_w_per_m2(pm, WEST);
    println!("9 June 09:00 east {e_am:.0} west {w_am:.0}; 16:00 east {e_pm:.0} west {w_pm:.0}");
    assert!(e_am > 2.0 * w_am, "morning east {e_am} vs west {w_am}");
    assert!(w_pm > 2.0 * e_pm, "afternoon west {w_pm} vs east {e_pm}");

    // The formula itself, at an instant with the sun up.
    let s = w.at(am);
    let sun = w.sun_position(am);
    let cos_theta =
        sun.altitude_deg.to_radians().cos() * (sun.azimuth_deg - EAST).to_radians().cos();
    let expected =
        s.dni_w_per_m2 * cos_theta.max(0.0) + 0.5 * s.dhi_w_per_m2 + 0.1 * s.ghi_w_per_m2;
    assert!((e_am - expected).abs() < 1e-9 * expected);
    // The west facade does not see the morning beam: only sky and ground terms.
    let diffuse_only = 0.5 * s.dhi_w_per_m2 + 0.1 * s.ghi_w_per_m2;
    assert!((w_am - diffuse_only).abs() < 1e-9 * diffuse_only.max(1.0));
    // In June at 25.8° N the morning sun is north of east: the north facade gets beam.
    let early = june(9, 7.0);
    let se = w.at(early);
    let north_diffuse = 0.5 * se.dhi_w_per_m2 + 0.1 * se.ghi_w_per_m2;
    assert!(w.facade_irradiance_w_per_m2(early, NORTH) > north_diffuse + 1.0);
    assert!(w.facade_irradiance_w_per_m2(june(9, 12.4), SOUTH) >= 0.0);
}

#[test]
fn no_beam_on_facades_when_the_sun_is_down() {
    let w = Weather::embedded_june_miami();
    let t = june(9, 5.2); // before the geometric sunrise
    let sun = w.sun_position(t);
    assert!(!sun.is_up(), "{sun:?}");
    let mut s = w.at(t);
    s.dni_w_per_m2 = 500.0; // even a (spurious) beam value must not reach the facade
    for az in [NORTH, EAST, SOUTH, WEST] {
        let i = facade_irradiance_from(&sun, &s, az);
        assert_eq!(i, 0.5 * s.dhi_w_per_m2 + 0.1 * s.ghi_w_per_m2);
    }
}

#[test]
fn several_facades_at_once_match_one_by_one() {
    let w = Weather::embedded_june_miami();
    let az = [NORTH, EAST, SOUTH, WEST];
    for h in [6.5, 9.0, 12.4, 15.0, 19.0] {
        let t = june(7, h);
        let mut out = [0.0; 4];
        w.facade_irradiances_into(t, &az, &mut out);
        for (o, a) in out.iter().zip(az) {
            assert_eq!(*o, w.facade_irradiance_w_per_m2(t, a));
        }
    }
}
