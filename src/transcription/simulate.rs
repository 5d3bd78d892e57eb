//! Forward simulation of any `CollocationModel` with the inputs given, for initial guesses
//! (MPC cold starts, MHE initial windows) and for open-loop predictions.

use super::model::CollocationModel;

/// A simulated trajectory on sample nodes and collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Continuous states at nodes 0..=K.
    pub xc: Vec<Vec<f64>>,
    /// Discrete states at nodes 0..=K.
    pub xd: Vec<Vec<f64>>,
    /// Continuous states at the collocation points τ_1..τ_d of each interval
    /// (`points[k][j-1]`), when simulated with `simulate` and collocation times.
    pub points: Vec<Vec<Vec<f64>>>,
}

/// Most RK4 steps per gap that a model's stability bound can ask for (a 1.2 s step on a
/// 300 s sample of one gap; the stiffest identified model seen needed about 10 s).
pub const MAX_STABILITY_SUBSTEPS: usize = 256;

/// Most RK4 steps per gap that `rk4_substeps` returns: with the sample time at most
/// `SAMPLE_TIME_RANGE_S`'s one hour and 1 s steps, no legitimate caller needs more, and
/// absurd arguments (a step of 1e-300 s) must give a bounded loop, not an endless one.
pub const MAX_SUBSTEPS: usize = 4096;

/// Sample times Δt that the MPC, the MHE and the transcription accept, s: a supervisory
/// controller samples every few minutes (5 min here); outside 1 s..1 h the starting-point
/// simulations and the PI plant's 30 s steps stop making sense.
pub const SAMPLE_TIME_RANGE_S: std::ops::RangeInclusive<f64> = 1.0..=3600.0;

/// RK4 steps between consecutive `taus` (fractions of a sample of `dt_s`, from 0) so that
/// no step is longer than `max_step_s`, and at least `min_substeps`; at most `MAX_SUBSTEPS`. The step must not grow
/// with the gaps between collocation points: at d = 1 (one gap of a whole sample) 4 steps of
/// 75 s made RK4 diverge on an identified model that d = 4's ≤ 29 s steps integrate.
pub fn rk4_substeps(taus: &[f64], dt_s: f64, max_step_s: f64, min_substeps: usize) -> usize {
    let max_gap = taus
        .iter()
        .scan(0.0, |prev, &t| {
            let gap = t - *prev;
            *prev = t;
            Some(gap)
        })
        .fold(0.0, f64::max);
    let needed = (max_gap * dt_s / max_step_s).ceil();
    // `as usize` saturates (and maps NaN to 0), so the cap bounds every input.
    (needed as usize).max(min_substeps).clamp(1, MAX_SUBSTEPS)
}

