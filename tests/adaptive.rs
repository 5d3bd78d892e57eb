//! The embeddable adaptive controller on the plant: it runs from BMS data and a forecast
//! alone, and one saved and restored mid-run continues with exactly the same outputs as
//! the uninterrupted one.

use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, Identification};
use lbmpc::building::Building;
use lbmpc::experiment::{bms_sample, learned_forecast, Environment, Forecast};
use lbmpc::mhe::MheSettings;
use lbmpc::mpc::MpcSettings;
use lbmpc::plant::{Simulator, SimulatorConfig};
use lbmpc::weather::{Calendar, Weather};

#[test]
fn a_restored_controller_continues_exactly_like_the_uninterrupted_one() {
    let building = Building::office5();
    let env = Environment::new(Weather::embedded_june_miami(), building.clone()).unwrap();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + 6.0 * 3600.0;
    let params = env.plant_params().clone();
    let mut sim = Simulator::new(
        params.clone(),
        SimulatorConfig {
            seed: 4,
            ..SimulatorConfig::default()
        },
        params.initial_state(23.5),
        t0,
    )
    .unwrap();
    let horizon = 12;
    let settings = AdaptiveSettings {
        mhe: MheSettings {
            horizon: 6,
            ..MheSettings::default()
        },
        mpc: MpcSettings::default().horizon(horizon),
        identification: Identification {
            samples: 6,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    };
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
        let f = learned_forecast(&view);
        let sample = bms_sample(&m, &view);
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
