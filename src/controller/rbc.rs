//! The two rule-based baselines (docs/design.md §9).
//!
//! Both share the reheat on/off logic per zone: a switch needs the state to have lasted
//! the minimum dwell (10 min); a missing (NaN) zone measurement holds the previous
//! decision; when a zone's comfort band changes, an engaged zone disengages at once and
//! is then judged against the new band in the same sample (the forced switch does not
//! start a dwell: it is not chattering, and a zone that is cold at 07:00 must not wait
//! 10 minutes for its warm-up). Disengaged means T_zs,i = 12 °C, which closes the valve.

use serde::{Deserialize, Serialize};

use super::{check_observation, RbcError, RbcObservation, RuleBasedController};

/// On/off state of one zone's reheat loop with its dwell timer and last comfort band
/// (serialisable: a restored controller keeps its dwell, docs/design.md §10.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ReheatSwitch {
    engaged: bool,
    /// Time of the last switch that started a dwell; `None` before any.
    last_switch_s: Option<f64>,
    band: Option<(f64, f64)>,
}

impl ReheatSwitch {
    fn new() -> Self {
        Self {
            engaged: false,
            last_switch_s: None,
            band: None,
        }
    }

    /// Updates the state: engage below `engage_below_c`, disengage at or above
    /// `disengage_at_c`, subject to the dwell and the band-change rule.
    fn update(
        &mut self,
        t_s: f64,
        t_zone_c: f64,
        band: (f64, f64),
        engage_below_c: f64,
        disengage_at_c: f64,
        dwell_s: f64,
    ) {
        if self.band.is_some_and(|b| b != band) {
            self.engaged = false;
            self.last_switch_s = None;
        }
        self.band = Some(band);
        let dwelling = self.last_switch_s.is_some_and(|t0| t_s - t0 < dwell_s);
        if t_zone_c.is_nan() || dwelling {
            return;
        }
        if !self.engaged && t_zone_c < engage_below_c {
            self.engaged = true;
            self.last_switch_s = Some(t_s);
        } else if self.engaged && t_zone_c >= disengage_at_c {
            self.engaged = false;
            self.last_switch_s = Some(t_s);
        }
    }
}

/// Settings of the paper's rule; `Default` gives docs/design.md §9.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PaperRbcConfig {
    /// Cooling supply setpoint in occupied hours, °C.
    pub t_cs_occupied_c: f64,
    /// Cooling supply setpoint otherwise (setback), °C.
    pub t_cs_setback_c: f64,
    /// Reheat setpoint of a disengaged zone (closes the valve), °C.
    pub t_zs_off_c: f64,
    /// Minimum time in each reheat state, s.
    pub min_dwell_s: f64,
}

impl Default for PaperRbcConfig {
    fn default() -> Self {
        Self {
            t_cs_occupied_c: 12.8,
            t_cs_setback_c: 18.0,
            t_zs_off_c: 12.0,
            min_dwell_s: 600.0,
        }
    }
}

impl PaperRbcConfig {
    /// Coil at its setback, reheat closed: u = [T_cs, T_zs (n)] of a building at rest (the
    /// input assumed before a run's first sample).
    pub fn rest_input(&self, n_zones: usize) -> Vec<f64> {
        let mut u = vec![self.t_zs_off_c; n_zones + 1];
        u[0] = self.t_cs_setback_c;
        u
    }
}

/// The paper's deadband rule: reheat engages below T_heat, tracks T_cool, disengages at
/// T_cool; fixed cooling supply setpoint with night setback. Wasteful by design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRbc {
    cfg: PaperRbcConfig,
    zones: Vec<ReheatSwitch>,
}

impl PaperRbc {
    /// A controller for `n_zones` zones, all disengaged.
    pub fn new(n_zones: usize, cfg: PaperRbcConfig) -> Self {
        Self {
            cfg,
            zones: vec![ReheatSwitch::new(); n_zones],
        }
    }

    /// Whether zone i's reheat is engaged.
    pub fn engaged(&self, i: usize) -> bool {
        self.zones[i].engaged
    }
}

impl RuleBasedController for PaperRbc {
    fn name(&self) -> &'static str {
        "rbc"
    }

    fn n_zones(&self) -> usize {
        self.zones.len()
    }

    fn decide(&mut self, obs: &RbcObservation<'_>) -> Result<Vec<f64>, RbcError> {
        check_observation(obs, self.zones.len())?;
        let mut u = Vec::with_capacity(self.zones.len() + 1);
        u.push(if obs.occupied {
            self.cfg.t_cs_occupied_c
        } else {
            self.cfg.t_cs_setback_c
        });
        for (i, z) in self.zones.iter_mut().enumerate() {
            let band = (obs.t_heat_c[i], obs.t_cool_c[i]);
            z.update(
                obs.t_s,
                obs.t_zone_c[i],
                band,
                band.0,
                band.1,
                self.cfg.min_dwell_s,
            );
            u.push(if z.engaged {
                band.1
            } else {
                self.cfg.t_zs_off_c
            });
        }
        Ok(u)
    }
}

/// Settings of the stronger baseline; `Default` documents the chosen law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ResetRbcConfig {
    /// Reheat tracks T_heat + this margin, K.
    pub reheat_margin_k: f64,
    /// Reheat disengages at T_heat + margin + this hysteresis, K.
    pub reheat_hysteresis_k: f64,
    /// Coldest cooling supply setpoint of the reset (occupied), °C.
    pub t_cs_min_c: f64,
    /// Warmest cooling supply setpoint of the reset (occupied), °C.
    pub t_cs_max_c: f64,
    /// Warmest zone's distance below T_cool at or below which T_cs = t_cs_min_c, K.
    pub reset_full_cooling_margin_k: f64,
    /// Warmest zone's distance below T_cool at or above which T_cs = t_cs_max_c, K.
    pub reset_no_cooling_margin_k: f64,
    /// Largest change of T_cs per second (rate limit; also filters noise), K/s.
    pub reset_rate_k_per_s: f64,
    /// Cooling supply setpoint outside occupied hours (setback), °C.
    pub t_cs_setback_c: f64,
    /// Reheat setpoint of a disengaged zone, °C.
    pub t_zs_off_c: f64,
    /// Minimum time in each reheat state, s.
    pub min_dwell_s: f64,
}

