//! The paper's comparison, short (docs/design.md §10; issue 7's test): one identification day
//! from a fixed seed, then one control day of RBC, EXMPC and LBMPC from the same plant
//! state. Checks the energy ordering and comfort, every field of `summary.json` (the MPCs'
//! settings too), the figures, and the problem instances the run wrote (replay and Ipopt's
//! derivative test).

use std::path::{Path, PathBuf};

use lbmpc::adaptive::{AdaptiveSettings, LATE_HORIZON_DEFAULT};
use lbmpc::experiment::{
    run_experiment, ExperimentConfig, ExperimentHooks, InstanceDump, Summary, SUMMARY_FILE,
};
use lbmpc::mpc::{MpcInstance, MpcSettings};
use lbmpc::nlp::DerivativeTestOrder;

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Looks up a dotted path in a JSON value, failing with the path if it is missing.
fn field<'a>(v: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    path.split('.').fold(v, |v, k| {
        v.get(k)
            .unwrap_or_else(|| panic!("summary.json lacks `{path}` (at `{k}`)"))
    })
}

/// A PNG that shows something: decodes, is large, and is far from blank.
fn assert_figure(path: &Path, min_w: u32, min_h: u32) {
    let png = resvg::tiny_skia::Pixmap::load_png(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        png.width() >= min_w && png.height() >= min_h,
        "{}",
        path.display()
    );
    let px = png.pixels();
    let inked = px
        .iter()
        .filter(|p| (p.red() as u32 + p.green() as u32 + p.blue() as u32) < 600)
        .count();
    let mut colours: Vec<u32> = px
        .iter()
        .map(|p| u32::from_be_bytes([0, p.red(), p.green(), p.blue()]))
        .collect();
    colours.sort_unstable();
    colours.dedup();
    let inked_pct = 100.0 * inked as f64 / px.len() as f64;
    println!(
        "{}: {}x{}, {inked_pct:.1} % inked, {} colours",
        path.display(),
        png.width(),
        png.height(),
        colours.len()
    );
    assert!(inked_pct > 2.0, "{} is nearly blank", path.display());
    assert!(colours.len() > 50, "{} has too few colours", path.display());
}

