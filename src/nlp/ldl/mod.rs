//! This crate's sparse LDLᵀ, and its registration as Ipopt's MA27.
//!
//! [`SparseLdl`] factorises Ipopt's KKT matrices with faer's sparse LDLᵀ, dynamically
//! regularised, refined, with inertia (see [`factor`]). The [`ma27`] module exposes it
//! through the MA27 calling convention in the slot Ipopt's HSL loader keeps for MA27, so a
//! solve with [`LinearSolver::RustLdl`](super::LinearSolver::RustLdl) runs Ipopt with
//! `linear_solver ma27` and no HSL library.

pub mod factor;
pub mod ma27;

pub use factor::{
    AnalyseError, FactorError, Factorization, Inertia, Kernel, LdlSettings, Pattern, SolveInfo,
    SparseLdl,
};
