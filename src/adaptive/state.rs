//! The adaptive controller's saved state: everything `step` carries from one sample to the
//! next, written atomically as JSON so a restarted service resumes exactly.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::mhe::MheSnapshot;
use crate::model::LearnedModelSpec;
use crate::mpc::MpcSnapshot;

use super::{AdaptiveController, AdaptiveError, AdaptiveSettings, InputRange};

/// Version tag of the saved state (2: the identification's excitation, seed and trust
/// region joined the state; 3: the RBC's reheat switches and dwell timers; 4: the learned
/// model's data vector gained the facade irradiances, and the zone form joined the spec).
pub const ADAPTIVE_STATE_SCHEMA: &str = "lbmpc.adaptive-state/4";

/// The saved state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveState {
    /// Always `ADAPTIVE_STATE_SCHEMA`.
    pub schema: String,
    /// What wrote it.
    pub provenance: crate::Provenance,
    /// The learned model's structure.
    pub spec: LearnedModelSpec,
    /// The settings.
    pub settings: AdaptiveSettings,
    /// The seed of the multisine's phases.
    pub seed: u64,
    /// The trust region so far (see [`InputRange`]).
    pub input_range: InputRange,
    /// The estimator's state.
    pub mhe: MheSnapshot,
    /// The MPC's warm start and plan.
    pub mpc: MpcSnapshot,
    /// Samples processed.
    pub samples: usize,
    /// The input applied over the last sample.
    pub u_prev: Option<Vec<f64>>,
    /// The RBC (identification excitation and MPC fallback) with its reheat switches, so
    /// a restored controller keeps their dwell.
    pub rbc: crate::controller::Rbc,
    /// The recent plans and their prediction errors (the earned back-off; absent in states
    /// saved before it: none yet).
    #[serde(default)]
    pub prediction_errors: super::PredictionErrors,
}

fn state_error(path: &Path) -> impl Fn(String) -> AdaptiveError + '_ {
    move |message| AdaptiveError::State {
        path: path.display().to_string(),
        message,
    }
}

impl AdaptiveController {
    /// Writes the state as JSON, replacing `path` atomically and durably
    /// ([`crate::atomic_write`]): a crash while writing leaves the old state or the new one.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), AdaptiveError> {
        let path = path.as_ref();
        let err = state_error(path);
        let json = serde_json::to_string(&self.state()).map_err(|e| err(e.to_string()))?;
        crate::atomic_write::replace(path, json.as_bytes()).map_err(|e| err(e.to_string()))
    }

    /// Resumes from a file written by `save`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, AdaptiveError> {
        let path = path.as_ref();
        let err = state_error(path);
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let state: AdaptiveState = serde_json::from_str(&text)
            .map_err(|e| err(format!("line {}, column {}: {e}", e.line(), e.column())))?;
        if state.schema != ADAPTIVE_STATE_SCHEMA {
            return Err(err(format!(
                "schema `{}`, this build reads `{ADAPTIVE_STATE_SCHEMA}`",
                state.schema
            )));
        }
        Self::from_state(state)
    }
}