#[test]
fn one_day_of_rbc_exmpc_and_lbmpc_after_one_identification_day() {
    let out = out_dir("paper-comparison");
    let cfg = ExperimentConfig {
        controllers: vec!["rbc".into(), "exmpc".into(), "lbmpc".into()],
        id_days: 1,
        control_days: 1,
        seed: 1,
        out_dir: out.clone(),
        dump_instances: Some(InstanceDump {
            dir: out.join("instances"),
            every: 96,
        }),
        ..ExperimentConfig::default()
    };
    let s = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap();
    assert!(s.errors.is_empty(), "{:?}", s.errors);
    let (rbc, ex, lb) = (
        &s.controllers["rbc"],
        &s.controllers["exmpc"],
        &s.controllers["lbmpc"],
    );
    for (name, c) in [("rbc", rbc), ("exmpc", ex), ("lbmpc", lb)] {
        println!(
            "{name}: {:.1} kWh (cool {:.1}, heat {:.1}), tdis {:.3} K·h/zone, max {:.3} K, \
             fallbacks {}, wall {:.1} s",
            c.total_kwh,
            c.cooling_kwh,
            c.heating_kwh,
            c.tdis_kh_per_zone,
            c.max_violation_k,
            c.fallbacks,
            c.wall_s
        );
        assert_eq!(c.samples, 288, "{name}");
    }
    // The paper's ordering: the model-exact MPC uses least, the learned one close to it,
    // both well below the rule.
    assert!(ex.total_kwh <= lb.total_kwh, "EXMPC ≤ LBMPC");
    assert!(lb.total_kwh < rbc.total_kwh, "LBMPC < RBC");
    // Comfort: EXMPC keeps the band; LBMPC, on a model identified for one day only, is
    // allowed a small discomfort (the week's figures are in the README).
    assert!(ex.tdis_kh_per_zone <= rbc.tdis_kh_per_zone.max(0.05));
    assert!(ex.max_violation_k < 0.2, "EXMPC max violation");
    assert!(lb.tdis_kh_per_zone < 0.5, "LBMPC tdis");
    assert!(lb.max_violation_k < 1.5, "LBMPC max violation");
    let (mpc_ms, mhe_ms) = {
        let t = lb.solve_ms.as_ref().expect("LBMPC reports solve times");
        (t.mpc.expect("MPC times"), t.mhe.expect("MHE times"))
    };
    assert!(mpc_ms.median > 0.0 && mhe_ms.median > 0.0);
    assert!(ex.solve_ms.as_ref().unwrap().mhe.is_none());

    // summary.json parses back and holds every field the issues name.
    let text = std::fs::read_to_string(out.join(SUMMARY_FILE)).unwrap();
    let back: Summary = serde_json::from_str(&text).unwrap();
    assert_eq!(back.controllers.len(), 3);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for path in [
        "provenance.crate_version",
        "scenario.weather_source",
        "scenario.pre_control",
        "savings_vs_rbc_pct.exmpc.total",
        "savings_vs_rbc_pct.lbmpc.cooling",
        "identification.convergence_step",
        "identification.prediction_rmse_k.mean",
        "identification.prediction_rmse_k.zones",
        "identification.mhe.median_ms",
        "identification.mhe.p95_ms",
        "identification.mhe.iterations_median",
    ] {
        field(&v, path);
    }
    for c in ["rbc", "exmpc", "lbmpc"] {
        for f in [
            "cooling_kwh",
            "heating_kwh",
            "total_kwh",
            "tdis_kh_per_zone",
            "max_violation_k",
            "fallbacks",
            "time_rat",
            "csv",
        ] {
            field(&v, &format!("controllers.{c}.{f}"));
        }
    }
    for f in [
        "solve_ms.mpc.median",
        "solve_ms.mpc.p95",
        "solve_ms.mhe.median",
    ] {
        field(&v, &format!("controllers.lbmpc.{f}"));
    }
    // Each MPC's settings are recorded, so the run can be repeated from its summary: the
    // adaptive controller's whole settings for LBMPC, the MPC's for EXMPC.
    let lb_settings: AdaptiveSettings =
        serde_json::from_value(field(&v, "controllers.lbmpc.settings").clone()).unwrap();
    assert_eq!(lb_settings.identification.samples, 288);
    assert_eq!(lb_settings.late_horizon, Some(LATE_HORIZON_DEFAULT));
    assert_eq!(lb_settings.mhe.horizon, 24);
    assert_eq!(
        lb_settings.mpc.comfort_backoff_k,
        MpcSettings::LEARNED_COMFORT_BACKOFF_K
    );
    let ex_settings: MpcSettings =
        serde_json::from_value(field(&v, "controllers.exmpc.settings").clone()).unwrap();
    assert_eq!(ex_settings.horizon, MpcSettings::default().horizon);
    assert!(v["controllers"]["rbc"].get("settings").is_none());
    let by_h = field(&v, "identification.prediction_rmse_k.by_horizon");
    assert_eq!(by_h.as_array().map(Vec::len), Some(48));
    let savings = field(&v, "savings_vs_rbc_pct.lbmpc.total")
        .as_f64()
        .unwrap();
    assert!(savings > 0.0, "LBMPC saves against the RBC: {savings} %");

    // The figures, drawn from the directory as the example does.
    let figures = lbmpc::graphics::write_figures(&out, &back).unwrap();
    assert_eq!(figures.len(), 2, "{figures:?}");
    assert_figure(&out.join("estimation.png"), 1000, 800);
    // The hour-of-day panel is there and quotes the last day's score.
    let svg = std::fs::read_to_string(out.join("estimation.svg")).unwrap();
    let last = field(&v, "identification.daily")
        .as_array()
        .and_then(|d| d.last())
        .expect("identification.daily has a day");
    let median = field(last, "median_rmse_k").as_f64().unwrap();
    for needle in [
        "4-hour prediction RMSE by hour of day".to_string(),
        format!("last day: median {median:.2} K"),
    ] {
        assert!(svg.contains(&needle), "estimation.svg lacks {needle:?}");
    }
    assert_figure(&out.join("control.png"), 1000, 1000);

    // Instances: every 96 samples of both MPCs; an EXMPC one solves again to its recorded
    // objective and passes Ipopt's derivative test (cut to horizon 12 for the first order
    // and 2 for the second: Ipopt 3.11's tests grow quadratically in the variables).
    let mut files: Vec<_> = std::fs::read_dir(out.join("instances"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 6, "{files:?}");
    let ex_file = files
        .iter()
        .find(|f| {
            f.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("exmpc-")
        })
        .unwrap();
    let inst = MpcInstance::read(ex_file).unwrap();
    let recorded = inst.solution.clone().expect("written after the solve");
    let again = inst.solve(true).unwrap();
    let rel = (again.objective - recorded.objective).abs() / recorded.objective.abs();
    assert!(
        rel < 1e-6,
        "replay {} vs recorded {}",
        again.objective,
        recorded.objective
    );
    for (horizon, order) in [
        (12, DerivativeTestOrder::FirstOrder),
        (2, DerivativeTestOrder::SecondOrder),
    ] {
        let r = inst.ipopt_derivative_check(horizon, order).unwrap();
        assert_eq!(r.errors, 0, "{order:?}: {:#?}", r.flagged);
    }
    let _ = std::fs::remove_dir_all(&out);
}
