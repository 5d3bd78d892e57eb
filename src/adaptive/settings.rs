//! What the adaptive controller is told: the model form, the estimator, the MPC and how it
//! identifies before the MPC takes over (docs/design.md §10).

use serde::{Deserialize, Serialize};

use crate::building::Building;
use crate::excitation::MultisineSettings;
use crate::mhe::{GroupValues, MheSettings};
use crate::model::{CoolingInput, LearnedModelSpec, MapForm, ZoneForm};
use crate::mpc::MpcSettings;

use super::BackoffRule;

/// Whether a new controller keeps its networks monotone in their setpoints
/// (docs/design.md §5.3): yes, the coil then rests at the top of its range at night.
pub const MONOTONE_SETPOINTS_DEFAULT: bool = true;

/// Hidden neurons per network of a new controller (docs/design.md §5.3): five, which the
/// monotone bounds need to keep the strong end of the coil map (docs/results.md,
/// "Issue 20"); the model's own default, and older files, have three.
pub const HIDDEN_DEFAULT: usize = 5;

/// The MHE's weight Pp on the zone capacitances once the MPC has taken over
/// (docs/design.md §7.5): ten times the identification's, so that C no longer swings between
/// day and night.
pub const CONTROL_PP_CAPACITANCE: f64 = 1000.0;

/// The share of identification, at its end, in which a new controller's MHE already uses
/// its control-phase weights (`AdaptiveSettings::control_pp_lead_share`): the last quarter,
/// i.e. the last of four days, so that C settles before the MPC plans with it.
pub const CONTROL_PP_LEAD_SHARE_DEFAULT: f64 = 0.25;

/// The MHE window M over the last `control_pp_lead_share` of a new controller's
/// identification (`AdaptiveSettings::late_horizon`): 48 samples, 4 hours, longer than the
/// zones' mass time constant (about 2.8 h), so the parameters the MPC starts from are fitted
/// on windows that see the mass respond; the control phase returns to `mhe.horizon`.
pub const LATE_HORIZON_DEFAULT: usize = 48;

/// The first of `samples` identification samples that runs with the control-phase weights
/// when their last `lead_share` (clamped to [0, 1], rounded to a sample) does.
pub fn control_pp_start(samples: usize, lead_share: f64) -> usize {
    let lead = (lead_share.clamp(0.0, 1.0) * samples as f64).round() as usize;
    samples - lead.min(samples)
}

/// The MHE's parameter weights for the control phase that go with identification weights
/// `pp`: the same, but C at [`CONTROL_PP_CAPACITANCE`].
pub fn control_pp_for(pp: &GroupValues) -> GroupValues {
    GroupValues {
        capacitance: CONTROL_PP_CAPACITANCE,
        ..*pp
    }
}

/// Settings of the adaptive controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveSettings {
    /// The learned model's map form.
    pub form: MapForm,
    /// The learned model's zone form (absent in states saved before it: one-node).
    #[serde(default = "ZoneForm::absent_in_file")]
    pub zone: ZoneForm,
    /// The cooling network's setpoint input (absent in older states: the setpoint itself).
    #[serde(default)]
    pub cooling_input: CoolingInput,
    /// Whether the networks are kept non-decreasing in their setpoints
    /// (`LearnedModelSpec::monotone_setpoints`; absent in older states: no).
    #[serde(default)]
    pub monotone_setpoints: bool,
    /// Hidden tanh neurons per network (`LearnedModelSpec::hidden`; absent in older
    /// states: 3).
    #[serde(default = "crate::model::learned::default_hidden")]
    pub hidden: usize,
    /// The estimator.
    pub mhe: MheSettings,
    /// The estimator's parameter weights Pp of the control phase, from
    /// [`control_pp_from`](Self::control_pp_from) on (`None`: `mhe.pp` throughout, as in
    /// states saved before it). Identification must move the parameters
    /// far from their start; the control phase only tracks (docs/design.md §7.5). All
    /// groups are replaced: with other `mhe.pp`, set this to `control_pp_for(&mhe.pp)`.
    #[serde(default)]
    pub control_pp: Option<GroupValues>,
    /// The share of the identification samples, at their end, that already run with
    /// `control_pp`, in [0, 1] (0, as in older states: from the first MPC sample on), so
    /// the capacitances settle on identification data before the MPC plans with them
    /// (docs/design.md §7.5).
    #[serde(default)]
    pub control_pp_lead_share: f64,
    /// The estimator's window M over the same last share of identification (`None`, as in
    /// older states: `mhe.horizon` throughout); the control phase runs `mhe.horizon`
    /// (docs/design.md §7.1).
    #[serde(default)]
    pub late_horizon: Option<usize>,
    /// The economic MPC. Its input bounds are narrowed to the identification's trust
    /// region ([`super::InputRange`]) before it runs.
    pub mpc: MpcSettings,
    /// How the controller identifies before the MPC takes over.
    pub identification: Identification,
    /// How the comfort band the MPC plans against is narrowed (absent in states saved
    /// before it: the constant `mpc.comfort_backoff_k`).
    #[serde(default)]
    pub backoff: BackoffRule,
    /// With the setpoint itself as the cooling input: a plan whose T_cs,0 is above T_mix,0
    /// and whose model T_sc,1 is within this many K of T_mix,0 (the coil all but off)
    /// applies the highest setpoint instead, closing the plant's valve (docs/design.md
    /// §8.1). `None` (the default, and in older states): the plan's T_cs.
    #[serde(default)]
    pub coil_off_margin_k: Option<f64>,
}

