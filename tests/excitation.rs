//! The multisine excitation of docs/design.md §10: formula, clipping, seeding, validation.

use std::f64::consts::PI;

use lbmpc::excitation::{ExcitationError, ExcitationRange, Multisine, MultisineSettings};

const DAY_S: f64 = 86_400.0;

fn samples(m: &Multisine, days: f64) -> Vec<Vec<f64>> {
    let n = (days * DAY_S / 300.0) as usize;
    (0..n).map(|k| m.input(k as f64 * 300.0)).collect()
}

#[test]
fn the_wide_default_covers_the_mpcs_t_cs_range_up_to_30() {
    let m = Multisine::new(5, 3);
    assert_eq!(m.settings(), &ExcitationRange::Wide.settings());
    let t_cs: Vec<f64> = samples(&m, 4.0).iter().map(|v| v[0]).collect();
    assert!(t_cs.iter().all(|&v| (11.0..=30.0).contains(&v)));
    let (lo, hi) = t_cs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    // Five sines of 2 K around 20 °C reach the coil-off region (T_cs above mixed air of
    // about 25 °C) and deep cooling within four days.
    assert!(lo < 13.0 && hi > 27.0, "T_cs range [{lo}, {hi}]");
    let above_25 = t_cs.iter().filter(|&&v| v > 25.0).count() as f64 / t_cs.len() as f64;
    println!(
        "T_cs in [{lo:.2}, {hi:.2}] °C, above 25 °C in {:.1} % of samples",
        100.0 * above_25
    );
    assert!(
        above_25 > 0.03,
        "T_cs above 25 °C in {:.1} % of samples",
        100.0 * above_25
    );
    let mean = t_cs.iter().sum::<f64>() / t_cs.len() as f64;
    assert!((mean - 20.0).abs() < 0.8, "T_cs mean {mean}");
}

#[test]
fn inputs_stay_in_the_clipping_ranges_and_cover_them() {
    let m = Multisine::with_settings(5, 3, ExcitationRange::Paper.settings()).unwrap();
    let u = samples(&m, 4.0);
    let t_cs: Vec<f64> = u.iter().map(|v| v[0]).collect();
    assert!(t_cs.iter().all(|&v| (11.0..=24.0).contains(&v)));
    let (lo, hi) = t_cs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    // Five sines of 1.6 K reach well beyond ±4 K around 17.5 °C over four days.
    assert!(lo < 13.5 && hi > 21.5, "T_cs range [{lo}, {hi}]");
    let mean = t_cs.iter().sum::<f64>() / t_cs.len() as f64;
    assert!((mean - 17.5).abs() < 0.6, "T_cs mean {mean}");
    for i in 0..5 {
        let z: Vec<f64> = u.iter().map(|v| v[1 + i]).collect();
        assert!(z.iter().all(|&v| (14.0..=26.0).contains(&v)));
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        assert!((mean - 21.0).abs() < 0.6, "zone {i} mean {mean}");
        let spread =
            z.iter().cloned().fold(f64::MIN, f64::max) - z.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread > 5.0, "zone {i} spread {spread}");
    }
}

#[test]
fn matches_the_design_formula_where_not_clipped() {
    // With one period and a tiny amplitude nothing clips and the phase is recoverable:
    // u(0) = c + a sin φ and u(P/4) = c + a cos φ.
    let settings = MultisineSettings {
        periods_s: vec![3600.0],
        t_cs_amplitude_k: 1.0,
        t_zs_amplitude_k: 1.0,
        ..MultisineSettings::paper()
    };
    let m = Multisine::with_settings(2, 9, settings).expect("valid");
    let s0 = m.t_cs_c(0.0) - 17.5;
    let c0 = m.t_cs_c(900.0) - 17.5;
    assert!((s0 * s0 + c0 * c0 - 1.0).abs() < 1e-12);
    let phi = s0.atan2(c0);
    for t in [123.0, 1000.0, 5000.0] {
        let want = 17.5 + (2.0 * PI * t / 3600.0 + phi).sin();
        assert!((m.t_cs_c(t) - want).abs() < 1e-12);
    }
    // Zone 1's period is 3600 (1 + 0.17·2) s.
    let p1 = 3600.0 * (1.0 + 0.17 * 2.0);
    let s = m.t_zs_c(1, 0.0) - 21.0;
    let c = m.t_zs_c(1, p1 / 4.0) - 21.0;
    assert!((s * s + c * c - 1.0).abs() < 1e-9);
    assert!((m.t_zs_c(1, p1) - m.t_zs_c(1, 0.0)).abs() < 1e-9);
}

#[test]
fn clipping_applies_at_both_ends() {
    let settings = MultisineSettings {
        t_cs_amplitude_k: 10.0,
        t_zs_amplitude_k: 10.0,
        ..MultisineSettings::paper()
    };
    let m = Multisine::with_settings(1, 1, settings).expect("valid");
    let u = samples(&m, 1.0);
    assert!(u.iter().any(|v| v[0] == 11.0) && u.iter().any(|v| v[0] == 24.0));
    assert!(u.iter().any(|v| v[1] == 14.0) && u.iter().any(|v| v[1] == 26.0));
}

#[test]
fn seeds_fix_the_phases() {
    let a = samples(&Multisine::new(5, 42), 0.5);
    let b = samples(&Multisine::new(5, 42), 0.5);
    let c = samples(&Multisine::new(5, 43), 0.5);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Zones have their own phases and periods.
    assert!(a.iter().any(|v| (v[1] - v[2]).abs() > 0.5));
}

#[test]
fn invalid_settings_are_errors() {
    let bad = |s: MultisineSettings| Multisine::with_settings(5, 0, s).unwrap_err();
    assert!(matches!(
        bad(MultisineSettings {
            periods_s: vec![],
            ..Default::default()
        }),
        ExcitationError::NoPeriods
    ));
    assert!(matches!(
        bad(MultisineSettings {
            periods_s: vec![600.0, -1.0],
            ..Default::default()
        }),
        ExcitationError::Setting {
            field: "periods_s",
            ..
        }
    ));
    assert!(matches!(
        bad(MultisineSettings {
            t_zs_clip_c: (26.0, 14.0),
            ..Default::default()
        }),
        ExcitationError::Range {
            field: "t_zs_clip_c",
            ..
        }
    ));
    assert!(matches!(
        bad(MultisineSettings {
            t_cs_center_c: f64::NAN,
            ..Default::default()
        }),
        ExcitationError::Setting {
            field: "t_cs_center_c",
            ..
        }
    ));
}

#[test]
fn range_names_round_trip_and_unknown_ones_are_named() {
    for r in ExcitationRange::ALL {
        assert_eq!(r.name().parse::<ExcitationRange>(), Ok(r));
    }
    let e = "narrow".parse::<ExcitationRange>().unwrap_err();
    assert!(e.to_string().contains("`narrow`"), "{e}");
    assert_eq!(MultisineSettings::paper().t_cs_clip_c, (11.0, 24.0));
}
