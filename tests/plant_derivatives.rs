//! Finite-difference checks of PlantDynamics and PlantOutputs at random realistic points,
//! with valves and PI states inside and outside saturation.

use lbmpc::building::Building;
use lbmpc::model::check::check_smooth_map;
use lbmpc::model::SmoothMap;
use lbmpc::plant::{PlantDynamics, PlantLayout, PlantOutputs, PlantParams, ValveMode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn params() -> PlantParams {
    PlantParams::from_building(&Building::office5()).unwrap()
}

/// A random realistic state; `wide` puts the integrators and setpoints far into saturation.
fn random_point(
    l: PlantLayout,
    p: &PlantParams,
    rng: &mut ChaCha8Rng,
    wide: bool,
) -> (Vec<f64>, Vec<f64>) {
    let n = l.n;
    let mut x = vec![0.0; l.n_state()];
    for i in 0..n {
        x[l.t_a(i)] = rng.random_range(15.0..30.0);
        x[l.t_m(i)] = rng.random_range(15.0..30.0);
        x[l.v_h(i)] = rng.random_range(0.0..1.0);
        x[l.i_h(i)] = if wide {
            rng.random_range(-3.0..4.0)
        } else {
            rng.random_range(-0.2..1.2)
        };
    }
    x[l.v_c()] = rng.random_range(0.0..1.0);
    x[l.i_c()] = if wide {
        rng.random_range(-3.0..4.0)
    } else {
        rng.random_range(-0.2..1.2)
    };
    let mut u = vec![0.0; l.n_input()];
    u[l.t_cs()] = if wide {
        rng.random_range(2.0..30.0)
    } else {
        rng.random_range(11.0..20.0)
    };
    for i in 0..n {
        u[l.t_zs(i)] = if wide {
            rng.random_range(5.0..40.0)
        } else {
            rng.random_range(12.0..26.0)
        };
    }
    let mut d = vec![0.0; l.n_data()];
    d[l.t_amb()] = rng.random_range(20.0..35.0);
    for i in 0..n {
        d[l.i_facade(i)] = rng.random_range(0.0..500.0);
        d[l.q_occ(i)] = rng.random_range(0.0..30.0) * p.floor_area_m2[i];
        d[l.q_other(i)] = rng.random_range(-2.0..2.0) * p.floor_area_m2[i];
    }
    x.extend_from_slice(&u);
    (x, d)
}

/// y' = S y with S chosen at the base point so that every Jacobian row's largest entry
/// is 1: the checker's error floor is absolute (max(1, |fd|)), and the plant's
/// per-second derivatives are ~1e-4, so unscaled rows would hide errors.
struct RowScaled<'a> {
    inner: &'a dyn SmoothMap,
    pattern: Vec<(usize, usize)>,
    s: Vec<f64>,
}

impl<'a> RowScaled<'a> {
    fn new(inner: &'a dyn SmoothMap, z: &[f64], d: &[f64]) -> Self {
        let pattern = inner.jacobian_pattern();
        let mut vals = vec![0.0; pattern.len()];
        inner.jacobian(z, d, &mut vals);
        let mut s = vec![0.0f64; inner.n_out()];
        for (&(o, _), v) in pattern.iter().zip(&vals) {
            s[o] = s[o].max(v.abs());
        }
        let s = s
            .iter()
            .map(|&m| if m > 0.0 { 1.0 / m } else { 1.0 })
            .collect();
        Self { inner, pattern, s }
    }
}

impl SmoothMap for RowScaled<'_> {
    fn n_in(&self) -> usize {
        self.inner.n_in()
    }
    fn n_out(&self) -> usize {
        self.inner.n_out()
    }
    fn n_data(&self) -> usize {
        self.inner.n_data()
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.pattern.clone()
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_pattern()
    }
    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        self.inner.eval(z, c, y);
        y.iter_mut().zip(&self.s).for_each(|(v, s)| *v *= s);
    }
    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        self.inner.jacobian(z, c, values);
        for (v, &(o, _)) in values.iter_mut().zip(&self.pattern) {
            *v *= self.s[o];
        }
    }
    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        let scaled: Vec<f64> = lambda.iter().zip(&self.s).map(|(l, s)| l * s).collect();
        self.inner.hessian(z, c, &scaled, values);
    }
}

