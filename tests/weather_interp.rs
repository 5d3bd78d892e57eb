//! Interpolation properties (docs/design.md §3) on the real Miami year and on the embedded year:
//! irradiance keeps every hour's mean, is ≥ 0 and is 0 in dark hours; temperature passes
//! through the hour-end points and is linear between them.

use lbmpc::weather::calendar::HOUR_S;
use lbmpc::weather::{weather_file, Weather, WeatherSample, MIAMI_TMY3_EPW};

fn miami() -> Weather {
    let path = weather_file(MIAMI_TMY3_EPW).unwrap_or_else(|e| panic!("test fixture missing: {e}"));
    Weather::from_epw(path).expect("Miami parses")
}

/// Sub-steps per hour for the numerical hour means: the interpolant is piecewise linear
/// with nodes at 0, ½ and 1 h, so the trapezoid rule on 1-minute steps is exact.
const STEPS: usize = 60;

type Getter = fn(&WeatherSample) -> f64;
const IRRADIANCES: [(&str, Getter); 3] = [
    ("GHI", |s| s.ghi_w_per_m2),
    ("DNI", |s| s.dni_w_per_m2),
    ("DHI", |s| s.dhi_w_per_m2),
];

fn check_irradiance(w: &Weather) -> f64 {
    let mut worst_rel = 0.0f64;
    for h in 0..w.hourly().len() {
        let rec = w.hourly()[h];
        let file = [rec.ghi_w_per_m2, rec.dni_w_per_m2, rec.dhi_w_per_m2];
        let t0 = h as f64 * HOUR_S;
        let samples: Vec<WeatherSample> = (0..=STEPS)
            .map(|s| w.at(t0 + s as f64 * HOUR_S / STEPS as f64))
            .collect();
        for (k, (name, get)) in IRRADIANCES.iter().enumerate() {
            let v: Vec<f64> = samples.iter().map(get).collect();
            // The end sample belongs to the next hour but the function is continuous.
            let mean = (v.iter().sum::<f64>() - 0.5 * (v[0] + v[STEPS])) / STEPS as f64;
            let rel = (mean - file[k]).abs() / file[k].max(1.0);
            worst_rel = worst_rel.max(rel);
            assert!(
                rel < 1e-6,
                "{name} hour {h}: mean {mean} vs file {}",
                file[k]
            );
            assert!(
                v.iter().all(|x| *x >= 0.0),
                "{name} hour {h} negative: {v:?}"
            );
            if file[k] == 0.0 {
                assert!(
                    v.iter().all(|x| *x == 0.0),
                    "{name} hour {h} not dark: {v:?}"
                );
            }
        }
    }
    worst_rel
}

#[test]
fn miami_irradiance_keeps_hour_means_sign_and_darkness() {
    let w = miami();
    let worst = check_irradiance(&w);
    println!("Miami: worst relative hour-mean error {worst:.2e}");
}

#[test]
fn embedded_irradiance_keeps_hour_means_sign_and_darkness() {
    let w = Weather::embedded_june_miami();
    let worst = check_irradiance(&w);
    println!("embedded: worst relative hour-mean error {worst:.2e}");
}

#[test]
fn irradiance_is_continuous_across_hour_boundaries() {
    let w = miami();
    let eps = 1e-6;
    for h in 1..w.hourly().len() {
        let t = h as f64 * HOUR_S;
        let (a, b) = (w.at(t - eps), w.at(t));
        assert!(
            (a.ghi_w_per_m2 - b.ghi_w_per_m2).abs() < 1e-3,
            "GHI jump at hour {h}"
        );
        assert!(
            (a.dni_w_per_m2 - b.dni_w_per_m2).abs() < 1e-3,
            "DNI jump at hour {h}"
        );
    }
}

#[test]
fn temperature_passes_through_hour_end_points_and_is_linear() {
    let w = miami();
    let n = w.hourly().len();
    for h in 0..n {
        let t_end = (h + 1) as f64 * HOUR_S;
        let point = w.hourly()[h].t_amb_c;
        assert!((w.at(t_end).t_amb_c - point).abs() < 1e-12, "hour {h}");
        let prev = w.hourly()[(h + n - 1) % n].t_amb_c;
        let quarter = w.at(t_end - 0.75 * HOUR_S).t_amb_c;
        assert!(
            (quarter - (prev + 0.25 * (point - prev))).abs() < 1e-9,
            "hour {h}"
        );
    }
    // The year wraps: t = 0 is the last row's end-of-year value.
    assert_eq!(w.at(0.0).t_amb_c, w.hourly()[n - 1].t_amb_c);
    let year = n as f64 * HOUR_S;
    assert_eq!(w.at(year + 1800.0), w.at(1800.0));
}

#[test]
fn sample_returns_point_values_on_the_grid() {
    let w = miami();
    let t0 = 155.0 * 86_400.0;
    let s = w.sample(t0, 288, 300.0);
    assert_eq!(s.len(), 288);
    for (k, x) in s.iter().enumerate() {
        assert_eq!(*x, w.at(t0 + k as f64 * 300.0));
    }
    assert!(w.at(f64::NAN).t_amb_c.is_nan());
}
