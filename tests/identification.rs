//! The identification loop and its metrics: convergence on the learned model itself
//! (known parameters), the five-fold RMSE drop on the real plant, and the metric helpers.

mod mhe_support;

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::identification::{
    convergence_step, daily_scores, mhe_solve_spread, reference_params, residual_stats,
    rmse_by_hour, run_identification, warm_up, BuildingPlant, IdentificationConfig,
    PredictionRecord,
};
use lbmpc::mhe::{MheSettings, MovingHorizonEstimator};
use lbmpc::model::MapForm;
use lbmpc::plant::SimulatorConfig;
use lbmpc::weather::Weather;

#[test]
fn convergence_step_is_the_first_start_of_a_long_enough_run_below_threshold() {
    let r = [2.0, 0.5, 0.5, 0.9, 0.5, 0.5, 0.5, f64::NAN, 0.1];
    assert_eq!(convergence_step(&r, 0.75, 3), Some(4));
    assert_eq!(convergence_step(&r, 0.75, 4), None);
    assert_eq!(convergence_step(&r, 1.0, 4), Some(1));
    assert_eq!(convergence_step(&[], 1.0, 1), None);
}

#[test]
fn every_start_is_scored_per_day_and_per_hour_with_diverged_starts_above_any_threshold() {
    // Two days of 4 starts (6 h apart); day 2 has one diverged start (NaN).
    let rmse = [0.9, 0.5, 0.6, 1.2, 0.3, f64::NAN, 0.4, 0.2];
    let days = daily_scores(&rmse, 4, 0.75);
    assert_eq!(days.len(), 2);
    assert_eq!((days[0].day, days[0].starts), (0, 4));
    assert!((days[0].median_rmse_k - 0.75).abs() < 1e-12);
    assert!((days[0].share_below_threshold - 0.5).abs() < 1e-12);
    // NaN sorts last: median of (0.2, 0.3, 0.4, inf) is 0.35; 3 of 4 under.
    assert!((days[1].median_rmse_k - 0.35).abs() < 1e-12);
    assert!((days[1].share_below_threshold - 0.75).abs() < 1e-12);
    // The first start at 03:00, then every 6 h: hours 3, 9, 15, 21 collect two starts each.
    let by_hour = rmse_by_hour(&rmse, |k| 3.0 * 3600.0 + k as f64 * 6.0 * 3600.0);
    assert_eq!(by_hour.len(), 24);
    assert!((by_hour[3] - 0.6).abs() < 1e-12);
    assert!(by_hour[9].is_infinite());
    assert!((by_hour[21] - 0.7).abs() < 1e-12);
    assert!(by_hour[0].is_nan());
}

#[test]
fn mhe_solve_spread_uses_nearest_rank_percentiles() {
    let solves: Vec<(f64, usize, bool)> = (1..=20).map(|i| (i as f64, i, i != 7)).collect();
    let s = mhe_solve_spread(&solves);
    assert_eq!((s.solves, s.failures), (20, 1));
    assert_eq!((s.median_ms, s.p95_ms, s.max_ms), (10.0, 19.0, 20.0));
    assert_eq!((s.iterations_median, s.iterations_max), (10.0, 20));
}

