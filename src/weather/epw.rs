//! Reader for EnergyPlus weather files (EPW), the format of the TMY3 files in `data/weather`.
//!
//! An EPW file is eight comma-separated header lines (`LOCATION`, …, `DATA PERIODS`)
//! followed by one row per hour. We read from the header the latitude, longitude and UTC
//! offset (`LOCATION` fields 7-9, 1-based with the keyword as field 1) and the weekday of
//! 1 January (`DATA PERIODS`), and from each row, with fields numbered from 1 as in the
//! EnergyPlus documentation (year, month, day, hour, minute, data source, dry-bulb, …):
//! dry-bulb temperature (field 7, 0-based index 6), global horizontal (field 14, index 13),
//! direct normal (field 15, index 14) and diffuse horizontal irradiance (field 16,
//! index 15). The hour field is hour-ending (hour 1 is 00:00-01:00); the temperature is
//! the value at the end of the hour and the irradiances are the hour's means (Wh/m² over
//! the hour). Exactly one full non-leap year (8760 rows from 1/1 hour 1 in order) is
//! accepted, as TMY files are. Every problem is an [`EpwError`] naming the file, the
//! line and the field.

use super::{HourlyRecord, Location, HOURS_PER_YEAR};
use crate::weather::calendar::{Calendar, Weekday};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A data-row field we read: its 1-based EPW field number and its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpwField {
    /// 1-based field number as in the EnergyPlus auxiliary-programs documentation.
    pub number: usize,
    /// Human-readable name for error messages.
    pub name: &'static str,
}

impl EpwField {
    /// 0-based index into the comma-split row.
    pub fn index(self) -> usize {
        self.number - 1
    }
}

impl std::fmt::Display for EpwField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "field {} ({})", self.number, self.name)
    }
}

/// Month (field 2).
pub const MONTH: EpwField = EpwField {
    number: 2,
    name: "month",
};
/// Day of month (field 3).
pub const DAY: EpwField = EpwField {
    number: 3,
    name: "day",
};
/// Hour, hour-ending 1-24 (field 4).
pub const HOUR: EpwField = EpwField {
    number: 4,
    name: "hour",
};
/// Dry-bulb temperature, °C (field 7).
pub const DRY_BULB: EpwField = EpwField {
    number: 7,
    name: "dry-bulb temperature",
};
/// Global horizontal irradiance, Wh/m² over the hour (field 14).
pub const GHI: EpwField = EpwField {
    number: 14,
    name: "global horizontal irradiance",
};
/// Direct normal irradiance, Wh/m² over the hour (field 15).
pub const DNI: EpwField = EpwField {
    number: 15,
    name: "direct normal irradiance",
};
/// Diffuse horizontal irradiance, Wh/m² over the hour (field 16).
pub const DHI: EpwField = EpwField {
    number: 16,
    name: "diffuse horizontal irradiance",
};

/// EPW missing-value marker for the dry-bulb temperature (values ≥ 99.9 are missing).
pub const MISSING_DRY_BULB: f64 = 99.9;
/// EPW missing-value marker for irradiances (values ≥ 9999 are missing).
pub const MISSING_IRRADIANCE: f64 = 9999.0;

