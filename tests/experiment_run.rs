//! One-day runs through the library: the files it writes, determinism, a common start for
//! every controller, solver statistics, and failures that keep the finished work.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use lbmpc::controller::RbcKind;
use lbmpc::experiment::{
    run_experiment, ControllerError, ControllerRegistry, ControllerSetup, Decision,
    ExperimentConfig, ExperimentHooks, RbcController, SampleContext, SolveReport,
    SupervisoryController, SUMMARY_FILE,
};
use serde_json::Value;

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn one_day(name: &str, controllers: &[&str]) -> ExperimentConfig {
    ExperimentConfig {
        controllers: controllers.iter().map(|c| c.to_string()).collect(),
        id_days: 0,
        control_days: 1,
        out_dir: out_dir(name),
        ..ExperimentConfig::default()
    }
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// CSV rows without the header and without the wall-time column (not reproducible).
fn rows_without_timing(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "compute_ms").unwrap();
    lines
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(col);
            f.join(",")
        })
        .collect()
}

#[test]
fn one_day_rbc_run_writes_a_complete_summary_and_csvs() {
    let cfg = one_day("complete", &["rbc", "rbc-reset"]);
    let summary = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap();
    assert!(summary.errors.is_empty());
    let v = read_json(&cfg.out_dir.join(SUMMARY_FILE));
    for f in ["crate_version", "git_commit", "ipopt_version"] {
        assert!(v["provenance"][f].is_string(), "provenance.{f}");
    }
    let sc = &v["scenario"];
    assert_eq!(sc["weather_source"], "embedded typical June, Miami");
    assert_eq!(sc["id_days"], 0);
    assert_eq!(sc["control_days"], 1);
    assert_eq!(sc["seed"], 1);
    assert_eq!(sc["control_start"], "06-05");
    for name in ["rbc", "rbc-reset"] {
        let c = &v["controllers"][name];
        for f in ["cooling_kwh", "heating_kwh", "total_kwh"] {
            assert!(c[f].as_f64().unwrap() > 0.0, "{name}.{f} = {}", c[f]);
        }
        let total = c["cooling_kwh"].as_f64().unwrap() + c["heating_kwh"].as_f64().unwrap();
        assert!((c["total_kwh"].as_f64().unwrap() - total).abs() < 1e-9);
        for f in ["tdis_kh_per_zone", "max_violation_k", "time_rat"] {
            assert!(c[f].as_f64().unwrap() >= 0.0, "{name}.{f}");
        }
        assert_eq!(c["fallbacks"], 0);
        assert_eq!(c["samples"], 288);
        let csv = std::fs::read_to_string(cfg.out_dir.join(format!("{name}.csv"))).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 288, "{name}.csv: header + 288 rows");
        assert!(lines[0].starts_with("time,t_s,t_amb_c,ghi_w_per_m2,q_int_kw,t_heat_c,t_cool_c"));
        for col in [
            "t_zone_true_c_core",
            "t_zone_meas_c_north",
            "t_mix_c",
            "t_sc_true_c",
        ] {
            assert!(lines[0].split(',').any(|h| h == col), "{col}");
        }
        for col in [
            "t_sh_true_c_west",
            "t_zs_set_c_south",
            "v_c",
            "v_h_east",
            "p_c_kw",
            "p_h_kw",
        ] {
            assert!(lines[0].split(',').any(|h| h == col), "{col}");
        }
        assert!(lines[1].starts_with("06-05 00:00,"), "{}", lines[1]);
        assert!(lines[288].starts_with("06-05 23:55,"), "{}", lines[288]);
    }
    // The reset baseline saves against the paper's RBC; the RBC itself is the baseline.
    let s = &v["savings_vs_rbc_pct"]["rbc-reset"];
    for f in ["cooling", "heating", "total"] {
        assert!(s[f].is_f64(), "savings.{f}");
    }
    assert!(s["total"].as_f64().unwrap() > 0.0);
    assert!(v["savings_vs_rbc_pct"].get("rbc").is_none());
    // Rule-based controllers carry no solver statistics.
    assert!(v["controllers"]["rbc"].get("solve_ms").is_none());
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}

