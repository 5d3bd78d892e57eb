//! The supply-air network: closed-form value, and value / gradient / Hessian (all blocks,
//! inputs and weights stacked) against central differences, for 3 and 4 inputs.

use lbmpc::model::check::check_smooth_map;
use lbmpc::model::mlp::{packed_index, Mlp, MlpError, MAX_HIDDEN};
use lbmpc::model::SmoothMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The network as a map of the stacked vector v = (z, w), for the generic checker.
struct Stacked(Mlp);

impl SmoothMap for Stacked {
    fn n_in(&self) -> usize {
        self.0.n_stacked()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn n_data(&self) -> usize {
        0
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        (0..self.0.n_stacked()).map(|i| (0, i)).collect()
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.0.hessian_pattern()
    }
    fn eval(&self, v: &[f64], _c: &[f64], y: &mut [f64]) {
        let k = self.0.n_inputs();
        y[0] = self.0.value(&v[..k], &v[k..]);
    }
    fn jacobian(&self, v: &[f64], _c: &[f64], values: &mut [f64]) {
        let k = self.0.n_inputs();
        self.0.stacked_gradient(&v[..k], &v[k..], values);
    }
    fn hessian(&self, v: &[f64], _c: &[f64], lambda: &[f64], values: &mut [f64]) {
        let k = self.0.n_inputs();
        self.0.hessian(&v[..k], &v[k..], lambda[0], values);
    }
}

fn random_point(net: &Mlp, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let k = net.n_inputs();
    (0..net.n_stacked())
        .map(|i| {
            if i < k {
                rng.random_range(10.0..35.0)
            } else {
                rng.random_range(-1.5..1.5)
            }
        })
        .collect()
}

#[test]
fn parameter_counts() {
    assert_eq!(Mlp::new(3, 3).unwrap().n_params(), 16);
    assert_eq!(Mlp::new(4, 3).unwrap().n_params(), 19);
    assert_eq!(Mlp::new(4, 5).unwrap().n_params(), 31);
    assert_eq!(Mlp::new(0, 3), Err(MlpError::Inputs(0)));
    assert_eq!(Mlp::new(5, 3), Err(MlpError::Inputs(5)));
    assert_eq!(Mlp::new(3, 0), Err(MlpError::Hidden(0)));
    assert_eq!(
        Mlp::new(3, MAX_HIDDEN + 1),
        Err(MlpError::Hidden(MAX_HIDDEN + 1))
    );
}

#[test]
fn value_matches_the_formula_and_parameter_order() {
    // k = 2, H = 2: W1 = [[1, 2], [3, 4]] row-major, b1 = [0.1, 0.2], w2 = [0.5, -1], b2 = 0.3.
    let net = Mlp::new(2, 2).unwrap();
    let w = [1.0, 2.0, 3.0, 4.0, 0.1, 0.2, 0.5, -1.0, 0.3];
    let z = [25.0, 18.0];
    let s = [0.5, -0.2];
    let expected = 0.5 * (1.0 * s[0] + 2.0 * s[1] + 0.1f64).tanh()
        - (3.0 * s[0] + 4.0 * s[1] + 0.2f64).tanh()
        + 0.3;
    assert!((net.value(&z, &w) - expected).abs() < 1e-15);
    assert_eq!(net.w1_index(1, 0), 4);
    assert_eq!(net.b1_index(1), 7);
    assert_eq!(net.w2_index(0), 8);
    assert_eq!(net.b2_index(), 10);
}

#[test]
fn derivatives_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (k, h) in [(3, 3), (4, 3), (4, 1), (3, 6)] {
        let map = Stacked(Mlp::new(k, h).unwrap());
        for _ in 0..20 {
            let v = random_point(&map.0, &mut rng);
            let mu = rng.random_range(-3.0..3.0);
            let r = check_smooth_map(&map, &v, &[], &[mu]);
            assert!(r.jacobian.ok(1e-6), "k={k} H={h}: {:?}", r.jacobian);
            assert!(r.hessian.ok(1e-4), "k={k} H={h}: {:?}", r.hessian);
        }
    }
}

#[test]
fn pattern_holds_every_nonzero_once_and_packed_agrees() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let net = Mlp::new(4, 3).unwrap();
    let ns = net.n_stacked();
    let pat = net.hessian_pattern();
    let mut seen = vec![false; ns * ns];
    for &(r, c) in &pat {
        assert!(r >= c && r < ns);
        assert!(!seen[r * ns + c], "duplicate ({r},{c})");
        seen[r * ns + c] = true;
    }
    let v = random_point(&net, &mut rng);
    let mut packed = vec![0.0; ns * (ns + 1) / 2];
    net.hessian_packed(&v[..4], &v[4..], 1.3, &mut packed);
    let mut vals = vec![0.0; pat.len()];
    net.hessian(&v[..4], &v[4..], 1.3, &mut vals);
    for (&(r, c), x) in pat.iter().zip(&vals) {
        assert_eq!(packed[packed_index(r, c)], *x);
    }
    // Everything outside the pattern is an exact zero (output layer linear).
    for r in 0..ns {
        for c in 0..=r {
            if !seen[r * ns + c] {
                assert_eq!(packed[packed_index(r, c)], 0.0, "({r},{c})");
            }
        }
    }
    // Cross terms input–weight are present and nonzero at a generic point.
    assert!(packed[packed_index(net.w1_index(1, 2), 2)] != 0.0);
    assert!(packed[packed_index(net.w2_index(2), 0)] != 0.0);
}
