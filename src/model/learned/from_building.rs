//! The learned model's structure from a building description: the same zones, partitions
//! (in the building's adjacency order) and design air flows.

use super::{LearnedModelSpec, MapForm, ZoneForm};
use crate::building::Building;

impl LearnedModelSpec {
    /// A spec for `building` with the given map form, one node per zone (the paper's zone)
    /// and the other defaults. The edge order (and so the order of the partition U's in p)
    /// is the building's adjacency order.
    pub fn from_building(building: &Building, form: MapForm) -> LearnedModelSpec {
        Self::from_building_with(building, form, ZoneForm::OneNode)
    }

    /// As [`from_building`](Self::from_building), with the zone form too.
    pub fn from_building_with(
        building: &Building,
        form: MapForm,
        zone: ZoneForm,
    ) -> LearnedModelSpec {
        let edges = building
            .adjacency_indices()
            .iter()
            .map(|&(i, j, _)| (i.min(j), i.max(j)))
            .collect();
        let flows = building
            .zones
            .iter()
            .map(|z| z.design_air_flow_kg_per_s)
            .collect();
        let mut spec = LearnedModelSpec::new(
            building.zones.len(),
            edges,
            flows,
            building.outdoor_air_fraction,
        );
        spec.form = form;
        spec.zone = zone;
        spec.floor_areas_m2 = building.zones.iter().map(|z| z.floor_area_m2).collect();
        spec
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::LearnedModel;

    #[test]
    fn office5_gives_the_design_parameter_counts() {
        let b = Building::office5();
        let m = LearnedModel::new(LearnedModelSpec::from_building(&b, MapForm::Bounded))
            .expect("valid");
        assert_eq!(m.spec().edges.len(), 8);
        assert_eq!(m.n_params(), 134);
        assert_eq!(m.spec().flows_kg_per_s, vec![1.2, 0.9, 1.5, 0.9, 3.6]);
    }
}
