//! The learned control model of docs/design.md §5 for any building graph: a first-order RC zone
//! model (continuous, collocated) plus neural supply-air maps (discrete, on sample nodes).
//!
//! Fixed layouts, which the transcription relies on (n zones, n_p parameters; `layout.rs`):
//! - continuous states xc = T_z (n), plus T_m (n) for the two-node zone; discrete states
//!   xd = [T_sc, T_sh (n)] (n + 1);
//! - inputs u = [T_cs, T_zs (n)] (n + 1); disturbances
//!   d = [T_amb °C, GHI η W/m², Q_occ (n) W, I_facade (n) W/m²];
//! - parameters p = [C (n) MJ/K, U_edges kW/K (in `edges` order), U_amb (n) kW/K, A (n) m²,
//!   (two-node: C_m, U_am, A_m, f_q, n each), cooling net, the n reheat nets in zone order]
//!   (see [`ParamLayout`]).
//!
//! Three [`SmoothMap`](super::SmoothMap)s carry the physics: [`LearnedRhs`] (dT_z/dt),
//! [`LearnedDiscrete`] (xd_{k+1}) and [`LearnedOutputs`] (T_mix, T_sc, T_sh, P_c, P_h).

mod discrete;
mod from_building;
mod layout;
mod outputs;
mod params;
mod pattern;
mod rhs;
mod simulate;

pub use discrete::LearnedDiscrete;
pub use layout::{Disturbances, Inputs, Measured, StateKind, States};
pub use outputs::LearnedOutputs;
pub use params::{ParamGroup, ParamLayout, U_AM_MIN_KW_PER_M2_K};
pub use rhs::LearnedRhs;
pub use simulate::{LearnedTrajectory, SimulationError};

use super::mlp::{Mlp, MlpError};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Specific heat of air, J/(kg K) (docs/design.md §1).
pub const C_PA_J_PER_KG_K: f64 = 1006.0;

/// Which discrete supply-air maps the model uses (docs/design.md §5 table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MapForm {
    /// The paper's maps: T = 20 + 10·net(·); reheat nets do not see the zone temperature.
    Paper,
    /// As `Paper`, with the zone temperature as a fourth reheat input.
    ZoneAware,
    /// T_sc,k+1 = T_sc,k + 10·net_c, T_sh,k+1 = T_sc,k+1 + ΔT_h·σ(net_i): T_sh ≥ T_sc by
    /// construction (the default, see docs/design.md §5 for why).
    #[default]
    Bounded,
}

impl MapForm {
    /// Every form, in the order flags and help texts list them.
    pub const ALL: [MapForm; 3] = [MapForm::Bounded, MapForm::ZoneAware, MapForm::Paper];

    /// The name flags and files use: `bounded`, `zone-aware`, `paper` (serde's too).
    pub fn name(self) -> &'static str {
        match self {
            MapForm::Bounded => "bounded",
            MapForm::ZoneAware => "zone-aware",
            MapForm::Paper => "paper",
        }
    }

    /// Inputs of each reheat network: 3 for `Paper`, 4 (with T_z,i) otherwise.
    pub fn reheat_inputs(self) -> usize {
        match self {
            MapForm::Paper => 3,
            MapForm::ZoneAware | MapForm::Bounded => 4,
        }
    }
}

impl std::fmt::Display for MapForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A map-form name that is none of [`MapForm::ALL`]'s.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown map form `{given}`: expected bounded, zone-aware or paper")]
pub struct UnknownMapForm {
    /// The name given.
    pub given: String,
}

impl std::str::FromStr for MapForm {
    type Err = UnknownMapForm;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        MapForm::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| UnknownMapForm { given: s.into() })
    }
}

/// How many thermal nodes each zone has (docs/design.md §5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ZoneForm {
    /// The paper's zone: one node (air with furniture) per zone, solar input GHI.
    OneNode,
    /// Air plus an unmeasured thermal-mass node per zone (C_m, U_am, A_m and f_q fitted),
    /// solar input the zone's facade irradiance. The default: closer to EXMPC in closed
    /// loop and a converging identification (docs/design.md §5.6).
    #[default]
    TwoNode,
}

impl ZoneForm {
    /// Every form, in the order flags and help texts list them.
    pub const ALL: [ZoneForm; 2] = [ZoneForm::OneNode, ZoneForm::TwoNode];

