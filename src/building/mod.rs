//! The building as data (docs/design.md §2): zones, partitions, air flows and the plant's
//! construction constants, so that any n-zone building runs through the same plant code.

mod description;
mod generator;
pub(crate) use description::parse_json;
mod office5;
mod validation;

pub use description::{Adjacency, Building, Construction, Zone};
pub use validation::BuildingError;
