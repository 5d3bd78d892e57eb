//! What the identification loop runs against: the ground-truth plant in its weather and
//! schedule, or (for identifiability tests) the learned model itself with known
//! parameters. Both give noisy and noise-free measurements of the 2n + 1 learned-model
//! states [T_z (n), T_sc, T_sh (n)] and the model's disturbance vector.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::IdentificationError;
use crate::building::Building;
use crate::model::LearnedModel;
use crate::plant::{PlantDisturbance, PlantMeasurement, PlantParams, Simulator, SimulatorConfig};
use crate::schedule::Schedule;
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

/// Weather, schedule and the building data the disturbances need.
#[derive(Debug, Clone)]
pub struct Site {
    /// Weather year.
    pub weather: Weather,
    /// Internal gains and comfort schedules on the weather's calendar.
    pub schedule: Schedule,
    /// Facade azimuth per zone (NaN for interior zones: no facade irradiance).
    pub azimuths_deg: Vec<f64>,
    /// Floor area per zone, m² (scales the internal gains).
    pub floor_areas_m2: Vec<f64>,
}

impl Site {
    /// The site of `building` with `weather` and the medium-office schedules.
    pub fn new(building: &Building, weather: Weather) -> Self {
        let schedule = Schedule::medium_office(weather.calendar());
        Self {
            azimuths_deg: building
                .zones
                .iter()
                .map(|z| z.facade_azimuth_deg.unwrap_or(f64::NAN))
                .collect(),
            floor_areas_m2: building.zones.iter().map(|z| z.floor_area_m2).collect(),
            weather,
            schedule,
        }
    }

    /// The plant's disturbances at `t_s` (facade irradiance, internal gains).
    pub fn plant_disturbance(&self, t_s: f64) -> PlantDisturbance {
        let n = self.azimuths_deg.len();
        let mut i_facade = vec![0.0; n];
        self.weather
            .facade_irradiances_into(t_s, &self.azimuths_deg, &mut i_facade);
        for (v, az) in i_facade.iter_mut().zip(&self.azimuths_deg) {
            if az.is_nan() {
                *v = 0.0;
            }
        }
        PlantDisturbance {
            t_amb_c: self.weather.at(t_s).t_amb_c,
            i_facade_w_per_m2: i_facade,
            q_occ_w: self.schedule.internal_gains_w(t_s, &self.floor_areas_m2),
        }
    }

    /// The learned model's measured disturbances at `t_s`: [T_amb, GHI, Q_occ (n)].
    pub fn model_disturbance(&self, t_s: f64) -> Vec<f64> {
        let w = self.weather.at(t_s);
        let mut d = vec![w.t_amb_c, w.ghi_w_per_m2];
        d.extend(self.schedule.internal_gains_w(t_s, &self.floor_areas_m2));
        d
    }
}

/// The ground-truth plant (docs/design.md §4) in its site.
#[derive(Debug, Clone)]
pub struct BuildingPlant {
    sim: Simulator,
    site: Site,
}

pub(crate) fn states_of(m: &PlantMeasurement) -> (Vec<f64>, Vec<f64>) {
    let pack = |a: &crate::plant::AirTemperatures| {
        let mut v = a.t_a_c.clone();
        v.push(a.t_sc_c);
        v.extend_from_slice(&a.t_sh_c);
        v
    };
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
        let params = PlantParams::from_building(building)?;
        let x0 = params.initial_state(initial_c);
        let sim = Simulator::new(params, config, x0, t0_s)?;
        Ok(Self {
            sim,
            site: Site::new(building, weather),
        })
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
        self.site.floor_areas_m2.len()
    }
    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }
    fn model_disturbance(&self, t_s: f64) -> Vec<f64> {
        self.site.model_disturbance(t_s)
    }
    fn measure(&mut self) -> Result<StateSample, IdentificationError> {
        let Self { sim, site } = self;
        let m = sim.measure(&|t: f64| site.plant_disturbance(t))?;
        let (measured, exact) = states_of(&m);
        Ok(StateSample {
            t_s: m.t_s,
            measured,
            exact,
        })
    }
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError> {
        let Self { sim, site } = self;
        let m = sim.advance(u, &|t: f64| site.plant_disturbance(t))?;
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
    /// The model with `params`, starting at state `x0` = [T_z, T_sc, T_sh] at `t0_s`,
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
        let n = model.n_zones();
        if x0.len() != 2 * n + 1 {
            return Err(IdentificationError::Shape {
                what: "x0",
                got: x0.len(),
                want: 2 * n + 1,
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
        let measured = self
            .x
            .iter()
            .map(|v| v + self.noise.sample(&mut self.rng))
            .collect();
        StateSample {
            t_s: self.t_s,
            measured,
            exact: self.x.clone(),
        }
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
        self.site.model_disturbance(t_s)
    }
    fn measure(&mut self) -> Result<StateSample, IdentificationError> {
        Ok(self.sample())
    }
    fn advance(&mut self, u: &[f64]) -> Result<StateSample, IdentificationError> {
        let n = self.model.n_zones();
        let d = self.site.model_disturbance(self.t_s);
        let substeps = (self.dt_s / 15.0).round().max(1.0) as usize;
        let traj = self.model.simulate(
            &self.params,
            &self.x[..n],
            &self.x[n..],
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
