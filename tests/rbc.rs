//! The rule-based baselines: setback, engage/disengage thresholds, dwell, band change,
//! missing measurements, the reset law, and input errors.

use lbmpc::controller::{
    PaperRbc, PaperRbcConfig, Rbc, RbcError, RbcKind, RbcObservation, ResetRbc, ResetRbcConfig,
    RuleBasedController,
};

const OCC: ([f64; 3], [f64; 3]) = ([21.0; 3], [24.0; 3]);
const UNOCC: ([f64; 3], [f64; 3]) = ([15.6; 3], [26.7; 3]);

fn step(
    c: &mut dyn RuleBasedController,
    t_s: f64,
    t_zone: [f64; 3],
    band: ([f64; 3], [f64; 3]),
    occupied: bool,
) -> Vec<f64> {
    c.decide(&RbcObservation {
        t_s,
        t_zone_c: &t_zone,
        t_heat_c: &band.0,
        t_cool_c: &band.1,
        occupied,
    })
    .unwrap()
}

fn paper() -> PaperRbc {
    PaperRbc::new(3, PaperRbcConfig::default())
}

#[test]
fn cooling_supply_sets_back_at_night() {
    let mut c = paper();
    assert_eq!(step(&mut c, 0.0, [20.0; 3], UNOCC, false)[0], 18.0);
    assert_eq!(step(&mut c, 300.0, [20.0; 3], OCC, true)[0], 12.8);
    assert_eq!(step(&mut c, 600.0, [20.0; 3], UNOCC, false)[0], 18.0);
}

#[test]
fn reheat_engages_below_t_heat_and_tracks_t_cool() {
    let mut c = paper();
    let u = step(&mut c, 0.0, [20.9, 21.0, 23.0], OCC, true);
    assert_eq!(u, vec![12.8, 24.0, 12.0, 12.0]);
    assert!(c.engaged(0) && !c.engaged(1) && !c.engaged(2));
}

#[test]
fn reheat_disengages_at_t_cool_after_the_dwell() {
    let mut c = paper();
    step(&mut c, 0.0, [20.0, 22.0, 22.0], OCC, true);
    // Within the 10-minute dwell the zone stays engaged even above T_cool.
    assert_eq!(step(&mut c, 300.0, [24.5, 22.0, 22.0], OCC, true)[1], 24.0);
    // Below T_cool it stays engaged; at T_cool it disengages.
    assert_eq!(step(&mut c, 600.0, [23.9, 22.0, 22.0], OCC, true)[1], 24.0);
    assert_eq!(step(&mut c, 900.0, [24.0, 22.0, 22.0], OCC, true)[1], 12.0);
    // And the dwell holds the disengaged state too.
    assert_eq!(step(&mut c, 1200.0, [20.0, 22.0, 22.0], OCC, true)[1], 12.0);
    assert_eq!(step(&mut c, 1500.0, [20.0, 22.0, 22.0], OCC, true)[1], 24.0);
}

#[test]
fn band_change_disengages_every_zone() {
    let mut c = paper();
    let u = step(&mut c, 68_100.0, [20.0, 20.5, 22.0], OCC, true);
    assert_eq!(&u[1..], &[24.0, 24.0, 12.0]);
    // 19:00, 5 minutes later (inside the dwell): the band changes, all disengage, and
    // no zone is below the new T_heat, so none re-engages.
    let u = step(&mut c, 68_400.0, [21.5, 21.5, 22.0], UNOCC, false);
    assert_eq!(u, vec![18.0, 12.0, 12.0, 12.0]);
    // 07:00: a zone still engaged from the night (below 15.6) is disengaged and judged
    // against the new band at once: cold, so it engages and tracks the new T_cool.
    let mut c = paper();
    step(&mut c, 24_900.0, [15.0, 16.0, 22.0], UNOCC, false);
    assert!(c.engaged(0));
    let u = step(&mut c, 25_200.0, [15.2, 22.0, 22.0], OCC, true);
    assert_eq!(&u[1..], &[24.0, 12.0, 12.0]);
}

#[test]
fn missing_measurements_hold_the_previous_decision() {
    let mut c = paper();
    step(&mut c, 0.0, [20.0, 22.0, 22.0], OCC, true);
    let u = step(&mut c, 900.0, [f64::NAN, f64::NAN, 22.0], OCC, true);
    assert_eq!(&u[1..], &[24.0, 12.0, 12.0]);
    let u = step(&mut c, 1200.0, [24.5, 20.0, f64::NAN], OCC, true);
    assert_eq!(&u[1..], &[12.0, 24.0, 12.0]);
}

