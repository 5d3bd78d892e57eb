//! Finite-difference check of any `Nlp`'s derivatives at a given point.
//!
//! The gradient and the constraint Jacobian are compared with central differences of the
//! objective and constraints; the lower triangle of the Lagrangian Hessian
//! σ_f ∇²f + Σ λ_i ∇²g_i with central differences of the *analytic* Lagrangian gradient
//! σ_f ∇f + Jᵀλ, so each layer is tested against the one below it. Work is column by
//! column (O(m + n) memory), so problems of many thousand variables can be checked.
//!
//! Every finite-difference entry above the noise floor that the declared pattern lacks is
//! an error ("missing"), and also counts in the worst absolute and relative errors. The
//! perturbed points may leave the variable bounds; choose `x` away from them if the
//! functions are undefined outside.

use super::structure::{check_finite, check_len, validate_pattern};
use super::{Callback, EvalError, EvalFailure, Matrix, Nlp, SolveError};

/// Settings of [`check_derivatives`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdSettings {
    /// Relative step: h_j = step · max(1, |x_j|). The default ε^(1/3) ≈ 6e-6 balances the
    /// O(h²) truncation and O(ε/h) rounding errors of central differences.
    pub step: f64,
    /// A finite-difference entry outside the pattern is "missing" when its magnitude exceeds
    /// `pattern_tol · max(1, |reference|)`, the reference being g_i(x) for the Jacobian and
    /// the Lagrangian gradient component for the Hessian.
    pub pattern_tol: f64,
    /// How many missing entries each block lists (all are counted).
    pub max_listed: usize,
}

impl Default for FdSettings {
    fn default() -> Self {
        Self {
            step: f64::EPSILON.cbrt(),
            pattern_tol: 1e-7,
            max_listed: 20,
        }
    }
}

/// Worst discrepancies between one analytic derivative block and its finite differences.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BlockErrors {
    /// Largest |analytic − FD|.
    pub max_abs: f64,
    /// (row, col) of `max_abs` (row 0 for the gradient).
    pub max_abs_at: (usize, usize),
    /// Largest |analytic − FD| / max(1, |FD|).
    pub max_rel: f64,
    /// (row, col) of `max_rel`.
    pub max_rel_at: (usize, usize),
    /// The first FD nonzeros outside the declared pattern, as (row, col).
    pub missing: Vec<(usize, usize)>,
    /// Number of FD nonzeros outside the declared pattern.
    pub missing_count: usize,
    /// Number of entries compared.
    pub compared: usize,
}

impl BlockErrors {
    fn record(&mut self, at: (usize, usize), analytic: f64, fd: f64) {
        self.compared += 1;
        let abs = (analytic - fd).abs();
        let rel = abs / fd.abs().max(1.0);
        // A NaN is the worst error of all.
        if abs > self.max_abs || (abs.is_nan() && !self.max_abs.is_nan()) {
            self.max_abs = abs;
            self.max_abs_at = at;
        }
        if rel > self.max_rel || (rel.is_nan() && !self.max_rel.is_nan()) {
            self.max_rel = rel;
            self.max_rel_at = at;
        }
    }

    fn record_missing(&mut self, at: (usize, usize), max_listed: usize) {
        self.missing_count += 1;
        if self.missing.len() < max_listed {
            self.missing.push(at);
        }
    }

    /// True when the worst relative error is below `tol` and nothing is missing.
    pub fn ok(&self, tol: f64) -> bool {
        self.max_rel < tol && self.missing_count == 0
    }
}

impl std::fmt::Display for BlockErrors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "max abs {:.3e} at {:?}, max rel {:.3e} at {:?}, {} missing from the pattern",
            self.max_abs, self.max_abs_at, self.max_rel, self.max_rel_at, self.missing_count
        )?;
        if !self.missing.is_empty() {
            write!(f, " (first {:?})", self.missing)?;
        }
        Ok(())
    }
}

/// Result of [`check_derivatives`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DerivativeReport {
    /// ∇f against FD of f.
    pub gradient: BlockErrors,
    /// Jacobian of g against FD of g.
    pub jacobian: BlockErrors,
    /// Lower triangle of the Lagrangian Hessian against FD of σ_f ∇f + Jᵀλ.
    pub hessian: BlockErrors,
}

impl DerivativeReport {
    /// True when gradient and Jacobian pass `first_tol` and the Hessian `hessian_tol`.
    pub fn ok(&self, first_tol: f64, hessian_tol: f64) -> bool {
        self.gradient.ok(first_tol) && self.jacobian.ok(first_tol) && self.hessian.ok(hessian_tol)
    }
}

impl std::fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "gradient: {}", self.gradient)?;
        writeln!(f, "jacobian: {}", self.jacobian)?;
        write!(f, "hessian:  {}", self.hessian)
    }
}

fn eval_err(callback: Callback) -> impl Fn(EvalError) -> SolveError {
    move |e| {
        SolveError::Evaluation(EvalFailure {
            callback,
            message: e.message,
            iteration: None,
        })
    }
}

/// Evaluation helpers over one `Nlp` with fixed patterns.
struct Evaluator<'a> {
    nlp: &'a mut dyn Nlp,
    jac: (Vec<usize>, Vec<usize>),
    obj_factor: f64,
    lambda: &'a [f64],
}

