//! A memory of the cooling coil's past transitions (docs/design.md §7.5): every measured
//! one-step transition that leaves the window is kept, a few per bin of the network's
//! setpoint input, and each window's objective also fits the cooling map to them. A window
//! of coil-off night then cannot move what earlier windows learned about strong cooling
//! without paying for it on the remembered transitions, which the relative regularisation
//! toward the current estimate alone does not charge.

use serde::{Deserialize, Serialize};

use crate::model::learned::{capped_setpoint_c, CoolingInput, MapForm};
use crate::model::mlp::Mlp;
use crate::model::{LearnedModel, SmoothMap};

/// The cooling map's network term is 10·net_c (docs/design.md §5.4): the scale a
/// remembered transition's target is compared with.
pub const COOLING_NET_SCALE_K: f64 = 10.0;

/// The weight a learned model's estimator uses (`MheSettings::learned`), K⁻²: on the Miami
/// and embedded weeks it keeps the cooling map's daytime strength through coil-off nights
/// (docs/results.md, "Issue 20").
pub const LEARNED_MEMORY_WEIGHT: f64 = 12.5;

/// Settings of the memory; `weight` 0 is off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransitionMemory {
    /// Weight of one remembered transition's T_sc residual, K⁻² (0: off).
    pub weight: f64,
    /// Width of a bin of the cooling network's setpoint input, K.
    pub bin_k: f64,
    /// Transitions kept per bin (the newest).
    pub per_bin: usize,
    /// Setpoint inputs binned, °C (values outside go to the end bins).
    pub range_c: (f64, f64),
}

impl TransitionMemory {
    /// No memory (settings saved before it).
    pub fn off() -> TransitionMemory {
        TransitionMemory {
            weight: 0.0,
            ..TransitionMemory::with_weight(1.0)
        }
    }

    /// A memory of two transitions per 1 K from 11 to 30 °C (the excitation's and the MPC's
    /// range of T_cs) at `weight` per transition.
    pub fn with_weight(weight: f64) -> TransitionMemory {
        TransitionMemory {
            weight,
            bin_k: 1.0,
            per_bin: 2,
            range_c: (11.0, 30.0),
        }
    }

    /// Whether the memory is used.
    pub fn is_on(&self) -> bool {
        self.weight > 0.0
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        let (lo, hi) = self.range_c;
        (((hi - lo) / self.bin_k).ceil() as usize).max(1)
    }

    /// Number of slots (bins × per bin), each one term of the MHE's objective.
    pub fn slots(&self) -> usize {
        if self.is_on() {
            self.bins() * self.per_bin
        } else {
            0
        }
    }

    /// The bin of a setpoint input.
    fn bin_of(&self, t_cs_c: f64) -> usize {
        let b = ((t_cs_c - self.range_c.0) / self.bin_k).floor();
        (b.max(0.0) as usize).min(self.bins() - 1)
    }

    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        if !(self.weight.is_finite() && self.weight >= 0.0) {
            return Err(("memory.weight", self.weight, "must be finite and >= 0"));
        }
        if !(self.bin_k.is_finite() && self.bin_k > 0.0) {
            return Err(("memory.bin_k", self.bin_k, "must be finite and > 0"));
        }
        if self.per_bin == 0 || self.per_bin > 100 {
            return Err(("memory.per_bin", self.per_bin as f64, "must be 1-100"));
        }
        let (lo, hi) = self.range_c;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) || (hi - lo) / self.bin_k > 1000.0 {
            return Err((
                "memory.range_c",
                lo,
                "must be a finite range lo < hi of at most 1000 bins",
            ));
        }
        Ok(())
    }
}

/// One remembered transition of the cooling map: the network's inputs at sample k and what
/// [`COOLING_NET_SCALE_K`]·net had to be for the measured T_sc,k+1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// The cooling network's inputs [T_mix,k, T_sc,k, T_cs,k (or its capped form)], °C.
    pub inputs_c: [f64; 3],
    /// T_sc,k+1 − T_sc,k (bounded form) or T_sc,k+1 − 20 (the others), K.
    pub target_k: f64,
}

