//! Controllers by name: the runner asks the registry for a fresh controller for each
//! run. The baselines are built in; the MPCs register their constructors here, and names
//! that are planned but not built yet give a clear "not available yet" error.

use crate::controller::RbcKind;
use crate::plant::PlantParams;

use super::{ControllerError, ExperimentError, RbcController, Site, SupervisoryController};

/// What a controller's constructor gets: the shared environment, the plant parameters
/// (EXMPC uses them), the sample time, the seed and what the pre-control phase handed on.
pub struct ControllerSetup<'a> {
    /// Weather, schedules and building.
    pub env: &'a Site,
    /// The ground-truth plant's parameters.
    pub plant_params: &'a PlantParams,
    /// Sample time Δt, s.
    pub dt_s: f64,
    /// The experiment's seed (for controllers with random initialisation).
    pub seed: u64,
    /// The adaptive controller the identification phase handed on, if it ran.
    pub handoff: Option<&'a crate::adaptive::AdaptiveController>,
    /// Where the optimising controllers write their problem instances, if asked to.
    pub dump_instances: Option<&'a super::InstanceDump>,
}

/// Builds a controller for one run.
pub type ControllerConstructor =
    Box<dyn FnMut(&ControllerSetup<'_>) -> Result<Box<dyn SupervisoryController>, ControllerError>>;

/// Named controller constructors, plus names that are planned but not available yet.
pub struct ControllerRegistry {
    entries: Vec<(String, ControllerConstructor)>,
    planned: Vec<(String, String)>,
    /// Names whose constructors read [`ControllerSetup::handoff`].
    handoff_users: Vec<String>,
}

impl Default for ControllerRegistry {
    fn default() -> Self {
        Self::with_baselines()
    }
}

impl ControllerRegistry {
    /// A registry without controllers.
    pub fn empty() -> Self {
        Self {
            entries: Vec::new(),
            planned: Vec::new(),
            handoff_users: Vec::new(),
        }
    }

    /// `rbc` (the paper's rule), `rbc-reset`, `exmpc` and `lbmpc`.
    pub fn with_baselines() -> Self {
        let mut r = Self::empty();
        for kind in [RbcKind::Paper, RbcKind::Reset] {
            let name = RbcController::new(kind, 0).name().to_string();
            r.register(
                name,
                Box::new(move |s: &ControllerSetup<'_>| {
                    Ok(Box::new(RbcController::new(kind, s.env.n_zones()))
                        as Box<dyn SupervisoryController>)
                }),
            );
        }
        r.register(
            "exmpc",
            Box::new(|s: &ControllerSetup<'_>| {
                Ok(Box::new(super::ExmpcController::new(
                    s,
                    crate::mpc::MpcSettings::default(),
                )?) as Box<dyn SupervisoryController>)
            }),
        );
        r.register_using_handoff(
            "lbmpc",
            Box::new(|s: &ControllerSetup<'_>| {
                Ok(Box::new(super::LbmpcController::new(
                    s,
                    super::LbmpcController::default_settings(),
                )?) as Box<dyn SupervisoryController>)
            }),
        );
        r
    }

    /// Registers (or replaces) a controller; a planned name becomes available.
    pub fn register(&mut self, name: impl Into<String>, constructor: ControllerConstructor) {
        let name = name.into();
        self.planned.retain(|(n, _)| *n != name);
        self.handoff_users.retain(|n| *n != name);
        match self.entries.iter_mut().find(|(n, _)| *n == name) {
            Some(e) => e.1 = constructor,
            None => self.entries.push((name, constructor)),
        }
    }

    /// As [`register`](Self::register), for a controller built from the identification
    /// phase's hand-off: a run with it needs the phase's estimates, a run without may skip
    /// them (see [`ExperimentConfig::skip_unused_estimates`](super::ExperimentConfig)).
    pub fn register_using_handoff(
        &mut self,
        name: impl Into<String>,
        constructor: ControllerConstructor,
    ) {
        let name = name.into();
        self.register(name.clone(), constructor);
        self.handoff_users.push(name);
    }

    /// Whether controller `name` is built from the identification phase's hand-off.
    pub fn uses_handoff(&self, name: &str) -> bool {
        self.handoff_users.iter().any(|n| n == name)
    }

    /// Marks `name` as planned: asking for it says why it is missing.
    pub fn plan(&mut self, name: impl Into<String>, reason: impl Into<String>) {
        let name = name.into();
        if !self.entries.iter().any(|(n, _)| *n == name) {
            self.planned.push((name, reason.into()));
        }
    }

    /// Names of the available controllers, in registration order.
    pub fn names(&self) -> Vec<String> {
        self.entries.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Ok if `name` can be built; otherwise the error naming it and what is available.
    pub fn check(&self, name: &str) -> Result<(), ExperimentError> {
        if self.entries.iter().any(|(n, _)| n == name) {
            return Ok(());
        }
        let available = self.names();
        match self.planned.iter().find(|(n, _)| n == name) {
            Some((_, reason)) => Err(ExperimentError::ControllerUnavailable {
                name: name.into(),
                reason: reason.clone(),
                available,
            }),
            None => Err(ExperimentError::UnknownController {
                name: name.into(),
                available,
            }),
        }
    }

    /// A fresh controller `name`.
    pub fn create(
        &mut self,
        name: &str,
        setup: &ControllerSetup<'_>,
    ) -> Result<Box<dyn SupervisoryController>, ExperimentError> {
        let Some(ctor) = self
            .entries
            .iter_mut()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c)
        else {
            return Err(self.check(name).err().unwrap_or_else(|| {
                ExperimentError::UnknownController {
                    name: name.into(),
                    available: Vec::new(),
                }
            }));
        };
        ctor(setup).map_err(|source| ExperimentError::ControllerSetup {
            controller: name.into(),
            source,
        })
    }
}
