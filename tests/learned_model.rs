//! The learned RC-plus-MLP model maps: parameter layout and counts, the physics of each map
//! at a point, every derivative against central differences (both holds, all three forms),
//! patterns, the seeded initialisation and the forward simulation.

use lbmpc::model::check::{check_smooth_map, MapCheck};
use lbmpc::model::learned::{LearnedModelError, ParamGroup, SimulationError, C_PA_J_PER_KG_K};
use lbmpc::model::mlp::MlpError;
use lbmpc::model::{
    capped_setpoint_c, setpoint_for_capped_c, CoolingInput, HvacModel, LearnedModel,
    LearnedModelSpec, MapForm, Mlp, SmoothMap, SupplyHold, ZoneForm, CAPPED_SETPOINT_WIDTH_K,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FLOWS: [f64; 5] = [1.2, 0.9, 1.5, 0.9, 3.6];

/// office5: north, east, south, west, core; corner pairs, then each perimeter zone–core.
fn office5(form: MapForm, hold: SupplyHold) -> LearnedModel {
    let edges = vec![
        (0, 1),
        (1, 2),
        (2, 3),
        (0, 3),
        (0, 4),
        (1, 4),
        (2, 4),
        (3, 4),
    ];
    let mut spec = LearnedModelSpec::new(5, edges, FLOWS.to_vec(), 0.3);
    spec.form = form;
    spec.hold = hold;
    LearnedModel::new(spec).unwrap()
}

/// office5 with the given cooling-network input.
fn office5_input(form: MapForm, input: CoolingInput) -> LearnedModel {
    let mut spec = office5(form, SupplyHold::FirstOrder).spec().clone();
    spec.cooling_input = input;
    LearnedModel::new(spec).unwrap()
}

/// T_mix of office5 (r_oa 0.3) at the discrete point z (zone temperatures first).
fn t_mix_c(z: &[f64], d: &[f64]) -> f64 {
    let m_tot: f64 = FLOWS.iter().sum();
    let t_ret: f64 = (0..5).map(|i| FLOWS[i] * z[i]).sum::<f64>() / m_tot;
    0.3 * d[0] + 0.7 * t_ret
}

/// smin_w(a, b) = b − w ln(1 + e^((b − a)/w)), written out.
fn soft_min(a: f64, b: f64) -> f64 {
    let w = CAPPED_SETPOINT_WIDTH_K;
    b - w * (1.0 + ((b - a) / w).exp()).ln()
}

/// office5 with the two-node zone (floor areas of the built-in building).
fn office5_two_node(form: MapForm, hold: SupplyHold) -> LearnedModel {
    let mut spec = office5(form, hold).spec().clone();
    spec.zone = ZoneForm::TwoNode;
    spec.floor_areas_m2 = AREAS.to_vec();
    LearnedModel::new(spec).unwrap()
}

const AREAS: [f64; 5] = [207.58, 131.42, 207.58, 131.42, 984.67];

/// A map with outputs scaled by `factor`, so that the checker's max(1, |FD|) relative
/// error is relative for the K/s right-hand side (entries ~1e-6..1e-3) too.
struct Scaled<'a> {
    map: &'a dyn SmoothMap,
    factor: f64,
}

impl SmoothMap for Scaled<'_> {
    fn n_in(&self) -> usize {
        self.map.n_in()
    }
    fn n_out(&self) -> usize {
        self.map.n_out()
    }
    fn n_data(&self) -> usize {
        self.map.n_data()
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.map.jacobian_pattern()
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.map.hessian_pattern()
    }
    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        self.map.eval(z, c, y);
        y.iter_mut().for_each(|v| *v *= self.factor);
    }
    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        self.map.jacobian(z, c, values);
        values.iter_mut().for_each(|v| *v *= self.factor);
    }
    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        self.map.hessian(z, c, lambda, values);
        values.iter_mut().for_each(|v| *v *= self.factor);
    }
}

fn temps(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    (0..k).map(|_| rng.random_range(10.0..35.0)).collect()
}

/// Disturbances [T_amb, η, Q_occ (n), I_facade (n)] at realistic magnitudes.
fn disturbance(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut d = vec![rng.random_range(20.0..35.0), rng.random_range(0.0..900.0)];
    d.extend((0..n).map(|_| rng.random_range(0.0..25_000.0)));
    d.extend((0..n).map(|_| rng.random_range(0.0..700.0)));
    d
}

fn assert_ok(what: &str, r: &MapCheck) {
    assert!(r.jacobian.ok(1e-6), "{what} Jacobian: {:?}", r.jacobian);
    assert!(r.hessian.ok(1e-4), "{what} Hessian: {:?}", r.hessian);
}

#[test]
fn parameter_counts_for_office5() {
    let expect = [
        (MapForm::Paper, 119),
        (MapForm::ZoneAware, 134),
        (MapForm::Bounded, 134),
    ];
    for (form, np) in expect {
        let m = office5(form, SupplyHold::FirstOrder);
        assert_eq!(m.n_params(), np, "{form:?}");
        assert_eq!(m.layout().n_rc(), 23);
        assert_eq!(m.layout().cooling_params, 16);
        let names = m.param_names();
        assert_eq!(names.len(), np);
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), np, "names are unique");
        let groups = m.param_groups();
        let count = |g| groups.iter().filter(|&&x| x == g).count();
        assert_eq!(count(ParamGroup::Capacitance), 5);
        assert_eq!(count(ParamGroup::Conductance), 13);
        assert_eq!(count(ParamGroup::Aperture), 5);
        assert_eq!(count(ParamGroup::Network), np - 23);
    }
    let m = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let names = m.param_names();
    assert_eq!(names[0], "C[0]");
    assert_eq!(names[5], "U[0-1]");
    assert_eq!(names[13], "U_amb[0]");
    assert_eq!(names[18], "A[0]");
    assert_eq!(names[23], "net_c.W1[0,0]");
    assert_eq!(names[38], "net_c.b2");
    assert_eq!(names[39], "net_h[0].W1[0,0]");
    assert_eq!(names[133], "net_h[4].b2");
    assert_eq!(m.layout().reheat_net(4), 39 + 4 * 19);
}

