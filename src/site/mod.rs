//! The one site: a building in its weather and schedules, turned into the disturbances of
//! either model at any time (docs/design.md §3, §4.5, §5) and into the forecasts the MPCs
//! take. The experiment, the identification study and an embedding service all use it, so
//! there is one rule for which zones see facade irradiance: a perimeter zone with a facade
//! azimuth does; every other zone sees 0.

mod forecast;

pub use forecast::{Forecast, ForecastView};

use crate::adaptive::BmsSample;
use crate::building::{Building, BuildingError};
use crate::mpc::MpcForecast;
use crate::plant::{Disturbance, PlantDisturbance, PlantParams};
use crate::schedule::Schedule;
use crate::weather::Weather;

/// Weather, schedules and building, with the ground-truth plant parameters derived from
/// the building (the experiment's plant and EXMPC use them).
#[derive(Debug, Clone)]
pub struct Site {
    weather: Weather,
    schedule: Schedule,
    building: Building,
    params: PlantParams,
    /// Facade azimuth per zone (0 for an interior zone, whose irradiance is zeroed).
    azimuths_deg: Vec<f64>,
    has_facade: Vec<bool>,
}

impl Site {
    /// The medium-office schedules on the weather's calendar, and the plant of `building`.
    pub fn new(weather: Weather, building: Building) -> Result<Self, BuildingError> {
        let params = PlantParams::from_building(&building)?;
        let schedule = Schedule::medium_office(weather.calendar());
        let azimuths_deg = building
            .zones
            .iter()
            .map(|z| z.facade_azimuth_deg.unwrap_or(0.0))
            .collect();
        let has_facade = building
            .zones
            .iter()
            .map(|z| z.is_perimeter() && z.facade_azimuth_deg.is_some())
            .collect();
        Ok(Self {
            weather,
            schedule,
            building,
            params,
            azimuths_deg,
            has_facade,
        })
    }

    /// The weather.
    pub fn weather(&self) -> &Weather {
        &self.weather
    }
    /// Internal gains, comfort band and T_sc^u.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }
    /// The building description.
    pub fn building(&self) -> &Building {
        &self.building
    }
    /// The ground-truth plant's parameters.
    pub fn plant_params(&self) -> &PlantParams {
        &self.params
    }
    /// Number of zones n.
    pub fn n_zones(&self) -> usize {
        self.params.n_zones
    }

    /// Irradiance on each zone's facade at `t_s`, W/m² (0 for interior zones), into `out`.
    pub fn facade_irradiances_into(&self, t_s: f64, out: &mut [f64]) {
        self.weather
            .facade_irradiances_into(t_s, &self.azimuths_deg, out);
        for (o, &f) in out.iter_mut().zip(&self.has_facade) {
            if !f {
                *o = 0.0;
            }
        }
    }

    /// Q_occ,i at `t_s`, W, into `out`.
    pub fn internal_gains_into(&self, t_s: f64, out: &mut [f64]) {
        self.schedule
            .internal_gains_into(t_s, &self.params.floor_area_m2, out);
    }

    /// The learned model's disturbance vector d = [T_amb, GHI, Q_occ (n), I_facade (n)] at
    /// `t_s` (docs/design.md §5.1).
    pub fn learned_disturbance(&self, t_s: f64) -> Vec<f64> {
        let w = self.weather().at(t_s);
        let mut q = vec![0.0; self.n_zones()];
        self.internal_gains_into(t_s, &mut q);
        let mut facade = vec![0.0; self.n_zones()];
        self.facade_irradiances_into(t_s, &mut facade);
        crate::model::learned::Disturbances::pack(w.t_amb_c, w.ghi_w_per_m2, &q, &facade)
    }

    /// The known forecast at `n_nodes` nodes t0_s + l·dt_s (every column both models
    /// need); views of it give each sample's horizon.
    pub fn forecast(&self, t0_s: f64, dt_s: f64, n_nodes: usize) -> Forecast {
        Forecast::new(self, t0_s, dt_s, n_nodes)
    }

    /// The learned MPC's forecast of `horizon` samples of `dt_s` from `t_s`: the learned
    /// model's disturbances, the strict comfort band and T_sc^u at nodes 0..=horizon — what
    /// [`AdaptiveController::step`](crate::adaptive::AdaptiveController::step) takes.
    pub fn learned_forecast(&self, t_s: f64, dt_s: f64, horizon: usize) -> MpcForecast {
        let f = self.forecast(t_s, dt_s, horizon + 1);
        f.view(0, horizon)
            .expect("a forecast of horizon + 1 nodes has a view of horizon")
            .learned_mpc_forecast()
    }

    /// EXMPC's forecast of `horizon` samples of `dt_s` from `t_s`: the plant model's
    /// disturbances (Q_other = 0: unmeasured), the strict comfort band and T_sc^u.
    pub fn plant_forecast(&self, t_s: f64, dt_s: f64, horizon: usize) -> MpcForecast {
        let f = self.forecast(t_s, dt_s, horizon + 1);
        f.view(0, horizon)
            .expect("a forecast of horizon + 1 nodes has a view of horizon")
            .plant_mpc_forecast()
    }

    /// A BMS sample at `t_s` from the readings (NaN where a sensor is out), with the
    /// schedule's occupancy and comfort band in force at that time.
    pub fn bms_sample(&self, t_s: f64, t_zone_c: &[f64], t_sc_c: f64, t_sh_c: &[f64]) -> BmsSample {
        let band = self.schedule.comfort_band(t_s);
        BmsSample {
            t_s,
            t_zone_c: t_zone_c.to_vec(),
            t_sc_c,
            t_sh_c: t_sh_c.to_vec(),
            occupied: self.schedule.occupied(t_s),
            comfort_c: (band.t_heat_c, band.t_cool_c),
        }
    }
}

impl Disturbance for Site {
    fn at(&self, t_s: f64) -> PlantDisturbance {
        let n = self.n_zones();
        let mut i_facade_w_per_m2 = vec![0.0; n];
        let mut q_occ_w = vec![0.0; n];
        self.facade_irradiances_into(t_s, &mut i_facade_w_per_m2);
        self.internal_gains_into(t_s, &mut q_occ_w);
        PlantDisturbance {
            t_amb_c: self.weather.at(t_s).t_amb_c,
            i_facade_w_per_m2,
            q_occ_w,
        }
    }
}
