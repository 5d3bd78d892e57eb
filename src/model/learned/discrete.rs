//! The discrete supply-air maps of docs/design.md §5, xd_{k+1} = [T_sc,k+1, T_sh,k+1 (n)], in
//! the three forms (`paper`, `zone-aware`, `bounded`), explicit in sample-k quantities.
//!
//! Every output is an affine part plus terms β·g(net(v)) with g the identity or the
//! logistic σ, and every network input is affine in z (T_mix,k = r_oa T_amb + Σ a_i T_z,i)
//! or the soft minimum of two affine parts (the capped setpoint smin(T_cs, T_mix)). So with
//! L = ∂v/∂z the local derivatives are the network's, lifted by L:
//! ∂y/∂z = β g' Lᵀ∇net and Σ λ ∇²y = Lᵀ (μ ∇²net + ν ∇net ∇netᵀ) L + μ Σ_m ∂net/∂v_m ∇²v_m,
//! with μ = Σ λ_o β g'(net), ν = Σ λ_o β g''(net) over the outputs that use the network.
//! L is constant for affine inputs; a soft minimum's row is σ∇A + (1 − σ)∇B and its
//! ∇²v = −σ(1 − σ)/w (∇A − ∇B)(∇A − ∇B)ᵀ, σ = σ((B − A)/w).

use super::pattern::PatternBuilder;
use super::{CoolingInput, LearnedModel, MapForm, CAPPED_SETPOINT_WIDTH_K};
use crate::model::mlp::{packed_index, Mlp, MAX_INPUTS, MAX_PACKED, MAX_STACKED};
use crate::model::SmoothMap;

/// Outer function of a network term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outer {
    Identity,
    Logistic,
}

impl Outer {
    /// (g, g', g'') at x.
    fn eval(self, x: f64) -> (f64, f64, f64) {
        match self {
            Outer::Identity => (x, 1.0, 0.0),
            Outer::Logistic => {
                let s = if x >= 0.0 {
                    1.0 / (1.0 + (-x).exp())
                } else {
                    let e = x.exp();
                    e / (1.0 + e)
                };
                let d1 = s * (1.0 - s);
                (s, d1, d1 * (1.0 - 2.0 * s))
            }
        }
    }
}

/// An affine network input: Σ coef·z[var] + coef_d·c[data].
#[derive(Debug, Clone, PartialEq)]
struct Lift {
    terms: Vec<(usize, f64)>,
    data: Option<(usize, f64)>,
}

impl Lift {
    fn var(var: usize) -> Lift {
        Lift {
            terms: vec![(var, 1.0)],
            data: None,
        }
    }

    fn value(&self, z: &[f64], c: &[f64]) -> f64 {
        self.terms.iter().map(|&(i, a)| a * z[i]).sum::<f64>()
            + self.data.map_or(0.0, |(j, a)| a * c[j])
    }
}

/// A network input: affine in z, or smin_w(A, B) = B − w ln(1 + e^((B − A)/w)) of two
/// affine parts with disjoint variables.
#[derive(Debug, Clone, PartialEq)]
enum NetInput {
    Affine(Lift),
    SoftMin { a: Lift, b: Lift, width_k: f64 },
}

/// Which factor of an input's derivative a lifted variable takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    /// A weight (factor 1).
    Weight,
    /// The affine input itself or a soft minimum's A (factor ∂v/∂A).
    A,
    /// A soft minimum's B (factor ∂v/∂B).
    B,
}

/// An input's value and local derivatives at (z, c).
#[derive(Debug, Clone, Copy, Default)]
struct InputValue {
    v: f64,
    dv_da: f64,
    dv_db: f64,
    /// ∂²v/∂A² (= ∂²v/∂B² = −∂²v/∂A∂B).
    curvature: f64,
}

impl InputValue {
    fn factor(&self, side: Side) -> f64 {
        match side {
            Side::Weight => 1.0,
            Side::A => self.dv_da,
            Side::B => self.dv_db,
        }
    }
}

impl NetInput {
    fn eval(&self, z: &[f64], c: &[f64]) -> InputValue {
        match self {
            NetInput::Affine(l) => InputValue {
                v: l.value(z, c),
                dv_da: 1.0,
                dv_db: 0.0,
                curvature: 0.0,
            },
            NetInput::SoftMin { a, b, width_k } => {
                let (va, vb) = (a.value(z, c), b.value(z, c));
                let x = (vb - va) / width_k;
                let s = Outer::Logistic.eval(x).0;
                InputValue {
                    v: vb - width_k * super::softplus(x),
                    dv_da: s,
                    dv_db: 1.0 - s,
                    curvature: -s * (1.0 - s) / width_k,
                }
            }
        }
    }
}