#[test]
fn bad_specs_are_rejected_with_the_offending_field() {
    let base = || LearnedModelSpec::new(3, vec![(0, 1), (1, 2)], vec![1.0, 1.0, 1.0], 0.3);
    let mut s = base();
    s.edges.push((2, 1));
    assert!(matches!(
        LearnedModel::new(s),
        Err(LearnedModelError::BadEdge {
            index: 2,
            i: 2,
            j: 1,
            ..
        })
    ));
    let mut s = base();
    s.edges.push((0, 3));
    assert!(matches!(
        LearnedModel::new(s),
        Err(LearnedModelError::BadEdge { index: 2, .. })
    ));
    let mut s = base();
    s.edges.push((0, 1));
    assert_eq!(
        LearnedModel::new(s),
        Err(LearnedModelError::DuplicateEdge {
            index: 2,
            i: 0,
            j: 1
        })
    );
    let mut s = base();
    s.flows_kg_per_s.pop();
    assert_eq!(
        LearnedModel::new(s),
        Err(LearnedModelError::FlowCount {
            expected: 3,
            got: 2
        })
    );
    let mut s = base();
    s.flows_kg_per_s[1] = -0.5;
    assert_eq!(
        LearnedModel::new(s),
        Err(LearnedModelError::Flow {
            zone: 1,
            value: -0.5
        })
    );
    let mut s = base();
    s.r_oa = 1.5;
    assert_eq!(
        LearnedModel::new(s),
        Err(LearnedModelError::OutdoorAirFraction(1.5))
    );
    let mut s = base();
    s.hidden = 0;
    assert_eq!(
        LearnedModel::new(s),
        Err(LearnedModelError::Network(MlpError::Hidden(0)))
    );
    let mut s = base();
    s.n_zones = 0;
    assert_eq!(LearnedModel::new(s), Err(LearnedModelError::NoZones));
}

#[test]
fn spec_round_trips_through_json_with_defaults() {
    let json = r#"{"n_zones": 2, "edges": [[0, 1]], "flows_kg_per_s": [1.0, 2.0], "r_oa": 0.3}"#;
    let spec: LearnedModelSpec = serde_json::from_str(json).unwrap();
    assert_eq!(spec.form, MapForm::Bounded);
    assert_eq!(spec.hold, SupplyHold::FirstOrder);
    assert_eq!(spec.hidden, 3);
    assert_eq!(spec.delta_t_h_k, 25.0);
    // Files written before the monotone bounds existed were identified without them.
    assert!(!spec.monotone_setpoints);
    let back: LearnedModelSpec =
        serde_json::from_str(&serde_json::to_string(&spec).unwrap()).unwrap();
    assert_eq!(back, spec);
    let monotone = spec.clone().with_monotone_setpoints(true);
    let back: LearnedModelSpec =
        serde_json::from_str(&serde_json::to_string(&monotone).unwrap()).unwrap();
    assert!(back.monotone_setpoints);
    let zone_aware: MapForm = serde_json::from_str(r#""zone-aware""#).unwrap();
    assert_eq!(zone_aware, MapForm::ZoneAware);
    // The flags' names (FromStr, Display) are serde's, and an unknown one is an error.
    for form in MapForm::ALL {
        assert_eq!(form.to_string().parse::<MapForm>().unwrap(), form);
        assert_eq!(serde_json::to_string(&form).unwrap(), format!("\"{form}\""));
    }
    let e = "bonded".parse::<MapForm>().unwrap_err().to_string();
    assert!(e.contains("`bonded`") && e.contains("zone-aware"), "{e}");
}

#[test]
fn random_init_is_seeded_and_follows_section7() {
    let m = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let p = m.random_params(3);
    assert_eq!(p, m.random_params(3));
    assert_ne!(p, m.random_params(4));
    let (lo, hi) = m.param_bounds();
    let groups = m.param_groups();
    let mut nn = Vec::new();
    for (j, &g) in groups.iter().enumerate() {
        assert!(
            lo[j] <= p[j] && p[j] <= hi[j],
            "p[{j}] = {} outside bounds",
            p[j]
        );
        match g {
            ParamGroup::Capacitance => assert!((1.0..=100.0).contains(&p[j])),
            ParamGroup::Conductance => assert!((0.01..=5.0).contains(&p[j])),
            ParamGroup::Aperture => assert!((0.0..=20.0).contains(&p[j])),
            ParamGroup::Network => nn.push(p[j]),
            g => panic!("the one-node zone has no {g:?} parameter"),
        }
    }
    assert_eq!(ParamGroup::Capacitance.bounds(), (0.1, 500.0));
    assert_eq!(ParamGroup::Conductance.bounds(), (0.0, 50.0));
    assert_eq!(ParamGroup::Aperture.bounds(), (0.0, 100.0));
    assert_eq!(ParamGroup::Network.bounds(), (-20.0, 20.0));
    // 111 N(0, 0.5²) draws: sample mean within ±0.15, sd within [0.38, 0.62] (≈ 3.5σ).
    let mean = nn.iter().sum::<f64>() / nn.len() as f64;
    let sd = (nn.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nn.len() - 1) as f64).sqrt();
    assert!(
        mean.abs() < 0.15 && (0.38..0.62).contains(&sd),
        "{mean} {sd}"
    );
    // Log-uniform C: ln C is uniform on [0, ln 100]; over 40 seeds its mean is near ln 10.
    let lnc: Vec<f64> = (0..40)
        .flat_map(|s| m.random_params(100 + s)[..5].to_vec())
        .map(f64::ln)
        .collect();
    let mean_lnc = lnc.iter().sum::<f64>() / lnc.len() as f64;
    assert!((mean_lnc - 10f64.ln()).abs() < 0.3, "{mean_lnc}");
}

/// The rhs z for office5: [xc, xd_k, xd_k+1, u, p].
fn rhs_point(m: &LearnedModel, rng: &mut ChaCha8Rng, p: &[f64]) -> Vec<f64> {
    let n = m.n_zones();
    let mut z = temps(rng, m.n_xc() + 2 * (n + 1) + (n + 1));
    z.extend_from_slice(p);
    z
}