    /// The name flags and files use: `one-node`, `two-node` (serde's too).
    pub fn name(self) -> &'static str {
        match self {
            ZoneForm::OneNode => "one-node",
            ZoneForm::TwoNode => "two-node",
        }
    }

    /// The form of a file written before the zone form was recorded (one node, which was
    /// all there was): serde's value for the absent field, which must not follow
    /// [`ZoneForm::default`].
    pub fn absent_in_file() -> ZoneForm {
        ZoneForm::OneNode
    }

    /// Whether each zone has a mass node.
    pub fn has_mass(self) -> bool {
        self == ZoneForm::TwoNode
    }
}

impl std::fmt::Display for ZoneForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A zone-form name that is none of [`ZoneForm::ALL`]'s.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown zone form `{given}`: expected one-node or two-node")]
pub struct UnknownZoneForm {
    /// The name given.
    pub given: String,
}

impl std::str::FromStr for ZoneForm {
    type Err = UnknownZoneForm;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ZoneForm::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| UnknownZoneForm { given: s.into() })
    }
}

/// What the cooling network sees of the setpoint (docs/design.md §5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoolingInput {
    /// T_cs itself (the paper's; the default).
    #[default]
    Setpoint,
    /// smin(T_cs, T_mix), a soft minimum [`CAPPED_SETPOINT_WIDTH_K`] wide: a coil cannot
    /// heat, so every setpoint above the entering air means the same thing, coil off. With
    /// T_cs itself the network extrapolates over that plateau, where the data barely
    /// inform it, and an identified map can cool *more* at 30 °C than at 27 °C.
    CappedSetpoint,
    /// The input already is the capped setpoint T̂_cs = smin(T_cs, T_mix), and the MPC keeps
    /// it ≤ T_mix: the model a `capped-setpoint` model's MPC plans with, so that no plan
    /// lies on the coil-off plateau, where nothing tells setpoints apart (docs/design.md
    /// §8.1). [`setpoint_for_capped_c`] turns the plan back into the T_cs to apply. Not a
    /// choice for identification: measured setpoints are not capped.
    EffectiveSetpoint,
}

/// Width w of the soft minimum smin_w(a, b) = b − w ln(1 + e^((b − a)/w)), K: within
/// w ln 2 of min(a, b) at a = b, and within 2e-9 K of it 5 K either side.
pub const CAPPED_SETPOINT_WIDTH_K: f64 = 0.25;

impl CoolingInput {
    /// Both inputs, in the order flags and help texts list them.
    pub const ALL: [CoolingInput; 2] = [CoolingInput::Setpoint, CoolingInput::CappedSetpoint];

    /// The name flags and files use: `setpoint`, `capped-setpoint` (serde's too).
    pub fn name(self) -> &'static str {
        match self {
            CoolingInput::Setpoint => "setpoint",
            CoolingInput::CappedSetpoint => "capped-setpoint",
            CoolingInput::EffectiveSetpoint => "effective-setpoint",
        }
    }

    /// The input of the model the MPC plans with: the effective setpoint for the capped
    /// one, the same input otherwise.
    pub fn planned(self) -> CoolingInput {
        match self {
            CoolingInput::CappedSetpoint => CoolingInput::EffectiveSetpoint,
            other => other,
        }
    }
}

/// smin_w(T_cs, T_mix) with w = [`CAPPED_SETPOINT_WIDTH_K`]: what the capped-setpoint
/// network sees of setpoint `t_cs_c` with mixed air `t_mix_c`, °C.
pub fn capped_setpoint_c(t_cs_c: f64, t_mix_c: f64) -> f64 {
    let w = CAPPED_SETPOINT_WIDTH_K;
    t_mix_c - w * softplus((t_mix_c - t_cs_c) / w)
}

/// ln(1 + e^x) without overflow.
pub(crate) fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Setpoints at least this many widths w above T_mix are "coil off" to the capped input:
/// their capped value is within w ln(1 + e^−5) = 1.7 mK of T_mix.
pub const COIL_OFF_WIDTHS: f64 = 5.0;

/// The setpoint whose capped value is `t_hat_c` with mixed air `t_mix_c` (the inverse of
/// [`capped_setpoint_c`], T_cs = T_mix − w ln(e^((T_mix − T̂)/w) − 1)), clamped to
/// `bounds_c`. A plan within 1.7 mK of T_mix (that of every T_cs ≥ T_mix + 5w, where the
/// model's coil is off) asks for the highest setpoint: the plant's valve closes only well
/// above its entering air.
pub fn setpoint_for_capped_c(t_hat_c: f64, t_mix_c: f64, bounds_c: (f64, f64)) -> f64 {
    let w = CAPPED_SETPOINT_WIDTH_K;
    let x = (t_mix_c - t_hat_c) / w;
    let t_cs = if x <= softplus(-COIL_OFF_WIDTHS) {
        bounds_c.1
    } else if x > 30.0 {
        // e^x − 1 = e^x to double precision: T_cs = T̂ − w ln(1 − e^−x) ≈ T̂.
        t_hat_c + w * (-x).exp()
    } else {
        t_mix_c - w * x.exp_m1().ln()
    };
    t_cs.clamp(bounds_c.0, bounds_c.1)
}

