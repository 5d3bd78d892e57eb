//! The MHE's NLP against finite differences (full size, every form) and Ipopt's own
//! derivative checker (a small window).

mod mhe_support;

use lbmpc::mhe::{MheProblem, MheSettings, TransitionMemory};
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm, ZoneForm};
use lbmpc::nlp::{
    check_derivatives, ipopt_derivative_test, FdSettings, IpoptDerivativeTest, IpoptOptions, Nlp,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An MHE problem loaded with plausible data: disturbances, inputs, measurements, x̄ and
/// p̂ terms with non-zero weights, started from noisy node values and random parameters.
fn loaded_problem(
    model: &LearnedModel,
    intervals: usize,
    seed: u64,
) -> (MheProblem, Vec<f64>, Vec<f64>) {
    loaded_problem_with(model, &MheSettings::default(), intervals, seed)
}

/// As `loaded_problem` with other settings; memory slots (if any) get random transitions
/// and weights.
fn loaded_problem_with(
    model: &LearnedModel,
    settings: &MheSettings,
    intervals: usize,
    seed: u64,
) -> (MheProblem, Vec<f64>, Vec<f64>) {
    let mut p = MheProblem::new(model, settings, intervals).expect("builds");
    let n = model.n_zones();
    let (xs, ys) = (model.states(), model.measured());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut xc = Vec::new();
    let mut xd = Vec::new();
    for l in 0..=intervals {
        let mut d = vec![
            28.0 + rng.random_range(-2.0..2.0),
            rng.random_range(0.0..800.0),
        ];
        d.extend((0..n).map(|_| rng.random_range(0.0..20_000.0)));
        d.extend((0..n).map(|_| rng.random_range(0.0..600.0)));
        p.nlp.set_disturbance(l, &d);
        xc.push(
            xs.continuous()
                .map(|_| rng.random_range(20.0..25.0))
                .collect::<Vec<_>>(),
        );
        let t_sc = rng.random_range(12.0..18.0);
        let mut xdl = vec![t_sc];
        xdl.extend((0..n).map(|_| t_sc + rng.random_range(0.0..8.0)));
        xd.push(xdl);
        let x: Vec<f64> = xc[l].iter().chain(&xd[l]).copied().collect();
        for (j, &q) in p.meas[l].iter().enumerate() {
            let v = x[ys.state_of(j)];
            p.nlp.set_quad_offset(q, -(v + rng.random_range(-0.3..0.3)));
        }
        if l < intervals {
            for src in p.nlp.layout().input(l).to_vec() {
                p.nlp.set_value(src, rng.random_range(12.0..24.0));
            }
        }
    }
    for &q in &p.arrival {
        p.nlp.set_quad_offset(q, -22.0);
    }
    let p0 = model.random_params(seed);
    for (j, (&q, src)) in p
        .param_reg
        .iter()
        .zip(p.nlp.layout().params().to_vec())
        .enumerate()
    {
        p.nlp.set_quad_offset(q, -p0[j] * 1.1);
        p.nlp.set_quad_weight(q, 1.0 + j as f64 * 0.01);
        p.nlp.set_value(src, p0[j]);
    }
    for m in &p.memory {
        let t_mix = rng.random_range(22.0..27.0);
        let t_sc = rng.random_range(12.0..t_mix);
        for (&src, v) in m
            .inputs
            .iter()
            .zip([t_mix, t_sc, rng.random_range(11.0..30.0)])
        {
            p.nlp.set_value(src, v);
        }
        p.nlp.set_value(m.target, rng.random_range(-3.0..1.0));
        p.nlp.set_quad_weight(m.quad, rng.random_range(1.0..20.0));
    }
    p.nlp.set_guess_from_nodes(&xc, &xd);
    for (src, &v) in p.nlp.layout().params().to_vec().iter().zip(&p0) {
        p.nlp.set_value(*src, v);
    }
    let x: Vec<f64> = p
        .nlp
        .initial_point()
        .iter()
        .map(|v| v + rng.random_range(-0.05..0.05))
        .collect();
    let lambda: Vec<f64> = (0..p.nlp.n_rows())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    (p, x, lambda)
}

/// Two zones with one partition: small enough for Ipopt's checker (second order, forward
/// differences), which is slow on hundreds of variables.
fn two_zone_model(form: MapForm, zone: ZoneForm) -> LearnedModel {
    let mut spec = LearnedModelSpec::new(2, vec![(0, 1)], vec![1.0, 1.5], 0.3);
    spec.form = form;
    spec.zone = zone;
    spec.floor_areas_m2 = vec![150.0, 400.0];
    LearnedModel::new(spec).expect("valid")
}

/// Ipopt's derivative checker at x: its error count and what it flagged.
fn ipopt_check(p: &mut MheProblem, x: &[f64]) -> (usize, String) {
    let report = ipopt_derivative_test(
        &mut p.nlp,
        x,
        &IpoptOptions::new(),
        &IpoptDerivativeTest::default(),
    )
    .expect("derivative test runs");
    (report.errors, format!("{:#?}", report.flagged))
}

#[test]
fn full_size_mhe_derivatives_match_finite_differences() {
    for (seed, form, zone) in [
        (1, MapForm::Bounded, ZoneForm::OneNode),
        (2, MapForm::ZoneAware, ZoneForm::OneNode),
        (3, MapForm::Paper, ZoneForm::OneNode),
        (6, MapForm::Bounded, ZoneForm::TwoNode),
    ] {
        let model = mhe_support::office5_model_with(form, zone);
        let (mut p, x, lambda) = loaded_problem(&model, 24, seed);
        assert_eq!(p.intervals, 24);
        assert!(
            p.nlp.n_vars() > 1000,
            "full size: {} variables",
            p.nlp.n_vars()
        );
        for obj_factor in [1.0, 0.3] {
            let r = check_derivatives(&mut p.nlp, &x, obj_factor, &lambda, &FdSettings::default())
                .expect("check runs");
            assert!(r.ok(1e-6, 1e-4), "{form:?} {zone}, σ {obj_factor}:\n{r}");
            assert!(r.jacobian.compared > 0 && r.hessian.compared > 0);
        }
    }
}

#[test]
fn ipopt_derivative_checker_accepts_a_small_window() {
    // Ipopt's checker is slow on hundreds of variables (second order, forward
    // differences): two zones with one partition, M = 3.
    for (seed, form, zone) in [
        (4, MapForm::Bounded, ZoneForm::OneNode),
        (5, MapForm::Paper, ZoneForm::OneNode),
        (7, MapForm::Bounded, ZoneForm::TwoNode),
    ] {
        let model = two_zone_model(form, zone);
        let (mut p, x, _) = loaded_problem(&model, 3, seed);
        let (errors, flagged) = ipopt_check(&mut p, &x);
        assert_eq!(errors, 0, "{form:?} {zone}: {flagged}");
    }
}

#[test]
fn memory_terms_match_finite_differences_and_ipopt_s_checker() {
    // The remembered transitions' terms (MheSettings::memory) on the full-size two-node
    // window, and Ipopt's checker on a small one.
    let settings = MheSettings {
        memory: TransitionMemory::with_weight(12.5),
        ..MheSettings::default()
    };
    let model = mhe_support::office5_model_with(MapForm::Bounded, ZoneForm::TwoNode);
    let (mut p, x, lambda) = loaded_problem_with(&model, &settings, 24, 8);
    assert_eq!(p.memory.len(), 38);
    let r = check_derivatives(&mut p.nlp, &x, 1.0, &lambda, &FdSettings::default())
        .expect("check runs");
    assert!(r.ok(1e-6, 1e-4), "memory, full size:\n{r}");

    let small = two_zone_model(MapForm::Bounded, ZoneForm::TwoNode);
    let settings = MheSettings {
        memory: TransitionMemory {
            per_bin: 1,
            bin_k: 5.0,
            ..TransitionMemory::with_weight(12.5)
        },
        ..MheSettings::default()
    };
    let (mut p, x, _) = loaded_problem_with(&small, &settings, 3, 9);
    assert_eq!(p.memory.len(), 4);
    let (errors, flagged) = ipopt_check(&mut p, &x);
    assert_eq!(errors, 0, "memory: {flagged}");
}

#[test]
fn pseudo_huber_measurement_terms_match_finite_differences() {
    // δ = 0.15 K: the ±0.3 K offsets and the perturbed start put residuals on both sides.
    let model = mhe_support::office5_model(MapForm::Bounded);
    let (mut p, x, lambda) = loaded_problem(&model, 6, 11);
    for terms in &p.meas {
        for &q in terms {
            p.nlp.set_quad_huber(q, Some(0.15));
        }
    }
    let beyond = p
        .meas
        .iter()
        .flatten()
        .filter(|&&q| p.nlp.quad_residual_at(q, &x).abs() > 0.15)
        .count();
    assert!(beyond > 5, "{beyond} residuals beyond δ");
    for obj_factor in [1.0, 0.3] {
        let r = check_derivatives(&mut p.nlp, &x, obj_factor, &lambda, &FdSettings::default())
            .expect("check runs");
        assert!(r.ok(1e-6, 1e-4), "σ {obj_factor}:\n{r}");
    }
    // The loss itself: ρ ≈ r² near zero, slope 2δ far out, derivatives by differences.
    use lbmpc::transcription::pseudo_huber;
    let d = 0.7;
    assert!((pseudo_huber(1e-3, d).0 - 1e-6).abs() < 1e-12);
    assert!((pseudo_huber(1e3, d).1 - 2.0 * d).abs() < 1e-3);
    for r in [-3.0, -0.5, 0.0, 0.2, 1.4, 6.0] {
        let h = 1e-6;
        let (f, g, hh) = pseudo_huber(r, d);
        let fd_g = (pseudo_huber(r + h, d).0 - pseudo_huber(r - h, d).0) / (2.0 * h);
        let fd_h = (pseudo_huber(r + h, d).1 - pseudo_huber(r - h, d).1) / (2.0 * h);
        assert!((g - fd_g).abs() < 1e-6 * (1.0 + g.abs()), "ρ' at {r}");
        assert!((hh - fd_h).abs() < 1e-6 * (1.0 + hh.abs()), "ρ'' at {r}");
        assert!(f >= 0.0);
    }
}