/// One output's use of a network: y[out] += beta · g(net).
#[derive(Debug, Clone, PartialEq)]
struct NetTerm {
    out: usize,
    beta: f64,
    outer: Outer,
    /// (stacked index, Jacobian slot, coefficient of the lift, its factor).
    jac: Vec<(usize, usize, f64, Side)>,
}

/// A network to place: shape, inputs, first weight, and its (output, β, g) uses.
struct NetSpec {
    mlp: Mlp,
    inputs: Vec<NetInput>,
    w_var: usize,
    outs: Vec<(usize, f64, Outer)>,
}

#[derive(Debug, Clone, PartialEq)]
struct NetUse {
    mlp: Mlp,
    inputs: Vec<NetInput>,
    /// Local index of the first weight (weights are contiguous in z).
    w_var: usize,
    terms: Vec<NetTerm>,
    rank_one: bool,
    /// (packed stacked index, Hessian slot, coefficient, the two factors as (stacked
    /// index, side)).
    hess: Vec<HessEntry>,
    /// (input m, Hessian slot, D_p D_q) of each soft minimum's own curvature, D = ∇A − ∇B.
    curvature: Vec<(usize, usize, f64)>,
}

/// One lifted Hessian contribution coef · f_a · f_b · packed[pk].
#[derive(Debug, Clone, Copy, PartialEq)]
struct HessEntry {
    pk: usize,
    slot: usize,
    coef: f64,
    fa: (usize, Side),
    fb: (usize, Side),
}

impl NetUse {
    /// The network's inputs at (z, c) into `v`, their derivatives into `iv`.
    fn inputs(
        &self,
        z: &[f64],
        c: &[f64],
        v: &mut [f64; MAX_INPUTS],
        iv: &mut [InputValue; MAX_INPUTS],
    ) {
        for ((vm, ivm), input) in v.iter_mut().zip(iv.iter_mut()).zip(&self.inputs) {
            *ivm = input.eval(z, c);
            *vm = ivm.v;
        }
    }

    /// The factor of a lifted entry at the current inputs.
    fn factor(&self, iv: &[InputValue; MAX_INPUTS], (s, side): (usize, Side)) -> f64 {
        if s < self.mlp.n_inputs() {
            iv[s].factor(side)
        } else {
            1.0
        }
    }

    fn weights<'a>(&self, z: &'a [f64]) -> &'a [f64] {
        &z[self.w_var..self.w_var + self.mlp.n_params()]
    }

    /// Local (variable, coefficient, factor) list of stacked variable s.
    fn lift_of(&self, s: usize) -> Vec<(usize, f64, Side)> {
        let k = self.mlp.n_inputs();
        let side = |l: &Lift, side: Side| -> Vec<(usize, f64, Side)> {
            l.terms.iter().map(|&(i, a)| (i, a, side)).collect()
        };
        if s >= k {
            return vec![(self.w_var + s - k, 1.0, Side::Weight)];
        }
        match &self.inputs[s] {
            NetInput::Affine(l) => side(l, Side::A),
            NetInput::SoftMin { a, b, .. } => {
                let mut v = side(a, Side::A);
                v.extend(side(b, Side::B));
                v
            }
        }
    }
}

/// xd_{k+1} of z = [xc_k (n_c), xd_k (n+1), u_k (n+1), p (n_p)], c = d (docs/design.md §5.1).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedDiscrete {
    n: usize,
    n_data: usize,
    n_in: usize,
    /// Constant part of each output.
    offset: Vec<f64>,
    /// (output, variable, coefficient, Jacobian slot) of the affine parts.
    linear: Vec<(usize, usize, f64, usize)>,
    nets: Vec<NetUse>,
    jac_pattern: Vec<(usize, usize)>,
    hess_pattern: Vec<(usize, usize)>,
}

