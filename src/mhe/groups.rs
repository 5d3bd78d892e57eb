//! Values per state group and per parameter group: the MHE's weights and floors
//! (settings) and the measurement gate's thresholds (defences) are both written in them,
//! so they live in this leaf that both import (docs/design.md §7).

use serde::{Deserialize, Serialize};

use crate::model::learned::{ParamGroup, StateKind};

fn one() -> f64 {
    1.0
}

/// One value per state group: zone temperatures, the two-node zone's mass temperatures,
/// cooling supply T_sc, reheat supplies T_sh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateWeights {
    /// Zone temperatures T_z,i.
    pub zone: f64,
    /// Mass temperatures T_m,i (two-node zone; unmeasured, so unused in Pv and the gate).
    /// Absent in settings saved before the two-node zone: 1.
    #[serde(default = "one")]
    pub mass: f64,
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
            mass: v,
            t_sc: v,
            t_sh: v,
        }
    }

    /// The value for a kind of state.
    pub fn for_kind(&self, kind: StateKind) -> f64 {
        match kind {
            StateKind::Zone => self.zone,
            StateKind::Mass => self.mass,
            StateKind::CoolingSupply => self.t_sc,
            StateKind::ReheatSupply => self.t_sh,
        }
    }

    /// The value for entry j of the measurement y = [T_z (n), T_sc, T_sh (n)].
    pub fn for_measured(&self, j: usize, n_zones: usize) -> f64 {
        if j < n_zones {
            self.zone
        } else if j == n_zones {
            self.t_sc
        } else {
            self.t_sh
        }
    }

    pub(super) fn values(&self) -> [f64; 4] {
        [self.zone, self.mass, self.t_sc, self.t_sh]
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
    /// Mass capacitances C_m,i (two-node zone; absent in settings saved before it: 1).
    #[serde(default = "one")]
    pub mass_capacitance: f64,
    /// Air–mass conductances U_am,i (two-node zone; absent before it: 1).
    #[serde(default = "one")]
    pub mass_coupling: f64,
    /// Shares f_q,i of the internal gains reaching the air (two-node zone; absent before
    /// it: 1).
    #[serde(default = "one")]
    pub gain_share: f64,
}

impl GroupValues {
    /// The value of a group.
    pub fn get(&self, g: ParamGroup) -> f64 {
        match g {
            ParamGroup::Capacitance => self.capacitance,
            ParamGroup::Conductance => self.conductance,
            ParamGroup::Aperture => self.aperture,
            ParamGroup::Network => self.network,
            ParamGroup::MassCapacitance => self.mass_capacitance,
            ParamGroup::MassCoupling => self.mass_coupling,
            ParamGroup::GainShare => self.gain_share,
        }
    }

    /// The value of a group, to set.
    pub fn get_mut(&mut self, g: ParamGroup) -> &mut f64 {
        match g {
            ParamGroup::Capacitance => &mut self.capacitance,
            ParamGroup::Conductance => &mut self.conductance,
            ParamGroup::Aperture => &mut self.aperture,
            ParamGroup::Network => &mut self.network,
            ParamGroup::MassCapacitance => &mut self.mass_capacitance,
            ParamGroup::MassCoupling => &mut self.mass_coupling,
            ParamGroup::GainShare => &mut self.gain_share,
        }
    }

    pub(super) fn values(&self) -> [f64; 7] {
        [
            self.capacitance,
            self.conductance,
            self.aperture,
            self.network,
            self.mass_capacitance,
            self.mass_coupling,
            self.gain_share,
        ]
    }
}
