//! Radau IIA coefficients: published nodes, polynomial exactness, the stability function,
//! a 300 s zone-like decay and the observed order of convergence.

use lbmpc::collocation::{Radau, RadauError};
use nalgebra::{DMatrix, DVector};

#[test]
fn degree_outside_range_is_an_error() {
    assert_eq!(
        Radau::new(0),
        Err(RadauError::DegreeOutOfRange { degree: 0 })
    );
    assert_eq!(
        Radau::new(6),
        Err(RadauError::DegreeOutOfRange { degree: 6 })
    );
}

#[test]
fn degree4_points_match_published_nodes() {
    let r = Radau::new(4).unwrap();
    let published = [
        0.0,
        0.088587959512704,
        0.409466864440735,
        0.787659461760847,
        1.0,
    ];
    assert_eq!(r.tau.len(), 5);
    for (t, p) in r.tau.iter().zip(published) {
        assert!((t - p).abs() < 1e-14, "tau {t} vs published {p}");
    }
}

#[test]
fn low_degree_points_and_weights_match_closed_forms() {
    let r1 = Radau::new(1).unwrap();
    assert_eq!(r1.tau, vec![0.0, 1.0]);
    assert!((r1.b[0] - 1.0).abs() < 1e-15);
    // Implicit Euler: x1 - x0 = h f(x1).
    assert!((r1.d[0][0] + 1.0).abs() < 1e-15 && (r1.d[0][1] - 1.0).abs() < 1e-15);

    let r2 = Radau::new(2).unwrap();
    assert!((r2.tau[1] - 1.0 / 3.0).abs() < 1e-15);
    assert!((r2.b[0] - 0.75).abs() < 1e-14 && (r2.b[1] - 0.25).abs() < 1e-14);

    let r3 = Radau::new(3).unwrap();
    let s6 = 6f64.sqrt();
    assert!((r3.tau[1] - (4.0 - s6) / 10.0).abs() < 1e-15);
    assert!((r3.tau[2] - (4.0 + s6) / 10.0).abs() < 1e-15);
    assert!((r3.b[0] - (16.0 - s6) / 36.0).abs() < 1e-14);
    assert!((r3.b[1] - (16.0 + s6) / 36.0).abs() < 1e-14);
    assert!((r3.b[2] - 1.0 / 9.0).abs() < 1e-14);
}

#[test]
fn differentiation_is_exact_for_polynomials_up_to_degree_d() {
    for deg in 1..=5 {
        let r = Radau::new(deg).unwrap();
        for q in 0..=deg as i32 {
            for j in 1..=deg {
                let lhs: f64 = (0..=deg).map(|m| r.d[j - 1][m] * r.tau[m].powi(q)).sum();
                let exact = if q == 0 {
                    0.0
                } else {
                    q as f64 * r.tau[j].powi(q - 1)
                };
                assert!(
                    (lhs - exact).abs() < 1e-11,
                    "d={deg} q={q} j={j}: {lhs} vs {exact}"
                );
            }
        }
    }
}

#[test]
fn quadrature_is_exact_up_to_degree_2d_minus_2() {
    for deg in 1..=5 {
        let r = Radau::new(deg).unwrap();
        for q in 0..=(2 * deg - 2) as i32 {
            let s: f64 = (0..deg).map(|j| r.b[j] * r.tau[j + 1].powi(q)).sum();
            let exact = 1.0 / (q as f64 + 1.0);
            assert!((s - exact).abs() < 1e-13, "d={deg} q={q}: {s} vs {exact}");
        }
        // And not beyond: Radau with d points is not exact at degree 2d - 1.
        let q = (2 * deg - 1) as i32;
        let s: f64 = (0..deg).map(|j| r.b[j] * r.tau[j + 1].powi(q)).sum();
        assert!((s - 1.0 / (q as f64 + 1.0)).abs() > 1e-6, "d={deg}");
    }
}