#[test]
fn rhs_matches_the_zone_energy_balance() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
        let m = office5(MapForm::Bounded, hold);
        let rhs = m.rhs();
        let n = 5;
        let p = m.random_params(1);
        let z = rhs_point(&m, &mut rng, &p);
        let mut c = disturbance(&mut rng, n);
        let tau = 0.37;
        c.push(tau);
        let mut y = vec![0.0; n];
        rhs.eval(&z, &c, &mut y);
        let l = m.layout();
        let pz = 4 * n + 3;
        for i in 0..n {
            let t = |j: usize| z[j];
            let mut q = 0.0;
            for (e, &(a, b)) in m.spec().edges.iter().enumerate() {
                let u = 1e3 * z[pz + l.u_edges_kw_per_k + e];
                if a == i {
                    q += u * (t(b) - t(i));
                } else if b == i {
                    q += u * (t(a) - t(i));
                }
            }
            q += 1e3 * z[pz + l.u_amb_kw_per_k + i] * (c[0] - t(i));
            q += c[2 + i] + z[pz + l.a_m2 + i] * c[1];
            let (sh_k, sh_k1) = (z[n + 1 + i], z[2 * n + 2 + i]);
            let sh = match hold {
                SupplyHold::FirstOrder => (1.0 - tau) * sh_k + tau * sh_k1,
                SupplyHold::ZeroOrder => sh_k,
            };
            q += FLOWS[i] * C_PA_J_PER_KG_K * (sh - t(i));
            let expected = q / (1e6 * z[pz + l.c_mj_per_k + i]);
            assert!(
                (y[i] - expected).abs() < 1e-12 * expected.abs().max(1e-6),
                "zone {i}"
            );
        }
    }
}

#[test]
fn rhs_pattern_excludes_inputs_cooling_state_and_networks() {
    for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
        let m = office5(MapForm::Bounded, hold);
        let n = 5;
        let pz = 4 * n + 3;
        let nn0 = pz + m.layout().cooling_net;
        for (o, v) in m.rhs().jacobian_pattern() {
            assert!(o < n);
            let is_tsc = v == n || v == 2 * n + 1;
            let is_u = (3 * n + 2..4 * n + 3).contains(&v);
            assert!(!is_tsc && !is_u && v < nn0, "({o},{v})");
            if hold == SupplyHold::ZeroOrder {
                assert!(
                    !(2 * n + 2..3 * n + 2).contains(&v),
                    "ZOH uses T_sh,k+1 at ({o},{v})"
                );
            }
        }
        // Each zone: own T, neighbours (corner zones 3, core 4), T_sh (1 or 2), its U's, A, C.
        let holds = if hold == SupplyHold::FirstOrder { 2 } else { 1 };
        let nnz = m.rhs().jacobian_pattern().len();
        let per_zone: usize = [3, 3, 3, 3, 4]
            .iter()
            .map(|deg| 1 + deg + holds + deg + 1 + 1 + 1)
            .sum();
        assert_eq!(nnz, per_zone);
    }
}

#[test]
fn rhs_derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
        let m = office5(MapForm::Bounded, hold);
        let rhs = m.rhs();
        let scaled = Scaled {
            map: &rhs,
            factor: 1e4,
        };
        for trial in 0..8 {
            let p = m.random_params(trial);
            let z = rhs_point(&m, &mut rng, &p);
            let mut c = disturbance(&mut rng, 5);
            c.push(rng.random_range(0.0..1.0));
            let lambda: Vec<f64> = (0..5).map(|_| rng.random_range(-1.0..1.0)).collect();
            assert_ok(
                &format!("rhs {hold:?}"),
                &check_smooth_map(&scaled, &z, &c, &lambda),
            );
        }
    }
}

#[test]
fn two_node_parameters_are_laid_out_named_and_bounded() {
    let m = office5_two_node(MapForm::Bounded, SupplyHold::FirstOrder);
    let l = m.layout();
    assert_eq!(m.n_params(), 134 + 20);
    assert_eq!(l.n_rc(), 43);
    assert_eq!((m.n_xc(), m.n_xd(), m.n_d()), (10, 6, 12));
    let names = m.param_names();
    assert_eq!(names[l.c_m_mj_per_k], "C_m[0]");
    assert_eq!(names[l.u_am_kw_per_k + 4], "U_am[4]");
    assert_eq!(names[l.a_m_m2], "A_m[0]");
    assert_eq!(names[l.f_q + 2], "f_q[2]");
    assert_eq!(names[l.cooling_net], "net_c.W1[0,0]");
    let groups = m.param_groups();
    let count = |g| groups.iter().filter(|&&x| x == g).count();
    assert_eq!(count(ParamGroup::MassCapacitance), 5);
    assert_eq!(count(ParamGroup::MassCoupling), 5);
    assert_eq!(count(ParamGroup::GainShare), 5);
    assert_eq!(count(ParamGroup::Aperture), 10);
    // U_am's lower bound is 1 W/(m²K) of floor; draws are per m² and inside the bounds.
    let (lo, hi) = m.param_bounds();
    for (i, &a) in AREAS.iter().enumerate() {
        assert!((lo[l.u_am_kw_per_k + i] - 1e-3 * a).abs() < 1e-12);
        assert_eq!(hi[l.f_q + i], 1.0);
    }
    for seed in 0..20 {
        let p = m.random_params(seed);
        for (j, v) in p.iter().enumerate() {
            assert!(
                lo[j] <= *v && *v <= hi[j],
                "seed {seed}: {} = {v}",
                names[j]
            );
        }
        for (i, &a) in AREAS.iter().enumerate() {
            let c_m = p[l.c_m_mj_per_k + i] / a;
            assert!((0.02..=0.5).contains(&c_m), "C_m per m² {c_m}");
            let f = p[l.f_q + i];
            assert!((0.2..=0.8).contains(&f), "f_q {f}");
        }
    }
    // The one-node draws are unchanged by the mass groups' existence.
    let one = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let (p1, p2) = (one.random_params(3), m.random_params(3));
    assert_eq!(p1[..l.c_m_mj_per_k], p2[..l.c_m_mj_per_k]);
    // A two-node spec without floor areas is refused, naming them.
    let mut bad = m.spec().clone();
    bad.floor_areas_m2.pop();
    let e = LearnedModel::new(bad).unwrap_err();
    assert!(
        matches!(e, LearnedModelError::FloorAreas { expected: 5, .. }),
        "{e}"
    );
}

