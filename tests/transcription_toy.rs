//! The generic transcription on a small hybrid model with every feature in use: free
//! initial state, inputs, parameters and process noise, a first-order hold of the discrete
//! state inside the right-hand side, nonlinear outputs routed to rows and the objective,
//! slacks and quadratic terms.

use std::sync::Arc;

use lbmpc::model::check::check_smooth_map;
use lbmpc::model::SmoothMap;
use lbmpc::transcription::{
    CollocationModel, CollocationNlp, Freedom, ModelDims, OcpBuilder, OcpSpec, SharedMap, Src,
};

/// rhs, z = [a, b, q_k, q_k+1, v, k1, k2], c = [e, τ]:
/// da/dt = k1 (q(τ) − a)/300, db/dt = −k2 a b/1000 + v/300 + 0.01 tanh(e).
struct ToyRhs;
impl SmoothMap for ToyRhs {
    fn n_in(&self) -> usize {
        7
    }
    fn n_out(&self) -> usize {
        2
    }
    fn n_data(&self) -> usize {
        2
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        vec![
            (0, 0),
            (0, 2),
            (0, 3),
            (0, 5),
            (1, 0),
            (1, 1),
            (1, 4),
            (1, 6),
        ]
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        vec![(5, 0), (5, 2), (5, 3), (1, 0), (6, 0), (6, 1)]
    }
    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        let q = (1.0 - c[1]) * z[2] + c[1] * z[3];
        y[0] = z[5] * (q - z[0]) / 300.0;
        y[1] = -z[6] * z[0] * z[1] / 1000.0 + z[4] / 300.0 + 0.01 * c[0].tanh();
    }
    fn jacobian(&self, z: &[f64], c: &[f64], v: &mut [f64]) {
        let t = c[1];
        let q = (1.0 - t) * z[2] + t * z[3];
        v[0] = -z[5] / 300.0;
        v[1] = z[5] * (1.0 - t) / 300.0;
        v[2] = z[5] * t / 300.0;
        v[3] = (q - z[0]) / 300.0;
        v[4] = -z[6] * z[1] / 1000.0;
        v[5] = -z[6] * z[0] / 1000.0;
        v[6] = 1.0 / 300.0;
        v[7] = -z[0] * z[1] / 1000.0;
    }
    fn hessian(&self, z: &[f64], c: &[f64], l: &[f64], v: &mut [f64]) {
        let t = c[1];
        v[0] = -l[0] / 300.0;
        v[1] = l[0] * (1.0 - t) / 300.0;
        v[2] = l[0] * t / 300.0;
        v[3] = -l[1] * z[6] / 1000.0;
        v[4] = -l[1] * z[1] / 1000.0;
        v[5] = -l[1] * z[0] / 1000.0;
    }
}

/// discrete, z = [a, b, q, v, k1, k2], c = [e]: q⁺ = 0.5 q + 0.5 tanh(v/10) b + k2.
struct ToyDiscrete;
impl SmoothMap for ToyDiscrete {
    fn n_in(&self) -> usize {
        6
    }
    fn n_out(&self) -> usize {
        1
    }
    fn n_data(&self) -> usize {
        1
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        vec![(0, 1), (0, 2), (0, 3), (0, 5)]
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        vec![(3, 1), (3, 3)]
    }
    fn eval(&self, z: &[f64], _c: &[f64], y: &mut [f64]) {
        y[0] = 0.5 * z[2] + 0.5 * (z[3] / 10.0).tanh() * z[1] + z[5];
    }
    fn jacobian(&self, z: &[f64], _c: &[f64], v: &mut [f64]) {
        let t = (z[3] / 10.0).tanh();
        v[0] = 0.5 * t;
        v[1] = 0.5;
        v[2] = 0.5 * z[1] * (1.0 - t * t) / 10.0;
        v[3] = 1.0;
    }
    fn hessian(&self, z: &[f64], _c: &[f64], l: &[f64], v: &mut [f64]) {
        let t = (z[3] / 10.0).tanh();
        v[0] = l[0] * 0.5 * (1.0 - t * t) / 10.0;
        v[1] = l[0] * 0.5 * z[1] * (-2.0 * t * (1.0 - t * t)) / 100.0;
    }
}

