//! Key performance indicators of docs/design.md §10: coil energies, savings against the RBC,
//! BOPTEST thermal discomfort `tdis_tot`, the largest comfort violation, and the
//! distributions of per-sample solve times and Ipopt iterations.

use serde::{Deserialize, Serialize};

use crate::schedule::ComfortBand;

/// Discomfort over a run, fed one sample interval at a time.
///
/// `tdis_tot` (BOPTEST) is the time integral of each zone's distance outside the comfort
/// band, summed over zones and divided by their number, in K·h per zone. The band is
/// piecewise constant and changes only on sample nodes, so each interval [t_k, t_k+1]
/// uses the band in force on it at both of its ends, and the trapezoid rule is exact for
/// the band and second-order for the temperature. A node on a band change (07:00, 19:00)
/// is thus judged against both bands, once as each interval's end point, the same
/// stricter rule the MPC applies there (§8). The largest violation is the maximum of the
/// integrand at the nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscomfortMeter {
    n_zones: usize,
    kelvin_seconds: f64,
    max_violation_k: f64,
}

impl DiscomfortMeter {
    /// A meter for `n_zones` zones.
    pub fn new(n_zones: usize) -> Self {
        Self {
            n_zones,
            kelvin_seconds: 0.0,
            max_violation_k: 0.0,
        }
    }

    /// Adds the interval of length `dt_s` from zone temperatures `start_c` to `end_c` (true
    /// air temperatures, °C) under `band`.
    pub fn add_interval(&mut self, start_c: &[f64], end_c: &[f64], band: ComfortBand, dt_s: f64) {
        for (&a, &b) in start_c.iter().zip(end_c) {
            let (da, db) = (band.violation_k(a), band.violation_k(b));
            self.kelvin_seconds += 0.5 * dt_s * (da + db);
            self.max_violation_k = self.max_violation_k.max(da).max(db);
        }
    }

    /// `tdis_tot`, K·h per zone.
    pub fn tdis_kh_per_zone(&self) -> f64 {
        if self.n_zones == 0 {
            0.0
        } else {
            self.kelvin_seconds / 3600.0 / self.n_zones as f64
        }
    }

    /// Largest distance outside the band at any node and zone, K.
    pub fn max_violation_k(&self) -> f64 {
        self.max_violation_k
    }
}

/// `tdis_tot` and the largest violation of a whole series: `t_zone_c[k]` holds the zones
/// at node k (k = 0..=K) and `bands[k]` the band in force on interval k (k = 0..K).
pub fn discomfort(t_zone_c: &[Vec<f64>], bands: &[ComfortBand], dt_s: f64) -> (f64, f64) {
    let n = t_zone_c.first().map_or(0, Vec::len);
    let mut m = DiscomfortMeter::new(n);
    for (w, band) in t_zone_c.windows(2).zip(bands) {
        m.add_interval(&w[0], &w[1], *band, dt_s);
    }
    (m.tdis_kh_per_zone(), m.max_violation_k())
}

/// Savings of `value` against `baseline`, % of the baseline; `None` when the baseline is
/// zero (no percentage exists), e.g. no reheat at all.
pub fn savings_pct(baseline: f64, value: f64) -> Option<f64> {
    (baseline.abs() > 1e-12 && baseline.is_finite() && value.is_finite())
        .then(|| 100.0 * (baseline - value) / baseline)
}

/// Percentile `p` in [0, 100] of `sorted` (ascending, non-empty) by linear interpolation
/// between order statistics (the common "type 7" definition: p = 50 is the median).
pub fn percentile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (p.clamp(0.0, 100.0) / 100.0) * (n - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// Median, 95th percentile and maximum of a per-sample quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (NaN entries ignored); `None` if there is none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self {
            median: percentile_sorted(&v, 50.0),
            p95: percentile_sorted(&v, 95.0),
            max: v[v.len() - 1],
        })
    }
}

/// Median and maximum of Ipopt iteration counts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IterationSpread {
    /// Median (the mean of the two middle counts for an even number of solves).
    pub median: f64,
    /// Maximum.
    pub max: usize,
}

impl IterationSpread {
    /// The spread of `iterations`; `None` if empty.
    pub fn of(iterations: &[usize]) -> Option<Self> {
        let mut v: Vec<f64> = iterations.iter().map(|&i| i as f64).collect();
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| Self {
            median: percentile_sorted(&v, 50.0),
            max: iterations.iter().copied().max().unwrap_or(0),
        })
    }
}

/// Wall times and iterations of one kind of solve (MPC or MHE) over a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolveLog {
    /// Wall time per solve, ms.
    pub wall_ms: Vec<f64>,
    /// Ipopt iterations per solve.
    pub iterations: Vec<usize>,
}

impl SolveLog {
    /// Records one solve.
    pub fn push(&mut self, wall_ms: f64, iterations: usize) {
        self.wall_ms.push(wall_ms);
        self.iterations.push(iterations);
    }
    /// True when nothing was recorded (the controller does not optimise).
    pub fn is_empty(&self) -> bool {
        self.wall_ms.is_empty()
    }
}
