//! Typed settings of the moving horizon estimator (docs/design.md §7): public fields, set
//! with struct-update syntax (`MheSettings { horizon: 12, ..MheSettings::default() }`) and
//! checked by `validate`.
//!
//! # Tuning (the defaults)
//!
//! The weights are inverse variances in K⁻² (states) or per squared relative change
//! (parameters). They were chosen on identification data only, never on the control week:
//! office5 plant, embedded June weather, 1-2 June after a 24 h warm-up under the same
//! excitation, `bounded` form, M = 24, parameter seeds 1 and 2 (`examples/identify.rs`).
//! Score: the 4-hour zones-and-T_sc prediction RMSE over the last 12 h of prediction
//! starts, and the longest run of starts below 0.75 K. Procedure, one group at a time from
//! docs/design.md §7's starting values (Pv 25, Px 10, Pw 30/200/4, Pp 1/100/1/100):
//!
//! 1. Pv = 1/σ_v² = 25 K⁻² from the sensor noise σ_v = 0.2 K (not tuned).
//! 2. Pw on the zones, factors of 10 (seed 1): 3 → 0.910 K, 30 → 0.652 K, 300 → 0.611 K;
//!    seed 2: 30 → 0.763 K, 300 → 0.610 K; the longest run below 0.75 K grew from 83-86 to
//!    133-134 starts. Chosen: 300 (the zone model must explain the data with its
//!    parameters, not with process noise, to predict 4 hours ahead).
//! 3. Pp on U and NN ×0.1 (10/10) → 1.195 K, ×10 (1000/1000) → 0.932 K (seed 1, Pw 30):
//!    both worse than 100/100, kept.
//! 4. Pw on T_sc (200), T_sh (4), Px (10) and Pp on C and A (1) were not scanned for lack
//!    of time and are docs/design.md's values.
//!
//! Floors of the relative scale s_j = max(|p̂_j|, floor_j): C 1 MJ/K (the lower end of its
//! random initialisation; a zone air node is 2-16 MJ/K), U 0.01 kW/K (a corner partition
//! is about 0.02 kW/K), A 1 m², network weights 1 (weights are O(1); the floor keeps a
//! weight near zero from being pinned by a huge relative weight).

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::defences::MheDefences;
use super::groups::{GroupValues, StateWeights};
use super::idle_hold::IdleHold;
use super::memory::{TransitionMemory, LEARNED_MEMORY_WEIGHT};
use crate::nlp::{IpoptOptions, LinearSolver, OptionValue};

/// Settings of the MHE. Defaults: docs/design.md §7, tuned as described in the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MheSettings {
    /// Window length M in intervals (M + 1 measurement times).
    pub horizon: usize,
    /// Radau collocation degree d.
    pub degree: usize,
    /// Sample time Δt, s.
    pub dt_s: f64,
    /// Measurement weights Pv, K⁻².
    pub pv: StateWeights,
    /// Arrival-cost weights Px on the window's first state, K⁻².
    pub px: StateWeights,
    /// Process-noise weights Pw, K⁻².
    pub pw: StateWeights,
    /// Relative parameter-regularisation weights Pp per group.
    pub pp: GroupValues,
    /// Floors of the relative scale s_j = max(|p̂_j|, floor_j), in each group's unit.
    pub param_floor: GroupValues,
    /// Physical bounds of the zone temperatures, °C (at nodes and collocation points).
    pub zone_bounds_c: (f64, f64),
    /// Physical bounds of the supply temperatures T_sc, T_sh, °C.
    pub supply_bounds_c: (f64, f64),
    /// Start each full-window solve from the shifted previous solution.
    pub warm_start: bool,
    /// Barrier parameter of warm starts. 1e-6 (was 1e-4): on the bench's identification run
    /// warm iterations median / p95 9 / 14 against 10 / 20, and on one day of the real plant
    /// the same 0.459 K with the longest solve 90 iterations instead of 144.
    pub warm_mu_init: f64,
    /// Wall-clock limit of one solve; a solve past it keeps the previous estimate.
    pub deadline: Option<Duration>,
    /// Ipopt options for every solve.
    pub ipopt: IpoptOptions,
    /// Ipopt options set on top of `ipopt` for cold solves only (the filling windows, the
    /// first full one, re-solves after a rejected warm start). Default: MUMPS scaling off
    /// (`mumps_scaling` 0), which on the bench's identification run cut the cold solves
    /// from 333-343 to 79-85 ms median (12 iterations either way) while it made the warm
    /// ones slower (66 -> 72-80 ms), so warm solves keep Ipopt's MUMPS defaults.
    #[serde(default = "default_cold_ipopt")]
    pub cold_ipopt: Vec<(String, OptionValue)>,
    /// Outlier, stuck-sensor and parameter-update defences (issue 9, `defences.rs`).
    #[serde(default)]
    pub defences: MheDefences,
    /// Holds a network while its coil is idle over the window (`idle_hold.rs`); settings
    /// saved before it read as off.
    #[serde(default = "IdleHold::off")]
    pub idle_hold: IdleHold,
    /// Fits the cooling map to remembered past transitions too (`memory.rs`); settings
    /// saved before it read as off.
    #[serde(default = "TransitionMemory::off")]
    pub memory: TransitionMemory,
}

