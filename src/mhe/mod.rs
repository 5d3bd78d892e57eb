//! Moving horizon estimation of the learned model's states and all its parameters
//! (docs/design.md §7), over the generic transcription.
//!
//! Every sample the estimator takes the newest measurement y_k (all 2n + 1 states, NaN
//! where missing), the disturbances d_k and the input applied since the previous sample,
//! and solves the window of the last M + 1 samples (fewer until it is full, with one cached
//! NLP per window length). Full windows are warm-started from the previous solution shifted
//! by one sample (primal and multipliers); the new last node starts at its measurement, or
//! at the one-step prediction where that is missing. A failed solve keeps the previous
//! parameters, drops the warm start and reports the newest measurement, with the one-step
//! prediction filling the entries that are missing.

mod defences;
mod groups;
mod idle_hold;
mod memory;
mod problem;
mod settings;
mod window;

use std::collections::HashMap;
use std::time::{Duration, Instant};

pub use defences::{DefenceCounts, DefenceState, MheDefences};
pub use groups::{GroupValues, StateWeights};
pub use idle_hold::{IdleHold, IdleNetworks};
pub use memory::{
    MemoryState, ScaledNet, Transition, TransitionMemory, COOLING_NET_SCALE_K,
    LEARNED_MEMORY_WEIGHT,
};
pub use problem::MheProblem;
pub use settings::{MheSettings, SettingsError};
pub use window::{Window, WindowNode};

use crate::model::LearnedModel;
use crate::nlp::{self, SolveControl, SolveError, SolveStats, SolveStatus, StartPoint, WarmStart};
use crate::transcription::{Src, TranscriptionError};

/// RK4 steps per sample of the one-step predictions that seed new nodes.
const PREDICTION_SUBSTEPS: usize = 10;

/// The estimator's output at one sample: an owned copy.
#[derive(Debug, Clone, PartialEq)]
pub struct MheEstimate {
    /// Index of the sample (0 for the first one given to the estimator).
    pub sample: usize,
    /// Continuous states at t_k, °C: zone temperatures T_z,i, then (two-node zone) the
    /// mass temperatures T_m,i.
    pub xc: Vec<f64>,
    /// [T_sc, T_sh,1..n] at t_k, °C.
    pub xd: Vec<f64>,
    /// The parameter estimate p̂_k.
    pub params: Vec<f64>,
    /// Ipopt's status, `None` when no NLP was solved (the first sample).
    pub status: Option<SolveStatus>,
    /// Whether this solve's result was adopted (success or acceptable level).
    pub accepted: bool,
    /// Ipopt iterations.
    pub iterations: usize,
    /// Wall time of the whole step (loading, solve, extraction).
    pub wall_time: Duration,
    /// Objective value of the solve (NaN without one).
    pub objective: f64,
    /// Intervals in the window solved.
    pub window: usize,
    /// Whether the solve was warm-started from the shifted previous solution.
    pub warm: bool,
    /// Where the solve's time went (callbacks versus Ipopt), `None` without a solve.
    pub stats: Option<SolveStats>,
}

impl MheEstimate {
    /// The state x = [x_c, x_d] in the model's layout (`LearnedModel::states`).
    pub fn state(&self) -> Vec<f64> {
        let mut x = self.xc.clone();
        x.extend_from_slice(&self.xd);
        x
    }
}

/// Errors that stop the estimator (bad data or set-up), as opposed to solver failures,
/// which are reported in [`MheEstimate`].
#[derive(Debug, thiserror::Error)]
pub enum MheError {
    /// The settings are invalid.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// An NLP could not be built.
    #[error(transparent)]
    Transcription(#[from] TranscriptionError),
    /// Ipopt could not be called (bad problem data, not a solver failure).
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A vector has the wrong length.
    #[error("MHE input `{what}` has length {got}, expected {want}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length required.
        want: usize,
    },
    /// A value that must be finite is not.
    #[error("MHE input `{what}`[{index}] = {value} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the bad entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// After the first sample every step needs the input applied since the previous one.
    #[error("MHE sample {sample}: the input applied since the previous sample is missing")]
    MissingInput {
        /// Sample index.
        sample: usize,
    },
}

