//! MPC settings are checked where they enter: `MpcSettings::validate` names the bad field,
//! `EconomicMpc::new` refuses what it would not build, and a settings change that would
//! change the NLP's shape is a typed error that leaves the MPC as it was.

use std::sync::Arc;

use lbmpc::building::Building;
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{EconomicMpc, MpcError, MpcSettings};

fn field_of(e: &MpcError) -> &'static str {
    match e {
        MpcError::Setting { field, .. } => field,
        other => panic!("not a settings error: {other}"),
    }
}

#[test]
fn validate_names_the_bad_setting() {
    assert!(MpcSettings::default().validate().is_ok());
    assert!(MpcSettings::learned().validate().is_ok());
    let cases = [
        (
            MpcSettings {
                horizon: 0,
                ..MpcSettings::default()
            },
            "horizon",
        ),
        (
            MpcSettings {
                degree: 6,
                ..MpcSettings::default()
            },
            "degree",
        ),
        (
            MpcSettings {
                elements_per_sample: 0,
                ..MpcSettings::default()
            },
            "elements_per_sample",
        ),
        (
            MpcSettings {
                dt_s: f64::NAN,
                ..MpcSettings::default()
            },
            "dt_s",
        ),
        (
            MpcSettings {
                rho_kwh_per_k: -1.0,
                ..MpcSettings::default()
            },
            "rho_kwh_per_k",
        ),
        (
            MpcSettings {
                comfort_backoff_k: f64::INFINITY,
                ..MpcSettings::default()
            },
            "comfort_backoff_k",
        ),
        (
            MpcSettings {
                t_cs_bounds_c: (24.0, 11.0),
                ..MpcSettings::default()
            },
            "t_cs_bounds_c",
        ),
        (
            MpcSettings {
                t_zs_bounds_c: (14.0, f64::NAN),
                ..MpcSettings::default()
            },
            "t_zs_bounds_c",
        ),
    ];
    for (settings, field) in cases {
        let e = settings.validate().unwrap_err();
        assert_eq!(field_of(&e), field, "{e}");
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn a_shape_change_is_an_error_and_a_bounds_change_is_not() {
    let building = Building::office5();
    let model =
        LearnedModel::new(LearnedModelSpec::from_building(&building, MapForm::Bounded)).unwrap();
    let settings = MpcSettings {
        horizon: 6,
        ..MpcSettings::learned()
    };
    let e = EconomicMpc::new(
        Arc::new(model.clone()),
        MpcSettings {
            t_cs_bounds_c: (30.0, 11.0),
            ..settings.clone()
        },
    )
    .err()
    .expect("inverted bounds are refused at build");
    assert_eq!(field_of(&e), "t_cs_bounds_c");

    let mut mpc = EconomicMpc::new(Arc::new(model), settings.clone()).unwrap();
    let e = mpc
        .set_settings(MpcSettings {
            horizon: 12,
            ..settings.clone()
        })
        .unwrap_err();
    match &e {
        MpcError::ShapeChange { built, asked } => {
            // The node form resolves to merged with the process's default linear solver.
            assert_eq!(*built, (6, 4, 1, true));
            assert_eq!(*asked, (12, 4, 1, true));
        }
        other => panic!("expected a shape change, got {other}"),
    }
    assert_eq!(
        mpc.settings(),
        &MpcSettings {
            node_states: settings.node_states.resolve(&settings.ipopt),
            ..settings.clone()
        },
        "a refused change leaves the settings (the node form as resolved at build)"
    );
    let e = mpc
        .set_settings(MpcSettings {
            rho_kwh_per_k: f64::NAN,
            ..settings.clone()
        })
        .unwrap_err();
    assert_eq!(field_of(&e), "rho_kwh_per_k");

    let narrowed = MpcSettings {
        t_cs_bounds_c: (12.0, 20.0),
        ..settings
    };
    mpc.set_settings(narrowed.clone()).unwrap();
    assert_eq!(mpc.settings().t_cs_bounds_c, (12.0, 20.0));
    assert_eq!(
        mpc.settings(),
        &MpcSettings {
            node_states: narrowed.node_states.resolve(&narrowed.ipopt),
            ..narrowed
        }
    );
}