/// outputs, z = [a, b, q], c = [e]: y = [a b, q − a, exp(b/50)].
struct ToyOutputs;
impl SmoothMap for ToyOutputs {
    fn n_in(&self) -> usize {
        3
    }
    fn n_out(&self) -> usize {
        3
    }
    fn n_data(&self) -> usize {
        1
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 2), (1, 0), (2, 1)]
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        vec![(1, 0), (1, 1)]
    }
    fn eval(&self, z: &[f64], _c: &[f64], y: &mut [f64]) {
        y[0] = z[0] * z[1];
        y[1] = z[2] - z[0];
        y[2] = (z[1] / 50.0).exp();
    }
    fn jacobian(&self, z: &[f64], _c: &[f64], v: &mut [f64]) {
        v[0] = z[1];
        v[1] = z[0];
        v[2] = 1.0;
        v[3] = -1.0;
        v[4] = (z[1] / 50.0).exp() / 50.0;
    }
    fn hessian(&self, z: &[f64], _c: &[f64], l: &[f64], v: &mut [f64]) {
        v[0] = l[0];
        v[1] = l[2] * (z[1] / 50.0).exp() / 2500.0;
    }
}

struct Toy;
impl CollocationModel for Toy {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_xc: 2,
            n_xd: 1,
            n_u: 1,
            n_p: 2,
            n_d: 1,
        }
    }
    fn rhs(&self) -> SharedMap {
        Arc::new(ToyRhs)
    }
    fn discrete(&self) -> Option<SharedMap> {
        Some(Arc::new(ToyDiscrete))
    }
    fn outputs(&self) -> SharedMap {
        Arc::new(ToyOutputs)
    }
}

#[test]
fn toy_maps_match_finite_differences() {
    let r = check_smooth_map(
        &ToyRhs,
        &[20.0, 18.0, 15.0, 16.0, 3.0, 1.5, 0.7],
        &[0.3, 0.4],
        &[0.8, -1.3],
    );
    assert!(r.jacobian.ok(1e-7) && r.hessian.ok(1e-5), "{r:?}");
    let r = check_smooth_map(
        &ToyDiscrete,
        &[20.0, 18.0, 15.0, 3.0, 1.5, 0.7],
        &[0.3],
        &[1.7],
    );
    assert!(r.jacobian.ok(1e-7) && r.hessian.ok(1e-5), "{r:?}");
    let r = check_smooth_map(&ToyOutputs, &[20.0, 18.0, 15.0], &[0.3], &[0.5, 2.0, -3.0]);
    assert!(r.jacobian.ok(1e-7) && r.hessian.ok(1e-5), "{r:?}");
}

/// A problem using every feature of the transcription.
pub fn toy_problem(spec: OcpSpec) -> CollocationNlp {
    toy_problem_with(spec, false)
}