impl Default for ResetRbcConfig {
    fn default() -> Self {
        Self {
            reheat_margin_k: 0.5,
            reheat_hysteresis_k: 1.5,
            t_cs_min_c: 12.8,
            t_cs_max_c: 16.0,
            reset_full_cooling_margin_k: 0.5,
            reset_no_cooling_margin_k: 2.5,
            reset_rate_k_per_s: 0.4 / 300.0,
            t_cs_setback_c: 18.0,
            t_zs_off_c: 12.0,
            min_dwell_s: 600.0,
        }
    }
}

/// Good-practice baseline: reheat holds zones just above the lower band (engage below
/// T_heat, track T_heat + 0.5 K, disengage at T_heat + 0.5 K + 1.5 K hysteresis), and in
/// occupied hours the cooling supply setpoint is reset on the warmest zone.
///
/// Why the wide hysteresis: the air flows are constant, so a released zone is cooled by
/// full-flow supply air at up to ~1 K per sample, and the 10-minute dwell then lets it
/// fall ~1-2 K before reheat may re-engage. While engaged, the zone's own PI loop closes
/// the valve when the zone is warm, so releasing only clearly warm zones costs little: on
/// a synthetic June weekday a 0.5 K hysteresis dipped zones 0.72 K below T_heat, 1.5 K
/// kept them in the band and used 4 % less coil energy.
///
/// Reset law: with Δ = min_i (T_cool,i − T_z,i) over the measured zones (the warmest
/// zone's distance below its cooling limit), the target is
/// T_cs* = T_min + (T_max − T_min)·clamp((Δ − Δ_full)/(Δ_none − Δ_full), 0, 1), i.e.
/// 12.8 °C when the warmest zone is within 0.5 K of T_cool and 16 °C when it is 2.5 K or
/// more below it. The applied T_cs moves towards T_cs* by at most 0.4 K per 5-minute
/// sample, which keeps noise (σ_v = 0.2 K) from jittering the coil. Entering occupied
/// hours, T_cs goes straight to the target (no ramp down from the 18 °C setback); with
/// every zone measurement missing it is held (16 °C if there is nothing to hold).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetRbc {
    cfg: ResetRbcConfig,
    zones: Vec<ReheatSwitch>,
    /// (time, T_cs) of the previous occupied decision.
    last_t_cs: Option<(f64, f64)>,
}

impl ResetRbc {
    /// A controller for `n_zones` zones, all disengaged.
    pub fn new(n_zones: usize, cfg: ResetRbcConfig) -> Self {
        Self {
            cfg,
            zones: vec![ReheatSwitch::new(); n_zones],
            last_t_cs: None,
        }
    }

    /// Whether zone i's reheat is engaged.
    pub fn engaged(&self, i: usize) -> bool {
        self.zones[i].engaged
    }

    fn reset_target(&self, obs: &RbcObservation<'_>) -> Option<f64> {
        let c = &self.cfg;
        let delta = obs
            .t_zone_c
            .iter()
            .zip(obs.t_cool_c)
            .filter(|(t, _)| !t.is_nan())
            .map(|(t, cool)| cool - t)
            .fold(f64::INFINITY, f64::min);
        if !delta.is_finite() {
            return None;
        }
        let span = c.reset_no_cooling_margin_k - c.reset_full_cooling_margin_k;
        let frac = ((delta - c.reset_full_cooling_margin_k) / span).clamp(0.0, 1.0);
        Some(c.t_cs_min_c + (c.t_cs_max_c - c.t_cs_min_c) * frac)
    }
}

impl RuleBasedController for ResetRbc {
    fn name(&self) -> &'static str {
        "rbc-reset"
    }

    fn n_zones(&self) -> usize {
        self.zones.len()
    }

    fn decide(&mut self, obs: &RbcObservation<'_>) -> Result<Vec<f64>, RbcError> {
        check_observation(obs, self.zones.len())?;
        let c = self.cfg.clone();
        let t_cs = if obs.occupied {
            let (t_prev, prev) = self.last_t_cs.unwrap_or((obs.t_s, c.t_cs_max_c));
            let prev = prev.clamp(c.t_cs_min_c, c.t_cs_max_c);
            let step = c.reset_rate_k_per_s * (obs.t_s - t_prev).max(0.0);
            let t_cs = match self.reset_target(obs) {
                Some(target) if self.last_t_cs.is_none() => target,
                Some(target) => prev + (target - prev).clamp(-step, step),
                None => prev,
            };
            self.last_t_cs = Some((obs.t_s, t_cs));
            t_cs
        } else {
            self.last_t_cs = None;
            c.t_cs_setback_c
        };
        let mut u = Vec::with_capacity(self.zones.len() + 1);
        u.push(t_cs);
        for (i, z) in self.zones.iter_mut().enumerate() {
            let band = (obs.t_heat_c[i], obs.t_cool_c[i]);
            let track = band.0 + c.reheat_margin_k;
            z.update(
                obs.t_s,
                obs.t_zone_c[i],
                band,
                band.0,
                track + c.reheat_hysteresis_k,
                c.min_dwell_s,
            );
            u.push(if z.engaged { track } else { c.t_zs_off_c });
        }
        Ok(u)
    }
}