impl Default for MheSettings {
    fn default() -> Self {
        Self {
            horizon: 24,
            degree: 4,
            dt_s: 300.0,
            pv: StateWeights::uniform(25.0),
            px: StateWeights::uniform(10.0),
            pw: StateWeights {
                zone: 300.0,
                mass: 1000.0,
                t_sc: 200.0,
                t_sh: 4.0,
            },
            // C, A and C_m at 100, not 1 (docs/design.md §7.5): at 1 they wandered over
            // orders of magnitude in every quiet night (a zone's C from 4 to 500 MJ/K in
            // hours), and the MPC pre-cooled for the model of the moment.
            pp: GroupValues {
                capacitance: 100.0,
                conductance: 100.0,
                aperture: 100.0,
                network: 100.0,
                mass_capacitance: 100.0,
                mass_coupling: 100.0,
                gain_share: 1.0,
            },
            param_floor: GroupValues {
                capacitance: 1.0,
                conductance: 0.01,
                aperture: 1.0,
                network: 1.0,
                mass_capacitance: 1.0,
                mass_coupling: 1.0,
                gain_share: 1.0,
            },
            zone_bounds_c: (5.0, 45.0),
            supply_bounds_c: (0.0, 60.0),
            warm_start: true,
            warm_mu_init: 1e-6,
            deadline: None,
            // Acceptable at 1e-4 after 5 iterates: an early window from random parameters
            // can stall at a dual infeasibility of ~5e-5 (a usable estimate) and then wander
            // into a failed restoration (seed 2, sample 2 of `tests/mhe_estimator.rs`).
            //
            // MUMPS, not the process default (this crate's LDLᵀ, faster on the MPCs): the
            // MHE's KKT matrix has a dense block (the parameters couple every interval),
            // where MUMPS's BLAS-3 kernels factorise about 1.4× faster than faer's (the
            // bench's identification run: warm median 157 against 218 ms, same iterations;
            // docs/benchmarks.md).
            ipopt: IpoptOptions::new()
                .tol(1e-6)
                .acceptable_tol(1e-4)
                .acceptable_iter(5)
                .max_iter(300)
                .linear_solver(LinearSolver::Mumps),
            cold_ipopt: default_cold_ipopt(),
            defences: MheDefences::default(),
            idle_hold: IdleHold::off(),
            memory: TransitionMemory::off(),
        }
    }
}

impl MheSettings {
    /// The defaults with what a learned model's estimator adds: the memory of cooling
    /// transitions at `LEARNED_MEMORY_WEIGHT` (docs/design.md §7.5). The adaptive
    /// controller and the experiment's identification start from these; `default()` is
    /// the paper's estimator.
    pub fn learned() -> Self {
        Self {
            memory: TransitionMemory::with_weight(LEARNED_MEMORY_WEIGHT),
            ..Self::default()
        }
    }

