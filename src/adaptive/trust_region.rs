//! The MPC's trust region on the inputs: the range the identification data covered. A
//! learned model extrapolates badly outside it, so the MPC's input bounds are narrowed to it.

use serde::{Deserialize, Serialize};

use crate::excitation::MultisineSettings;
use crate::mpc::MpcSettings;

use super::AdaptiveError;

/// A range of the inputs [T_cs, T_zs,1..n], °C.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InputRange {
    /// T_cs range, °C.
    pub t_cs_c: (f64, f64),
    /// Range of every T_zs,i, °C.
    pub t_zs_c: (f64, f64),
}

impl InputRange {
    /// The clipping range of a multisine.
    pub fn of_multisine(s: &MultisineSettings) -> Self {
        Self {
            t_cs_c: s.t_cs_clip_c,
            t_zs_c: s.t_zs_clip_c,
        }
    }

    /// The range that covers nothing yet (grown by [`cover`](Self::cover)).
    pub fn nothing() -> Self {
        Self {
            t_cs_c: (f64::INFINITY, f64::NEG_INFINITY),
            t_zs_c: (f64::INFINITY, f64::NEG_INFINITY),
        }
    }

    /// Grows the range to cover the input `u` = [T_cs, T_zs,1..n].
    pub fn cover(&mut self, u: &[f64]) {
        let widen = |r: &mut (f64, f64), v: f64| {
            r.0 = r.0.min(v);
            r.1 = r.1.max(v);
        };
        if let Some((&t_cs, t_zs)) = u.split_first() {
            widen(&mut self.t_cs_c, t_cs);
            for &v in t_zs {
                widen(&mut self.t_zs_c, v);
            }
        }
    }

    /// `mpc` with its input bounds intersected with this range; an empty intersection is
    /// an error (the MPC would have no admissible input).
    pub fn narrow(&self, mpc: &MpcSettings) -> Result<MpcSettings, AdaptiveError> {
        let cut = |what: &'static str, b: (f64, f64), r: (f64, f64)| {
            let (lo, hi) = (b.0.max(r.0), b.1.min(r.1));
            if lo <= hi {
                Ok((lo, hi))
            } else {
                Err(AdaptiveError::TrustRegion {
                    what,
                    bounds: b,
                    range: r,
                })
            }
        };
        let (cs_lo, cs_hi) = cut("T_cs", mpc.t_cs_bounds_c, self.t_cs_c)?;
        let (zs_lo, zs_hi) = cut("T_zs", mpc.t_zs_bounds_c, self.t_zs_c)?;
        Ok(MpcSettings {
            t_cs_bounds_c: (cs_lo, cs_hi),
            t_zs_bounds_c: (zs_lo, zs_hi),
            ..mpc.clone()
        })
    }
}
