//! The pre-control hook: an identification phase replaces the RBC when id_days > 0, its
//! report lands under `identification` and its hand-off reaches the controllers.

use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, Identification};
use lbmpc::controller::RbcKind;
use lbmpc::experiment::{
    run_experiment, ControllerRegistry, ControllerSetup, ExperimentConfig, ExperimentError,
    ExperimentHooks, PreControl, PreControlOutcome, PreControlSpan, Progress, RbcController,
    SupervisoryController, SUMMARY_FILE,
};
use lbmpc::plant::Simulator;
use lbmpc::site::Site;

/// Holds fixed setpoints over the phase and reports how many samples it ran.
struct HoldSetpoints {
    samples_short: usize,
}

impl PreControl for HoldSetpoints {
    fn name(&self) -> &str {
        "hold-id"
    }
    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        assert_eq!(sim.time_s(), span.t_start_s);
        let n = env.n_zones();
        let mut u = vec![14.0; n + 1];
        u[0] = 16.0;
        progress.start(
            self.name(),
            span.n_samples as u64,
            span.samples_per_day as u64,
        );
        let mut last = None;
        for _ in 0..span.n_samples - self.samples_short {
            last = Some(
                sim.advance(&u, env)
                    .map_err(|e| ExperimentError::PreControl {
                        phase: self.name().into(),
                        source: Box::new(e),
                    })?,
            );
            progress.advance(1);
        }
        progress.finish(true);
        Ok(PreControlOutcome {
            last_measurement: last.expect("at least one sample"),
            u_last: u,
            identification: Some(serde_json::json!({ "convergence_step": 42 })),
            trace: Vec::new(),
            handoff: Some(
                AdaptiveController::new(
                    env.building(),
                    AdaptiveSettings {
                        identification: Identification {
                            samples: span.n_samples,
                            ..Identification::default()
                        },
                        ..AdaptiveSettings::default()
                    },
                    span.seed,
                )
                .unwrap(),
            ),
        })
    }
}

#[test]
fn an_identification_phase_replaces_the_rbc_and_hands_on_its_result() {
    let out_dir = std::env::temp_dir().join(format!("lbmpc-precontrol-{}", std::process::id()));
    let mut registry = ControllerRegistry::with_baselines();
    registry.register(
        "needs-handoff",
        Box::new(|s: &ControllerSetup<'_>| {
            let handed = s
                .handoff
                .ok_or_else(|| lbmpc::experiment::ControllerError::Other("no hand-off".into()))?;
            assert_eq!(handed.settings().identification.samples, 288);
            Ok(
                Box::new(RbcController::new(RbcKind::Reset, s.env.n_zones()))
                    as Box<dyn SupervisoryController>,
            )
        }),
    );
    let cfg = ExperimentConfig {
        controllers: vec!["needs-handoff".into(), "rbc".into()],
        id_days: 1,
        control_days: 1,
        out_dir: out_dir.clone(),
        ..ExperimentConfig::default()
    };
    let mut hooks = ExperimentHooks {
        registry,
        identification: Some(Box::new(HoldSetpoints { samples_short: 0 })),
        ..ExperimentHooks::default()
    };
    let summary = run_experiment(&cfg, &mut hooks).unwrap();
    assert!(summary.errors.is_empty(), "{:?}", summary.errors);
    assert_eq!(summary.scenario.pre_control, "hold-id");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join(SUMMARY_FILE)).unwrap())
            .unwrap();
    assert_eq!(v["identification"]["convergence_step"], 42);
    assert!(
        v["controllers"]["needs-handoff"]["total_kwh"]
            .as_f64()
            .unwrap()
            > 0.0
    );

    // With id_days = 0 the hook is not used: the RBC warms the plant up.
    let cfg0 = ExperimentConfig {
        id_days: 0,
        controllers: vec!["rbc".into()],
        ..cfg.clone()
    };
    let s0 = run_experiment(&cfg0, &mut hooks).unwrap();
    assert_eq!(s0.scenario.pre_control, "rbc-warmup");
    assert!(s0.identification.is_none());

    // A phase that stops short of the control start is an error naming it.
    hooks.identification = Some(Box::new(HoldSetpoints { samples_short: 1 }));
    let e = run_experiment(&cfg, &mut hooks).unwrap_err().to_string();
    assert!(
        e.contains("hold-id") && e.contains("287 samples, expected 288"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&out_dir);
}

