//! The embeddable adaptive controller on the plant: it runs from BMS data and a forecast
//! alone, one saved and restored mid-run continues with exactly the same outputs as the
//! uninterrupted one, an RBC identification learns its trust region from the inputs it
//! applied, the estimator holds the capacitances harder once the MPC runs and looks further
//! back over the end of identification, and bad input is a clear error.

use lbmpc::adaptive::{
    AdaptiveController, AdaptiveError, AdaptiveSettings, BackoffRule, BmsSample, EarnedBackoff,
    Excitation, Identification, CONTROL_PP_CAPACITANCE, LATE_HORIZON_DEFAULT,
};
use lbmpc::building::Building;
use lbmpc::experiment::bms_sample;
use lbmpc::mhe::{GroupValues, MheDefences, MheSettings};
use lbmpc::model::{CoolingInput, LearnedModel, LearnedModelSpec, MapForm, ZoneForm};
use lbmpc::mpc::{InputSource, MpcSettings};
use lbmpc::plant::{Simulator, SimulatorConfig};
use lbmpc::site::{Forecast, Site};
use lbmpc::weather::{Calendar, Weather};

/// office5 on the embedded weather, its plant starting at 23.5 °C on 5 June at `hour`.
fn office5_plant(hour: f64, config: SimulatorConfig) -> (Building, Site, Simulator, f64) {
    let building = Building::office5();
    let env = Site::new(Weather::embedded_june_miami(), building.clone()).unwrap();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + hour * 3600.0;
    let params = env.plant_params().clone();
    let sim = Simulator::new(params.clone(), config, params.initial_state(23.5), t0).unwrap();
    (building, env, sim, t0)
}

/// The defaults with a short MHE window (`mhe`, its horizon set to `mhe_horizon`), an MPC
/// horizon of `mpc_horizon` and `identification_samples` identification samples.
fn short_settings(
    mhe: MheSettings,
    mhe_horizon: usize,
    mpc_horizon: usize,
    identification_samples: usize,
) -> AdaptiveSettings {
    AdaptiveSettings {
        mhe: MheSettings {
            horizon: mhe_horizon,
            ..mhe
        },
        mpc: MpcSettings {
            horizon: mpc_horizon,
            ..MpcSettings::default()
        },
        identification: Identification {
            samples: identification_samples,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    }
}

#[test]
fn a_restored_controller_continues_exactly_like_the_uninterrupted_one() {
    // Also with missing readings in the saved window: serde_json writes NaN as `null`, and
    // a state that could not be read back broke every restart after a sensor dropout.
    let (building, env, mut sim, t0) = office5_plant(
        6.0,
        SimulatorConfig {
            seed: 4,
            ..SimulatorConfig::default()
        },
    );
    let horizon = 12;
    let settings = short_settings(
        MheSettings {
            // With the defences, whose stuck-sensor screen keeps the last raw readings.
            defences: MheDefences::recommended(),
            ..MheSettings::default()
        },
        6,
        horizon,
        6,
    );
    let mut a = AdaptiveController::new(&building, settings, 3).unwrap();
    let samples = 16;
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 1);
    let state_file =
        std::env::temp_dir().join(format!("lbmpc-adaptive-{}.json", std::process::id()));
    let mut b: Option<AdaptiveController> = None;
    let mut m = sim.measure(&env).unwrap();
    let mut mpc_steps = 0;
    for k in 0..samples {
        let view = forecast.view(k, horizon).unwrap();
        let f = view.learned_mpc_forecast();
        let mut sample = bms_sample(&m, &view);
        // A sensor out while the saved window holds it (NaN is saved as null).
        if (7..=11).contains(&k) {
            sample.t_sh_c[2] = f64::NAN;
            sample.t_zone_c[4] = f64::NAN;
        }
        let out_a = a.step(&sample, &f).unwrap();
        if let Some(b) = b.as_mut() {
            let out_b = b.step(&sample, &f).unwrap();
            assert_eq!(out_a.u, out_b.u, "sample {k}");
            assert_eq!(out_a.estimate.params, out_b.estimate.params, "sample {k}");
        }
        if k == 9 {
            a.save(&state_file).unwrap();
            b = Some(AdaptiveController::load(&state_file).unwrap());
        }
        if out_a.mpc.is_some() {
            mpc_steps += 1;
        }
        assert_eq!(out_a.u.len(), 6);
        assert!(out_a.u.iter().all(|v| v.is_finite()));
        m = sim.advance(&out_a.u, &env).unwrap();
    }
    assert_eq!(
        mpc_steps,
        samples - 6,
        "the MPC takes over after identification"
    );
    assert_eq!(b.unwrap().samples(), samples);
    let _ = std::fs::remove_file(&state_file);

    // A damaged state file is an error naming the file, not a panic.
    std::fs::write(&state_file, "{ \"schema\": 3 }").unwrap();
    let e = AdaptiveController::load(&state_file)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("lbmpc-adaptive") && e.contains("line"), "{e}");
    let _ = std::fs::remove_file(&state_file);
}