impl std::fmt::Display for CoolingInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A cooling-input name that is none of [`CoolingInput::ALL`]'s.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown cooling input `{given}`: expected setpoint or capped-setpoint")]
pub struct UnknownCoolingInput {
    /// The name given.
    pub given: String,
}

impl std::str::FromStr for CoolingInput {
    type Err = UnknownCoolingInput;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CoolingInput::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| UnknownCoolingInput { given: s.into() })
    }
}

/// How the reheat supply temperature enters the zone balance within a sample interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupplyHold {
    /// T_sh,i(τ) = (1 − τ) T_sh,i,k + τ T_sh,i,k+1 (the default).
    #[default]
    FirstOrder,
    /// T_sh,i(τ) = T_sh,i,k.
    ZeroOrder,
}

/// Serde's default for `hidden` wherever a file records it (specs, settings, reports).
pub(crate) fn default_hidden() -> usize {
    LearnedModelSpec::DEFAULT_HIDDEN
}

fn default_delta_t_h_k() -> f64 {
    25.0
}

/// Everything that defines a learned model's structure (not its parameter values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnedModelSpec {
    /// Number of zones n.
    pub n_zones: usize,
    /// Interior partitions (i, j) with i < j; the order fixes the U_edges parameters.
    pub edges: Vec<(usize, usize)>,
    /// Constant supply air flow m_i per zone, kg/s.
    pub flows_kg_per_s: Vec<f64>,
    /// Outdoor-air fraction of the mixed air, in [0, 1].
    pub r_oa: f64,
    /// Supply-air map form.
    #[serde(default)]
    pub form: MapForm,
    /// Hold of T_sh inside a sample interval.
    #[serde(default)]
    pub hold: SupplyHold,
    /// Hidden tanh neurons per network.
    #[serde(default = "default_hidden")]
    pub hidden: usize,
    /// Rated reheat temperature rise ΔT_h of the `Bounded` form, K.
    #[serde(default = "default_delta_t_h_k")]
    pub delta_t_h_k: f64,
    /// Thermal nodes per zone (absent in older files: one node).
    #[serde(default = "ZoneForm::absent_in_file")]
    pub zone: ZoneForm,
    /// Floor area per zone, m²: scales the two-node zone's mass parameters (their random
    /// start and U_am's lower bound); required for `TwoNode`, unused by `OneNode`.
    #[serde(default)]
    pub floor_areas_m2: Vec<f64>,
    /// The cooling network's setpoint input (absent in older files: T_cs itself).
    #[serde(default)]
    pub cooling_input: CoolingInput,
    /// Whether every network is kept non-decreasing in its setpoint input (T_cs for the
    /// cooling net, T_zs,i for reheat net i) by sign bounds on its weights; absent in older
    /// files: unconstrained.
    #[serde(default)]
    pub monotone_setpoints: bool,
}

impl LearnedModelSpec {
    /// The same spec with the cooling network's input `input`.
    pub fn with_cooling_input(mut self, input: CoolingInput) -> LearnedModelSpec {
        self.cooling_input = input;
        self
    }

    /// Hidden neurons per network of a spec that names none.
    pub const DEFAULT_HIDDEN: usize = 3;

    /// The same spec with `hidden` tanh neurons per network.
    pub fn with_hidden(mut self, hidden: usize) -> LearnedModelSpec {
        self.hidden = hidden;
        self
    }

    /// The same spec with its networks kept non-decreasing in their setpoints or not.
    pub fn with_monotone_setpoints(mut self, monotone: bool) -> LearnedModelSpec {
        self.monotone_setpoints = monotone;
        self
    }

