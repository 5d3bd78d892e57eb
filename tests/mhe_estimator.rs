//! The estimator's behaviour: errors as values, the first samples, the growing window,
//! warm starts, a window resized mid-run, and missing measurements.

mod mhe_support;

use lbmpc::excitation::Multisine;
use lbmpc::mhe::{
    MemoryState, MheError, MheSettings, MovingHorizonEstimator, Transition, TransitionMemory,
};
use lbmpc::model::MapForm;

fn estimator(horizon: usize, seed: u64) -> MovingHorizonEstimator {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let p0 = model.random_params(seed);
    MovingHorizonEstimator::new(
        model,
        MheSettings {
            horizon,
            ..MheSettings::default()
        },
        p0,
    )
    .expect("valid")
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut mhe = estimator(4, 1);
    let d = vec![
        28.0, 300.0, 1e3, 1e3, 1e3, 1e3, 1e3, 200.0, 200.0, 200.0, 200.0, 0.0,
    ];
    let y = vec![22.0; 11];
    assert!(matches!(
        mhe.step(&y[..10], &d, None),
        Err(MheError::Shape {
            what: "y",
            got: 10,
            want: 11
        })
    ));
    let mut y_inf = y.clone();
    y_inf[3] = f64::INFINITY;
    assert!(matches!(
        mhe.step(&y_inf, &d, None),
        Err(MheError::NotFinite {
            what: "y",
            index: 3,
            ..
        })
    ));
    let mut d_nan = d.clone();
    d_nan[1] = f64::NAN;
    assert!(matches!(
        mhe.step(&y, &d_nan, None),
        Err(MheError::NotFinite {
            what: "d",
            index: 1,
            ..
        })
    ));
    mhe.step(&y, &d, None).expect("first sample");
    assert!(matches!(
        mhe.step(&y, &d, None),
        Err(MheError::MissingInput { sample: 1 })
    ));
    assert!(matches!(
        mhe.step(&y, &d, Some(&[15.0; 3])),
        Err(MheError::Shape { what: "u_prev", .. })
    ));
    let model = mhe_support::office5_model(MapForm::Bounded);
    assert!(matches!(
        MovingHorizonEstimator::new(model.clone(), MheSettings::default(), vec![1.0; 3]),
        Err(MheError::Shape { what: "p0", .. })
    ));
    assert!(matches!(
        MovingHorizonEstimator::new(
            model.clone(),
            MheSettings {
                horizon: 0,
                ..MheSettings::default()
            },
            model.random_params(0)
        ),
        Err(MheError::Settings(_))
    ));
}

#[test]
fn window_grows_then_slides_with_warm_starts() {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let mut plant = mhe_support::learned_plant(&model, 3);
    let excitation = Multisine::new(5, 4);
    let data = mhe_support::record(&mut plant, &excitation, 9);
    let mut mhe = estimator(4, 2);
    let mut u_prev: Option<Vec<f64>> = None;
    for (k, (y, d, u)) in data.iter().enumerate() {
        let est = mhe.step(y, d, u_prev.as_deref()).expect("step");
        assert_eq!(est.sample, k);
        assert_eq!(est.window, k.min(4));
        if k == 0 {
            assert_eq!(est.status, None);
            assert_eq!(est.state(), *y, "the first estimate is the measurement");
        } else {
            assert!(est.accepted, "sample {k}: {:?}", est.status);
            // Warm starts once the window is full and the previous full solve succeeded.
            assert_eq!(est.warm, k > 4, "sample {k}");
            // From random parameters the model pulls the estimate off the data, but on
            // average it stays within a few noise levels of the measurements.
            let mean_dev = est
                .state()
                .iter()
                .zip(y)
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
                / 11.0;
            assert!(
                mean_dev < 1.0,
                "sample {k}: estimate {mean_dev} K from the measurement"
            );
        }
        assert_eq!(mhe.window().len(), (k + 1).min(5));
        u_prev = Some(u.clone());
    }
    for l in 1..=4 {
        assert!(mhe.problem(l).is_some(), "one cached NLP per window length");
    }
    let (lo, hi) = mhe.model().param_bounds();
    assert!(mhe
        .params()
        .iter()
        .zip(lo.iter().zip(&hi))
        .all(|(p, (l, h))| p >= l && p <= h));
}

