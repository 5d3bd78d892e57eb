//! The service's state file: the adaptive controller's whole state, the building it was
//! identified on and the last answered sample with its reply, replaced atomically after
//! every answered sample (docs/service.md, "Crash safety").

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::adaptive::{AdaptiveState, ADAPTIVE_STATE_SCHEMA};
use crate::building::Building;

/// Version tag of the service's state file.
pub const SERVICE_STATE_SCHEMA: &str = "lbmpc.service-state/1";

/// The last answered sample: its time and the reply exactly as it was written, so a
/// repeated request (the client's retry after a crash) gets the same bytes again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Answered {
    /// The request's time, s.
    pub t_s: f64,
    /// The reply line (without its newline).
    pub reply: String,
}

/// What the state file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceState {
    /// Always [`SERVICE_STATE_SCHEMA`].
    pub schema: String,
    /// The building the controller was identified on (a state is refused for another).
    pub building: Building,
    /// The last answered sample.
    pub last_answered: Option<Answered>,
    /// The adaptive controller's state after that sample.
    pub controller: AdaptiveState,
}

/// Only the schema tag, read first so that another version is named as such.
#[derive(Deserialize)]
struct Head {
    schema: Option<serde_json::Value>,
}

impl ServiceState {
    /// Reads `path`; the error names what is wrong (not JSON, another schema, the field
    /// that does not parse).
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
        let head: Head = serde_json::from_str(&text).map_err(|e| {
            format!(
                "not a JSON object (line {}, column {}): {e}",
                e.line(),
                e.column()
            )
        })?;
        match head.schema {
            Some(serde_json::Value::String(s)) if s == SERVICE_STATE_SCHEMA => {}
            Some(other) => {
                return Err(format!(
                    "schema {other}, this build reads \"{SERVICE_STATE_SCHEMA}\""
                ))
            }
            None => return Err("no `schema` field: not a service state file".into()),
        }
        let de = &mut serde_json::Deserializer::from_str(&text);
        let state: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let inner = e.inner();
            format!(
                "field `{}` (line {}, column {}): {inner}",
                e.path(),
                inner.line(),
                inner.column()
            )
        })?;
        if state.controller.schema != ADAPTIVE_STATE_SCHEMA {
            return Err(format!(
                "controller schema `{}`, this build reads `{ADAPTIVE_STATE_SCHEMA}`",
                state.controller.schema
            ));
        }
        Ok(state)
    }

    /// Writes the state to `path` atomically and durably ([`crate::atomic_write`]).
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let json = serde_json::to_string(self).map_err(|e| e.to_string())?;
        crate::atomic_write::replace(path, json.as_bytes()).map_err(|e| e.to_string())
    }
}
