//! Direct collocation (docs/design.md §6): the Radau IIA scheme and, beside it, the generic
//! transcription that turns a model's smooth maps into NLP constraints.

pub mod radau;

pub use radau::{Radau, RadauError};
