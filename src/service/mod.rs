//! The controller as a long-lived service: one request (a BMS sample) in, one reply (the
//! setpoints) out, the whole state on disk after every answer (docs/service.md). This is
//! the protocol and its bookkeeping; `examples/serve.rs` wraps it in a stdin/stdout loop.
//!
//! Crash safety rests on two rules. The state file (controller + last answered sample and
//! its reply) is replaced atomically *before* the reply is written, so a reply that left
//! the process is always on disk. A request whose time equals the last answered one is
//! answered with the stored reply, byte for byte; a crash before the state reached the disk
//! leaves the previous state, from which the retried request is computed again, and the
//! controller is deterministic (a restored controller continues exactly like the original),
//! so the answer is the same either way.

mod protocol;
mod state_file;

use std::path::{Path, PathBuf};

pub use protocol::{Answer, ErrorBody, ErrorKind, ErrorReply, Request, SolveSummary, Source};
pub use state_file::{Answered, ServiceState, SERVICE_STATE_SCHEMA};

use crate::adaptive::{AdaptiveController, AdaptiveError, AdaptiveStep};
use crate::mpc::{InputSource, MpcForecast};
use crate::site::Site;

/// Errors that stop the service from starting (a request's errors are replies).
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The state file is unreadable, corrupt, of another version or of another building.
    #[error("state file {path}: {message} (the file is left as it is)")]
    State {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The controller does not fit the site.
    #[error("the controller has {controller} zones, the building `{building}` has {site}")]
    Zones {
        /// The controller's zone count.
        controller: usize,
        /// The building's name.
        building: String,
        /// The building's zone count.
        site: usize,
    },
    /// The fresh controller could not be built.
    #[error(transparent)]
    Adaptive(#[from] AdaptiveError),
}

/// Largest |t_s| a request may carry, s.
pub const MAX_ABS_T_S: f64 = 1e12;

/// Readings outside these ranges are treated as missing, with a warning (a sensor reading
/// 412 °C is broken, and the estimator would fit it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlausibleRanges {
    /// Zone air temperature, °C.
    pub zone_c: (f64, f64),
    /// Cooling-coil supply temperature, °C.
    pub t_sc_c: (f64, f64),
    /// Reheat supply temperature, °C.
    pub t_sh_c: (f64, f64),
}

impl Default for PlausibleRanges {
    fn default() -> Self {
        Self {
            zone_c: (0.0, 50.0),
            t_sc_c: (0.0, 40.0),
            t_sh_c: (0.0, 60.0),
        }
    }
}

/// How [`Service::open`] started.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// No state file yet: a fresh controller.
    Fresh,
    /// Resumed from the state file.
    Resumed {
        /// Samples the controller had processed.
        samples: usize,
        /// The last answered sample's time.
        last_t_s: Option<f64>,
        /// A temporary file left by a crash during a write was removed.
        removed_temp: bool,
    },
}

/// The service: the site (weather, schedules, building), the adaptive controller and the
/// last answered sample.
pub struct Service {
    site: Site,
    ctl: AdaptiveController,
    last: Option<Answered>,
    state_path: Option<PathBuf>,
    lines: usize,
    plausible: PlausibleRanges,
}

impl Service {
    /// A service without a state file (nothing survives the process).
    pub fn new(site: Site, ctl: AdaptiveController) -> Result<Self, ServiceError> {
        if ctl.model().n_zones() != site.n_zones() {
            return Err(ServiceError::Zones {
                controller: ctl.model().n_zones(),
                building: site.building().name.clone(),
                site: site.n_zones(),
            });
        }
        Ok(Self {
            site,
            ctl,
            last: None,
            state_path: None,
            lines: 0,
            plausible: PlausibleRanges::default(),
        })
    }

    /// A service whose state lives in `path`: resumed from it when it exists (refused, with
    /// the file kept, when it is corrupt, of another version or of another building), else
    /// a fresh controller from `fresh`.
    pub fn open(
        site: Site,
        path: &Path,
        fresh: impl FnOnce() -> Result<AdaptiveController, AdaptiveError>,
    ) -> Result<(Self, Start), ServiceError> {
        let state_err = |message: String| ServiceError::State {
            path: path.display().to_string(),
            message,
        };
        // A temporary file is what a crash during a write leaves; the state beside it is
        // whole (the write had not been renamed yet).
        let temp = crate::atomic_write::temp_path(path);
        let removed_temp = temp.exists() && std::fs::remove_file(&temp).is_ok();
        if !path.exists() {
            let mut service = Self::new(site, fresh()?)?;
            service.state_path = Some(path.to_path_buf());
            return Ok((service, Start::Fresh));
        }
        let state = ServiceState::read(path).map_err(state_err)?;
        if &state.building != site.building() {
            return Err(state_err(format!(
                "written for building `{}` ({} zones), the service runs `{}` ({} zones) or a \
                 changed description of it",
                state.building.name,
                state.building.n_zones(),
                site.building().name,
                site.n_zones()
            )));
        }
        let ctl = AdaptiveController::from_state(state.controller)
            .map_err(|e| state_err(e.to_string()))?;
        let start = Start::Resumed {
            samples: ctl.samples(),
            last_t_s: state.last_answered.as_ref().map(|a| a.t_s),
            removed_temp,
        };
        let mut service = Self::new(site, ctl)?;
        service.last = state.last_answered;
        service.state_path = Some(path.to_path_buf());
        Ok((service, start))
    }

