//! Typed settings of the economic MPC (docs/design.md §8): public fields, set with
//! struct-update syntax (`MpcSettings { horizon: 12, ..MpcSettings::default() }`) and
//! checked by `validate`.

use std::time::Duration;

use crate::nlp::IpoptOptions;

use super::MpcError;

/// Largest `elements_per_sample` the settings may ask for (the runs use 1-2; more only
/// makes an NLP too large to build).
pub const MAX_ELEMENTS_PER_SAMPLE: usize = 64;

/// Settings of the economic MPC. Defaults are docs/design.md §8's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MpcSettings {
    /// Horizon N in samples (48 = 4 h at 5 min).
    pub horizon: usize,
    /// Radau collocation degree d.
    pub degree: usize,
    /// Collocation elements per sample (more follow fast plant dynamics; see `OcpSpec`).
    pub elements_per_sample: usize,
    /// Sample time Δt in seconds.
    pub dt_s: f64,
    /// Input-move weight R in kWh/K², the same on every input.
    pub r_kwh_per_k2: f64,
    /// Comfort-slack weight ρ in kWh per K per zone per sample (exact L1 penalty).
    pub rho_kwh_per_k: f64,
    /// Back-off of the comfort band the MPC plans against, K on each side: it plans for
    /// [T_heat + b, T_cool − b] (a margin for model error; discomfort is still measured
    /// against the true band). 0 is docs/design.md §8; a band narrower than 2b plans for its
    /// midpoint.
    #[serde(default)]
    pub comfort_backoff_k: f64,
    /// Weight w on the cooling setpoint's distance below its upper bound, kWh per K per
    /// interval: + w Σ_l (T_cs,hi − T_cs,l). A tie-break toward the closed valve where the
    /// model sees no cost (an idle coil of the plant still leaks in proportion to how near
    /// T_cs is to T_mix; a learned map cannot resolve that). 0 is docs/design.md §8.
    #[serde(default)]
    pub t_cs_tiebreak_kwh_per_k: f64,
    /// Bounds on the cooling-coil setpoint T_cs in °C.
    pub t_cs_bounds_c: (f64, f64),
    /// Bounds on the zone reheat setpoints T_zs,i in °C.
    pub t_zs_bounds_c: (f64, f64),
    /// Lower bound on the cooling supply temperature T_sc in °C.
    pub t_sc_min_c: f64,
    /// Upper bound on the reheat supply temperatures T_sh,i in °C.
    pub t_sh_max_c: f64,
    /// Start each solve from the shifted previous solution (primal and multipliers), with
    /// the small pushes and `mu_init` of the Ipopt options' `WarmStartOptions`.
    pub warm_start: bool,
    /// Repair a warm start's states before the solve: simulate the model from the new
    /// initial state under the start's planned inputs and put the comfort slacks at the
    /// resulting violations, so that the shifted plan starts dynamically feasible (a
    /// shifted solution is not when the state estimate or the parameters moved). On for
    /// the learned model (`learned()`: fewer iterations on LBMPC's closed-loop instances),
    /// off by default (EXMPC's shifted solutions are already consistent; the repair there
    /// costs iterations).
    #[serde(default)]
    pub warm_resimulate: bool,
    /// Wall-clock limit of one solve; a solve past it counts as failed and the fallback
    /// applies. Default 60 s, a fifth of the 300 s sample (one EXMPC solve of the first
    /// week ran 500 iterations and 211 s without it).
    pub deadline: Option<Duration>,
    /// Ipopt options for every solve.
    pub ipopt: IpoptOptions,
    /// Whether node states are variables of their own or the last collocation points
    /// (`OcpSpec::merged_nodes`). Settings saved before the field existed read as
    /// `Separate`, the layout their warm starts were taken in.
    #[serde(default = "NodeStates::separate")]
    pub node_states: NodeStates,
}

/// How the MPC's NLP holds the states at the sample nodes (docs/design.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NodeStates {
    /// Merged with this crate's LDLᵀ, separate with any other linear solver: the faster
    /// form for each (one-day closed loop at 8050ffc with the LDLᵀ: EXMPC's MPC median
    /// 240 → 145 ms, LBMPC's 61 → 51 ms, the same energy to 4e-7; with MUMPS, merging
    /// made EXMPC 2-3× slower). Resolved when the MPC is built.
    #[default]
    Auto,
    /// Variables of their own, tied to the last collocation point by continuity rows.
    Separate,
    /// The last collocation point of the interval before (no continuity rows).
    Merged,
}

impl NodeStates {
    fn separate() -> Self {
        NodeStates::Separate
    }

    /// Whether the nodes are merged for a solve with `ipopt`'s linear solver.
    pub fn merged(self, ipopt: &IpoptOptions) -> bool {
        match self {
            NodeStates::Merged => true,
            NodeStates::Separate => false,
            NodeStates::Auto => {
                ipopt.selected_linear_solver() == Some(crate::nlp::LinearSolver::RustLdl)
            }
        }
    }

