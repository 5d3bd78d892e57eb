//! Self-contained MPC problem instances as JSON: everything that defines the NLP, and after
//! a solve its solution, so that any solve of a run can be replayed, benchmarked and its
//! derivatives checked (`examples/solve_instance.rs`). Schema: `docs/instances.md`.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{EconomicMpc, MpcError, MpcForecast, MpcInput, MpcSettings, MpcStep};
use crate::building::{Building, BuildingError};
use crate::model::learned::LearnedModelError;
use crate::model::{HvacModel, LearnedModel, LearnedModelSpec};
use crate::nlp::{
    ipopt_derivative_test, DerivativeTestOrder, IpoptDerivativeReport, IpoptDerivativeTest, Nlp,
    SolveError, WarmStart,
};
use crate::plant::{PlantModel, PlantParams};
use crate::Provenance;

/// Version tag of the instance schema; bumped on any incompatible change.
pub const MPC_INSTANCE_SCHEMA: &str = "lbmpc.mpc-instance/1";

/// Which model the MPC optimises over.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ModelKind {
    /// The plant's own equations (EXMPC), built from the instance's building.
    Plant,
    /// The learned RC-plus-MLP model (LBMPC) with this structure.
    Learned {
        /// Structure of the learned model.
        spec: LearnedModelSpec,
    },
}

/// The state and data of the solve (the `MpcInput` of the step, owned).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstanceInput {
    /// Time of the sample t_k, s since 1 January 00:00 (informational).
    pub t_s: f64,
    /// Continuous states at t_k.
    pub xc: Vec<f64>,
    /// Discrete states at t_k.
    pub xd: Vec<f64>,
    /// Model parameters (empty for the plant model).
    pub params: Vec<f64>,
    /// Previous input u_{k−1}.
    pub u_prev: Vec<f64>,
    /// Forecast at nodes 0..=N.
    pub forecast: MpcForecast,
}

/// What a solve of the instance gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstanceSolution {
    /// Objective (kWh-equivalent); NaN after a failed solve, written as `null`.
    #[serde(deserialize_with = "nan_if_null")]
    pub objective: f64,
    /// The first input u_k.
    pub u: Option<Vec<f64>>,
    /// Planned inputs over the horizon.
    pub plan: Vec<Vec<f64>>,
    /// Ipopt status, as `Debug` text of `SolveStatus`.
    pub status: String,
    /// Raw Ipopt code.
    pub ipopt_code: i32,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Wall time of the step, ms.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_time_ms: f64,
    /// Whether it was warm-started.
    pub warm: bool,
}

/// serde_json writes NaN as `null`; read it back as NaN (for recorded results only: inputs
/// must be numbers).
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl From<&MpcStep> for InstanceSolution {
    fn from(s: &MpcStep) -> Self {
        Self {
            objective: s.objective,
            u: s.u.clone(),
            plan: s.plan.clone(),
            status: format!("{:?}", s.status),
            ipopt_code: s.ipopt_code,
            iterations: s.iterations,
            wall_time_ms: s.wall_time.as_secs_f64() * 1e3,
            warm: s.warm,
        }
    }
}

/// One MPC problem instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MpcInstance {
    /// Always `MPC_INSTANCE_SCHEMA`.
    pub schema: String,
    /// What wrote it.
    pub provenance: Provenance,
    /// The building (zones, adjacency, construction constants of the plant).
    pub building: Building,
    /// The model.
    pub model: ModelKind,
    /// Horizon, degree, weights, bounds and Ipopt options.
    pub settings: MpcSettings,
    /// State, parameters, previous input and forecast.
    pub input: InstanceInput,
    /// The warm start the solve began from (already shifted), if it was warm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<WarmStart>,
    /// The solve's result, when the instance was written after a solve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solution: Option<InstanceSolution>,
}