#[test]
fn two_node_rhs_matches_the_air_and_mass_balances() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
        let m = office5_two_node(MapForm::Bounded, hold);
        let rhs = m.rhs();
        let n = 5;
        let p = m.random_params(1);
        let z = rhs_point(&m, &mut rng, &p);
        let mut c = disturbance(&mut rng, n);
        let tau = 0.61;
        c.push(tau);
        let mut y = vec![0.0; 2 * n];
        rhs.eval(&z, &c, &mut y);
        let l = m.layout();
        let pz = 2 * n + 3 * (n + 1);
        let pv = |j: usize| z[pz + j];
        for i in 0..n {
            let (t, t_m) = (z[i], z[n + i]);
            let (q_occ, irr) = (c[2 + i], c[2 + n + i]);
            let mut q = 0.0;
            for (e, &(a, b)) in m.spec().edges.iter().enumerate() {
                let u = 1e3 * pv(l.u_edges_kw_per_k + e);
                if a == i {
                    q += u * (z[b] - t);
                } else if b == i {
                    q += u * (z[a] - t);
                }
            }
            q += 1e3 * pv(l.u_amb_kw_per_k + i) * (c[0] - t);
            let u_am = 1e3 * pv(l.u_am_kw_per_k + i);
            let f_q = pv(l.f_q + i);
            q += u_am * (t_m - t) + f_q * q_occ + pv(l.a_m2 + i) * irr;
            let (sh_k, sh_k1) = (z[2 * n + 1 + i], z[3 * n + 2 + i]);
            let sh = match hold {
                SupplyHold::FirstOrder => (1.0 - tau) * sh_k + tau * sh_k1,
                SupplyHold::ZeroOrder => sh_k,
            };
            q += FLOWS[i] * C_PA_J_PER_KG_K * (sh - t);
            let air = q / (1e6 * pv(l.c_mj_per_k + i));
            assert!((y[i] - air).abs() < 1e-12 * air.abs().max(1e-6), "air {i}");
            let q_m = u_am * (t - t_m) + (1.0 - f_q) * q_occ + pv(l.a_m_m2 + i) * irr;
            let mass = q_m / (1e6 * pv(l.c_m_mj_per_k + i));
            assert!(
                (y[n + i] - mass).abs() < 1e-12 * mass.abs().max(1e-6),
                "mass {i}"
            );
        }
        // GHI is not the two-node zone's solar input.
        let mut c2 = c.clone();
        c2[1] += 500.0;
        let mut y2 = vec![0.0; 2 * n];
        rhs.eval(&z, &c2, &mut y2);
        assert_eq!(y, y2);
    }
}

#[test]
fn two_node_derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
        for form in MapForm::ALL {
            let m = office5_two_node(form, hold);
            let rhs = m.rhs();
            let scaled = Scaled {
                map: &rhs,
                factor: 1e4,
            };
            for trial in 0..4 {
                let p = m.random_params(trial);
                let z = rhs_point(&m, &mut rng, &p);
                let mut c = disturbance(&mut rng, 5);
                c.push(rng.random_range(0.0..1.0));
                let lambda: Vec<f64> = (0..10).map(|_| rng.random_range(-1.0..1.0)).collect();
                assert_ok(
                    &format!("two-node rhs {form:?} {hold:?}"),
                    &check_smooth_map(&scaled, &z, &c, &lambda),
                );
                let zd = discrete_point(&m, &mut rng, &p);
                let d = disturbance(&mut rng, 5);
                let lambda: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
                assert_ok(
                    &format!("two-node discrete {form:?}"),
                    &check_smooth_map(&m.discrete(), &zd, &d, &lambda),
                );
                let zo = temps(&mut rng, m.states().len());
                let lambda: Vec<f64> = (0..9).map(|_| rng.random_range(-1.0..1.0)).collect();
                assert_ok(
                    "two-node outputs",
                    &check_smooth_map(&m.outputs(), &zo, &d, &lambda),
                );
            }
        }
    }
}

/// The discrete-map z for office5: [xc, xd, u, p].
fn discrete_point(m: &LearnedModel, rng: &mut ChaCha8Rng, p: &[f64]) -> Vec<f64> {
    let n = m.n_zones();
    let mut z = temps(rng, m.states().len() + n + 1);
    z.extend_from_slice(p);
    z
}

#[test]
fn discrete_maps_match_the_section5_table() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let n = 5;
    for form in [MapForm::Paper, MapForm::ZoneAware, MapForm::Bounded] {
        let m = office5(form, SupplyHold::FirstOrder);
        let l = *m.layout();
        let p = m.random_params(2);
        let z = discrete_point(&m, &mut rng, &p);
        let d = disturbance(&mut rng, n);
        let mut y = vec![0.0; n + 1];
        m.discrete().eval(&z, &d, &mut y);
        let t_mix = t_mix_c(&z, &d);
        let (t_sc, t_cs) = (z[n], z[2 * n + 1]);
        let cool = Mlp::new(3, 3).unwrap();
        // The default input is the setpoint itself (the capped one: below).
        let setpoint = t_cs;
        let net_c = cool.value(
            &[t_mix, t_sc, setpoint],
            &p[l.cooling_net..l.cooling_net + 16],
        );
        let sc_next = match form {
            MapForm::Bounded => t_sc + 10.0 * net_c,
            _ => 20.0 + 10.0 * net_c,
        };
        assert!((y[0] - sc_next).abs() < 1e-12);
        for i in 0..n {
            let w = &p[l.reheat_net(i)..l.reheat_net(i) + l.reheat_params];
            let (t_sh, t_zs) = (z[n + 1 + i], z[2 * n + 2 + i]);
            let expected = match form {
                MapForm::Paper => {
                    20.0 + 10.0 * Mlp::new(3, 3).unwrap().value(&[t_sh, t_sc, t_zs], w)
                }
                MapForm::ZoneAware => {
                    20.0 + 10.0 * Mlp::new(4, 3).unwrap().value(&[t_sh, t_sc, t_zs, z[i]], w)
                }
                MapForm::Bounded => {
                    let x = Mlp::new(4, 3).unwrap().value(&[t_sh, t_sc, t_zs, z[i]], w);
                    sc_next + 25.0 / (1.0 + (-x).exp())
                }
            };
            assert!((y[1 + i] - expected).abs() < 1e-12, "{form:?} zone {i}");
            if form == MapForm::Bounded {
                assert!(y[1 + i] >= y[0]);
            }
        }
    }
}

