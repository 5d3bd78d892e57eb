//! Generated n-zone office buildings for scaling studies: floors of office5's plan (a core
//! ringed by perimeter zones on four facades) stacked vertically.
//!
//! Each facade of a floor is split into `segments_per_side` equal perimeter zones, each
//! with that fraction of office5's facade length, floor area, volume and design air flow;
//! a floor has 4·s + 1 zones, so `floors` floors give n = floors·(4s + 1) (s = 1 and one
//! floor is office5 itself, with other zone names). Partitions: neighbouring segments of
//! a side and the two segments at a corner share office5's 4.57 m corner partition, every
//! segment shares its facade length with the core, and each zone shares its floor area with
//! the same zone of the floor above (as a partition of length area/height, so that its
//! area is the slab's). The construction constants, height and r_oa are office5's.

use super::{Adjacency, Building, Zone};

/// Office5's facades in zone order: (name, facade length m, floor area m², volume m³,
/// azimuth deg, design flow kg/s).
const SIDES: [(&str, f64, f64, f64, f64, f64); 4] = [
    ("north", 45.4, 207.58, 568.77, 180.0, 1.2),
    ("east", 28.8, 131.42, 360.08, -90.0, 0.9),
    ("south", 45.4, 207.58, 568.77, 0.0, 1.5),
    ("west", 28.8, 131.42, 360.08, 90.0, 0.9),
];
/// Office5's core: floor area m², volume m³, design flow kg/s.
const CORE: (f64, f64, f64) = (984.67, 2698.0, 3.6);
/// Office5's corner partitions (perimeter depth), m.
const CORNER_M: f64 = 4.57;

impl Building {
    /// A building of `floors` stacked office5 floors with each facade split into
    /// `segments_per_side` perimeter zones: n = floors·(4·segments_per_side + 1) zones,
    /// ordered floor by floor, on each floor the north, east, south and west segments and
    /// then the core. Both counts must be at least 1 (they are raised to 1 otherwise).
    pub fn generated_office(floors: usize, segments_per_side: usize) -> Self {
        let floors = floors.max(1);
        let s = segments_per_side.max(1);
        let base = Self::office5();
        let height = base.height_m;
        let per_floor = 4 * s + 1;
        let name = |f: usize, side: usize, j: usize| -> String {
            if side == 4 {
                format!("f{f}-core")
            } else if s == 1 {
                format!("f{f}-{}", SIDES[side].0)
            } else {
                format!("f{f}-{}-{j}", SIDES[side].0)
            }
        };
        let adj = |a: String, b: String, length_m: f64| Adjacency { a, b, length_m };
        let mut zones = Vec::with_capacity(floors * per_floor);
        let mut adjacency = Vec::new();
        for f in 0..floors {
            for (side, &(_, len, area, vol, az, flow)) in SIDES.iter().enumerate() {
                let k = s as f64;
                for j in 0..s {
                    zones.push(Zone {
                        name: name(f, side, j),
                        floor_area_m2: area / k,
                        volume_m3: vol / k,
                        facade_length_m: len / k,
                        facade_azimuth_deg: Some(az),
                        design_air_flow_kg_per_s: flow / k,
                    });
                }
            }
            zones.push(Zone {
                name: name(f, 4, 0),
                floor_area_m2: CORE.0,
                volume_m3: CORE.1,
                facade_length_m: 0.0,
                facade_azimuth_deg: None,
                design_air_flow_kg_per_s: CORE.2,
            });
            for (side, &(_, len, ..)) in SIDES.iter().enumerate() {
                for j in 0..s {
                    if j + 1 < s {
                        adjacency.push(adj(name(f, side, j), name(f, side, j + 1), CORNER_M));
                    }
                    adjacency.push(adj(name(f, side, j), name(f, 4, 0), len / s as f64));
                }
                // The corner with the next side, as office5's north-east … west-north.
                adjacency.push(adj(
                    name(f, side, s - 1),
                    name(f, (side + 1) % 4, 0),
                    CORNER_M,
                ));
            }
            if f > 0 {
                for z in 0..per_floor {
                    let below = &zones[(f - 1) * per_floor + z];
                    let above = &zones[f * per_floor + z];
                    adjacency.push(adj(
                        below.name.clone(),
                        above.name.clone(),
                        below.floor_area_m2 / height,
                    ));
                }
            }
        }
        Self {
            name: format!("office{}", zones.len()),
            height_m: height,
            outdoor_air_fraction: base.outdoor_air_fraction,
            zones,
            adjacency,
            construction: base.construction,
        }
    }

    /// A generated office with exactly `n` zones: n/5 stacked office5 floors when 5
    /// divides n, else one floor with (n − 1)/4 segments per side when 4 divides n − 1;
    /// `None` for other n.
    pub fn generated_with_zones(n: usize) -> Option<Self> {
        if n > 0 && n.is_multiple_of(5) {
            Some(Self::generated_office(n / 5, 1))
        } else if n > 1 && (n - 1).is_multiple_of(4) {
            Some(Self::generated_office(1, (n - 1) / 4))
        } else {
            None
        }
    }
}