#[test]
fn bad_observations_are_errors() {
    let mut c = paper();
    let obs = |t_zone: &'static [f64], heat: &'static [f64], cool: &'static [f64]| RbcObservation {
        t_s: 0.0,
        t_zone_c: t_zone,
        t_heat_c: heat,
        t_cool_c: cool,
        occupied: true,
    };
    assert_eq!(
        c.decide(&obs(&[21.0; 2], &[21.0; 3], &[24.0; 3])),
        Err(RbcError::Length {
            field: "t_zone_c",
            expected: 3,
            got: 2
        })
    );
    assert!(matches!(
        c.decide(&obs(&[21.0; 3], &[21.0, f64::NAN, 21.0], &[24.0; 3])),
        Err(RbcError::NonFinite {
            field: "t_heat_c",
            zone: 1,
            ..
        })
    ));
    assert!(matches!(
        c.decide(&obs(&[21.0; 3], &[25.0; 3], &[24.0; 3])),
        Err(RbcError::EmptyBand { zone: 0, .. })
    ));
}

#[test]
fn reset_baseline_reheats_to_the_lower_band() {
    let mut c = ResetRbc::new(3, ResetRbcConfig::default());
    let u = step(&mut c, 0.0, [20.8, 21.2, 23.0], OCC, true);
    assert_eq!(&u[1..], &[21.5, 12.0, 12.0]);
    // Stays engaged at and above the tracked 21.5 (below the 23.0 release point) ...
    assert_eq!(step(&mut c, 900.0, [22.9, 21.2, 23.0], OCC, true)[1], 21.5);
    // ... and releases at T_heat + margin + hysteresis = 23.0.
    assert_eq!(step(&mut c, 1200.0, [23.0, 21.2, 23.0], OCC, true)[1], 12.0);
}

#[test]
fn reset_law_follows_the_warmest_zone_with_a_rate_limit() {
    let mut c = ResetRbc::new(3, ResetRbcConfig::default());
    // Warmest zone 0.3 K below T_cool: full cooling, 12.8 °C.
    assert_eq!(step(&mut c, 0.0, [22.0, 23.7, 22.5], OCC, true)[0], 12.8);
    // Warmest 3 K below: the target is 16 °C, approached by 0.4 K per 5 minutes.
    let u1 = step(&mut c, 300.0, [21.0, 21.0, 21.0], OCC, true)[0];
    assert!((u1 - 13.2).abs() < 1e-12, "{u1}");
    let mut t_cs = u1;
    for k in 2..12 {
        t_cs = step(&mut c, 300.0 * k as f64, [21.0, 21.0, 21.0], OCC, true)[0];
    }
    assert!((t_cs - 16.0).abs() < 1e-12, "{t_cs}");
    // Mid-way: warmest 1.5 K below T_cool → 12.8 + 3.2·(1.0/2.0) = 14.4 °C, from above.
    let mut c = ResetRbc::new(3, ResetRbcConfig::default());
    assert!((step(&mut c, 0.0, [21.0, 22.5, 21.0], OCC, true)[0] - 14.4).abs() < 1e-12);
    // All zone measurements missing: hold; unoccupied: setback.
    assert!((step(&mut c, 300.0, [f64::NAN; 3], OCC, true)[0] - 14.4).abs() < 1e-12);
    assert_eq!(step(&mut c, 600.0, [22.0; 3], UNOCC, false)[0], 18.0);
}

#[test]
fn runner_picks_a_baseline_by_kind() {
    for (kind, name) in [(RbcKind::Paper, "rbc"), (RbcKind::Reset, "rbc-reset")] {
        let mut c = Rbc::new(kind, 3);
        assert_eq!((c.kind(), c.name(), c.n_zones()), (kind, name, 3));
        let u = step(&mut c, 0.0, [20.0, 22.0, 22.0], OCC, true);
        assert_eq!(u.len(), 4);
        assert!(u[1] > 20.0 && u[2] == 12.0);
    }
    let kind: RbcKind = serde_json::from_str("\"reset\"").unwrap();
    assert_eq!(kind, RbcKind::Reset);
}