#[test]
fn an_rbc_identification_learns_its_trust_region_from_the_inputs_it_applied() {
    let (building, env, mut sim, t0) = office5_plant(8.0, SimulatorConfig::default());
    let horizon = 6;
    let samples = 8;
    let settings = AdaptiveSettings {
        mhe: MheSettings {
            horizon: 4,
            ..MheSettings::default()
        },
        mpc: MpcSettings {
            horizon,
            ..MpcSettings::learned()
        },
        identification: Identification {
            samples,
            excitation: Excitation::Rbc,
        },
        ..AdaptiveSettings::default()
    };
    let mut ctl = AdaptiveController::new(&building, settings, 2).unwrap();
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 2);
    let mut applied = Vec::new();
    let mut m = sim.measure(&env).unwrap();
    for k in 0..=samples {
        let view = forecast.view(k, horizon).unwrap();
        let out = ctl
            .step(&bms_sample(&m, &view), &view.learned_mpc_forecast())
            .unwrap();
        assert_eq!(out.identifying, k < samples, "sample {k}");
        if out.identifying {
            // The excitation is the RBC's own rule, and the range grows with it.
            applied.push(out.u.clone());
        } else {
            assert!(out.mpc.is_some(), "the MPC takes over after identification");
        }
        m = sim.advance(&out.u, &env).unwrap();
    }
    let span = |vals: Vec<f64>| {
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let t_cs = span(applied.iter().map(|u| u[0]).collect());
    let t_zs = span(applied.iter().flat_map(|u| u[1..].to_vec()).collect());
    assert_eq!(ctl.input_range().t_cs_c, t_cs);
    assert_eq!(ctl.input_range().t_zs_c, t_zs);
    // The MPC's bounds are its own intersected with that range.
    let own = MpcSettings::learned();
    let b = ctl.mpc_settings();
    assert_eq!(b.t_cs_bounds_c.0, own.t_cs_bounds_c.0.max(t_cs.0));
    assert_eq!(b.t_cs_bounds_c.1, own.t_cs_bounds_c.1.min(t_cs.1));
    assert_eq!(b.t_zs_bounds_c.0, own.t_zs_bounds_c.0.max(t_zs.0));
    assert_eq!(b.t_zs_bounds_c.1, own.t_zs_bounds_c.1.min(t_zs.1));
}