impl AdaptiveSettings {
    /// The estimator's parameter weights for the sample after `samples` processed ones:
    /// `control_pp` from [`control_pp_from`](Self::control_pp_from) on, else `mhe.pp`.
    pub fn mhe_pp_at(&self, samples: usize) -> GroupValues {
        match &self.control_pp {
            Some(pp) if samples >= self.control_pp_from() => *pp,
            _ => self.mhe.pp,
        }
    }

    /// The estimator's window M for the sample after `samples` processed ones:
    /// `late_horizon` from [`control_pp_from`](Self::control_pp_from) until the MPC takes
    /// over, else `mhe.horizon`.
    pub fn mhe_horizon_at(&self, samples: usize) -> usize {
        match self.late_horizon {
            Some(m) if (self.control_pp_from()..self.identification.samples).contains(&samples) => {
                m
            }
            _ => self.mhe.horizon,
        }
    }

    /// The first sample that runs with `control_pp`: the identification's length less its
    /// `control_pp_lead_share` (rounded).
    pub fn control_pp_from(&self) -> usize {
        control_pp_start(self.identification.samples, self.control_pp_lead_share)
    }

    /// The learned model's spec for `building` under these settings (form, zone, cooling
    /// input, monotone bounds, network size).
    pub fn model_spec(&self, building: &Building) -> LearnedModelSpec {
        LearnedModelSpec::from_building_with(building, self.form, self.zone)
            .with_cooling_input(self.cooling_input)
            .with_monotone_setpoints(self.monotone_setpoints)
            .with_hidden(self.hidden)
    }
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        Self {
            form: MapForm::Bounded,
            zone: ZoneForm::default(),
            cooling_input: CoolingInput::default(),
            monotone_setpoints: MONOTONE_SETPOINTS_DEFAULT,
            hidden: HIDDEN_DEFAULT,
            mhe: MheSettings::learned(),
            control_pp: Some(control_pp_for(&MheSettings::learned().pp)),
            control_pp_lead_share: CONTROL_PP_LEAD_SHARE_DEFAULT,
            late_horizon: Some(LATE_HORIZON_DEFAULT),
            mpc: MpcSettings {
                comfort_backoff_k: MpcSettings::LEARNED_COMFORT_BACKOFF_K,
                ..MpcSettings::learned()
            },
            identification: Identification::default(),
            backoff: BackoffRule::Constant,
            coil_off_margin_k: None,
        }
    }
}

/// The identification phase: `samples` samples of the estimator under `excitation` before
/// the MPC takes over (0: the MPC from the first sample, e.g. after an offline start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    /// Samples to identify for.
    pub samples: usize,
    /// The input applied meanwhile; it also fixes the MPC's trust region.
    pub excitation: Excitation,
}

impl Default for Identification {
    fn default() -> Self {
        Self {
            samples: 0,
            excitation: Excitation::Multisine(MultisineSettings::default()),
        }
    }
}

/// The input applied while identifying.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Excitation {
    /// The docs/design.md §10 multisine (phases from the controller's seed), through the
    /// plant's PI loops. Its clipping range is the trust region: the data reaches it by
    /// design, even with no identification samples (the model form is tuned for it).
    Multisine(MultisineSettings),
    /// The paper's RBC: the trust region is the range of the inputs it applied.
    Rbc,
}

/// Ipopt iteration limits forced on one sample's solves (`None`: the configured ones);
/// the experiment's solver-fault injection uses them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IterationLimits {
    /// For the MHE solve.
    pub mhe_max_iter: Option<u32>,
    /// For the MPC solve.
    pub mpc_max_iter: Option<u32>,
}
