//! The known forecast: node count, values equal to the weather and schedules at the node
//! times, and the stricter band and T_sc^u at the 07:00 and 19:00 nodes (docs/design.md §8).

use lbmpc::building::Building;
use lbmpc::site::{Forecast, Site};

use lbmpc::plant::Disturbance;
use lbmpc::weather::{Calendar, Weather};

const DT: f64 = 300.0;

fn env() -> Site {
    Site::new(Weather::embedded_june_miami(), Building::office5()).unwrap()
}

#[test]
fn views_have_n_plus_one_nodes_equal_to_weather_and_schedule() {
    let env = env();
    // Monday 5 June 00:00 plus one day and a 48-step horizon.
    let t0 = Calendar::t_s_of_date(6, 5).unwrap();
    let f = Forecast::new(&env, t0, DT, 288 + 48 + 1);
    assert_eq!(f.len(), 337);
    let v = f.view(100, 48).unwrap();
    assert_eq!((v.n_nodes(), v.horizon()), (49, 48));
    assert_eq!(v.t_amb_nodes_c().len(), 49);
    assert!(f.view(289, 48).is_none());
    assert!(f.view(288, 48).is_some());
    let sched = env.schedule();
    let areas = &env.plant_params().floor_area_m2;
    for l in [0, 1, 17, 48] {
        let t = t0 + (100 + l) as f64 * DT;
        assert_eq!(v.t_s(l), t);
        let w = env.weather().at(t);
        assert_eq!(v.t_amb_c(l), w.t_amb_c);
        assert_eq!(v.ghi_w_per_m2(l), w.ghi_w_per_m2);
        assert_eq!(v.dni_w_per_m2(l), w.dni_w_per_m2);
        assert_eq!(v.dhi_w_per_m2(l), w.dhi_w_per_m2);
        assert_eq!(v.q_occ_w(l), sched.internal_gains_w(t, areas).as_slice());
        // The plant sees the same facade irradiance (core zone: none).
        let d = env.at(t);
        assert_eq!(v.facade_w_per_m2(l), d.i_facade_w_per_m2.as_slice());
        assert_eq!(v.facade_w_per_m2(l)[4], 0.0);
        assert_eq!(v.comfort_band(l), sched.comfort_band(t));
        assert_eq!(v.occupied(l), sched.occupied(t));
    }
    // Daylight at 13:00 on the south facade.
    let noon = f.view(156, 0).unwrap();
    assert!(noon.ghi_w_per_m2(0) > 300.0 && noon.facade_w_per_m2(0)[2] > 50.0);
}

#[test]
fn band_and_t_sc_upper_are_strict_at_07_and_19() {
    let env = env();
    let t0 = Calendar::t_s_of_date(6, 5).unwrap(); // a Monday
    let f = Forecast::new(&env, t0, DT, 289);
    let v = f.view(0, 288).unwrap();
    let node = |h: f64| (h * 12.0).round() as usize;
    let occ = (21.0, 24.0);
    let unocc = (15.6, 26.7);
    let band = |l: usize| {
        let b = v.comfort_band_strict(l);
        (b.t_heat_c, b.t_cool_c)
    };
    // 06:55 unoccupied; 07:00 already occupied; 18:55 occupied; 19:00 strict = occupied,
    // although the band in force there is the night band; 19:05 unoccupied.
    assert_eq!(band(node(7.0) - 1), unocc);
    assert_eq!(band(node(7.0)), occ);
    assert_eq!(band(node(19.0) - 1), occ);
    assert_eq!(band(node(19.0)), occ);
    let b19 = v.comfort_band(node(19.0));
    assert_eq!((b19.t_heat_c, b19.t_cool_c), unocc);
    assert!(!v.occupied(node(19.0)) && v.occupied(node(7.0)));
    assert_eq!(band(node(19.0) + 1), unocc);
    // T_sc^u: 20 °C occupied, 30 °C otherwise, 20 °C on both change nodes.
    assert_eq!(v.t_sc_upper_strict_c(node(7.0) - 1), 30.0);
    assert_eq!(v.t_sc_upper_strict_c(node(7.0)), 20.0);
    assert_eq!(v.t_sc_upper_strict_c(node(19.0)), 20.0);
    assert_eq!(v.t_sc_upper_strict_c(node(19.0) + 1), 30.0);
    assert_eq!(v.t_sc_upper_strict_nodes_c().len(), 289);
    assert_eq!(v.comfort_band_strict_nodes()[node(19.0)].t_cool_c, 24.0);
}
