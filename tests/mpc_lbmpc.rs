//! LBMPC's economic MPC on the learned model with exact-enough parameters (the reference
//! parameters built from the building's physics), the state taken from the BMS
//! measurements: one day in closed loop against the RBC, and Ipopt's derivative checker on a
//! dumped instance.

use std::path::PathBuf;
use std::sync::Arc;

use lbmpc::building::Building;
use lbmpc::controller::RbcKind;
use lbmpc::experiment::{
    run_experiment, ControllerError, ControllerRegistry, ControllerSetup, Decision,
    ExperimentConfig, ExperimentHooks, RbcController, SampleContext, SolveReport,
    SupervisoryController,
};
use lbmpc::identification::reference_params;
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{
    EconomicMpc, InputSource, ModelKind, MpcInput, MpcInstance, MpcSettings, NodeStates,
};
use lbmpc::nlp::{DerivativeTestOrder, Nlp, StartPoint};
use lbmpc::transcription::Src;

/// The learned-model MPC with fixed reference parameters and measured states.
struct ReferenceLbmpc {
    model: LearnedModel,
    params: Vec<f64>,
    mpc: EconomicMpc,
    rbc: RbcController,
    dump: Option<(PathBuf, usize)>,
}

impl ReferenceLbmpc {
    fn new(building: &Building, dump: Option<(PathBuf, usize)>) -> Self {
        let model =
            LearnedModel::new(LearnedModelSpec::from_building(building, MapForm::Bounded)).unwrap();
        let params = reference_params(&model, building).unwrap();
        let settings = MpcSettings {
            t_cs_bounds_c: (11.0, 24.0),
            t_zs_bounds_c: (14.0, 26.0),
            ..MpcSettings::default()
        };
        let mpc = EconomicMpc::new(Arc::new(model.clone()), settings).unwrap();
        Self {
            rbc: RbcController::new(RbcKind::Paper, building.zones.len()),
            model,
            params,
            mpc,
            dump,
        }
    }
}

impl SupervisoryController for ReferenceLbmpc {
    fn name(&self) -> &str {
        "lbmpc-reference"
    }
    fn horizon(&self) -> usize {
        48
    }
    fn decide(&mut self, ctx: &SampleContext<'_>) -> Result<Decision, ControllerError> {
        let m = &ctx.measurement.measured;
        let mut xd = vec![m.t_sc_c];
        xd.extend_from_slice(&m.t_sh_c);
        let f = ctx.forecast.learned_mpc_forecast();
        let input = MpcInput {
            xc: &m.t_a_c,
            xd: &xd,
            params: &self.params,
            u_prev: ctx.u_prev,
            forecast: &f,
        };
        let step = self.mpc.step(&input).unwrap();
        if let Some((dir, k)) = &self.dump {
            if ctx.k == *k {
                let inst = MpcInstance::new(
                    &Building::office5(),
                    ModelKind::Learned {
                        spec: self.model.spec().clone(),
                    },
                    self.mpc.settings(),
                    ctx.t_s,
                    &input,
                    None,
                    Some(&step),
                );
                inst.write(dir.join("lbmpc.json")).unwrap();
            }
        }
        let stats = SolveReport {
            wall_ms: step.wall_time.as_secs_f64() * 1e3,
            iterations: step.iterations,
            status: format!("{:?}", step.status),
            warm: step.warm,
        };
        let (u, fallback) = match (step.u, step.source) {
            (Some(u), InputSource::Optimal) => (u, None),
            (Some(u), _) => (u, Some("shifted plan".to_string())),
            (None, _) => (self.rbc.decide(ctx)?.u, Some("rbc".to_string())),
        };
        Ok(Decision {
            u,
            mpc: Some(stats),
            mhe: None,
            fallback,
        })
    }
}

