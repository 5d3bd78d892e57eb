//! Finite-difference checks of a `SmoothMap`'s declared derivatives (for tests only).
//!
//! The Jacobian is compared against central differences of `eval`; the contracted Hessian
//! against central differences of the analytic λᵀ∂y/∂z, so both are tested against the
//! layer below them. Any nonzero outside the declared pattern counts as an error.

use super::SmoothMap;

/// Worst discrepancy found in one derivative block.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BlockError {
    /// Largest |analytic − FD|.
    pub max_abs: f64,
    /// Largest |analytic − FD| / max(1, |FD|).
    pub max_rel: f64,
    /// (row, col) of the largest relative error.
    pub at: (usize, usize),
    /// FD entries larger than the tolerance floor that lie outside the declared pattern.
    pub outside_pattern: usize,
    /// Declared pattern entries that appear twice.
    pub duplicates: usize,
}

impl BlockError {
    fn record(&mut self, row: usize, col: usize, analytic: f64, fd: f64) {
        let abs = (analytic - fd).abs();
        let rel = abs / fd.abs().max(1.0);
        // NaN counts as the worst error.
        if abs > self.max_abs || abs.is_nan() {
            self.max_abs = abs;
        }
        if rel > self.max_rel || rel.is_nan() {
            self.max_rel = rel;
            self.at = (row, col);
        }
    }

    /// True when the relative error is below `tol`, with no entry outside the pattern.
    pub fn ok(&self, tol: f64) -> bool {
        self.max_rel < tol && self.outside_pattern == 0 && self.duplicates == 0
    }
}

/// Result of `check_smooth_map`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MapCheck {
    /// Jacobian ∂y/∂z against FD of `eval`.
    pub jacobian: BlockError,
    /// Hessian Σ λ_o ∇²y_o (lower triangle) against FD of the analytic Jacobian.
    pub hessian: BlockError,
}

/// Checks `map` at (z, c) with multipliers `lambda`, using central differences with a
/// step scaled to each |z_i|.
pub fn check_smooth_map(map: &dyn SmoothMap, z: &[f64], c: &[f64], lambda: &[f64]) -> MapCheck {
    let (n_in, n_out) = (map.n_in(), map.n_out());
    assert_eq!(z.len(), n_in, "z has the wrong length");
    assert_eq!(c.len(), map.n_data(), "c has the wrong length");
    assert_eq!(lambda.len(), n_out, "lambda has the wrong length");

    let jp = map.jacobian_pattern();
    let hp = map.hessian_pattern();
    let mut out = MapCheck::default();

    // Dense analytic Jacobian at z.
    let dense_jac = |zz: &[f64]| -> Vec<f64> {
        let mut vals = vec![0.0; jp.len()];
        map.jacobian(zz, c, &mut vals);
        let mut dense = vec![0.0; n_out * n_in];
        for (&(o, i), v) in jp.iter().zip(&vals) {
            dense[o * n_in + i] += v;
        }
        dense
    };
    let mut declared_j = vec![false; n_out * n_in];
    for &(o, i) in &jp {
        assert!(
            o < n_out && i < n_in,
            "Jacobian pattern entry ({o},{i}) out of range"
        );
        if declared_j[o * n_in + i] {
            out.jacobian.duplicates += 1;
        }
        declared_j[o * n_in + i] = true;
    }
    let mut declared_h = vec![false; n_in * n_in];
    for &(r, cc) in &hp {
        assert!(
            r < n_in && cc <= r,
            "Hessian pattern entry ({r},{cc}) not lower triangle"
        );
        if declared_h[r * n_in + cc] {
            out.hessian.duplicates += 1;
        }
        declared_h[r * n_in + cc] = true;
    }

    let jac0 = dense_jac(z);
    let mut hvals = vec![0.0; hp.len()];
    map.hessian(z, c, lambda, &mut hvals);
    let mut hess0 = vec![0.0; n_in * n_in];
    for (&(r, cc), v) in hp.iter().zip(&hvals) {
        hess0[r * n_in + cc] += v;
    }

    let mut zp = z.to_vec();
    let mut yp = vec![0.0; n_out];
    let mut ym = vec![0.0; n_out];
    for i in 0..n_in {
        let h = 1e-6 * z[i].abs().max(1.0);
        zp[i] = z[i] + h;
        map.eval(&zp, c, &mut yp);
        let jp_plus = dense_jac(&zp);
        zp[i] = z[i] - h;
        map.eval(&zp, c, &mut ym);
        let jp_minus = dense_jac(&zp);
        zp[i] = z[i];
        for o in 0..n_out {
            let fd = (yp[o] - ym[o]) / (2.0 * h);
            let k = o * n_in + i;
            out.jacobian.record(o, i, jac0[k], fd);
            if !declared_j[k] && fd.abs() > 1e-7 * (1.0 + yp[o].abs()) {
                out.jacobian.outside_pattern += 1;
            }
        }
        // Column i of the Hessian: d/dz_i of Σ_o λ_o ∂y_o/∂z_r, for rows r ≥ i.
        for r in i..n_in {
            let fd: f64 = lambda
                .iter()
                .enumerate()
                .map(|(o, l)| l * (jp_plus[o * n_in + r] - jp_minus[o * n_in + r]) / (2.0 * h))
                .sum();
            let k = r * n_in + i;
            out.hessian.record(r, i, hess0[k], fd);
            if !declared_h[k] && fd.abs() > 1e-6 {
                out.hessian.outside_pattern += 1;
            }
        }
    }
    out
}
