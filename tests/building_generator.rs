//! The n-zone building generator: valid descriptions of the requested size, connected,
//! office5's totals per floor, and the plant and the RBC run on them.

use std::collections::VecDeque;

use lbmpc::building::Building;
use lbmpc::controller::{PaperRbc, PaperRbcConfig, RbcObservation, RuleBasedController};
use lbmpc::identification::{BuildingPlant, IdentificationPlant};
use lbmpc::plant::SimulatorConfig;
use lbmpc::weather::{Calendar, Weather};

fn connected(b: &Building) -> bool {
    let n = b.n_zones();
    let mut nb = vec![Vec::new(); n];
    for (i, j, _) in b.adjacency_indices() {
        nb[i].push(j);
        nb[j].push(i);
    }
    let mut seen = vec![false; n];
    let mut queue = VecDeque::from([0]);
    seen[0] = true;
    while let Some(i) = queue.pop_front() {
        for &j in &nb[i] {
            if !seen[j] {
                seen[j] = true;
                queue.push_back(j);
            }
        }
    }
    seen.iter().all(|&s| s)
}

#[test]
fn generated_buildings_are_valid_connected_and_of_the_requested_size() {
    for n in [5, 9, 10, 13, 20, 40] {
        let b = Building::generated_with_zones(n).expect("a supported size");
        assert_eq!(b.n_zones(), n, "{}", b.name);
        b.validate().expect("valid");
        assert!(connected(&b), "{} is connected", b.name);
        let back = Building::from_json_str(&b.to_json_string()).expect("round trip");
        assert_eq!(back, b);
    }
    assert!(Building::generated_with_zones(7).is_none());
}

#[test]
fn one_floor_with_one_segment_is_office5_and_floors_keep_its_totals() {
    let o5 = Building::office5();
    let g = Building::generated_office(1, 1);
    assert_eq!(g.zones.len(), 5);
    for (a, b) in g.zones.iter().zip(&o5.zones) {
        assert_eq!(
            (a.floor_area_m2, a.volume_m3, a.facade_length_m),
            (b.floor_area_m2, b.volume_m3, b.facade_length_m)
        );
        assert_eq!(a.facade_azimuth_deg, b.facade_azimuth_deg);
        assert_eq!(a.design_air_flow_kg_per_s, b.design_air_flow_kg_per_s);
    }
    let lengths = |b: &Building| {
        let mut v: Vec<f64> = b.adjacency.iter().map(|a| a.length_m).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    assert_eq!(lengths(&g), lengths(&o5));
    // Split facades keep the floor's area, flow and facade length.
    let g = Building::generated_office(2, 3);
    assert_eq!(g.n_zones(), 26);
    let area: f64 = g.zones.iter().map(|z| z.floor_area_m2).sum();
    let flow: f64 = g.zones.iter().map(|z| z.design_air_flow_kg_per_s).sum();
    let o5_area: f64 = o5.zones.iter().map(|z| z.floor_area_m2).sum();
    let o5_flow: f64 = o5.zones.iter().map(|z| z.design_air_flow_kg_per_s).sum();
    assert!((area - 2.0 * o5_area).abs() < 1e-9);
    assert!((flow - 2.0 * o5_flow).abs() < 1e-9);
    // 13 zones per floor: 12 within the ring, 12 to the core; and 13 slab partitions.
    assert_eq!(g.adjacency.len(), 2 * 24 + 13);
}

#[test]
fn the_plant_and_the_rbc_run_on_a_generated_building() {
    let b = Building::generated_with_zones(20).expect("20 zones");
    let n = b.n_zones();
    let t0 = Calendar::t_s_of_date(6, 5).expect("date") + 8.0 * 3600.0;
    let mut plant = BuildingPlant::new(
        &b,
        Weather::embedded_june_miami(),
        SimulatorConfig::default(),
        t0,
        23.0,
    )
    .expect("plant");
    let mut rbc = PaperRbc::new(n, PaperRbcConfig::default());
    let mut y = plant.measure().expect("measure").measured;
    for _ in 0..6 {
        let u = rbc
            .decide(&RbcObservation {
                t_s: plant.time_s(),
                t_zone_c: &y[..n],
                t_heat_c: &vec![21.0; n],
                t_cool_c: &vec![24.0; n],
                occupied: true,
            })
            .expect("rbc");
        assert_eq!(u.len(), n + 1);
        y = plant.advance(&u).expect("advance").measured;
        assert_eq!(y.len(), 2 * n + 1);
        assert!(y.iter().all(|v| v.is_finite() && (5.0..60.0).contains(v)));
    }
}