#[test]
fn lbmpc_with_reference_parameters_beats_the_rbc_over_a_day_and_its_instance_checks() {
    let out = std::env::temp_dir().join(format!("lbmpc-lbmpc-ref-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let dump = Some((out.clone(), 100));
    let mut registry = ControllerRegistry::with_baselines();
    registry.register(
        "lbmpc-reference",
        Box::new(move |s: &ControllerSetup<'_>| {
            Ok(
                Box::new(ReferenceLbmpc::new(s.env.building(), dump.clone()))
                    as Box<dyn SupervisoryController>,
            )
        }),
    );
    let cfg = ExperimentConfig {
        controllers: vec!["rbc".into(), "lbmpc-reference".into()],
        id_days: 0,
        control_days: 1,
        out_dir: out.clone(),
        ..ExperimentConfig::default()
    };
    let mut hooks = ExperimentHooks {
        registry,
        ..ExperimentHooks::default()
    };
    let s = run_experiment(&cfg, &mut hooks).unwrap();
    let (rbc, lb) = (&s.controllers["rbc"], &s.controllers["lbmpc-reference"]);
    println!(
        "rbc {:.1} kWh tdis {:.3}; lbmpc-reference {:.1} kWh tdis {:.3} max {:.3} K, fallbacks {}, MPC median {:.0} ms",
        rbc.total_kwh,
        rbc.tdis_kh_per_zone,
        lb.total_kwh,
        lb.tdis_kh_per_zone,
        lb.max_violation_k,
        lb.fallbacks,
        lb.solve_ms.as_ref().unwrap().mpc.as_ref().unwrap().median
    );
    assert!(lb.total_kwh < rbc.total_kwh);
    assert!(lb.tdis_kh_per_zone <= rbc.tdis_kh_per_zone);

    // Ipopt's derivative checker on the dumped instance: first order at full size, second
    // order cut to a horizon of 2 (it is quadratic in the size).
    let inst = MpcInstance::read(out.join("lbmpc.json")).unwrap();
    for (horizon, order) in [
        (48, DerivativeTestOrder::FirstOrder),
        (2, DerivativeTestOrder::SecondOrder),
    ] {
        let r = inst.ipopt_derivative_check(horizon, order).unwrap();
        assert_eq!(r.errors, 0, "{order:?}: {:#?}", r.flagged);
    }

    // The learned model's T_sc and T_sh,i limits are bounds on those states, and
    // T_sc ≤ T_sh,i is left to the bounded form's construction: per node only the
    // collocation (4·5), discrete (6), comfort (2·5) and T_mix rows remain (the nodes are
    // merged into the last collocation points with this crate's LDLᵀ: no continuity rows;
    // 5 more per node with separate nodes), and a solve from the cold guess still meets
    // every one of those limits.
    let mut mpc = inst.build_mpc().unwrap();
    mpc.load_with_cold_guess(&inst.mpc_input()).unwrap();
    let continuity = if inst.settings.node_states == NodeStates::Merged {
        0
    } else {
        5
    };
    let nlp = &mut mpc.problem_mut().nlp;
    assert_eq!(nlp.n_rows(), 48 * (20 + continuity + 6 + 10 + 1));
    let sol = lbmpc::nlp::solve(
        nlp,
        &inst.settings.ipopt,
        &StartPoint::Cold,
        Default::default(),
    )
    .unwrap();
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let b = nlp.bounds();
    let mut occupied_limit = false;
    for l in 1..=48 {
        let Src::Var(sc) = nlp.layout().xd_node(l)[0] else {
            panic!("T_sc at node {l} is not a variable")
        };
        let t_sc = sol.x[sc];
        assert!(b.x_lower[sc] == inst.settings.t_sc_min_c && b.x_upper[sc] <= 30.0);
        assert!(
            t_sc >= b.x_lower[sc] - 1e-6 && t_sc <= b.x_upper[sc] + 1e-6,
            "{l}"
        );
        occupied_limit |= b.x_upper[sc] == 20.0;
        for &src in &nlp.layout().xd_node(l)[1..] {
            let t_sh = nlp.value(src, &sol.x);
            assert!(
                t_sh >= t_sc && t_sh <= inst.settings.t_sh_max_c + 1e-6,
                "{l}: {t_sh}"
            );
        }
    }
    assert!(
        occupied_limit,
        "the horizon reaches occupied hours (T_sc^u = 20 °C)"
    );
    let _ = std::fs::remove_dir_all(&out);
}
