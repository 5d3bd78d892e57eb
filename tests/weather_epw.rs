//! EPW reader against the real Miami and Tampa TMY3 files and corrupted copies of them.

use lbmpc::weather::calendar::{Calendar, HOUR_S};
use lbmpc::weather::epw::{self, EpwError};
use lbmpc::weather::{
    weather_file, Weather, WeatherError, Weekday, MIAMI_TMY3_EPW, TAMPA_TMY3_EPW,
};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    weather_file(name).unwrap_or_else(|e| panic!("test fixture missing: {e}"))
}

fn miami_text() -> String {
    std::fs::read_to_string(fixture(MIAMI_TMY3_EPW)).expect("readable Miami EPW")
}

/// Writes `text` to a unique temporary file and parses it with `read_epw`.
fn parse_copy(tag: &str, text: &str) -> Result<epw::EpwData, EpwError> {
    let path = std::env::temp_dir().join(format!(
        "lbmpc-weather-test-{}-{tag}.epw",
        std::process::id()
    ));
    std::fs::write(&path, text).expect("temp file writable");
    let result = epw::read_epw(&path);
    let _ = std::fs::remove_file(&path);
    result
}

/// The Miami text with field `field` (0-based) of 1-based line `line` replaced.
fn with_field(text: &str, line: usize, field: usize, value: &str) -> String {
    text.split_inclusive('\n')
        .enumerate()
        .map(|(i, l)| {
            if i + 1 != line {
                return l.to_string();
            }
            let (body, end) = match l.find(['\r', '\n']) {
                Some(p) => l.split_at(p),
                None => (l, ""),
            };
            let mut f: Vec<&str> = body.split(',').collect();
            f[field] = value;
            format!("{}{end}", f.join(","))
        })
        .collect()
}

#[test]
fn miami_header_location_and_calendar() {
    let w = Weather::from_epw(fixture(MIAMI_TMY3_EPW)).expect("Miami parses");
    let loc = w.location();
    assert_eq!(
        (loc.latitude_deg, loc.longitude_deg, loc.utc_offset_h),
        (25.82, -80.30, -5.0)
    );
    assert_eq!(w.calendar().first_weekday, Weekday::Sunday);
    assert!(w.source().ends_with(MIAMI_TMY3_EPW), "{}", w.source());
    assert_eq!(w.hourly().len(), 8760);
}

#[test]
fn miami_june_statistics() {
    let w = Weather::from_epw(fixture(MIAMI_TMY3_EPW)).expect("Miami parses");
    let june0 = Calendar::day_of_year(6, 1).unwrap() * 24;
    let june = &w.hourly()[june0..june0 + 30 * 24];
    let t: Vec<f64> = june.iter().map(|r| r.t_amb_c).collect();
    let min = t.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = t.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mean = t.iter().sum::<f64>() / t.len() as f64;
    assert_eq!(min, 22.8);
    assert_eq!(max, 32.2);
    assert!((mean - 27.68).abs() < 0.005, "June mean dry-bulb {mean}");

    let (imax, gmax) = june
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.ghi_w_per_m2))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    assert_eq!(gmax, 993.0);
    // Row index → (day, hour-ending): hour 13 of 9 June covers 12:00-13:00.
    let t_mid = (june0 + imax) as f64 * HOUR_S + 0.5 * HOUR_S;
    assert_eq!(w.calendar().month_day(t_mid), (6, 9));
    assert_eq!(imax % 24 + 1, 13);

    let june_daily_kwh = june.iter().map(|r| r.ghi_w_per_m2).sum::<f64>() / 30.0 / 1000.0;
    assert!((june_daily_kwh - 5.54).abs() < 0.005, "{june_daily_kwh}");
}

#[test]
fn tampa_parses() {
    let w = Weather::from_epw(fixture(TAMPA_TMY3_EPW)).expect("Tampa parses");
    let loc = w.location();
    assert_eq!((loc.latitude_deg, loc.longitude_deg), (27.97, -82.53));
    assert_eq!(w.calendar().first_weekday, Weekday::Sunday);
    let max_ghi = w
        .hourly()
        .iter()
        .map(|r| r.ghi_w_per_m2)
        .fold(0.0, f64::max);
    assert!((800.0..1200.0).contains(&max_ghi), "{max_ghi}");
}

