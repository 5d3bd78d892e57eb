//! What the identification loop runs against: the ground-truth plant in its weather and
//! schedule, or (for identifiability tests) the learned model itself with known
//! parameters. Both give noisy and noise-free measurements of the 2n + 1 learned-model
//! states [T_z (n), T_sc, T_sh (n)] and the model's disturbance vector.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::IdentificationError;
use crate::building::Building;
use crate::model::learned::Measured;
use crate::model::LearnedModel;
use crate::plant::{PlantMeasurement, Simulator, SimulatorConfig};
use crate::site::Site;
use crate::weather::Weather;

/// One measurement of the learned-model states, noisy and exact.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSample {
    /// Time, s.
    pub t_s: f64,
    /// With measurement noise: [T_z (n), T_sc, T_sh (n)], °C.
    pub measured: Vec<f64>,
    /// Noise-free.
    pub exact: Vec<f64>,
}

/// A plant the identification loop can drive one sample at a time.
pub trait IdentificationPlant {
    /// Number of zones n.
    fn n_zones(&self) -> usize;
    /// Current time, s.
    fn time_s(&self) -> f64;
    /// The learned model's disturbance vector d = [T_amb, GHI, Q_occ (n)] at `t_s`.
    fn model_disturbance(&self, t_s: f64) -> Vec<f64>;
    /// Measures the present state without advancing.
    fn measure(&mut self) -> Result<StateSample, IdentificationError>;
    /// Applies u = [T_cs, T_zs (n)] for one sample and measures at its end.
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError>;
}

/// The ground-truth plant (docs/design.md §4) in its site.
#[derive(Debug, Clone)]
pub struct BuildingPlant {
    sim: Simulator,
    site: Site,
}

pub(crate) fn states_of(m: &PlantMeasurement) -> (Vec<f64>, Vec<f64>) {
    let pack = |a: &crate::plant::AirTemperatures| Measured::pack(&a.t_a_c, a.t_sc_c, &a.t_sh_c);
    (pack(&m.measured), pack(&m.exact))
}

impl BuildingPlant {
    /// The plant of `building` from a quiescent state at `initial_c` at time `t0_s`.
    pub fn new(
        building: &Building,
        weather: Weather,
        config: SimulatorConfig,
        t0_s: f64,
        initial_c: f64,
    ) -> Result<Self, IdentificationError> {
        let site = Site::new(weather, building.clone())?;
        let params = site.plant_params().clone();
        let x0 = params.initial_state(initial_c);
        let sim = Simulator::new(params, config, x0, t0_s)?;
        Ok(Self { sim, site })
    }

    /// The simulator (true state, energy meters).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The site.
    pub fn site(&self) -> &Site {
        &self.site
    }
}

impl IdentificationPlant for BuildingPlant {
    fn n_zones(&self) -> usize {
        self.site.n_zones()
    }
    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }
    fn model_disturbance(&self, t_s: f64) -> Vec<f64> {
        self.site.learned_disturbance(t_s)
    }
    fn measure(&mut self) -> Result<StateSample, IdentificationError> {
        let m = self.sim.measure(&self.site)?;
        let (measured, exact) = states_of(&m);
        Ok(StateSample {
            t_s: m.t_s,
            measured,
            exact,
        })
    }
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError> {
        let m = self.sim.advance(u, &self.site)?;
        let (measured, exact) = states_of(&m);
        Ok(StateSample {
            t_s: m.t_s,
            measured,
            exact,
        })
    }
}

/// The learned model with known parameters as the plant (identifiability tests): RK4
/// with 15 s steps, Gaussian measurement noise, disturbances from a site.
#[derive(Debug, Clone)]
pub struct LearnedPlant {
    model: LearnedModel,
    params: Vec<f64>,
    site: Site,
    x: Vec<f64>,
    t_s: f64,
    dt_s: f64,
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl LearnedPlant {
    /// The model with `params`, starting at state `x0` (the model's layout) at `t0_s`,
    /// with noise σ `noise_std_k` drawn from `seed`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: LearnedModel,
        params: Vec<f64>,
        site: Site,
        x0: Vec<f64>,
        t0_s: f64,
        dt_s: f64,
        noise_std_k: f64,
        seed: u64,
    ) -> Result<Self, IdentificationError> {
        let want = model.states().len();
        if x0.len() != want {
            return Err(IdentificationError::Shape {
                what: "x0",
                got: x0.len(),
                want,
            });
        }
        if params.len() != model.n_params() {
            return Err(IdentificationError::Shape {
                what: "params",
                got: params.len(),
                want: model.n_params(),
            });
        }
        let noise = Normal::new(0.0, noise_std_k).map_err(|_| IdentificationError::Config {
            field: "noise_std_k",
            value: noise_std_k,
            reason: "must be finite and >= 0",
        })?;
        Ok(Self {
            model,
            params,
            site,
            x: x0,
            t_s: t0_s,
            dt_s,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    fn sample(&mut self) -> StateSample {
        let exact = self.model.measured().of_state(&self.x);
        let measured = exact
            .iter()
            .map(|v| v + self.noise.sample(&mut self.rng))
            .collect();
        StateSample {
            t_s: self.t_s,
            measured,
            exact,
        }
    }
}

impl LearnedPlant {
    /// The true state x (the model's layout, mass temperatures included for the two-node
    /// zone), which the measurements only partly show.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
}

impl IdentificationPlant for LearnedPlant {
    fn n_zones(&self) -> usize {
        self.model.n_zones()
    }
    fn time_s(&self) -> f64 {
        self.t_s
    }
    fn model_disturbance(&self, t_s: f64) -> Vec<f64> {
        self.site.learned_disturbance(t_s)
    }
    fn measure(&mut self) -> Result<StateSample, IdentificationError> {
        Ok(self.sample())
    }
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError> {
        let x = self.model.states();
        let d = self.site.learned_disturbance(self.t_s);
        let substeps = (self.dt_s / 15.0).round().max(1.0) as usize;
        let traj = self.model.simulate(
            &self.params,
            &self.x[x.continuous()],
            &self.x[x.discrete()],
            &[u],
            &[d],
            self.dt_s,
            substeps,
        )?;
        self.x = traj.xc[1].clone();
        self.x.extend_from_slice(&traj.xd[1]);
        self.t_s += self.dt_s;
        Ok(self.sample())
    }
}
