//! The plant's own equations as a collocation model, for the exact-model MPC (EXMPC).
//!
//! The same `PlantDynamics` and `PlantOutputs` that the simulator integrates, so the
//! physics exists once. The plant has no discrete states and no parameters; Q_other is
//! part of the disturbance vector and is zero in EXMPC's forecast (it is unmeasured).

use std::sync::Arc;

use super::{PlantDynamics, PlantOutputs, PlantParams};
use crate::model::{HvacModel, SmoothMap};
use crate::transcription::{CollocationModel, ModelDims, SharedMap};

/// A time-invariant right-hand side given the transcription's data layout [d, τ]:
/// τ is accepted and ignored.
struct IgnoreTau(PlantDynamics);

impl SmoothMap for IgnoreTau {
    fn n_in(&self) -> usize {
        self.0.n_in()
    }
    fn n_out(&self) -> usize {
        self.0.n_out()
    }
    fn n_data(&self) -> usize {
        self.0.n_data() + 1
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.0.jacobian_pattern()
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.0.hessian_pattern()
    }
    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        self.0.eval(z, &c[..c.len() - 1], y)
    }
    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        self.0.jacobian(z, &c[..c.len() - 1], values)
    }
    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        self.0.hessian(z, &c[..c.len() - 1], lambda, values)
    }
}

/// The ground-truth plant as an `HvacModel`: x_c = the 4n+2 plant states (zone air
/// temperatures first), u = [T_cs, T_zs], d = [T_amb, I_facade, Q_occ, Q_other].
#[derive(Clone)]
pub struct PlantModel {
    params: PlantParams,
    rhs: SharedMap,
    outputs: SharedMap,
}

impl PlantModel {
    /// The plant model with the given parameters.
    pub fn new(params: PlantParams) -> Self {
        Self {
            rhs: Arc::new(IgnoreTau(PlantDynamics::new(params.clone()))),
            outputs: Arc::new(PlantOutputs::new(params.clone())),
            params,
        }
    }

    /// The plant parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }
}

impl CollocationModel for PlantModel {
    fn dims(&self) -> ModelDims {
        let l = self.params.layout();
        ModelDims {
            n_xc: l.n_state(),
            n_xd: 0,
            n_u: l.n_input(),
            n_p: 0,
            n_d: l.n_data(),
        }
    }
    fn rhs(&self) -> SharedMap {
        self.rhs.clone()
    }
    fn discrete(&self) -> Option<SharedMap> {
        None
    }
    fn outputs(&self) -> SharedMap {
        self.outputs.clone()
    }
}

impl HvacModel for PlantModel {
    fn n_zones(&self) -> usize {
        self.params.layout().n
    }
}