#[test]
fn bad_input_to_the_controller_is_a_clear_error() {
    let building = Building::office5();
    let ctl = AdaptiveController::new(&building, AdaptiveSettings::default(), 1).unwrap();
    let e = ctl
        .clone()
        .with_input_in_force(vec![12.0; 3])
        .err()
        .unwrap();
    assert!(
        matches!(e, AdaptiveError::InputShape { got: 3, want: 6 }),
        "{e}"
    );

    let mut c = ctl.clone();
    let forecast = lbmpc::mpc::MpcForecast {
        disturbances: vec![
            vec![
                30.0, 600.0, 5200.0, 3300.0, 5200.0, 3300.0, 24800.0, 250.0, 400.0, 250.0, 400.0,
                0.0,
            ];
            49
        ],
        comfort_c: vec![(21.0, 24.0); 49],
        t_sc_upper_c: vec![20.0; 49],
    };
    let sample = BmsSample {
        t_s: 0.0,
        t_zone_c: vec![23.0; 4],
        t_sc_c: 13.0,
        t_sh_c: vec![13.0; 5],
        occupied: true,
        comfort_c: (21.0, 24.0),
    };
    let e = c.step(&sample, &forecast).err().unwrap();
    assert!(
        e.to_string().contains("t_zone_c") && e.to_string().contains("5 zones"),
        "{e}"
    );
    assert_eq!(c.samples(), 0, "a refused sample is not counted");

    // MPC bounds that miss the multisine's range entirely leave no admissible input.
    let e = ctl
        .with_mpc_settings(MpcSettings {
            t_cs_bounds_c: (31.0, 35.0),
            ..MpcSettings::learned()
        })
        .err()
        .unwrap();
    assert!(
        matches!(e, AdaptiveError::TrustRegion { what: "T_cs", .. }),
        "{e}"
    );
    assert!(e.to_string().contains("do not overlap"), "{e}");

    // Settings that name another zone form than the model given with them (the default is
    // two nodes, the paper's spec one) are refused, not silently saved as the wrong form.
    let one_node =
        LearnedModel::new(LearnedModelSpec::from_building(&building, MapForm::Bounded)).unwrap();
    let p0 = one_node.random_params(1);
    let e = AdaptiveController::from_parts(one_node, AdaptiveSettings::default(), p0, 1)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            AdaptiveError::ModelMismatch {
                settings_zone: ZoneForm::TwoNode,
                model_zone: ZoneForm::OneNode,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("`one-node`"), "{e}");

    // So are settings that name another cooling input than the model's.
    let capped = LearnedModel::new(
        LearnedModelSpec::from_building_with(&building, MapForm::Bounded, ZoneForm::TwoNode)
            .with_cooling_input(CoolingInput::CappedSetpoint),
    )
    .unwrap();
    let p0 = capped.random_params(1);
    let e = AdaptiveController::from_parts(capped, AdaptiveSettings::default(), p0, 1)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            AdaptiveError::CoolingInputMismatch {
                settings: CoolingInput::Setpoint,
                model: CoolingInput::CappedSetpoint,
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("`capped-setpoint`"), "{e}");

    // And settings that disagree with the model on monotone setpoint responses (a saved
    // state records them; the bounds are the MHE's).
    let spec = LearnedModelSpec::from_building_with(&building, MapForm::Bounded, ZoneForm::TwoNode);
    let flipped = !AdaptiveSettings::default().monotone_setpoints;
    let other = LearnedModel::new(spec.with_monotone_setpoints(flipped)).unwrap();
    let p0 = other.random_params(1);
    let e = AdaptiveController::from_parts(other, AdaptiveSettings::default(), p0, 1)
        .err()
        .unwrap();
    assert!(
        matches!(&e, AdaptiveError::SpecMismatch { field: "monotone_setpoints", model, .. } if *model == flipped.to_string()),
        "{e}"
    );
    assert!(e.to_string().contains("monotone_setpoints"), "{e}");
    // And on the networks' size (the model's own default, three, against the settings' five).
    let spec = LearnedModelSpec::from_building_with(&building, MapForm::Bounded, ZoneForm::TwoNode)
        .with_monotone_setpoints(AdaptiveSettings::default().monotone_setpoints);
    let narrower = LearnedModel::new(spec.with_hidden(3)).unwrap();
    let p0 = narrower.random_params(1);
    let e = AdaptiveController::from_parts(narrower, AdaptiveSettings::default(), p0, 1)
        .err()
        .unwrap();
    assert!(
        matches!(&e, AdaptiveError::SpecMismatch { field: "hidden", settings, model } if settings == "5" && model == "3"),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "the settings say hidden = 5, the model has 3"
    );

    // The MPC's planning input is refused for identification even when the settings agree:
    // measured setpoints are not capped.
    let settings = AdaptiveSettings {
        cooling_input: CoolingInput::EffectiveSetpoint,
        ..AdaptiveSettings::default()
    };
    let planning = LearnedModel::new(settings.model_spec(&building)).unwrap();
    let p0 = planning.random_params(1);
    let e = AdaptiveController::from_parts(planning, settings, p0, 1)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            AdaptiveError::PlanningInput(CoolingInput::EffectiveSetpoint)
        ),
        "{e}"
    );
    assert!(e.to_string().contains("use capped-setpoint"), "{e}");
}