impl LearnedDiscrete {
    pub(super) fn new(model: &LearnedModel) -> LearnedDiscrete {
        let n = model.n_zones();
        let l = model.layout();
        let spec = model.spec();
        let xs = model.states();
        let (t_sc, sh0) = (xs.t_sc(), xs.t_sh().start);
        let (t_z, t_sh) = (|i: usize| i, |i: usize| sh0 + i);
        let (t_cs, t_zs) = (xs.len(), |i: usize| xs.len() + 1 + i);
        let p0 = xs.len() + n + 1;
        let mix = Lift {
            terms: model
                .mix_weights()
                .into_iter()
                .enumerate()
                .map(|(i, a)| (t_z(i), a))
                .collect(),
            data: Some((0, spec.r_oa)),
        };
        let bounded = spec.form == MapForm::Bounded;
        let offset = vec![if bounded { 0.0 } else { 20.0 }; n + 1];
        let mut linear_spec: Vec<(usize, usize, f64)> = Vec::new();
        let mut net_specs: Vec<NetSpec> = Vec::new();

        let cooling_outs: Vec<(usize, f64, Outer)> = if bounded {
            // T_sc,k+1 enters every reheat output too.
            (0..=n).map(|o| (o, 10.0, Outer::Identity)).collect()
        } else {
            vec![(0, 10.0, Outer::Identity)]
        };
        let setpoint = match spec.cooling_input {
            CoolingInput::Setpoint | CoolingInput::EffectiveSetpoint => {
                NetInput::Affine(Lift::var(t_cs))
            }
            CoolingInput::CappedSetpoint => NetInput::SoftMin {
                a: Lift::var(t_cs),
                b: mix.clone(),
                width_k: CAPPED_SETPOINT_WIDTH_K,
            },
        };
        net_specs.push(NetSpec {
            mlp: *model.cooling_net(),
            inputs: vec![
                NetInput::Affine(mix),
                NetInput::Affine(Lift::var(t_sc)),
                setpoint,
            ],
            w_var: p0 + l.cooling_net,
            outs: cooling_outs,
        });
        if bounded {
            for o in 0..=n {
                linear_spec.push((o, t_sc, 1.0));
            }
        }
        for i in 0..n {
            let mut inputs = vec![Lift::var(t_sh(i)), Lift::var(t_sc), Lift::var(t_zs(i))];
            if spec.form != MapForm::Paper {
                inputs.push(Lift::var(t_z(i)));
            }
            let term = if bounded {
                (1 + i, spec.delta_t_h_k, Outer::Logistic)
            } else {
                (1 + i, 10.0, Outer::Identity)
            };
            net_specs.push(NetSpec {
                mlp: *model.reheat_net(),
                inputs: inputs.into_iter().map(NetInput::Affine).collect(),
                w_var: p0 + l.reheat_net(i),
                outs: vec![term],
            });
        }

        let mut jac = PatternBuilder::default();
        let mut hess = PatternBuilder::default();
        let linear = linear_spec
            .into_iter()
            .map(|(o, v, a)| (o, v, a, jac.entry(o, v)))
            .collect();
        let mut nets = Vec::with_capacity(net_specs.len());
        for NetSpec {
            mlp,
            inputs,
            w_var,
            outs,
        } in net_specs
        {
            let mut net = NetUse {
                mlp,
                inputs,
                w_var,
                terms: Vec::new(),
                rank_one: outs.iter().any(|t| t.2 == Outer::Logistic),
                hess: Vec::new(),
                curvature: Vec::new(),
            };
            for (out, beta, outer) in outs {
                let mut entries = Vec::new();
                for s in 0..mlp.n_stacked() {
                    for (var, a, side) in net.lift_of(s) {
                        entries.push((s, jac.entry(out, var), a, side));
                    }
                }
                net.terms.push(NetTerm {
                    out,
                    beta,
                    outer,
                    jac: entries,
                });
            }
            let stacked_pattern: Vec<(usize, usize)> = if net.rank_one {
                let ns = mlp.n_stacked();
                (0..ns).flat_map(|a| (0..=a).map(move |b| (a, b))).collect()
            } else {
                mlp.hessian_pattern()
            };
            for (a, b) in stacked_pattern {
                let (la, lb) = (net.lift_of(a), net.lift_of(b));
                let pk = packed_index(a, b);
                let mut push = |p: usize, q: usize, coef: f64, sp: Side, sq: Side| {
                    net.hess.push(HessEntry {
                        pk,
                        slot: hess.lower(p, q),
                        coef,
                        fa: (a, sp),
                        fb: (b, sq),
                    });
                };
                if a == b {
                    // Diagonal stacked entry: each unordered local pair once (a soft
                    // minimum's two parts have disjoint variables, so pairs are distinct).
                    for (x, &(p, cp, sp)) in la.iter().enumerate() {
                        for &(q, cq, sq) in &la[..=x] {
                            push(p, q, cp * cq, sp, sq);
                        }
                    }
                } else {
                    // Off-diagonal: (a,b) and (b,a) both land here; twice on a shared diagonal.
                    for &(p, cp, sp) in &la {
                        for &(q, cq, sq) in &lb {
                            let twice = if p == q { 2.0 } else { 1.0 };
                            push(p, q, twice * cp * cq, sp, sq);
                        }
                    }
                }
            }
            for (m, input) in net.inputs.iter().enumerate() {
                if let NetInput::SoftMin { a, b, .. } = input {
                    debug_assert!(a.terms.iter().all(|t| b.terms.iter().all(|u| u.0 != t.0)));
                    let d: Vec<(usize, f64)> = a
                        .terms
                        .iter()
                        .copied()
                        .chain(b.terms.iter().map(|&(i, c)| (i, -c)))
                        .collect();
                    for (x, &(p, dp)) in d.iter().enumerate() {
                        for &(q, dq) in &d[..=x] {
                            net.curvature.push((m, hess.lower(p, q), dp * dq));
                        }
                    }
                }
            }
            nets.push(net);
        }
        LearnedDiscrete {
            n,
            n_data: model.disturbances().len(),
            n_in: p0 + l.n_params,
            offset,
            linear,
            nets,
            jac_pattern: jac.finish(),
            hess_pattern: hess.finish(),
        }
    }
}

