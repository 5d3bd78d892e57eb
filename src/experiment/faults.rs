//! Fault injection in the control period (issue 9): sensor dropouts (NaN), stuck sensors,
//! outlier spikes, forecast errors (ambient bias and noise, internal gains off by a
//! fraction), seized reheat valves and forced solver failures (an Ipopt iteration limit
//! on a fraction of the solves). Each fault is a rate or a size in [`FaultConfig`];
//! all zero (the default) injects nothing and leaves every run bit-identical.
//!
//! Reproducibility: every random decision is drawn from its own ChaCha8 stream seeded
//! by (experiment seed, fault kind, sample index), never from a shared sequential
//! stream, so a controller's faults depend only on the seed and the sample, not on how
//! many controllers ran before it in the process or what they drew. Worker processes
//! (`--jobs`) therefore inject exactly the faults of a single-process run, and every
//! controller of one run sees the same sensor, forecast and valve faults. Episodes (a
//! stuck sensor, a seized valve) carry state from sample to sample: the held value is the
//! reading at the episode's start.
//!
//! Sensor faults change only what the controller is given (`measured`); the KPIs and the
//! CSV use the plant's own values. T_amb at node 0 is a measurement and stays exact; the
//! forecast nodes 1..=N carry the ambient error, and the internal-gain error applies to
//! every node (gains are never measured, only scheduled). Valve faults act on the
//! simulated plant.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::plant::{AirTemperatures, Simulator};

use super::ExperimentError;

/// Rates and sizes of the injected faults; all zero injects nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FaultConfig {
    /// Probability per reading that a sensor value is missing (NaN).
    pub dropout_rate: f64,
    /// Probability per sample that a stuck-sensor episode starts (on a random sensor).
    pub stuck_rate: f64,
    /// Length of a stuck-sensor episode, samples.
    pub stuck_samples: usize,
    /// Probability per reading of an outlier spike.
    pub spike_rate: f64,
    /// Size of a spike (added with a random sign), K.
    pub spike_k: f64,
    /// Bias of the ambient-temperature forecast (nodes 1..=N), K.
    pub forecast_t_amb_bias_k: f64,
    /// Standard deviation of the ambient forecast's noise (nodes 1..=N), K.
    pub forecast_t_amb_noise_k: f64,
    /// Internal gains off by this fraction (each zone and day ×(1 ± it), random sign).
    pub forecast_gains_error: f64,
    /// Probability per sample that a reheat valve (random zone) seizes where it is.
    pub valve_stuck_rate: f64,
    /// Length of a seized-valve episode, samples.
    pub valve_stuck_samples: usize,
    /// Fraction of the solves (MHE and MPC, drawn apart) run with a tiny iteration limit.
    pub solver_failure_rate: f64,
    /// That iteration limit.
    pub solver_failure_iterations: u32,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            dropout_rate: 0.0,
            stuck_rate: 0.0,
            stuck_samples: 24,
            spike_rate: 0.0,
            spike_k: 5.0,
            forecast_t_amb_bias_k: 0.0,
            forecast_t_amb_noise_k: 0.0,
            forecast_gains_error: 0.0,
            valve_stuck_rate: 0.0,
            valve_stuck_samples: 72,
            solver_failure_rate: 0.0,
            solver_failure_iterations: 2,
        }
    }
}

impl FaultConfig {
    /// Whether anything is injected.
    pub fn is_active(&self) -> bool {
        self.sensors_active()
            || self.forecast_active()
            || self.valves_active()
            || self.solver_active()
    }
    fn sensors_active(&self) -> bool {
        self.dropout_rate > 0.0
            || (self.stuck_rate > 0.0 && self.stuck_samples > 0)
            || (self.spike_rate > 0.0 && self.spike_k != 0.0)
    }
    fn forecast_active(&self) -> bool {
        self.forecast_t_amb_bias_k != 0.0
            || self.forecast_t_amb_noise_k > 0.0
            || self.forecast_gains_error > 0.0
    }
    fn valves_active(&self) -> bool {
        self.valve_stuck_rate > 0.0 && self.valve_stuck_samples > 0
    }
    fn solver_active(&self) -> bool {
        self.solver_failure_rate > 0.0
    }

    /// Every fault at a "moderate" rate (the 30-day run): 1 % dropouts, a stuck sensor
    /// every ~2 days for 2 h, 0.5 % spikes of 5 K, ambient forecast +1 K bias and 0.5 K
    /// noise, gains ±30 %, a valve seizing every ~4 days for 6 h, 5 % forced failures.
    pub fn moderate() -> Self {
        Self {
            dropout_rate: 0.01,
            stuck_rate: 1.0 / 576.0,
            spike_rate: 0.005,
            forecast_t_amb_bias_k: 1.0,
            forecast_t_amb_noise_k: 0.5,
            forecast_gains_error: 0.3,
            valve_stuck_rate: 1.0 / 1152.0,
            solver_failure_rate: 0.05,
            ..Self::default()
        }
    }

