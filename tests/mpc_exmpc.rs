//! The economic MPC with the plant's own equations (EXMPC) on realistic June states.

use std::sync::Arc;

use lbmpc::building::Building;
use lbmpc::controller::{Rbc, RbcKind, RbcObservation, RuleBasedController};
use lbmpc::mpc::{EconomicMpc, InputSource, MpcForecast, MpcInput, MpcSettings};
use lbmpc::plant::{PlantDisturbance, PlantModel, PlantParams, Simulator, SimulatorConfig};
use lbmpc::schedule::Schedule;
use lbmpc::weather::{Calendar, Weather};

struct Site {
    building: Building,
    params: PlantParams,
    weather: Weather,
    schedule: Schedule,
    azimuths: Vec<f64>,
}

impl Site {
    fn office5() -> Self {
        let building = Building::office5();
        let params = PlantParams::from_building(&building).unwrap();
        let weather = Weather::embedded_june_miami();
        let schedule = Schedule::medium_office(weather.calendar());
        let azimuths = building
            .zones
            .iter()
            .map(|z| z.facade_azimuth_deg.unwrap_or(0.0))
            .collect();
        Self {
            building,
            params,
            weather,
            schedule,
            azimuths,
        }
    }

    fn disturbance(&self, t_s: f64) -> PlantDisturbance {
        let n = self.building.zones.len();
        let mut fac = vec![0.0; n];
        self.weather
            .facade_irradiances_into(t_s, &self.azimuths, &mut fac);
        for (i, z) in self.building.zones.iter().enumerate() {
            if !z.is_perimeter() {
                fac[i] = 0.0;
            }
        }
        PlantDisturbance {
            t_amb_c: self.weather.at(t_s).t_amb_c,
            i_facade_w_per_m2: fac,
            q_occ_w: self
                .schedule
                .internal_gains_w(t_s, &self.params.floor_area_m2),
        }
    }

    /// EXMPC's forecast at nodes t_k + l·Δt: the plant's data vector with Q_other = 0.
    fn forecast(&self, t_k: f64, horizon: usize) -> MpcForecast {
        let dt = 300.0;
        let nodes: Vec<f64> = (0..=horizon).map(|l| t_k + l as f64 * dt).collect();
        MpcForecast {
            disturbances: nodes
                .iter()
                .map(|&t| {
                    let d = self.disturbance(t);
                    let mut v = vec![d.t_amb_c];
                    v.extend(d.i_facade_w_per_m2);
                    v.extend(d.q_occ_w);
                    v.extend(vec![0.0; self.building.zones.len()]);
                    v
                })
                .collect(),
            comfort_c: nodes
                .iter()
                .map(|&t| {
                    let b = self.schedule.comfort_band_strict(t, dt);
                    (b.t_heat_c, b.t_cool_c)
                })
                .collect(),
            t_sc_upper_c: nodes
                .iter()
                .map(|&t| self.schedule.t_sc_upper_strict_c(t, dt))
                .collect(),
        }
    }

    fn rbc_input(&self, rbc: &mut Rbc, t_s: f64, t_zone: &[f64]) -> Vec<f64> {
        let band = self.schedule.comfort_band(t_s);
        let n = t_zone.len();
        rbc.decide(&RbcObservation {
            t_s,
            t_zone_c: t_zone,
            t_heat_c: &vec![band.t_heat_c; n],
            t_cool_c: &vec![band.t_cool_c; n],
            occupied: self.schedule.occupied(t_s),
        })
        .unwrap()
    }
}

/// The plant run by the RBC from 1 June 00:00 until `until_s`, noise-free measurements.
fn plant_under_rbc(site: &Site, until_s: f64) -> (Simulator, Vec<f64>) {
    let t0 = Calendar::t_s_of_date(6, 1).unwrap();
    let cfg = SimulatorConfig {
        seed: 3,
        ..SimulatorConfig::default()
    };
    let mut sim = Simulator::new(
        site.params.clone(),
        cfg,
        site.params.initial_state(24.0),
        t0,
    )
    .unwrap();
    let mut rbc = Rbc::new(RbcKind::Paper, 5);
    let mut u = vec![18.0, 12.0, 12.0, 12.0, 12.0, 12.0];
    while sim.time_s() < until_s - 1.0 {
        let t = sim.time_s();
        let tz = sim.state()[..5].to_vec();
        u = site.rbc_input(&mut rbc, t, &tz);
        sim.advance(&u, &|t: f64| site.disturbance(t)).unwrap();
    }
    (sim, u)
}

#[test]
fn exmpc_solves_an_occupied_morning_and_warm_starts_faster() {
    let site = Site::office5();
    let t_k = Calendar::t_s_of_date(6, 5).unwrap() + 8.0 * 3600.0;
    let (sim, u_prev) = plant_under_rbc(&site, t_k);
    let model = Arc::new(PlantModel::new(site.params.clone()));
    let mut mpc = EconomicMpc::new(model, MpcSettings::default()).unwrap();
    let f = site.forecast(t_k, 48);
    let step = mpc
        .step(&MpcInput {
            xc: sim.state(),
            xd: &[],
            params: &[],
            u_prev: &u_prev,
            forecast: &f,
        })
        .unwrap();
    println!(
        "EXMPC cold: {:?}, {} iterations, {:.0} ms, objective {:.2}",
        step.status,
        step.iterations,
        step.wall_time.as_secs_f64() * 1e3,
        step.objective
    );
    assert_eq!(step.source, InputSource::Optimal, "{:?}", step.status);
    let u = step.u.clone().unwrap();
    assert!((11.0..=30.0).contains(&u[0]) && u[1..].iter().all(|v| (12.0..=26.0).contains(v)));
    // The plan keeps the zones in the occupied band (to a small slack) over the horizon.
    for (l, tz) in step.predicted_zones_c.iter().enumerate() {
        let (lo, hi) = f.comfort_c[l + 1];
        for &t in tz {
            assert!(
                t > lo - 0.05 && t < hi + 0.05,
                "node {} zone {t} outside [{lo}, {hi}]",
                l + 1
            );
        }
    }
    // Warm start on the next sample, after the plant moved under the first input.
    let mut sim2 = sim.clone();
    sim2.advance(&u, &|t: f64| site.disturbance(t)).unwrap();
    let f2 = site.forecast(t_k + 300.0, 48);
    let warm = mpc
        .step(&MpcInput {
            xc: sim2.state(),
            xd: &[],
            params: &[],
            u_prev: &u,
            forecast: &f2,
        })
        .unwrap();
    println!(
        "EXMPC warm: {:?}, {} iterations, {:.0} ms",
        warm.status,
        warm.iterations,
        warm.wall_time.as_secs_f64() * 1e3
    );
    assert!(warm.warm && warm.status.is_success());
    assert!(warm.iterations < step.iterations);
}