#[test]
fn the_capped_setpoint_enters_the_cooling_net_as_a_soft_minimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let n = 5;
    let m = office5_input(MapForm::Bounded, CoolingInput::CappedSetpoint);
    let l = *m.layout();
    let cool = Mlp::new(3, 3).unwrap();
    for trial in 0..4 {
        let p = m.random_params(30 + trial);
        let mut z = discrete_point(&m, &mut rng, &p);
        let d = disturbance(&mut rng, n);
        set_setpoint_above_mix(&mut z, &d, [-1.0, -0.1, 0.2, 2.0][trial as usize]);
        let mut y = vec![0.0; n + 1];
        m.discrete().eval(&z, &d, &mut y);
        let t_mix = t_mix_c(&z, &d);
        let (t_sc, t_cs) = (z[n], z[2 * n + 1]);
        let w = &p[l.cooling_net..l.cooling_net + 16];
        let expected = t_sc + 10.0 * cool.value(&[t_mix, t_sc, soft_min(t_cs, t_mix)], w);
        assert!((y[0] - expected).abs() < 1e-12, "{} vs {expected}", y[0]);
    }
}

#[test]
fn discrete_derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for form in [MapForm::Paper, MapForm::ZoneAware, MapForm::Bounded] {
        for input in [
            CoolingInput::Setpoint,
            CoolingInput::CappedSetpoint,
            CoolingInput::EffectiveSetpoint,
        ] {
            let m = office5_input(form, input);
            let map = m.discrete();
            for trial in 0..6 {
                let p = m.random_params(10 + trial);
                let z = discrete_point(&m, &mut rng, &p);
                let d = disturbance(&mut rng, 5);
                let lambda: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
                assert_ok(
                    &format!("discrete {form:?} {input:?}"),
                    &check_smooth_map(&map, &z, &d, &lambda),
                );
            }
        }
    }
}

#[test]
fn the_planning_model_takes_the_capped_setpoint_as_its_input() {
    // The MPC of a capped model plans in T̂_cs = smin(T_cs, T_mix) (docs/design.md §8.1):
    // the planning model at T̂_cs is the capped model at T_cs, to rounding.
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let capped = office5_input(MapForm::Bounded, CoolingInput::CappedSetpoint);
    let planning = capped.planning_model();
    assert_eq!(
        planning.spec().cooling_input,
        CoolingInput::EffectiveSetpoint
    );
    assert!(planning.setpoint_at_most_mix() && !capped.setpoint_at_most_mix());
    // Off the plateau the planning model keeps T_sc ≤ T_mix a hard limit.
    assert!(capped.soft_mix_limit_w_per_k().is_some());
    assert!(planning.soft_mix_limit_w_per_k().is_none());
    let raw = office5_input(MapForm::Bounded, CoolingInput::Setpoint);
    assert_eq!(raw.planning_model().spec(), raw.spec());
    assert!(!raw.planning_model().setpoint_at_most_mix());
    for (trial, offset_k) in [-4.0, -0.5, -0.1, 0.0, 0.3, 3.0].into_iter().enumerate() {
        let p = capped.random_params(70 + trial as u64);
        let mut z = discrete_point(&capped, &mut rng, &p);
        let d = disturbance(&mut rng, 5);
        set_setpoint_above_mix(&mut z, &d, offset_k);
        let t_mix = t_mix_c(&z, &d);
        assert!((capped.t_mix_c(&z[..5], d[0]) - t_mix).abs() < 1e-12);
        let t_cs = z[2 * 5 + 1];
        assert!((capped_setpoint_c(t_cs, t_mix) - soft_min(t_cs, t_mix)).abs() < 1e-12);
        let (mut y_capped, mut y_planned) = (vec![0.0; 6], vec![0.0; 6]);
        capped.discrete().eval(&z, &d, &mut y_capped);
        z[2 * 5 + 1] = capped_setpoint_c(t_cs, t_mix);
        planning.discrete().eval(&z, &d, &mut y_planned);
        for (a, b) in y_capped.iter().zip(&y_planned) {
            assert!((a - b).abs() < 1e-12, "at T_mix {offset_k:+}: {a} vs {b}");
        }
    }
}

#[test]
fn the_applied_setpoint_inverts_the_cap_and_closes_the_valve_on_the_plateau() {
    let bounds = (11.0, 30.0);
    for t_mix in [18.0, 24.7, 27.5] {
        // Below the coil-off margin the inverse is exact (to rounding near the kink).
        for offset_k in [-12.0, -5.0, -1.0, -0.3, 0.0, 0.5, 1.0] {
            let t_cs = t_mix + offset_k;
            if !(bounds.0..=bounds.1).contains(&t_cs) {
                continue;
            }
            let back = setpoint_for_capped_c(capped_setpoint_c(t_cs, t_mix), t_mix, bounds);
            assert!(
                (back - t_cs).abs() < 1e-9,
                "T_mix {t_mix}, T_cs {t_cs}: {back}"
            );
        }
        // Within 1.7 mK of T_mix (every T_cs ≥ T_mix + 5w) the plan means coil off.
        let w = CAPPED_SETPOINT_WIDTH_K;
        for t_hat in [t_mix, t_mix - 1e-6, t_mix - 1e-3, t_mix + 0.2] {
            assert_eq!(
                setpoint_for_capped_c(t_hat, t_mix, bounds),
                bounds.1,
                "{t_hat}"
            );
        }
        let just_on = capped_setpoint_c(t_mix + 4.9 * w, t_mix);
        let applied = setpoint_for_capped_c(just_on, t_mix, bounds);
        assert!(
            applied < bounds.1 && (applied - (t_mix + 4.9 * w)).abs() < 1e-6,
            "{applied}"
        );
        // Clamped to the bounds below.
        assert_eq!(setpoint_for_capped_c(5.0, t_mix, bounds), bounds.0);
    }
}

