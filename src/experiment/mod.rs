//! The experiment runner (docs/design.md §10): weather, building and plant; a pre-control phase
//! (identification, or an RBC warm-up) up to the control start; then each supervisory
//! controller in closed loop over the control period from the same plant state and
//! noise seed; KPIs, `summary.json` and one trajectory CSV per controller.

mod closed_loop;
mod config;
mod controller;
mod error;
mod faults;
mod kpi;
mod lbmpc;
mod mpc_controller;
mod precontrol;
mod progress;
mod registry;
mod runner;
mod summary;
mod trajectory;

use crate::site::{Forecast, ForecastView, Site};

pub use closed_loop::{run_closed_loop, run_closed_loop_with_faults, LoopStart, Step};
pub use config::{BuildingSource, ExperimentConfig, InstanceDump, MonthDay, WeatherSource};
pub use controller::{
    ControllerError, Decision, RbcController, SampleContext, SolveReport, SupervisoryController,
};
pub use error::ExperimentError;
pub use faults::{FaultConfig, FaultCounts, FaultInjector, FaultReport, SolverFaults};
pub use kpi::{
    discomfort, percentile_sorted, savings_pct, DiscomfortMeter, IterationSpread, SolveLog, Spread,
};
pub use lbmpc::{bms_sample, LbmpcController, MheIdentification};
pub use mpc_controller::ExmpcController;
pub use precontrol::{PreControl, PreControlOutcome, PreControlSpan, RbcPreControl};
pub use progress::{
    Console, EventSink, PhaseState, Progress, ProgressEvent, Silent, Tee, WorkerBoard,
};
pub use registry::{ControllerConstructor, ControllerRegistry, ControllerSetup};
pub use runner::{run_experiment, ExperimentHooks, SUMMARY_FILE};
pub use summary::{
    ControllerFailure, ControllerSummary, DayEnergy, IpoptIterations, Savings, Scenario, SolveMs,
    Summary, BASELINE,
};
pub use trajectory::{
    format_time, write_identification_csv, TrajectoryRow, TrajectoryWriter, IDENTIFICATION_CSV,
};
