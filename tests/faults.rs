//! Unit tests of the fault injector (rates, seeding, order independence, i.e. what the
//! `--jobs` workers rely on) and of the estimator's defences (stuck detection, the
//! innovation gate, the guard on a diverging update, restore after repeated failures),
//! and the mergeable `faults` section of the summary.

mod mhe_support;

use lbmpc::building::Building;
use lbmpc::excitation::{Multisine, MultisineSettings};
use lbmpc::experiment::{FaultConfig, FaultCounts, FaultInjector, FaultReport, Scenario, Summary};
use lbmpc::identification::{reference_params, IdentificationPlant};
use lbmpc::mhe::{
    DefenceCounts, DefenceState, MheDefences, MheSettings, MovingHorizonEstimator, StateWeights,
};
use lbmpc::model::MapForm;
use lbmpc::plant::AirTemperatures;

fn reading(k: usize) -> AirTemperatures {
    let v = 20.0 + k as f64 * 0.01;
    AirTemperatures {
        t_sc_c: 13.0 + v * 1e-3,
        t_sh_c: vec![v + 1.0; 5],
        t_a_c: vec![v; 5],
    }
}

fn sensor_run(cfg: &FaultConfig, seed: u64, samples: usize) -> (Vec<AirTemperatures>, FaultCounts) {
    let mut f = FaultInjector::new(cfg.clone(), seed, 5);
    let out = (0..samples).map(|k| f.sensors(k, &reading(k))).collect();
    (out, f.counts().clone())
}