/// T_cs at T_mix + offset for the discrete point z (office5, r_oa 0.3).
fn set_setpoint_above_mix(z: &mut [f64], d: &[f64], offset_k: f64) {
    z[2 * 5 + 1] = t_mix_c(z, d) + offset_k;
}

#[test]
fn capped_setpoint_derivatives_hold_across_the_kink() {
    // Where the soft minimum bends (T_cs within a few widths of T_mix), its own curvature
    // term carries the Hessian; random points rarely land there.
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let m = office5_input(MapForm::Bounded, CoolingInput::CappedSetpoint);
    let map = m.discrete();
    for (trial, offset_k) in [-0.6, -0.2, 0.0, 0.1, 0.4].into_iter().enumerate() {
        let p = m.random_params(40 + trial as u64);
        let mut z = discrete_point(&m, &mut rng, &p);
        let d = disturbance(&mut rng, 5);
        set_setpoint_above_mix(&mut z, &d, offset_k);
        let lambda: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        assert_ok(
            &format!("capped setpoint at T_mix {offset_k:+}"),
            &check_smooth_map(&map, &z, &d, &lambda),
        );
    }
}

#[test]
fn a_capped_setpoint_above_the_mixed_air_leaves_the_coil_map_flat() {
    // Every setpoint above the entering air means "coil off": T_sc,k+1 at T_cs = T_mix + 3
    // and at T_mix + 10 agree, while the uncapped network may tell them apart.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let capped = office5_input(MapForm::Bounded, CoolingInput::CappedSetpoint);
    let raw = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    assert_eq!(raw.spec().cooling_input, CoolingInput::Setpoint);
    let mut raw_spread: f64 = 0.0;
    for trial in 0..8 {
        let p = capped.random_params(60 + trial);
        let mut z = discrete_point(&capped, &mut rng, &p);
        let d = disturbance(&mut rng, 5);
        let next_sc = |m: &LearnedModel, z: &[f64]| {
            let mut y = vec![0.0; 6];
            m.discrete().eval(z, &d, &mut y);
            y[0]
        };
        set_setpoint_above_mix(&mut z, &d, 3.0);
        let (c3, r3) = (next_sc(&capped, &z), next_sc(&raw, &z));
        set_setpoint_above_mix(&mut z, &d, 10.0);
        let (c10, r10) = (next_sc(&capped, &z), next_sc(&raw, &z));
        assert!(
            (c3 - c10).abs() < 1e-3,
            "capped: {c3} at +3 K, {c10} at +10 K"
        );
        raw_spread = raw_spread.max((r3 - r10).abs());
        // Below the mixed air the cap is (nearly) the setpoint itself.
        set_setpoint_above_mix(&mut z, &d, -3.0);
        assert!((next_sc(&capped, &z) - next_sc(&raw, &z)).abs() < 1e-2);
    }
    assert!(raw_spread > 0.05, "the raw map was flat too: {raw_spread}");
}

#[test]
fn discrete_patterns_follow_the_form() {
    let n = 5;
    let nn0 = 3 * n + 2 + 23;
    for form in [MapForm::Paper, MapForm::ZoneAware, MapForm::Bounded] {
        let m = office5(form, SupplyHold::FirstOrder);
        let l = *m.layout();
        let pat = m.discrete().jacobian_pattern();
        let has = |o: usize, v: usize| pat.contains(&(o, v));
        // The cooling output never sees the reheat state or inputs, nor RC parameters.
        for &(o, v) in &pat {
            assert!(
                !(3 * n + 2..nn0).contains(&v),
                "RC parameter in the discrete map ({o},{v})"
            );
            if o == 0 {
                assert!(v < n + 1 || v == 2 * n + 1 || (nn0..nn0 + 16).contains(&v));
            }
        }
        // Reheat of zone 1: its own net; the zone temperature only when the form sees it
        // (or, for `bounded`, through T_mix in T_sc,k+1).
        let own = 3 * n + 2 + l.reheat_net(1);
        assert!(has(2, own) && !has(2, 3 * n + 2 + l.reheat_net(2)));
        assert_eq!(has(2, 1), form != MapForm::Paper);
        assert_eq!(has(2, 0), form == MapForm::Bounded);
        assert_eq!(has(2, nn0), form == MapForm::Bounded);
    }
}

#[test]
fn outputs_match_formulas_and_derivatives() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let m = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let out = m.outputs();
    let n = 5;
    assert!(out.hessian_pattern().is_empty());
    for _ in 0..5 {
        let z = temps(&mut rng, 2 * n + 1);
        let d = disturbance(&mut rng, n);
        let mut y = vec![0.0; n + 4];
        out.eval(&z, &d, &mut y);
        let m_tot: f64 = FLOWS.iter().sum();
        let t_mix = 0.3 * d[0] + 0.7 * (0..n).map(|i| FLOWS[i] * z[i]).sum::<f64>() / m_tot;
        let p_c = m_tot * C_PA_J_PER_KG_K * (t_mix - z[n]);
        let p_h: f64 = (0..n)
            .map(|i| FLOWS[i] * C_PA_J_PER_KG_K * (z[n + 1 + i] - z[n]))
            .sum();
        assert!((y[0] - t_mix).abs() < 1e-12);
        assert_eq!(y[1], z[n]);
        assert_eq!(&y[2..2 + n], &z[n + 1..]);
        assert!((y[n + 2] - p_c).abs() < 1e-8 && (y[n + 3] - p_h).abs() < 1e-8);
        let lambda: Vec<f64> = (0..n + 4).map(|_| rng.random_range(-1.0..1.0)).collect();
        assert_ok("outputs", &check_smooth_map(&out, &z, &d, &lambda));
    }
}