/// What can be wrong with an EPW file. Every variant names the file and, where there is
/// one, the 1-based line and the field.
#[derive(Debug, Error)]
pub enum EpwError {
    /// The file could not be read.
    #[error("{path}: cannot read weather file: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file is not text (EPW files are ASCII; UTF-8 is accepted).
    #[error("{path}:{line}: not valid UTF-8 text (byte {byte} of the file)")]
    NotText {
        /// File.
        path: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 0-based offset of the first invalid byte.
        byte: usize,
    },
    /// A required header line is absent.
    #[error("{path}: missing `{header}` header line before the data rows")]
    MissingHeader {
        /// File.
        path: PathBuf,
        /// Header keyword.
        header: &'static str,
    },
    /// A header field is missing, not a number or not acceptable.
    #[error("{path}:{line}: `{header}` header, {field}: bad value `{value}` ({reason})")]
    BadHeader {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Header keyword.
        header: &'static str,
        /// Field name.
        field: &'static str,
        /// Offending text (empty when the field is absent).
        value: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A data row has fewer fields than the file's rows have (or than we read).
    #[error("{path}:{line}: short data row: {found} fields, expected {expected}")]
    ShortRow {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A field that must be a number is not one.
    #[error("{path}:{line}: {field}: `{value}` is not a number")]
    NotANumber {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Field.
        field: EpwField,
        /// Offending text.
        value: String,
    },
    /// A field holds the EPW missing-value marker.
    #[error("{path}:{line}: {field}: missing value `{value}`")]
    MissingValue {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Field.
        field: EpwField,
        /// Offending text.
        value: String,
    },
    /// A field is a number outside its physical range.
    #[error("{path}:{line}: {field}: value {value} outside [{min}, {max}]")]
    OutOfRange {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Field.
        field: EpwField,
        /// Offending value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A row's month/day/hour is not the next hour of the year.
    #[error(
        "{path}:{line}: row is {month}/{day} hour {hour}, expected {exp_month}/{exp_day} hour {exp_hour} (rows must be one full year, hourly, in order)"
    )]
    OutOfSequence {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Month found.
        month: i64,
        /// Day found.
        day: i64,
        /// Hour found.
        hour: i64,
        /// Month expected.
        exp_month: u32,
        /// Day expected.
        exp_day: u32,
        /// Hour expected.
        exp_hour: u32,
    },
    /// The file does not hold exactly one year of hourly rows.
    #[error("{path}: {found} data rows, expected {expected} (one non-leap year, hourly)")]
    RowCount {
        /// File.
        path: PathBuf,
        /// Rows found.
        found: usize,
        /// Rows expected.
        expected: usize,
    },
}

/// The content of an EPW file that the project uses.
#[derive(Debug, Clone, PartialEq)]
pub struct EpwData {
    /// Site from the `LOCATION` header.
    pub location: Location,
    /// Calendar from the `DATA PERIODS` header.
    pub calendar: Calendar,
    /// 8760 hourly records, hour 0 = 1 January 00:00-01:00.
    pub records: Vec<HourlyRecord>,
}

/// Reads and validates an EPW file.
pub fn read_epw(path: &Path) -> Result<EpwData, EpwError> {
    let bytes = std::fs::read(path).map_err(|source| EpwError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let byte = e.valid_up_to();
        EpwError::NotText {
            path: path.to_path_buf(),
            line: bytes[..byte].iter().filter(|&&b| b == b'\n').count() + 1,
            byte,
        }
    })?;
    parse_epw(text, path)
}

/// Parses EPW text; `path` is only used to name the file in errors.
pub fn parse_epw(text: &str, path: &Path) -> Result<EpwData, EpwError> {
    let mut location = None;
    let mut calendar = None;
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    for (line, raw) in lines.by_ref() {
        let fields: Vec<&str> = raw.split(',').collect();
        match fields[0].trim_start_matches('\u{feff}').trim() {
            "LOCATION" => location = Some(parse_location(&fields, line, path)?),
            "DATA PERIODS" => {
                calendar = Some(parse_data_periods(&fields, line, path)?);
                break;
            }
            _ => {}
        }
    }
    let missing = |header| EpwError::MissingHeader {
        path: path.to_path_buf(),
        header,
    };
    let calendar = calendar.ok_or_else(|| missing("DATA PERIODS"))?;
    let location = location.ok_or_else(|| missing("LOCATION"))?;

    let mut records = Vec::with_capacity(HOURS_PER_YEAR);
    let mut expected_fields = 0;
    for (line, raw) in lines {
        if raw.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = raw.split(',').collect();
        if expected_fields == 0 {
            expected_fields = fields.len().max(DHI.number);
        }
        if fields.len() < expected_fields {
            return Err(EpwError::ShortRow {
                path: path.to_path_buf(),
                line,
                found: fields.len(),
                expected: expected_fields,
            });
        }
        let row = Row {
            fields: &fields,
            line,
            path,
        };
        let r = records.len();
        if r < HOURS_PER_YEAR {
            row.check_sequence(r)?;
        }
        let t_amb_c = row.number(DRY_BULB)?;
        if t_amb_c >= MISSING_DRY_BULB {
            return Err(row.missing(DRY_BULB));
        }
        row.range(DRY_BULB, t_amb_c, -70.0, 70.0)?;
        let mut irr = [0.0; 3];
        for (v, field) in irr.iter_mut().zip([GHI, DNI, DHI]) {
            *v = row.number(field)?;
            if *v >= MISSING_IRRADIANCE {
                return Err(row.missing(field));
            }
            row.range(field, *v, 0.0, 2000.0)?;
        }
        records.push(HourlyRecord {
            t_amb_c,
            ghi_w_per_m2: irr[0],
            dni_w_per_m2: irr[1],
            dhi_w_per_m2: irr[2],
        });
    }
    if records.len() != HOURS_PER_YEAR {
        return Err(EpwError::RowCount {
            path: path.to_path_buf(),
            found: records.len(),
            expected: HOURS_PER_YEAR,
        });
    }
    Ok(EpwData {
        location,
        calendar,
        records,
    })
}

