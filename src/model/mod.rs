//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
mod hvac;
pub mod learned;
mod map;
pub mod mlp;

pub use hvac::{HvacModel, HvacOutputs};
pub use learned::{
    capped_setpoint_c, setpoint_for_capped_c, CoolingInput, LearnedModel, LearnedModelSpec,
    MapForm, SupplyHold, UnknownCoolingInput, UnknownMapForm, UnknownZoneForm, ZoneForm,
    CAPPED_SETPOINT_WIDTH_K,
};
pub use map::SmoothMap;
pub use mlp::Mlp;
