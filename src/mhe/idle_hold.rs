//! Holding a network still while its coil is idle (docs/design.md §7.5): a window in which
//! a coil never changes the air's temperature says nothing about how it cools or reheats,
//! yet its relative regularisation alone lets the network's weights drift, window after
//! window, through a whole night; the next morning's plan then trusts the drifted map.

use serde::{Deserialize, Serialize};

use crate::model::LearnedModel;

/// When a coil's network is held: its Pp is multiplied by `factor` for a window in which
/// the coil's measured temperature change (T_mix − T_sc for the cooling coil,
/// T_sh,i − T_sc for zone i's reheat coil) stays below `min_change_k` at every node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdleHold {
    /// Multiplier of an idle network's Pp; 1 is off.
    pub factor: f64,
    /// A coil whose measured temperature change never reaches this over the window is
    /// idle, K.
    pub min_change_k: f64,
}

impl IdleHold {
    /// No hold: every window may move every network (settings saved before the hold).
    pub fn off() -> IdleHold {
        IdleHold {
            factor: 1.0,
            min_change_k: IdleHold::MIN_CHANGE_K,
        }
    }

    /// The default threshold: 1 K, several times the sensors' noise (σ 0.2 K) and above
    /// the cooling coil's leak with its valve shut (about 0.3 K on office5 at night).
    pub const MIN_CHANGE_K: f64 = 1.0;

    /// Whether the hold changes anything.
    pub fn is_on(&self) -> bool {
        self.factor != 1.0
    }

    /// Which networks are idle over a window of measurements `y = [T_z (n), T_sc, T_sh (n)]`
    /// (NaN where missing) with disturbances `d` (T_amb first).
    pub fn idle_networks<'a>(
        &self,
        model: &LearnedModel,
        nodes: impl IntoIterator<Item = (&'a [f64], &'a [f64])>,
    ) -> IdleNetworks {
        let n = model.n_zones();
        // The largest measured change across each coil; NaN-free maxima start at −∞.
        let mut cooling = f64::NEG_INFINITY;
        let mut reheat = vec![f64::NEG_INFINITY; n];
        for (y, d) in nodes {
            let t_sc = y[n];
            if !t_sc.is_finite() {
                continue;
            }
            if y[..n].iter().all(|v| v.is_finite()) && d[0].is_finite() {
                cooling = cooling.max(model.t_mix_c(&y[..n], d[0]) - t_sc);
            }
            for (r, &t_sh) in reheat.iter_mut().zip(&y[n + 1..]) {
                if t_sh.is_finite() {
                    *r = r.max(t_sh - t_sc);
                }
            }
        }
        // A coil with no measurement at all in the window is not known to be idle.
        let idle = |change: f64| change.is_finite() && change < self.min_change_k;
        IdleNetworks {
            cooling: idle(cooling),
            reheat: reheat.into_iter().map(idle).collect(),
        }
    }

    /// Checks the numbers: a factor finite and ≥ 1, a threshold finite and > 0.
    pub fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        if !(self.factor.is_finite() && self.factor >= 1.0) {
            return Err(("idle_hold.factor", self.factor, "must be finite and >= 1"));
        }
        if !(self.min_change_k.is_finite() && self.min_change_k > 0.0) {
            return Err((
                "idle_hold.min_change_k",
                self.min_change_k,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// `F` or `F:K` (the command lines' `--mhe-idle-hold`): a factor ≥ 1, a threshold > 0 in K
/// (default [`IdleHold::MIN_CHANGE_K`]).
impl std::str::FromStr for IdleHold {
    type Err = String;

    fn from_str(v: &str) -> Result<IdleHold, String> {
        let (f, k) = match v.split_once(':') {
            Some((f, k)) => (f, Some(k)),
            None => (v, None),
        };
        let factor = f
            .parse::<f64>()
            .map_err(|_| format!("`{f}` is not a factor (finite, >= 1)"))?;
        let min_change_k = match k {
            Some(k) => k
                .parse::<f64>()
                .map_err(|_| format!("`{k}` is not a threshold in K (finite, > 0)"))?,
            None => IdleHold::MIN_CHANGE_K,
        };
        let hold = IdleHold {
            factor,
            min_change_k,
        };
        hold.validate()
            .map_err(|(field, value, reason)| format!("{field} = {value}: {reason}"))?;
        Ok(hold)
    }
}

/// The networks an [`IdleHold`] holds in one window.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdleNetworks {
    /// The cooling coil's network.
    pub cooling: bool,
    /// Zone i's reheat network.
    pub reheat: Vec<bool>,
}

impl IdleNetworks {
    /// Whether parameter j belongs to a held network.
    pub fn holds(&self, model: &LearnedModel, j: usize) -> bool {
        let l = model.layout();
        if j < l.cooling_net {
            return false;
        }
        if j < l.reheat_nets {
            return self.cooling;
        }
        let zone = (j - l.reheat_nets) / l.reheat_params;
        self.reheat.get(zone).copied().unwrap_or(false)
    }

    /// How many networks are held.
    pub fn count(&self) -> usize {
        usize::from(self.cooling) + self.reheat.iter().filter(|&&h| h).count()
    }
}
