//! The built-in five-zone office floor (docs/design.md §2, after the Modelica Buildings
//! library's VAVReheat example).

use super::{Adjacency, Building, Construction, Zone};

impl Building {
    /// `office5`: zones north, east, south, west, core (indices 0-4), height 2.74 m,
    /// r_oa = 0.3, construction constants of docs/design.md §4.2.
    pub fn office5() -> Self {
        let zone = |name: &str, area: f64, vol: f64, len: f64, az: Option<f64>, m: f64| Zone {
            name: name.into(),
            floor_area_m2: area,
            volume_m3: vol,
            facade_length_m: len,
            facade_azimuth_deg: az,
            design_air_flow_kg_per_s: m,
        };
        let adj = |a: &str, b: &str, length_m: f64| Adjacency {
            a: a.into(),
            b: b.into(),
            length_m,
        };
        Self {
            name: "office5".into(),
            height_m: 2.74,
            outdoor_air_fraction: 0.3,
            zones: vec![
                zone("north", 207.58, 568.77, 45.4, Some(180.0), 1.2),
                zone("east", 131.42, 360.08, 28.8, Some(-90.0), 0.9),
                zone("south", 207.58, 568.77, 45.4, Some(0.0), 1.5),
                zone("west", 131.42, 360.08, 28.8, Some(90.0), 0.9),
                zone("core", 984.67, 2698.0, 0.0, None, 3.6),
            ],
            adjacency: vec![
                adj("north", "east", 4.57),
                adj("east", "south", 4.57),
                adj("south", "west", 4.57),
                adj("west", "north", 4.57),
                adj("north", "core", 45.4),
                adj("east", "core", 28.8),
                adj("south", "core", 45.4),
                adj("west", "core", 28.8),
            ],
            construction: Construction::default(),
        }
    }
}