    /// `Merged` or `Separate`, as [`merged`](Self::merged) decides for `ipopt`.
    pub fn resolve(self, ipopt: &IpoptOptions) -> Self {
        if self.merged(ipopt) {
            NodeStates::Merged
        } else {
            NodeStates::Separate
        }
    }
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            horizon: 48,
            degree: 4,
            elements_per_sample: 1,
            dt_s: 300.0,
            r_kwh_per_k2: 0.05,
            rho_kwh_per_k: 20.0,
            comfort_backoff_k: 0.0,
            t_cs_tiebreak_kwh_per_k: 0.0,
            t_cs_bounds_c: (11.0, 30.0),
            t_zs_bounds_c: (12.0, 26.0),
            t_sc_min_c: 10.0,
            t_sh_max_c: 45.0,
            warm_start: true,
            warm_resimulate: false,
            deadline: Some(Duration::from_secs(60)),
            // MUMPS: MC64 matching (which also builds the 2×2-pivot compressed ordering of
            // these KKT systems) without its scaling. On a closed-loop run's instances (README,
            // Benchmarks) the iterations are unchanged and the time per solve falls: LBMPC
            // warm 82 -> 70 ms, cold 148 -> 112 ms; EXMPC warm 237 -> 207 ms, cold 2.24 ->
            // 1.52 s, against Ipopt's defaults (7, 77) or LBMPC's former (0, 77).
            ipopt: IpoptOptions::new()
                .tol(1e-6)
                .max_iter(500)
                .with("mumps_permuting_scaling", 5)
                .with("mumps_scaling", 0),
            node_states: NodeStates::Auto,
        }
    }
}

impl MpcSettings {
    /// Checks every value the MPC's NLP is built from (a bad setting is an error here,
    /// never a panic or a silently infeasible problem later). Problem instances are
    /// checked with it too.
    pub fn validate(&self) -> Result<(), MpcError> {
        use crate::collocation::radau::{MAX_DEGREE, MIN_DEGREE};
        let bad = |field: &'static str, value: String, reason: String| {
            Err(MpcError::Setting {
                field,
                value,
                reason,
            })
        };
        if self.horizon == 0 {
            return bad("horizon", "0".into(), "must be at least 1".into());
        }
        if !(MIN_DEGREE..=MAX_DEGREE).contains(&self.degree) {
            let reason = format!("must lie in {MIN_DEGREE}..={MAX_DEGREE}");
            return bad("degree", self.degree.to_string(), reason);
        }
        if !(1..=MAX_ELEMENTS_PER_SAMPLE).contains(&self.elements_per_sample) {
            let reason = format!("must lie in 1..={MAX_ELEMENTS_PER_SAMPLE}");
            return bad(
                "elements_per_sample",
                self.elements_per_sample.to_string(),
                reason,
            );
        }
        if !crate::transcription::SAMPLE_TIME_RANGE_S.contains(&self.dt_s) {
            let (lo, hi) = crate::transcription::SAMPLE_TIME_RANGE_S.into_inner();
            return bad(
                "dt_s",
                self.dt_s.to_string(),
                format!("must lie in {lo}..={hi} s"),
            );
        }
        for (field, v) in [
            ("r_kwh_per_k2", self.r_kwh_per_k2),
            ("rho_kwh_per_k", self.rho_kwh_per_k),
            ("comfort_backoff_k", self.comfort_backoff_k),
            ("t_cs_tiebreak_kwh_per_k", self.t_cs_tiebreak_kwh_per_k),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), "must be finite and >= 0".into());
            }
        }
        for (field, (lo, hi)) in [
            ("t_cs_bounds_c", self.t_cs_bounds_c),
            ("t_zs_bounds_c", self.t_zs_bounds_c),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                let reason = "must be finite with lo <= hi".into();
                return bad(field, format!("[{lo}, {hi}]"), reason);
            }
        }
        for (field, v) in [
            ("t_sc_min_c", self.t_sc_min_c),
            ("t_sh_max_c", self.t_sh_max_c),
        ] {
            if !v.is_finite() {
                return bad(field, v.to_string(), "must be finite".into());
            }
        }
        Ok(())
    }

    /// The NLP's shape (horizon, degree, elements per sample): fixed once the MPC is built.
    pub fn shape(&self) -> (usize, usize, usize, bool) {
        (
            self.horizon,
            self.degree,
            self.elements_per_sample,
            self.node_states.merged(&self.ipopt),
        )
    }

    /// Comfort back-off for an MPC on a learned (identified) model, K: a margin for the
    /// model's error (docs/design.md §8.3). Small since the MHE holds its capacitances
    /// through quiet nights (§7.5): LBMPC over EXMPC with 0.4 / 0.2 / 0.1 K +4.4 / +2.4 /
    /// +1.3 % on the Miami week and +4.5 / +2.4 / +1.4 % on the embedded one, for a
    /// discomfort of 0 / 0.001-0.005 / 0.054-0.058 K·h/zone (EXMPC's: 0.16-0.17); with no
    /// back-off 0.55 (two-node, seed 1). With the monotone networks and the held C
    /// (docs/results.md, issue 20) 0.05 K: +0.7-0.8 % on both weeks and both Miami seeds,
    /// discomfort 0.16-0.17, as EXMPC's.
    pub const LEARNED_COMFORT_BACKOFF_K: f64 = 0.05;

    /// The defaults for the learned model (LBMPC): warm starts repaired by re-simulation
    /// (it does not help EXMPC). The experiment's LBMPC uses them
    /// (`LbmpcController::default_settings`).
    pub fn learned() -> Self {
        Self {
            warm_resimulate: true,
            ..Self::default()
        }
    }

    /// The band the MPC plans against for the true band `(lo, hi)` in °C.
    pub fn planned_band(&self, band_c: (f64, f64)) -> (f64, f64) {
        narrow_band(band_c, self.comfort_backoff_k, self.comfort_backoff_k)
    }
}

/// The band `(lo, hi)` in °C narrowed by `b_lo_k` from below and `b_hi_k` from above,
/// each back-off in [0, half the band] so the band never turns over.
pub fn narrow_band((lo, hi): (f64, f64), b_lo_k: f64, b_hi_k: f64) -> (f64, f64) {
    let half = 0.5 * (hi - lo).max(0.0);
    (lo + b_lo_k.clamp(0.0, half), hi - b_hi_k.clamp(0.0, half))
}
