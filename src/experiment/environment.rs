//! The world every controller shares: weather, schedules and the building, turned into
//! the plant's disturbances (T_amb, facade irradiance, Q_occ) at any time.

use crate::building::Building;
use crate::plant::{Disturbance, PlantDisturbance, PlantParams};
use crate::schedule::Schedule;
use crate::weather::Weather;

use super::ExperimentError;

/// Weather, schedules and building of one experiment, with the plant parameters derived
/// from the building.
#[derive(Debug, Clone)]
pub struct Environment {
    weather: Weather,
    schedule: Schedule,
    building: Building,
    params: PlantParams,
    /// Facade azimuth per zone (0 for an interior zone, whose irradiance is zeroed).
    azimuths_deg: Vec<f64>,
    has_facade: Vec<bool>,
}

impl Environment {
    /// The medium-office schedules on the weather's calendar, and the plant of `building`.
    pub fn new(weather: Weather, building: Building) -> Result<Self, ExperimentError> {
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

    /// The learned model's disturbance vector d = [T_amb, GHI, Q_occ (n)] at `t_s`.
    pub fn learned_disturbance(&self, t_s: f64) -> Vec<f64> {
        let w = self.weather().at(t_s);
        let mut d = vec![w.t_amb_c, w.ghi_w_per_m2];
        let mut q = vec![0.0; self.n_zones()];
        self.internal_gains_into(t_s, &mut q);
        d.extend(q);
        d
    }
}

impl Disturbance for Environment {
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