#[test]
fn the_same_seed_gives_the_same_run_and_another_seed_does_not() {
    let run = |name: &str, seed: u64| {
        let cfg = ExperimentConfig {
            seed,
            ..one_day(name, &["rbc"])
        };
        let s = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap();
        let rows = rows_without_timing(&cfg.out_dir.join("rbc.csv"));
        let _ = std::fs::remove_dir_all(&cfg.out_dir);
        (s, rows)
    };
    let (a, rows_a) = run("seed-a", 7);
    let (b, rows_b) = run("seed-b", 7);
    let (c, rows_c) = run("seed-c", 8);
    let (ra, rb, rc) = (
        &a.controllers["rbc"],
        &b.controllers["rbc"],
        &c.controllers["rbc"],
    );
    assert_eq!(
        (ra.cooling_kwh, ra.heating_kwh, ra.tdis_kh_per_zone),
        (rb.cooling_kwh, rb.heating_kwh, rb.tdis_kh_per_zone)
    );
    assert_eq!(rows_a, rows_b);
    assert_ne!(ra.cooling_kwh, rc.cooling_kwh);
    assert_ne!(rows_a, rows_c);
}

/// (controller, true state, measured zones, previous input) at the first sample.
type Seen = Rc<RefCell<Vec<(String, Vec<f64>, Vec<f64>, Vec<f64>)>>>;

/// Records the plant state, measurement and input it was handed at its first sample,
/// then behaves like the paper's RBC.
struct Probe {
    name: String,
    rbc: RbcController,
    seen: Seen,
}

impl SupervisoryController for Probe {
    fn name(&self) -> &str {
        &self.name
    }
    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        if ctx.k == 0 {
            self.seen.borrow_mut().push((
                self.name.clone(),
                ctx.measurement.state.clone(),
                ctx.measurement.measured.t_a_c.clone(),
                ctx.u_prev.to_vec(),
            ));
        }
        self.rbc.decide(ctx)
    }
}

#[test]
fn every_controller_starts_from_the_same_plant_state() {
    let seen: Seen = Rc::new(RefCell::new(Vec::new()));
    let mut registry = ControllerRegistry::with_baselines();
    for name in ["probe-a", "probe-b"] {
        let seen = seen.clone();
        registry.register(
            name,
            Box::new(move |s: &ControllerSetup<'_>| {
                Ok(Box::new(Probe {
                    name: name.into(),
                    rbc: RbcController::new(RbcKind::Reset, s.env.n_zones()),
                    seen: seen.clone(),
                }) as Box<dyn SupervisoryController>)
            }),
        );
    }
    let cfg = ExperimentConfig {
        id_days: 0,
        ..one_day("same-start", &["probe-a", "rbc", "probe-b"])
    };
    let mut hooks = ExperimentHooks {
        registry,
        ..ExperimentHooks::default()
    };
    let summary = run_experiment(&cfg, &mut hooks).unwrap();
    assert_eq!(summary.scenario.pre_control, "rbc-warmup");
    assert_eq!(summary.scenario.pre_control_days, 4);
    let seen = seen.borrow();
    assert_eq!(seen.len(), 2);
    assert_eq!(seen[0].1, seen[1].1, "true state");
    assert_eq!(seen[0].2, seen[1].2, "measurement");
    assert_eq!(seen[0].3, seen[1].3, "previous input");
    // The warm-up ran: the zones are no longer at the 24 °C initial state.
    assert!(seen[0].1[..5].iter().any(|t| (t - 24.0).abs() > 0.5));
    // Same controller logic, same start, same noise: the same week.
    let (a, b) = (
        &summary.controllers["probe-a"],
        &summary.controllers["probe-b"],
    );
    assert_eq!(
        (a.cooling_kwh, a.heating_kwh),
        (b.cooling_kwh, b.heating_kwh)
    );
    assert_eq!(
        rows_without_timing(&cfg.out_dir.join("probe-a.csv")),
        rows_without_timing(&cfg.out_dir.join("probe-b.csv"))
    );
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}

/// An "optimising" test double: RBC inputs with made-up solver figures, a 48-node
/// forecast, a fallback every 100 samples and (optionally) an error at a given sample.
struct FakeMpc {
    rbc: RbcController,
    fail_at: Option<usize>,
}

impl SupervisoryController for FakeMpc {
    fn name(&self) -> &str {
        "fake-mpc"
    }
    fn horizon(&self) -> usize {
        48
    }
    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        assert_eq!(ctx.forecast.n_nodes(), 49);
        assert_eq!(ctx.forecast.t_s(0), ctx.t_s);
        assert_eq!(ctx.forecast.t_s(48), ctx.t_s + 48.0 * ctx.dt_s);
        if Some(ctx.k) == self.fail_at {
            return Err(ControllerError::Other("solver exploded".into()));
        }
        let mut d = self.rbc.decide(ctx)?;
        let stats = |wall_ms: f64, iterations: usize| SolveReport {
            wall_ms,
            iterations,
            status: "Solve_Succeeded".into(),
            warm: ctx.k > 0,
        };
        d.mpc = Some(stats(ctx.k as f64, 3 + ctx.k % 2));
        d.mhe = Some(stats(2.0, 7));
        if ctx.k.is_multiple_of(100) {
            d.fallback = Some("shifted plan".into());
        }
        Ok(d)
    }
}

