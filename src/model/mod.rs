//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
mod hvac;
mod map;

pub use hvac::{HvacModel, HvacOutputs};
pub use map::SmoothMap;