#[test]
fn basis_reproduces_the_interpolated_polynomial() {
    let r = Radau::new(4).unwrap();
    let mut l = [0.0; 5];
    for &t in &[0.0, 0.3, 0.77, 1.0] {
        r.basis_at(t, &mut l);
        let p: f64 = (0..5)
            .map(|m| l[m] * (2.0 * r.tau[m].powi(4) - r.tau[m]))
            .sum();
        assert!((p - (2.0 * t.powi(4) - t)).abs() < 1e-13);
    }
}

/// One collocation step of dx/dt = -λx from x0 = 1: solve Σ_r d[j][r] x_r = -λh x_j.
fn decay_step(r: &Radau, lambda_h: f64) -> f64 {
    let n = r.degree;
    let a = DMatrix::from_fn(n, n, |j, m| {
        r.d[j][m + 1] + if j == m { lambda_h } else { 0.0 }
    });
    let rhs = DVector::from_fn(n, |j, _| -r.d[j][0]);
    let x = a.lu().solve(&rhs).unwrap();
    x[n - 1]
}

/// The Radau IIA stability function is the (d−1, d) Padé approximant of e^z.
fn pade(k: usize, j: usize, z: f64) -> f64 {
    let f = |m: usize| (1..=m).map(|v| v as f64).product::<f64>();
    let num: f64 = (0..=k)
        .map(|i| f(k + j - i) * f(k) / (f(k + j) * f(i) * f(k - i)) * z.powi(i as i32))
        .sum();
    let den: f64 = (0..=j)
        .map(|i| f(k + j - i) * f(j) / (f(k + j) * f(i) * f(j - i)) * (-z).powi(i as i32))
        .sum();
    num / den
}

#[test]
fn one_step_equals_the_pade_stability_function() {
    for deg in 1..=5 {
        let r = Radau::new(deg).unwrap();
        for &lh in &[0.1, 1.0, 5.0] {
            let x = decay_step(&r, lh);
            let p = pade(deg - 1, deg, -lh);
            assert!((x - p).abs() < 1e-13, "d={deg} λh={lh}: {x} vs {p}");
        }
    }
}

#[test]
fn zone_like_decay_over_one_sample_matches_exp() {
    let r = Radau::new(4).unwrap();
    let h_s = 300.0;
    // A zone time constant of 2000 s (C ≈ 3.4 MJ/K over ≈ 1.7 kW/K): λh = 0.15.
    let lambda = 1.0 / 2000.0;
    let x = decay_step(&r, lambda * h_s);
    assert!((x - (-lambda * h_s).exp()).abs() < 1e-10, "{x}");
    // With λh = 1 (λ = 1/300 per s) the degree-4 error is the Padé constant ≈ 3e-7.
    let x1 = decay_step(&r, 300.0 / 300.0);
    let err = (x1 - (-1f64).exp()).abs();
    eprintln!(
        "λh = 0.15 error {:.3e}, λh = 1 error {err:.3e}",
        (x - (-lambda * h_s).exp()).abs()
    );
    assert!(err < 1e-6 && err > 1e-8, "{err}");
}

#[test]
fn observed_order_is_2d_minus_1() {
    for deg in 1..=5 {
        let r = Radau::new(deg).unwrap();
        let order = 2.0 * deg as f64 - 1.0;
        // Steps chosen so the fine error stays far above round-off.
        let n_coarse: usize = match deg {
            1 => 64,
            2 => 16,
            3 => 8,
            4 => 2,
            _ => 1,
        };
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let x = (0..n).fold(1.0, |x, _| x * decay_step(&r, h));
            (x - (-1f64).exp()).abs()
        };
        let (e1, e2) = (err(n_coarse), err(2 * n_coarse));
        let observed = (e1 / e2).log2();
        eprintln!("degree {deg}: errors {e1:.3e} -> {e2:.3e}, observed order {observed:.3}");
        assert!(
            (observed - order).abs() < 0.15,
            "d={deg}: observed order {observed}, errors {e1:e} {e2:e}"
        );
    }
}