/// Simulates K = `inputs.len()` intervals of length `dt_s` from (xc0, xd0).
///
/// The discrete map gives x_d,k+1 first (it depends on node-k quantities only), then the
/// continuous states are integrated with classic RK4, `substeps` steps between consecutive
/// times of `taus` (the collocation points, ending at 1), with the right-hand side's
/// first-order hold over [x_d,k, x_d,k+1]. `dist[k]` is the disturbance vector of node k
/// (K+1 of them).
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    model: &dyn CollocationModel,
    xc0: &[f64],
    xd0: &[f64],
    inputs: &[Vec<f64>],
    params: &[f64],
    dist: &[Vec<f64>],
    dt_s: f64,
    taus: &[f64],
    substeps: usize,
) -> Trajectory {
    let dims = model.dims();
    let (n_xc, n_xd, n_u, n_p) = (dims.n_xc, dims.n_xd, dims.n_u, dims.n_p);
    // A stiff parameter set (e.g. a tiny capacitance on a large conductance) needs shorter
    // steps than the caller's: take as many as the model's stability bound asks.
    // At most MAX_STABILITY_SUBSTEPS per gap: absurd parameters (a fuzzed C of 1e-300)
    // must not turn a starting point into an endless loop; they may diverge instead.
    let substeps = match model.stable_step_s(params) {
        Some(h_max) if h_max > 0.0 => {
            substeps.max(rk4_substeps(taus, dt_s, h_max, 1).min(MAX_STABILITY_SUBSTEPS))
        }
        _ => substeps,
    };
    let rhs = model.rhs();
    let discrete = model.discrete();
    let mut xc = vec![xc0.to_vec()];
    let mut xd = vec![xd0.to_vec()];
    let mut points = Vec::with_capacity(inputs.len());
    let mut z = vec![0.0; n_xc + 2 * n_xd + n_u + n_p];
    let mut c = vec![0.0; dims.n_d + 1];
    let mut zd = vec![0.0; n_xc + n_xd + n_u + n_p];
    let (mut k1, mut k2, mut k3, mut k4) = (
        vec![0.0; n_xc],
        vec![0.0; n_xc],
        vec![0.0; n_xc],
        vec![0.0; n_xc],
    );
    let mut tmp = vec![0.0; n_xc];
    for (k, u) in inputs.iter().enumerate() {
        let xk = xc[k].clone();
        let xdk = xd[k].clone();
        let mut xdk1 = vec![0.0; n_xd];
        if let Some(f) = &discrete {
            zd[..n_xc].copy_from_slice(&xk);
            zd[n_xc..n_xc + n_xd].copy_from_slice(&xdk);
            zd[n_xc + n_xd..n_xc + n_xd + n_u].copy_from_slice(u);
            zd[n_xc + n_xd + n_u..].copy_from_slice(params);
            f.eval(&zd, &dist[k], &mut xdk1);
        }
        z[n_xc..n_xc + n_xd].copy_from_slice(&xdk);
        z[n_xc + n_xd..n_xc + 2 * n_xd].copy_from_slice(&xdk1);
        z[n_xc + 2 * n_xd..n_xc + 2 * n_xd + n_u].copy_from_slice(u);
        z[n_xc + 2 * n_xd + n_u..].copy_from_slice(params);
        c[..dims.n_d].copy_from_slice(&dist[k]);
        let mut eval = |x: &[f64], tau: f64, out: &mut [f64]| {
            z[..n_xc].copy_from_slice(x);
            c[dims.n_d] = tau;
            rhs.eval(&z, &c, out);
        };
        let mut x = xk;
        let mut tau0 = 0.0;
        let mut pts = Vec::with_capacity(taus.len());
        for &tau1 in taus {
            let h_tau = (tau1 - tau0) / substeps as f64;
            let h = h_tau * dt_s;
            for s in 0..substeps {
                let t = tau0 + s as f64 * h_tau;
                eval(&x, t, &mut k1);
                for i in 0..n_xc {
                    tmp[i] = x[i] + 0.5 * h * k1[i];
                }
                eval(&tmp, t + 0.5 * h_tau, &mut k2);
                for i in 0..n_xc {
                    tmp[i] = x[i] + 0.5 * h * k2[i];
                }
                eval(&tmp, t + 0.5 * h_tau, &mut k3);
                for i in 0..n_xc {
                    tmp[i] = x[i] + h * k3[i];
                }
                eval(&tmp, t + h_tau, &mut k4);
                for i in 0..n_xc {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            pts.push(x.clone());
            tau0 = tau1;
        }
        points.push(pts);
        xc.push(x);
        xd.push(xdk1);
    }
    Trajectory { xc, xd, points }
}

#[cfg(test)]
mod tests {
    use super::{rk4_substeps, MAX_SUBSTEPS};
    use crate::collocation::Radau;

    #[test]
    fn absurd_arguments_give_a_bounded_number_of_substeps() {
        // A fuzzed instance with dt_s = 1e300 once looped without end here.
        assert_eq!(rk4_substeps(&[1.0], 1e300, 30.0, 4), MAX_SUBSTEPS);
        assert_eq!(rk4_substeps(&[1.0], 300.0, 0.0, 4), MAX_SUBSTEPS);
        assert_eq!(rk4_substeps(&[1.0], 300.0, 1e-300, 4), MAX_SUBSTEPS);
        assert_eq!(rk4_substeps(&[1.0], f64::NAN, 30.0, 4), 4);
        assert_eq!(rk4_substeps(&[1.0], 300.0, 30.0, usize::MAX), MAX_SUBSTEPS);
    }

    #[test]
    fn substeps_cap_the_rk4_step_whatever_the_degree() {
        let dt_s = 300.0;
        for d in 1..=5 {
            let taus = Radau::new(d).unwrap().tau[1..].to_vec();
            let m = rk4_substeps(&taus, dt_s, 30.0, 4);
            let longest = taus
                .iter()
                .scan(0.0, |p, &t| {
                    let g = t - *p;
                    *p = t;
                    Some(g * dt_s / m as f64)
                })
                .fold(0.0, f64::max);
            assert!(
                longest <= 30.0 + 1e-9 && m >= 4,
                "d = {d}: {m} steps of {longest} s"
            );
        }
        // d = 1: one gap of a whole sample, 10 steps of 30 s (4 of 75 s diverged).
        assert_eq!(rk4_substeps(&[1.0], dt_s, 30.0, 4), 10);
        // d = 4 (the default) keeps its 4 steps: its longest gap is 114 s.
        let taus = Radau::new(4).unwrap().tau[1..].to_vec();
        assert_eq!(rk4_substeps(&taus, dt_s, 30.0, 4), 4);
    }
}