/// Why an instance could not be read or rebuilt.
#[derive(Debug, thiserror::Error)]
pub enum InstanceError {
    /// The file could not be read or written.
    #[error("instance {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The JSON does not match the schema.
    #[error("instance {path}: line {line}, column {column}: {message}")]
    Json {
        /// The file.
        path: String,
        /// Line of the error.
        line: usize,
        /// Column of the error.
        column: usize,
        /// What serde said.
        message: String,
    },
    /// A schema this version cannot read.
    #[error("instance {path}: schema `{found}`, this build reads `{MPC_INSTANCE_SCHEMA}`")]
    Schema {
        /// The file.
        path: String,
        /// The schema found.
        found: String,
    },
    /// A value of the instance is unusable or inconsistent with the rest.
    #[error("instance {path}: `{field}` = {value}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The field, as a JSON path (e.g. `input.xc`, `settings.horizon`).
        field: String,
        /// The offending value (or its length).
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The recorded warm start does not fit the NLP of the instance's settings.
    #[error("`{field}` has {got} entries, the NLP of the instance's settings needs {want}")]
    WarmStartShape {
        /// Which vector.
        field: &'static str,
        /// Its length.
        got: usize,
        /// The NLP's.
        want: usize,
    },
    /// The instance's building is invalid.
    #[error("instance {path}: `building`: {source}")]
    InvalidBuilding {
        /// The file.
        path: String,
        /// What is wrong with the building.
        source: BuildingError,
    },
    /// The instance's learned-model spec is invalid.
    #[error("instance {path}: `model.spec`: {source}")]
    InvalidModel {
        /// The file.
        path: String,
        /// What is wrong with the spec.
        source: LearnedModelError,
    },
    /// The building is invalid.
    #[error(transparent)]
    Building(#[from] BuildingError),
    /// The learned model's spec is invalid.
    #[error(transparent)]
    Learned(#[from] LearnedModelError),
    /// The MPC could not be built or loaded (shapes, non-finite values).
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// Ipopt's derivative checker could not run.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

impl MpcInstance {
    /// An instance of one MPC step: the data of `input` at time `t_s`, the warm start the
    /// step began from (if warm) and its result (if solved).
    pub fn new(
        building: &Building,
        model: ModelKind,
        settings: &MpcSettings,
        t_s: f64,
        input: &MpcInput<'_>,
        warm_start: Option<&WarmStart>,
        solution: Option<&MpcStep>,
    ) -> Self {
        Self {
            schema: MPC_INSTANCE_SCHEMA.to_string(),
            provenance: Provenance::current(),
            building: building.clone(),
            model,
            settings: settings.clone(),
            input: InstanceInput {
                t_s,
                xc: input.xc.to_vec(),
                xd: input.xd.to_vec(),
                params: input.params.to_vec(),
                u_prev: input.u_prev.to_vec(),
                forecast: input.forecast.clone(),
            },
            warm_start: warm_start.cloned(),
            solution: solution.map(InstanceSolution::from),
        }
    }

    /// Reads and checks an instance file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, InstanceError> {
        let path = path.as_ref();
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| InstanceError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_json(&text, &p)
    }

    /// Parses an instance and checks it ([`MpcInstance::validate`]); `origin` names it in
    /// errors. JSON errors name the line, the column and the field's path.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, InstanceError> {
        let inst: MpcInstance =
            crate::building::parse_json(text).map_err(|(line, column, message)| {
                InstanceError::Json {
                    path: origin.to_string(),
                    line,
                    column,
                    message,
                }
            })?;
        if inst.schema != MPC_INSTANCE_SCHEMA {
            return Err(InstanceError::Schema {
                path: origin.to_string(),
                found: inst.schema,
            });
        }
        inst.validate(origin)?;
        Ok(inst)
    }

    /// Checks everything that can be checked without Ipopt: the building, the model spec,
    /// the settings (sizes, finite weights and bounds), and every input's shape against the
    /// model and the horizon, with finite values; the warm start's lengths are checked
    /// against the NLP by [`MpcInstance::solve`]. `origin` names the instance in errors.
    pub fn validate(&self, origin: &str) -> Result<(), InstanceError> {
        let bad = |field: &str, value: String, reason: &str| InstanceError::Invalid {
            path: origin.to_string(),
            field: field.to_string(),
            value,
            reason: reason.to_string(),
        };
        self.building
            .validate()
            .map_err(|source| InstanceError::InvalidBuilding {
                path: origin.to_string(),
                source,
            })?;
        let model: Arc<dyn HvacModel> = match &self.model {
            ModelKind::Plant => Arc::new(PlantModel::new(
                PlantParams::from_building(&self.building).map_err(|source| {
                    InstanceError::InvalidBuilding {
                        path: origin.to_string(),
                        source,
                    }
                })?,
            )),
            ModelKind::Learned { spec } => {
                if spec.n_zones != self.building.n_zones() {
                    return Err(bad(
                        "model.spec.n_zones",
                        spec.n_zones.to_string(),
                        &format!("the building has {} zones", self.building.n_zones()),
                    ));
                }
                Arc::new(LearnedModel::new(spec.clone()).map_err(|source| {
                    InstanceError::InvalidModel {
                        path: origin.to_string(),
                        source,
                    }
                })?)
            }
        };

        let st = &self.settings;
        if let Err(e) = st.validate() {
            return Err(match e {
                MpcError::Setting {
                    field,
                    value,
                    reason,
                } => bad(&format!("settings.{field}"), value, &reason),
                other => bad("settings", String::new(), &other.to_string()),
            });
        }
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(field, v.to_string(), "must be finite"))
            }
        };
        let interval = |field: &str, (lo, hi): (f64, f64)| {
            if lo.is_finite() && hi.is_finite() && lo <= hi {
                Ok(())
            } else {
                Err(bad(
                    field,
                    format!("[{lo}, {hi}]"),
                    "must be finite with lo <= hi",
                ))
            }
        };

        let inp = &self.input;
        finite("input.t_s", inp.t_s)?;
        let dims = model.dims();
        let vector = |field: &str, v: &[f64], want: usize| {
            if v.len() != want {
                return Err(bad(
                    field,
                    format!("{} entries", v.len()),
                    &format!("the {} model needs {want}", self.model_name()),
                ));
            }
            match v.iter().position(|x| !x.is_finite()) {
                Some(i) => Err(bad(
                    &format!("{field}[{i}]"),
                    v[i].to_string(),
                    "must be finite",
                )),
                None => Ok(()),
            }
        };
        vector("input.xc", &inp.xc, dims.n_xc)?;
        vector("input.xd", &inp.xd, dims.n_xd)?;
        vector("input.params", &inp.params, dims.n_p)?;
        vector("input.u_prev", &inp.u_prev, dims.n_u)?;
        let f = &inp.forecast;
        let nodes = st.horizon + 1;
        for (field, len) in [
            ("input.forecast.disturbances", f.disturbances.len()),
            ("input.forecast.comfort_c", f.comfort_c.len()),
            ("input.forecast.t_sc_upper_c", f.t_sc_upper_c.len()),
        ] {
            if len != nodes {
                return Err(bad(
                    field,
                    format!("{len} nodes"),
                    &format!("settings.horizon = {} needs {nodes} (N + 1)", st.horizon),
                ));
            }
        }
        for (k, d) in f.disturbances.iter().enumerate() {
            vector(&format!("input.forecast.disturbances[{k}]"), d, dims.n_d)?;
        }
        for (k, &band) in f.comfort_c.iter().enumerate() {
            interval(&format!("input.forecast.comfort_c[{k}]"), band)?;
        }
        for (k, &t) in f.t_sc_upper_c.iter().enumerate() {
            let field = format!("input.forecast.t_sc_upper_c[{k}]");
            finite(&field, t)?;
            if k > 0 && t < st.t_sc_min_c {
                return Err(bad(
                    &field,
                    t.to_string(),
                    &format!("below settings.t_sc_min_c = {}", st.t_sc_min_c),
                ));
            }
        }
        Ok(())
    }

    /// Writes the instance as pretty JSON.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), InstanceError> {
        let path = path.as_ref();
        let json = serde_json::to_string_pretty(self).expect("instances serialise");
        std::fs::write(path, json).map_err(|source| InstanceError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Cuts the horizon to `n` samples (for checks too slow at full size); drops the warm
    /// start and the solution, which no longer fit.
    pub fn truncate_horizon(&mut self, n: usize) {
        let n = n.clamp(1, self.settings.horizon);
        self.settings.horizon = n;
        let f = &mut self.input.forecast;
        f.disturbances.truncate(n + 1);
        f.comfort_c.truncate(n + 1);
        f.t_sc_upper_c.truncate(n + 1);
        self.warm_start = None;
        self.solution = None;
    }

    /// Ipopt's derivative checker (`order`) on the instance cut to `horizon` samples, at its
    /// cold-start point. Ipopt 3.11's tests grow quadratically with the size (minutes at a
    /// few thousand variables), hence the cut; `lbmpc::nlp::check_derivatives` covers the
    /// full size.
    pub fn ipopt_derivative_check(
        &self,
        horizon: usize,
        order: DerivativeTestOrder,
    ) -> Result<IpoptDerivativeReport, InstanceError> {
        let mut cut = self.clone();
        cut.truncate_horizon(horizon);
        let mut mpc = cut.build_mpc()?;
        mpc.load_with_cold_guess(&cut.mpc_input())?;
        let nlp = &mut mpc.problem_mut().nlp;
        let x = nlp.initial_point();
        let test = IpoptDerivativeTest {
            order,
            ..IpoptDerivativeTest::default()
        };
        Ok(ipopt_derivative_test(nlp, &x, &cut.settings.ipopt, &test)?)
    }

    /// "plant" or "learned".
    pub fn model_name(&self) -> &'static str {
        match self.model {
            ModelKind::Plant => "plant",
            ModelKind::Learned { .. } => "learned",
        }
    }

    /// The model the instance names.
    pub fn build_model(&self) -> Result<Arc<dyn HvacModel>, InstanceError> {
        Ok(match &self.model {
            ModelKind::Plant => {
                Arc::new(PlantModel::new(PlantParams::from_building(&self.building)?))
            }
            ModelKind::Learned { spec } => Arc::new(LearnedModel::new(spec.clone())?),
        })
    }

    /// A fresh MPC for the instance (its NLP built once).
    pub fn build_mpc(&self) -> Result<EconomicMpc, InstanceError> {
        Ok(EconomicMpc::new(
            self.build_model()?,
            self.settings.clone(),
        )?)
    }

    /// The step input of the instance.
    pub fn mpc_input(&self) -> MpcInput<'_> {
        MpcInput {
            xc: &self.input.xc,
            xd: &self.input.xd,
            params: &self.input.params,
            u_prev: &self.input.u_prev,
            forecast: &self.input.forecast,
        }
    }

    /// Solves the instance once with a new MPC, from its warm start if `warm` and it has one.
    pub fn solve(&self, warm: bool) -> Result<MpcStep, InstanceError> {
        let mut mpc = self.build_mpc()?;
        if warm {
            if let Some(w) = &self.warm_start {
                let dims = mpc.problem().nlp.dims();
                for (field, v, want) in [
                    ("warm_start.x", &w.x, dims.n_vars),
                    ("warm_start.lambda", &w.lambda, dims.n_cons),
                    ("warm_start.z_lower", &w.z_lower, dims.n_vars),
                    ("warm_start.z_upper", &w.z_upper, dims.n_vars),
                ] {
                    if v.len() != want {
                        return Err(InstanceError::WarmStartShape {
                            field,
                            got: v.len(),
                            want,
                        });
                    }
                }
                mpc.set_warm_start(Some(w.clone()));
            }
        }
        Ok(mpc.step(&self.mpc_input())?)
    }
}