#[test]
fn residual_stats_average_over_starts_and_skip_failed_ones() {
    // One zone: states [T_z, T_sc, T_sh]; two horizon steps.
    let rec = |start: usize, v: f64| PredictionRecord {
        start,
        residuals: vec![vec![v, -v, 2.0 * v], vec![2.0 * v, 0.0, v]],
        rmse_zones_t_sc_k: 0.0,
        rmse_zones_k: 0.0,
        rmse_t_sc_k: 0.0,
        rmse_t_sh_k: 0.0,
    };
    let mut bad = rec(3, 1.0);
    bad.residuals[1][0] = f64::NAN;
    // A prediction that went unstable is counted apart, not averaged in.
    let diverged = rec(4, 1e30);
    let records = vec![rec(0, 9.0), rec(1, 1.0), rec(2, 3.0), bad, diverged];
    let (rmse, out) = residual_stats(&records, 1, 1, 2);
    assert_eq!(
        (
            rmse.starts,
            rmse.failed_starts,
            rmse.diverged_starts,
            rmse.from_start
        ),
        (2, 1, 1, 1)
    );
    // Zone residuals at step 1: 1 and 3 → mean 2, std 1; at step 2: 2 and 6.
    assert_eq!(out[0].name, "T_z[0]");
    assert!((out[0].mean[0] - 2.0).abs() < 1e-12 && (out[0].std[0] - 1.0).abs() < 1e-12);
    assert!((out[0].mean[1] - 4.0).abs() < 1e-12 && (out[0].std[1] - 2.0).abs() < 1e-12);
    assert_eq!(out[1].name, "T_sc");
    // Step 1 over zones and T_sc: values 1, −1, 3, −3 → RMSE √5.
    assert!((rmse.by_horizon[0] - 5f64.sqrt()).abs() < 1e-12);
    assert!((rmse.t_sh - ((4.0 + 36.0 + 1.0 + 9.0) / 4f64).sqrt()).abs() < 1e-12);
    // Nothing usable (the paper form on the real plant did this): NaN, not a perfect 0.
    let (rmse, out) = residual_stats(&records, 4, 1, 2);
    assert_eq!((rmse.starts, rmse.diverged_starts), (0, 1));
    assert!(rmse.mean.is_nan() && rmse.zones.is_nan() && rmse.by_horizon[0].is_nan());
    assert!(out[0].mean[0].is_nan());
    assert!(out.iter().all(|o| o.std.iter().all(|v| v.is_nan())));
}

/// Mean of the 4-hour RMSEs of the starts in `range`.
fn mean_rmse(
    r: &lbmpc::identification::IdentificationReport,
    range: std::ops::Range<usize>,
) -> f64 {
    let v: Vec<f64> = r.rmse_by_start[range]
        .iter()
        .map(|s| s.zones_t_sc)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn one_day_on_the_real_plant_cuts_the_prediction_rmse_five_fold() {
    let building = Building::office5();
    let model = mhe_support::office5_model(MapForm::Bounded);
    let excitation = Multisine::new(5, 11);
    let t0 = mhe_support::june_1() - 12.0 * 3600.0;
    let config = SimulatorConfig {
        seed: 7,
        ..SimulatorConfig::default()
    };
    let mut plant = BuildingPlant::new(&building, Weather::embedded_june_miami(), config, t0, 23.0)
        .expect("plant");
    warm_up(&mut plant, &excitation, 144).expect("warm-up");
    let p0 = model.random_params(1);
    let mut mhe = MovingHorizonEstimator::new(model, MheSettings::default(), p0).expect("mhe");
    let run = run_identification(
        &mut plant,
        &excitation,
        &mut mhe,
        &IdentificationConfig {
            samples: 288 + 48,
            record_samples: false,
            ..IdentificationConfig::default()
        },
    )
    .expect("runs");
    let r = &run.report;
    assert_eq!(r.rmse_by_start.len(), 288);
    let at_start = r.rmse_by_start[0].zones_t_sc;
    let after_day = mean_rmse(r, 264..288);
    println!("4-hour RMSE: {at_start:.2} K at the random start, {after_day:.3} K after one day");
    println!("MHE: {:?}", r.mhe);
    assert!(at_start > 5.0 * after_day, "{at_start} vs {after_day}");
    assert!(after_day < 1.5, "{after_day}");
    assert_eq!(r.mhe.failures, 0);
    assert_eq!(r.prediction_rmse_k.by_horizon.len(), 48);
    let json = serde_json::to_value(r).expect("serialises");
    assert!(json.get("convergence_step").is_some());
    assert!(
        json["prediction_rmse_k"]["by_horizon"]
            .as_array()
            .map(Vec::len)
            == Some(48)
    );
}

#[test]
fn on_the_learned_model_itself_the_mhe_reaches_0_2_k_in_two_days_and_finds_the_capacitances() {
    // The plant is the learned model with known (reference) parameters, noise σ 0.2 K,
    // under the multisine excitation. Window M = 48: with the default M = 24 the last-12-h
    // mean is 0.221 K after two days, with M = 48 0.136 K (`identify --learned-plant
    // --days 2 [--horizon 48]`).
    let model = mhe_support::office5_model(MapForm::Bounded);
    let mut plant = mhe_support::learned_plant(&model, 3);
    let excitation = Multisine::new(5, 11);
    let p0 = model.random_params(1);
    let p_true = reference_params(&model, &Building::office5()).expect("reference");
    let settings = MheSettings {
        horizon: 48,
        ..MheSettings::default()
    };
    let mut mhe = MovingHorizonEstimator::new(model.clone(), settings, p0).expect("mhe");
    let run = run_identification(
        &mut plant,
        &excitation,
        &mut mhe,
        &IdentificationConfig {
            samples: 2 * 288,
            convergence_threshold_k: 0.2,
            record_samples: false,
            ..IdentificationConfig::default()
        },
    )
    .expect("runs");
    let r = &run.report;
    let at_start = r.rmse_by_start[0].zones_t_sc;
    // The last 12 h of prediction starts that the two days can score (starts 384-528).
    let n_starts = r.rmse_by_start.len();
    let late = mean_rmse(r, n_starts - 144..n_starts);
    println!(
        "learned plant: 4-hour RMSE {at_start:.2} K at the start, {late:.3} K over the last 12 h of day 2"
    );
    assert!(
        at_start > 5.0,
        "the random start predicts badly: {at_start}"
    );
    assert!(late < 0.2, "{late}");
    let l = model.layout();
    let c_hat = &r.final_params[l.c_mj_per_k..l.c_mj_per_k + 5];
    let c_true = &p_true[l.c_mj_per_k..l.c_mj_per_k + 5];
    println!("C estimated {c_hat:?}, true {c_true:?}");
    for (i, (e, t)) in c_hat.iter().zip(c_true).enumerate() {
        assert!(e / t > 0.5 && e / t < 2.0, "C[{i}]: {e} vs {t}");
    }
    let (sum_e, sum_t): (f64, f64) = (c_hat.iter().sum(), c_true.iter().sum());
    assert!((sum_e / sum_t - 1.0).abs() < 0.3, "ΣC {sum_e} vs {sum_t}");
}

#[test]
fn a_report_with_a_diverged_start_survives_the_json_round_trip() {
    // serde_json writes NaN as null; the figures read the report back from summary.json.
    let s = lbmpc::identification::StartRmse {
        start: 962,
        zones_t_sc: f64::NAN,
        zones: f64::NAN,
        t_sc: 0.3,
        t_sh: 1.2,
    };
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains("null"), "{text}");
    let back: lbmpc::identification::StartRmse = serde_json::from_str(&text).unwrap();
    assert!(back.zones_t_sc.is_nan() && back.zones.is_nan());
    assert_eq!((back.start, back.t_sc, back.t_sh), (962, 0.3, 1.2));
}