#[test]
fn a_resized_window_fills_or_drops_and_keeps_what_leaves_it_in_the_memory() {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let mut plant = mhe_support::learned_plant(&model, 3);
    let excitation = Multisine::new(5, 4);
    let data = mhe_support::record(&mut plant, &excitation, 22);
    let settings = MheSettings {
        horizon: 4,
        memory: TransitionMemory::with_weight(12.5),
        ..MheSettings::default()
    };
    let memory_settings = settings.memory;
    let p0 = model.random_params(2);
    let mut mhe = MovingHorizonEstimator::new(model.clone(), settings, p0).expect("valid");
    assert!(matches!(mhe.set_horizon(0), Err(MheError::Settings(_))));
    assert_eq!(
        mhe.settings().horizon,
        4,
        "a refused window changes nothing"
    );
    let mut u_prev: Option<Vec<f64>> = None;
    for (k, (y, d, u)) in data.iter().enumerate() {
        if k == 8 {
            mhe.set_horizon(8).expect("longer");
            assert_eq!(mhe.window().len(), 5, "a longer window fills as it goes");
        }
        if k == 16 {
            mhe.set_horizon(3).expect("shorter");
            assert_eq!(
                mhe.window().len(),
                4,
                "a shorter window drops its oldest now"
            );
            assert_eq!(mhe.window().oldest(), Some(12));
            // Every transition that has left the window, slid or dropped, is remembered,
            // in order.
            let mut expected = MemoryState::default();
            for w in data[..13].windows(2) {
                let t = Transition::from_samples(&model, &w[0].0, &w[0].1, &w[0].2, &w[1].0)
                    .expect("complete data");
                expected.remember(&memory_settings, t);
            }
            assert_eq!(*mhe.memory(), expected);
        }
        let est = mhe.step(y, d, u_prev.as_deref()).expect("step");
        let want = match k {
            0..8 => k.min(4),
            8..16 => (k - 3).min(8),
            _ => 3,
        };
        assert_eq!(est.window, want, "sample {k}");
        if k > 0 {
            assert!(est.accepted, "sample {k}: {:?}", est.status);
        }
        // Warm starts only on a full window whose length did not just change.
        assert_eq!(
            est.warm,
            (5..8).contains(&k) || (12..16).contains(&k) || k > 16,
            "sample {k}"
        );
        u_prev = Some(u.clone());
    }
}

#[test]
fn ten_percent_missing_measurements_do_not_break_the_estimator() {
    use rand::{Rng, SeedableRng};
    let model = mhe_support::office5_model(MapForm::Bounded);
    let mut plant = mhe_support::learned_plant(&model, 5);
    let excitation = Multisine::new(5, 6);
    let data = mhe_support::record(&mut plant, &excitation, 60);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut mhe = estimator(24, 8);
    let mut u_prev: Option<Vec<f64>> = None;
    let mut missing = 0;
    let mut accepted = 0;
    for (y, d, u) in &data {
        let y: Vec<f64> = y
            .iter()
            .map(|&v| {
                if rng.random::<f64>() < 0.1 {
                    missing += 1;
                    f64::NAN
                } else {
                    v
                }
            })
            .collect();
        let est = mhe
            .step(&y, d, u_prev.as_deref())
            .expect("NaN is data, not an error");
        assert!(est.state().iter().all(|v| v.is_finite()));
        assert!(est.params.iter().all(|v| v.is_finite()));
        accepted += usize::from(est.accepted);
        u_prev = Some(u.clone());
    }
    assert!(missing > 40, "{missing} values dropped");
    assert!(accepted >= 57, "{accepted} of 59 solves accepted");
}
