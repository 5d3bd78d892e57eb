//! The sparse LDLᵀ on its own (`lbmpc::nlp::ldl::SparseLdl`): inertia against dense
//! eigenvalues on indefinite KKT matrices, residuals after refinement, duplicate and
//! explicit-zero triplets, singular and non-finite matrices, bad patterns.

use lbmpc::nlp::ldl::{AnalyseError, FactorError, Inertia, Kernel, LdlSettings, SparseLdl};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A symmetric matrix as triplets (either triangle, duplicates summed).
#[derive(Clone, Debug)]
struct Triplets {
    n: usize,
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    fn new(n: usize) -> Self {
        Self {
            n,
            rows: Vec::new(),
            cols: Vec::new(),
            vals: Vec::new(),
        }
    }

    fn push(&mut self, i: usize, j: usize, v: f64) {
        self.rows.push(i);
        self.cols.push(j);
        self.vals.push(v);
    }

    fn dense(&self) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(self.n, self.n);
        for ((&i, &j), &v) in self.rows.iter().zip(&self.cols).zip(&self.vals) {
            a[(i, j)] += v;
            if i != j {
                a[(j, i)] += v;
            }
        }
        a
    }

    fn analyse(&self, kernel: Kernel) -> SparseLdl {
        let settings = LdlSettings {
            kernel,
            ..LdlSettings::default()
        };
        SparseLdl::analyse(self.n, &self.rows, &self.cols, settings).expect("analyse")
    }
}

/// Inertia from dense eigenvalues, and the smallest |eigenvalue|, after a symmetric
/// diagonal scaling (a congruence: same inertia) that brings the diagonal to ±1 where it is
/// not zero, so that entries from 1e-4 to 1e14 do not hide small eigenvalues' signs.
fn scaled_inertia(a: &DMatrix<f64>) -> (Inertia, f64) {
    let d: Vec<f64> = (0..a.nrows())
        .map(|i| match a[(i, i)].abs() {
            0.0 => 1.0,
            v => 1.0 / v.sqrt(),
        })
        .collect();
    let scaled = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| d[i] * a[(i, j)] * d[j]);
    let e = SymmetricEigen::new(scaled).eigenvalues;
    let tol = 1e-12 * e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let inertia = Inertia {
        positive: e.iter().filter(|&&x| x > tol).count(),
        negative: e.iter().filter(|&&x| x < -tol).count(),
    };
    (inertia, e.iter().fold(f64::INFINITY, |m, x| m.min(x.abs())))
}

/// Inertia of the KKT matrix [H Jᵀ; J 0] (primal block first, `n` rows) by Haynsworth's
/// additivity: In(K) = In(H) + In(−J H⁻¹ Jᵀ), each part scaled; and the smallest scaled
/// |eigenvalue| of the two parts.
fn kkt_inertia(a: &DMatrix<f64>, n: usize) -> (Inertia, f64) {
    let m = a.nrows() - n;
    let h = a.view((0, 0), (n, n)).into_owned();
    let j = a.view((n, 0), (m, n)).into_owned();
    let (ih, eh) = scaled_inertia(&h);
    let hinv_jt = h.lu().solve(&j.transpose()).expect("H regular");
    let schur = -(&j * hinv_jt);
    let (is, es) = scaled_inertia(&schur);
    (
        Inertia {
            positive: ih.positive + is.positive,
            negative: ih.negative + is.negative,
        },
        eh.min(es),
    )
}

/// Componentwise backward error of x for A x = b, computed densely.
fn backward_error(a: &DMatrix<f64>, x: &[f64], b: &[f64]) -> f64 {
    let x = DVector::from_column_slice(x);
    let b = DVector::from_column_slice(b);
    let r = &b - a * &x;
    let t = a.abs() * x.abs() + b.abs();
    r.iter()
        .zip(t.iter())
        .filter(|(_, &t)| t > 0.0)
        .fold(0.0, |m, (r, t)| m.max(r.abs() / t))
}