    /// These settings with the parameter weights `pp`, checked.
    pub fn with_param_weights(&self, pp: GroupValues) -> Result<Self, SettingsError> {
        let settings = Self { pp, ..self.clone() };
        settings.validate()?;
        Ok(settings)
    }
}

fn default_cold_ipopt() -> Vec<(String, OptionValue)> {
    vec![("mumps_scaling".to_string(), OptionValue::Int(0))]
}

/// A setting that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A number is out of its range.
    #[error("MHE setting `{field}` = {value}: {reason}")]
    Value {
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

impl MheSettings {
    /// The Ipopt options of one solve: `ipopt`, with `warm_mu_init` for a warm start and
    /// `cold_ipopt` on top for a cold one.
    pub fn solve_options(&self, warm: bool) -> IpoptOptions {
        let mut options = self.ipopt.clone();
        if warm {
            let mut ws = *options.warm_start();
            ws.mu_init = Some(self.warm_mu_init);
            options = options.warm_start_options(ws);
        } else {
            options.set_all(&self.cold_ipopt);
        }
        options
    }

    /// Checks every number (the transcription checks M ≥ 1 and the degree again).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |field, value, reason| {
            Err(SettingsError::Value {
                field,
                value,
                reason,
            })
        };
        if self.horizon == 0 {
            return bad("horizon", 0.0, "must be at least 1");
        }
        if !(1..=5).contains(&self.degree) {
            return bad("degree", self.degree as f64, "must be 1-5");
        }
        if !crate::transcription::SAMPLE_TIME_RANGE_S.contains(&self.dt_s) {
            return bad("dt_s", self.dt_s, "must lie in 1..=3600 s");
        }
        for (field, vals) in [
            ("pv", self.pv.values()),
            ("px", self.px.values()),
            ("pw", self.pw.values()),
        ] {
            if let Some(&v) = vals.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return bad(field, v, "weights must be finite and >= 0");
            }
        }
        if let Some(&v) = self.pw.values().iter().find(|v| **v <= 0.0) {
            return bad("pw", v, "process-noise weights must be > 0");
        }
        if let Some(&v) = self
            .pp
            .values()
            .iter()
            .find(|v| !(v.is_finite() && **v >= 0.0))
        {
            return bad("pp", v, "weights must be finite and >= 0");
        }
        if let Some(&v) = self
            .param_floor
            .values()
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return bad("param_floor", v, "floors must be finite and > 0");
        }
        for (field, (lo, hi)) in [
            ("zone_bounds_c", self.zone_bounds_c),
            ("supply_bounds_c", self.supply_bounds_c),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(field, lo, "must be a finite range lo < hi");
            }
        }
        if !(self.warm_mu_init.is_finite() && self.warm_mu_init > 0.0) {
            return bad("warm_mu_init", self.warm_mu_init, "must be finite and > 0");
        }
        if let Err((field, value, reason)) = self.defences.validate() {
            return bad(field, value, reason);
        }
        if let Err((field, value, reason)) = self.idle_hold.validate() {
            return bad(field, value, reason);
        }
        if let Err((field, value, reason)) = self.memory.validate() {
            return bad(field, value, reason);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cold_options_only_on_cold_solves() {
        let s = MheSettings::default();
        let cold = s.solve_options(false);
        let warm = s.solve_options(true);
        assert_eq!(cold.get("mumps_scaling"), Some(&OptionValue::Int(0)));
        assert_eq!(warm.get("mumps_scaling"), None);
        assert_eq!(warm.warm_start().mu_init, Some(1e-6));
        assert_eq!(cold.warm_start().mu_init, s.ipopt.warm_start().mu_init);
        // The rest of `ipopt` is in both.
        for o in [&cold, &warm] {
            assert_eq!(o.get("acceptable_iter"), Some(&OptionValue::Int(5)));
        }
        let none = MheSettings {
            cold_ipopt: Vec::new(),
            ..MheSettings::default()
        };
        assert_eq!(none.solve_options(false).get("mumps_scaling"), None);
    }
}
