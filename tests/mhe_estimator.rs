//! The estimator's behaviour: errors as values, the first samples, the growing window,
//! warm starts, and missing measurements.

mod mhe_support;

use lbmpc::excitation::Multisine;
use lbmpc::mhe::{MheError, MheSettings, MovingHorizonEstimator};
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