#[test]
fn short_row_names_the_line() {
    let text = miami_text();
    // Line 100 is data row 92; cut it after the dry-bulb field.
    let corrupted: String = text
        .split_inclusive('\n')
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == 100 {
                let f: Vec<&str> = l.split(',').collect();
                format!("{}\r\n", f[..8].join(","))
            } else {
                l.to_string()
            }
        })
        .collect();
    let err = parse_copy("short", &corrupted).unwrap_err();
    match &err {
        EpwError::ShortRow {
            line,
            found,
            expected,
            ..
        } => assert_eq!((*line, *found, *expected), (100, 8, 35)),
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains(":100:") && msg.contains("lbmpc-weather-test"),
        "{msg}"
    );
}

#[test]
fn non_number_names_line_and_field() {
    let corrupted = with_field(&miami_text(), 4000, 13, "12x");
    let err = parse_copy("nan", &corrupted).unwrap_err();
    match &err {
        EpwError::NotANumber {
            line, field, value, ..
        } => {
            assert_eq!((*line, field.number, value.as_str()), (4000, 14, "12x"));
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains(":4000:") && msg.contains("global horizontal") && msg.contains("12x"),
        "{msg}"
    );
}

#[test]
fn missing_value_markers_are_rejected() {
    let text = miami_text();
    let err = parse_copy("dni9999", &with_field(&text, 20, 14, "9999")).unwrap_err();
    assert!(
        matches!(&err, EpwError::MissingValue { line: 20, field, .. } if field.number == 15),
        "{err:?}"
    );
    let err = parse_copy("t999", &with_field(&text, 21, 6, "99.9")).unwrap_err();
    assert!(
        matches!(&err, EpwError::MissingValue { line: 21, field, .. } if field.number == 7),
        "{err:?}"
    );
    let err = parse_copy("neg", &with_field(&text, 22, 15, "-3")).unwrap_err();
    assert!(
        matches!(&err, EpwError::OutOfRange { line: 22, field, .. } if field.number == 16),
        "{err:?}"
    );
}

#[test]
fn bad_headers_are_named() {
    let text = miami_text();
    let err = parse_copy("lat", &with_field(&text, 1, 6, "north")).unwrap_err();
    match &err {
        EpwError::BadHeader {
            line,
            header,
            field,
            value,
            ..
        } => assert_eq!(
            (*line, *header, *field, value.as_str()),
            (1, "LOCATION", "latitude", "north")
        ),
        other => panic!("wrong error {other:?}"),
    }
    assert!(err.to_string().contains(":1:"), "{err}");

    let err = parse_copy("weekday", &with_field(&text, 8, 4, "Funday")).unwrap_err();
    assert!(
        matches!(
            &err,
            EpwError::BadHeader {
                line: 8,
                field: "start weekday",
                ..
            }
        ),
        "{err:?}"
    );

    let no_location: String = text
        .split_inclusive('\n')
        .filter(|l| !l.starts_with("LOCATION"))
        .collect();
    let err = parse_copy("noloc", &no_location).unwrap_err();
    assert!(
        matches!(
            &err,
            EpwError::MissingHeader {
                header: "LOCATION",
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn rows_must_form_one_ordered_year() {
    let text = miami_text();
    // Swap the hour field of line 9 (1/1 hour 1) to 2.
    let err = parse_copy("seq", &with_field(&text, 9, 3, "2")).unwrap_err();
    assert!(
        matches!(
            &err,
            EpwError::OutOfSequence {
                line: 9,
                hour: 2,
                exp_hour: 1,
                ..
            }
        ),
        "{err:?}"
    );
    let truncated: String = text.split_inclusive('\n').take(8 + 8000).collect();
    let err = parse_copy("rows", &truncated).unwrap_err();
    assert!(
        matches!(
            &err,
            EpwError::RowCount {
                found: 8000,
                expected: 8760,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn unreadable_file_is_an_error_value() {
    let path = std::env::temp_dir().join("lbmpc-weather-test-does-not-exist.epw");
    match Weather::from_epw(&path) {
        Err(WeatherError::Epw(EpwError::Io { path: p, .. })) => assert_eq!(p, path),
        other => panic!("wrong result {other:?}"),
    }
}
