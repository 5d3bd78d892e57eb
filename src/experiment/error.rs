//! Errors of an experiment run. Input errors (bad configuration, weather, building or
//! controller name) are told apart from failures during a run, so that a command-line tool
//! can exit with 2 for the first and 1 for the second.

use std::path::PathBuf;

use thiserror::Error;

use crate::building::BuildingError;
use crate::plant::SimError;
use crate::weather::WeatherError;

use super::ControllerError;

/// Why an experiment could not be set up or a controller's run stopped.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A configuration value is unusable.
    #[error("config: `{field}` = {value}: {reason}")]
    Config {
        /// Field (or command-line flag) name.
        field: &'static str,
        /// The offending value as written.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// No controller of that name is registered.
    #[error("unknown controller `{name}` (available: {})", available.join(", "))]
    UnknownController {
        /// The name asked for.
        name: String,
        /// Names that would work.
        available: Vec<String>,
    },
    /// The controller is planned but not built yet.
    #[error("controller `{name}` is not available yet: {reason} (available: {})", available.join(", "))]
    ControllerUnavailable {
        /// The name asked for.
        name: String,
        /// Why it is missing.
        reason: String,
        /// Names that would work.
        available: Vec<String>,
    },
    /// The weather could not be loaded.
    #[error(transparent)]
    Weather(#[from] WeatherError),
    /// The building description is invalid.
    #[error(transparent)]
    Building(#[from] BuildingError),
    /// The simulator refused a call.
    #[error("simulator ({context}): {source}")]
    Simulator {
        /// Phase and sample, e.g. `rbc, sample 17`.
        context: String,
        /// The simulator's error.
        source: SimError,
    },
    /// A controller's `decide` failed.
    #[error("controller `{controller}` at sample {k} (t = {t_s} s): {source}")]
    Controller {
        /// Controller name.
        controller: String,
        /// Sample index within its phase.
        k: usize,
        /// Time of the sample, s.
        t_s: f64,
        /// The controller's error.
        source: ControllerError,
    },
    /// A controller's constructor failed.
    #[error("controller `{controller}` could not be built: {source}")]
    ControllerSetup {
        /// Controller name.
        controller: String,
        /// The constructor's error.
        source: ControllerError,
    },
    /// A controller returned an input the plant cannot take.
    #[error("controller `{controller}` at sample {k}: bad decision: {reason}")]
    BadDecision {
        /// Controller name.
        controller: String,
        /// Sample index.
        k: usize,
        /// What is wrong (length, non-finite entry).
        reason: String,
    },
    /// The phase before the control period (identification or warm-up) failed.
    #[error("pre-control phase `{phase}`: {source}")]
    PreControl {
        /// Phase name.
        phase: String,
        /// Its error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// File or directory.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// A report could not be serialised.
    #[error("{}: cannot serialise: {source}", path.display())]
    Json {
        /// File being written.
        path: PathBuf,
        /// serde_json's error.
        source: serde_json::Error,
    },
}

impl ExperimentError {
    /// True for errors in what the user asked for (configuration, input files, controller
    /// names), as opposed to failures while running; a CLI exits with 2 for these.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            Self::Config { .. }
                | Self::UnknownController { .. }
                | Self::ControllerUnavailable { .. }
                | Self::Weather(_)
                | Self::Building(_)
        )
    }

    /// A configuration error for `field`.
    pub(crate) fn config(
        field: &'static str,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Self::Config {
            field,
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
