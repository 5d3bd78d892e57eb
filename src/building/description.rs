//! The serde description of a building and its construction constants.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::validation::{validate, BuildingError};

/// One thermal zone: geometry, orientation and its constant VAV air flow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Zone {
    /// Unique name, used by the adjacency list.
    pub name: String,
    /// Floor area A_f in m² (scales capacities, internal gains and Q_other).
    pub floor_area_m2: f64,
    /// Air volume V in m³ (air capacity, infiltration).
    pub volume_m3: f64,
    /// Length of exterior facade in m; 0 for an interior zone.
    pub facade_length_m: f64,
    /// Facade azimuth in degrees from south, west positive; `None` when there is no facade.
    #[serde(default)]
    pub facade_azimuth_deg: Option<f64>,
    /// Design (constant) supply air flow m_i in kg/s.
    pub design_air_flow_kg_per_s: f64,
}

impl Zone {
    /// A zone with an exterior facade exchanges heat with the outdoors (window, wall,
    /// infiltration); an interior zone does not.
    pub fn is_perimeter(&self) -> bool {
        self.facade_length_m > 0.0
    }
}

/// An interior partition between two zones, named by zone name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Adjacency {
    /// First zone's name.
    pub a: String,
    /// Second zone's name.
    pub b: String,
    /// Partition length in m (its area is length × building height).
    pub length_m: f64,
}

/// The plant's construction and equipment constants (docs/design.md §4); `Default` gives the
/// documented values. Missing JSON fields take their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Construction {
    /// Volumetric heat capacity ρc_p of air, J/(m³K).
    pub rho_cp_air_j_per_m3k: f64,
    /// Specific heat of air c_pa, J/(kg K).
    pub c_pa_j_per_kgk: f64,
    /// Air-node capacity as a multiple of the air's own (furniture lumped with the air).
    pub air_capacity_multiplier: f64,
    /// Thermal-mass capacity per m² of floor, J/(m²K).
    pub mass_capacity_j_per_m2k: f64,
    /// Air-to-mass conductance per m² of floor, W/(m²K).
    pub u_air_mass_w_per_m2k: f64,
    /// Window-to-facade area ratio.
    pub window_ratio: f64,
    /// Window U-value, W/(m²K).
    pub u_window_w_per_m2k: f64,
    /// Opaque-wall U-value (to the mass node), W/(m²K).
    pub u_wall_w_per_m2k: f64,
    /// Interior partition U-value, W/(m²K).
    pub u_partition_w_per_m2k: f64,
    /// Infiltration in air changes per hour (perimeter zones only).
    pub infiltration_ach: f64,
    /// Window solar heat gain coefficient.
    pub shgc: f64,
    /// Fraction of internal gains that goes to the air node (the rest to the mass).
    pub gain_fraction_air: f64,
    /// Fraction of transmitted solar that goes to the air node (the rest to the mass).
    pub solar_fraction_air: f64,
    /// Chilled-water temperature T_chw, °C.
    pub t_chw_c: f64,
    /// Cooling-coil effectiveness ε.
    pub coil_effectiveness: f64,
    /// Reheat coil's rated temperature rise ΔT_max, K.
    pub reheat_dt_max_k: f64,
    /// Cooling PI gain K_c, 1/K.
    pub k_c_per_k: f64,
    /// Cooling PI integral time Ti_c, s.
    pub ti_c_s: f64,
    /// Reheat PI gain K_h, 1/K.
    pub k_h_per_k: f64,
    /// Reheat PI integral time Ti_h, s.
    pub ti_h_s: f64,
    /// Sharpness β of the smooth saturation s(z).
    pub saturation_beta: f64,
    /// Back-calculation anti-windup time T_aw, s.
    pub t_aw_s: f64,
    /// Valve actuator time constant τ, s.
    pub tau_valve_s: f64,
    /// Cooling-coil efficiency η_c (P_c is thermal power / η_c).
    pub eta_c: f64,
    /// Heating-coil efficiency η_h (P_h is thermal power / η_h).
    pub eta_h: f64,
}