/// The MHE identification phase with and without its estimates, from the same plant over
/// 2 h from 5 June 06:00: the plant leaves it in the same state, bit for bit.
#[test]
fn the_identification_phase_without_estimates_drives_the_plant_identically() {
    use lbmpc::building::Building;
    use lbmpc::experiment::{MheIdentification, Silent};
    use lbmpc::mhe::MheSettings;
    use lbmpc::plant::SimulatorConfig;
    use lbmpc::weather::{Calendar, Weather};

    let env = Site::new(Weather::embedded_june_miami(), Building::office5()).unwrap();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap() + 6.0 * 3600.0;
    let run = |drive_only: bool| {
        let params = env.plant_params().clone();
        let mut sim = Simulator::new(
            params.clone(),
            SimulatorConfig {
                seed: 3,
                ..SimulatorConfig::default()
            },
            params.initial_state(24.0),
            t0,
        )
        .unwrap();
        let span = PreControlSpan {
            t_start_s: t0,
            n_samples: 24,
            dt_s: 300.0,
            samples_per_day: 288,
            seed: 5,
            drive_only,
        };
        let mut phase = MheIdentification {
            settings: MheSettings {
                horizon: 6,
                ..MheSettings::default()
            },
            ..MheIdentification::default()
        };
        let out = phase.run(&mut sim, &env, &span, &mut Silent).unwrap();
        (out, sim.state().to_vec(), sim.samples())
    };
    let (full, x_full, k_full) = run(false);
    let (driven, x_driven, k_driven) = run(true);
    assert_eq!(k_full, 24);
    assert_eq!(k_driven, 24);
    assert_eq!(x_full, x_driven, "plant state at the end of the phase");
    assert_eq!(full.last_measurement, driven.last_measurement);
    assert_eq!(full.u_last, driven.u_last);
    // The full phase identified; the driven one says it did not.
    assert!(full.identification.is_some() && full.handoff.is_some());
    assert_eq!(full.trace.len(), 24);
    assert!(driven.identification.is_none() && driven.handoff.is_none());
    assert!(driven.trace.is_empty());
}

/// Records whether the runner let it skip its estimates.
struct RecordDriveOnly(std::sync::Arc<std::sync::Mutex<Vec<bool>>>);

impl PreControl for RecordDriveOnly {
    fn name(&self) -> &str {
        "record"
    }
    fn run(
        &mut self,
        sim: &mut Simulator,
        env: &Site,
        span: &PreControlSpan,
        progress: &mut dyn Progress,
    ) -> Result<PreControlOutcome, ExperimentError> {
        self.0.lock().unwrap().push(span.drive_only);
        HoldSetpoints { samples_short: 0 }.run(sim, env, span, progress)
    }
}

#[test]
fn estimates_are_skipped_only_when_asked_and_no_controller_uses_the_handoff() {
    let out_dir =
        std::env::temp_dir().join(format!("lbmpc-precontrol-skip-{}", std::process::id()));
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut registry = ControllerRegistry::with_baselines();
    assert!(registry.uses_handoff("lbmpc") && !registry.uses_handoff("exmpc"));
    registry.register_using_handoff(
        "needs-handoff",
        Box::new(|s: &ControllerSetup<'_>| {
            Ok(
                Box::new(RbcController::new(RbcKind::Reset, s.env.n_zones()))
                    as Box<dyn SupervisoryController>,
            )
        }),
    );
    let mut hooks = ExperimentHooks {
        registry,
        identification: Some(Box::new(RecordDriveOnly(seen.clone()))),
        ..ExperimentHooks::default()
    };
    let base = ExperimentConfig {
        id_days: 1,
        control_days: 1,
        out_dir: out_dir.clone(),
        ..ExperimentConfig::default()
    };
    for (controllers, skip) in [
        (vec!["rbc"], false),
        (vec!["rbc"], true),
        (vec!["rbc", "needs-handoff"], true),
    ] {
        let cfg = ExperimentConfig {
            controllers: controllers.iter().map(|c| c.to_string()).collect(),
            skip_unused_estimates: skip,
            ..base.clone()
        };
        run_experiment(&cfg, &mut hooks).unwrap();
    }
    assert_eq!(*seen.lock().unwrap(), vec![false, true, false]);
    let _ = std::fs::remove_dir_all(&out_dir);
}
