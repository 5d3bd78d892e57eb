//! Helpers shared by the MHE and identification tests: office5 models, the site, and the
//! learned model with reference parameters as a plant.
#![allow(dead_code)]

use lbmpc::building::Building;
use lbmpc::excitation::Multisine;
use lbmpc::identification::{reference_params, IdentificationPlant, LearnedPlant};
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm, ZoneForm};
use lbmpc::site::Site;
use lbmpc::weather::{Calendar, Weather};

/// 1 June 00:00 of the weather year, s.
pub fn june_1() -> f64 {
    Calendar::t_s_of_date(6, 1).expect("valid date")
}

/// The office5 learned model of a form.
pub fn office5_model(form: MapForm) -> LearnedModel {
    LearnedModel::new(LearnedModelSpec::from_building(&Building::office5(), form)).expect("valid")
}

/// The office5 learned model of a form and zone form.
pub fn office5_model_with(form: MapForm, zone: ZoneForm) -> LearnedModel {
    LearnedModel::new(LearnedModelSpec::from_building_with(
        &Building::office5(),
        form,
        zone,
    ))
    .expect("valid")
}

/// The office5 site with the embedded June weather.
pub fn site() -> Site {
    Site::new(Weather::embedded_june_miami(), Building::office5()).expect("office5 is valid")
}

/// The learned model with its reference parameters as the plant, σ = 0.2 K, from June 1.
pub fn learned_plant(model: &LearnedModel, seed: u64) -> LearnedPlant {
    let n = model.n_zones();
    let mut x0 = vec![23.0; n];
    x0.push(16.0);
    x0.extend(vec![17.0; n]);
    let x0 = model.measured().state_from(&x0, None);
    let p = reference_params(model, &Building::office5()).expect("valid building");
    LearnedPlant::new(model.clone(), p, site(), x0, june_1(), 300.0, 0.2, seed).expect("valid")
}

/// Measurements, disturbances and inputs of `samples` samples of a plant under excitation:
/// (y_k, d_k, u_k) with u_k applied after y_k.
pub fn record(
    plant: &mut dyn IdentificationPlant,
    excitation: &Multisine,
    samples: usize,
) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    record_with(plant, samples, |_, t| excitation.input(t))
}

/// As `record`, with u_k = `input(k, t_k)`.
pub fn record_with(
    plant: &mut dyn IdentificationPlant,
    samples: usize,
    mut input: impl FnMut(usize, f64) -> Vec<f64>,
) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut out = Vec::with_capacity(samples);
    let mut y = plant.measure().expect("measure").measured;
    for k in 0..samples {
        let t = plant.time_s();
        let d = plant.model_disturbance(t);
        let u = input(k, t);
        let next = plant.advance(&u).expect("advance").measured;
        out.push((y, d, u));
        y = next;
    }
    out
}
