//! Interpolation of hourly weather data to any time (docs/design.md §3).
//!
//! Hour h (0-based) covers [3600 h, 3600 (h + 1)) s; the data are treated as periodic
//! over the year (a TMY year wraps onto itself, as EnergyPlus does), so the hour before
//! the first is the last.
//!
//! * Temperatures are point values at the end of their hour: [`HourEndLinear`] is the
//!   piecewise-linear function through (3600 (h + 1), T_h).
//! * Irradiance is the hour's mean: [`HourMeanLinear`] is a continuous piecewise-linear
//!   function with nodes at the hour boundaries and mid-hours whose mean over every hour
//!   is exactly the hour's value, that is ≥ 0 everywhere and 0 throughout every hour whose
//!   value is 0. Boundary value between hours with means G_a and G_b:
//!
//!   ```text
//!   b = min((G_a + G_b)/2, 2 G_a, 2 G_b)      (0 next to a dark hour)
//!   ```
//!
//!   and the mid-hour value follows from the hour mean of the two linear pieces,
//!   G = (b_l + 2 m + b_r)/4, so m = 2 G − (b_l + b_r)/2. The caps b ≤ 2 G on both sides
//!   make m ≥ 0 without clipping or renormalisation, and a boundary next to a zero hour is
//!   0, so dark hours stay dark. Where neighbours are similar the boundary is their average
//!   and the reconstruction is the usual smooth tent; next to sunrise and sunset hours it
//!   becomes a ramp from 0 (e.g. 0, 50, 250 W/m² gives 0 → 50 → 100 in the middle hour),
//!   which puts the first light at the start of the sunrise hour (twilight diffuse light
//!   is real; the facade beam term is gated by the sun's altitude separately).

use crate::weather::calendar::HOUR_S;

/// Hour index (wrapped onto `n` hours) and the fraction of the hour elapsed at `t_s`.
fn hour_and_fraction(t_s: f64, n: usize) -> (usize, f64) {
    let hours = t_s / HOUR_S;
    let h = hours.floor();
    let frac = hours - h;
    ((h as i64).rem_euclid(n as i64) as usize, frac)
}

/// Piecewise-linear interpolation of hour-end point values (temperatures).
#[derive(Debug, Clone, PartialEq)]
pub struct HourEndLinear {
    /// points[h] is the value at t = 3600 (h + 1) s.
    points: Vec<f64>,
}

impl HourEndLinear {
    /// Builds from hour-end values; `None` if empty or any value is not finite.
    pub fn new(points: Vec<f64>) -> Option<Self> {
        (!points.is_empty() && points.iter().all(|v| v.is_finite())).then_some(Self { points })
    }

    /// The hourly point values the function passes through.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Value at `t_s` (NaN for a non-finite time).
    pub fn at(&self, t_s: f64) -> f64 {
        if !t_s.is_finite() {
            return f64::NAN;
        }
        let n = self.points.len();
        let (h, f) = hour_and_fraction(t_s, n);
        let start = self.points[(h + n - 1) % n]; // value at the start of hour h
        let end = self.points[h];
        start + f * (end - start)
    }
}

/// Mean-preserving, non-negative, continuous piecewise-linear reconstruction of hour means
/// (irradiance); see the module documentation for the construction.
#[derive(Debug, Clone, PartialEq)]
pub struct HourMeanLinear {
    /// The hour means G_h.
    means: Vec<f64>,
    /// boundary[h]: value at the end of hour h (t = 3600 (h + 1)).
    boundary: Vec<f64>,
    /// mid[h]: value at the middle of hour h.
    mid: Vec<f64>,
}

impl HourMeanLinear {
    /// Builds from hour means; `None` if empty or any mean is negative or not finite.
    pub fn new(means: Vec<f64>) -> Option<Self> {
        if means.is_empty() || means.iter().any(|g| !g.is_finite() || *g < 0.0) {
            return None;
        }
        let n = means.len();
        let boundary: Vec<f64> = (0..n)
            .map(|h| {
                let (a, b) = (means[h], means[(h + 1) % n]);
                (0.5 * (a + b)).min(2.0 * a).min(2.0 * b)
            })
            .collect();
        let mid = (0..n)
            .map(|h| {
                let left = boundary[(h + n - 1) % n];
                // ≥ 0 analytically (left, right ≤ 2 G); max() only removes round-off.
                (2.0 * means[h] - 0.5 * (left + boundary[h])).max(0.0)
            })
            .collect();
        Some(Self {
            means,
            boundary,
            mid,
        })
    }

    /// The hour means the reconstruction preserves.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Value at `t_s` (NaN for a non-finite time).
    pub fn at(&self, t_s: f64) -> f64 {
        if !t_s.is_finite() {
            return f64::NAN;
        }
        let n = self.means.len();
        let (h, f) = hour_and_fraction(t_s, n);
        let left = self.boundary[(h + n - 1) % n];
        let mid = self.mid[h];
        if f < 0.5 {
            left + 2.0 * f * (mid - left)
        } else {
            mid + (2.0 * f - 1.0) * (self.boundary[h] - mid)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact hour mean of a piecewise-linear function with nodes at 0, ½, 1 of the hour.
    fn hour_mean(r: &HourMeanLinear, h: usize) -> f64 {
        let t0 = h as f64 * HOUR_S;
        let (a, m, b) = (
            r.at(t0),
            r.at(t0 + 0.5 * HOUR_S),
            r.at(t0 + HOUR_S - 1e-9 * HOUR_S),
        );
        (a + 2.0 * m + b) / 4.0
    }

    #[test]
    fn sunrise_ramp_and_tent() {
        let r = HourMeanLinear::new(vec![0.0, 50.0, 250.0, 0.0]).unwrap();
        assert_eq!(r.at(HOUR_S), 0.0);
        assert!((r.at(1.5 * HOUR_S) - 50.0).abs() < 1e-12);
        assert!((r.at(2.0 * HOUR_S) - 100.0).abs() < 1e-12);
        for h in 0..4 {
            assert!((hour_mean(&r, h) - r.means()[h]).abs() < 1e-6);
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert!(HourMeanLinear::new(vec![]).is_none());
        assert!(HourMeanLinear::new(vec![1.0, -1.0]).is_none());
        assert!(HourEndLinear::new(vec![f64::NAN]).is_none());
    }
}