/// The toy problem; with `explicit_jumps` the continuous states' process noise is a
/// variable v_k tied to the jump by a row v_k − (x_c,k+1 − x_c,{k,d}) = 0 (the formulation
/// the transcription eliminates), penalised instead of the jump itself.
fn toy_problem_with(spec: OcpSpec, explicit_jumps: bool) -> CollocationNlp {
    let mut b = OcpBuilder::new(&Toy, spec).expect("valid spec");
    let k_n = spec.intervals;
    for k in 1..=k_n {
        let s = b.add_variables(1, 0.0, f64::INFINITY, Some((k, "slack")));
        let a = b.layout().xc_node(k)[0];
        // a + s ≥ 19 with ρ = 3 on the slack.
        b.add_row(
            &[(a, 1.0), (Src::Var(s.start), 1.0)],
            19.0,
            f64::INFINITY,
            Some((k, "band", 0)),
        );
        b.add_objective_linear(Src::Var(s.start), 3.0);
        let e = b.add_outputs(k);
        b.route_to_objective(e, 0, 0.01);
        b.route_to_objective(e, 2, 0.5);
        let row = b.add_row(&[], f64::NEG_INFINITY, 4.0, Some((k, "qa", 0)));
        b.route_to_row(e, 1, row, 1.0);
        b.route_to_row(e, 0, row, 0.001);
    }
    for k in 0..k_n {
        let u = b.layout().input(k)[0];
        b.set_bounds(u, -5.0, 5.0);
        let prev = if k > 0 {
            Some(b.layout().input(k - 1)[0])
        } else {
            None
        };
        match prev {
            Some(p) => b.add_objective_quadratic(&[(u, 1.0), (p, -1.0)], 0.0, 0.2),
            None => b.add_objective_quadratic(&[(u, 1.0)], -1.0, 0.2),
        };
        if spec.process_noise {
            for s in 0..3 {
                let jump = b.layout().noise_terms(k, s);
                if explicit_jumps && s < 2 {
                    let v = b
                        .add_variables(1, f64::NEG_INFINITY, f64::INFINITY, None)
                        .start;
                    let mut row = jump;
                    row.push((Src::Var(v), -1.0));
                    b.add_row(&row, 0.0, 0.0, None);
                    b.add_objective_quadratic(&[(Src::Var(v), 1.0)], 0.0, 10.0);
                } else {
                    b.add_objective_quadratic(&jump, 0.0, 10.0);
                }
            }
        }
    }
    // Measurements of a and q (the same variable twice in one term on purpose).
    for k in 0..=k_n {
        let a = b.layout().xc_node(k)[0];
        let q = b.layout().xd_node(k)[0];
        b.add_objective_quadratic(&[(a, 0.5), (a, 0.5)], -(20.0 + 0.1 * k as f64), 1.0);
        b.add_objective_quadratic(&[(q, 1.0)], -16.0, 0.5);
    }
    let p = b.layout().params().to_vec();
    b.add_objective_quadratic(&[(p[0], 1.0)], -1.0, 0.1);
    b.add_objective_quadratic(&[(p[1], 1.0)], -0.5, 0.1);
    let mut nlp = b.build();
    for k in 0..=k_n {
        nlp.set_disturbance(k, &[0.2 + 0.05 * k as f64]);
    }
    let xc: Vec<Vec<f64>> = (0..=k_n)
        .map(|k| vec![20.0 + 0.1 * k as f64, 18.0])
        .collect();
    let xd: Vec<Vec<f64>> = (0..=k_n).map(|_| vec![16.0]).collect();
    nlp.set_guess_from_nodes(&xc, &xd);
    for (i, &s) in nlp.layout().params().to_vec().iter().enumerate() {
        nlp.set_value(s, [1.0, 0.5][i]);
    }
    for k in 0..k_n {
        let u = nlp.layout().input(k)[0];
        nlp.set_value(u, 1.0);
    }
    nlp
}

pub fn full_spec() -> OcpSpec {
    OcpSpec {
        intervals: 4,
        dt_s: 300.0,
        degree: 3,
        elements_per_sample: 1,
        initial_state: Freedom::Free,
        inputs: Freedom::Free,
        parameters: Freedom::Free,
        process_noise: true,
        merged_nodes: false,
    }
}