/// A KKT matrix [H Jᵀ; J 0] like Ipopt's: n primal (H sparse, diagonal with barrier terms
/// from 1e-4 to `sigma_max`, the first `negative_curvature` of them −1), m ≤ n constraints
/// with a zero diagonal block, listed in either triangle at random, plus explicit zeros on
/// the constraint diagonal. Constraint r couples its own variable r (barrier term at most
/// 1e2, so that the matrix stays far from singular at the regularisation's scale) and two
/// random others.
fn kkt(n: usize, m: usize, sigma_max: f64, negative_curvature: usize, seed: u64) -> Triplets {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Triplets::new(n + m);
    let push = |t: &mut Triplets, i: usize, j: usize, v: f64, rng: &mut ChaCha8Rng| {
        if rng.random_bool(0.5) {
            t.push(i, j, v)
        } else {
            t.push(j, i, v)
        }
    };
    assert!(m <= n);
    for i in 0..n {
        let top = if i < m { 2.0 } else { sigma_max.log10() };
        let log_sigma = rng.random_range(-4.0..top);
        let h = if i < negative_curvature {
            -1.0
        } else {
            10f64.powf(log_sigma) + 1.0
        };
        t.push(i, i, h);
        if i + 1 < n && rng.random_bool(0.5) {
            push(&mut t, i + 1, i, rng.random_range(-0.5..0.5), &mut rng);
        }
    }
    for r in 0..m {
        // Each constraint couples its own primal variable and two random others.
        let row = n + r;
        push(&mut t, row, r, 1.0 + rng.random_range(0.0..1.0), &mut rng);
        for _ in 0..2 {
            let j = rng.random_range(0..n);
            push(&mut t, row, j, rng.random_range(-2.0..2.0), &mut rng);
        }
        t.push(row, row, 0.0);
    }
    t
}

#[test]
fn inertia_equals_the_dense_eigenvalues_on_kkt_matrices() {
    let mut checked = 0;
    for (seed, (n, m, sigma_max, neg)) in [
        (12, 5, 1e2, 0),
        (12, 5, 1e14, 0),
        (30, 12, 1e8, 3),
        (40, 25, 1e14, 2),
        (60, 20, 1e10, 10),
    ]
    .into_iter()
    .enumerate()
    {
        let t = kkt(n, m, sigma_max, neg, seed as u64);
        let (expected, min_eig) = kkt_inertia(&t.dense(), n);
        assert!(
            min_eig > 1e-6,
            "seed {seed}: test matrix too close to singular"
        );
        for kernel in [Kernel::Simplicial, Kernel::Supernodal] {
            let mut ldl = t.analyse(kernel);
            assert_eq!(ldl.is_supernodal(), kernel == Kernel::Supernodal);
            let f = ldl.factorize(&t.vals).expect("regular");
            assert_eq!(f.inertia, expected, "seed {seed}, {kernel:?}");
            assert_eq!(f.inertia.positive + f.inertia.negative, n + m);
            checked += 1;
        }
    }
    assert_eq!(checked, 10);
}

#[test]
fn a_zero_diagonal_first_in_order_is_regularised_with_the_right_inertia() {
    // [[0, 1], [1, 0]] (eigenvalues ±1) and [[0, 2], [2, -3]] (one of each sign): no
    // ordering avoids a zero pivot, so the pair needs the ±δ regularisation.
    for (vals, expected) in [
        ([0.0, 1.0, 0.0], (1, 1)),
        ([0.0, 2.0, -3.0], (1, 1)),
        ([-1.0, 0.0, -1.0], (0, 2)),
    ] {
        let mut t = Triplets::new(2);
        t.push(0, 0, vals[0]);
        t.push(1, 0, vals[1]);
        t.push(1, 1, vals[2]);
        let mut ldl = t.analyse(Kernel::Auto);
        let f = ldl.factorize(&t.vals).expect("regular");
        assert_eq!(
            (f.inertia.positive, f.inertia.negative),
            expected,
            "{vals:?}"
        );
        let mut x = vec![1.0, 2.0];
        ldl.solve_in_place(&mut x).expect("solve");
        let be = backward_error(&t.dense(), &x, &[1.0, 2.0]);
        assert!(be < 1e-15, "{vals:?}: backward error {be:e}");
    }
}