    /// A spec with the default form (`Bounded`), hold (first order), 3 neurons, ΔT_h = 25 K,
    /// the setpoint itself as the cooling input and one node per zone (the two-node zone needs floor areas, which
    /// [`from_building_with`](Self::from_building_with) copies).
    pub fn new(
        n_zones: usize,
        edges: Vec<(usize, usize)>,
        flows_kg_per_s: Vec<f64>,
        r_oa: f64,
    ) -> LearnedModelSpec {
        LearnedModelSpec {
            n_zones,
            edges,
            flows_kg_per_s,
            r_oa,
            form: MapForm::default(),
            hold: SupplyHold::default(),
            hidden: default_hidden(),
            delta_t_h_k: default_delta_t_h_k(),
            zone: ZoneForm::OneNode,
            floor_areas_m2: Vec::new(),
            cooling_input: CoolingInput::default(),
            monotone_setpoints: false,
        }
    }
}

/// Why a [`LearnedModelSpec`] was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LearnedModelError {
    /// A building needs at least one zone.
    #[error("learned model: n_zones must be at least 1")]
    NoZones,
    /// An edge is not (i, j) with i < j < n_zones.
    #[error("learned model: edges[{index}] = ({i}, {j}) must satisfy i < j < n_zones = {n_zones}")]
    BadEdge {
        /// Position in `edges`.
        index: usize,
        /// First zone.
        i: usize,
        /// Second zone.
        j: usize,
        /// Number of zones.
        n_zones: usize,
    },
    /// The same partition appears twice.
    #[error("learned model: edges[{index}] = ({i}, {j}) repeats an earlier edge")]
    DuplicateEdge {
        /// Position in `edges`.
        index: usize,
        /// First zone.
        i: usize,
        /// Second zone.
        j: usize,
    },
    /// `flows_kg_per_s` does not have one entry per zone.
    #[error("learned model: flows_kg_per_s has {got} entries, n_zones is {expected}")]
    FlowCount {
        /// n_zones.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A zone flow is not finite and positive.
    #[error("learned model: flows_kg_per_s[{zone}] = {value} must be finite and > 0")]
    Flow {
        /// Zone index.
        zone: usize,
        /// The offending value.
        value: f64,
    },
    /// r_oa outside [0, 1].
    #[error("learned model: r_oa = {0} must lie in [0, 1]")]
    OutdoorAirFraction(f64),
    /// ΔT_h not finite and positive.
    #[error("learned model: delta_t_h_k = {0} must be finite and > 0")]
    ReheatRise(f64),
    /// The two-node zone needs one positive floor area per zone.
    #[error("learned model: the two-node zone needs floor_areas_m2 with {expected} finite positive entries, got {got:?}")]
    FloorAreas {
        /// n_zones.
        expected: usize,
        /// What was given.
        got: Vec<f64>,
    },
    /// The network shape is not supported.
    #[error("learned model: {0}")]
    Network(#[from] MlpError),
}

/// A validated learned model structure; builds the three smooth maps and helpers.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedModel {
    spec: LearnedModelSpec,
    layout: ParamLayout,
    cooling_net: Mlp,
    reheat_net: Mlp,
}

impl LearnedModel {
    /// The model the MPC plans with (docs/design.md §8.1): for the capped-setpoint input
    /// the same model on the effective setpoint ([`CoolingInput::planned`]), else itself.
    pub fn planning_model(&self) -> LearnedModel {
        let input = self.spec.cooling_input.planned();
        if input == self.spec.cooling_input {
            return self.clone();
        }
        LearnedModel::new(self.spec.clone().with_cooling_input(input))
            .expect("a valid spec stays valid with another cooling input")
    }

    /// T_mix = r_oa T_amb + Σ a_i T_z,i, °C, from the zone temperatures `t_zone_c`.
    pub fn t_mix_c(&self, t_zone_c: &[f64], t_amb_c: f64) -> f64 {
        self.spec.r_oa * t_amb_c
            + self
                .mix_weights()
                .iter()
                .zip(t_zone_c)
                .map(|(a, t)| a * t)
                .sum::<f64>()
    }