#[test]
fn maps_work_for_other_graphs_and_hidden_sizes() {
    // Three zones in a chain, 5 neurons, each form and hold.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for form in [MapForm::Paper, MapForm::ZoneAware, MapForm::Bounded] {
        for hold in [SupplyHold::FirstOrder, SupplyHold::ZeroOrder] {
            let mut spec = LearnedModelSpec::new(3, vec![(0, 1), (1, 2)], vec![0.5, 1.0, 2.0], 0.2);
            spec.form = form;
            spec.hold = hold;
            spec.hidden = 5;
            let m = LearnedModel::new(spec).unwrap();
            let k_r = form.reheat_inputs();
            assert_eq!(m.n_params(), 9 + 2 + (5 * 3 + 11) + 3 * (5 * k_r + 11));
            let p = m.random_params(7);
            let (rhs, disc) = (m.rhs(), m.discrete());
            let mut z = temps(&mut rng, 3 + 4 + 4 + 4);
            z.extend_from_slice(&p);
            let mut c = disturbance(&mut rng, 3);
            c.push(0.8);
            let lam: Vec<f64> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
            let scaled = Scaled {
                map: &rhs,
                factor: 1e4,
            };
            assert_ok("chain rhs", &check_smooth_map(&scaled, &z, &c, &lam[..3]));
            let mut zd = temps(&mut rng, 3 + 4 + 4);
            zd.extend_from_slice(&p);
            assert_ok(
                "chain discrete",
                &check_smooth_map(&disc, &zd, &c[..8], &lam),
            );
        }
    }
}

#[test]
fn simulation_matches_the_exact_single_zone_solution() {
    // One zone, zero-order hold, constant T_sh: T(t) = T∞ + (T0 − T∞) e^{−t/τ}.
    let mut spec = LearnedModelSpec::new(1, vec![], vec![1.5], 0.3);
    spec.hold = SupplyHold::ZeroOrder;
    spec.form = MapForm::Paper;
    let m = LearnedModel::new(spec).unwrap();
    let l = *m.layout();
    let mut p = vec![0.0; m.n_params()];
    p[l.c_mj_per_k] = 3.4;
    p[l.u_amb_kw_per_k] = 0.4;
    p[l.a_m2] = 5.0;
    // Paper reheat map with zero weights: T_sh,k+1 = 20 + 10·0 = 20, and start at 20 too.
    let (t_amb, eta, q) = (31.0, 600.0, 4000.0);
    let d = vec![t_amb, eta, q, 0.0];
    let (xc0, xd0) = (vec![24.0], vec![20.0, 20.0]);
    let k = 12;
    let inputs = vec![vec![13.0, 21.0]; k];
    let traj = m
        .simulate(&p, &xc0, &xd0, &inputs, &vec![d; k], 300.0, 20)
        .unwrap();
    let mc = 1.5 * C_PA_J_PER_KG_K;
    let g = 400.0 + mc;
    let t_inf = (400.0 * t_amb + q + 5.0 * eta + mc * 20.0) / g;
    let tau_s = 3.4e6 / g;
    for (j, x) in traj.xc.iter().enumerate() {
        let exact = t_inf + (xc0[0] - t_inf) * (-(j as f64) * 300.0 / tau_s).exp();
        assert!(
            (x[0] - exact).abs() < 1e-7,
            "sample {j}: {} vs {exact}",
            x[0]
        );
    }
    assert_eq!(traj.xc.len(), k + 1);
    assert!(traj.xd.iter().skip(1).all(|x| (x[0] - 20.0).abs() < 1e-12));
}

#[test]
fn simulation_converges_in_substeps_and_uses_the_discrete_map() {
    let m = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let mut rng = ChaCha8Rng::seed_from_u64(40);
    let mut p = m.random_params(0);
    // Realistic RC values so the run is a building, not a random stiff system.
    let l = *m.layout();
    for i in 0..5 {
        p[l.c_mj_per_k + i] = 5.0;
    }
    let k = 24;
    let inputs: Vec<Vec<f64>> = (0..k).map(|_| temps(&mut rng, 6)).collect();
    let dist: Vec<Vec<f64>> = (0..k).map(|_| disturbance(&mut rng, 5)).collect();
    let (xc0, xd0) = (vec![23.0; 5], vec![14.0, 20.0, 20.0, 20.0, 20.0, 20.0]);
    let a = m
        .simulate(&p, &xc0, &xd0, &inputs, &dist, 300.0, 20)
        .unwrap();
    let b = m
        .simulate(&p, &xc0, &xd0, &inputs, &dist, 300.0, 80)
        .unwrap();
    let diff =
        a.xc.iter()
            .zip(&b.xc)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
            .fold(0.0, f64::max);
    assert!(diff < 1e-8, "{diff}");
    // Discrete states follow the discrete map exactly.
    let disc = m.discrete();
    let mut y = vec![0.0; 6];
    for j in 0..k {
        let mut z = b.xc[j].clone();
        z.extend_from_slice(&b.xd[j]);
        z.extend_from_slice(&inputs[j]);
        z.extend_from_slice(&p);
        disc.eval(&z, &dist[j], &mut y);
        assert_eq!(y, b.xd[j + 1]);
    }
}