impl Evaluator<'_> {
    fn objective(&mut self, x: &[f64]) -> Result<f64, SolveError> {
        self.nlp
            .objective(x, true)
            .map_err(eval_err(Callback::Objective))
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), SolveError> {
        self.nlp
            .constraints(x, true, g)
            .map_err(eval_err(Callback::Constraints))
    }

    fn jacobian(&mut self, x: &[f64], vals: &mut [f64]) -> Result<(), SolveError> {
        self.nlp
            .jacobian_values(x, true, vals)
            .map_err(eval_err(Callback::Jacobian))
    }

    /// σ_f ∇f(x) + J(x)ᵀλ into `out`; `jac_buf` is scratch of the Jacobian's length.
    fn lagrangian_gradient(
        &mut self,
        x: &[f64],
        out: &mut [f64],
        jac_buf: &mut [f64],
    ) -> Result<(), SolveError> {
        self.nlp
            .gradient(x, true, out)
            .map_err(eval_err(Callback::Gradient))?;
        for v in out.iter_mut() {
            *v *= self.obj_factor;
        }
        self.jacobian(x, jac_buf)?;
        for (k, v) in jac_buf.iter().enumerate() {
            out[self.jac.1[k]] += self.lambda[self.jac.0[k]] * v;
        }
        Ok(())
    }
}

/// For each column j, the (row, position in the pattern) pairs of its declared entries.
fn by_column(rows: &[usize], cols: &[usize], n_cols: usize) -> Vec<Vec<(usize, usize)>> {
    let mut out = vec![Vec::new(); n_cols];
    for (k, (&r, &c)) in rows.iter().zip(cols).enumerate() {
        out[c].push((r, k));
    }
    out
}

/// Checks `nlp`'s gradient, Jacobian and Lagrangian Hessian (for `obj_factor` and
/// `lambda`) at `x` against central finite differences.
pub fn check_derivatives(
    nlp: &mut dyn Nlp,
    x: &[f64],
    obj_factor: f64,
    lambda: &[f64],
    settings: &FdSettings,
) -> Result<DerivativeReport, SolveError> {
    let dims = nlp.dims();
    let (n, m) = (dims.n_vars, dims.n_cons);
    check_len("x", n, x.len())?;
    check_len("lambda", m, lambda.len())?;
    check_finite("x", x)?;
    check_finite("lambda", lambda)?;
    let jp = nlp.jacobian_sparsity();
    let hp = nlp.hessian_sparsity();
    validate_pattern(Matrix::Jacobian, &jp, m, n)?;
    validate_pattern(Matrix::Hessian, &hp, n, n)?;
    let jac_cols = by_column(&jp.rows, &jp.cols, n);
    let hess_cols = by_column(&hp.rows, &hp.cols, n);
    let mut ev = Evaluator {
        nlp,
        jac: (jp.rows.clone(), jp.cols.clone()),
        obj_factor,
        lambda,
    };

    let mut report = DerivativeReport::default();
    let mut grad = vec![0.0; n];
    ev.nlp
        .gradient(x, true, &mut grad)
        .map_err(eval_err(Callback::Gradient))?;
    let mut g0 = vec![0.0; m];
    ev.constraints(x, &mut g0)?;
    let mut jac = vec![0.0; jp.nnz()];
    ev.jacobian(x, &mut jac)?;
    let mut hess = vec![0.0; hp.nnz()];
    ev.nlp
        .hessian_values(x, true, obj_factor, lambda, &mut hess)
        .map_err(eval_err(Callback::Hessian))?;
    let mut lag0 = vec![0.0; n];
    let mut jac_buf = vec![0.0; jp.nnz()];
    ev.lagrangian_gradient(x, &mut lag0, &mut jac_buf)?;

    let mut xp = x.to_vec();
    let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
    let (mut lp, mut lm) = (vec![0.0; n], vec![0.0; n]);
    let mut analytic_col = vec![0.0; m.max(n)];
    let mut declared = vec![false; m.max(n)];
    for j in 0..n {
        let h = settings.step * x[j].abs().max(1.0);
        let inv = 1.0 / (2.0 * h);

        xp[j] = x[j] + h;
        let fp = ev.objective(&xp)?;
        ev.constraints(&xp, &mut gp)?;
        ev.lagrangian_gradient(&xp, &mut lp, &mut jac_buf)?;
        xp[j] = x[j] - h;
        let fm = ev.objective(&xp)?;
        ev.constraints(&xp, &mut gm)?;
        ev.lagrangian_gradient(&xp, &mut lm, &mut jac_buf)?;
        xp[j] = x[j];

        report.gradient.record((0, j), grad[j], (fp - fm) * inv);

        for &(r, k) in &jac_cols[j] {
            analytic_col[r] = jac[k];
            declared[r] = true;
        }
        for i in 0..m {
            let fd = (gp[i] - gm[i]) * inv;
            report.jacobian.record((i, j), analytic_col[i], fd);
            if !declared[i] && fd.abs() > settings.pattern_tol * g0[i].abs().max(1.0) {
                report.jacobian.record_missing((i, j), settings.max_listed);
            }
        }
        for &(r, _) in &jac_cols[j] {
            analytic_col[r] = 0.0;
            declared[r] = false;
        }

        for &(r, k) in &hess_cols[j] {
            analytic_col[r] = hess[k];
            declared[r] = true;
        }
        for i in j..n {
            let fd = (lp[i] - lm[i]) * inv;
            report.hessian.record((i, j), analytic_col[i], fd);
            if !declared[i] && fd.abs() > settings.pattern_tol * lag0[i].abs().max(1.0) {
                report.hessian.record_missing((i, j), settings.max_listed);
            }
        }
        for &(r, _) in &hess_cols[j] {
            analytic_col[r] = 0.0;
            declared[r] = false;
        }
    }
    Ok(report)
}