/// Everything an estimator carries from one sample to the next (window, p̂, previous
/// estimates, warm start): with the model and settings it restores the estimator exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MheSnapshot {
    /// The measurement window.
    pub window: Window,
    /// The current parameter estimate p̂.
    pub p_hat: Vec<f64>,
    /// The previous window's state estimates at its nodes.
    pub prev_nodes: Vec<Vec<f64>>,
    /// Sample index of that window's first node.
    pub prev_start: usize,
    /// The last full-window solution, to warm-start the next.
    pub warm: Option<WarmStart>,
    /// The defences' state and counters (absent in states saved before them).
    #[serde(default)]
    pub defences: DefenceState,
    /// The remembered cooling transitions (absent in states saved before them: none).
    #[serde(default)]
    pub memory: MemoryState,
}

/// The moving horizon estimator with its window, cached NLPs and warm start.
#[derive(Clone)]
pub struct MovingHorizonEstimator {
    model: LearnedModel,
    settings: MheSettings,
    problems: HashMap<usize, MheProblem>,
    window: Window,
    p_hat: Vec<f64>,
    /// The previous window's state estimates at its nodes, and the sample of its node 0.
    prev_nodes: Vec<Vec<f64>>,
    prev_start: usize,
    warm: Option<WarmStart>,
    defence: DefenceState,
    memory: MemoryState,
}

impl MovingHorizonEstimator {
    /// The state carried between samples (the cached NLPs are rebuilt on demand).
    pub fn snapshot(&self) -> MheSnapshot {
        MheSnapshot {
            window: self.window.clone(),
            p_hat: self.p_hat.clone(),
            prev_nodes: self.prev_nodes.clone(),
            prev_start: self.prev_start,
            warm: self.warm.clone(),
            defences: self.defence.clone(),
            memory: self.memory.clone(),
        }
    }

    /// An estimator that continues from `snapshot` exactly as the one that took it. The
    /// window M in force is the snapshot's (its window's capacity less one), which
    /// [`set_horizon`](Self::set_horizon) may have changed from `settings.horizon`.
    pub fn restore(
        model: LearnedModel,
        settings: MheSettings,
        snapshot: MheSnapshot,
    ) -> Result<Self, MheError> {
        let settings = MheSettings {
            horizon: snapshot.window.capacity().saturating_sub(1),
            ..settings
        };
        let mut mhe = Self::new(model, settings, snapshot.p_hat.clone())?;
        mhe.p_hat = snapshot.p_hat;
        mhe.window = snapshot.window;
        mhe.prev_nodes = snapshot.prev_nodes;
        mhe.prev_start = snapshot.prev_start;
        mhe.warm = snapshot.warm;
        mhe.defence = snapshot.defences;
        mhe.memory = snapshot.memory;
        Ok(mhe)
    }

    /// An estimator for `model` starting from the parameters `p0` (e.g.
    /// `model.random_params(seed)`, docs/design.md §7).
    pub fn new(model: LearnedModel, settings: MheSettings, p0: Vec<f64>) -> Result<Self, MheError> {
        settings.validate()?;
        check_len("p0", &p0, model.n_params())?;
        check_finite("p0", &p0)?;
        let (lo, hi) = model.param_bounds();
        let p_hat = p0
            .iter()
            .zip(lo.iter().zip(&hi))
            .map(|(&p, (&l, &h))| p.clamp(l, h))
            .collect();
        Ok(Self {
            window: Window::new(settings.horizon + 1),
            model,
            settings,
            problems: HashMap::new(),
            p_hat,
            prev_nodes: Vec::new(),
            prev_start: 0,
            warm: None,
            defence: DefenceState::default(),
            memory: MemoryState::default(),
        })
    }