    /// Validates the spec (graph, flows, r_oa, network shape).
    pub fn new(spec: LearnedModelSpec) -> Result<LearnedModel, LearnedModelError> {
        let n = spec.n_zones;
        if n == 0 {
            return Err(LearnedModelError::NoZones);
        }
        for (index, &(i, j)) in spec.edges.iter().enumerate() {
            if i >= j || j >= n {
                return Err(LearnedModelError::BadEdge {
                    index,
                    i,
                    j,
                    n_zones: n,
                });
            }
            if spec.edges[..index].contains(&(i, j)) {
                return Err(LearnedModelError::DuplicateEdge { index, i, j });
            }
        }
        if spec.flows_kg_per_s.len() != n {
            return Err(LearnedModelError::FlowCount {
                expected: n,
                got: spec.flows_kg_per_s.len(),
            });
        }
        for (zone, &value) in spec.flows_kg_per_s.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(LearnedModelError::Flow { zone, value });
            }
        }
        if !(0.0..=1.0).contains(&spec.r_oa) {
            return Err(LearnedModelError::OutdoorAirFraction(spec.r_oa));
        }
        if !(spec.delta_t_h_k.is_finite() && spec.delta_t_h_k > 0.0) {
            return Err(LearnedModelError::ReheatRise(spec.delta_t_h_k));
        }
        if spec.zone.has_mass()
            && (spec.floor_areas_m2.len() != n
                || !spec
                    .floor_areas_m2
                    .iter()
                    .all(|a| a.is_finite() && *a > 0.0))
        {
            return Err(LearnedModelError::FloorAreas {
                expected: n,
                got: spec.floor_areas_m2.clone(),
            });
        }
        let cooling_net = Mlp::new(3, spec.hidden)?;
        let reheat_net = Mlp::new(spec.form.reheat_inputs(), spec.hidden)?;
        let layout = ParamLayout::new(
            n,
            spec.edges.len(),
            spec.zone.has_mass(),
            &cooling_net,
            &reheat_net,
        );
        Ok(LearnedModel {
            spec,
            layout,
            cooling_net,
            reheat_net,
        })
    }

    /// The validated spec.
    pub fn spec(&self) -> &LearnedModelSpec {
        &self.spec
    }

    /// Where each parameter group lives in p.
    pub fn layout(&self) -> &ParamLayout {
        &self.layout
    }

    /// Number of zones n.
    pub fn n_zones(&self) -> usize {
        self.spec.n_zones
    }

    /// Where T_z, T_sc and T_sh sit in the node state.
    pub fn states(&self) -> States {
        States {
            n: self.spec.n_zones,
            mass: self.spec.zone.has_mass(),
        }
    }

    /// Where T_z, T_sc and T_sh sit in the measurement.
    pub fn measured(&self) -> Measured {
        Measured {
            n: self.spec.n_zones,
            states: self.states(),
        }
    }

    /// Where T_cs and T_zs sit in the input.
    pub fn inputs(&self) -> Inputs {
        Inputs {
            n: self.spec.n_zones,
        }
    }

    /// Where T_amb, η and Q_occ sit in the disturbance data.
    pub fn disturbances(&self) -> Disturbances {
        Disturbances {
            n: self.spec.n_zones,
        }
    }

    /// Continuous states (T_z, and T_m for the two-node zone): n or 2n.
    pub fn n_xc(&self) -> usize {
        self.states().continuous().len()
    }

    /// Discrete states (T_sc, T_sh): n + 1.
    pub fn n_xd(&self) -> usize {
        self.states().discrete().len()
    }

    /// Inputs (T_cs, T_zs): n + 1.
    pub fn n_u(&self) -> usize {
        self.inputs().len()
    }

    /// Disturbance data (T_amb, η, Q_occ, I_facade): 2n + 2.
    pub fn n_d(&self) -> usize {
        self.disturbances().len()
    }

    /// Number of parameters n_p (office5: 134 bounded / zone-aware, 119 paper).
    pub fn n_params(&self) -> usize {
        self.layout.n_params
    }

    /// The cooling-coil network shape (3 inputs).
    pub fn cooling_net(&self) -> &Mlp {
        &self.cooling_net
    }

    /// The reheat network shape (3 or 4 inputs, per form).
    pub fn reheat_net(&self) -> &Mlp {
        &self.reheat_net
    }

    /// m_i c_pa per zone, W/K.
    fn flow_capacity_w_per_k(&self) -> Vec<f64> {
        self.spec
            .flows_kg_per_s
            .iter()
            .map(|m| m * C_PA_J_PER_KG_K)
            .collect()
    }

    /// Coefficients a_i of T_mix = r_oa T_amb + Σ a_i T_z,i (flow-weighted return, §4).
    fn mix_weights(&self) -> Vec<f64> {
        let m_tot: f64 = self.spec.flows_kg_per_s.iter().sum();
        self.spec
            .flows_kg_per_s
            .iter()
            .map(|m| (1.0 - self.spec.r_oa) * m / m_tot)
            .collect()
    }

    /// The zone right-hand side dT_z/dt (K/s) as a smooth map of
    /// z = [xc, xd_k, xd_{k+1}, u, p], c = [d, τ].
    pub fn rhs(&self) -> LearnedRhs {
        LearnedRhs::new(self)
    }

    /// The discrete supply-air map xd_{k+1} of z = [xc_k, xd_k, u_k, p], c = d.
    pub fn discrete(&self) -> LearnedDiscrete {
        LearnedDiscrete::new(self)
    }

    /// The output map [T_mix, T_sc, T_sh (n), P_c W, P_h W] of z = [xc, xd], c = d.
    pub fn outputs(&self) -> LearnedOutputs {
        LearnedOutputs::new(self)
    }
}