/// One data row with what is needed to report its errors.
struct Row<'a> {
    fields: &'a [&'a str],
    line: usize,
    path: &'a Path,
}

impl Row<'_> {
    fn text(&self, field: EpwField) -> &str {
        self.fields[field.index()].trim()
    }

    fn number(&self, field: EpwField) -> Result<f64, EpwError> {
        let s = self.text(field);
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(EpwError::NotANumber {
                path: self.path.to_path_buf(),
                line: self.line,
                field,
                value: s.to_string(),
            }),
        }
    }

    fn integer(&self, field: EpwField) -> Result<i64, EpwError> {
        let s = self.text(field);
        s.parse::<i64>().map_err(|_| EpwError::NotANumber {
            path: self.path.to_path_buf(),
            line: self.line,
            field,
            value: s.to_string(),
        })
    }

    fn missing(&self, field: EpwField) -> EpwError {
        EpwError::MissingValue {
            path: self.path.to_path_buf(),
            line: self.line,
            field,
            value: self.text(field).to_string(),
        }
    }

    fn range(&self, field: EpwField, value: f64, min: f64, max: f64) -> Result<(), EpwError> {
        if (min..=max).contains(&value) {
            Ok(())
        } else {
            Err(EpwError::OutOfRange {
                path: self.path.to_path_buf(),
                line: self.line,
                field,
                value,
                min,
                max,
            })
        }
    }

    /// Checks that this is row `r` (0-based) of the year: date of day ⌊r/24⌋, hour r%24+1.
    fn check_sequence(&self, r: usize) -> Result<(), EpwError> {
        let (month, day, hour) = (
            self.integer(MONTH)?,
            self.integer(DAY)?,
            self.integer(HOUR)?,
        );
        let (exp_month, exp_day) = Calendar::TMY3.month_day((r / 24) as f64 * 86_400.0);
        let exp_hour = (r % 24 + 1) as u32;
        if (month, day, hour) != (exp_month as i64, exp_day as i64, exp_hour as i64) {
            return Err(EpwError::OutOfSequence {
                path: self.path.to_path_buf(),
                line: self.line,
                month,
                day,
                hour,
                exp_month,
                exp_day,
                exp_hour,
            });
        }
        Ok(())
    }
}

fn bad_header(
    path: &Path,
    line: usize,
    header: &'static str,
    field: &'static str,
    value: &str,
    reason: &'static str,
) -> EpwError {
    EpwError::BadHeader {
        path: path.to_path_buf(),
        line,
        header,
        field,
        value: value.to_string(),
        reason,
    }
}