fn bits(v: &[AirTemperatures]) -> Vec<u64> {
    v.iter()
        .flat_map(|m| {
            m.t_a_c
                .iter()
                .chain(std::iter::once(&m.t_sc_c))
                .chain(&m.t_sh_c)
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn injector_rates_match_and_runs_reproduce_exactly() {
    let cfg = FaultConfig {
        dropout_rate: 0.1,
        spike_rate: 0.05,
        stuck_rate: 0.02,
        stuck_samples: 10,
        ..FaultConfig::default()
    };
    let samples = 2000;
    let (a, ca) = sensor_run(&cfg, 7, samples);
    let (b, cb) = sensor_run(&cfg, 7, samples);
    let (c, _) = sensor_run(&cfg, 8, samples);
    assert_eq!(bits(&a), bits(&b), "same seed, same faults");
    assert_eq!(ca, cb);
    assert_ne!(bits(&a), bits(&c), "another seed, other faults");
    // Readings not held by a stuck sensor draw dropouts and spikes at their rates.
    let free = (samples * 11 - ca.stuck_readings) as f64;
    let drop = ca.dropouts as f64 / free;
    let spike = ca.spikes as f64 / free;
    assert!((drop - 0.1).abs() < 0.01, "dropout rate {drop}");
    assert!((spike - 0.05).abs() < 0.008, "spike rate {spike}");
    // About 2 % of the samples start an episode (fewer when the sensor is already stuck).
    assert!((25..=45).contains(&ca.stuck_episodes), "{ca:?}");
    assert!(ca.stuck_readings <= ca.stuck_episodes * 10);
    let nan = a
        .iter()
        .flat_map(|m| m.t_a_c.iter().chain(&m.t_sh_c))
        .filter(|v| v.is_nan())
        .count();
    assert!(nan > 0);
    // Spikes are ±5 K exactly.
    let spikes = a
        .iter()
        .enumerate()
        .flat_map(|(k, m)| {
            let r = reading(k);
            m.t_a_c
                .iter()
                .zip(&r.t_a_c)
                .map(|(x, y)| x - y)
                .collect::<Vec<_>>()
        })
        .filter(|d| d.is_finite() && d.abs() > 1.0)
        .collect::<Vec<_>>();
    assert!(spikes
        .iter()
        .all(|d| (d.abs() - 5.0).abs() < 1e-9 || d.abs() < 5.0));

    // Memoryless decisions depend on (seed, sample) only, not on the calls before them:
    // a worker that skips nothing and one that starts late agree.
    let cfg = FaultConfig {
        solver_failure_rate: 0.3,
        forecast_t_amb_bias_k: 1.0,
        forecast_t_amb_noise_k: 0.5,
        forecast_gains_error: 0.3,
        ..FaultConfig::default()
    };
    let mut f1 = FaultInjector::new(cfg.clone(), 3, 5);
    let mut f2 = FaultInjector::new(cfg.clone(), 3, 5);
    let s1: Vec<_> = (0..500).map(|k| f1.solver(k)).collect();
    let s2: Vec<_> = (0..500).rev().map(|k| f2.solver(k)).collect();
    assert_eq!(s1, s2.into_iter().rev().collect::<Vec<_>>());
    let forced = s1.iter().filter(|s| s.mhe_max_iter == Some(2)).count();
    assert!((110..=190).contains(&forced), "{forced} of 500 forced");
    assert_eq!(f1.t_amb_offsets(42, 48), f2.t_amb_offsets(42, 48));
    let off = f1.t_amb_offsets(42, 48);
    assert_eq!(off[0], 0.0, "node 0 is measured");
    let mean = off[1..].iter().sum::<f64>() / 48.0;
    assert!((mean - 1.0).abs() < 0.3, "bias {mean}");
    for zone in 0..5 {
        let g = f1.gain_factor(155.0 * 86400.0 + 3600.0, zone);
        assert!((g - 1.3).abs() < 1e-12 || (g - 0.7).abs() < 1e-12, "{g}");
        assert_eq!(
            g,
            f2.gain_factor(155.0 * 86400.0 + 80000.0, zone),
            "per day"
        );
    }
    assert!(FaultConfig::moderate().validate().is_ok());
    assert!(FaultConfig {
        dropout_rate: 1.5,
        ..FaultConfig::default()
    }
    .validate()
    .is_err());
    assert!(!FaultConfig::default().is_active());
}

#[test]
fn summary_merge_keeps_every_controllers_faults_section() {
    let scenario = Scenario {
        weather_source: "w".into(),
        building: "office5".into(),
        id_days: 1,
        control_days: 1,
        seed: 1,
        control_start: "06-05".into(),
        control_start_t_s: 0.0,
        dt_s: 300.0,
        pre_control: "x".into(),
        pre_control_days: 1,
    };
    let report = |n: usize| FaultReport {
        config: FaultConfig::moderate(),
        injected: FaultCounts {
            dropouts: n,
            ..FaultCounts::default()
        },
        defences: Some(DefenceCounts {
            gated_residuals: n,
            ..DefenceCounts::default()
        }),
    };
    let mut a = Summary::new(scenario.clone());
    a.faults.insert("lbmpc".into(), report(3));
    let mut b = Summary::new(scenario);
    b.faults.insert("exmpc".into(), report(4));
    let m = Summary::merge(vec![a, b], &["exmpc".into(), "lbmpc".into()]).unwrap();
    assert_eq!(m.faults["lbmpc"], report(3));
    assert_eq!(m.faults["exmpc"], report(4));
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["faults"]["lbmpc"]["injected"]["dropouts"], 3);
    assert_eq!(json["faults"]["exmpc"]["defences"]["gated_residuals"], 4);
}

#[test]
fn stuck_sensors_and_outliers_become_missing() {
    let s = MheDefences::recommended();
    let mut st = DefenceState::default();
    // Sensor 0 repeats 20.0 while the model predicts 21.0; sensor 1 is noisy.
    let mut flagged = Vec::new();
    for k in 0..12 {
        let y = vec![20.0, 22.0 + 0.01 * k as f64, 13.0 + 0.01 * k as f64];
        let pred = vec![21.0, 22.0, 13.0];
        let out = st.screen_stuck(&s, &y, Some(&pred));
        flagged.push(out[0].is_nan());
        assert!(out[1].is_finite() && out[2].is_finite());
    }
    // Stuck from the S-th identical reading on (S = 6).
    assert_eq!(flagged.iter().position(|f| *f), Some(s.stuck_samples - 1));
    assert!(flagged[s.stuck_samples - 1..].iter().all(|f| *f));
    assert_eq!(st.counts.stuck_detections, 1);
    assert_eq!(st.counts.stuck_samples, 12 - (s.stuck_samples - 1));
    // A constant reading the model agrees with is not stuck.
    let mut st2 = DefenceState::default();
    for _ in 0..12 {
        let out = st2.screen_stuck(&s, &[20.0, 1.0, 2.0], Some(&[20.01, 1.0, 2.0]));
        assert!(out[0].is_finite());
    }
    // A changed value ends the episode.
    let out = st.screen_stuck(&s, &[20.5, 22.0, 13.0], Some(&[21.0, 22.0, 13.0]));
    assert!(out[0].is_finite());

    // The gate: a 5 K spike on a zone is dropped; a persistent step only for two samples.
    let mut st = DefenceState {
        any_accepted: true,
        ..DefenceState::default()
    };
    let n = 1;
    let pred = [22.0, 13.0, 15.0];
    let mut y = [27.0, 13.1, 15.2];
    st.gate(&s, &mut y, Some(&pred), n);
    assert!(y[0].is_nan() && y[1].is_finite() && y[2].is_finite());
    let gated: Vec<bool> = (0..5)
        .map(|_| {
            let mut y = [25.0, 13.0, 15.0];
            st.gate(&s, &mut y, Some(&pred), n);
            y[0].is_nan()
        })
        .collect();
    assert_eq!(
        gated,
        [true, false, false, false, false],
        "two in a row at most"
    );
    assert_eq!(st.counts.gated_residuals, 2);
    let off = MheDefences {
        gate_k: None,
        ..MheDefences::recommended()
    };
    let mut y = [27.0, 13.1, 15.2];
    st.gate(&off, &mut y, Some(&pred), n);
    assert!(y[0].is_finite());
    let _ = StateWeights::uniform(1.0);
}

/// An MHE on the learned plant with reference parameters, after `samples` samples.
fn running_mhe(settings: MheSettings, samples: usize) -> (MovingHorizonEstimator, Vec<f64>) {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let p = reference_params(&model, &Building::office5()).unwrap();
    let mut plant = mhe_support::learned_plant(&model, 1);
    let n = model.n_zones();
    // The paper's excitation: the guard fixtures below (which parameter sets replay badly
    // over these first 50 minutes of 1 June) were chosen on its data.
    let exc = Multisine::with_settings(n, 1, MultisineSettings::paper()).unwrap();
    let data = mhe_support::record(&mut plant as &mut dyn IdentificationPlant, &exc, samples);
    let mut mhe = MovingHorizonEstimator::new(model, settings, p.clone()).unwrap();
    let mut u_prev: Option<Vec<f64>> = None;
    for (y, d, u) in &data {
        mhe.step(y, d, u_prev.as_deref()).unwrap();
        u_prev = Some(u.clone());
    }
    (mhe, p)
}

#[test]
fn the_guard_rejects_a_diverging_update_and_failures_restore_the_checkpoint() {
    let settings = MheSettings {
        horizon: 6,
        defences: MheDefences::recommended(),
        ..MheSettings::default()
    };
    let (mut mhe, p_ref) = running_mhe(settings, 10);
    let model = mhe.model().clone();
    let p_now = mhe.params().to_vec();
    assert_eq!(
        mhe.guard_accepts(&p_now),
        Some(true),
        "the current estimate passes"
    );
    // The integrator cooling map T_sc,k+1 = T_sc,k + 10·net: a large output bias makes
    // T_sc run away (the 1e35 K divergence).
    let b2 = model.layout().cooling_net + model.layout().cooling_params - 1;
    let mut p_bad = p_now.clone();
    p_bad[b2] = 20.0;
    assert_eq!(
        mhe.guard_accepts(&p_bad),
        Some(false),
        "diverging update rejected"
    );
    // Zone capacitances 50× too small: the replay error explodes.
    let mut p_fast = p_now.clone();
    for c in &mut p_fast[..model.n_zones()] {
        *c = 0.1;
    }
    let mut p_hot = p_fast.clone();
    for a in &mut p_hot[model.layout().a_m2..model.layout().a_m2 + model.n_zones()] {
        *a = 100.0;
    }
    assert_eq!(mhe.guard_accepts(&p_hot), Some(false));

    // Forced failures (iteration limit 1): after K = 6 in a row the checkpoint returns.
    let before = mhe.defence_counts().clone();
    let checkpoint = mhe.defence_state().last_good.clone();
    assert!(checkpoint.is_some(), "reference parameters replay well");
    let mut plant = mhe_support::learned_plant(&model, 2);
    let exc = Multisine::new(model.n_zones(), 2);
    let data = mhe_support::record(&mut plant as &mut dyn IdentificationPlant, &exc, 7);
    let mut u_prev = Some(data[0].2.clone());
    for (y, d, u) in &data {
        let e = mhe.step_limited(y, d, u_prev.as_deref(), Some(1)).unwrap();
        assert!(!e.accepted);
        u_prev = Some(u.clone());
    }
    let c = mhe.defence_counts().since(&before);
    assert_eq!(c.failed_solves, 7);
    assert_eq!(c.restores, 1, "{c:?}");
    assert_eq!(mhe.params(), checkpoint.unwrap().as_slice());
    let _ = p_ref;
}