fn check(map: &dyn SmoothMap, z: &[f64], d: &[f64], rng: &mut ChaCha8Rng, what: &str) {
    let lambda: Vec<f64> = (0..map.n_out())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let scaled = RowScaled::new(map, z, d);
    let r = check_smooth_map(&scaled, z, d, &lambda);
    assert!(r.jacobian.ok(1e-6), "{what} Jacobian: {:?}", r.jacobian);
    assert!(r.hessian.ok(1e-4), "{what} Hessian: {:?}", r.hessian);
}

#[test]
fn dynamics_derivatives_match_finite_differences() {
    let p = params();
    let l = p.layout();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for mode in [ValveMode::PiLoops, ValveMode::Held] {
        let f = PlantDynamics::with_mode(p.clone(), mode);
        assert_eq!((f.n_in(), f.n_out(), f.n_data()), (28, 22, 16));
        for k in 0..24 {
            let (z, d) = random_point(l, &p, &mut rng, k % 2 == 1);
            check(
                &f,
                &z,
                &d,
                &mut rng,
                &format!("dynamics {mode:?} point {k}"),
            );
        }
    }
}

#[test]
fn dynamics_hessian_is_exercised_where_the_saturation_bends() {
    // Points with z_c and every z_h near the knees 0 and 1, where s'' is largest.
    let p = params();
    let l = p.layout();
    let f = PlantDynamics::new(p.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for knee in [0.0, 1.0] {
        let (mut z, d) = random_point(l, &p, &mut rng, false);
        let ns = l.n_state();
        for i in 0..l.n {
            z[l.i_h(i)] = knee - p.k_h_per_k * (z[ns + l.t_zs(i)] - z[l.t_a(i)]) + 0.01;
        }
        let mut y = vec![0.0; f.n_out()];
        f.eval(&z, &d, &mut y);
        // T_sc from the outputs map; put z_c at the knee too.
        let out = PlantOutputs::new(p.clone());
        let mut yo = vec![0.0; out.n_out()];
        out.eval(&z[..ns], &d, &mut yo);
        z[l.i_c()] = knee - p.k_c_per_k * (yo[1] - z[ns + l.t_cs()]) - 0.02;
        check(&f, &z, &d, &mut rng, &format!("dynamics at knee {knee}"));
        let lambda: Vec<f64> = (0..f.n_out())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut h = vec![0.0; f.hessian_pattern().len()];
        f.hessian(&z, &d, &lambda, &mut h);
        let biggest = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            biggest > 1e-4,
            "Hessian should be far from zero at the knee: {biggest}"
        );
    }
}

#[test]
fn outputs_derivatives_match_finite_differences() {
    let p = params();
    let l = p.layout();
    let g = PlantOutputs::new(p.clone());
    assert_eq!((g.n_in(), g.n_out()), (22, 9));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..12 {
        let (z, d) = random_point(l, &p, &mut rng, k % 2 == 1);
        // Powers are O(1e5) W: scale the multipliers so both terms matter.
        let lambda: Vec<f64> = (0..g.n_out())
            .map(|o| rng.random_range(-1.0..1.0) * if o >= 7 { 1e-4 } else { 1.0 })
            .collect();
        let r = check_smooth_map(&g, &z[..l.n_state()], &d, &lambda);
        assert!(r.jacobian.ok(1e-6), "outputs Jacobian: {:?}", r.jacobian);
        assert!(r.hessian.ok(1e-4), "outputs Hessian: {:?}", r.hessian);
    }
}

#[test]
fn outputs_match_the_design_formulas() {
    let p = params();
    let l = p.layout();
    let g = PlantOutputs::new(p.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (z, d) = random_point(l, &p, &mut rng, false);
    let x = &z[..l.n_state()];
    let mut y = vec![0.0; g.n_out()];
    g.eval(x, &d, &mut y);
    let m_tot = p.m_tot_kg_per_s();
    let t_ret: f64 = (0..5).map(|i| p.m_kg_per_s[i] * x[i]).sum::<f64>() / m_tot;
    let t_mix = 0.3 * d[0] + 0.7 * t_ret;
    let t_sc = t_mix - x[l.v_c()] * 0.9 * (t_mix - 6.0);
    assert!((y[0] - t_mix).abs() < 1e-12 && (y[1] - t_sc).abs() < 1e-12);
    let p_h: f64 = (0..5)
        .map(|i| p.m_kg_per_s[i] * 1006.0 * (y[2 + i] - t_sc))
        .sum();
    assert!((y[7] - m_tot * 1006.0 * (t_mix - t_sc)).abs() < 1e-6);
    assert!((y[8] - p_h).abs() < 1e-6);
}
