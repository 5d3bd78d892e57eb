//! The service's wire format: one JSON request per line in, one JSON reply per line out
//! (docs/service.md has the schema and an example session).

use serde::{Deserialize, Serialize};

use crate::mpc::MpcForecast;

/// One sample from the building-management system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// Time of the sample, s since 1 January 00:00 of the weather's year (the site's clock).
    pub t_s: f64,
    /// Zone air temperatures T_z,i, °C, one per zone (`null`: sensor out).
    pub t_zone_c: Vec<Option<f64>>,
    /// Cooling-coil supply temperature T_sc, °C (`null`: sensor out).
    pub t_sc_c: Option<f64>,
    /// Reheat supply temperatures T_sh,i, °C, one per zone (`null`: sensor out).
    pub t_sh_c: Vec<Option<f64>>,
    /// The forecast of the next N samples in the learned model's layout; absent: the service
    /// builds it from its weather file and schedules.
    #[serde(default)]
    pub forecast: Option<MpcForecast>,
}

/// Where the setpoints of a reply came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The identification's excitation (the MPC has not taken over yet).
    Excitation,
    /// This sample's MPC solve.
    Mpc,
    /// The MPC's solve failed: its previous plan, shifted (`shifted_by` samples).
    ShiftedPlan,
    /// No plan was left: the rule-based controller.
    Rbc,
}

/// One solve of a reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveSummary {
    /// Ipopt's status (`null`: no solve ran, e.g. too little data yet).
    pub status: Option<String>,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Wall time of the step, ms.
    pub wall_ms: f64,
}

/// The answer to a good request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Answer {
    /// The request's time, s.
    pub t_s: f64,
    /// Always `"ok"`.
    pub status: String,
    /// Samples the controller had processed before this one (0 for the first).
    pub sample: usize,
    /// Cooling-coil supply setpoint T_cs, °C.
    pub t_cs_c: f64,
    /// Zone supply (reheat) setpoints T_zs,i, °C.
    pub t_zs_c: Vec<f64>,
    /// Where they came from.
    pub source: Source,
    /// With `shifted_plan`: how many samples the plan was shifted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shifted_by: Option<usize>,
    /// The estimator's solve; `accepted` false when its defences rejected the update.
    pub mhe: SolveSummary,
    /// Whether the estimator's update was accepted.
    pub mhe_accepted: bool,
    /// The MPC's solve, once the MPC runs.
    pub mpc: Option<SolveSummary>,
    /// What the service noticed in the request (readings treated as missing, gaps) or could
    /// not do (the state file not written).
    pub warnings: Vec<String>,
}

/// What was wrong with a request that got no setpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
    /// Not a JSON object of the request's fields (or not UTF-8).
    MalformedJson,
    /// A vector of readings with a length other than the building's zone count.
    WrongZoneCount,
    /// Earlier than the last answered sample.
    TimeBackwards,
    /// A time that is not finite or beyond ±1e12 s.
    BadTime,
    /// Fewer forecast nodes than the MPC's horizon + 1.
    ForecastTooShort,
    /// A forecast with a wrong row length or a non-finite value.
    BadForecast,
    /// The controller refused the sample (its message says why).
    Controller,
}

/// The reply to a request that got no setpoints; the service's state is unchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorReply {
    /// The request's time, when it could be read.
    pub t_s: Option<f64>,
    /// Always `"error"`.
    pub status: String,
    /// Line of standard input (1-based, since this process started).
    pub line: usize,
    /// What was wrong.
    pub error: ErrorBody,
}

/// The error of an [`ErrorReply`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorBody {
    /// Its kind.
    pub kind: ErrorKind,
    /// A message naming the field and the value.
    pub message: String,
}
