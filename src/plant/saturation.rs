//! The smooth saturation s(z) = [ln(1+e^{βz}) − ln(1+e^{β(z−1)})]/β of the PI loops, with
//! s' and s'' written so that no term overflows or cancels catastrophically for large |βz|.

/// s(z) with sharpness β: ≈ clamp(z, 0, 1), smooth so that EXMPC can differentiate it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSaturation {
    /// Sharpness β (20, docs/design.md §4).
    pub beta: f64,
}

/// Stable softplus ln(1 + eˣ).
fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Stable logistic 1/(1 + e⁻ˣ).
fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

impl SmoothSaturation {
    /// s(z).
    pub fn value(&self, z: f64) -> f64 {
        let b = self.beta;
        (softplus(b * z) - softplus(b * (z - 1.0))) / b
    }

    /// s'(z) = σ(βz) − σ(β(z−1)) = (1 − e^{−β}) σ(βz) σ(−β(z−1)), a product of positive
    /// factors (no cancellation in the tails).
    pub fn slope(&self, z: f64) -> f64 {
        let b = self.beta;
        -(-b).exp_m1() * logistic(b * z) * logistic(-b * (z - 1.0))
    }

    /// s''(z) = β s'(z) [σ(−β(z−1)) − σ(βz)].
    pub fn curvature(&self, z: f64) -> f64 {
        let b = self.beta;
        b * self.slope(z) * (logistic(-b * (z - 1.0)) - logistic(b * z))
    }

    /// (s, s', s'') at z.
    pub fn all(&self, z: f64) -> (f64, f64, f64) {
        (self.value(z), self.slope(z), self.curvature(z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_limits_and_derivatives() {
        let s = SmoothSaturation { beta: 20.0 };
        // s(0) = [ln 2 − ln(1 + e^{−β})]/β ≈ ln2/β, and s(1) = 1 − s(0) by symmetry.
        let s0 = (2f64.ln() - (-20f64).exp().ln_1p()) / 20.0;
        assert!((s.value(0.0) - s0).abs() < 1e-16 && (s0 - 2f64.ln() / 20.0).abs() < 1e-9);
        assert!((s.value(1.0) - (1.0 - s0)).abs() < 1e-15);
        assert!(s.value(-1e6).abs() < 1e-300 && (s.value(1e6) - 1.0).abs() < 1e-15);
        assert!(s.slope(1e6) == 0.0 && s.curvature(-1e6) == 0.0);
        for &z in &[-0.7, -0.05, 0.0, 0.3, 0.5, 0.96, 1.02, 1.4] {
            let h = 1e-6;
            let fd1 = (s.value(z + h) - s.value(z - h)) / (2.0 * h);
            let fd2 = (s.slope(z + h) - s.slope(z - h)) / (2.0 * h);
            assert!((fd1 - s.slope(z)).abs() < 1e-8, "s' at {z}");
            assert!((fd2 - s.curvature(z)).abs() < 1e-6, "s'' at {z}");
        }
    }
}