/// `LOCATION,name,state,country,source,WMO,latitude,longitude,time zone,elevation`.
fn parse_location(fields: &[&str], line: usize, path: &Path) -> Result<Location, EpwError> {
    let number = |idx: usize, field: &'static str, min: f64, max: f64| -> Result<f64, EpwError> {
        let s = fields.get(idx).map(|s| s.trim()).unwrap_or("");
        let v: f64 = s
            .parse()
            .map_err(|_| bad_header(path, line, "LOCATION", field, s, "not a number"))?;
        if !(min..=max).contains(&v) {
            return Err(bad_header(path, line, "LOCATION", field, s, "out of range"));
        }
        Ok(v)
    };
    Ok(Location {
        latitude_deg: number(6, "latitude", -90.0, 90.0)?,
        longitude_deg: number(7, "longitude", -180.0, 180.0)?,
        utc_offset_h: number(8, "time zone", -12.0, 14.0)?,
    })
}

/// `DATA PERIODS,count,records per hour,name,start weekday,start date,end date`.
fn parse_data_periods(fields: &[&str], line: usize, path: &Path) -> Result<Calendar, EpwError> {
    let get = |idx: usize| fields.get(idx).map(|s| s.trim()).unwrap_or("");
    let bad =
        |field, value: &str, reason| bad_header(path, line, "DATA PERIODS", field, value, reason);
    if get(1) != "1" {
        return Err(bad(
            "number of periods",
            get(1),
            "only one data period is supported",
        ));
    }
    if get(2) != "1" {
        return Err(bad(
            "records per hour",
            get(2),
            "only hourly data is supported",
        ));
    }
    let first_weekday = Weekday::from_name(get(4))
        .ok_or_else(|| bad("start weekday", get(4), "not a weekday name"))?;
    let date = |s: &str| -> Option<(u32, u32)> {
        let (m, d) = s.split_once('/')?;
        Some((m.trim().parse().ok()?, d.trim().parse().ok()?))
    };
    if date(get(5)) != Some((1, 1)) {
        return Err(bad("start date", get(5), "the period must start on 1/1"));
    }
    if date(get(6)) != Some((12, 31)) {
        return Err(bad("end date", get(6), "the period must end on 12/31"));
    }
    Ok(Calendar { first_weekday })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic year: T = day + hour/100, GHI = 10·hour in daytime, DNI = GHI/2,
    /// DHI = GHI/4; with a byte-order mark and CRLF line ends.
    fn synthetic() -> String {
        let mut s = String::from("\u{feff}LOCATION,Test,XX,YY,src,0,10.5,-20.25,-2.0,5\r\n");
        s.push_str("COMMENTS 1,none\r\nDATA PERIODS,1,1,Data,Monday, 1/ 1,12/31\r\n");
        for r in 0..HOURS_PER_YEAR {
            let (m, d) = Calendar::TMY3.month_day((r / 24) as f64 * 86_400.0);
            let h = r % 24 + 1;
            let ghi = if (7..=18).contains(&h) { 10 * h } else { 0 };
            let t = (r / 24) as f64 / 10.0 + h as f64 / 100.0;
            s.push_str(&format!(
                "1999,{m},{d},{h},0,src,{t},0,50,101000,0,0,300,{ghi},{},{},0\r\n",
                ghi as f64 / 2.0,
                ghi as f64 / 4.0
            ));
        }
        s
    }

    #[test]
    fn parses_a_synthetic_year() {
        let data = parse_epw(&synthetic(), Path::new("synthetic.epw")).unwrap();
        assert_eq!(
            data.location,
            Location {
                latitude_deg: 10.5,
                longitude_deg: -20.25,
                utc_offset_h: -2.0
            }
        );
        assert_eq!(data.calendar.first_weekday, Weekday::Monday);
        assert_eq!(data.records.len(), HOURS_PER_YEAR);
        let r = data.records[24 + 11]; // 2 January, hour 12
        assert_eq!(r.t_amb_c, 0.1 + 0.12);
        assert_eq!(
            (r.ghi_w_per_m2, r.dni_w_per_m2, r.dhi_w_per_m2),
            (120.0, 60.0, 30.0)
        );
    }

    #[test]
    fn names_the_field_of_a_bad_value() {
        let text = synthetic().replacen(",0.01,", ",abc,", 1);
        let err = parse_epw(&text, Path::new("bad.epw")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "bad.epw:4: field 7 (dry-bulb temperature): `abc` is not a number"
        );
    }
}
