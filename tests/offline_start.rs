//! The offline start: BMS logs read by column name (with errors that name file, line,
//! column and value), and a fit on a day of RBC operation that the identification phase
//! then starts from.

use std::path::{Path, PathBuf};

use lbmpc::adaptive::OfflineStart;
use lbmpc::building::Building;
use lbmpc::experiment::{
    run_experiment, ExperimentConfig, ExperimentHooks, MheIdentification, IDENTIFICATION_CSV,
    SUMMARY_FILE,
};
use lbmpc::identification::{BmsLog, HistoryError};

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-offline-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn zones() -> Vec<String> {
    Building::office5()
        .zones
        .iter()
        .map(|z| z.name.clone())
        .collect()
}

/// A valid two-row log in the trajectory's column names, with `edit` applied to row 2.
fn log_text(edit: impl Fn(&mut Vec<(String, String)>)) -> String {
    let z = zones();
    let mut cols: Vec<String> = vec!["time".into(), "t_s".into()];
    cols.extend(z.iter().map(|z| format!("t_zone_meas_c_{z}")));
    cols.push("t_sc_meas_c".into());
    cols.extend(z.iter().map(|z| format!("t_sh_meas_c_{z}")));
    cols.push("t_cs_set_c".into());
    cols.extend(z.iter().map(|z| format!("t_zs_set_c_{z}")));
    let row = |t: f64| -> Vec<(String, String)> {
        cols.iter()
            .map(|c| {
                let v = match c.as_str() {
                    "time" => "06-01 00:00".to_string(),
                    "t_s" => format!("{t}"),
                    _ => "21.5".to_string(),
                };
                (c.clone(), v)
            })
            .collect()
    };
    let r1 = row(0.0);
    let mut r2 = row(300.0);
    edit(&mut r2);
    let line = |r: &[(String, String)]| {
        r.iter()
            .map(|(_, v)| v.as_str())
            .collect::<Vec<_>>()
            .join(",")
    };
    let header: Vec<&str> = r2.iter().map(|(c, _)| c.as_str()).collect();
    format!("{}\n{}\n{}\n", header.join(","), line(&r1), line(&r2))
}

fn parse(text: &str) -> Result<BmsLog, HistoryError> {
    BmsLog::parse(Path::new("bms.csv"), text.as_bytes(), &zones(), 300.0)
}

fn set(r: &mut [(String, String)], col: &str, v: &str) {
    r.iter_mut().find(|(c, _)| c == col).unwrap().1 = v.into();
}

#[test]
fn a_log_reads_by_column_name_and_missing_measurements_are_nan() {
    let log = parse(&log_text(|r| set(r, "t_sc_meas_c", ""))).unwrap();
    assert_eq!(log.len(), 2);
    let s = &log.samples[1];
    assert_eq!(s.t_s, 300.0);
    assert_eq!(s.y.len(), 11);
    assert_eq!(s.u.len(), 6);
    assert!(s.y[5].is_nan(), "the empty T_sc is missing");
    assert!(s.y.iter().enumerate().all(|(i, v)| i == 5 || *v == 21.5));
    // Column order does not matter, and "NaN" is missing too.
    let text = log_text(|r| set(r, "t_zone_meas_c_core", "NaN"));
    let reversed: String = text
        .lines()
        .map(|l| l.split(',').rev().collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let log = parse(&reversed).unwrap();
    assert!(log.samples[1].y[4].is_nan());
    assert_eq!(log.samples[0].y[4], 21.5);
}

#[test]
fn bad_logs_name_file_line_column_and_value() {
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            log_text(|r| r.retain(|(c, _)| c != "t_sh_meas_c_east")),
            vec!["bms.csv", "t_sh_meas_c_east", "t_sh_east_meas_c"],
        ),
        (
            log_text(|r| set(r, "t_zone_meas_c_south", "warm")),
            vec![
                "bms.csv",
                "line 3",
                "t_zone_meas_c_south",
                "`warm`",
                "not a number",
            ],
        ),
        (
            log_text(|r| set(r, "t_zs_set_c_west", "")),
            vec!["line 3", "t_zs_set_c_west", "missing"],
        ),
        (
            log_text(|r| set(r, "t_cs_set_c", "inf")),
            vec!["line 3", "t_cs_set_c", "not finite"],
        ),
        (
            log_text(|r| set(r, "t_s", "900")),
            vec!["line 3", "t_s = 900", "300 s after", "0"],
        ),
    ];
    for (text, needles) in cases {
        let err = match parse(&text) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted a bad log:\n{text}"),
        };
        for n in needles {
            assert!(err.contains(n), "`{err}` should name `{n}`");
        }
    }
    // A ragged row.
    let mut text = log_text(|_| {});
    text.push_str("1,2,3\n");
    let err = parse(&text).unwrap_err().to_string();
    assert!(err.contains("line 4") && err.contains("3 fields"), "{err}");
    // A missing file names the path.
    let err = BmsLog::read(Path::new("/nonexistent/bms.csv"), &zones(), 300.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/bms.csv"), "{err}");
}

/// A day of RBC operation is the history; one identification day starts from its fit.
#[test]
fn offline_fit_on_an_rbc_day_starts_the_identification() {
    let hist = ExperimentConfig {
        controllers: vec!["rbc".into()],
        id_days: 0,
        control_days: 1,
        control_start: "05-30".parse().unwrap(),
        out_dir: out_dir("history"),
        ..ExperimentConfig::default()
    };
    run_experiment(&hist, &mut ExperimentHooks::default()).unwrap();
    let log = BmsLog::read(&hist.out_dir.join("rbc.csv"), &zones(), 300.0).unwrap();
    assert_eq!(log.len(), 288);

    let cfg = ExperimentConfig {
        controllers: vec!["rbc".into()],
        id_days: 1,
        control_days: 1,
        out_dir: out_dir("run"),
        ..ExperimentConfig::default()
    };
    let mut hooks = ExperimentHooks {
        identification: Some(Box::new(MheIdentification {
            offline: Some(OfflineStart { log, passes: 1 }),
            ..MheIdentification::default()
        })),
        ..ExperimentHooks::default()
    };
    run_experiment(&cfg, &mut hooks).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cfg.out_dir.join(SUMMARY_FILE)).unwrap())
            .unwrap();
    let fit = &v["identification"]["offline_start"];
    assert_eq!(fit["samples"], 288);
    let before = fit["initial_replay_rmse_k"].as_f64().unwrap();
    let after = fit["passes"][0]["replay_rmse_k"].as_f64().unwrap();
    println!("offline fit: replay RMSE {before:.3} K → {after:.3} K");
    // Measured: 45.4 K from the random start → 1.85 K after one pass (against the noisy
    // measurements, σ 0.2 K, on a day without excitation).
    assert!(after < before / 10.0, "replay RMSE {before} → {after}");
    assert!(after < 2.5, "replay RMSE after the fit {after} K");
    assert_eq!(fit["passes"][0]["mhe"]["solves"], 287);
    assert!(
        fit["params"].is_null(),
        "the parameter vector stays out of the summary"
    );
    // The identification trace it wrote is itself a BMS log (setpoints included).
    let trace = BmsLog::read(&cfg.out_dir.join(IDENTIFICATION_CSV), &zones(), 300.0).unwrap();
    assert_eq!(trace.len(), 288);
    assert!(trace
        .samples
        .iter()
        .all(|s| s.u.iter().all(|u| u.is_finite())));
    let _ = std::fs::remove_dir_all(&hist.out_dir);
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}
