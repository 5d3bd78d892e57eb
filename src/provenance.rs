//! What produced a result: written into every report (`summary.json`, instance files).

use serde::{Deserialize, Serialize};

/// Build provenance recorded by `build.rs`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// Version of the `lbmpc` crate.
    pub crate_version: String,
    /// Git commit of the source tree, or `unknown` outside a git checkout.
    pub git_commit: String,
    /// True when tracked files had uncommitted changes at build time.
    pub git_dirty: bool,
    /// Ipopt version that pkg-config reported at build time.
    pub ipopt_version: String,
    /// The linear solver of the solves that name none ([`LinearSolver::default_for_process`]
    /// when the report was written; empty in reports from before it was recorded).
    ///
    /// [`LinearSolver::default_for_process`]: crate::nlp::LinearSolver::default_for_process
    #[serde(default)]
    pub linear_solver: String,
}

impl Provenance {
    /// The provenance of this build.
    pub fn current() -> Self {
        Self {
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: env!("LBMPC_GIT_COMMIT").to_string(),
            git_dirty: env!("LBMPC_GIT_DIRTY") == "true",
            ipopt_version: env!("LBMPC_IPOPT_VERSION").to_string(),
            linear_solver: crate::nlp::LinearSolver::default_for_process()
                .name()
                .to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ipopt_version_is_recorded() {
        let p = Provenance::current();
        assert_eq!(p.ipopt_version, ipopt_sys::IPOPT_VERSION);
        assert!(p.ipopt_version.starts_with("3."), "{}", p.ipopt_version);
    }
}
