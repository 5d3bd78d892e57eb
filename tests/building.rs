//! Building description: office5 contents, JSON round trip, every validation error.

use lbmpc::building::{Adjacency, Building, BuildingError};

#[test]
fn office5_matches_design_table() {
    let b = Building::office5();
    b.validate().unwrap();
    let names: Vec<&str> = b.zones.iter().map(|z| z.name.as_str()).collect();
    assert_eq!(names, ["north", "east", "south", "west", "core"]);
    assert_eq!(b.adjacency.len(), 8);
    let total: f64 = b.zones.iter().map(|z| z.design_air_flow_kg_per_s).sum();
    assert!((total - 8.1).abs() < 1e-12);
    assert_eq!(b.zones[4].facade_azimuth_deg, None);
    assert_eq!(b.zones[2].facade_azimuth_deg, Some(0.0));
    let core_links: f64 = b
        .adjacency_indices()
        .iter()
        .filter(|(i, j, _)| *i == 4 || *j == 4)
        .map(|(_, _, len)| len)
        .sum();
    assert!((core_links - 2.0 * (45.4 + 28.8)).abs() < 1e-12);
}

#[test]
fn office5_round_trips_through_json() {
    let b = Building::office5();
    let json = b.to_json_string();
    let back = Building::from_json_str(&json).unwrap();
    assert_eq!(back, b);
    let path = std::env::temp_dir().join(format!("lbmpc-office5-{}.json", std::process::id()));
    std::fs::write(&path, &json).unwrap();
    let from_file = Building::from_json_file(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(from_file, b);
}

#[test]
fn construction_defaults_fill_missing_fields() {
    let mut v: serde_json::Value =
        serde_json::from_str(&Building::office5().to_json_string()).unwrap();
    v.as_object_mut().unwrap().remove("construction");
    let b = Building::from_json_str(&v.to_string()).unwrap();
    assert_eq!(b, Building::office5());
    v["construction"] = serde_json::json!({ "shgc": 0.25 });
    let b = Building::from_json_str(&v.to_string()).unwrap();
    assert_eq!(b.construction.shgc, 0.25);
    assert_eq!(b.construction.k_c_per_k, 0.15);
}

fn err(b: &Building) -> BuildingError {
    b.validate().expect_err("building should be rejected")
}

#[test]
fn rejects_unknown_self_and_duplicate_adjacency() {
    let mut b = Building::office5();
    b.adjacency[3].b = "attic".into();
    assert_eq!(
        err(&b),
        BuildingError::UnknownZone {
            index: 3,
            zone: "attic".into()
        }
    );

    let mut b = Building::office5();
    b.adjacency[0].b = "north".into();
    assert_eq!(
        err(&b),
        BuildingError::SelfAdjacency {
            index: 0,
            zone: "north".into()
        }
    );

    let mut b = Building::office5();
    b.adjacency.push(Adjacency {
        a: "core".into(),
        b: "north".into(),
        length_m: 1.0,
    });
    match err(&b) {
        BuildingError::DuplicateAdjacency {
            index: 8, first: 4, ..
        } => {}
        e => panic!("unexpected {e:?}"),
    }
}

#[test]
fn rejects_bad_zone_numbers_and_names() {
    let mut b = Building::office5();
    b.zones[1].floor_area_m2 = 0.0;
    match err(&b) {
        BuildingError::NonPositive {
            location,
            field: "floor_area_m2",
            value,
        } => {
            assert!(location.contains("east"), "{location}");
            assert_eq!(value, 0.0);
        }
        e => panic!("unexpected {e:?}"),
    }
    let mut b = Building::office5();
    b.zones[2].volume_m3 = -3.0;
    assert!(matches!(
        err(&b),
        BuildingError::NonPositive {
            field: "volume_m3",
            ..
        }
    ));
    let mut b = Building::office5();
    b.zones[4].design_air_flow_kg_per_s = 0.0;
    assert!(matches!(
        err(&b),
        BuildingError::NonPositive {
            field: "design_air_flow_kg_per_s",
            ..
        }
    ));
    let mut b = Building::office5();
    b.zones[3].name = "north".into();
    assert_eq!(
        err(&b),
        BuildingError::DuplicateZoneName {
            name: "north".into(),
            first: 0,
            second: 3
        }
    );
    let mut b = Building::office5();
    b.zones[0].facade_length_m = f64::NAN;
    assert!(matches!(
        err(&b),
        BuildingError::NonFinite {
            field: "facade_length_m",
            ..
        }
    ));
    let mut b = Building::office5();
    b.construction.u_wall_w_per_m2k = f64::INFINITY;
    assert!(matches!(
        err(&b),
        BuildingError::NonFinite {
            field: "u_wall_w_per_m2k",
            ..
        }
    ));
    let mut b = Building::office5();
    b.zones[0].facade_azimuth_deg = None;
    assert!(matches!(err(&b), BuildingError::MissingAzimuth { .. }));
    let mut b = Building::office5();
    b.zones.clear();
    b.adjacency.clear();
    assert_eq!(err(&b), BuildingError::NoZones);
}

#[test]
fn rejects_outdoor_air_fraction_outside_unit_interval() {
    for r in [-0.1, 1.2] {
        let mut b = Building::office5();
        b.outdoor_air_fraction = r;
        assert_eq!(
            err(&b),
            BuildingError::FractionOutOfRange {
                location: "building".into(),
                field: "outdoor_air_fraction",
                value: r
            }
        );
    }
}

#[test]
fn rejects_isolated_zone() {
    let mut b = Building::office5();
    b.adjacency.retain(|a| a.a != "core" && a.b != "core");
    assert_eq!(
        err(&b),
        BuildingError::IsolatedZone {
            zone: "core".into()
        }
    );
    // A perimeter zone without partitions still has its facade.
    let mut b = Building::office5();
    b.adjacency.retain(|a| a.a != "north" && a.b != "north");
    b.validate().unwrap();
}

#[test]
fn json_errors_name_file_line_and_column() {
    let e =
        Building::from_json_str("{\n  \"name\": \"x\",\n  \"height_m\": \"tall\"\n}").unwrap_err();
    match e {
        BuildingError::Json {
            line: 3,
            source_name,
            ..
        } => assert_eq!(source_name, "<string>"),
        e => panic!("unexpected {e:?}"),
    }
    let path = std::env::temp_dir().join(format!("lbmpc-bad-{}.json", std::process::id()));
    std::fs::write(&path, "{ \"zones\": [ }").unwrap();
    let e = Building::from_json_file(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
    assert!(matches!(
        Building::from_json_file("/nonexistent/b.json"),
        Err(BuildingError::Io { .. })
    ));
}

#[test]
fn other_buildings_run_through_the_same_code() {
    let json = r#"{
      "name": "two-room", "height_m": 3.0, "outdoor_air_fraction": 0.5,
      "zones": [
        {"name": "a", "floor_area_m2": 50, "volume_m3": 150, "facade_length_m": 10,
         "facade_azimuth_deg": 0, "design_air_flow_kg_per_s": 0.4},
        {"name": "b", "floor_area_m2": 30, "volume_m3": 90, "facade_length_m": 0,
         "design_air_flow_kg_per_s": 0.2}
      ],
      "adjacency": [{"a": "a", "b": "b", "length_m": 5}]
    }"#;
    let b = Building::from_json_str(json).unwrap();
    let p = lbmpc::plant::PlantParams::from_building(&b).unwrap();
    assert_eq!(p.n_zones, 2);
    assert_eq!(p.ua_partition_w_per_k, vec![(0, 1, 1.5 * 5.0 * 3.0)]);
    assert_eq!(p.ua_win_w_per_k[1], 0.0);
}
