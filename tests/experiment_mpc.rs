//! The MPCs in the experiment over one day: EXMPC against the RBC from the same plant state
//! (DESIGN.md §8, §10), and the problem instances a run writes.

use std::path::PathBuf;

use lbmpc::experiment::{run_experiment, ExperimentConfig, ExperimentHooks, InstanceDump};
use lbmpc::mpc::MpcInstance;
use lbmpc::nlp::DerivativeTestOrder;

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn exmpc_uses_less_energy_than_the_rbc_over_a_day_with_no_more_discomfort() {
    let out = out_dir("exmpc-day");
    let cfg = ExperimentConfig {
        controllers: vec!["rbc".into(), "exmpc".into()],
        id_days: 0,
        control_days: 1,
        out_dir: out.clone(),
        dump_instances: Some(InstanceDump {
            dir: out.join("instances"),
            every: 96,
        }),
        ..ExperimentConfig::default()
    };
    let s = run_experiment(&cfg, &mut ExperimentHooks::default()).unwrap();
    let (rbc, ex) = (&s.controllers["rbc"], &s.controllers["exmpc"]);
    println!(
        "rbc {:.1} kWh tdis {:.3}; exmpc {:.1} kWh tdis {:.3}, max violation {:.3} K, fallbacks {}",
        rbc.total_kwh,
        rbc.tdis_kh_per_zone,
        ex.total_kwh,
        ex.tdis_kh_per_zone,
        ex.max_violation_k,
        ex.fallbacks
    );
    assert!(ex.total_kwh < rbc.total_kwh);
    assert!(ex.tdis_kh_per_zone <= rbc.tdis_kh_per_zone);
    assert!(
        ex.max_violation_k < 0.2,
        "EXMPC keeps comfort: {}",
        ex.max_violation_k
    );
    assert_eq!(ex.samples, 288);
    let solve = ex.solve_ms.as_ref().expect("EXMPC reports solve times");
    assert!(solve.mpc.is_some() && solve.mhe.is_none());

    // The run wrote instances every 96 samples; each solves again to its recorded objective.
    let mut files: Vec<_> = std::fs::read_dir(out.join("instances"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3, "{files:?}");
    let inst = MpcInstance::read(&files[1]).unwrap();
    let recorded = inst.solution.clone().expect("written after the solve");
    let again = inst.solve(true).unwrap();
    let rel = (again.objective - recorded.objective).abs() / recorded.objective.abs();
    assert!(
        rel < 1e-6,
        "replay {} vs recorded {}",
        again.objective,
        recorded.objective
    );

    // Ipopt's derivative checker on the dumped EXMPC instance, cut to a horizon of 12 for
    // the first order and 2 for the second (Ipopt 3.11's tests grow quadratically: minutes
    // at the full 6048 variables; our FD checker covers the full size in the model tests).
    for (horizon, order) in [
        (12, DerivativeTestOrder::FirstOrder),
        (2, DerivativeTestOrder::SecondOrder),
    ] {
        let r = inst.ipopt_derivative_check(horizon, order).unwrap();
        assert_eq!(r.errors, 0, "{order:?}: {:#?}", r.flagged);
    }
    let _ = std::fs::remove_dir_all(&out);
}
