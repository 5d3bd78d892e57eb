//! Validation of a building description: every error names the zone, field and value.

use std::collections::HashSet;

use thiserror::Error;

use super::Building;

/// Why a building description was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildingError {
    /// The file could not be read.
    #[error("cannot read building file {path}: {message}")]
    Io {
        /// File path.
        path: String,
        /// OS error text.
        message: String,
    },
    /// The JSON did not parse into a building.
    #[error("{source_name}:{line}:{column}: invalid building JSON: {message}")]
    Json {
        /// File path or `<string>`.
        source_name: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A building needs at least one zone.
    #[error("building has no zones")]
    NoZones,
    /// Two zones share a name.
    #[error("duplicate zone name `{name}` (zones {first} and {second})")]
    DuplicateZoneName {
        /// The repeated name.
        name: String,
        /// Index of the first zone with it.
        first: usize,
        /// Index of the second.
        second: usize,
    },
    /// A number is NaN or infinite.
    #[error("{location}: field `{field}` is not finite ({value})")]
    NonFinite {
        /// Zone, adjacency or `building`/`construction`.
        location: String,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A quantity that must be positive is not.
    #[error("{location}: field `{field}` must be > 0, got {value}")]
    NonPositive {
        /// Zone, adjacency or `building`/`construction`.
        location: String,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A quantity that must be non-negative is negative.
    #[error("{location}: field `{field}` must be >= 0, got {value}")]
    Negative {
        /// Zone or `construction`.
        location: String,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A fraction lies outside [0, 1].
    #[error("{location}: field `{field}` must lie in [0, 1], got {value}")]
    FractionOutOfRange {
        /// `building` or `construction`.
        location: String,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A facade zone without an azimuth (needed for its irradiance).
    #[error("zone `{zone}`: facade length {facade_length_m} m but no facade_azimuth_deg")]
    MissingAzimuth {
        /// Zone name.
        zone: String,
        /// Its facade length.
        facade_length_m: f64,
    },
    /// An adjacency names a zone that does not exist.
    #[error("adjacency {index}: unknown zone `{zone}`")]
    UnknownZone {
        /// Index in the adjacency list.
        index: usize,
        /// The unknown name.
        zone: String,
    },
    /// A zone adjacent to itself.
    #[error("adjacency {index}: zone `{zone}` is adjacent to itself")]
    SelfAdjacency {
        /// Index in the adjacency list.
        index: usize,
        /// The zone.
        zone: String,
    },
    /// The same unordered pair listed twice.
    #[error("adjacency {index}: pair `{a}`-`{b}` already listed at adjacency {first}")]
    DuplicateAdjacency {
        /// Index of the repeat.
        index: usize,
        /// First zone.
        a: String,
        /// Second zone.
        b: String,
        /// Index of the first listing.
        first: usize,
    },
    /// A zone with neither a partition nor a facade has no thermal path to any other node.
    #[error("zone `{zone}` has no partition and no facade: no thermal path to any other node")]
    IsolatedZone {
        /// Zone name.
        zone: String,
    },
    /// A validation error of the description read from `path` (the file named in front).
    #[error("{path}: {source}")]
    InFile {
        /// File path.
        path: String,
        /// What is wrong in it (never itself `InFile`, `Io` or `Json`).
        source: Box<BuildingError>,
    },
}

impl BuildingError {
    /// The error without the file it came from (`InFile`'s inner error, else itself).
    pub fn without_file(&self) -> &BuildingError {
        match self {
            BuildingError::InFile { source, .. } => source,
            other => other,
        }
    }
}

fn finite(location: &str, field: &'static str, value: f64) -> Result<(), BuildingError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(BuildingError::NonFinite {
            location: location.into(),
            field,
            value,
        })
    }
}

fn positive(location: &str, field: &'static str, value: f64) -> Result<(), BuildingError> {
    finite(location, field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(BuildingError::NonPositive {
            location: location.into(),
            field,
            value,
        })
    }
}

fn non_negative(location: &str, field: &'static str, value: f64) -> Result<(), BuildingError> {
    finite(location, field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(BuildingError::Negative {
            location: location.into(),
            field,
            value,
        })
    }
}

fn fraction(location: &str, field: &'static str, value: f64) -> Result<(), BuildingError> {
    finite(location, field, value)?;
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(BuildingError::FractionOutOfRange {
            location: location.into(),
            field,
            value,
        })
    }
}

