//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

pub mod check;
mod map;

pub use map::SmoothMap;