    /// Checks the rates (in [0, 1]) and sizes (finite; the gains error in [0, 1)).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        for (field, v) in [
            ("faults.dropout_rate", self.dropout_rate),
            ("faults.stuck_rate", self.stuck_rate),
            ("faults.spike_rate", self.spike_rate),
            ("faults.valve_stuck_rate", self.valve_stuck_rate),
            ("faults.solver_failure_rate", self.solver_failure_rate),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(ExperimentError::config(
                    field,
                    v,
                    "a rate must be in [0, 1]",
                ));
            }
        }
        for (field, v) in [
            ("faults.spike_k", self.spike_k),
            ("faults.forecast_t_amb_bias_k", self.forecast_t_amb_bias_k),
        ] {
            if !v.is_finite() {
                return Err(ExperimentError::config(field, v, "must be finite"));
            }
        }
        if !(self.forecast_t_amb_noise_k.is_finite() && self.forecast_t_amb_noise_k >= 0.0) {
            return Err(ExperimentError::config(
                "faults.forecast_t_amb_noise_k",
                self.forecast_t_amb_noise_k,
                "must be finite and >= 0",
            ));
        }
        if !(0.0..1.0).contains(&self.forecast_gains_error) {
            return Err(ExperimentError::config(
                "faults.forecast_gains_error",
                self.forecast_gains_error,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }
}

/// How many faults of each kind were injected in one controller's run.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct FaultCounts {
    /// Readings replaced by NaN.
    pub dropouts: usize,
    /// Stuck-sensor episodes started.
    pub stuck_episodes: usize,
    /// Readings held by a stuck sensor.
    pub stuck_readings: usize,
    /// Outlier spikes.
    pub spikes: usize,
    /// Samples whose forecast carried errors.
    pub forecast_errors: usize,
    /// Reheat-valve seizures started.
    pub valve_stuck_episodes: usize,
    /// Samples with at least one seized valve.
    pub valve_stuck_samples: usize,
    /// MHE solves run with the failure iteration limit.
    pub forced_mhe_failures: usize,
    /// MPC solves run with the failure iteration limit.
    pub forced_mpc_failures: usize,
}

/// The faults section of one controller in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultReport {
    /// What was asked for.
    pub config: FaultConfig,
    /// What was injected.
    pub injected: FaultCounts,
    /// What the estimator's defences did over the control period (estimating
    /// controllers only).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub defences: Option<crate::mhe::DefenceCounts>,
}

/// Iteration limits forced on this sample's solves (`None`: the configured ones).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverFaults {
    /// For the MHE solve.
    pub mhe_max_iter: Option<u32>,
    /// For the MPC solve.
    pub mpc_max_iter: Option<u32>,
}

// Streams of the per-sample generators, one per kind of decision.
const K_SENSOR: u64 = 1;
const K_STUCK: u64 = 2;
const K_FORECAST: u64 = 3;
const K_GAINS: u64 = 4;
const K_VALVE: u64 = 5;
const K_SOLVER: u64 = 6;