    /// The same service judging readings by `ranges`.
    pub fn with_plausible_ranges(mut self, ranges: PlausibleRanges) -> Self {
        self.plausible = ranges;
        self
    }

    /// The controller.
    pub fn controller(&self) -> &AdaptiveController {
        &self.ctl
    }

    /// The last answered sample.
    pub fn last_answered(&self) -> Option<&Answered> {
        self.last.as_ref()
    }

    /// Answers one request line with one reply line (no newline): setpoints, the stored
    /// reply for a repeated sample, or an error naming what was wrong (the state is then
    /// unchanged). Never panics on any input.
    pub fn handle_line(&mut self, line: &str) -> String {
        self.lines += 1;
        let de = &mut serde_json::Deserializer::from_str(line);
        let request: Request = match serde_path_to_error::deserialize(de) {
            Ok(r) => r,
            Err(e) => {
                let inner = e.inner();
                let at = match e.path().to_string() {
                    p if p == "." => String::new(),
                    p => format!(" field `{p}`:"),
                };
                return self.error(
                    None,
                    ErrorKind::MalformedJson,
                    format!("column {}:{at} {inner}", inner.column()),
                );
            }
        };
        match self.handle(&request) {
            Ok(reply) => reply,
            Err((kind, message)) => {
                let t_s = request.t_s.is_finite().then_some(request.t_s);
                self.error(t_s, kind, message)
            }
        }
    }

    /// Answers a parsed request (as [`handle_line`](Self::handle_line)); `Err` is the
    /// error reply's kind and message.
    pub fn handle(&mut self, request: &Request) -> Result<String, (ErrorKind, String)> {
        let n = self.site.n_zones();
        // Beyond ±1e12 s (31 700 years) f64 loses the sub-second resolution that tells a
        // retry from the next sample.
        if !(request.t_s.is_finite() && request.t_s.abs() <= MAX_ABS_T_S) {
            return Err((
                ErrorKind::BadTime,
                format!(
                    "t_s = {:?} is not a time within ±{MAX_ABS_T_S:e} s (seconds since 1 January \
                     of the weather's year)",
                    request.t_s // Debug: 1e300 rather than 301 digits
                ),
            ));
        }
        for (what, got) in [
            ("t_zone_c", request.t_zone_c.len()),
            ("t_sh_c", request.t_sh_c.len()),
        ] {
            if got != n {
                return Err((
                    ErrorKind::WrongZoneCount,
                    format!(
                        "`{what}` has {got} values, the building `{}` has {n} zones",
                        self.site.building().name
                    ),
                ));
            }
        }
        let mut warnings = Vec::new();
        let dt_s = self.ctl.mpc_settings().dt_s;
        if let Some(last) = &self.last {
            if request.t_s == last.t_s {
                return Ok(last.reply.clone());
            }
            if request.t_s < last.t_s {
                return Err((
                    ErrorKind::TimeBackwards,
                    format!(
                        "t_s = {} is earlier than the last answered sample, t_s = {}",
                        request.t_s, last.t_s
                    ),
                ));
            }
            let since = request.t_s - last.t_s;
            if (since - dt_s).abs() > 0.5 {
                warnings.push(format!(
                    "{since} s since the last answered sample (t_s = {}), not {dt_s} s: the \
                     estimator takes this sample as the next one",
                    last.t_s
                ));
            }
        }
        let forecast = self.forecast(request)?;
        let r = self.plausible;
        let t_zone_c = readings("t_zone_c", true, &request.t_zone_c, r.zone_c, &mut warnings);
        let t_sh_c = readings("t_sh_c", true, &request.t_sh_c, r.t_sh_c, &mut warnings);
        let t_sc_c = readings("t_sc_c", false, &[request.t_sc_c], r.t_sc_c, &mut warnings)[0];
        let sample = self
            .site
            .bms_sample(request.t_s, &t_zone_c, t_sc_c, &t_sh_c);
        // A refused step may have advanced the estimator already: keep the state it had.
        let before = self.ctl.clone();
        let step = match self.ctl.step(&sample, &forecast) {
            Ok(s) => s,
            Err(e) => {
                self.ctl = before;
                return Err((ErrorKind::Controller, e.to_string()));
            }
        };
        let mut answer = answer(request.t_s, self.ctl.samples() - 1, &step, warnings);
        let mut reply = to_line(&answer);
        if let Some(path) = &self.state_path {
            let state = ServiceState {
                schema: SERVICE_STATE_SCHEMA.to_string(),
                building: self.site.building().clone(),
                last_answered: Some(Answered {
                    t_s: request.t_s,
                    reply: reply.clone(),
                }),
                controller: self.ctl.state(),
            };
            if let Err(e) = state.write(path) {
                answer.warnings.push(format!(
                    "state file {} not written ({e}): a restart resumes from the sample before",
                    path.display()
                ));
                reply = to_line(&answer);
            }
        }
        self.last = Some(Answered {
            t_s: request.t_s,
            reply: reply.clone(),
        });
        Ok(reply)
    }

