//! Radau IIA collocation coefficients, computed (not typed in) for degrees 1 to 5.
//!
//! On an interval of length h the state is the Lagrange polynomial through τ0 = 0 and the d
//! Radau IIA points τ1..τd (τd = 1). The collocation equations are
//! `Σ_r d[j][r] x_r = h f(x_j, τ_j)` for j = 1..d, and continuity takes x_d as the next
//! interval's start (docs/design.md §6). The points are the roots of P_d(2τ−1) − P_{d−1}(2τ−1)
//! (shifted Legendre polynomials); they give order 2d−1 at the interval ends.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Smallest supported collocation degree (implicit Euler).
pub const MIN_DEGREE: usize = 1;
/// Largest supported collocation degree (order 9 at the interval ends).
pub const MAX_DEGREE: usize = 5;

/// Why the Radau coefficients could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RadauError {
    /// The degree is outside 1..=5.
    #[error("collocation degree {degree} is outside {MIN_DEGREE}..={MAX_DEGREE}")]
    DegreeOutOfRange {
        /// The requested degree.
        degree: usize,
    },
    /// The root search found a different number of interior points than d − 1.
    #[error(
        "Radau root search for degree {degree} found {found} interior points, expected {expected}"
    )]
    RootCount {
        /// The requested degree.
        degree: usize,
        /// Interior roots found.
        found: usize,
        /// Interior roots expected (d − 1).
        expected: usize,
    },
    /// The quadrature weights' Vandermonde system was singular.
    #[error("Radau quadrature system of degree {degree} is singular")]
    SingularQuadrature {
        /// The requested degree.
        degree: usize,
    },
}

/// Radau IIA collocation data on the unit interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Radau {
    /// Collocation degree d (number of collocation points per interval).
    pub degree: usize,
    /// Interpolation points, length d + 1: τ0 = 0, then the Radau IIA points, τd = 1.
    pub tau: Vec<f64>,
    /// `d[j-1][r]` = ℓ_r'(τ_j) for j = 1..=d, r = 0..=d: derivative on the unit interval of
    /// the r-th Lagrange basis polynomial through τ0..τd, at the j-th collocation point.
    pub d: Vec<Vec<f64>>,
    /// Quadrature weights b_j = ∫₀¹ ℓ̃_j(τ) dτ of the Lagrange basis through τ1..τd
    /// (exact for polynomials of degree ≤ 2d − 2), for running costs.
    pub b: Vec<f64>,
}

impl Radau {
    /// Computes the Radau IIA points, differentiation matrix and weights of degree d ∈ 1..=5.
    pub fn new(degree: usize) -> Result<Radau, RadauError> {
        if !(MIN_DEGREE..=MAX_DEGREE).contains(&degree) {
            return Err(RadauError::DegreeOutOfRange { degree });
        }
        let mut tau = Vec::with_capacity(degree + 1);
        tau.push(0.0);
        let interior = interior_roots(degree)?;
        tau.extend(interior.iter().map(|x| 0.5 * (1.0 + x)));
        tau.push(1.0);
        let d = differentiation_rows(&tau);
        let b = quadrature_weights(&tau[1..]).ok_or(RadauError::SingularQuadrature { degree })?;
        Ok(Radau { degree, tau, d, b })
    }

    /// Values of the Lagrange basis through τ0..τd at τ (length d + 1), to read the
    /// interpolated state anywhere inside an interval.
    pub fn basis_at(&self, tau: f64, out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate().take(self.tau.len()) {
            *o = self
                .tau
                .iter()
                .enumerate()
                .filter(|&(m, _)| m != r)
                .map(|(_, &tm)| (tau - tm) / (self.tau[r] - tm))
                .product();
        }
    }
}

/// Legendre polynomial P_m(x) by the three-term recurrence.
fn legendre(m: usize, x: f64) -> f64 {
    let (mut p_prev, mut p) = (1.0, x);
    if m == 0 {
        return 1.0;
    }
    for k in 1..m {
        let kf = k as f64;
        let next = ((2.0 * kf + 1.0) * x * p - kf * p_prev) / (kf + 1.0);
        p_prev = p;
        p = next;
    }
    p
}

/// Q(x) = P_d(x) − P_{d−1}(x) on [−1, 1]; its roots are the Radau IIA points (x = 1 among them).
fn radau_polynomial(degree: usize, x: f64) -> f64 {
    legendre(degree, x) - legendre(degree - 1, x)
}

/// The d − 1 roots of Q inside (−1, 1), ascending: sign changes on a fine grid, then
/// bisection to the last representable bit.
fn interior_roots(degree: usize) -> Result<Vec<f64>, RadauError> {
    const GRID: usize = 4096;
    let q = |x: f64| radau_polynomial(degree, x);
    let mut roots = Vec::with_capacity(degree);
    // The grid stops one cell short of x = 1, which is a root by construction.
    let xs: Vec<f64> = (0..GRID)
        .map(|m| -1.0 + 2.0 * m as f64 / GRID as f64)
        .collect();
    for w in xs.windows(2) {
        let (mut lo, mut hi) = (w[0], w[1]);
        let (mut q_lo, q_hi) = (q(lo), q(hi));
        if q_lo == 0.0 {
            roots.push(lo);
            continue;
        }
        if q_lo.signum() == q_hi.signum() || q_hi == 0.0 {
            continue;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let q_mid = q(mid);
            if q_mid == 0.0 {
                lo = mid;
                hi = mid;
                break;
            }
            if q_mid.signum() == q_lo.signum() {
                lo = mid;
                q_lo = q_mid;
            } else {
                hi = mid;
            }
        }
        roots.push(0.5 * (lo + hi));
    }
    if roots.len() != degree - 1 {
        return Err(RadauError::RootCount {
            degree,
            found: roots.len(),
            expected: degree - 1,
        });
    }
    Ok(roots)
}

/// Rows j = 1..=d of the differentiation matrix ℓ_r'(τ_j), by barycentric weights
/// w_r = 1/Π_{m≠r}(τ_r − τ_m): ℓ_r'(τ_j) = (w_r/w_j)/(τ_j − τ_r) for r ≠ j, and
/// ℓ_j'(τ_j) = Σ_{m≠j} 1/(τ_j − τ_m).
fn differentiation_rows(tau: &[f64]) -> Vec<Vec<f64>> {
    let n = tau.len();
    let w: Vec<f64> = (0..n)
        .map(|r| {
            1.0 / (0..n)
                .filter(|&m| m != r)
                .map(|m| tau[r] - tau[m])
                .product::<f64>()
        })
        .collect();
    (1..n)
        .map(|j| {
            (0..n)
                .map(|r| {
                    if r == j {
                        (0..n)
                            .filter(|&m| m != j)
                            .map(|m| 1.0 / (tau[j] - tau[m]))
                            .sum()
                    } else {
                        (w[r] / w[j]) / (tau[j] - tau[r])
                    }
                })
                .collect()
        })
        .collect()
}

/// Weights b with Σ_j b_j τ_j^q = 1/(q+1) for q = 0..d−1 (the interpolatory quadrature
/// through the collocation points).
fn quadrature_weights(points: &[f64]) -> Option<Vec<f64>> {
    let d = points.len();
    let v = DMatrix::from_fn(d, d, |q, j| points[j].powi(q as i32));
    let rhs = DVector::from_fn(d, |q, _| 1.0 / (q as f64 + 1.0));
    let sol = v.lu().solve(&rhs)?;
    Some(sol.iter().copied().collect())
}
