//! Random processes of the simulator: measurement noise σ_v, the AR(1) Q_other process,
//! and reproducibility of forked runs.

mod plant_support;

use lbmpc::plant::{Simulator, SimulatorConfig};
use plant_support::{constant, office5};

fn std_dev(v: &[f64]) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[test]
fn measurement_noise_has_the_configured_std() {
    let p = office5();
    let d = constant(&p, 28.0, &[100.0; 5], 10.0);
    let dist = |_t: f64| d.clone();
    let mut sim = Simulator::new(
        p.clone(),
        SimulatorConfig::default(),
        p.initial_state(23.0),
        0.0,
    )
    .unwrap();
    let mut noise = Vec::new();
    for _ in 0..2000 {
        let m = sim
            .advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &dist)
            .unwrap();
        noise.push(m.measured.t_sc_c - m.exact.t_sc_c);
        for i in 0..5 {
            noise.push(m.measured.t_sh_c[i] - m.exact.t_sh_c[i]);
            noise.push(m.measured.t_a_c[i] - m.exact.t_a_c[i]);
        }
        assert_eq!(m.exact.t_a_c, m.state[..5].to_vec());
    }
    let s = std_dev(&noise);
    let mean = noise.iter().sum::<f64>() / noise.len() as f64;
    println!(
        "measurement noise: {} draws, std {s:.4} K, mean {mean:.2e} K",
        noise.len()
    );
    assert!((s - 0.2).abs() < 0.004, "std {s}");
    assert!(mean.abs() < 0.005, "mean {mean}");
}

#[test]
fn q_other_is_a_stationary_ar1_with_the_configured_std() {
    let p = office5();
    let d = constant(&p, 28.0, &[0.0; 5], 10.0);
    let dist = |_t: f64| d.clone();
    let cfg = SimulatorConfig {
        seed: 9,
        ..SimulatorConfig::default()
    };
    let mut sim = Simulator::new(p.clone(), cfg, p.initial_state(23.0), 0.0).unwrap();
    let n = 20_000;
    let mut per_m2: Vec<Vec<f64>> = (0..5).map(|_| Vec::with_capacity(n)).collect();
    for _ in 0..n {
        let m = sim
            .advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &dist)
            .unwrap();
        for (i, q) in per_m2.iter_mut().enumerate() {
            q.push(m.q_other_w[i] / p.floor_area_m2[i]);
        }
    }
    let pooled: Vec<f64> = per_m2.concat();
    let s = std_dev(&pooled);
    let mean = pooled.iter().sum::<f64>() / pooled.len() as f64;
    // Lag-1 autocorrelation should be e^{−300/3600}.
    let lag1: f64 = per_m2
        .iter()
        .map(|q| q.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (q.len() - 1) as f64)
        .sum::<f64>()
        / 5.0
        / (s * s);
    let a = (-300.0f64 / 3600.0).exp();
    println!("Q_other: std {s:.4} W/m² (target 1), mean {mean:.4}, lag-1 autocorrelation {lag1:.4} (target {a:.4})");
    // ~20000·5/(2τ/Δt) ≈ 4000 effective samples: about 1.1 % standard error on the std.
    assert!((s - 1.0).abs() < 0.05, "std {s}");
    assert!(mean.abs() < 0.05, "mean {mean}");
    assert!((lag1 - a).abs() < 0.01, "lag-1 {lag1}");
}

#[test]
fn forked_runs_see_the_same_disturbances_and_noise() {
    let p = office5();
    let d = constant(&p, 28.0, &[100.0; 5], 10.0);
    let dist = |_t: f64| d.clone();
    let cfg = SimulatorConfig {
        seed: 5,
        ..SimulatorConfig::default()
    };
    let mut a = Simulator::new(p.clone(), cfg.clone(), p.initial_state(23.0), 0.0).unwrap();
    for _ in 0..10 {
        a.advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &dist)
            .unwrap();
    }
    let mut b = a.clone();
    for _ in 0..50 {
        let ma = a
            .advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &dist)
            .unwrap();
        let mb = b
            .advance(&[16.0, 22.0, 22.0, 12.0, 12.0, 12.0], &dist)
            .unwrap();
        assert_eq!(ma.q_other_w, mb.q_other_w);
        let noise = |m: &lbmpc::plant::PlantMeasurement| {
            let mut v = vec![m.measured.t_sc_c - m.exact.t_sc_c];
            v.extend((0..5).map(|i| m.measured.t_a_c[i] - m.exact.t_a_c[i]));
            v
        };
        let (na, nb) = (noise(&ma), noise(&mb));
        assert!(
            na.iter().zip(&nb).all(|(x, y)| (x - y).abs() < 1e-9),
            "{na:?} vs {nb:?}"
        );
    }
    assert_ne!(
        a.state(),
        b.state(),
        "different inputs must give different states"
    );
    // Same seed from scratch reproduces; another seed does not.
    let run = |seed: u64| {
        let cfg = SimulatorConfig {
            seed,
            ..SimulatorConfig::default()
        };
        let mut s = Simulator::new(p.clone(), cfg, p.initial_state(23.0), 0.0).unwrap();
        (0..5)
            .map(|_| {
                s.advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &dist)
                    .unwrap()
                    .measured
                    .t_a_c
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
}

#[test]
fn bad_calls_are_errors_not_panics() {
    use lbmpc::plant::{PlantDisturbance, SimError};
    let p = office5();
    let d = constant(&p, 28.0, &[0.0; 5], 10.0);
    let x0 = p.initial_state(23.0);
    let bad_step = SimulatorConfig {
        rk4_step_s: 17.0,
        ..SimulatorConfig::default()
    };
    assert!(matches!(
        Simulator::new(p.clone(), bad_step, x0.clone(), 0.0),
        Err(SimError::Config {
            field: "rk4_step_s",
            ..
        })
    ));
    assert!(matches!(
        Simulator::new(p.clone(), SimulatorConfig::default(), x0[..5].to_vec(), 0.0),
        Err(SimError::Length {
            what: "x0",
            expected: 22,
            got: 5
        })
    ));
    let mut sim = Simulator::new(p.clone(), SimulatorConfig::default(), x0, 0.0).unwrap();
    let dist = |_t: f64| d.clone();
    assert!(matches!(
        sim.advance(&[13.0; 3], &dist),
        Err(SimError::Length { what: "u", .. })
    ));
    assert!(matches!(
        sim.advance(&[f64::NAN, 12.0, 12.0, 12.0, 12.0, 12.0], &dist),
        Err(SimError::NonFinite {
            what: "u",
            index: 0,
            ..
        })
    ));
    let short = |_t: f64| PlantDisturbance {
        q_occ_w: vec![0.0; 4],
        ..d.clone()
    };
    assert!(matches!(
        sim.advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &short),
        Err(SimError::Length {
            what: "q_occ_w",
            ..
        })
    ));
    let before = sim.state().to_vec();
    let nan_late = |t: f64| PlantDisturbance {
        t_amb_c: if t > 100.0 { f64::NAN } else { 28.0 },
        ..d.clone()
    };
    assert!(matches!(
        sim.advance(&[13.0, 12.0, 12.0, 12.0, 12.0, 12.0], &nan_late),
        Err(SimError::NonFinite {
            what: "disturbance",
            ..
        })
    ));
    assert_eq!(
        sim.state(),
        &before[..],
        "a failed sample leaves the state untouched"
    );
    assert_eq!(sim.samples(), 0);
    assert!(sim.set_rk4_step_s(0.0).is_err());
}