/// The RBC's reheat switches are part of the saved state: a zone that engaged its reheat
/// one sample before a save is still within its 10-minute dwell after the restore, so it
/// stays engaged although it is now above the band, as in the uninterrupted controller.
#[test]
fn a_restored_controller_keeps_the_rbc_dwell() {
    let building = Building::office5();
    let settings = AdaptiveSettings {
        mhe: MheSettings {
            horizon: 4,
            ..MheSettings::default()
        },
        identification: Identification {
            samples: 4,
            excitation: Excitation::Rbc,
        },
        ..AdaptiveSettings::default()
    };
    let mut ctl = AdaptiveController::new(&building, settings, 3).unwrap();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + 9.0 * 3600.0;
    let forecast = lbmpc::mpc::MpcForecast {
        disturbances: vec![
            vec![
                30.0, 600.0, 5200.0, 3300.0, 5200.0, 3300.0, 24800.0, 250.0, 400.0, 250.0, 400.0,
                0.0,
            ];
            49
        ],
        comfort_c: vec![(21.0, 24.0); 49],
        t_sc_upper_c: vec![20.0; 49],
    };
    let sample = |k: usize, t_zone0_c: f64| BmsSample {
        t_s: t0 + 300.0 * k as f64,
        t_zone_c: vec![t_zone0_c, 22.5, 22.5, 22.5, 22.5],
        t_sc_c: 13.0,
        t_sh_c: vec![13.0; 5],
        occupied: true,
        comfort_c: (21.0, 24.0),
    };
    // Sample 0: zone 0 is cold, its reheat engages (T_zs,0 above the closed 12 °C).
    let u0 = ctl.step(&sample(0, 20.0), &forecast).unwrap().u;
    assert!(u0[1] > 12.0, "engaged: {u0:?}");
    let json = serde_json::to_string(&ctl.state()).unwrap();
    let mut restored =
        AdaptiveController::from_state(serde_json::from_str(&json).unwrap()).unwrap();
    // Sample 1, 5 min later: zone 0 is above the band, but the dwell holds the reheat on.
    let a = ctl.step(&sample(1, 24.5), &forecast).unwrap().u;
    let b = restored.step(&sample(1, 24.5), &forecast).unwrap().u;
    assert_eq!(a, b);
    assert!(a[1] > 12.0, "still engaged within the dwell: {a:?}");
    // Sample 2, 10 min after the switch: both disengage.
    let a = ctl.step(&sample(2, 24.5), &forecast).unwrap().u;
    let b = restored.step(&sample(2, 24.5), &forecast).unwrap().u;
    assert_eq!(a, b);
    assert_eq!(a[1], 12.0, "disengaged after the dwell: {a:?}");
}

#[test]
fn a_warm_start_saved_in_the_old_shape_still_reads_and_writes_the_same() {
    // The JSON a saved MPC state held before `nlp::WarmStart` itself became serialisable
    // (it was copied into a look-alike struct): same keys, same order.
    let old = r#"{"warm":{"x":[1.0,2.5],"lambda":[-0.5],"z_lower":[0.0,0.25],"z_upper":[0.125,0.0]},"unshifted":true,"plan":[[13.0,20.0]],"plan_age":2}"#;
    let snapshot: lbmpc::mpc::MpcSnapshot = serde_json::from_str(old).unwrap();
    assert_eq!(
        snapshot.warm,
        Some(lbmpc::nlp::WarmStart {
            x: vec![1.0, 2.5],
            lambda: vec![-0.5],
            z_lower: vec![0.0, 0.25],
            z_upper: vec![0.125, 0.0],
        })
    );
    assert_eq!(serde_json::to_string(&snapshot).unwrap(), old);
}

