//! The idle hold (docs/design.md §7.5): which networks a window holds, and that holding
//! them keeps a night of coil-off data from moving the cooling network.

mod mhe_support;

use lbmpc::building::Building;
use lbmpc::identification::{reference_params, IdentificationPlant};
use lbmpc::mhe::{IdleHold, MheSettings, MovingHorizonEstimator};
use lbmpc::model::MapForm;

const N: usize = 5;

/// A measurement y = [T_z (5), T_sc, T_sh (5)] and d = [T_amb, GHI, Q_occ (5)].
fn node(t_z: f64, t_sc: f64, t_sh: [f64; N], t_amb: f64) -> (Vec<f64>, Vec<f64>) {
    let mut y = vec![t_z; N];
    y.push(t_sc);
    y.extend(t_sh);
    let mut d = vec![t_amb, 0.0];
    d.extend([0.0; N]);
    (y, d)
}

#[test]
fn a_coil_is_idle_until_one_node_shows_it_changing_the_air() {
    let model = mhe_support::office5_model(MapForm::Bounded);
    let hold = IdleHold {
        factor: 100.0,
        min_change_k: 1.0,
    };
    // Zones and ambient at 25 °C: T_mix = 25 °C. The cooling coil takes 0.3 K off, every
    // reheat coil is shut except zone 2's, which adds 4 K.
    let quiet: Vec<_> = (0..6)
        .map(|_| node(25.0, 24.7, [24.7, 24.7, 28.7, 24.7, 24.7], 25.0))
        .collect();
    let idle = hold.idle_networks(
        &model,
        quiet.iter().map(|(y, d)| (y.as_slice(), d.as_slice())),
    );
    assert!(idle.cooling);
    assert_eq!(idle.reheat, vec![true, true, false, true, true]);
    assert_eq!(idle.count(), 5);

    // Which parameters that holds: the cooling net's weights and reheat nets 0, 1, 3, 4.
    let l = *model.layout();
    for j in 0..l.n_params {
        let want = if j < l.cooling_net {
            false
        } else if j < l.reheat_nets {
            true
        } else {
            (j - l.reheat_nets) / l.reheat_params != 2
        };
        assert_eq!(idle.holds(&model, j), want, "parameter {j}");
    }

    // One node where the coil cools the air by 1.5 K makes the window informative.
    let mut busy = quiet.clone();
    busy[3] = node(25.0, 23.5, [23.5; N], 25.0);
    let idle = hold.idle_networks(
        &model,
        busy.iter().map(|(y, d)| (y.as_slice(), d.as_slice())),
    );
    assert!(!idle.cooling);
    assert_eq!(idle.reheat, vec![true, true, false, true, true]);

    // A coil never measured in the window is not known to be idle.
    let blind: Vec<_> = (0..6)
        .map(|_| node(25.0, f64::NAN, [f64::NAN; N], 25.0))
        .collect();
    let idle = hold.idle_networks(
        &model,
        blind.iter().map(|(y, d)| (y.as_slice(), d.as_slice())),
    );
    assert!(!idle.cooling);
    assert_eq!(idle.count(), 0);
}

#[test]
fn bad_hold_settings_are_named_and_old_settings_read_as_off() {
    for (hold, field) in [
        (
            IdleHold {
                factor: 0.5,
                min_change_k: 1.0,
            },
            "idle_hold.factor",
        ),
        (
            IdleHold {
                factor: f64::NAN,
                min_change_k: 1.0,
            },
            "idle_hold.factor",
        ),
        (
            IdleHold {
                factor: 100.0,
                min_change_k: 0.0,
            },
            "idle_hold.min_change_k",
        ),
    ] {
        let settings = MheSettings {
            idle_hold: hold,
            ..MheSettings::default()
        };
        let err = settings.validate().expect_err("refused").to_string();
        assert!(err.contains(field), "{err}");
    }
    let mut json = serde_json::to_value(MheSettings::default()).expect("serialises");
    json.as_object_mut().expect("object").remove("idle_hold");
    let read: MheSettings = serde_json::from_value(json).expect("reads");
    assert_eq!(read.idle_hold, IdleHold::off());
    assert!(!read.idle_hold.is_on());
}

#[test]
fn holding_the_idle_networks_keeps_a_coil_off_night_from_moving_them() {
    // The plant is the learned model itself with its reference parameters (σ 0.2 K), at
    // night with the coil and reheat shut (T_cs = 30 °C, T_zs = 15 °C), and the estimator
    // starts from those same parameters: the model is exact and the window says nothing
    // about how the coils cool or reheat, so whatever moves the networks is the noise.
    let building = Building::office5();
    let model = mhe_support::office5_model(MapForm::Bounded);
    let p0 = reference_params(&model, &building).expect("reference");
    let mut plant = mhe_support::learned_plant(&model, 5);
    let mut u = vec![30.0];
    u.extend([15.0; N]);
    for _ in 0..12 {
        plant.advance(&u).expect("advance");
    }
    let data = mhe_support::record_with(&mut plant, 36, |_, _| u.clone());
    let hold = IdleHold {
        factor: 1e4,
        min_change_k: IdleHold::MIN_CHANGE_K,
    };
    let idle = hold.idle_networks(
        &model,
        data.iter().map(|(y, d, _)| (y.as_slice(), d.as_slice())),
    );
    assert_eq!(
        idle.count(),
        1 + N,
        "the shut coils' night is idle: {idle:?}"
    );

    let l = *model.layout();
    let networks = l.cooling_net..l.n_params;
    let largest_move = |idle_hold: IdleHold| {
        let settings = MheSettings {
            horizon: 12,
            idle_hold,
            ..MheSettings::default()
        };
        let mut mhe =
            MovingHorizonEstimator::new(model.clone(), settings, p0.clone()).expect("mhe");
        for (k, (y, d, _)) in data.iter().enumerate() {
            let est = mhe
                .step(y, d, (k > 0).then_some(u.as_slice()))
                .expect("step");
            assert!(k == 0 || est.accepted, "solve {k}: {:?}", est.status);
        }
        let p = mhe.params();
        networks
            .clone()
            .map(|j| (p[j] - p0[j]).abs() / p0[j].abs().max(1.0))
            .fold(0.0, f64::max)
    };
    let free = largest_move(IdleHold::off());
    let held = largest_move(hold);
    println!("largest relative move of a network weight: free {free:.2e}, held {held:.2e}");
    assert!(free > 1e-3, "the free fit moves the networks: {free:.2e}");
    assert!(held < 0.1 * free, "held {held:.2e} against free {free:.2e}");
}