#[test]
fn refinement_brings_the_residual_to_rounding_level() {
    let t = kkt(80, 40, 1e14, 4, 7);
    let a = t.dense();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let b: Vec<f64> = (0..t.n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut unrefined = t.analyse(Kernel::Auto);
    unrefined.settings_mut().max_refinement_steps = 0;
    let f = unrefined.factorize(&t.vals).expect("regular");
    assert!(
        f.regularized_pivots > 0,
        "the test wants regularised pivots: {f:?}"
    );
    let mut x0 = b.clone();
    let s0 = unrefined.solve_in_place(&mut x0).expect("solve");
    assert_eq!(s0.refinement_steps, 0);
    let be0 = backward_error(&a, &x0, &b);

    let mut refined = t.analyse(Kernel::Auto);
    refined.factorize(&t.vals).expect("regular");

    let mut x = b.clone();
    let s = refined.solve_in_place(&mut x).expect("solve");
    let be = backward_error(&a, &x, &b);
    // The reported backward error is the true one, and refinement reached rounding level
    // from a visibly worse start.
    assert!(be < 1e-14, "after refinement {be:e} ({s:?})");
    assert!(
        (s.backward_error - be).abs() <= 1e-15 + 0.1 * be,
        "{s:?} vs {be:e}"
    );
    assert!(s.refinement_steps >= 1, "{s:?}");
    assert!(be0 > 10.0 * be, "unrefined {be0:e}, refined {be:e}");
    // And the solution is the dense one.
    let xd = a
        .lu()
        .solve(&DVector::from_column_slice(&b))
        .expect("regular");
    let err = x
        .iter()
        .zip(xd.iter())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / (1.0 + y.abs())));
    assert!(err < 1e-8, "relative error {err:e}");
}

#[test]
fn duplicates_explicit_zeros_and_either_triangle_give_the_same_factors() {
    let clean = kkt(25, 10, 1e6, 2, 3);
    // Every entry split in two triplets (one in the other triangle), an explicit zero
    // beside each, and a duplicated zero diagonal.
    let mut messy = Triplets::new(clean.n);
    for ((&i, &j), &v) in clean.rows.iter().zip(&clean.cols).zip(&clean.vals) {
        messy.push(i, j, 0.25 * v);
        messy.push(j, i, 0.75 * v);
        messy.push(i, j, 0.0);
    }
    messy.push(clean.n - 1, clean.n - 1, 0.0);
    assert_eq!(clean.dense(), messy.dense());
    let b: Vec<f64> = (0..clean.n).map(|i| (i as f64).sin()).collect();
    let solve = |t: &Triplets| {
        let mut ldl = t.analyse(Kernel::Auto);
        let f = ldl.factorize(&t.vals).expect("regular");
        let mut x = b.clone();
        ldl.solve_in_place(&mut x).expect("solve");
        (f.inertia, x)
    };
    let (i1, x1) = solve(&clean);
    let (i2, x2) = solve(&messy);
    assert_eq!(i1, i2);
    assert_eq!(i1, kkt_inertia(&clean.dense(), 25).0);
    for (a, b) in x1.iter().zip(&x2) {
        assert!((a - b).abs() <= 1e-10 * (1.0 + a.abs()), "{a} vs {b}");
    }
}

#[test]
fn refactorising_new_values_in_the_same_pattern_uses_the_new_values() {
    let t = kkt(20, 8, 1e4, 0, 5);
    let mut ldl = t.analyse(Kernel::Auto);
    ldl.factorize(&t.vals).expect("regular");
    // Flip the curvature of three primal variables: the inertia must follow.
    let mut flipped = t.clone();
    for (k, v) in flipped.vals.iter_mut().enumerate() {
        if t.rows[k] == t.cols[k] && t.rows[k] < 3 {
            *v = -*v - 1e3;
        }
    }
    let f = ldl.factorize(&flipped.vals).expect("regular");
    assert_eq!(f.inertia, kkt_inertia(&flipped.dense(), 20).0);
    let mut x = vec![1.0; t.n];
    ldl.solve_in_place(&mut x).expect("solve");
    assert!(backward_error(&flipped.dense(), &x, &vec![1.0; t.n]) < 1e-14);
}