impl SmoothMap for LearnedDiscrete {
    fn n_in(&self) -> usize {
        self.n_in
    }

    fn n_out(&self) -> usize {
        self.n + 1
    }

    fn n_data(&self) -> usize {
        self.n_data
    }

    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn eval(&self, z: &[f64], c: &[f64], y: &mut [f64]) {
        y[..self.n + 1].copy_from_slice(&self.offset);
        for &(o, v, a, _) in &self.linear {
            y[o] += a * z[v];
        }
        let mut v = [0.0; MAX_INPUTS];
        let mut iv = [InputValue::default(); MAX_INPUTS];
        for net in &self.nets {
            net.inputs(z, c, &mut v, &mut iv);
            let k = net.mlp.n_inputs();
            let x = net.mlp.value(&v[..k], net.weights(z));
            for t in &net.terms {
                y[t.out] += t.beta * t.outer.eval(x).0;
            }
        }
    }

    fn jacobian(&self, z: &[f64], c: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        for &(_, _, a, slot) in &self.linear {
            values[slot] += a;
        }
        let mut v = [0.0; MAX_INPUTS];
        let mut iv = [InputValue::default(); MAX_INPUTS];
        let mut grad = [0.0; MAX_STACKED];
        for net in &self.nets {
            net.inputs(z, c, &mut v, &mut iv);
            let k = net.mlp.n_inputs();
            let x = net.mlp.stacked_gradient(&v[..k], net.weights(z), &mut grad);
            for t in &net.terms {
                let f = t.beta * t.outer.eval(x).1;
                for &(s, slot, a, side) in &t.jac {
                    values[slot] += f * a * net.factor(&iv, (s, side)) * grad[s];
                }
            }
        }
    }

    fn hessian(&self, z: &[f64], c: &[f64], lambda: &[f64], values: &mut [f64]) {
        values.fill(0.0);
        let mut v = [0.0; MAX_INPUTS];
        let mut iv = [InputValue::default(); MAX_INPUTS];
        let mut grad = [0.0; MAX_STACKED];
        let mut packed = [0.0; MAX_PACKED];
        for net in &self.nets {
            net.inputs(z, c, &mut v, &mut iv);
            let k = net.mlp.n_inputs();
            let w = net.weights(z);
            let x = net.mlp.stacked_gradient(&v[..k], w, &mut grad);
            let (mut mu, mut nu) = (0.0, 0.0);
            for t in &net.terms {
                let (_, d1, d2) = t.outer.eval(x);
                mu += lambda[t.out] * t.beta * d1;
                nu += lambda[t.out] * t.beta * d2;
            }
            net.mlp.hessian_packed(&v[..k], w, mu, &mut packed);
            if net.rank_one {
                let ns = net.mlp.n_stacked();
                for a in 0..ns {
                    for b in 0..=a {
                        packed[packed_index(a, b)] += nu * grad[a] * grad[b];
                    }
                }
            }
            for e in &net.hess {
                values[e.slot] +=
                    e.coef * net.factor(&iv, e.fa) * net.factor(&iv, e.fb) * packed[e.pk];
            }
            for &(m, slot, coef) in &net.curvature {
                values[slot] += mu * grad[m] * iv[m].curvature * coef;
            }
        }
    }
}