#[test]
fn the_earned_backoff_narrows_the_band_by_the_plans_own_errors() {
    let (building, env, mut sim, t0) = office5_plant(
        8.0,
        SimulatorConfig {
            seed: 4,
            ..SimulatorConfig::default()
        },
    );
    let horizon = 6;
    let rule = EarnedBackoff {
        min_samples: 3,
        window_samples: 50,
        ..EarnedBackoff::default()
    };
    let settings = AdaptiveSettings {
        mhe: MheSettings {
            horizon: 6,
            ..MheSettings::default()
        },
        mpc: MpcSettings {
            horizon,
            comfort_backoff_k: 0.4,
            ..MpcSettings::default()
        },
        identification: Identification {
            samples: 6,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    };
    let mut a = AdaptiveController::new(&building, settings, 3)
        .unwrap()
        .with_backoff(BackoffRule::Earned(rule))
        .unwrap();
    assert_eq!(
        a.mpc_settings().comfort_backoff_k,
        0.0,
        "the band comes narrowed"
    );
    let samples = 18;
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 1);
    let mut m = sim.measure(&env).unwrap();
    let mut optimal = 0;
    let mut planned = Vec::new();
    for k in 0..samples {
        let view = forecast.view(k, horizon).unwrap();
        let f = view.learned_mpc_forecast();
        let sample = bms_sample(&m, &view);
        planned.push((f.comfort_c.clone(), a.planned_comfort_c(&f)));
        let out = a.step(&sample, &f).unwrap();
        if out.source == Some(InputSource::Optimal) {
            optimal += 1;
        }
        m = sim.advance(&out.u, &env).unwrap();
    }
    assert!(optimal >= 8, "{optimal} optimal MPC steps");
    // Before any plan: the constant on both sides at every node but node 0.
    let (band, first) = &planned[0];
    assert_eq!(first[0], band[0]);
    for l in 1..=horizon {
        assert!((first[l].0 - (band[l].0 + 0.4)).abs() < 1e-12);
        assert!((first[l].1 - (band[l].1 - 0.4)).abs() < 1e-12);
    }
    // At the end: one error per zone for each optimal plan that reached step 1 (all five
    // zones measured), and the band narrowed by the errors' quantiles, which differ from
    // the constant and from step to step (a model from 6 samples of data errs a lot).
    let errors = a.prediction_errors();
    assert!(errors.count(1) >= 5 * (optimal - 1), "{}", errors.count(1));
    let (band, last) = planned.last().unwrap();
    let mut backoffs = Vec::new();
    for l in 1..=3 {
        let (b_lo, b_hi) = errors.backoff_k(l, &rule, 5, 0.4);
        assert!((0.0..=rule.max_k).contains(&b_lo) && (0.0..=rule.max_k).contains(&b_hi));
        backoffs.push((b_lo, b_hi));
        // `errors` is one sample newer than what the last step planned with; at step 1..3
        // the last step's band lies between the constant-free band and the clamp.
        assert!(last[l].0 >= band[l].0 && last[l].1 <= band[l].1);
    }
    println!("earned back-off (lower, upper) at steps 1-3: {backoffs:?}");
    assert!(
        backoffs
            .iter()
            .any(|&(lo, hi)| (lo - 0.4).abs() > 1e-6 || (hi - 0.4).abs() > 1e-6),
        "the earned back-off is not the constant: {backoffs:?}"
    );
    // The errors survive a save and restore.
    let state_file =
        std::env::temp_dir().join(format!("lbmpc-backoff-{}.json", std::process::id()));
    a.save(&state_file).unwrap();
    let b = AdaptiveController::load(&state_file).unwrap();
    assert_eq!(b.prediction_errors(), a.prediction_errors());
    assert_eq!(b.settings().backoff, BackoffRule::Earned(rule));
    let _ = std::fs::remove_file(&state_file);
}