/// `late_pp` switches the estimator's parameter weights at its sample and not before: the
/// runs agree up to it and part after it, and the estimator ends on the late weights.
#[test]
fn late_parameter_weights_apply_from_their_sample_on() {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let excitation = Multisine::new(5, 11);
    let settings = MheSettings {
        horizon: 6,
        ..MheSettings::learned()
    };
    let late = lbmpc::mhe::GroupValues {
        capacitance: 1000.0,
        ..settings.pp
    };
    let from = 8;
    let run_with = |late_pp| {
        let mut plant = mhe_support::learned_plant(&model, 3);
        let p0 = model.random_params(1);
        let mut mhe =
            MovingHorizonEstimator::new(model.clone(), settings.clone(), p0).expect("mhe");
        let run = run_identification(
            &mut plant,
            &excitation,
            &mut mhe,
            &IdentificationConfig {
                samples: 14,
                prediction_horizon: 3,
                late_pp,
                ..IdentificationConfig::default()
            },
        )
        .expect("runs");
        (run, mhe.settings().pp)
    };
    let (plain, plain_pp) = run_with(None);
    let (switched, switched_pp) = run_with(Some((from, late)));
    assert_eq!(plain_pp, settings.pp);
    assert_eq!(switched_pp, late);
    let estimates = |r: &lbmpc::identification::IdentificationRun| -> Vec<Vec<f64>> {
        r.records.iter().map(|s| s.estimate.clone()).collect()
    };
    let (a, b) = (estimates(&plain), estimates(&switched));
    assert_eq!(a.len(), 14);
    assert_eq!(a[..from], b[..from], "identical before the switch");
    assert!(
        (from..14).any(|k| a[k] != b[k]),
        "the heavier capacitance weight changes the estimates after it"
    );
    assert_ne!(plain.report.final_params, switched.report.final_params);
}
