//! Sample-node outputs of the learned model, in the plant's output layout:
//! y = [T_mix, T_sc, T_sh (n), P_c W, P_h W] with T_mix = r_oa T_amb + (1 − r_oa) T_ret
//! (flow-weighted return), P_c = m_tot c_pa (T_mix − T_sc), P_h = Σ m_i c_pa (T_sh,i − T_sc).
//! All outputs are affine in z, so the Hessian is empty.

use super::pattern::PatternBuilder;
use super::LearnedModel;
use crate::model::SmoothMap;

/// The output map of z = [xc (n_c), xd (n+1)], c = d (docs/design.md §5.1).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedOutputs {
    n: usize,
    n_in: usize,
    n_data: usize,
    /// (output, variable, coefficient); the Jacobian values in pattern order.
    rows: Vec<(usize, usize, f64)>,
    /// Coefficient of T_amb in each output.
    t_amb: Vec<f64>,
    jac_pattern: Vec<(usize, usize)>,
    jac_values: Vec<f64>,
}

impl LearnedOutputs {
    pub(super) fn new(model: &LearnedModel) -> LearnedOutputs {
        let n = model.n_zones();
        let r_oa = model.spec().r_oa;
        let mc = model.flow_capacity_w_per_k();
        let mc_tot: f64 = mc.iter().sum();
        let a = model.mix_weights();
        let xs = model.states();
        let (t_sc, sh0) = (xs.t_sc(), xs.t_sh().start);
        let t_sh = |i: usize| sh0 + i;
        let (o_mix, o_sc, o_pc, o_ph) = (0, 1, n + 2, n + 3);
        let mut rows = Vec::new();
        for (i, &ai) in a.iter().enumerate() {
            rows.push((o_mix, i, ai));
        }
        rows.push((o_sc, t_sc, 1.0));
        for i in 0..n {
            rows.push((2 + i, t_sh(i), 1.0));
        }
        for (i, &ai) in a.iter().enumerate() {
            rows.push((o_pc, i, mc_tot * ai));
        }
        rows.push((o_pc, t_sc, -mc_tot));
        for (i, &mci) in mc.iter().enumerate() {
            rows.push((o_ph, t_sh(i), mci));
        }
        rows.push((o_ph, t_sc, -mc_tot));
        let mut t_amb = vec![0.0; n + 4];
        t_amb[o_mix] = r_oa;
        t_amb[o_pc] = mc_tot * r_oa;

        let mut jac = PatternBuilder::default();
        let mut jac_values = Vec::new();
        for &(o, v, coef) in &rows {
            let slot = jac.entry(o, v);
            if slot == jac_values.len() {
                jac_values.push(0.0);
            }
            jac_values[slot] += coef;
        }
        LearnedOutputs {
            n,
            n_in: xs.len(),
            n_data: model.disturbances().len(),
            rows,
            t_amb,
            jac_pattern: jac.finish(),
            jac_values,
        }
    }
}

impl SmoothMap for LearnedOutputs {
    fn n_in(&self) -> usize {
        self.n_in
    }

    fn n_out(&self) -> usize {
        self.n + 4
    }

    fn n_data(&self) -> usize {
        self.n_data
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        for (yo, a) in y.iter_mut().zip(&self.t_amb) {
            *yo = a * c[0];
        }
        for &(o, v, coef) in &self.rows {
            y[o] += coef * z[v];
        }
    }

    fn jacobian(&self, _z: &[f64], _c: &[f64], values: &mut [f64]) {
        values.copy_from_slice(&self.jac_values);
    }

    fn hessian(&self, _z: &[f64], _c: &[f64], _lambda: &[f64], _values: &mut [f64]) {}
}