/// With a coil-off margin the applied cooling setpoint is the plan's, except where the plan
/// asks for the coil all but off (T_cs above the mixed air, the model's next T_sc within the
/// margin of it): there it is the highest (docs/design.md §8.1).
#[test]
fn a_coil_off_margin_applies_the_highest_setpoint_where_the_plan_rests_the_coil() {
    use lbmpc::adaptive::coil_off_setpoint_c;
    use lbmpc::model::SmoothMap;
    let b = (11.0, 30.0);
    // Above T_mix with the model's coil all but off: closed.
    assert_eq!(coil_off_setpoint_c(26.0, 25.0, 24.8, 0.25, b), 30.0);
    // Above T_mix, but the model still cools by more than the margin: the plan's.
    assert_eq!(coil_off_setpoint_c(26.0, 25.0, 24.5, 0.25, b), 26.0);
    // Below T_mix: the plan's, whatever the model's T_sc.
    assert_eq!(coil_off_setpoint_c(24.9, 25.0, 24.95, 0.25, b), 24.9);

    // A quiet night after a short identification.
    let (building, env, mut sim, t0) = office5_plant(1.0, SimulatorConfig::default());
    let horizon = 12;
    let settings = short_settings(MheSettings::default(), 4, horizon, 6);
    let margin = 0.25;
    let mut a = AdaptiveController::new(&building, settings, 5)
        .unwrap()
        .with_coil_off_margin(margin)
        .unwrap();
    let e = AdaptiveController::new(&building, AdaptiveSettings::default(), 5)
        .unwrap()
        .with_coil_off_margin(-1.0)
        .err()
        .unwrap();
    assert!(e.to_string().contains("coil_off_margin_k"), "{e}");
    let samples = 14;
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 1);
    let mut m = sim.measure(&env).unwrap();
    let (mut snapped, mut kept) = (0, 0);
    for k in 0..samples {
        let view = forecast.view(k, horizon).unwrap();
        let f = view.learned_mpc_forecast();
        let out = a.step(&bms_sample(&m, &view), &f).unwrap();
        if let Some(step) = out
            .mpc
            .as_ref()
            .filter(|s| s.source == InputSource::Optimal)
        {
            let est = &out.estimate;
            let d0 = &f.disturbances[0];
            let t_mix0 = a.model().t_mix_c(&est.xc[..5], d0[0]);
            let z = [&est.xc[..], &est.xd, &step.plan[0], &est.params].concat();
            let mut y = vec![0.0; 6];
            a.model().discrete().eval(&z, d0, &mut y);
            let hi = a.mpc_settings().t_cs_bounds_c.1;
            if step.plan[0][0] >= t_mix0 && t_mix0 - y[0] <= margin {
                assert_eq!(out.u[0], hi, "sample {k}");
                snapped += 1;
            } else {
                assert_eq!(out.u[0], step.plan[0][0], "sample {k}");
                kept += 1;
            }
        }
        m = sim.advance(&out.u, &env).unwrap();
    }
    // At night the plans mostly rest the coil (7 closed, 1 kept at the commit that added it).
    assert!(
        snapped + kept >= 6 && snapped >= 4,
        "{snapped} snapped + {kept} kept optimal MPC steps"
    );
}

