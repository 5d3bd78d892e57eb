//! One CSV per controller with its closed-loop trajectory at the sample rate. Rows are
//! written as they are produced and flushed at least once per simulated day, so a long
//! run that stops keeps what it finished.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::identification::zone_column;
use crate::plant::{PlantLayout, PlantMeasurement};
use crate::weather::Calendar;

use super::{ExperimentError, ForecastView};

/// One row of the trajectory CSV: what the controller saw at t_k, what it applied over
/// [t_k, t_k + Δt) and the energy metered over that sample.
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryRow<'a> {
    /// Time t_k, s.
    pub t_s: f64,
    /// Forecast from t_k (node 0 gives T_amb, GHI and the band in force).
    pub forecast: ForecastView<'a>,
    /// Plant measurement at t_k (true and measured values, true state).
    pub measurement: &'a PlantMeasurement,
    /// Input applied, [T_cs, T_zs (n)], °C.
    pub u: &'a [f64],
    /// Cooling-coil energy over the sample, kWh.
    pub cooling_kwh: f64,
    /// Reheat energy over the sample, kWh.
    pub heating_kwh: f64,
    /// Wall time of the controller's decision, ms.
    pub compute_ms: f64,
    /// Whether a fallback input was applied.
    pub fallback: bool,
}

/// "MM-DD HH:MM" of `t_s` on `calendar`.
pub fn format_time(calendar: &Calendar, t_s: f64) -> String {
    let (m, d) = calendar.month_day(t_s);
    let minutes = (calendar.seconds_of_day(t_s) / 60.0).round() as u32;
    let (h, min) = ((minutes / 60).min(23), minutes % 60);
    format!("{m:02}-{d:02} {h:02}:{min:02}")
}

/// Writes the trajectory CSV of one controller.
pub struct TrajectoryWriter {
    out: BufWriter<File>,
    path: PathBuf,
    calendar: Calendar,
    layout: PlantLayout,
    rows: usize,
    flush_every: usize,
}

impl TrajectoryWriter {
    /// Creates `path` and writes the header; zone columns are suffixed with the names.
    pub fn create(
        path: &Path,
        calendar: Calendar,
        zone_names: &[String],
        flush_every: usize,
    ) -> Result<Self, ExperimentError> {
        let file = File::create(path).map_err(|e| ExperimentError::io(path, e))?;
        let mut w = Self {
            out: BufWriter::new(file),
            path: path.to_path_buf(),
            calendar,
            layout: PlantLayout::new(zone_names.len()),
            rows: 0,
            flush_every: flush_every.max(1),
        };
        let zones: Vec<String> = zone_names.iter().map(|z| zone_column(z)).collect();
        let per_zone = |prefix: &str| -> Vec<String> {
            zones.iter().map(|z| format!("{prefix}_{z}")).collect()
        };
        let mut header: Vec<String> = [
            "time",
            "t_s",
            "t_amb_c",
            "ghi_w_per_m2",
            "q_int_kw",
            "t_heat_c",
            "t_cool_c",
            "occupied",
        ]
        .map(String::from)
        .to_vec();
        header.extend(per_zone("t_zone_true_c"));
        header.extend(per_zone("t_zone_meas_c"));
        header.extend(["t_mix_c", "t_sc_true_c", "t_sc_meas_c"].map(String::from));
        header.extend(per_zone("t_sh_true_c"));
        header.extend(per_zone("t_sh_meas_c"));
        header.push("t_cs_set_c".into());
        header.extend(per_zone("t_zs_set_c"));
        header.push("v_c".into());
        header.extend(per_zone("v_h"));
        header.extend(
            [
                "p_c_kw",
                "p_h_kw",
                "cooling_kwh",
                "heating_kwh",
                "compute_ms",
                "fallback",
            ]
            .map(String::from),
        );
        w.line(&header.join(","))?;
        Ok(w)
    }

    fn line(&mut self, s: &str) -> Result<(), ExperimentError> {
        writeln!(self.out, "{s}").map_err(|e| ExperimentError::io(&self.path, e))
    }