#[test]
fn layout_counts_match_the_spec() {
    let nlp = toy_problem(full_spec());
    // Variables: nodes 5×(2+1), colloc 4×3×2, inputs 4, params 2, noise on the discrete
    // state 4×1 (the continuous states' noise is the jump at the node), slacks 4.
    assert_eq!(nlp.n_vars(), 15 + 24 + 4 + 2 + 4 + 4);
    // Rows: colloc 4×3×2, discrete 4×1, band 4, qa 4; no continuity rows.
    assert_eq!(nlp.n_rows(), 24 + 4 + 4 + 4);
    let (rows, cols, nnz) = nlp.jacobian_shape();
    assert_eq!((rows, cols), (36, 53));
    assert!(
        nnz > 0 && nnz < rows * cols / 4,
        "Jacobian should be sparse: {nnz}"
    );
    // Without process noise the continuity rows (4×2) tie the nodes to the last points.
    let nlp = toy_problem(OcpSpec {
        process_noise: false,
        ..full_spec()
    });
    assert_eq!(nlp.n_vars(), 15 + 24 + 4 + 2 + 4);
    assert_eq!(nlp.n_rows(), 24 + 8 + 4 + 4 + 4);
    // Merged, nodes 1..4 are the last collocation points: 4×2 fewer variables and no
    // continuity rows.
    let nlp = toy_problem(merged_spec());
    assert_eq!(nlp.n_vars(), 15 - 8 + 24 + 4 + 2 + 4);
    assert_eq!(nlp.n_rows(), 24 + 4 + 4 + 4);
}

/// Solves cold to Ipopt's `tol` 1e-10, so that two forms of one NLP can be compared.
fn solve_tight(nlp: &mut CollocationNlp) -> lbmpc::nlp::Solution {
    let sol = lbmpc::nlp::solve(
        nlp,
        &IpoptOptions::new().tol(1e-10),
        &Default::default(),
        Default::default(),
    )
    .expect("solve runs");
    assert!(sol.status.is_success(), "{:?}", sol.status);
    sol
}

/// The explicit form (continuity rows, no noise) with the nodes merged into the points.
fn merged_spec() -> OcpSpec {
    OcpSpec {
        process_noise: false,
        merged_nodes: true,
        ..full_spec()
    }
}

#[test]
fn merged_nodes_keep_the_optimum_of_separate_nodes() {
    let mut separate = toy_problem(OcpSpec {
        process_noise: false,
        ..full_spec()
    });
    let mut merged = toy_problem(merged_spec());
    let (a, b) = (solve_tight(&mut separate), solve_tight(&mut merged));
    assert!(
        (a.objective - b.objective).abs() < 1e-7 * (1.0 + a.objective.abs()),
        "{} vs {}",
        a.objective,
        b.objective
    );
    for k in 0..=4 {
        let xa = separate.values(separate.layout().xc_node(k), &a.x);
        let xb = merged.values(merged.layout().xc_node(k), &b.x);
        for (p, q) in xa.iter().zip(&xb) {
            assert!((p - q).abs() < 1e-5, "node {k}: {xa:?} vs {xb:?}");
        }
    }
}

#[test]
fn merged_nodes_with_process_noise_are_refused() {
    let err = OcpBuilder::new(
        &Toy,
        OcpSpec {
            merged_nodes: true,
            ..full_spec()
        },
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("process noise"), "{err}");
}

#[test]
fn eliminated_continuity_keeps_the_optimum_of_the_explicit_formulation() {
    let mut implicit = toy_problem(full_spec());
    let mut explicit = toy_problem_with(full_spec(), true);
    assert_eq!(explicit.n_rows(), implicit.n_rows() + 8);
    let (a, b) = (solve_tight(&mut implicit), solve_tight(&mut explicit));
    println!(
        "objective {} (jump penalised) vs {} (explicit rows)",
        a.objective, b.objective
    );
    assert!((a.objective - b.objective).abs() < 1e-7 * (1.0 + b.objective.abs()));
    for k in 0..=4 {
        let (xa, xb) = (
            implicit.values(implicit.layout().xc_node(k), &a.x),
            explicit.values(explicit.layout().xc_node(k), &b.x),
        );
        for (va, vb) in xa.iter().zip(&xb) {
            assert!((va - vb).abs() < 1e-6, "node {k}: {xa:?} vs {xb:?}");
        }
    }
    // The jump is non-zero at the optimum: the noise is doing work, not vanishing.
    let jumps: f64 = (0..4)
        .map(|k| {
            let terms = implicit.layout().noise_terms(k, 0);
            terms
                .iter()
                .map(|&(src, c)| c * implicit.value(src, &a.x))
                .sum::<f64>()
                .abs()
        })
        .sum();
    assert!(jumps > 1e-6, "{jumps}");
}

