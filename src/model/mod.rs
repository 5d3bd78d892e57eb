//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
mod map;
pub mod mlp;

pub use map::SmoothMap;
pub use mlp::Mlp;
