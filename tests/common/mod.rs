//! Test problems shared by the `nlp_*` integration tests and `examples/hs071.rs`.
#![allow(dead_code)]

use lbmpc::nlp::{Bounds, EvalError, EvalResult, Nlp, NlpDims, Sparsity};

/// Hock-Schittkowski problem 71, Ipopt's reference example:
/// min x1 x4 (x1 + x2 + x3) + x3  s.t.  x1 x2 x3 x4 ≥ 25,  Σ xᵢ² = `sum_sq`,  1 ≤ x ≤ 5.
#[derive(Debug, Clone)]
pub struct Hs071 {
    /// Right-hand side of the equality (40 in the original problem).
    pub sum_sq: f64,
    /// Corrupts the objective Hessian entry (2, 1) by +1, for the checkers to catch.
    pub wrong_hessian: bool,
}

impl Default for Hs071 {
    fn default() -> Self {
        Self {
            sum_sq: 40.0,
            wrong_hessian: false,
        }
    }
}

/// HS071's known optimum.
pub const HS071_X: [f64; 4] = [1.0, 4.742_999_63, 3.821_149_98, 1.379_408_29];
/// HS071's optimal objective.
pub const HS071_F: f64 = 17.014_017_3;

impl Nlp for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 4,
            n_cons: 2,
        }
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: vec![1.0; 4],
            x_upper: vec![5.0; 4],
            g_lower: vec![25.0, self.sum_sq],
            g_upper: vec![f64::INFINITY, self.sum_sq],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![1.0, 5.0, 5.0, 1.0]
    }
    fn objective(&mut self, x: &[f64], _new_x: bool) -> EvalResult<f64> {
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult {
        g[0] = x[0] * x[1] * x[2] * x[3];
        g[1] = x.iter().map(|v| v * v).sum();
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::with_capacity(8);
        for r in 0..2 {
            for c in 0..4 {
                s.push(r, c);
            }
        }
        s
    }
    fn jacobian_values(&mut self, x: &[f64], _new_x: bool, v: &mut [f64]) -> EvalResult {
        v[0] = x[1] * x[2] * x[3];
        v[1] = x[0] * x[2] * x[3];
        v[2] = x[0] * x[1] * x[3];
        v[3] = x[0] * x[1] * x[2];
        for c in 0..4 {
            v[4 + c] = 2.0 * x[c];
        }
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::with_capacity(10);
        for r in 0..4 {
            for c in 0..=r {
                s.push(r, c);
            }
        }
        s
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        _new_x: bool,
        sf: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> EvalResult {
        // Order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
        v[0] = sf * 2.0 * x[3] + l[1] * 2.0;
        v[1] = sf * x[3] + l[0] * x[2] * x[3];
        v[2] = l[1] * 2.0;
        v[3] = sf * x[3] + l[0] * x[1] * x[3];
        v[4] = l[0] * x[0] * x[3];
        v[5] = l[1] * 2.0;
        v[6] = sf * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        v[7] = sf * x[0] + l[0] * x[0] * x[2];
        v[8] = sf * x[0] + l[0] * x[0] * x[1];
        v[9] = l[1] * 2.0;
        if self.wrong_hessian {
            v[4] += sf;
        }
        Ok(())
    }
}

/// The hanging chain (COPS): the shape x(t), t ∈ [0, 1], of a chain of length `length`
/// hung from (0, 0) and (1, 0) minimises its potential energy ∫ x √(1 + x′²) dt. Trapezoid
/// discretisation with N intervals; variables interleaved (x_k, u_k = x′(t_k)), n = 2(N+1);
/// constraints x_{k+1} − x_k = h (u_k + u_{k+1})/2 and h Σ w_k √(1 + u_k²) = length.
///
/// The continuous optimum is the catenary x(t) = C cosh((t − ½)/C) − C cosh(1/(2C)) with
/// length 2C sinh(1/(2C)) and energy C/2 − C² sinh(1/C)/2; the discretisation error is O(h²).
#[derive(Debug, Clone)]
pub struct HangingChain {
    /// Number of intervals N.
    pub intervals: usize,
    /// Catenary parameter C of the exact solution (sets the chain length).
    pub c: f64,
}

impl HangingChain {
    /// A chain with `intervals` intervals whose exact solution has parameter `c`.
    pub fn new(intervals: usize, c: f64) -> Self {
        Self { intervals, c }
    }
    fn h(&self) -> f64 {
        1.0 / self.intervals as f64
    }
    fn w(&self, k: usize) -> f64 {
        if k == 0 || k == self.intervals {
            0.5
        } else {
            1.0
        }
    }
    /// Chain length 2C sinh(1/(2C)).
    pub fn length(&self) -> f64 {
        2.0 * self.c * (0.5 / self.c).sinh()
    }
    /// Exact catenary height at t.
    pub fn exact_x(&self, t: f64) -> f64 {
        let c = self.c;
        c * ((t - 0.5) / c).cosh() - c * (0.5 / c).cosh()
    }
    /// Exact minimal energy.
    pub fn exact_energy(&self) -> f64 {
        let c = self.c;
        0.5 * c - 0.5 * c * c * (1.0 / c).sinh()
    }
}

impl Nlp for HangingChain {
    fn dims(&self) -> NlpDims {
        let n1 = self.intervals + 1;
        NlpDims {
            n_vars: 2 * n1,
            n_cons: n1,
        }
    }
    fn bounds(&self) -> Bounds {
        let n1 = self.intervals + 1;
        let mut x_lower = vec![f64::NEG_INFINITY; 2 * n1];
        let mut x_upper = vec![f64::INFINITY; 2 * n1];
        for k in [0, self.intervals] {
            x_lower[2 * k] = 0.0;
            x_upper[2 * k] = 0.0;
        }
        let mut g = vec![0.0; n1];
        g[self.intervals] = self.length();
        Bounds {
            x_lower,
            x_upper,
            g_lower: g.clone(),
            g_upper: g,
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        let depth = -self.exact_x(0.5).abs();
        let mut z = Vec::with_capacity(2 * (self.intervals + 1));
        for k in 0..=self.intervals {
            let t = k as f64 * self.h();
            z.push(4.0 * depth * t * (1.0 - t));
            z.push(4.0 * depth * (1.0 - 2.0 * t));
        }
        z
    }
    fn objective(&mut self, z: &[f64], _new_x: bool) -> EvalResult<f64> {
        let h = self.h();
        Ok((0..=self.intervals)
            .map(|k| h * self.w(k) * z[2 * k] * (1.0 + z[2 * k + 1].powi(2)).sqrt())
            .sum())
    }
    fn gradient(&mut self, z: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult {
        let h = self.h();
        for k in 0..=self.intervals {
            let (x, u) = (z[2 * k], z[2 * k + 1]);
            let s = (1.0 + u * u).sqrt();
            g[2 * k] = h * self.w(k) * s;
            g[2 * k + 1] = h * self.w(k) * x * u / s;
        }
        Ok(())
    }
    fn constraints(&mut self, z: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult {
        let (h, nn) = (self.h(), self.intervals);
        for k in 0..nn {
            g[k] = z[2 * k + 2] - z[2 * k] - 0.5 * h * (z[2 * k + 1] + z[2 * k + 3]);
        }
        g[nn] = (0..=nn)
            .map(|k| h * self.w(k) * (1.0 + z[2 * k + 1].powi(2)).sqrt())
            .sum();
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        let nn = self.intervals;
        let mut s = Sparsity::with_capacity(4 * nn + nn + 1);
        for k in 0..nn {
            for c in 2 * k..2 * k + 4 {
                s.push(k, c);
            }
        }
        for k in 0..=nn {
            s.push(nn, 2 * k + 1);
        }
        s
    }
    fn jacobian_values(&mut self, z: &[f64], _new_x: bool, v: &mut [f64]) -> EvalResult {
        let (h, nn) = (self.h(), self.intervals);
        for k in 0..nn {
            v[4 * k..4 * k + 4].copy_from_slice(&[-1.0, -0.5 * h, 1.0, -0.5 * h]);
        }
        for k in 0..=nn {
            let u = z[2 * k + 1];
            v[4 * nn + k] = h * self.w(k) * u / (1.0 + u * u).sqrt();
        }
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::with_capacity(2 * (self.intervals + 1));
        for k in 0..=self.intervals {
            s.push(2 * k + 1, 2 * k);
            s.push(2 * k + 1, 2 * k + 1);
        }
        s
    }
    fn hessian_values(
        &mut self,
        z: &[f64],
        _new_x: bool,
        sf: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> EvalResult {
        let (h, nn) = (self.h(), self.intervals);
        for k in 0..=nn {
            let (x, u) = (z[2 * k], z[2 * k + 1]);
            let s2 = 1.0 + u * u;
            let s = s2.sqrt();
            let hw = h * self.w(k);
            v[2 * k] = sf * hw * u / s;
            v[2 * k + 1] = (sf * x + l[nn]) * hw / (s2 * s);
        }
        Ok(())
    }
}

/// min x0² + x1² s.t. x0² + x1² ≤ 1 and x0 + x1 ≥ 3: locally infeasible.
#[derive(Debug, Clone, Default)]
pub struct Infeasible;

impl Nlp for Infeasible {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 2,
            n_cons: 2,
        }
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: vec![f64::NEG_INFINITY; 2],
            x_upper: vec![f64::INFINITY; 2],
            g_lower: vec![f64::NEG_INFINITY, 3.0],
            g_upper: vec![1.0, f64::INFINITY],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.5, 0.5]
    }
    fn objective(&mut self, x: &[f64], _: bool) -> EvalResult<f64> {
        Ok(x[0] * x[0] + x[1] * x[1])
    }
    fn gradient(&mut self, x: &[f64], _: bool, g: &mut [f64]) -> EvalResult {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _: bool, g: &mut [f64]) -> EvalResult {
        g[0] = x[0] * x[0] + x[1] * x[1];
        g[1] = x[0] + x[1];
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        Sparsity {
            rows: vec![0, 0, 1, 1],
            cols: vec![0, 1, 0, 1],
        }
    }
    fn jacobian_values(&mut self, x: &[f64], _: bool, v: &mut [f64]) -> EvalResult {
        v.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], 1.0, 1.0]);
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        Sparsity {
            rows: vec![0, 1],
            cols: vec![0, 1],
        }
    }
    fn hessian_values(
        &mut self,
        _: &[f64],
        _: bool,
        sf: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> EvalResult {
        v[0] = 2.0 * (sf + l[0]);
        v[1] = 2.0 * (sf + l[0]);
        Ok(())
    }
}

