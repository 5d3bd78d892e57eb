//! Fault injection in closed loop (issue 9): one control day of LBMPC with the MHE running
//! (started from the reference parameters after an RBC warm-up, so no identification day
//! is paid for), fault-free and with every fault kind at a high rate, in two groups
//! (sensor faults; forecast, valve and solver faults). Each run completes, counts every
//! fault kind it injects, and keeps the worst comfort violation within 1 K of the
//! fault-free run's. Sized for CI: MHE window M = 12 and MPC horizon N = 24 instead of 24
//! and 48 (the loop and the defences are the same).

use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings};
use lbmpc::building::Building;
use lbmpc::controller::RbcKind;
use lbmpc::experiment::{
    run_experiment, ControllerRegistry, ControllerSetup, ExperimentConfig, ExperimentError,
    ExperimentHooks, FaultConfig, LbmpcController, PreControl, PreControlOutcome, PreControlSpan,
    Progress, RbcPreControl, Summary, SupervisoryController,
};
use lbmpc::identification::reference_params;
use lbmpc::mhe::{MheDefences, MheSettings};
use lbmpc::model::{LearnedModel, ZoneForm};
use lbmpc::mpc::MpcSettings;
use lbmpc::plant::Simulator;
use lbmpc::site::Site;

/// An RBC warm-up that hands LBMPC an adaptive controller starting from the reference
/// parameters (no identification samples), taking over from the RBC's last input.
struct ReferenceHandoff;

impl PreControl for ReferenceHandoff {
    fn name(&self) -> &str {
        "rbc-reference-handoff"
    }
    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        let mut outcome =
            RbcPreControl::new(RbcKind::Paper, "rbc").run(sim, env, span, progress)?;
        let building: &Building = env.building();
        let mhe = MheSettings {
            horizon: 12,
            defences: MheDefences::recommended(),
            ..MheSettings::default()
        };
        let settings = AdaptiveSettings {
            mhe,
            // The model above: the defences' mechanics do not depend on the zone form.
            zone: ZoneForm::OneNode,
            ..AdaptiveSettings::default()
        };
        let model = LearnedModel::new(settings.model_spec(building)).unwrap();
        let p0 = reference_params(&model, building).unwrap();
        let ctl = AdaptiveController::from_parts(model, settings, p0, span.seed)
            .and_then(|c| c.with_input_in_force(outcome.u_last.clone()))
            .unwrap();
        outcome.handoff = Some(ctl);
        Ok(outcome)
    }
}

fn run(name: &str, faults: FaultConfig) -> Summary {
    let out = std::env::temp_dir().join(format!("lbmpc-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut registry = ControllerRegistry::with_baselines();
    registry.register(
        "lbmpc",
        Box::new(|s: &ControllerSetup<'_>| {
            Ok(Box::new(LbmpcController::new(
                s,
                MpcSettings {
                    horizon: 24,
                    ..MpcSettings::default()
                },
            )?) as Box<dyn SupervisoryController>)
        }),
    );
    let cfg = ExperimentConfig {
        controllers: vec!["lbmpc".into()],
        id_days: 1,
        control_days: 1,
        out_dir: out.clone(),
        faults,
        ..ExperimentConfig::default()
    };
    let mut hooks = ExperimentHooks {
        registry,
        identification: Some(Box::new(ReferenceHandoff)),
        ..ExperimentHooks::default()
    };
    let s = run_experiment(&cfg, &mut hooks).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    assert!(s.errors.is_empty(), "{name}: {:?}", s.errors);
    let c = &s.controllers["lbmpc"];
    let f = &s.faults["lbmpc"];
    println!(
        "{name}: {:.1} kWh, tdis {:.3} Kh, max {:.3} K, fallbacks {}\n  injected {:?}\n  defences {:?}",
        c.total_kwh, c.tdis_kh_per_zone, c.max_violation_k, c.fallbacks, f.injected, f.defences
    );
    assert_eq!(c.samples, 288, "{name}: the loop completes");
    s
}

#[test]
fn lbmpc_survives_each_fault_kind_for_a_day_within_1k_of_the_fault_free_comfort() {
    let base = run("none", FaultConfig::default());
    let base_max = base.controllers["lbmpc"].max_violation_k;
    assert_eq!(
        base.faults["lbmpc"].injected,
        Default::default(),
        "nothing injected"
    );

    let sensors = run(
        "sensors",
        FaultConfig {
            dropout_rate: 0.1,
            stuck_rate: 0.05,
            stuck_samples: 24,
            spike_rate: 0.05,
            spike_k: 5.0,
            ..FaultConfig::default()
        },
    );
    let f = &sensors.faults["lbmpc"];
    let d = f.defences.as_ref().expect("LBMPC reports its defences");
    assert!(f.injected.dropouts > 200, "{:?}", f.injected);
    assert!(f.injected.stuck_episodes >= 5 && f.injected.stuck_readings > 100);
    assert!(f.injected.spikes > 100);
    assert!(d.stuck_detections > 0, "{d:?}");
    assert!(d.gated_residuals > 0, "{d:?}");
    assert!(
        sensors.controllers["lbmpc"].max_violation_k <= base_max + 1.0,
        "sensor faults: {} K vs fault-free {base_max} K",
        sensors.controllers["lbmpc"].max_violation_k
    );

    let other = run(
        "forecast-valve-solver",
        FaultConfig {
            forecast_t_amb_bias_k: 2.0,
            forecast_t_amb_noise_k: 1.0,
            forecast_gains_error: 0.3,
            valve_stuck_rate: 0.02,
            valve_stuck_samples: 72,
            solver_failure_rate: 0.2,
            ..FaultConfig::default()
        },
    );
    let f = &other.faults["lbmpc"];
    let d = f.defences.as_ref().expect("LBMPC reports its defences");
    assert_eq!(f.injected.forecast_errors, 288);
    assert!(f.injected.valve_stuck_episodes >= 2 && f.injected.valve_stuck_samples > 100);
    assert!(f.injected.forced_mhe_failures > 30 && f.injected.forced_mpc_failures > 30);
    assert!(d.failed_solves >= f.injected.forced_mhe_failures, "{d:?}");
    assert!(other.controllers["lbmpc"].fallbacks >= f.injected.forced_mpc_failures / 2);
    assert!(
        other.controllers["lbmpc"].max_violation_k <= base_max + 1.0,
        "forecast/valve/solver faults: {} K vs fault-free {base_max} K",
        other.controllers["lbmpc"].max_violation_k
    );
}