#[test]
fn singular_matrices_are_reported_singular() {
    // Dependent constraints: two identical rows of J.
    let mut dep = Triplets::new(5);
    for i in 0..3 {
        dep.push(i, i, 2.0);
    }
    for row in [3, 4] {
        dep.push(row, 0, 1.0);
        dep.push(row, 1, -1.0);
        dep.push(row, row, 0.0);
    }
    // An empty row and column (a constraint that depends on nothing).
    let mut empty = Triplets::new(4);
    empty.push(0, 0, 1.0);
    empty.push(1, 1, 3.0);
    empty.push(2, 1, 1.0);
    empty.push(3, 3, 0.0);
    // A rank-one Hessian block without constraints.
    let mut rank_one = Triplets::new(3);
    for i in 0..3 {
        for j in 0..=i {
            rank_one.push(i, j, 1.0);
        }
    }
    for (name, t) in [("dependent", dep), ("empty", empty), ("rank-one", rank_one)] {
        assert!(scaled_inertia(&t.dense()).1 < 1e-12, "{name} is singular");
        for kernel in [Kernel::Simplicial, Kernel::Supernodal] {
            let mut ldl = t.analyse(kernel);
            match ldl.factorize(&t.vals) {
                Err(FactorError::Singular {
                    ratio,
                    backward_error,
                }) => assert!(
                    !(ratio <= 0.5 && backward_error <= 1e-10),
                    "{name}: ratio {ratio}, backward error {backward_error}"
                ),
                other => panic!("{name}, {kernel:?}: {other:?}"),
            }
            assert!(ldl.factorization().is_none());
            let mut x = vec![1.0; t.n];
            assert_eq!(
                ldl.solve_in_place(&mut x),
                Err(FactorError::NotFactorized),
                "{name}"
            );
        }
    }
}

#[test]
fn an_eigenvalue_far_below_the_entries_survives_thanks_to_equilibration() {
    // [[1e14, 1], [1, 0]]: regular, with eigenvalue −1e-14. Unscaled, whichever pivot
    // came first the factors could not represent it (the zero pivot would become +δ and
    // then 1e14 − 1/δ > 0: both positive); the symmetric equilibration brings the pair to
    // O(1) entries first, so the factors are exact and the inertia right.
    let mut t = Triplets::new(2);
    t.push(0, 0, 1e14);
    t.push(1, 0, 1.0);
    t.push(1, 1, 0.0);
    assert!(t.dense().determinant() < 0.0, "one eigenvalue of each sign");
    let mut ldl = t.analyse(Kernel::Auto);
    let f = ldl.factorize(&t.vals).expect("regular");
    assert_eq!(
        f.inertia,
        Inertia {
            positive: 1,
            negative: 1
        }
    );
    let mut x = vec![1.0, 1.0];
    let s = ldl.solve_in_place(&mut x).expect("solve");
    // x = (1, 1 − 1e14).
    assert!(s.backward_error < 1e-15, "{s:?}");
    assert!((x[0] - 1.0).abs() < 1e-15, "{x:?}");
    assert!((x[1] - (1.0 - 1e14)).abs() < 1e-15 * 1e14, "{x:?}");
}

#[test]
fn non_finite_values_and_wrong_lengths_are_errors() {
    let t = kkt(6, 2, 1e2, 0, 1);
    let mut ldl = t.analyse(Kernel::Auto);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut v = t.vals.clone();
        v[3] = bad;
        match ldl.factorize(&v) {
            Err(FactorError::NonFinite { entry: 3, value }) => {
                assert!(value.is_nan() == bad.is_nan())
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert!(matches!(
        ldl.factorize(&t.vals[1..]),
        Err(FactorError::Length { what: "values", .. })
    ));
    let mut x = vec![0.0; t.n];
    assert_eq!(ldl.solve_in_place(&mut x), Err(FactorError::NotFactorized));
    ldl.factorize(&t.vals).expect("regular");
    let mut short = vec![0.0; t.n - 1];
    assert!(matches!(
        ldl.solve_in_place(&mut short),
        Err(FactorError::Length { what: "rhs", .. })
    ));
    ldl.solve_in_place(&mut x).expect("zero rhs");
    assert!(x.iter().all(|&v| v == 0.0));
}

#[test]
fn bad_patterns_are_refused_by_the_analysis() {
    let s = LdlSettings::default();
    assert_eq!(
        SparseLdl::analyse(0, &[], &[], s).unwrap_err(),
        AnalyseError::Empty
    );
    assert_eq!(
        SparseLdl::analyse(3, &[0, 1], &[0], s).unwrap_err(),
        AnalyseError::LengthMismatch { rows: 2, cols: 1 }
    );
    assert_eq!(
        SparseLdl::analyse(3, &[0, 3], &[0, 1], s).unwrap_err(),
        AnalyseError::OutOfRange {
            entry: 1,
            row: 3,
            col: 1,
            n: 3
        }
    );
    // No entries at all: the zero matrix, analysable and singular.
    let mut ldl = SparseLdl::analyse(2, &[], &[], s).expect("empty pattern");
    assert!(matches!(
        ldl.factorize(&[]),
        Err(FactorError::Singular { .. })
    ));
}