fn fake_registry(fail_at: Option<usize>) -> ControllerRegistry {
    let mut r = ControllerRegistry::with_baselines();
    r.register(
        "fake-mpc",
        Box::new(move |s: &ControllerSetup<'_>| {
            Ok(Box::new(FakeMpc {
                rbc: RbcController::new(RbcKind::Paper, s.env.n_zones()),
                fail_at,
            }) as Box<dyn SupervisoryController>)
        }),
    );
    r
}

#[test]
fn solver_statistics_and_fallbacks_reach_the_summary() {
    let cfg = one_day("solver-stats", &["fake-mpc"]);
    let mut hooks = ExperimentHooks {
        registry: fake_registry(None),
        ..ExperimentHooks::default()
    };
    run_experiment(&cfg, &mut hooks).unwrap();
    let v = read_json(&cfg.out_dir.join(SUMMARY_FILE));
    let c = &v["controllers"]["fake-mpc"];
    // wall_ms = k for k = 0..287: median 143.5, p95 = 0.95·287 = 272.65, max 287.
    let mpc = &c["solve_ms"]["mpc"];
    assert_eq!(mpc["median"], 143.5);
    assert!((mpc["p95"].as_f64().unwrap() - 272.65).abs() < 1e-9);
    assert_eq!(mpc["max"], 287.0);
    assert_eq!(c["solve_ms"]["mhe"]["median"], 2.0);
    assert_eq!(c["ipopt_iterations"]["mpc"]["median"], 3.5);
    assert_eq!(c["ipopt_iterations"]["mpc"]["max"], 4);
    assert_eq!(c["ipopt_iterations"]["mhe"]["max"], 7);
    assert_eq!(c["fallbacks"], 3);
    assert_eq!(c["fallback_reasons"]["shifted plan"], 3);
    // No RBC in this run: no savings.
    assert_eq!(v["savings_vs_rbc_pct"], serde_json::json!({}));
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}

