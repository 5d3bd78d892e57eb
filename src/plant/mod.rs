//! The ground-truth plant (docs/design.md §4): two-node zones, a central cooling coil and VAV
//! reheat boxes behind smooth PI loops. The same `SmoothMap` right-hand side feeds the
//! simulator and EXMPC, so the physics exists once.

mod dynamics;
mod layout;
mod model;
mod outputs;
mod params;
mod saturation;
mod simulator;

pub use dynamics::{PlantDynamics, ValveMode};
pub use layout::PlantLayout;
pub use model::PlantModel;
pub use outputs::PlantOutputs;
pub use params::PlantParams;
pub use saturation::SmoothSaturation;
pub use simulator::{
    AirTemperatures, Disturbance, PlantDisturbance, PlantMeasurement, SimError, Simulator,
    SimulatorConfig,
};