impl Default for Construction {
    fn default() -> Self {
        Self {
            rho_cp_air_j_per_m3k: 1.2 * 1006.0,
            c_pa_j_per_kgk: 1006.0,
            air_capacity_multiplier: 5.0,
            mass_capacity_j_per_m2k: 100e3,
            u_air_mass_w_per_m2k: 9.0,
            window_ratio: 0.33,
            u_window_w_per_m2k: 3.0,
            u_wall_w_per_m2k: 0.5,
            u_partition_w_per_m2k: 1.5,
            infiltration_ach: 0.2,
            shgc: 0.4,
            gain_fraction_air: 0.5,
            solar_fraction_air: 0.3,
            t_chw_c: 6.0,
            coil_effectiveness: 0.9,
            reheat_dt_max_k: 25.0,
            k_c_per_k: 0.15,
            ti_c_s: 300.0,
            k_h_per_k: 0.5,
            ti_h_s: 600.0,
            saturation_beta: 20.0,
            t_aw_s: 60.0,
            tau_valve_s: 60.0,
            eta_c: 1.0,
            eta_h: 1.0,
        }
    }
}

/// A building: zones (their order is the order of every zone vector), partitions,
/// outdoor-air fraction, storey height and construction constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    /// Name for reports.
    pub name: String,
    /// Storey height in m (facade and partition areas are length × height).
    pub height_m: f64,
    /// Outdoor-air fraction r_oa of the mixed air, in [0, 1].
    pub outdoor_air_fraction: f64,
    /// Zones in index order.
    pub zones: Vec<Zone>,
    /// Interior partitions (unordered zone pairs, each once).
    pub adjacency: Vec<Adjacency>,
    /// Plant constants; docs/design.md §4 defaults when omitted.
    #[serde(default)]
    pub construction: Construction,
}

/// Deserialises `json`, or (line, column, message) where the message starts with the path
/// of the offending field when there is one (`zones[0].floor_area_m2: invalid type: …`).
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(
    json: &str,
) -> Result<T, (usize, usize, String)> {
    // serde_json's text ends in " at line L column C"; the caller reports those itself.
    let bare = |e: &serde_json::Error| {
        let text = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        text.strip_suffix(&suffix)
            .map_or(text.clone(), str::to_string)
    };
    let plain = |e: serde_json::Error| (e.line(), e.column(), bare(&e));
    let mut de = serde_json::Deserializer::from_str(json);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            plain(inner)
        } else {
            (
                inner.line(),
                inner.column(),
                format!("`{path}`: {}", bare(&inner)),
            )
        }
    })?;
    // Characters after the value are an error too, as in `serde_json::from_str`.
    de.end().map_err(plain)?;
    Ok(value)
}

impl Building {
    /// Number of zones n.
    pub fn n_zones(&self) -> usize {
        self.zones.len()
    }

    /// Index of the zone called `name`.
    pub fn zone_index(&self, name: &str) -> Option<usize> {
        self.zones.iter().position(|z| z.name == name)
    }

    /// Partitions as (i, j, length_m) with zone indices; assumes a validated building.
    pub fn adjacency_indices(&self) -> Vec<(usize, usize, f64)> {
        self.adjacency
            .iter()
            .filter_map(|a| Some((self.zone_index(&a.a)?, self.zone_index(&a.b)?, a.length_m)))
            .collect()
    }

    /// Checks every rule of `BuildingError`; a building that passes runs through the plant.
    pub fn validate(&self) -> Result<(), BuildingError> {
        validate(self)
    }

    /// Parses and validates a JSON description. A JSON error names the line and column
    /// and, where serde can tell, the field's path (e.g. `zones[2].volume_m3`).
    pub fn from_json_str(json: &str) -> Result<Self, BuildingError> {
        let b: Building =
            parse_json(json).map_err(|(line, column, message)| BuildingError::Json {
                source_name: "<string>".into(),
                line,
                column,
                message,
            })?;
        b.validate()?;
        Ok(b)
    }

    /// Reads, parses and validates a JSON file.
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Self, BuildingError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| BuildingError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json_str(&text).map_err(|e| match e {
            BuildingError::Json {
                line,
                column,
                message,
                ..
            } => BuildingError::Json {
                source_name: path.display().to_string(),
                line,
                column,
                message,
            },
            other => BuildingError::InFile {
                path: path.display().to_string(),
                source: Box::new(other),
            },
        })
    }

    /// Pretty JSON of this description (round-trips through `from_json_str`).
    pub fn to_json_string(&self) -> String {
        // Serialising plain structs of strings and numbers cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
