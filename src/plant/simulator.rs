//! The ground-truth simulator: integrates `PlantDynamics::eval` with fixed-step RK4 over
//! each sample, meters coil energy, draws the unmeasured AR(1) heat disturbance Q_other
//! and adds measurement noise (docs/design.md §4).
//!
//! Energy metering: P_c and P_h are integrated as extra RK4 quadrature states, i.e. with
//! the weights h/6·(1, 2, 2, 1) on their values at the four RK4 stage points (Simpson's
//! rule on each substep, with the midpoint taken as the mean of the two midpoint stages),
//! so the meters are as accurate as the state.
//!
//! Two `ChaCha8Rng` streams of one seed: stream 1 drives Q_other, stream 2 the
//! measurement noise. Each sample draws a fixed number of numbers from each, so two
//! controllers forked from one `Simulator` (it is `Clone`) see the same disturbances.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::SmoothMap;

use super::{PlantDynamics, PlantLayout, PlantOutputs, PlantParams, ValveMode};

/// The measured disturbances at one instant (Q_other is the simulator's own).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantDisturbance {
    /// Outdoor dry-bulb T_amb, °C.
    pub t_amb_c: f64,
    /// Irradiance on each zone's facade, W/m² (0 for interior zones).
    pub i_facade_w_per_m2: Vec<f64>,
    /// Internal gains per zone Q_occ,i, W.
    pub q_occ_w: Vec<f64>,
}

/// A source of disturbances at any time t_s (seconds from the simulation's time origin);
/// the simulator samples it at the RK4 stage times.
pub trait Disturbance {
    /// Disturbances at time `t_s`.
    fn at(&self, t_s: f64) -> PlantDisturbance;
}

impl<F: Fn(f64) -> PlantDisturbance> Disturbance for F {
    fn at(&self, t_s: f64) -> PlantDisturbance {
        self(t_s)
    }
}

/// Simulator settings; `Default` gives docs/design.md §4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimulatorConfig {
    /// Sample time Δt, s.
    pub dt_s: f64,
    /// RK4 step, s; must divide Δt.
    pub rk4_step_s: f64,
    /// Time constant of the AR(1) Q_other process, s.
    pub q_other_tau_s: f64,
    /// Stationary standard deviation of Q_other per m² of floor, W/m².
    pub q_other_std_w_per_m2: f64,
    /// Standard deviation σ_v of the additive measurement noise, K.
    pub noise_std_k: f64,
    /// Seed of both random streams.
    pub seed: u64,
}

impl Default for SimulatorConfig {
    fn default() -> Self {
        Self {
            dt_s: 300.0,
            rk4_step_s: 15.0,
            q_other_tau_s: 3600.0,
            q_other_std_w_per_m2: 1.0,
            noise_std_k: 0.2,
            seed: 0,
        }
    }
}

/// Supply and zone air temperatures, the quantities the building-management system logs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AirTemperatures {
    /// Cooling-coil supply T_sc, °C.
    pub t_sc_c: f64,
    /// Reheat supply T_sh,i, °C.
    pub t_sh_c: Vec<f64>,
    /// Zone air T_a,i, °C.
    pub t_a_c: Vec<f64>,
}

/// What one sample returns: noisy and noise-free measurements, the true state, and the
/// energy metered over the sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantMeasurement {
    /// Time of the measurement, s.
    pub t_s: f64,
    /// With additive Gaussian noise σ_v.
    pub measured: AirTemperatures,
    /// Noise-free values.
    pub exact: AirTemperatures,
    /// Noise-free mixed-air temperature T_mix, °C.
    pub t_mix_c: f64,
    /// Cooling-coil power at t_s, W.
    pub p_c_w: f64,
    /// Total reheat power at t_s, W.
    pub p_h_w: f64,
    /// Cooling-coil energy over the sample just finished, kWh (0 for `measure`).
    pub cooling_kwh: f64,
    /// Reheat energy over the sample just finished, kWh (0 for `measure`).
    pub heating_kwh: f64,
    /// The true plant state x at t_s.
    pub state: Vec<f64>,
    /// Q_other,i applied over the sample just finished, W.
    pub q_other_w: Vec<f64>,
}

/// Why the simulator refused a call.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A configuration value is unusable.
    #[error("simulator config: field `{field}` = {value}: {reason}")]
    Config {
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A vector has the wrong length.
    #[error("`{what}` has length {got}, expected {expected}")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A number is NaN or infinite.
    #[error("`{what}`[{index}] is not finite ({value}) at t = {t_s} s")]
    NonFinite {
        /// Which vector.
        what: &'static str,
        /// Entry.
        index: usize,
        /// The value.
        value: f64,
        /// Simulation time.
        t_s: f64,
    },
}