#[test]
fn a_failing_controller_keeps_the_finished_work_and_the_others_run() {
    let cfg = one_day("failure", &["rbc", "fake-mpc", "rbc-reset"]);
    let mut hooks = ExperimentHooks {
        registry: fake_registry(Some(10)),
        ..ExperimentHooks::default()
    };
    let summary = run_experiment(&cfg, &mut hooks).unwrap();
    assert_eq!(summary.run_order, ["rbc", "fake-mpc", "rbc-reset"]);
    let v = read_json(&cfg.out_dir.join(SUMMARY_FILE));
    assert!(v["controllers"]["rbc"]["total_kwh"].as_f64().unwrap() > 0.0);
    assert!(v["controllers"]["rbc-reset"]["total_kwh"].as_f64().unwrap() > 0.0);
    assert!(v["controllers"].get("fake-mpc").is_none());
    let err = &v["errors"]["fake-mpc"];
    assert_eq!(err["samples_done"], 10);
    let msg = err["error"].as_str().unwrap();
    assert!(
        msg.contains("fake-mpc") && msg.contains("sample 10") && msg.contains("solver exploded"),
        "{msg}"
    );
    // The rows before the failure are on disk.
    let csv = std::fs::read_to_string(cfg.out_dir.join("fake-mpc.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 10);
    assert!(summary.table().contains("FAILED after 10 samples"));
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}

/// Returns an input of the wrong length.
struct Broken;

impl SupervisoryController for Broken {
    fn name(&self) -> &str {
        "broken"
    }
    fn decide(&mut self, _ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        Ok(Decision::input(vec![12.0; 2]))
    }
}

#[test]
fn bad_inputs_and_names_are_input_errors_naming_what_is_wrong() {
    let mut registry = ControllerRegistry::with_baselines();
    registry.register(
        "broken",
        Box::new(|_: &ControllerSetup<'_>| Ok(Box::new(Broken) as Box<dyn SupervisoryController>)),
    );
    let mut hooks = ExperimentHooks {
        registry,
        ..ExperimentHooks::default()
    };
    let cfg = one_day("broken", &["broken"]);
    let s = run_experiment(&cfg, &mut hooks).unwrap();
    let msg = &s.errors["broken"].error;
    assert!(msg.contains("u has 2 entries, expected 6"), "{msg}");
    let _ = std::fs::remove_dir_all(&cfg.out_dir);

    let err = |cfg: ExperimentConfig| {
        let e = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap_err();
        assert!(e.is_input_error(), "{e}");
        e.to_string()
    };
    let e = err(one_day("unknown", &["rbc", "mpc9"]));
    assert!(
        e.contains("unknown controller `mpc9`") && e.contains("rbc-reset"),
        "{e}"
    );
    let e = err(one_day("no-identification", &["lbmpc"]));
    assert!(e.contains("id_days") && e.contains("lbmpc"), "{e}");
    let e = err(ExperimentConfig {
        weather: lbmpc::experiment::WeatherSource::Epw("/nonexistent/x.epw".into()),
        ..one_day("no-epw", &["rbc"])
    });
    assert!(e.contains("/nonexistent/x.epw"), "{e}");
    let bad = out_dir("bad-building-file");
    std::fs::create_dir_all(&bad).unwrap();
    let path = bad.join("b.json");
    std::fs::write(&path, "{ \"name\": \"x\",\n  \"height_m\": oops }").unwrap();
    let e = err(ExperimentConfig {
        building: lbmpc::experiment::BuildingSource::Json(path.clone()),
        ..one_day("bad-building", &["rbc"])
    });
    assert!(e.contains("b.json:2:"), "{e}");
    let e = err(ExperimentConfig {
        out_dir: path.join("sub"),
        ..one_day("bad-out", &["rbc"])
    });
    assert!(e.contains("out_dir") && e.contains("b.json/sub"), "{e}");
    let _ = std::fs::remove_dir_all(&bad);
}

#[test]
fn reports_of_separate_workers_merge_into_the_single_process_report() {
    let both = run_experiment(
        &one_day("merge-both", &["rbc", "rbc-reset"]),
        &mut ExperimentHooks::default(),
    )
    .unwrap();
    let a = run_experiment(
        &one_day("merge-a", &["rbc-reset"]),
        &mut ExperimentHooks::default(),
    )
    .unwrap();
    let b = run_experiment(
        &one_day("merge-b", &["rbc"]),
        &mut ExperimentHooks::default(),
    )
    .unwrap();
    let order = vec!["rbc".to_string(), "rbc-reset".to_string()];
    let merged = lbmpc::experiment::Summary::merge(vec![a, b], &order).unwrap();
    assert_eq!(merged.run_order, order);
    for name in &order {
        let (m, s) = (&merged.controllers[name], &both.controllers[name]);
        assert_eq!(
            (m.total_kwh, m.tdis_kh_per_zone),
            (s.total_kwh, s.tdis_kh_per_zone),
            "{name}"
        );
    }
    assert_eq!(merged.savings_vs_rbc_pct, both.savings_vs_rbc_pct);
    assert!(lbmpc::experiment::Summary::merge(Vec::new(), &order).is_none());
}

/// The per-day split (issue 20's table): on the weekend of 10-11 June every sample is
/// unoccupied; on the Friday before, most of the RBC's energy is in occupied hours; the
/// days add up to the controller's total, and table.md carries the table.
#[test]
fn energy_is_split_per_day_into_occupied_and_unoccupied_hours() {
    let cfg = ExperimentConfig {
        control_days: 3,
        control_start: lbmpc::experiment::MonthDay { month: 6, day: 9 },
        ..one_day("daily", &["rbc", "rbc-reset"])
    };
    let summary = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap();
    for name in ["rbc", "rbc-reset"] {
        let c = &summary.controllers[name];
        let dates: Vec<&str> = c.daily.iter().map(|d| d.date.as_str()).collect();
        assert_eq!(dates, ["06-09", "06-10", "06-11"], "{name}");
        let sum: f64 = c.daily.iter().map(|d| d.total_kwh).sum();
        assert!(
            (sum - c.total_kwh).abs() < 1e-9 * c.total_kwh,
            "{name}: {sum} vs {}",
            c.total_kwh
        );
        for d in &c.daily {
            assert!((d.occupied_kwh + d.unoccupied_kwh - d.total_kwh).abs() < 1e-9);
        }
        let (fri, sat, sun) = (&c.daily[0], &c.daily[1], &c.daily[2]);
        assert!(fri.occupied_kwh > fri.unoccupied_kwh, "{name}: {fri:?}");
        assert_eq!((sat.occupied_kwh, sun.occupied_kwh), (0.0, 0.0), "{name}");
        assert!(sat.total_kwh > 0.0, "{name}");
    }
    let table = summary.markdown();
    assert!(table.contains("| day | rbc | rbc-reset |"), "{table}");
    assert!(table.contains("| 06-10 | "), "{table}");
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
}
