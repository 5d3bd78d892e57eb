//! The learned model's structure from a building description: the same zones, partitions
//! (in the building's adjacency order) and design air flows.

use super::{LearnedModelSpec, MapForm};
use crate::building::Building;

impl LearnedModelSpec {
    /// A spec for `building` with the given map form and the other defaults. The edge order
    /// (and so the order of the partition U's in p) is the building's adjacency order.
    pub fn from_building(building: &Building, form: MapForm) -> LearnedModelSpec {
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
