//! Finite-difference checks of a `SmoothMap`'s declared derivatives (for tests only).
//!
//! The Jacobian is compared against central differences of `eval`; the contracted Hessian
//! against central differences of the analytic λᵀ∂y/∂z, so both are tested against the
//! layer below them. Any nonzero outside the declared pattern counts as an error.

use super::SmoothMap;

/// Worst discrepancy found in one derivative block.
///
/// Errors are relative to the size of the derivatives: an entry's error is divided by
/// max(|FD|, 1e-3·M, 1e-300), where M is the largest |FD| entry of its output row (Jacobian)
/// or of the whole block (Hessian), so maps with tiny outputs (K/s) are checked as strictly
/// as maps with O(1) outputs, and FD noise on entries that are structurally zero is not
/// mistaken for an error.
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
    fn record(&mut self, row: usize, col: usize, analytic: f64, fd: f64, scale: f64) {
        let abs = (analytic - fd).abs();
        let rel = abs / fd.abs().max(1e-3 * scale).max(1e-300);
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

    // Dense FD Jacobian (of eval) and FD Hessian (of the analytic λᵀJ), column by column:
    // central differences with one Richardson step, (4·D(h/2) − D(h))/3, so neither the
    // O(h²) truncation on steep maps (the plant's β = 20 saturation) nor the rounding of
    // small steps on large outputs hides an error.
    let mut fd_jac = vec![0.0; n_out * n_in];
    let mut fd_hess = vec![0.0; n_in * n_in];
    let mut zp = z.to_vec();
    let mut yp = vec![0.0; n_out];
    let mut ym = vec![0.0; n_out];
    let mut central = |i: usize, h: f64, dy: &mut [f64], dl: &mut [f64]| {
        zp[i] = z[i] + h;
        map.eval(&zp, c, &mut yp);
        let jac_plus = dense_jac(&zp);
        zp[i] = z[i] - h;
        map.eval(&zp, c, &mut ym);
        let jac_minus = dense_jac(&zp);
        zp[i] = z[i];
        for o in 0..n_out {
            dy[o] = (yp[o] - ym[o]) / (2.0 * h);
        }
        // d/dz_i of Σ_o λ_o ∂y_o/∂z_r, for every r.
        for (r, v) in dl.iter_mut().enumerate() {
            *v = lambda
                .iter()
                .enumerate()
                .map(|(o, l)| l * (jac_plus[o * n_in + r] - jac_minus[o * n_in + r]))
                .sum::<f64>()
                / (2.0 * h);
        }
    };
    let (mut dy1, mut dy2) = (vec![0.0; n_out], vec![0.0; n_out]);
    let (mut dl1, mut dl2) = (vec![0.0; n_in], vec![0.0; n_in]);
    for i in 0..n_in {
        let h = 1e-4 * z[i].abs().max(1.0);
        central(i, h, &mut dy1, &mut dl1);
        central(i, 0.5 * h, &mut dy2, &mut dl2);
        for o in 0..n_out {
            fd_jac[o * n_in + i] = (4.0 * dy2[o] - dy1[o]) / 3.0;
        }
        for r in i..n_in {
            fd_hess[r * n_in + i] = (4.0 * dl2[r] - dl1[r]) / 3.0;
        }
    }
    for o in 0..n_out {
        let row = &fd_jac[o * n_in..(o + 1) * n_in];
        let scale = row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for i in 0..n_in {
            let k = o * n_in + i;
            out.jacobian.record(o, i, jac0[k], fd_jac[k], scale);
            if !declared_j[k] && fd_jac[k].abs() > 1e-6 * scale.max(1e-300) {
                out.jacobian.outside_pattern += 1;
            }
        }
    }
    let scale = fd_hess.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for r in 0..n_in {
        for i in 0..=r {
            let k = r * n_in + i;
            out.hessian.record(r, i, hess0[k], fd_hess[k], scale);
            if !declared_h[k] && fd_hess[k].abs() > 1e-5 * scale.max(1e-300) {
                out.hessian.outside_pattern += 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y0 = s·a·b, y1 = s·exp(a) with a tiny scale s (like a right-hand side in K/s), and
    /// optional errors planted in one Jacobian and one Hessian entry.
    struct Tiny {
        jac_error: f64,
        hess_error: f64,
    }
    const S: f64 = 1e-6;
    impl SmoothMap for Tiny {
        fn n_in(&self) -> usize {
            2
        }
        fn n_out(&self) -> usize {
            2
        }
        fn n_data(&self) -> usize {
            0
        }
        fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (0, 1), (1, 0)]
        }
        fn hessian_pattern(&self) -> Vec<(usize, usize)> {
            vec![(1, 0), (0, 0)]
        }
        fn eval(&self, z: &[f64], _: &[f64], y: &mut [f64]) {
            y[0] = S * z[0] * z[1];
            y[1] = S * z[0].exp();
        }
        fn jacobian(&self, z: &[f64], _: &[f64], v: &mut [f64]) {
            v[0] = S * z[1] * (1.0 + self.jac_error);
            v[1] = S * z[0];
            v[2] = S * z[0].exp();
        }
        fn hessian(&self, z: &[f64], _: &[f64], l: &[f64], v: &mut [f64]) {
            v[0] = l[0] * S * (1.0 + self.hess_error);
            v[1] = l[1] * S * z[0].exp();
        }
    }

    #[test]
    fn exact_derivatives_pass_and_small_errors_on_tiny_maps_are_caught() {
        let (z, l) = ([1.3, 0.7], [2.0, -1.0]);
        let exact = check_smooth_map(
            &Tiny {
                jac_error: 0.0,
                hess_error: 0.0,
            },
            &z,
            &[],
            &l,
        );
        assert!(
            exact.jacobian.ok(1e-6) && exact.hessian.ok(1e-4),
            "{exact:?}"
        );
        let bad_j = check_smooth_map(
            &Tiny {
                jac_error: 1e-4,
                hess_error: 0.0,
            },
            &z,
            &[],
            &l,
        );
        assert!(!bad_j.jacobian.ok(1e-6), "{bad_j:?}");
        assert_eq!(bad_j.jacobian.at, (0, 0));
        let bad_h = check_smooth_map(
            &Tiny {
                jac_error: 0.0,
                hess_error: 1e-2,
            },
            &z,
            &[],
            &l,
        );
        assert!(!bad_h.hessian.ok(1e-4), "{bad_h:?}");
    }
}
