//! Models in the form the transcription consumes: smooth maps with analytic derivatives.

mod map;

pub use map::SmoothMap;