/// Identification moves the parameters from their random start; once the MPC takes over,
/// the estimator holds the zone capacitances ten times harder (`control_pp`), from the
/// first MPC sample on (or `control_pp_lead` samples before it), and a controller without
/// `control_pp` keeps the identification's.
#[test]
fn the_estimator_holds_the_capacitances_harder_once_the_mpc_takes_over() {
    let (building, env, mut sim, t0) = office5_plant(6.0, SimulatorConfig::default());
    let horizon = 12;
    let with = AdaptiveSettings {
        control_pp_lead_share: 0.0,
        ..short_settings(MheSettings::learned(), 6, horizon, 4)
    };
    let id_pp = with.mhe.pp;
    let control = with.control_pp.expect("the defaults switch");
    assert_eq!(control.capacitance, CONTROL_PP_CAPACITANCE);
    assert_eq!(control.capacitance, 10.0 * id_pp.capacitance);
    assert_eq!(
        GroupValues {
            capacitance: id_pp.capacitance,
            ..control
        },
        id_pp,
        "only C changes"
    );
    assert_eq!(with.mhe_pp_at(3), id_pp);
    assert_eq!(with.mhe_pp_at(4), control);
    let without = AdaptiveSettings {
        control_pp: None,
        ..with.clone()
    };
    assert_eq!(without.mhe_pp_at(100), id_pp);

    // With a lead share, the control-phase weights start that share of identification
    // before the hand-off: by default the last of four days.
    let led = AdaptiveSettings {
        control_pp_lead_share: 0.5,
        ..with.clone()
    };
    assert_eq!(led.control_pp_from(), 2);
    assert_eq!(led.mhe_pp_at(1), id_pp);
    assert_eq!(led.mhe_pp_at(2), control);
    let four_days = AdaptiveSettings {
        identification: Identification {
            samples: 4 * 288,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    };
    assert_eq!(four_days.control_pp_from(), 3 * 288);
    assert_eq!(four_days.mhe_pp_at(3 * 288 - 1), four_days.mhe.pp);
    assert_eq!(four_days.mhe_pp_at(3 * 288), control);

    let mut a = AdaptiveController::new(&building, with, 2).unwrap();
    let mut b = AdaptiveController::new(&building, without, 2).unwrap();
    let mut c = AdaptiveController::new(&building, led, 2).unwrap();
    let samples = 7;
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 1);
    let mut m = sim.measure(&env).unwrap();
    for k in 0..samples {
        let view = forecast.view(k, horizon).unwrap();
        let f = view.learned_mpc_forecast();
        let sample = bms_sample(&m, &view);
        let out_a = a.step(&sample, &f).unwrap();
        let out_b = b.step(&sample, &f).unwrap();
        let out_c = c.step(&sample, &f).unwrap();
        let led_in_force = c.mhe_settings().pp.capacitance;
        if k < 2 {
            assert_eq!(led_in_force, id_pp.capacitance, "sample {k}: led, early");
            assert_eq!(out_c.estimate.params, out_a.estimate.params, "sample {k}");
        } else {
            assert_eq!(
                led_in_force, CONTROL_PP_CAPACITANCE,
                "sample {k}: led, late"
            );
        }
        if k == 3 {
            assert!(out_c.mpc.is_none(), "the lead does not start the MPC early");
            assert_ne!(
                out_c.estimate.params, out_a.estimate.params,
                "the lead's heavier weight acts while identifying"
            );
        }
        let in_force = a.mhe_settings().pp.capacitance;
        if k < 4 {
            assert_eq!(in_force, id_pp.capacitance, "sample {k}: identifying");
            assert_eq!(out_a.estimate.params, out_b.estimate.params, "sample {k}");
        } else {
            assert_eq!(in_force, CONTROL_PP_CAPACITANCE, "sample {k}: MPC");
            assert!(out_a.mpc.is_some(), "sample {k}");
        }
        assert_eq!(b.mhe_settings().pp, id_pp, "sample {k}");
        m = sim.advance(&out_a.u, &env).unwrap();
    }
    // The heavier weight is used: the estimates part once the MPC runs.
    assert_ne!(a.params(), b.params());

    // A control-phase weight that cannot work is refused up front, naming the field.
    let bad = AdaptiveSettings {
        control_pp: Some(GroupValues {
            capacitance: -1.0,
            ..id_pp
        }),
        ..AdaptiveSettings::default()
    };
    let e = AdaptiveController::new(&building, bad, 1).err().unwrap();
    assert!(e.to_string().contains("control_pp: "), "{e}");
    let bad_share = AdaptiveSettings {
        control_pp_lead_share: 1.5,
        ..AdaptiveSettings::default()
    };
    let e = AdaptiveController::new(&building, bad_share, 1)
        .err()
        .unwrap();
    assert!(e.to_string().contains("control_pp_lead_share = 1.5"), "{e}");
}

