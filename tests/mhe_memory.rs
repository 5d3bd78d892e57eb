//! The MHE's memory of cooling transitions (docs/design.md §7.5): the term's derivatives,
//! what a transition is, how the bins fill, and that remembering the day keeps a coil-off
//! night from moving the cooling map's strong end.

mod mhe_support;

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::identification::reference_params;
use lbmpc::mhe::{
    MemoryState, MheSettings, MovingHorizonEstimator, ScaledNet, Transition, TransitionMemory,
    COOLING_NET_SCALE_K,
};
use lbmpc::model::check::check_smooth_map;
use lbmpc::model::mlp::Mlp;
use lbmpc::model::MapForm;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 5;

#[test]
fn the_scaled_network_term_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for hidden in [3, 5] {
        let mlp = Mlp::new(3, hidden).expect("valid");
        let map = ScaledNet::new(mlp, 10.0, 12);
        for _ in 0..10 {
            let mut z: Vec<f64> = (0..3).map(|_| rng.random_range(11.0..30.0)).collect();
            z.extend((0..mlp.n_params()).map(|_| rng.random_range(-1.5..1.5)));
            let c = vec![0.0; 12];
            let r = check_smooth_map(&map, &z, &c, &[rng.random_range(-2.0..2.0)]);
            assert!(r.jacobian.ok(1e-6), "H={hidden}: {:?}", r.jacobian);
            assert!(r.hessian.ok(1e-4), "H={hidden}: {:?}", r.hessian);
        }
    }
}

