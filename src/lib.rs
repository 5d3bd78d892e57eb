//! # lbmpc
//!
//! Learning-based model predictive control of building HVAC (Mostafavi et al., IFAC CPHS
//! 2022): a lumped RC zone model plus small neural networks for the unknown supply-air
//! dynamics, identified online by moving horizon estimation, and an economic MPC that uses
//! the freshly identified model. Both are Radau-collocated NLPs solved by Ipopt.
//!
//! The technical reference is `docs/design.md` of the project; symbols and units follow it.

pub mod adaptive;
pub mod atomic_write;
pub mod building;
pub mod collocation;
pub mod controller;
pub mod excitation;
pub mod experiment;
#[cfg(feature = "figures")]
pub mod graphics;
pub mod identification;
pub mod mhe;
pub mod model;
pub mod mpc;
mod nan_as_null;
pub mod nlp;
pub mod plant;
pub mod provenance;
pub mod schedule;
pub mod service;
pub mod site;
pub mod transcription;
pub mod weather;

pub use provenance::Provenance;

/// The README's Rust examples, compiled with the doctests so the embedding example stays
/// true to the API.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