#[test]
fn the_estimator_looks_further_back_over_the_last_share_of_identification() {
    let four_days = AdaptiveSettings {
        identification: Identification {
            samples: 4 * 288,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    };
    assert_eq!(four_days.late_horizon, Some(LATE_HORIZON_DEFAULT));
    assert_eq!(four_days.mhe_horizon_at(3 * 288 - 1), four_days.mhe.horizon);
    assert_eq!(four_days.mhe_horizon_at(3 * 288), LATE_HORIZON_DEFAULT);
    assert_eq!(four_days.mhe_horizon_at(4 * 288 - 1), LATE_HORIZON_DEFAULT);
    assert_eq!(four_days.mhe_horizon_at(4 * 288), four_days.mhe.horizon);

    // Four samples at M = 4, four at M = 6 (the window fills from 4 to 6 intervals), then
    // the MPC with M = 4 again: the window drops its two oldest samples at the hand-off.
    let (building, env, mut sim, t0) = office5_plant(6.0, SimulatorConfig::default());
    let horizon = 12;
    let settings = AdaptiveSettings {
        control_pp_lead_share: 0.5,
        late_horizon: Some(6),
        ..short_settings(MheSettings::learned(), 4, horizon, 8)
    };
    let one_window = AdaptiveSettings {
        late_horizon: None,
        ..settings.clone()
    };
    let mut a = AdaptiveController::new(&building, settings, 2).unwrap();
    let mut b: Option<AdaptiveController> = None;
    let mut c = AdaptiveController::new(&building, one_window, 2).unwrap();
    let samples = 11;
    let forecast = Forecast::new(&env, t0, 300.0, samples + horizon + 1);
    let state_file =
        std::env::temp_dir().join(format!("lbmpc-late-horizon-{}.json", std::process::id()));
    let mut m = sim.measure(&env).unwrap();
    for k in 0..samples {
        let view = forecast.view(k, horizon).unwrap();
        let f = view.learned_mpc_forecast();
        let sample = bms_sample(&m, &view);
        let out = a.step(&sample, &f).unwrap();
        let out_c = c.step(&sample, &f).unwrap();
        let (window, in_force) = match k {
            0..4 => (k, 4),
            4..8 => (k.min(6), 6),
            _ => (4, 4),
        };
        assert_eq!(out.estimate.window, window, "sample {k}");
        assert_eq!(a.mhe_settings().horizon, in_force, "sample {k}");
        assert_eq!(c.mhe_settings().horizon, 4, "sample {k}");
        assert_eq!(out.mpc.is_some(), k >= 8, "sample {k}");
        if k <= 4 {
            assert_eq!(out.estimate.params, out_c.estimate.params, "sample {k}");
        } else if k == 5 {
            assert_ne!(
                out.estimate.params, out_c.estimate.params,
                "the longer window is used"
            );
        }
        // Saved with the longer window just full (its next solve warm), the restored
        // controller goes on exactly.
        if let Some(b) = b.as_mut() {
            let out_b = b.step(&sample, &f).unwrap();
            assert_eq!(out_b.estimate.window, window, "sample {k}: restored");
            assert_eq!(out_b.estimate.params, out.estimate.params, "sample {k}");
            assert_eq!(out_b.u, out.u, "sample {k}");
        }
        if k == 6 {
            a.save(&state_file).unwrap();
            b = Some(AdaptiveController::load(&state_file).unwrap());
        }
        m = sim.advance(&out.u, &env).unwrap();
    }
    let _ = std::fs::remove_file(&state_file);

    let bad = AdaptiveSettings {
        late_horizon: Some(0),
        ..AdaptiveSettings::default()
    };
    let e = AdaptiveController::new(&building, bad, 1).err().unwrap();
    assert!(e.to_string().contains("late_horizon = 0"), "{e}");
}