fn check_finite(what: &'static str, v: &[f64], t_s: f64) -> Result<(), SimError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SimError::NonFinite {
            what,
            index,
            value: v[index],
            t_s,
        }),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), SimError> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(SimError::Length {
            what,
            expected,
            got: v.len(),
        })
    }
}

/// Number of RK4 steps per sample; the step must be positive and divide Δt.
fn substeps(dt_s: f64, rk4_step_s: f64) -> Result<usize, SimError> {
    let ratio = dt_s / rk4_step_s;
    let n = ratio.round();
    if rk4_step_s.is_finite() && rk4_step_s > 0.0 && n >= 1.0 && (ratio - n).abs() <= 1e-9 * ratio {
        Ok(n as usize)
    } else {
        Err(SimError::Config {
            field: "rk4_step_s",
            value: rk4_step_s,
            reason: "must be > 0 and divide dt_s",
        })
    }
}

/// The ground-truth plant: true state, time, AR(1) disturbance and random streams.
#[derive(Debug, Clone)]
pub struct Simulator {
    dynamics: PlantDynamics,
    outputs: PlantOutputs,
    cfg: SimulatorConfig,
    n_sub: usize,
    x: Vec<f64>,
    t0_s: f64,
    k: u64,
    q_other_w: Vec<f64>,
    rng_process: ChaCha8Rng,
    rng_noise: ChaCha8Rng,
    cooling_kwh_total: f64,
    heating_kwh_total: f64,
}

impl Simulator {
    /// A simulator with PI loops starting from state `x0` at time `t0_s`. Q_other starts
    /// from a draw of its stationary distribution.
    pub fn new(
        params: PlantParams,
        cfg: SimulatorConfig,
        x0: Vec<f64>,
        t0_s: f64,
    ) -> Result<Self, SimError> {
        Self::with_valve_mode(params, cfg, x0, t0_s, ValveMode::PiLoops)
    }

    /// As `new`, with a chosen valve mode (`Held` freezes valves and integrators).
    pub fn with_valve_mode(
        params: PlantParams,
        cfg: SimulatorConfig,
        x0: Vec<f64>,
        t0_s: f64,
        mode: ValveMode,
    ) -> Result<Self, SimError> {
        let bad = |field, value, reason| {
            Err(SimError::Config {
                field,
                value,
                reason,
            })
        };
        for (field, value) in [
            ("dt_s", cfg.dt_s),
            ("rk4_step_s", cfg.rk4_step_s),
            ("q_other_tau_s", cfg.q_other_tau_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        for (field, value) in [
            ("q_other_std_w_per_m2", cfg.q_other_std_w_per_m2),
            ("noise_std_k", cfg.noise_std_k),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "must be finite and >= 0");
            }
        }
        let n_sub = substeps(cfg.dt_s, cfg.rk4_step_s)?;
        if !t0_s.is_finite() {
            return bad("t0_s", t0_s, "must be finite");
        }
        let l = params.layout();
        check_len("x0", &x0, l.n_state())?;
        check_finite("x0", &x0, t0_s)?;
        let mut rng_process = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng_process.set_stream(1);
        let mut rng_noise = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng_noise.set_stream(2);
        let q_other_w = params
            .floor_area_m2
            .iter()
            .map(|a| {
                let xi: f64 = rng_process.sample(StandardNormal);
                cfg.q_other_std_w_per_m2 * a * xi
            })
            .collect();
        Ok(Self {
            dynamics: PlantDynamics::with_mode(params.clone(), mode),
            outputs: PlantOutputs::new(params),
            n_sub,
            cfg,
            x: x0,
            t0_s,
            k: 0,
            q_other_w,
            rng_process,
            rng_noise,
            cooling_kwh_total: 0.0,
            heating_kwh_total: 0.0,
        })
    }

    /// Changes the RK4 step (must divide Δt); with `clone` this replays a run at another step.
    pub fn set_rk4_step_s(&mut self, rk4_step_s: f64) -> Result<(), SimError> {
        self.n_sub = substeps(self.cfg.dt_s, rk4_step_s)?;
        self.cfg.rk4_step_s = rk4_step_s;
        Ok(())
    }

