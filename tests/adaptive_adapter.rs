//! The experiment's LBMPC is an adapter around the adaptive controller: a closed loop on
//! office5 (embedded June weather, 3 h from 5 June 06:00: 12 multisine identification
//! samples, then the MPC) run through `LbmpcController`, and the same controller stepped
//! directly with the BMS samples of that run, give bit-identical setpoints and estimates.

use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, Identification};
use lbmpc::building::Building;
use lbmpc::experiment::{
    bms_sample, run_closed_loop, ControllerSetup, LbmpcController, LoopStart, SupervisoryController,
};
use lbmpc::identification::reference_params;
use lbmpc::mhe::MheSettings;
use lbmpc::model::{LearnedModel, ZoneForm};
use lbmpc::mpc::MpcSettings;
use lbmpc::plant::{PlantMeasurement, Simulator, SimulatorConfig};
use lbmpc::site::{Forecast, Site};
use lbmpc::weather::{Calendar, Weather};

const SAMPLES: usize = 36;
const IDENTIFICATION: usize = 12;
const HORIZON: usize = 24;

#[test]
fn the_experiment_adapter_and_the_controller_give_identical_setpoints() {
    let building = Building::office5();
    let env = Site::new(Weather::embedded_june_miami(), building.clone()).unwrap();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + 6.0 * 3600.0;
    let params = env.plant_params().clone();
    let mut sim = Simulator::new(
        params.clone(),
        SimulatorConfig {
            seed: 7,
            ..SimulatorConfig::default()
        },
        params.initial_state(23.5),
        t0,
    )
    .unwrap();
    let settings = AdaptiveSettings {
        mhe: MheSettings {
            horizon: 12,
            ..MheSettings::default()
        },
        identification: Identification {
            samples: IDENTIFICATION,
            ..Identification::default()
        },
        // The adapter's mechanics do not depend on the zone form; one node keeps it short.
        zone: ZoneForm::OneNode,
        ..AdaptiveSettings::default()
    };
    let model = LearnedModel::new(settings.model_spec(&building)).unwrap();
    let p0 = reference_params(&model, &building).unwrap();
    let handoff = AdaptiveController::from_parts(model, settings, p0, 1).unwrap();
    let mpc = MpcSettings {
        horizon: HORIZON,
        ..LbmpcController::default_settings()
    };
    let forecast = Forecast::new(&env, t0, 300.0, SAMPLES + HORIZON + 1);

    // Through the adapter, in the experiment's closed loop.
    let setup = ControllerSetup {
        env: &env,
        plant_params: &params,
        dt_s: 300.0,
        seed: 1,
        handoff: Some(&handoff),
        dump_instances: None,
    };
    let mut lbmpc = LbmpcController::new(&setup, mpc.clone()).unwrap();
    assert_eq!(lbmpc.horizon(), HORIZON);
    let start = LoopStart {
        measurement: sim.measure(&env).unwrap(),
        u_prev: lbmpc::controller::PaperRbcConfig::default().rest_input(building.zones.len()),
    };
    let mut seen: Vec<(PlantMeasurement, Vec<f64>, bool)> = Vec::new();
    run_closed_loop(
        &mut sim,
        &env,
        &forecast,
        &mut lbmpc,
        start,
        SAMPLES,
        &mut |s| {
            seen.push((
                s.record.measurement.clone(),
                s.decision.u.clone(),
                s.decision.mpc.is_some(),
            ));
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(seen.len(), SAMPLES);

    // Directly, on the same BMS samples and forecasts.
    let mut direct = handoff.with_mpc_settings(mpc).unwrap();
    let mut mpc_samples = 0;
    for (k, (m, u_adapter, adapter_ran_mpc)) in seen.iter().enumerate() {
        let view = forecast.view(k, HORIZON).unwrap();
        let sample = bms_sample(m, &view);
        let out = direct.step(&sample, &view.learned_mpc_forecast()).unwrap();
        assert_eq!(&out.u, u_adapter, "sample {k}: setpoints differ");
        assert_eq!(out.mpc.is_some(), *adapter_ran_mpc, "sample {k}");
        assert_eq!(out.identifying, k < IDENTIFICATION, "sample {k}");
        if out.mpc.is_some() {
            mpc_samples += 1;
        }
    }
    assert_eq!(mpc_samples, SAMPLES - IDENTIFICATION);
    // The trust region of a multisine identification: its clipping range, within the MPC's
    // own bounds.
    let s = direct.mpc_settings();
    assert_eq!(s.t_cs_bounds_c, (11.0, 30.0));
    assert_eq!(s.t_zs_bounds_c, (14.0, 26.0));
    let setpoints_in_region = seen[IDENTIFICATION..].iter().all(|(_, u, _)| {
        (11.0..=30.0).contains(&u[0]) && u[1..].iter().all(|v| (14.0..=26.0).contains(v))
    });
    assert!(
        setpoints_in_region,
        "the MPC's setpoints stay in the trust region"
    );
}