/// The generator of one (kind, index) decision: a function of the seed only.
fn rng(seed: u64, kind: u64, index: u64) -> ChaCha8Rng {
    // SplitMix64 of the three words, so neighbouring indices give unrelated seeds.
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(kind.wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(index.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let mut r = ChaCha8Rng::seed_from_u64(z);
    r.set_stream(kind);
    r
}

/// Injects the faults of one controller's run, sample by sample from k = 0.
#[derive(Debug, Clone)]
pub struct FaultInjector {
    cfg: FaultConfig,
    seed: u64,
    n_zones: usize,
    /// Per sensor [T_z (n), T_sc, T_sh (n)]: (held value, samples left).
    stuck: Vec<Option<(f64, usize)>>,
    /// Per zone: samples left of a seized valve.
    valves: Vec<usize>,
    counts: FaultCounts,
}

impl FaultInjector {
    /// An injector for `n_zones` zones.
    pub fn new(cfg: FaultConfig, seed: u64, n_zones: usize) -> Self {
        Self {
            cfg,
            seed,
            n_zones,
            stuck: vec![None; 2 * n_zones + 1],
            valves: vec![0; n_zones],
            counts: FaultCounts::default(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &FaultConfig {
        &self.cfg
    }

    /// The counts so far.
    pub fn counts(&self) -> &FaultCounts {
        &self.counts
    }

    /// The sensor faults of sample `k` applied to a copy of `m` (call once per sample,
    /// in order).
    pub fn sensors(&mut self, k: usize, m: &AirTemperatures) -> AirTemperatures {
        let n = self.n_zones;
        let mut y = m.t_a_c.clone();
        y.push(m.t_sc_c);
        y.extend_from_slice(&m.t_sh_c);
        let c = &self.cfg;
        // A new stuck episode on a random sensor.
        if c.stuck_rate > 0.0 && c.stuck_samples > 0 {
            let mut r = rng(self.seed, K_STUCK, k as u64);
            if r.random::<f64>() < c.stuck_rate {
                let j = r.random_range(0..y.len());
                if self.stuck[j].is_none() {
                    self.stuck[j] = Some((y[j], c.stuck_samples));
                    self.counts.stuck_episodes += 1;
                }
            }
        }
        let mut r = rng(self.seed, K_SENSOR, k as u64);
        for (j, v) in y.iter_mut().enumerate() {
            // Fixed draws per reading, whatever happens to it.
            let (u_spike, sign, u_drop): (f64, bool, f64) = (r.random(), r.random(), r.random());
            if let Some((held, left)) = &mut self.stuck[j] {
                *v = *held;
                self.counts.stuck_readings += 1;
                *left -= 1;
                if *left == 0 {
                    self.stuck[j] = None;
                }
                continue;
            }
            if u_spike < c.spike_rate && c.spike_k != 0.0 {
                *v += if sign { c.spike_k } else { -c.spike_k };
                self.counts.spikes += 1;
            }
            if u_drop < c.dropout_rate {
                *v = f64::NAN;
                self.counts.dropouts += 1;
            }
        }
        AirTemperatures {
            t_a_c: y[..n].to_vec(),
            t_sc_c: y[n],
            t_sh_c: y[n + 1..].to_vec(),
        }
    }

    /// The ambient-forecast offsets of sample `k` at nodes 0..=horizon (node 0 is 0).
    pub fn t_amb_offsets(&mut self, k: usize, horizon: usize) -> Vec<f64> {
        let c = &self.cfg;
        let mut r = rng(self.seed, K_FORECAST, k as u64);
        (0..=horizon)
            .map(|l| {
                let xi: f64 = r.sample(StandardNormal);
                if l == 0 {
                    0.0
                } else {
                    c.forecast_t_amb_bias_k + c.forecast_t_amb_noise_k * xi
                }
            })
            .collect()
    }

    /// The internal-gain factor of zone `zone` on the calendar day containing `t_s`.
    pub fn gain_factor(&self, t_s: f64, zone: usize) -> f64 {
        let g = self.cfg.forecast_gains_error;
        if g == 0.0 {
            return 1.0;
        }
        let day = (t_s / 86_400.0).floor() as u64;
        let mut r = rng(self.seed, K_GAINS, day * 1024 + zone as u64);
        if r.random::<bool>() {
            1.0 + g
        } else {
            1.0 - g
        }
    }

    /// Whether sample `k`'s forecast carries errors (and counts it).
    pub fn forecast_active(&mut self) -> bool {
        let on = self.cfg.forecast_active();
        if on {
            self.counts.forecast_errors += 1;
        }
        on
    }

    /// Seizes and frees reheat valves of `sim` for sample `k`.
    pub fn valves(&mut self, k: usize, sim: &mut Simulator) {
        let c = &self.cfg;
        if !(c.valve_stuck_rate > 0.0 && c.valve_stuck_samples > 0) {
            return;
        }
        let mut r = rng(self.seed, K_VALVE, k as u64);
        if r.random::<f64>() < c.valve_stuck_rate {
            let i = r.random_range(0..self.n_zones);
            if self.valves[i] == 0 {
                self.valves[i] = c.valve_stuck_samples;
                self.counts.valve_stuck_episodes += 1;
            }
        }
        let mut any = false;
        for (i, left) in self.valves.iter_mut().enumerate() {
            sim.set_reheat_valve_frozen(i, *left > 0);
            if *left > 0 {
                any = true;
                *left -= 1;
            }
        }
        if any {
            self.counts.valve_stuck_samples += 1;
        }
    }

    /// The iteration limits forced on sample `k`'s solves.
    pub fn solver(&self, k: usize) -> SolverFaults {
        let c = &self.cfg;
        if c.solver_failure_rate <= 0.0 {
            return SolverFaults::default();
        }
        let mut r = rng(self.seed, K_SOLVER, k as u64);
        let (a, b): (f64, f64) = (r.random(), r.random());
        let lim = Some(c.solver_failure_iterations);
        SolverFaults {
            mhe_max_iter: if a < c.solver_failure_rate { lim } else { None },
            mpc_max_iter: if b < c.solver_failure_rate { lim } else { None },
        }
    }

    /// Counts the forced solves that a controller actually ran.
    pub fn count_solves(&mut self, forced: SolverFaults, ran_mhe: bool, ran_mpc: bool) {
        if forced.mhe_max_iter.is_some() && ran_mhe {
            self.counts.forced_mhe_failures += 1;
        }
        if forced.mpc_max_iter.is_some() && ran_mpc {
            self.counts.forced_mpc_failures += 1;
        }
    }
}