#[test]
fn simulation_rejects_bad_arguments() {
    let m = office5(MapForm::Bounded, SupplyHold::FirstOrder);
    let p = m.random_params(0);
    let (xc0, xd0) = (vec![23.0; 5], vec![14.0; 6]);
    let u = vec![vec![13.0; 6]; 3];
    let d = vec![vec![25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 3];
    assert!(matches!(
        m.simulate(&p[..100], &xc0, &xd0, &u, &d, 300.0, 10),
        Err(SimulationError::Length {
            expected: 134,
            got: 100,
            ..
        })
    ));
    assert!(matches!(
        m.simulate(&p, &xc0, &xd0, &u, &d[..2], 300.0, 10),
        Err(SimulationError::TooFewDisturbances { needed: 3, got: 2 })
    ));
    let mut bad_u = u.clone();
    bad_u[1].pop();
    match m.simulate(&p, &xc0, &xd0, &bad_u, &d, 300.0, 10) {
        Err(SimulationError::Length {
            field,
            expected: 6,
            got: 5,
        }) => assert_eq!(field, "inputs[1]"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        m.simulate(&p, &xc0, &xd0, &u, &d, 0.0, 10),
        Err(SimulationError::Step { .. })
    ));
    let mut p_nan = p.clone();
    p_nan[0] = f64::NAN;
    assert_eq!(
        m.simulate(&p_nan, &xc0, &xd0, &u, &d, 300.0, 10),
        Err(SimulationError::NonFinite { sample: 0 })
    );
}

#[test]
fn a_stiff_identified_model_still_simulates_stably() {
    // An MHE once returned C_core = 0.13 MJ/K with U_am = 13 kW/K (a 9.5 s time constant):
    // 10 RK4 steps per sample (30 s) diverged, and every MPC cold start from it failed. The
    // simulation now takes the steps the model's stability bound asks for.
    let m = office5_two_node(MapForm::Bounded, SupplyHold::FirstOrder);
    let l = m.layout();
    let mut p =
        lbmpc::identification::reference_params(&m, &lbmpc::building::Building::office5()).unwrap();
    p[l.c_mj_per_k + 4] = 0.13;
    p[l.u_am_kw_per_k + 4] = 13.0;
    let h = lbmpc::transcription::CollocationModel::stable_step_s(&m, &p).unwrap();
    assert!(h < 10.0, "bound {h} s");
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let d: Vec<Vec<f64>> = (0..48).map(|_| disturbance(&mut rng, 5)).collect();
    let u = vec![vec![14.0, 16.0, 16.0, 16.0, 16.0, 16.0]; 48];
    let xc0 = vec![23.0; 10];
    let xd0 = vec![15.0, 16.0, 16.0, 16.0, 16.0, 16.0];
    let coarse = m
        .simulate(&p, &xc0, &xd0, &u, &d, 300.0, 10)
        .expect("finite");
    let fine = m
        .simulate(&p, &xc0, &xd0, &u, &d, 300.0, 2000)
        .expect("finite");
    for (a, b) in coarse.xc.iter().flatten().zip(fine.xc.iter().flatten()) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
    // An absurd parameter set (a fuzzed instance) is bounded too: it returns, finite or not.
    let mut p_bad = p.clone();
    p_bad[l.c_mj_per_k] = 1e-300;
    let started = std::time::Instant::now();
    let _ = m.simulate(&p_bad, &xc0, &xd0, &u, &d, 300.0, 10);
    assert!(started.elapsed().as_secs() < 60, "{:?}", started.elapsed());
    // A benign parameter set keeps the caller's steps: the bound is far above 30 s.
    let p_ref =
        lbmpc::identification::reference_params(&m, &lbmpc::building::Building::office5()).unwrap();
    let h_ref = lbmpc::transcription::CollocationModel::stable_step_s(&m, &p_ref).unwrap();
    assert!(h_ref > 100.0, "reference bound {h_ref} s");
}

/// `model` with its networks kept non-decreasing in their setpoints or not.
fn with_monotone(model: &LearnedModel, monotone: bool) -> LearnedModel {
    let mut spec = model.spec().clone();
    spec.monotone_setpoints = monotone;
    LearnedModel::new(spec).unwrap()
}

/// The largest drop of the next T_sc as T_cs rises, and of any next T_sh,i as T_zs,i rises,
/// over a 10-35 °C grid of setpoints at the point z (K; ≤ 0 for monotone maps).
fn largest_setpoint_drop_k(m: &LearnedModel, z: &[f64], d: &[f64]) -> f64 {
    let n = m.n_zones();
    let t_cs = m.states().len();
    let mut worst = f64::NEG_INFINITY;
    for out in 0..=n {
        let var = if out == 0 { t_cs } else { t_cs + out };
        let mut z = z.to_vec();
        let mut prev: Option<f64> = None;
        for step in 0..=50 {
            z[var] = 10.0 + 0.5 * f64::from(step);
            let mut y = vec![0.0; n + 1];
            m.discrete().eval(&z, d, &mut y);
            if let Some(p) = prev {
                worst = worst.max(p - y[out]);
            }
            prev = Some(y[out]);
        }
    }
    worst
}

#[test]
fn monotone_setpoints_bound_the_sign_weights_and_order_the_maps() {
    // A higher T_cs never cools more, a higher T_zs,i never reheats less: W1[h][2] ≥ 0 and
    // w2[h] ≥ 0 in every network (the setpoint is each net's third input), nothing else.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let models = [
        office5(MapForm::Bounded, SupplyHold::FirstOrder),
        office5(MapForm::Paper, SupplyHold::FirstOrder),
        office5_two_node(MapForm::Bounded, SupplyHold::FirstOrder),
    ];
    for base in &models {
        let (free, mono) = (with_monotone(base, false), with_monotone(base, true));
        let form = base.spec().form;
        let names = mono.param_names();
        let ((lo_m, hi_m), (lo_f, hi_f)) = (mono.param_bounds(), free.param_bounds());
        assert_eq!(hi_m, hi_f);
        let changed: Vec<&String> = (0..names.len())
            .filter(|&j| lo_m[j] != lo_f[j])
            .map(|j| &names[j])
            .collect();
        assert_eq!(changed.len(), 6 * 2 * 3, "{form:?}: {changed:?}");
        for name in &changed {
            assert!(
                (name.contains(".W1[") && name.ends_with(",2]")) || name.contains(".w2["),
                "{form:?}: {name} is bounded"
            );
        }
        assert!(mono
            .monotone_params()
            .iter()
            .all(|&j| lo_m[j] == 0.0 && lo_f[j] == -20.0));
        assert!(free.monotone_params().is_empty());

        let mut free_drop: f64 = 0.0;
        for seed in 0..12 {
            let p = mono.random_params(100 + seed);
            assert!((0..p.len()).all(|j| lo_m[j] <= p[j] && p[j] <= hi_m[j]));
            let z = discrete_point(&mono, &mut rng, &p);
            let d = disturbance(&mut rng, 5);
            let drop = largest_setpoint_drop_k(&mono, &z, &d);
            assert!(drop <= 1e-12, "{form:?} seed {seed}: drops {drop} K");
            let p_free = free.random_params(100 + seed);
            let z_free = discrete_point(&free, &mut rng, &p_free);
            free_drop = free_drop.max(largest_setpoint_drop_k(&free, &z_free, &d));
        }
        // Without the bounds the random networks do fall as the setpoint rises.
        assert!(
            free_drop > 0.01,
            "{form:?}: unconstrained maps were monotone too"
        );
    }
}
