//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
mod hvac;
pub mod learned;
mod map;
pub mod mlp;

pub use hvac::{HvacModel, HvacOutputs};
pub use learned::{
    CoolingInput, LearnedModel, LearnedModelSpec, MapForm, SupplyHold, UnknownCoolingInput,
    UnknownMapForm, UnknownZoneForm, ZoneForm, CAPPED_SETPOINT_WIDTH_K,
};
pub use map::SmoothMap;
pub use mlp::Mlp;
