//! KPIs of docs/design.md §10 on hand-made series: BOPTEST `tdis_tot` by the trapezoid rule,
//! the largest violation, savings against the RBC and the percentiles.

use lbmpc::experiment::{
    discomfort, percentile_sorted, savings_pct, DiscomfortMeter, IterationSpread, Spread,
};
use lbmpc::schedule::ComfortBand;

const OCC: ComfortBand = ComfortBand {
    t_heat_c: 21.0,
    t_cool_c: 24.0,
};
const UNOCC: ComfortBand = ComfortBand {
    t_heat_c: 15.6,
    t_cool_c: 26.7,
};

#[test]
fn tdis_is_the_trapezoid_of_the_distance_outside_the_band() {
    // One zone: 23, 24.5, 25, 23.5 °C at 5-minute nodes under the occupied band.
    // Distances 0, 0.5, 1, 0 K; trapezoid: 150 s·(0 + 0.5) + 150·(0.5 + 1) + 150·(1 + 0).
    let series = vec![vec![23.0], vec![24.5], vec![25.0], vec![23.5]];
    let (tdis, max) = discomfort(&series, &[OCC; 3], 300.0);
    let expected_ks = 150.0 * (0.5 + 1.5 + 1.0);
    assert!((tdis - expected_ks / 3600.0).abs() < 1e-15, "{tdis}");
    assert_eq!(max, 1.0);
}

#[test]
fn tdis_averages_over_zones_and_uses_each_intervals_band() {
    // Zone 0 at 20 °C: 1 K below the occupied band, inside the unoccupied one; zone 1 at
    // 25 °C: 1 K above the occupied band. First hour occupied, second not.
    let series = vec![vec![20.0, 25.0]; 3];
    let (tdis, max) = discomfort(&series, &[OCC, UNOCC], 3600.0);
    // 1 K·h for each zone in the occupied hour, nothing after: 2 K·h over 2 zones.
    assert!((tdis - 1.0).abs() < 1e-12, "{tdis}");
    assert_eq!(max, 1.0);
    // Fed interval by interval, the meter agrees.
    let mut m = DiscomfortMeter::new(2);
    m.add_interval(&series[0], &series[1], OCC, 3600.0);
    m.add_interval(&series[1], &series[2], UNOCC, 3600.0);
    assert_eq!(m.tdis_kh_per_zone(), tdis);
    assert_eq!(m.max_violation_k(), max);
}

#[test]
fn a_node_on_a_band_change_is_judged_against_both_bands() {
    // 06:55 → 07:00 unoccupied, 07:00 → 07:05 occupied; the zone sits at 20 °C, inside the
    // night band: only the occupied interval counts, 1 K at both of its ends.
    let series = vec![vec![20.0]; 3];
    let (tdis, max) = discomfort(&series, &[UNOCC, OCC], 300.0);
    assert!((tdis - 300.0 / 3600.0).abs() < 1e-15);
    assert_eq!(max, 1.0);
    assert_eq!(discomfort(&[], &[], 300.0), (0.0, 0.0));
}

#[test]
fn savings_are_relative_to_the_baseline() {
    assert_eq!(savings_pct(200.0, 150.0), Some(25.0));
    assert_eq!(savings_pct(100.0, 110.0), Some(-10.0));
    assert_eq!(savings_pct(0.0, 1.0), None);
    assert_eq!(savings_pct(100.0, f64::NAN), None);
}

#[test]
fn percentiles_interpolate_between_order_statistics() {
    let v: Vec<f64> = (1..=10).map(f64::from).collect();
    assert_eq!(percentile_sorted(&v, 50.0), 5.5);
    assert!((percentile_sorted(&v, 95.0) - 9.55).abs() < 1e-12);
    assert_eq!(percentile_sorted(&v, 100.0), 10.0);
    assert_eq!(percentile_sorted(&v, 0.0), 1.0);
    assert_eq!(percentile_sorted(&[4.0], 95.0), 4.0);
    assert!(percentile_sorted(&[], 50.0).is_nan());
    let s = Spread::of(&[3.0, f64::NAN, 1.0, 2.0]).unwrap();
    assert_eq!((s.median, s.max), (2.0, 3.0));
    assert!((s.p95 - 2.9).abs() < 1e-12);
    assert!(Spread::of(&[]).is_none());
    let it = IterationSpread::of(&[3, 5, 4, 40]).unwrap();
    assert_eq!((it.median, it.max), (4.5, 40));
    assert!(IterationSpread::of(&[]).is_none());
}
