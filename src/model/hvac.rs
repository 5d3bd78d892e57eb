//! The layout contract shared by the learned model and the plant model, so that one
//! economic MPC serves both (LBMPC and EXMPC).

use crate::transcription::CollocationModel;

/// A building HVAC model in the transcription's layout, with these invariants (n zones):
/// - the first n continuous states are the zone (air) temperatures T_z,i in °C;
/// - inputs u = [T_cs, T_zs,1..n] (supervisory setpoints, °C);
/// - outputs y = [T_mix, T_sc, T_sh,1..n, P_c W, P_h W] (see [`HvacOutputs`]).
pub trait HvacModel: CollocationModel + Send + Sync {
    /// Number of zones n.
    fn n_zones(&self) -> usize;

    /// The node-state index (continuous states, then discrete) that output `o` is
    /// identically, if any: the MPC then bounds that variable instead of adding a
    /// constraint row on the output (two KKT rows fewer per node and limit).
    fn output_state(&self, _o: usize) -> Option<usize> {
        None
    }

    /// Whether T_sh,i ≥ T_sc holds by construction at every node the discrete maps produce
    /// (docs/design.md §5's bounded form), so that the MPC's constraint on it can never bind.
    fn reheat_at_least_cooling(&self) -> bool {
        false
    }

    /// m_tot c_pa in W/K when the model's T_sc may settle above T_mix where its coil is
    /// off, on a plateau no input reaches (the learned model with the capped setpoint,
    /// docs/design.md §5.4): the MPC then prices T_sc − T_mix > 0 at this rate instead of
    /// forbidding it, i.e. its coil energy is m_tot c_pa max(T_mix − T_sc, 0) (§8.1).
    /// `None`: T_sc ≤ T_mix is a hard limit.
    fn soft_mix_limit_w_per_k(&self) -> Option<f64> {
        None
    }

    /// Whether the cooling input is an effective setpoint that only means something up to
    /// T_mix (the learned model's `effective-setpoint`, docs/design.md §8.1): the MPC then
    /// keeps T_cs,l ≤ T_mix,l on every interval.
    fn setpoint_at_most_mix(&self) -> bool {
        false
    }
}

/// Indices into the output vector of an [`HvacModel`] with n zones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HvacOutputs {
    /// Number of zones.
    pub n: usize,
}

impl HvacOutputs {
    /// Mixed-air temperature T_mix.
    pub const T_MIX: usize = 0;
    /// Cooling-coil supply temperature T_sc.
    pub const T_SC: usize = 1;
    /// Reheat supply temperature T_sh,i of zone i.
    pub fn t_sh(&self, i: usize) -> usize {
        2 + i
    }
    /// Cooling-coil power P_c in W.
    pub fn p_c(&self) -> usize {
        2 + self.n
    }
    /// Reheat-coil power P_h in W (all zones).
    pub fn p_h(&self) -> usize {
        3 + self.n
    }
    /// Length of the output vector.
    pub fn len(&self) -> usize {
        4 + self.n
    }
    /// Never empty: T_mix, T_sc, P_c and P_h are always there.
    pub fn is_empty(&self) -> bool {
        false
    }
}
