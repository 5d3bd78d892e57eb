//! The pre-control hook: an identification phase replaces the RBC when id_days > 0, its
//! report lands under `identification` and its hand-off reaches the controllers.

use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, Identification};
use lbmpc::controller::RbcKind;
use lbmpc::experiment::{
    run_experiment, ControllerRegistry, ControllerSetup, Environment, ExperimentConfig,
    ExperimentError, ExperimentHooks, PreControl, PreControlOutcome, PreControlSpan, Progress,
    RbcController, SupervisoryController, SUMMARY_FILE,
};
use lbmpc::plant::Simulator;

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
        env: &Environment,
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