#[test]
fn a_transition_is_what_the_cooling_map_had_to_do_and_bins_keep_the_newest() {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let y = |t_z: f64, t_sc: f64| {
        let mut y = vec![t_z; N];
        y.push(t_sc);
        y.extend([t_sc; N]);
        y
    };
    let d = vec![30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut u = vec![14.0];
    u.extend([15.0; N]);
    let t =
        Transition::from_samples(&model, &y(24.0, 20.0), &d, &u, &y(24.0, 18.5)).expect("complete");
    let t_mix = model.t_mix_c(&[24.0; N], 30.0);
    assert_eq!(t.inputs_c, [t_mix, 20.0, 14.0]);
    assert!(
        (t.target_k - (-1.5)).abs() < 1e-12,
        "bounded: T_sc,k+1 − T_sc,k"
    );
    let paper = mhe_support::office5_model(MapForm::Paper);
    let t =
        Transition::from_samples(&paper, &y(24.0, 20.0), &d, &u, &y(24.0, 18.5)).expect("complete");
    assert!((t.target_k - (-1.5)).abs() < 1e-12, "paper: T_sc,k+1 − 20");
    let mut gap = y(24.0, 18.5);
    gap[N] = f64::NAN;
    assert!(Transition::from_samples(&model, &y(24.0, 20.0), &d, &u, &gap).is_none());

    let settings = TransitionMemory::with_weight(12.5);
    assert_eq!(settings.slots(), 38);
    let mut memory = MemoryState::default();
    let at = |t_cs: f64, target_k: f64| Transition {
        inputs_c: [25.0, 20.0, t_cs],
        target_k,
    };
    for (k, t_cs) in [14.2, 14.7, 14.9, 30.0, 45.0, 3.0].into_iter().enumerate() {
        memory.remember(&settings, at(t_cs, k as f64));
    }
    assert_eq!(
        memory.len(),
        5,
        "the third 14 °C transition replaced the first"
    );
    // Bin 3 (14-15 °C) holds the second and third; 30 °C and 45 °C share the last bin;
    // 3 °C goes to the first.
    assert_eq!(memory.slot(6).map(|t| t.target_k), Some(2.0));
    assert_eq!(memory.slot(7).map(|t| t.target_k), Some(1.0));
    assert_eq!(memory.slot(36).map(|t| t.target_k), Some(3.0));
    assert_eq!(memory.slot(37).map(|t| t.target_k), Some(4.0));
    assert_eq!(memory.slot(0).map(|t| t.target_k), Some(5.0));
    let off = TransitionMemory::off();
    let mut none = MemoryState::default();
    none.remember(&off, at(14.0, 0.0));
    assert!(none.is_empty());
    let bad = TransitionMemory {
        per_bin: 0,
        ..settings
    };
    let err = MheSettings {
        memory: bad,
        ..MheSettings::default()
    }
    .validate()
    .expect_err("refused")
    .to_string();
    assert!(err.contains("memory.per_bin"), "{err}");
}

#[test]
fn remembering_the_day_keeps_a_coil_off_night_from_moving_the_strong_cooling_map() {
    // The plant is the learned model itself with its reference parameters (σ 0.2 K): four
    // hours of the multisine, which fill the memory across the setpoints, then three hours
    // with the coil and reheat shut. The estimator starts from the plant's own parameters,
    // so whatever moves the cooling map is the noise and the uninformative night.
    let building = Building::office5();
    let model = mhe_support::office5_model(MapForm::Bounded);
    let p0 = reference_params(&model, &building).expect("reference");
    let mut plant = mhe_support::learned_plant(&model, 5);
    let excitation = Multisine::new(5, 11);
    let mut shut = vec![30.0];
    shut.extend([15.0; N]);
    let data = mhe_support::record_with(&mut plant, 84, |k, t| {
        if k < 48 {
            excitation.input(t)
        } else {
            shut.clone()
        }
    });
    // The strong-cooling transitions of the day, to judge the map on at the end.
    let strong: Vec<Transition> = data
        .windows(2)
        .take(47)
        .filter_map(|w| Transition::from_samples(&model, &w[0].0, &w[0].1, &w[0].2, &w[1].0))
        .filter(|t| t.inputs_c[2] < 16.0)
        .collect();
    assert!(strong.len() >= 5, "{} strong transitions", strong.len());

    let l = *model.layout();
    let net = *model.cooling_net();
    let cooling = l.cooling_net..l.reheat_nets;
    let drift = |memory: TransitionMemory| {
        let settings = MheSettings {
            horizon: 12,
            memory,
            ..MheSettings::default()
        };
        let mut mhe =
            MovingHorizonEstimator::new(model.clone(), settings, p0.clone()).expect("mhe");
        let mut u_prev: Option<Vec<f64>> = None;
        let mut p_dusk = p0.clone();
        let mut failed = 0;
        for (k, (y, d, u)) in data.iter().enumerate() {
            let est = mhe.step(y, d, u_prev.as_deref()).expect("step");
            if k > 0 && !est.accepted {
                failed += 1;
                println!("memory {}: solve {k}: {:?}", memory.is_on(), est.status);
            }
            u_prev = Some(u.clone());
            if k == 48 {
                p_dusk = mhe.params().to_vec();
            }
        }
        let remembered = mhe.memory().len();
        let (w0, w1) = (&p_dusk[cooling.clone()], &mhe.params()[cooling.clone()]);
        let worst = strong
            .iter()
            .map(|t| {
                COOLING_NET_SCALE_K
                    * (net.value(&t.inputs_c, w1) - net.value(&t.inputs_c, w0)).abs()
            })
            .fold(0.0, f64::max);
        // With the memory, the two windows that first see the shut coil run into Ipopt's
        // 300 iterations (creeping steps under a large inertia correction) and keep p̂;
        // every other solve converges. In the closed loop none failed (docs/results.md).
        assert!(failed <= 2, "{failed} failed solves");
        (worst, remembered)
    };
    let (free, none) = drift(TransitionMemory::off());
    let (kept, remembered) = drift(TransitionMemory::with_weight(12.5));
    println!(
        "night's largest change of 10·net on the day's strong-cooling transitions: \
         free {free:.3} K, with {remembered} remembered {kept:.3} K"
    );
    assert_eq!(none, 0);
    assert!(remembered >= 10, "{remembered} transitions remembered");
    assert!(free > 0.05, "the free night moves the map: {free:.3} K");
    assert!(
        kept < 0.5 * free,
        "kept {kept:.3} K against free {free:.3} K"
    );
}