#[test]
fn shifting_moves_each_tagged_quantity_one_sample_earlier() {
    let nlp = toy_problem(full_spec());
    let x: Vec<f64> = (0..nlp.n_vars()).map(|i| i as f64).collect();
    let xs = nlp.shift_vars(&x);
    let Src::Var(a1) = nlp.layout().xc_node(1)[0] else {
        panic!()
    };
    let Src::Var(a2) = nlp.layout().xc_node(2)[0] else {
        panic!()
    };
    let Src::Var(a4) = nlp.layout().xc_node(4)[0] else {
        panic!()
    };
    assert_eq!(xs[a1], x[a2]);
    assert_eq!(xs[a4], x[a4], "the last node keeps its value");
    let Src::Var(p0) = nlp.layout().params()[0] else {
        panic!()
    };
    assert_eq!(xs[p0], x[p0], "parameters do not shift");
}

fn random_point(nlp: &CollocationNlp, seed: u64) -> (Vec<f64>, Vec<f64>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let x0 = nlp.initial_point();
    let x: Vec<f64> = x0.iter().map(|v| v + rng.random_range(-0.5..0.5)).collect();
    let lambda: Vec<f64> = (0..nlp.n_rows())
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    (x, lambda)
}

use lbmpc::nlp::{
    check_derivatives, ipopt_derivative_test, FdSettings, IpoptDerivativeTest, IpoptOptions, Nlp,
};

#[test]
fn whole_nlp_derivatives_match_finite_differences() {
    for (seed, spec) in [
        (1, full_spec()),
        (
            4,
            OcpSpec {
                elements_per_sample: 2,
                ..full_spec()
            },
        ),
        (
            2,
            OcpSpec {
                initial_state: Freedom::Fixed,
                parameters: Freedom::Fixed,
                process_noise: false,
                degree: 4,
                ..full_spec()
            },
        ),
        (5, merged_spec()),
    ] {
        let mut nlp = toy_problem(spec);
        let (x, lambda) = random_point(&nlp, seed);
        for obj_factor in [1.0, 0.0, 2.5] {
            let r = check_derivatives(&mut nlp, &x, obj_factor, &lambda, &FdSettings::default())
                .expect("check runs");
            assert!(r.ok(1e-6, 1e-4), "seed {seed}, σ {obj_factor}:\n{r}");
            assert!(r.jacobian.compared > 0 && r.hessian.compared > 0);
        }
    }
}

#[test]
fn ipopt_derivative_checker_finds_no_errors() {
    let mut nlp = toy_problem(full_spec());
    let (x, _) = random_point(&nlp, 3);
    let report = ipopt_derivative_test(
        &mut nlp,
        &x,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .expect("derivative test runs");
    assert_eq!(report.errors, 0, "{:#?}", report.flagged);
}

#[test]
fn toy_problem_solves_and_satisfies_its_dynamics() {
    let mut nlp = toy_problem(full_spec());
    let sol = lbmpc::nlp::solve(
        &mut nlp,
        &IpoptOptions::new().tol(1e-9),
        &Default::default(),
        Default::default(),
    )
    .expect("solve runs");
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let max_viol = sol
        .g
        .iter()
        .zip(nlp.bounds().g_lower.iter().zip(&nlp.bounds().g_upper))
        .map(|(g, (lo, hi))| (lo - g).max(g - hi).max(0.0))
        .fold(0.0, f64::max);
    assert!(max_viol < 1e-7, "constraint violation {max_viol}");
}