    /// The model structure.
    pub fn model(&self) -> &LearnedModel {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &MheSettings {
        &self.settings
    }

    /// Replaces the parameter weights Pp from the next window on (the adaptive controller's
    /// control phase, docs/design.md §7.5); nothing else of the estimator changes.
    pub fn set_param_weights(&mut self, pp: GroupValues) -> Result<(), MheError> {
        self.settings = self.settings.with_param_weights(pp)?;
        Ok(())
    }

    /// Changes the window to `horizon` intervals from the next sample on (docs/design.md
    /// §7.6; the identification's late window, §7.1). A longer window fills over the next
    /// samples, as at the start; a shorter one drops its oldest samples now, their
    /// transitions going into the memory as if they had slid out, and the next solve
    /// starts cold. The arrival cost's x̄ comes from the previous window as always.
    pub fn set_horizon(&mut self, horizon: usize) -> Result<(), MheError> {
        let settings = MheSettings {
            horizon,
            ..self.settings.clone()
        };
        settings.validate()?;
        while self.window.len() > horizon + 1 {
            self.remember_oldest_transition();
            self.window.pop_oldest();
        }
        self.window.set_capacity(horizon + 1);
        if horizon != self.settings.horizon {
            self.warm = None;
        }
        self.settings = settings;
        Ok(())
    }

    /// Puts the window's oldest transition (node 0 to node 1) into the memory, if the memory
    /// is on and the transition complete: it is about to leave the window.
    fn remember_oldest_transition(&mut self) {
        if !self.settings.memory.is_on() || self.window.len() < 2 {
            return;
        }
        let (first, second) = (self.window.node(0), self.window.node(1));
        if let Some(t) = Transition::from_samples(
            &self.model,
            &first.y,
            &first.d,
            self.window.input(0),
            &second.y,
        ) {
            self.memory.remember(&self.settings.memory, t);
        }
    }

    /// The current parameter estimate p̂.
    pub fn params(&self) -> &[f64] {
        &self.p_hat
    }

    /// Drops the stored solution, so that the next full-window step starts cold (from the
    /// previous estimates, without multipliers), as after a failed solve.
    pub fn forget_warm_start(&mut self) {
        self.warm = None;
    }

    /// The measurement window.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// The cached NLP for a window of `intervals` intervals, if it was built.
    pub fn problem(&self, intervals: usize) -> Option<&MheProblem> {
        self.problems.get(&intervals)
    }

    /// The remembered cooling transitions (`MheSettings::memory`).
    pub fn memory(&self) -> &MemoryState {
        &self.memory
    }

    /// How often each defence has acted so far.
    pub fn defence_counts(&self) -> &DefenceCounts {
        &self.defence.counts
    }

    /// The defences' whole state (checkpoint, stuck and gate trackers, counters).
    pub fn defence_state(&self) -> &DefenceState {
        &self.defence
    }

    /// Mutable access to a cached NLP (derivative checks, instance files).
    pub fn problem_mut(&mut self, intervals: usize) -> Option<&mut MheProblem> {
        self.problems.get_mut(&intervals)
    }

    /// One sample: `y` the measured states [T_z (n), T_sc, T_sh (n)] with NaN for missing
    /// values, `d` the disturbances [T_amb, GHI, Q_occ (n)] at this sample, `u_prev` the
    /// input applied since the previous sample (`None` only for the first).
    pub fn step(
        &mut self,
        y: &[f64],
        d: &[f64],
        u_prev: Option<&[f64]>,
    ) -> Result<MheEstimate, MheError> {
        self.step_limited(y, d, u_prev, None)
    }

    /// As [`step`](Self::step), with Ipopt's iteration limit replaced by `max_iter` for
    /// this solve only (fault injection: forced solver failures).
    pub fn step_limited(
        &mut self,
        y: &[f64],
        d: &[f64],
        u_prev: Option<&[f64]>,
        max_iter: Option<u32>,
    ) -> Result<MheEstimate, MheError> {
        let started = Instant::now();
        let n = self.model.n_zones();
        let xs = self.model.states();
        check_len("y", y, self.model.measured().len())?;
        check_len("d", d, self.model.n_d())?;
        check_finite("d", d)?;
        if let Some(&value) = y.iter().find(|v| v.is_infinite()) {
            let index = y.iter().position(|v| *v == value).unwrap_or(0);
            return Err(MheError::NotFinite {
                what: "y",
                index,
                value,
            });
        }
        let sample = self.window.newest().map_or(0, |k| k + 1);
        let u_prev = match (sample, u_prev) {
            (0, _) => None,
            (_, Some(u)) => {
                check_len("u_prev", u, self.model.n_u())?;
                check_finite("u_prev", u)?;
                Some(u.to_vec())
            }
            (_, None) => return Err(MheError::MissingInput { sample }),
        };
        // One-step prediction from the previous estimate: seeds the new node.
        let prediction = match (&u_prev, self.prev_nodes.last()) {
            (Some(u), Some(x_prev)) => self.predict(x_prev, u),
            _ => None,
        };
        let ys = self.model.measured();
        let predicted_y = prediction.as_deref().map(|x| ys.of_state(x));
        // Defences on the raw data: stuck sensors and outliers become missing values.
        let defs = self.settings.defences.clone();
        let mut y_eff = self.defence.screen_stuck(&defs, y, predicted_y.as_deref());
        self.defence
            .gate(&defs, &mut y_eff, predicted_y.as_deref(), n);
        let y = y_eff.as_slice();
        // The transition about to leave a full window goes into the memory.
        if self.window.len() == self.settings.horizon + 1 {
            self.remember_oldest_transition();
        }
        self.window.push(
            WindowNode {
                y: y.to_vec(),
                d: d.to_vec(),
            },
            u_prev,
        );
        let intervals = self.window.intervals();
        // The new node's guess: the measurement, missing entries and the unmeasured mass
        // temperatures from the prediction (or the previous estimate's mass).
        let mass_hint = prediction
            .as_deref()
            .or(self.prev_nodes.last().map(|x| x.as_slice()))
            .map(|x| x[xs.t_m()].to_vec());
        let guess_new = ys.state_from(
            &fill_missing(y, predicted_y.as_deref(), n),
            mass_hint.as_deref(),
        );
        if intervals == 0 {
            self.prev_nodes = vec![guess_new.clone()];
            self.prev_start = sample;
            return Ok(MheEstimate {
                sample,
                xc: guess_new[xs.continuous()].to_vec(),
                xd: guess_new[xs.discrete()].to_vec(),
                params: self.p_hat.clone(),
                status: None,
                accepted: false,
                iterations: 0,
                wall_time: started.elapsed(),
                objective: f64::NAN,
                window: 0,
                warm: false,
                stats: None,
            });
        }
        if !self.problems.contains_key(&intervals) {
            let p = MheProblem::new(&self.model, &self.settings, intervals)?;
            self.problems.insert(intervals, p);
        }
        let start_sample = sample - intervals;
        // x̄: the previous window's estimate at this window's first sample.
        let x_bar = start_sample
            .checked_sub(self.prev_start)
            .and_then(|i| self.prev_nodes.get(i))
            .cloned()
            .unwrap_or_else(|| {
                // No estimate yet: no prior on the unmeasured mass (NaN drops its term).
                let mut x = self.state_guess(0);
                x[xs.t_m()].fill(f64::NAN);
                x
            });
        self.load(intervals, &x_bar);

        let warm = self.settings.warm_start
            && intervals == self.settings.horizon
            && self.warm.is_some()
            && self.prev_nodes.len() == intervals + 1;
        let problem = self.problems.get_mut(&intervals).expect("inserted above");
        let mut options = self.settings.solve_options(warm);
        if let Some(m) = max_iter {
            options = options.max_iter(m);
        }
        // The memory's slacks start on their rows: 10·net_c at p̂ for each slot's inputs.
        let slack_start: Vec<f64> = {
            let l = self.model.layout();
            let theta = &self.p_hat[l.cooling_net..l.cooling_net + l.cooling_params];
            (0..problem.memory.len())
                .map(|s| {
                    COOLING_NET_SCALE_K
                        * self
                            .model
                            .cooling_net()
                            .value(&self.memory.inputs_of(s), theta)
                })
                .collect()
        };
        let start = if warm {
            let w = self.warm.as_ref().expect("checked");
            let nlp = &problem.nlp;
            let mut x = nlp.shift_vars(&w.x);
            for (s, &v) in problem.node_states(intervals).iter().zip(&guess_new) {
                if let Src::Var(i) = s {
                    x[*i] = v;
                }
            }
            for &i in nlp.layout().discrete_noise(intervals - 1) {
                x[i] = 0.0;
            }
            for (m, v) in problem.memory.iter().zip(&slack_start) {
                if let Src::Var(i) = m.slack {
                    x[i] = *v;
                }
            }
            StartPoint::Warm(WarmStart {
                x,
                lambda: nlp.shift_rows(&w.lambda),
                z_lower: nlp.shift_vars(&w.z_lower),
                z_upper: nlp.shift_vars(&w.z_upper),
            })
        } else {
            // Nodes from the previous estimates where they overlap, the new node guessed.
            let nodes: Vec<Vec<f64>> = (0..=intervals)
                .map(|l| {
                    let t = start_sample + l;
                    t.checked_sub(self.prev_start)
                        .and_then(|i| self.prev_nodes.get(i))
                        .cloned()
                        .unwrap_or_else(|| {
                            if l == intervals {
                                guess_new.clone()
                            } else {
                                state_guess(&self.model, &self.window.node(l).y)
                            }
                        })
                })
                .collect();
            let xc: Vec<Vec<f64>> = nodes.iter().map(|x| x[xs.continuous()].to_vec()).collect();
            let xd: Vec<Vec<f64>> = nodes.iter().map(|x| x[xs.discrete()].to_vec()).collect();
            problem.nlp.set_guess_from_nodes(&xc, &xd);
            for (s, &v) in problem
                .nlp
                .layout()
                .params()
                .to_vec()
                .iter()
                .zip(&self.p_hat)
            {
                problem.nlp.set_value(*s, v);
            }
            for (m, &v) in problem.memory.iter().zip(&slack_start) {
                problem.nlp.set_value(m.slack, v);
            }
            StartPoint::Cold
        };
        let mut control = SolveControl::new();
        // A deadline too far to represent is no deadline (as in the MPC).
        if let Some(at) = self.settings.deadline.and_then(|d| started.checked_add(d)) {
            control = control.deadline(at);
        }
        let sol = nlp::solve(&mut problem.nlp, &options, &start, control)?;
        let solved = sol.status.is_success() && sol.x.iter().all(|v| v.is_finite());
        let candidate = solved.then(|| {
            let nodes: Vec<Vec<f64>> = (0..=intervals)
                .map(|l| problem.nlp.values(&problem.node_states(l), &sol.x))
                .collect();
            let p_new = problem.nlp.values(problem.nlp.layout().params(), &sol.x);
            (nodes, p_new)
        });
        // The guard: reject an update whose predictions explode (module `defences`).
        let checks = defs.guard || defs.max_consecutive_failures > 0;
        let verdict = match (&candidate, checks) {
            (Some((nodes, p_new)), true) => Some(self.judge_update(nodes, p_new, intervals)),
            _ => None,
        };
        let accepted = solved && verdict.is_none_or(|v| v.accept || !defs.guard);
        if solved && !accepted {
            self.defence.counts.rejected_updates += 1;
        } else if !solved {
            self.defence.counts.failed_solves += 1;
        }
        let (x_new, nodes) = if let (true, Some((nodes, p_new))) = (accepted, candidate) {
            if let Some(delta) = defs.huber_delta_k {
                self.defence.counts.robustified_residuals += ys
                    .of_state(&nodes[intervals])
                    .iter()
                    .zip(y)
                    .filter(|(x, y)| y.is_finite() && (*x - *y).abs() > delta)
                    .count();
            }
            if verdict.is_some_and(|v| v.replay_rmse_k <= defs.good_replay_rmse_k) {
                self.defence.last_good = Some(p_new.clone());
            }
            self.defence.consecutive_failures = 0;
            self.defence.any_accepted = true;
            self.p_hat = p_new;
            self.warm = (intervals == self.settings.horizon).then(|| sol.warm_start());
            (nodes[intervals].clone(), nodes)
        } else {
            // Keep p̂; the state is the one-step prediction (or the filled measurement).
            self.warm = None;
            let mut nodes: Vec<Vec<f64>> = (0..intervals)
                .map(|l| {
                    (start_sample + l)
                        .checked_sub(self.prev_start)
                        .and_then(|i| self.prev_nodes.get(i))
                        .cloned()
                        .unwrap_or_else(|| self.state_guess(l))
                })
                .collect();
            nodes.push(guess_new.clone());
            self.defence.consecutive_failures += 1;
            let k = defs.max_consecutive_failures;
            if k > 0 && self.defence.consecutive_failures >= k {
                // Restore the checkpoint and re-seed: the next window starts cold from
                // its (filled) measurements.
                if let Some(good) = &self.defence.last_good {
                    self.p_hat = good.clone();
                }
                self.defence.counts.restores += 1;
                self.defence.consecutive_failures = 0;
                nodes = (0..=intervals).map(|l| self.state_guess(l)).collect();
            }
            (guess_new, nodes)
        };
        self.prev_nodes = nodes;
        self.prev_start = start_sample;
        Ok(MheEstimate {
            sample,
            xc: x_new[xs.continuous()].to_vec(),
            xd: x_new[xs.discrete()].to_vec(),
            params: self.p_hat.clone(),
            status: Some(sol.status),
            accepted,
            iterations: sol.iterations,
            wall_time: started.elapsed(),
            objective: sol.objective,
            window: intervals,
            warm,
            stats: Some(sol.stats),
        })
    }

    /// Whether the guard would accept the parameters `p_new` as the update of the latest
    /// solve, judged against the current p̂ with the latest window and node estimates
    /// (`None` before a window with estimates at all its nodes exists). Every accepted
    /// solve goes through this check when `defences.guard` is on.
    pub fn guard_accepts(&self, p_new: &[f64]) -> Option<bool> {
        let intervals = self.window.intervals();
        if intervals == 0
            || p_new.len() != self.p_hat.len()
            || self.prev_nodes.len() != intervals + 1
            || self.window.oldest() != Some(self.prev_start)
        {
            return None;
        }
        let mut s = self.clone_light();
        s.settings.defences.guard = true;
        Some(s.judge_update(&self.prev_nodes, p_new, intervals).accept)
    }

    /// A copy without the cached NLPs (for checks that only simulate).
    fn clone_light(&self) -> Self {
        Self {
            model: self.model.clone(),
            settings: self.settings.clone(),
            problems: HashMap::new(),
            window: self.window.clone(),
            p_hat: self.p_hat.clone(),
            prev_nodes: self.prev_nodes.clone(),
            prev_start: self.prev_start,
            warm: None,
            defence: DefenceState::default(),
            memory: self.memory.clone(),
        }
    }

    /// The guard's verdict on the parameters `p_new` with the window's node estimates
    /// `nodes`, against the current p̂ (see the module `defences`).
    fn judge_update(&self, nodes: &[Vec<f64>], p_new: &[f64], intervals: usize) -> Verdict {
        let n = self.model.n_zones();
        let (xs, ys) = (self.model.states(), self.model.measured());
        let defs = &self.settings.defences;
        let meas: Vec<Vec<f64>> = (1..=intervals)
            .map(|l| self.window.node(l).y.clone())
            .collect();
        let replay = |p: &[f64]| -> f64 {
            let inputs: Vec<&[f64]> = (0..intervals).map(|l| self.window.input(l)).collect();
            let dist: Vec<&[f64]> = (0..intervals).map(|l| &self.window.node(l).d[..]).collect();
            match self.model.simulate(
                p,
                &nodes[0][xs.continuous()],
                &nodes[0][xs.discrete()],
                &inputs,
                &dist,
                self.settings.dt_s,
                PREDICTION_SUBSTEPS,
            ) {
                Ok(t) => {
                    let pred: Vec<Vec<f64>> = (1..=intervals)
                        .map(|k| {
                            let mut x = t.xc[k].clone();
                            x.extend_from_slice(&t.xd[k]);
                            ys.of_state(&x)
                        })
                        .collect();
                    let r = defences::rmse_zones_tsc(&pred, &meas, n);
                    if pred.iter().flatten().all(|v| v.is_finite()) {
                        r
                    } else {
                        f64::INFINITY
                    }
                }
                Err(_) => f64::INFINITY,
            }
        };
        let (z_lo, z_hi) = self.settings.zone_bounds_c;
        let (s_lo, s_hi) = self.settings.supply_bounds_c;
        let x_last = &nodes[intervals];
        let u_last = self.window.input(intervals - 1);
        let d_last = &self.window.node(intervals).d[..];
        let leaves_bounds = |p: &[f64]| -> bool {
            let steps = defs.prediction_steps.max(1);
            let inputs = vec![u_last; steps];
            let dist = vec![d_last; steps];
            match self.model.simulate(
                p,
                &x_last[xs.continuous()],
                &x_last[xs.discrete()],
                &inputs,
                &dist,
                self.settings.dt_s,
                PREDICTION_SUBSTEPS,
            ) {
                Ok(t) => !t.xc.iter().zip(&t.xd).all(|(xc, xd)| {
                    xc.iter()
                        .all(|v| v.is_finite() && (z_lo..=z_hi).contains(v))
                        && xd
                            .iter()
                            .all(|v| v.is_finite() && (s_lo..=s_hi).contains(v))
                }),
                Err(_) => true,
            }
        };
        let rmse_new = replay(p_new);
        if !defs.guard {
            return Verdict {
                accept: true,
                replay_rmse_k: rmse_new,
            };
        }
        let rmse_old = replay(&self.p_hat);
        let exploded = !rmse_new.is_nan()
            && rmse_new > defs.max_replay_rmse_k
            && (rmse_old.is_nan() || rmse_new > defs.replay_growth * rmse_old);
        let out = leaves_bounds(p_new) && !leaves_bounds(&self.p_hat);
        Verdict {
            accept: !(exploded || out),
            replay_rmse_k: rmse_new,
        }
    }

    /// Loads the window's data, x̄ and p̂ into the NLP of `intervals` intervals.
    fn load(&mut self, intervals: usize, x_bar: &[f64]) {
        let n = self.model.n_zones();
        let s = &self.settings;
        let groups = self.model.param_groups();
        let problem = self.problems.get_mut(&intervals).expect("built");
        let nlp = &mut problem.nlp;
        for l in 0..=intervals {
            let node = self.window.node(l);
            nlp.set_disturbance(l, &node.d);
            for (st, (&q, &y)) in problem.meas[l].iter().zip(&node.y).enumerate() {
                if y.is_finite() {
                    nlp.set_quad_offset(q, -y);
                    nlp.set_quad_weight(q, s.pv.for_measured(st, n));
                    nlp.set_quad_huber(q, s.defences.huber_delta_k);
                } else {
                    nlp.set_quad_offset(q, 0.0);
                    nlp.set_quad_weight(q, 0.0);
                }
            }
            if l < intervals {
                for (src, &u) in nlp
                    .layout()
                    .input(l)
                    .to_vec()
                    .iter()
                    .zip(self.window.input(l))
                {
                    nlp.set_value(*src, u);
                }
            }
        }
        let xs = self.model.states();
        for (st, (&q, &xb)) in problem.arrival.iter().zip(x_bar).enumerate() {
            if xb.is_finite() {
                nlp.set_quad_offset(q, -xb);
                nlp.set_quad_weight(q, s.px.for_kind(xs.kind(st)));
            } else {
                nlp.set_quad_offset(q, 0.0);
                nlp.set_quad_weight(q, 0.0);
            }
        }
        for (slot, m) in problem.memory.iter().enumerate() {
            let (target, weight) = match self.memory.slot(slot) {
                Some(t) => (t.target_k, s.memory.weight),
                None => (0.0, 0.0),
            };
            let inputs = self.memory.inputs_of(slot);
            for (&src, v) in m.inputs.iter().zip(inputs) {
                nlp.set_value(src, v);
            }
            nlp.set_value(m.target, target);
            nlp.set_quad_weight(m.quad, weight);
        }
        let idle = s.idle_hold.is_on().then(|| {
            s.idle_hold.idle_networks(
                &self.model,
                (0..=intervals).map(|l| {
                    let node = self.window.node(l);
                    (node.y.as_slice(), node.d.as_slice())
                }),
            )
        });
        for (j, (&q, &p)) in problem.param_reg.iter().zip(&self.p_hat).enumerate() {
            let g = groups[j];
            let scale = p.abs().max(s.param_floor.get(g));
            let hold = match &idle {
                Some(idle) if idle.holds(&self.model, j) => s.idle_hold.factor,
                _ => 1.0,
            };
            nlp.set_quad_offset(q, -p);
            nlp.set_quad_weight(q, hold * s.pp.get(g) / (scale * scale));
        }
    }

    /// x_{k} predicted from the estimate x_{k−1} with p̂ and the input u_{k−1} (the
    /// disturbances of the newest window node, i.e. those of k − 1).
    fn predict(&self, x_prev: &[f64], u: &[f64]) -> Option<Vec<f64>> {
        let xs = self.model.states();
        let d = &self.window.node(self.window.len() - 1).d;
        let traj = self
            .model
            .simulate(
                &self.p_hat,
                &x_prev[xs.continuous()],
                &x_prev[xs.discrete()],
                &[u],
                &[d],
                self.settings.dt_s,
                PREDICTION_SUBSTEPS,
            )
            .ok()?;
        let mut x = traj.xc[1].clone();
        x.extend_from_slice(&traj.xd[1]);
        let (z_lo, z_hi) = self.settings.zone_bounds_c;
        let (s_lo, s_hi) = self.settings.supply_bounds_c;
        for (i, v) in x.iter_mut().enumerate() {
            *v = if xs.continuous().contains(&i) {
                v.clamp(z_lo, z_hi)
            } else {
                v.clamp(s_lo, s_hi)
            };
        }
        Some(x)
    }

    /// A state guess for window node l from its measurement alone.
    fn state_guess(&self, l: usize) -> Vec<f64> {
        state_guess(&self.model, &self.window.node(l).y)
    }
}

/// The guard's verdict on one parameter update.
#[derive(Debug, Clone, Copy)]
struct Verdict {
    accept: bool,
    /// Window replay RMSE of the zones and T_sc with the new parameters, K.
    replay_rmse_k: f64,
}

/// A state guess from a measurement alone (gaps filled; each mass temperature at its
/// zone's air temperature).
fn state_guess(model: &LearnedModel, y: &[f64]) -> Vec<f64> {
    model
        .measured()
        .state_from(&fill_missing(y, None, model.n_zones()), None)
}

/// The measurement with its missing entries taken from `fallback`, or, without one, from
/// the mean of the measured states of the same group (T_sh from T_sc, then 20 °C).
fn fill_missing(y: &[f64], fallback: Option<&[f64]>, n: usize) -> Vec<f64> {
    let mean = |v: &[f64]| {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        (!f.is_empty()).then(|| f.iter().sum::<f64>() / f.len() as f64)
    };
    let zone_mean = mean(&y[..n]).unwrap_or(20.0);
    let sh_mean = mean(&y[n + 1..]);
    let t_sc = if y[n].is_finite() {
        y[n]
    } else {
        sh_mean.unwrap_or(20.0)
    };
    let sh_fill = sh_mean.unwrap_or(t_sc);
    y.iter()
        .enumerate()
        .map(|(i, &v)| {
            if v.is_finite() {
                v
            } else if let Some(f) = fallback {
                f[i]
            } else if i < n {
                zone_mean
            } else if i == n {
                t_sc
            } else {
                sh_fill
            }
        })
        .collect()
}

fn check_len(what: &'static str, v: &[f64], want: usize) -> Result<(), MheError> {
    if v.len() == want {
        Ok(())
    } else {
        Err(MheError::Shape {
            what,
            got: v.len(),
            want,
        })
    }
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), MheError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(MheError::NotFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}