    /// Appends one row (flushing every `flush_every` rows).
    pub fn write(&mut self, r: &TrajectoryRow<'_>) -> Result<(), ExperimentError> {
        let (l, m) = (self.layout, r.measurement);
        let band = r.forecast.comfort_band(0);
        let mut s = format!(
            "{},{},{:.4},{:.3},{:.4},{},{},{}",
            format_time(&self.calendar, r.t_s),
            r.t_s,
            r.forecast.t_amb_c(0),
            r.forecast.ghi_w_per_m2(0),
            r.forecast.q_occ_w(0).iter().sum::<f64>() / 1e3,
            band.t_heat_c,
            band.t_cool_c,
            u8::from(r.forecast.occupied(0)),
        );
        let mut push = |v: f64, digits: usize| {
            s.push(',');
            s.push_str(&format!("{v:.digits$}"));
        };
        m.exact.t_a_c.iter().for_each(|&v| push(v, 4));
        m.measured.t_a_c.iter().for_each(|&v| push(v, 4));
        push(m.t_mix_c, 4);
        push(m.exact.t_sc_c, 4);
        push(m.measured.t_sc_c, 4);
        m.exact.t_sh_c.iter().for_each(|&v| push(v, 4));
        m.measured.t_sh_c.iter().for_each(|&v| push(v, 4));
        r.u.iter().for_each(|&v| push(v, 4));
        push(m.state[l.v_c()], 5);
        (0..l.n).for_each(|i| push(m.state[l.v_h(i)], 5));
        push(m.p_c_w / 1e3, 4);
        push(m.p_h_w / 1e3, 4);
        push(r.cooling_kwh, 5);
        push(r.heating_kwh, 5);
        push(r.compute_ms, 4);
        s.push_str(if r.fallback { ",1" } else { ",0" });
        self.line(&s)?;
        self.rows += 1;
        if self.rows.is_multiple_of(self.flush_every) {
            self.flush()?;
        }
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Pushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), ExperimentError> {
        self.out
            .flush()
            .map_err(|e| ExperimentError::io(&self.path, e))
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// File name of the identification phase's estimates in the output directory.
pub const IDENTIFICATION_CSV: &str = "identification.csv";

/// Writes the identification phase's per-sample states (measured, true, MHE estimate of
/// every zone, T_sc and every T_sh, °C; an empty field where a measurement is missing), the
/// two-node zone's estimated mass temperatures, and the setpoints applied, so the file is
/// also a BMS log for an offline start.
pub fn write_identification_csv(
    path: &Path,
    calendar: &Calendar,
    zone_names: &[String],
    records: &[crate::identification::IdentificationSample],
) -> Result<(), ExperimentError> {
    let err = |e| ExperimentError::io(path, e);
    let mut out = BufWriter::new(File::create(path).map_err(err)?);
    let zones: Vec<String> = zone_names.iter().map(|z| zone_column(z)).collect();
    let mut states: Vec<String> = zones.iter().map(|z| format!("t_zone_{z}")).collect();
    states.push("t_sc".into());
    states.extend(zones.iter().map(|z| format!("t_sh_{z}")));
    let mut header = vec!["time".to_string(), "t_s".into(), "k".into()];
    for kind in ["meas", "true", "est"] {
        header.extend(states.iter().map(|s| format!("{s}_{kind}_c")));
    }
    // The two-node zone's unmeasured mass temperatures, estimate only.
    let mass = records
        .first()
        .is_some_and(|r| !r.estimate_mass_c.is_empty());
    if mass {
        header.extend(zones.iter().map(|z| format!("t_mass_{z}_est_c")));
    }
    header.push("t_cs_set_c".into());
    header.extend(zones.iter().map(|z| format!("t_zs_set_c_{z}")));
    header.extend(["mhe_ms", "mhe_iterations", "mhe_status"].map(String::from));
    writeln!(out, "{}", header.join(",")).map_err(err)?;
    for r in records {
        let mut line = format!("{},{},{}", format_time(calendar, r.t_s), r.t_s, r.k);
        for v in r
            .measured
            .iter()
            .chain(&r.exact)
            .chain(&r.estimate)
            .chain(&r.estimate_mass_c)
        {
            line.push(',');
            if v.is_finite() {
                line.push_str(&format!("{v:.4}"));
            }
        }
        for v in &r.input {
            line.push_str(&format!(",{v:.4}"));
        }
        line.push_str(&format!(",{:.3},{},{}", r.wall_ms, r.iterations, r.status));
        writeln!(out, "{line}").map_err(err)?;
    }
    out.flush().map_err(err)
}

impl Drop for TrajectoryWriter {
    fn drop(&mut self) {
        // Best effort on an error path; the normal path flushes explicitly.
        let _ = self.out.flush();
    }
}
