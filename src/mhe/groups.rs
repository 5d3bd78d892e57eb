//! Values per state group and per parameter group: the MHE's weights and floors
//! (settings) and the measurement gate's thresholds (defences) are both written in them,
//! so they live in this leaf that both import (docs/design.md §7).

use serde::{Deserialize, Serialize};

use crate::model::learned::ParamGroup;

/// One value per state group: zone temperatures, cooling supply T_sc, reheat supplies T_sh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateWeights {
    /// Zone temperatures T_z,i.
    pub zone: f64,
    /// Cooling-coil supply temperature T_sc.
    pub t_sc: f64,
    /// Reheat supply temperatures T_sh,i.
    pub t_sh: f64,
}

impl StateWeights {
    /// The same value for every group.
    pub fn uniform(v: f64) -> Self {
        Self {
            zone: v,
            t_sc: v,
            t_sh: v,
        }
    }

    /// The value for state index `s` of x = [T_z (n), T_sc, T_sh (n)].
    pub fn for_state(&self, s: usize, n_zones: usize) -> f64 {
        if s < n_zones {
            self.zone
        } else if s == n_zones {
            self.t_sc
        } else {
            self.t_sh
        }
    }

    pub(super) fn values(&self) -> [f64; 3] {
        [self.zone, self.t_sc, self.t_sh]
    }
}

/// One value per parameter group (capacitances, conductances, apertures, network weights).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroupValues {
    /// Zone capacitances C_i.
    pub capacitance: f64,
    /// Partition and ambient conductances U.
    pub conductance: f64,
    /// Solar apertures A_i.
    pub aperture: f64,
    /// Network weights.
    pub network: f64,
}

impl GroupValues {
    /// The value of a group.
    pub fn get(&self, g: ParamGroup) -> f64 {
        match g {
            ParamGroup::Capacitance => self.capacitance,
            ParamGroup::Conductance => self.conductance,
            ParamGroup::Aperture => self.aperture,
            ParamGroup::Network => self.network,
        }
    }

    pub(super) fn values(&self) -> [f64; 4] {
        [
            self.capacitance,
            self.conductance,
            self.aperture,
            self.network,
        ]
    }
}
