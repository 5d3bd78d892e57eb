//! Forward simulation of the learned model over K samples: on each interval the discrete
//! map gives xd_{k+1} from sample-k quantities, then the zone ODE is integrated by RK4 with
//! the same right-hand side the collocation uses (τ = t/Δt, T_sh held as configured). Used
//! for initial guesses (MPC cold start) and tests of the transcription.

use super::LearnedModel;
use thiserror::Error;

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimulationError {
    /// A vector has the wrong length.
    #[error("learned simulation: {field} has length {got}, expected {expected}")]
    Length {
        /// Which argument (e.g. `inputs[3]`).
        field: String,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// Fewer disturbance samples than input samples.
    #[error("learned simulation: {got} disturbance samples for {needed} input samples")]
    TooFewDisturbances {
        /// Input samples K.
        needed: usize,
        /// Disturbance samples given.
        got: usize,
    },
    /// dt_s not finite and positive, or zero substeps.
    #[error("learned simulation: dt_s = {dt_s} and substeps = {substeps} must be > 0")]
    Step {
        /// Sample time, s.
        dt_s: f64,
        /// RK4 steps per sample.
        substeps: usize,
    },
    /// The state left the finite numbers (e.g. a parameter C ≤ 0 or NaN data).
    #[error("learned simulation: non-finite state at sample {sample}")]
    NonFinite {
        /// Sample index at which it appeared.
        sample: usize,
    },
}

/// States at the sample nodes 0..=K.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedTrajectory {
    /// Zone temperatures T_z per node, °C (K + 1 rows of n).
    pub xc: Vec<Vec<f64>>,
    /// [T_sc, T_sh (n)] per node, °C (K + 1 rows of n + 1).
    pub xd: Vec<Vec<f64>>,
}

fn check_len(
    field: impl Fn() -> String,
    got: usize,
    expected: usize,
) -> Result<(), SimulationError> {
    if got == expected {
        Ok(())
    } else {
        Err(SimulationError::Length {
            field: field(),
            expected,
            got,
        })
    }
}

impl LearnedModel {
    /// Simulates K = `inputs.len()` samples of Δt = `dt_s` from (xc0, xd0) with parameters
    /// `p`; `disturbances[k]` = [T_amb, η, Q_occ (n)] holds over interval k (extra entries
    /// are ignored). `substeps` RK4 steps per sample (20 gives 15 s steps at Δt = 300 s).
    #[allow(clippy::too_many_arguments)]
    pub fn simulate<U: AsRef<[f64]>, D: AsRef<[f64]>>(
        &self,
        p: &[f64],
        xc0: &[f64],
        xd0: &[f64],
        inputs: &[U],
        disturbances: &[D],
        dt_s: f64,
        substeps: usize,
    ) -> Result<LearnedTrajectory, SimulationError> {
        let (n, nxd, nu, nd, np) = (
            self.n_xc(),
            self.n_xd(),
            self.n_u(),
            self.n_d(),
            self.n_params(),
        );
        check_len(|| "p".into(), p.len(), np)?;
        check_len(|| "xc0".into(), xc0.len(), n)?;
        check_len(|| "xd0".into(), xd0.len(), nxd)?;
        let k_samples = inputs.len();
        if disturbances.len() < k_samples {
            return Err(SimulationError::TooFewDisturbances {
                needed: k_samples,
                got: disturbances.len(),
            });
        }
        for (k, u) in inputs.iter().enumerate() {
            check_len(|| format!("inputs[{k}]"), u.as_ref().len(), nu)?;
        }
        for (k, d) in disturbances.iter().take(k_samples).enumerate() {
            check_len(|| format!("disturbances[{k}]"), d.as_ref().len(), nd)?;
        }
        if !(dt_s.is_finite() && dt_s > 0.0) || substeps == 0 {
            return Err(SimulationError::Step { dt_s, substeps });
        }

        // The one forward integrator of the transcription, on this model's own maps.
        let inputs: Vec<Vec<f64>> = inputs.iter().map(|u| u.as_ref().to_vec()).collect();
        let dist: Vec<Vec<f64>> = disturbances
            .iter()
            .take(k_samples)
            .map(|d| d.as_ref().to_vec())
            .collect();
        let t = crate::transcription::simulate(
            self,
            xc0,
            xd0,
            &inputs,
            p,
            &dist,
            dt_s,
            &[1.0],
            substeps,
        );
        if let Some(sample) = (0..k_samples).find(|&k| {
            t.xc[k + 1]
                .iter()
                .chain(&t.xd[k + 1])
                .any(|v| !v.is_finite())
        }) {
            return Err(SimulationError::NonFinite { sample });
        }
        let traj = LearnedTrajectory { xc: t.xc, xd: t.xd };
        Ok(traj)
    }
}
