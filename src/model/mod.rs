//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
pub mod learned;
mod map;
pub mod mlp;

pub use learned::{LearnedModel, LearnedModelSpec, MapForm, SupplyHold};
pub use map::SmoothMap;
pub use mlp::Mlp;