/// Checks a building; see `BuildingError` for the rules.
pub(super) fn validate(b: &Building) -> Result<(), BuildingError> {
    if b.zones.is_empty() {
        return Err(BuildingError::NoZones);
    }
    positive("building", "height_m", b.height_m)?;
    fraction("building", "outdoor_air_fraction", b.outdoor_air_fraction)?;
    validate_construction(b)?;

    for (i, z) in b.zones.iter().enumerate() {
        if let Some(first) = b.zones[..i].iter().position(|o| o.name == z.name) {
            return Err(BuildingError::DuplicateZoneName {
                name: z.name.clone(),
                first,
                second: i,
            });
        }
        let loc = format!("zone `{}`", z.name);
        positive(&loc, "floor_area_m2", z.floor_area_m2)?;
        positive(&loc, "volume_m3", z.volume_m3)?;
        non_negative(&loc, "facade_length_m", z.facade_length_m)?;
        positive(&loc, "design_air_flow_kg_per_s", z.design_air_flow_kg_per_s)?;
        match z.facade_azimuth_deg {
            Some(az) => finite(&loc, "facade_azimuth_deg", az)?,
            None if z.is_perimeter() => {
                return Err(BuildingError::MissingAzimuth {
                    zone: z.name.clone(),
                    facade_length_m: z.facade_length_m,
                })
            }
            None => {}
        }
    }

    let mut seen: Vec<(usize, usize)> = Vec::with_capacity(b.adjacency.len());
    let mut connected: HashSet<usize> = HashSet::new();
    for (index, a) in b.adjacency.iter().enumerate() {
        let ia = b
            .zone_index(&a.a)
            .ok_or_else(|| BuildingError::UnknownZone {
                index,
                zone: a.a.clone(),
            })?;
        let ib = b
            .zone_index(&a.b)
            .ok_or_else(|| BuildingError::UnknownZone {
                index,
                zone: a.b.clone(),
            })?;
        if ia == ib {
            return Err(BuildingError::SelfAdjacency {
                index,
                zone: a.a.clone(),
            });
        }
        let key = (ia.min(ib), ia.max(ib));
        if let Some(first) = seen.iter().position(|&k| k == key) {
            return Err(BuildingError::DuplicateAdjacency {
                index,
                a: a.a.clone(),
                b: a.b.clone(),
                first,
            });
        }
        seen.push(key);
        positive(&format!("adjacency {index}"), "length_m", a.length_m)?;
        connected.insert(ia);
        connected.insert(ib);
    }

    for (i, z) in b.zones.iter().enumerate() {
        if !z.is_perimeter() && !connected.contains(&i) {
            return Err(BuildingError::IsolatedZone {
                zone: z.name.clone(),
            });
        }
    }
    Ok(())
}

fn validate_construction(b: &Building) -> Result<(), BuildingError> {
    let c = &b.construction;
    let loc = "construction";
    for (field, v) in [
        ("rho_cp_air_j_per_m3k", c.rho_cp_air_j_per_m3k),
        ("c_pa_j_per_kgk", c.c_pa_j_per_kgk),
        ("air_capacity_multiplier", c.air_capacity_multiplier),
        ("mass_capacity_j_per_m2k", c.mass_capacity_j_per_m2k),
        ("u_air_mass_w_per_m2k", c.u_air_mass_w_per_m2k),
        ("reheat_dt_max_k", c.reheat_dt_max_k),
        ("k_c_per_k", c.k_c_per_k),
        ("ti_c_s", c.ti_c_s),
        ("k_h_per_k", c.k_h_per_k),
        ("ti_h_s", c.ti_h_s),
        ("saturation_beta", c.saturation_beta),
        ("t_aw_s", c.t_aw_s),
        ("tau_valve_s", c.tau_valve_s),
        ("eta_c", c.eta_c),
        ("eta_h", c.eta_h),
    ] {
        positive(loc, field, v)?;
    }
    for (field, v) in [
        ("u_window_w_per_m2k", c.u_window_w_per_m2k),
        ("u_wall_w_per_m2k", c.u_wall_w_per_m2k),
        ("u_partition_w_per_m2k", c.u_partition_w_per_m2k),
        ("infiltration_ach", c.infiltration_ach),
    ] {
        non_negative(loc, field, v)?;
    }
    for (field, v) in [
        ("window_ratio", c.window_ratio),
        ("shgc", c.shgc),
        ("gain_fraction_air", c.gain_fraction_air),
        ("solar_fraction_air", c.solar_fraction_air),
        ("coil_effectiveness", c.coil_effectiveness),
    ] {
        fraction(loc, field, v)?;
    }
    finite(loc, "t_chw_c", c.t_chw_c)
}