/// A defect injected into a wrapped problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The objective returns NaN.
    NanObjective,
    /// The objective returns an `Err` where x[0] > 1.12, which HS071's first full step
    /// crosses (to 1.1255 from the start 1.01), so Ipopt must backtrack.
    ObjectiveFailsFarFromStart,
    /// The gradient returns an `Err`.
    GradientError,
    /// The Hessian panics.
    HessianPanics,
    /// The Jacobian pattern lists its first entry twice.
    DuplicateJacobianEntry,
    /// The Hessian pattern lists (0, 1), above the diagonal.
    UpperTriangleHessian,
    /// The Jacobian pattern refers to column n.
    JacobianColumnOutOfRange,
}

/// `inner` with one defect.
#[derive(Debug, Clone)]
pub struct Faulty<P> {
    /// The correct problem.
    pub inner: P,
    /// The defect.
    pub fault: Fault,
}

impl<P: Nlp> Nlp for Faulty<P> {
    fn dims(&self) -> NlpDims {
        self.inner.dims()
    }
    fn bounds(&self) -> Bounds {
        self.inner.bounds()
    }
    fn initial_point(&self) -> Vec<f64> {
        self.inner.initial_point()
    }
    fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64> {
        if self.fault == Fault::NanObjective {
            return Ok(f64::NAN);
        }
        if self.fault == Fault::ObjectiveFailsFarFromStart && x[0] > 1.12 {
            return Err(EvalError::new(format!(
                "objective: x[0] = {} is out of range",
                x[0]
            )));
        }
        self.inner.objective(x, new_x)
    }
    fn gradient(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult {
        if self.fault == Fault::GradientError {
            return Err(EvalError::new("gradient: model data missing"));
        }
        self.inner.gradient(x, new_x, g)
    }
    fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult {
        self.inner.constraints(x, new_x, g)
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        let mut s = self.inner.jacobian_sparsity();
        match self.fault {
            Fault::DuplicateJacobianEntry => s.push(s.rows[0], s.cols[0]),
            Fault::JacobianColumnOutOfRange => s.push(0, self.dims().n_vars),
            _ => {}
        }
        s
    }
    fn jacobian_values(&mut self, x: &[f64], new_x: bool, v: &mut [f64]) -> EvalResult {
        self.inner.jacobian_values(x, new_x, v)
    }
    fn hessian_sparsity(&self) -> Sparsity {
        let mut s = self.inner.hessian_sparsity();
        if self.fault == Fault::UpperTriangleHessian {
            s.push(0, 1);
        }
        s
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        new_x: bool,
        sf: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> EvalResult {
        if self.fault == Fault::HessianPanics {
            panic!("hessian: deliberate test panic");
        }
        self.inner.hessian_values(x, new_x, sf, l, v)
    }
}
