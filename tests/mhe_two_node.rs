//! The MHE on the two-node zone, whose mass temperatures are never measured: on the
//! learned model itself as the plant (known parameters, pinned), the estimate of the
//! unmeasured T_m finds the truth from a 3 K wrong start through the dynamics and the
//! arrival cost alone.
//!
//! With the parameters free the same run finds T_m within about 0.5 K after 4 h and then
//! wanders by up to ±1.4 K (a mass offset traded against the gains' parameters, which the
//! two-hour window cannot tell apart); the identification study scores the predictions,
//! which are what the MPC uses (docs/design.md §7.2).

mod mhe_support;

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::identification::{reference_params, IdentificationPlant, LearnedPlant};
use lbmpc::mhe::{GroupValues, MheSettings, MovingHorizonEstimator};
use lbmpc::model::{MapForm, ZoneForm};

#[test]
fn the_unmeasured_mass_temperatures_are_found_from_a_wrong_start() {
    let model = mhe_support::office5_model_with(MapForm::Bounded, ZoneForm::TwoNode);
    let (xs, ys) = (model.states(), model.measured());
    let n = model.n_zones();
    let p_true = reference_params(&model, &Building::office5()).expect("reference");
    // The true mass is 3 K warmer than the air; the estimator's first guess puts it at the
    // air temperature.
    let mut x0 = vec![23.0; n];
    x0.push(16.0);
    x0.extend(vec![17.0; n]);
    let mut x0 = ys.state_from(&x0, None);
    for s in xs.t_m() {
        x0[s] = 26.0;
    }
    let mut plant = LearnedPlant::new(
        model.clone(),
        p_true.clone(),
        mhe_support::site(),
        x0,
        mhe_support::june_1(),
        300.0,
        0.2,
        5,
    )
    .expect("plant");
    let excitation = Multisine::new(n, 11);
    // Parameters pinned at the truth: a pure state estimator.
    let pinned = 1e6;
    let settings = MheSettings {
        pp: GroupValues {
            capacitance: pinned,
            conductance: pinned,
            aperture: pinned,
            network: pinned,
            mass_capacitance: pinned,
            mass_coupling: pinned,
            gain_share: pinned,
        },
        ..MheSettings::default()
    };
    let mut mhe = MovingHorizonEstimator::new(model.clone(), settings, p_true).expect("mhe");
    let mut y = plant.measure().expect("measure").measured;
    let mut u_prev: Option<Vec<f64>> = None;
    let mut errors = Vec::new();
    for k in 0..72 {
        let t = plant.time_s();
        let d = plant.model_disturbance(t);
        let est = mhe.step(&y, &d, u_prev.as_deref()).expect("step");
        assert!(k == 0 || est.accepted, "sample {k}: {:?}", est.status);
        let x = est.state();
        let err = xs
            .t_m()
            .map(|s| (x[s] - plant.state()[s]).abs())
            .fold(0.0, f64::max);
        errors.push(err);
        let u = excitation.input(t);
        y = plant.advance(&u).expect("advance").measured;
        u_prev = Some(u);
    }
    let late = errors[24..].iter().copied().fold(0.0, f64::max);
    println!(
        "largest mass-temperature error: {:.2} K at the start, {late:.3} K over hours 2-6",
        errors[0]
    );
    assert!(errors[0] > 2.5, "the start is wrong: {}", errors[0]);
    assert!(late < 0.3, "the mass estimate did not converge: {late} K");
}