    /// The request's forecast (checked, cut to N + 1 nodes) or the site's.
    fn forecast(&self, request: &Request) -> Result<MpcForecast, (ErrorKind, String)> {
        let settings = self.ctl.mpc_settings();
        let nodes = settings.horizon + 1;
        let Some(f) = &request.forecast else {
            return Ok(self
                .site
                .learned_forecast(request.t_s, settings.dt_s, settings.horizon));
        };
        for (what, len) in [
            ("forecast.disturbances", f.disturbances.len()),
            ("forecast.comfort_c", f.comfort_c.len()),
            ("forecast.t_sc_upper_c", f.t_sc_upper_c.len()),
        ] {
            if len < nodes {
                return Err((
                    ErrorKind::ForecastTooShort,
                    format!(
                        "`{what}` has {len} nodes, the MPC needs {nodes} (horizon {} + 1)",
                        settings.horizon
                    ),
                ));
            }
        }
        let n_d = self.ctl.model().n_d();
        let bad = |message: String| Err((ErrorKind::BadForecast, message));
        for (l, d) in f.disturbances.iter().take(nodes).enumerate() {
            if d.len() != n_d {
                return bad(format!(
                    "`forecast.disturbances[{l}]` has {} values, the model takes {n_d} \
                     (T_amb, GHI, Q_occ per zone, facade irradiance per zone)",
                    d.len()
                ));
            }
            if let Some(j) = d.iter().position(|v| !v.is_finite()) {
                return bad(format!(
                    "`forecast.disturbances[{l}][{j}]` = {} is not finite",
                    d[j]
                ));
            }
        }
        for (l, &(lo, hi)) in f.comfort_c.iter().take(nodes).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(format!(
                    "`forecast.comfort_c[{l}]` = [{lo}, {hi}] is not a band (finite, heat < cool)"
                ));
            }
        }
        if let Some(l) = f.t_sc_upper_c[..nodes].iter().position(|v| !v.is_finite()) {
            return bad(format!(
                "`forecast.t_sc_upper_c[{l}]` = {} is not finite",
                f.t_sc_upper_c[l]
            ));
        }
        Ok(MpcForecast {
            disturbances: f.disturbances[..nodes].to_vec(),
            comfort_c: f.comfort_c[..nodes].to_vec(),
            t_sc_upper_c: f.t_sc_upper_c[..nodes].to_vec(),
        })
    }

    fn error(&self, t_s: Option<f64>, kind: ErrorKind, message: String) -> String {
        to_line(&ErrorReply {
            t_s,
            status: "error".into(),
            line: self.lines,
            error: ErrorBody { kind, message },
        })
    }
}

/// The readings as the controller takes them: missing (`null`), non-finite or implausible
/// ones as NaN, the last two with a warning naming the reading.
fn readings(
    what: &str,
    indexed: bool,
    values: &[Option<f64>],
    (lo, hi): (f64, f64),
    warnings: &mut Vec<String>,
) -> Vec<f64> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| match *v {
            None => f64::NAN,
            Some(x) if x.is_finite() && (lo..=hi).contains(&x) => x,
            Some(x) => {
                let name = if indexed {
                    format!("{what}[{i}]")
                } else {
                    what.to_string()
                };
                warnings.push(format!(
                    "{name} = {x} °C is not a plausible reading ([{lo}, {hi}] °C): treated as missing"
                ));
                f64::NAN
            }
        })
        .collect()
}

fn answer(t_s: f64, sample: usize, step: &AdaptiveStep, warnings: Vec<String>) -> Answer {
    let (source, shifted_by) = match step.source {
        None => (Source::Excitation, None),
        Some(InputSource::Optimal) => (Source::Mpc, None),
        Some(InputSource::ShiftedPlan(k)) => (Source::ShiftedPlan, Some(k)),
        Some(InputSource::NoPlan) => (Source::Rbc, None),
    };
    let e = &step.estimate;
    Answer {
        t_s,
        status: "ok".into(),
        sample,
        t_cs_c: step.u[0],
        t_zs_c: step.u[1..].to_vec(),
        source,
        shifted_by,
        mhe: SolveSummary {
            status: e.status.map(|s| format!("{s:?}")),
            iterations: e.iterations,
            wall_ms: e.wall_time.as_secs_f64() * 1e3,
        },
        mhe_accepted: e.accepted,
        mpc: step.mpc.as_ref().map(|m| SolveSummary {
            status: Some(format!("{:?}", m.status)),
            iterations: m.iterations,
            wall_ms: m.wall_time.as_secs_f64() * 1e3,
        }),
        warnings,
    }
}

fn to_line(value: &impl serde::Serialize) -> String {
    // Plain structs of numbers and strings always serialise.
    serde_json::to_string(value).unwrap_or_else(|e| {
        format!("{{\"status\":\"error\",\"error\":{{\"kind\":\"internal\",\"message\":\"{e}\"}}}}")
    })
}