impl crate::transcription::CollocationModel for LearnedModel {
    fn dims(&self) -> crate::transcription::ModelDims {
        crate::transcription::ModelDims {
            n_xc: self.n_xc(),
            n_xd: self.n_xd(),
            n_u: self.n_u(),
            n_p: self.n_params(),
            n_d: self.n_d(),
        }
    }
    fn rhs(&self) -> crate::transcription::SharedMap {
        std::sync::Arc::new(LearnedModel::rhs(self))
    }
    fn discrete(&self) -> Option<crate::transcription::SharedMap> {
        Some(std::sync::Arc::new(LearnedModel::discrete(self)))
    }
    fn outputs(&self) -> crate::transcription::SharedMap {
        std::sync::Arc::new(LearnedModel::outputs(self))
    }

    /// min over nodes of C_r / ΣG_r (its capacitance over every conductance touching it):
    /// by Gershgorin the RC network's eigenvalues satisfy |λ| ≤ 2 max ΣG_r / C_r, and RK4
    /// is stable for real λh ≥ −2.78, so a step of C/ΣG keeps it stable with margin.
    fn stable_step_s(&self, p: &[f64]) -> Option<f64> {
        if p.len() != self.layout.n_params {
            return None;
        }
        let l = &self.layout;
        let n = self.spec.n_zones;
        let mc = self.flow_capacity_w_per_k();
        let mut g_w_per_k: Vec<f64> = (0..n)
            .map(|i| mc[i] + 1e3 * p[l.u_amb_kw_per_k + i].abs())
            .collect();
        for (e, &(a, b)) in self.spec.edges.iter().enumerate() {
            let u = 1e3 * p[l.u_edges_kw_per_k + e].abs();
            g_w_per_k[a] += u;
            g_w_per_k[b] += u;
        }
        let mut h = f64::INFINITY;
        for i in 0..l.n_mass {
            let u_am = 1e3 * p[l.u_am_kw_per_k + i].abs();
            g_w_per_k[i] += u_am;
            h = h.min(1e6 * p[l.c_m_mj_per_k + i].abs() / u_am);
        }
        for (i, g) in g_w_per_k.iter().enumerate() {
            h = h.min(1e6 * p[l.c_mj_per_k + i].abs() / g);
        }
        (h.is_finite() && h > 0.0).then_some(h)
    }
}

impl crate::model::HvacModel for LearnedModel {
    fn n_zones(&self) -> usize {
        self.spec.n_zones
    }

    /// T_sc and T_sh,i are the discrete states x_d = (T_sc, T_sh,1..n): node states n..=2n.
    fn output_state(&self, o: usize) -> Option<usize> {
        let n = self.spec.n_zones;
        let out = crate::model::HvacOutputs { n };
        let x = self.states();
        if o == crate::model::HvacOutputs::T_SC {
            Some(x.t_sc())
        } else {
            (0..n)
                .find(|&i| out.t_sh(i) == o)
                .map(|i| x.t_sh().start + i)
        }
    }

    /// The bounded form's T_sh,i,k+1 = T_sc,k+1 + ΔT_h·σ(·) with σ > 0.
    fn reheat_at_least_cooling(&self) -> bool {
        self.spec.form == MapForm::Bounded
    }

    /// With the capped setpoint the network's coil-off plateau is its own fit, which may
    /// sit a little above T_mix: a hard T_sc ≤ T_mix there forces the MPC into the kink
    /// (Miami, 5 June 01:10-01:25: 52-344 iterations against 13 with the priced limit).
    fn soft_mix_limit_w_per_k(&self) -> Option<f64> {
        (self.spec.cooling_input == CoolingInput::CappedSetpoint)
            .then(|| self.flow_capacity_w_per_k().iter().sum())
    }

    /// The effective setpoint is a capped one: above T_mix it means nothing.
    fn setpoint_at_most_mix(&self) -> bool {
        self.spec.cooling_input == CoolingInput::EffectiveSetpoint
    }
}