impl Transition {
    /// The transition from measurements y_k, y_k+1 = [T_z (n), T_sc, T_sh (n)], data d_k
    /// (T_amb first) and the input u_k applied between them; `None` when a value it needs
    /// is missing.
    pub fn from_samples(
        model: &LearnedModel,
        y_k: &[f64],
        d_k: &[f64],
        u_k: &[f64],
        y_next: &[f64],
    ) -> Option<Transition> {
        let n = model.n_zones();
        let t_sc = y_k[n];
        let t_sc_next = y_next[n];
        let t_cs = u_k[0];
        if !(y_k[..n].iter().all(|v| v.is_finite())
            && [t_sc, t_sc_next, t_cs, d_k[0]]
                .iter()
                .all(|v| v.is_finite()))
        {
            return None;
        }
        let t_mix = model.t_mix_c(&y_k[..n], d_k[0]);
        let spec = model.spec();
        let setpoint = match spec.cooling_input {
            CoolingInput::CappedSetpoint => capped_setpoint_c(t_cs, t_mix),
            CoolingInput::Setpoint | CoolingInput::EffectiveSetpoint => t_cs,
        };
        let base = if spec.form == MapForm::Bounded {
            t_sc
        } else {
            20.0
        };
        Some(Transition {
            inputs_c: [t_mix, t_sc, setpoint],
            target_k: t_sc_next - base,
        })
    }
}

/// The remembered transitions, slot by slot (`per_bin` slots per bin, the oldest replaced).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MemoryState {
    /// Slot contents (bins × per_bin).
    pub slots: Vec<Option<Transition>>,
    /// Per bin, the slot within it that the next transition replaces.
    pub next: Vec<usize>,
}

impl MemoryState {
    /// Keeps `t` in its bin, replacing that bin's oldest.
    pub fn remember(&mut self, settings: &TransitionMemory, t: Transition) {
        if !settings.is_on() {
            return;
        }
        let bins = settings.bins();
        if self.slots.len() != settings.slots() || self.next.len() != bins {
            self.slots = vec![None; settings.slots()];
            self.next = vec![0; bins];
        }
        let b = settings.bin_of(t.inputs_c[2]);
        let slot = b * settings.per_bin + self.next[b];
        self.slots[slot] = Some(t);
        self.next[b] = (self.next[b] + 1) % settings.per_bin;
    }

    /// The transition in slot s, if any.
    pub fn slot(&self, s: usize) -> Option<&Transition> {
        self.slots.get(s).and_then(|t| t.as_ref())
    }

    /// The network inputs slot s poses: its transition's, or 20 °C each while it is empty
    /// (then its weight is 0 and only the NLP's rows see them).
    pub fn inputs_of(&self, s: usize) -> [f64; 3] {
        self.slot(s).map_or([20.0; 3], |t| t.inputs_c)
    }

    /// How many transitions are remembered.
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|t| t.is_some()).count()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// y = 10·net(v; θ) of z = [v (k inputs), θ (the network's weights)]: the cooling map's
/// network term, as a map of its own so that the MHE can evaluate it on remembered inputs.
#[derive(Debug, Clone)]
pub struct ScaledNet {
    mlp: Mlp,
    scale: f64,
    n_data: usize,
}

impl ScaledNet {
    /// The term scale·net for a network shape, with `n_data` (ignored) data entries.
    pub fn new(mlp: Mlp, scale: f64, n_data: usize) -> ScaledNet {
        ScaledNet { mlp, scale, n_data }
    }
}

impl SmoothMap for ScaledNet {
    fn n_in(&self) -> usize {
        self.mlp.n_stacked()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn n_data(&self) -> usize {
        self.n_data
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        (0..self.mlp.n_stacked()).map(|i| (0, i)).collect()
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.mlp.hessian_pattern()
    }
    fn eval(&self, z: &[f64], _c: &[f64], y: &mut [f64]) {
        let k = self.mlp.n_inputs();
        y[0] = self.scale * self.mlp.value(&z[..k], &z[k..]);
    }
    fn jacobian(&self, z: &[f64], _c: &[f64], values: &mut [f64]) {
        let k = self.mlp.n_inputs();
        self.mlp.stacked_gradient(&z[..k], &z[k..], values);
        for v in &mut values[..self.mlp.n_stacked()] {
            *v *= self.scale;
        }
    }
    fn hessian(&self, z: &[f64], _c: &[f64], lambda: &[f64], values: &mut [f64]) {
        let k = self.mlp.n_inputs();
        self.mlp
            .hessian(&z[..k], &z[k..], self.scale * lambda[0], values);
    }
}
