//! The one-hidden-layer tanh network of the learned supply-air maps (docs/design.md §5):
//! net(z) = w2ᵀ tanh(W1 (z − 20)/10 + b1) + b2, parameters ordered W1 (row-major, H×k),
//! b1 (H), w2 (H), b2.
//!
//! Derivatives are taken with respect to the stacked vector v = (z, w) of the k inputs and
//! the weights, because in the MHE both are decision variables. Nothing here allocates:
//! work buffers are fixed-size arrays bounded by [`MAX_HIDDEN`] and [`MAX_INPUTS`].

use thiserror::Error;

/// Largest supported number of hidden neurons (bounds the stack buffers).
pub const MAX_HIDDEN: usize = 16;
/// Largest supported number of inputs.
pub const MAX_INPUTS: usize = 4;
/// Largest weight count, H·k + 2H + 1.
pub const MAX_PARAMS: usize = MAX_HIDDEN * MAX_INPUTS + 2 * MAX_HIDDEN + 1;
/// Largest stacked vector (inputs and weights).
pub const MAX_STACKED: usize = MAX_INPUTS + MAX_PARAMS;
/// Length of the largest packed lower triangle of a stacked Hessian.
pub const MAX_PACKED: usize = MAX_STACKED * (MAX_STACKED + 1) / 2;
/// Fixed input offset: inputs are temperatures in °C centred at 20 °C …
pub const INPUT_OFFSET_C: f64 = 20.0;
/// … and scaled by 10 K, so that the pre-activations are O(1) for O(1) weights.
pub const INPUT_SCALE_K: f64 = 10.0;

/// Why a network shape was rejected.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MlpError {
    /// The number of inputs is 0 or above [`MAX_INPUTS`].
    #[error("network inputs = {0} is outside 1..={MAX_INPUTS}")]
    Inputs(usize),
    /// The number of hidden neurons is 0 or above [`MAX_HIDDEN`].
    #[error("network hidden = {0} is outside 1..={MAX_HIDDEN}")]
    Hidden(usize),
}

/// Shape of one network; the weights live in the caller's parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mlp {
    n_inputs: usize,
    hidden: usize,
}

/// Index of (row, col), row ≥ col, in a packed lower triangle stored row by row.
pub fn packed_index(row: usize, col: usize) -> usize {
    debug_assert!(col <= row);
    row * (row + 1) / 2 + col
}

/// Hidden-layer quantities shared by value, gradient and Hessian.
struct Hidden {
    s: [f64; MAX_INPUTS],
    t: [f64; MAX_HIDDEN],
}

impl Mlp {
    /// A network with `n_inputs` inputs and `hidden` tanh neurons.
    pub fn new(n_inputs: usize, hidden: usize) -> Result<Mlp, MlpError> {
        if n_inputs == 0 || n_inputs > MAX_INPUTS {
            return Err(MlpError::Inputs(n_inputs));
        }
        if hidden == 0 || hidden > MAX_HIDDEN {
            return Err(MlpError::Hidden(hidden));
        }
        Ok(Mlp { n_inputs, hidden })
    }

    /// Number of inputs k.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Number of hidden neurons H.
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// Number of weights, H·k + 2H + 1 (16 for k = 3, H = 3; 19 for k = 4).
    pub fn n_params(&self) -> usize {
        self.hidden * self.n_inputs + 2 * self.hidden + 1
    }

    /// Length of the stacked vector (inputs, weights).
    pub fn n_stacked(&self) -> usize {
        self.n_inputs + self.n_params()
    }