    /// Current simulation time, s.
    pub fn time_s(&self) -> f64 {
        self.t0_s + self.k as f64 * self.cfg.dt_s
    }
    /// Samples advanced so far.
    pub fn samples(&self) -> u64 {
        self.k
    }
    /// The true state x.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
    /// Replaces the true state (same layout).
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), SimError> {
        check_len("x", x, self.layout().n_state())?;
        check_finite("x", x, self.time_s())?;
        self.x.copy_from_slice(x);
        Ok(())
    }
    /// Q_other,i that the next sample will apply, W.
    pub fn q_other_w(&self) -> &[f64] {
        &self.q_other_w
    }
    /// Cooling-coil energy since construction, kWh.
    pub fn cooling_kwh_total(&self) -> f64 {
        self.cooling_kwh_total
    }
    /// Reheat energy since construction, kWh.
    pub fn heating_kwh_total(&self) -> f64 {
        self.heating_kwh_total
    }
    /// Settings.
    pub fn config(&self) -> &SimulatorConfig {
        &self.cfg
    }
    /// Vector layouts.
    pub fn layout(&self) -> PlantLayout {
        self.dynamics.layout()
    }
    /// The plant parameters.
    pub fn params(&self) -> &PlantParams {
        self.dynamics.params()
    }
    /// Seizes or frees zone `zone`'s reheat valve at its current position (fault
    /// injection; see `PlantDynamics::set_reheat_valve_frozen`).
    pub fn set_reheat_valve_frozen(&mut self, zone: usize, frozen: bool) {
        self.dynamics.set_reheat_valve_frozen(zone, frozen);
    }

    /// The right-hand side being integrated.
    pub fn dynamics(&self) -> &PlantDynamics {
        &self.dynamics
    }
    /// The output map used for measurements and energy.
    pub fn outputs(&self) -> &PlantOutputs {
        &self.outputs
    }

    /// Data vector d = [T_amb, I_facade, Q_occ, Q_other] at one instant.
    fn data(&self, d: &PlantDisturbance, t_s: f64, c: &mut [f64]) -> Result<(), SimError> {
        let l = self.layout();
        check_len("i_facade_w_per_m2", &d.i_facade_w_per_m2, l.n)?;
        check_len("q_occ_w", &d.q_occ_w, l.n)?;
        c[l.t_amb()] = d.t_amb_c;
        for i in 0..l.n {
            c[l.i_facade(i)] = d.i_facade_w_per_m2[i];
            c[l.q_occ(i)] = d.q_occ_w[i];
            c[l.q_other(i)] = self.q_other_w[i];
        }
        check_finite("disturbance", c, t_s)
    }

    /// dx/dt at (x, u, c) into `dx`; also returns (P_c, P_h) at that point.
    fn stage(
        &self,
        zbuf: &mut [f64],
        x: &[f64],
        c: &[f64],
        dx: &mut [f64],
        y: &mut [f64],
    ) -> (f64, f64) {
        let ns = x.len();
        zbuf[..ns].copy_from_slice(x);
        self.dynamics.eval(zbuf, c, dx);
        self.outputs.eval(x, c, y);
        (y[self.outputs.p_c_index()], y[self.outputs.p_h_index()])
    }

    /// Applies u = [T_cs, T_zs (n)] for one sample Δt and returns the measurement at its end.
    pub fn advance(
        &mut self,
        u: &[f64],
        disturbance: &dyn Disturbance,
    ) -> Result<PlantMeasurement, SimError> {
        let l = self.layout();
        let (ns, nd) = (l.n_state(), l.n_data());
        check_len("u", u, l.n_input())?;
        check_finite("u", u, self.time_s())?;
        let t_start = self.time_s();
        let h = self.cfg.dt_s / self.n_sub as f64;
        let mut zbuf = vec![0.0; ns + l.n_input()];
        zbuf[ns..].copy_from_slice(u);
        let (mut c0, mut c_half, mut c1) = (vec![0.0; nd], vec![0.0; nd], vec![0.0; nd]);
        let mut y = vec![0.0; self.outputs.n_out()];
        let mut k1 = vec![0.0; ns];
        let mut k2 = vec![0.0; ns];
        let mut k3 = vec![0.0; ns];
        let mut k4 = vec![0.0; ns];
        let mut xs = vec![0.0; ns];
        let (mut e_c_j, mut e_h_j) = (0.0, 0.0);
        self.data(&disturbance.at(t_start), t_start, &mut c0)?;
        let mut x = self.x.clone();
        for s in 0..self.n_sub {
            let t = t_start + s as f64 * h;
            self.data(&disturbance.at(t + 0.5 * h), t + 0.5 * h, &mut c_half)?;
            self.data(&disturbance.at(t + h), t + h, &mut c1)?;
            let p1 = self.stage(&mut zbuf, &x, &c0, &mut k1, &mut y);
            for j in 0..ns {
                xs[j] = x[j] + 0.5 * h * k1[j];
            }
            let p2 = self.stage(&mut zbuf, &xs, &c_half, &mut k2, &mut y);
            for j in 0..ns {
                xs[j] = x[j] + 0.5 * h * k2[j];
            }
            let p3 = self.stage(&mut zbuf, &xs, &c_half, &mut k3, &mut y);
            for j in 0..ns {
                xs[j] = x[j] + h * k3[j];
            }
            let p4 = self.stage(&mut zbuf, &xs, &c1, &mut k4, &mut y);
            for j in 0..ns {
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            e_c_j += h / 6.0 * (p1.0 + 2.0 * p2.0 + 2.0 * p3.0 + p4.0);
            e_h_j += h / 6.0 * (p1.1 + 2.0 * p2.1 + 2.0 * p3.1 + p4.1);
            std::mem::swap(&mut c0, &mut c1);
        }
        let t_end = t_start + self.cfg.dt_s;
        // On divergence the simulator keeps its last finite state.
        check_finite("state", &x, t_end)?;
        self.x = x;
        self.k += 1;
        let q_applied = self.q_other_w.clone();
        self.update_q_other();
        let (cooling_kwh, heating_kwh) = (e_c_j / 3.6e6, e_h_j / 3.6e6);
        self.cooling_kwh_total += cooling_kwh;
        self.heating_kwh_total += heating_kwh;
        let mut m = self.measure_with(&c0, t_end);
        m.cooling_kwh = cooling_kwh;
        m.heating_kwh = heating_kwh;
        m.q_other_w = q_applied;
        Ok(m)
    }

    /// Measurement at the current time without advancing (draws measurement noise).
    pub fn measure(&mut self, disturbance: &dyn Disturbance) -> Result<PlantMeasurement, SimError> {
        let t = self.time_s();
        let mut c = vec![0.0; self.layout().n_data()];
        self.data(&disturbance.at(t), t, &mut c)?;
        Ok(self.measure_with(&c, t))
    }

    fn measure_with(&mut self, c: &[f64], t_s: f64) -> PlantMeasurement {
        let n = self.layout().n;
        let mut y = vec![0.0; self.outputs.n_out()];
        self.outputs.eval(&self.x, c, &mut y);
        let exact = AirTemperatures {
            t_sc_c: y[self.outputs.t_sc_index()],
            t_sh_c: (0..n).map(|i| y[self.outputs.t_sh_index(i)]).collect(),
            t_a_c: self.x[..n].to_vec(),
        };
        let sigma = self.cfg.noise_std_k;
        let rng = &mut self.rng_noise;
        let mut noisy = |v: f64| {
            let xi: f64 = rng.sample(StandardNormal);
            v + sigma * xi
        };
        let measured = AirTemperatures {
            t_sc_c: noisy(exact.t_sc_c),
            t_sh_c: exact.t_sh_c.iter().map(|&v| noisy(v)).collect(),
            t_a_c: exact.t_a_c.iter().map(|&v| noisy(v)).collect(),
        };
        PlantMeasurement {
            t_s,
            measured,
            exact,
            t_mix_c: y[self.outputs.t_mix_index()],
            p_c_w: y[self.outputs.p_c_index()],
            p_h_w: y[self.outputs.p_h_index()],
            cooling_kwh: 0.0,
            heating_kwh: 0.0,
            state: self.x.clone(),
            q_other_w: self.q_other_w.clone(),
        }
    }

    /// q ← a q + √(1 − a²) σ_i ξ with a = e^{−Δt/τ}: stationary std σ_i = σ·A_f,i.
    fn update_q_other(&mut self) {
        let a = (-self.cfg.dt_s / self.cfg.q_other_tau_s).exp();
        let b = (1.0 - a * a).sqrt();
        let areas = &self.dynamics.params().floor_area_m2;
        for (q, area) in self.q_other_w.iter_mut().zip(areas) {
            let xi: f64 = self.rng_process.sample(StandardNormal);
            *q = a * *q + b * self.cfg.q_other_std_w_per_m2 * area * xi;
        }
    }
}