    /// Weight indices (from the first weight, not stacked) that keep the network
    /// non-decreasing in input m when they are all ≥ 0: `W1[h][m]` and `w2[h]` for every h.
    /// Flipping the signs of a neuron's W1 row, b1 and w2 leaves the network unchanged
    /// (tanh is odd), so w2 ≥ 0 costs nothing; `W1[h][m]` ≥ 0 is the constraint.
    pub fn monotone_weights(&self, m: usize) -> impl Iterator<Item = usize> + '_ {
        let first = self.n_inputs;
        (0..self.hidden).flat_map(move |h| [self.w1_index(h, m) - first, self.w2_index(h) - first])
    }

    /// Stacked index of `W1[h][m]`.
    pub fn w1_index(&self, h: usize, m: usize) -> usize {
        self.n_inputs + h * self.n_inputs + m
    }

    /// Stacked index of `b1[h]`.
    pub fn b1_index(&self, h: usize) -> usize {
        self.n_inputs + self.hidden * self.n_inputs + h
    }

    /// Stacked index of `w2[h]`.
    pub fn w2_index(&self, h: usize) -> usize {
        self.n_inputs + self.hidden * (self.n_inputs + 1) + h
    }

    /// Stacked index of b2.
    pub fn b2_index(&self) -> usize {
        self.n_inputs + self.hidden * (self.n_inputs + 2)
    }

    fn forward(&self, z: &[f64], w: &[f64]) -> Hidden {
        debug_assert_eq!(z.len(), self.n_inputs);
        debug_assert_eq!(w.len(), self.n_params());
        let (k, nh) = (self.n_inputs, self.hidden);
        let mut s = [0.0; MAX_INPUTS];
        for m in 0..k {
            s[m] = (z[m] - INPUT_OFFSET_C) / INPUT_SCALE_K;
        }
        let mut t = [0.0; MAX_HIDDEN];
        for h in 0..nh {
            let row = &w[h * k..(h + 1) * k];
            let a: f64 = w[nh * k + h] + row.iter().zip(&s).map(|(wm, sm)| wm * sm).sum::<f64>();
            t[h] = a.tanh();
        }
        Hidden { s, t }
    }

    fn output(&self, w: &[f64], hid: &Hidden) -> f64 {
        let (k, nh) = (self.n_inputs, self.hidden);
        let w2 = &w[nh * (k + 1)..nh * (k + 2)];
        w[nh * (k + 2)] + w2.iter().zip(&hid.t).map(|(a, b)| a * b).sum::<f64>()
    }

    /// net(z; w). `z` has k entries, `w` has [`Mlp::n_params`].
    pub fn value(&self, z: &[f64], w: &[f64]) -> f64 {
        let hid = self.forward(z, w);
        self.output(w, &hid)
    }

    /// Returns net(z; w) and writes ∂net/∂z into `dz` (k) and ∂net/∂w into `dw` (n_params).
    pub fn gradient(&self, z: &[f64], w: &[f64], dz: &mut [f64], dw: &mut [f64]) -> f64 {
        let (k, nh) = (self.n_inputs, self.hidden);
        let hid = self.forward(z, w);
        dz[..k].fill(0.0);
        for h in 0..nh {
            let w2h = w[nh * (k + 1) + h];
            let g = 1.0 - hid.t[h] * hid.t[h];
            for m in 0..k {
                dz[m] += w2h * g * w[h * k + m] / INPUT_SCALE_K;
                dw[h * k + m] = w2h * g * hid.s[m];
            }
            dw[nh * k + h] = w2h * g;
            dw[nh * (k + 1) + h] = hid.t[h];
        }
        dw[nh * (k + 2)] = 1.0;
        self.output(w, &hid)
    }

    /// Returns net and writes the gradient with respect to the stacked vector (length
    /// [`Mlp::n_stacked`]).
    pub fn stacked_gradient(&self, z: &[f64], w: &[f64], grad: &mut [f64]) -> f64 {
        let k = self.n_inputs;
        let (dz, dw) = grad[..self.n_stacked()].split_at_mut(k);
        self.gradient(z, w, dz, dw)
    }

    /// Structural nonzeros of ∇²net over the stacked vector, lower triangle (row ≥ col):
    /// input–input, input–(W1, b1, w2) for every neuron, and within one neuron
    /// W1–W1, W1–b1, W1–w2, b1–b1, b1–w2. The output layer is linear, so w2–w2 and every
    /// b2 entry vanish.
    pub fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        let mut pat = Vec::new();
        self.for_each_hessian_entry(|r, c| pat.push((r, c)));
        pat
    }

    /// Visits the Hessian pattern in its fixed order (shared by pattern and values).
    fn for_each_hessian_entry(&self, mut f: impl FnMut(usize, usize)) {
        let (k, nh) = (self.n_inputs, self.hidden);
        for m in 0..k {
            for n in 0..=m {
                f(m, n);
            }
        }
        for h in 0..nh {
            for n in 0..k {
                for m in 0..k {
                    f(self.w1_index(h, n), m);
                }
                for n2 in 0..=n {
                    f(self.w1_index(h, n), self.w1_index(h, n2));
                }
            }
        }
        for h in 0..nh {
            for m in 0..k {
                f(self.b1_index(h), m);
            }
            for m in 0..k {
                f(self.b1_index(h), self.w1_index(h, m));
            }
            f(self.b1_index(h), self.b1_index(h));
        }
        for h in 0..nh {
            for m in 0..k {
                f(self.w2_index(h), m);
            }
            for m in 0..k {
                f(self.w2_index(h), self.w1_index(h, m));
            }
            f(self.w2_index(h), self.b1_index(h));
        }
    }

    /// Writes μ ∇²net over the stacked vector into the packed lower triangle `packed`
    /// (length n_s(n_s+1)/2, see [`packed_index`]); entries outside the pattern are zeroed.
    ///
    /// With s = (z − 20)/10, t = tanh(W1 s + b1), g = 1 − t², g' = −2 t g:
    /// ∂²/∂z_m∂z_n = Σ_h w2_h g'_h W1_hm W1_hn / 100,
    /// ∂²/∂z_m∂W1_hn = w2_h (g'_h W1_hm s_n + g_h δ_mn)/10, ∂²/∂z_m∂b1_h = w2_h g'_h W1_hm/10,
    /// ∂²/∂z_m∂w2_h = g_h W1_hm/10, and within neuron h: ∂²/∂W1_hm∂W1_hn = w2_h g'_h s_m s_n,
    /// ∂²/∂W1_hm∂b1_h = w2_h g'_h s_m, ∂²/∂W1_hm∂w2_h = g_h s_m, ∂²/∂b1_h² = w2_h g'_h,
    /// ∂²/∂b1_h∂w2_h = g_h.
    pub fn hessian_packed(&self, z: &[f64], w: &[f64], mu: f64, packed: &mut [f64]) {
        let (k, nh) = (self.n_inputs, self.hidden);
        let ns = self.n_stacked();
        packed[..ns * (ns + 1) / 2].fill(0.0);
        let hid = self.forward(z, w);
        let sc = INPUT_SCALE_K;
        for h in 0..nh {
            let w1 = &w[h * k..(h + 1) * k];
            let w2h = w[nh * (k + 1) + h];
            let t = hid.t[h];
            let g = 1.0 - t * t;
            let gp = -2.0 * t * g;
            let (ib, iw2) = (self.b1_index(h), self.w2_index(h));
            for m in 0..k {
                for n in 0..=m {
                    packed[packed_index(m, n)] += mu * w2h * gp * w1[m] * w1[n] / (sc * sc);
                }
                for n in 0..k {
                    let delta = if m == n { g } else { 0.0 };
                    packed[packed_index(self.w1_index(h, n), m)] =
                        mu * w2h * (gp * w1[m] * hid.s[n] + delta) / sc;
                }
                packed[packed_index(ib, m)] = mu * w2h * gp * w1[m] / sc;
                packed[packed_index(iw2, m)] = mu * g * w1[m] / sc;
            }
            for m in 0..k {
                let im = self.w1_index(h, m);
                for n in 0..=m {
                    packed[packed_index(im, self.w1_index(h, n))] =
                        mu * w2h * gp * hid.s[m] * hid.s[n];
                }
                packed[packed_index(ib, im)] = mu * w2h * gp * hid.s[m];
                packed[packed_index(iw2, im)] = mu * g * hid.s[m];
            }
            packed[packed_index(ib, ib)] = mu * w2h * gp;
            packed[packed_index(iw2, ib)] = mu * g;
        }
    }

    /// Writes μ ∇²net at the nonzeros of [`Mlp::hessian_pattern`], in that order.
    pub fn hessian(&self, z: &[f64], w: &[f64], mu: f64, values: &mut [f64]) {
        let mut packed = [0.0; MAX_PACKED];
        self.hessian_packed(z, w, mu, &mut packed);
        let mut e = 0;
        self.for_each_hessian_entry(|r, c| {
            values[e] = packed[packed_index(r, c)];
            e += 1;
        });
    }
}
