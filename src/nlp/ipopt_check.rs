//! Ipopt's own derivative checker (`derivative_test`), run at a given point and parsed.
//!
//! Ipopt prints the checker's findings, one line per suspicious entry marked with `*`, and a
//! summary line ("Derivative checker detected N error(s)." or "No errors detected by
//! derivative checker."). The console stays silent: the log goes to a temporary file opened
//! with `OpenIpoptOutputFile`, which is read and removed afterwards. `max_iter` is 0, so
//! only the check runs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use super::{solve, IpoptOptions, Nlp, SolveControl, SolveError, SolveStatus, StartPoint};

/// Which derivatives Ipopt checks (`derivative_test`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DerivativeTestOrder {
    /// Gradient and Jacobian.
    FirstOrder,
    /// Gradient, Jacobian and the Hessians of objective and constraints.
    SecondOrder,
    /// The Hessians only.
    OnlySecondOrder,
}

impl DerivativeTestOrder {
    fn as_str(self) -> &'static str {
        match self {
            DerivativeTestOrder::FirstOrder => "first-order",
            DerivativeTestOrder::SecondOrder => "second-order",
            DerivativeTestOrder::OnlySecondOrder => "only-second-order",
        }
    }
}

/// Settings of [`ipopt_derivative_test`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpoptDerivativeTest {
    /// What to check.
    pub order: DerivativeTestOrder,
    /// `derivative_test_tol`: relative error above which an entry is flagged.
    pub tol: f64,
    /// `derivative_test_perturbation`: Ipopt's (forward) difference step.
    pub perturbation: f64,
    /// `point_perturbation_radius`: `Some(0.0)` checks exactly at the given point; `None`
    /// keeps Ipopt's default (a random perturbation of radius 10).
    pub point_perturbation_radius: Option<f64>,
    /// `derivative_test_print_all`: also print entries that pass.
    pub print_all: bool,
}

impl Default for IpoptDerivativeTest {
    fn default() -> Self {
        Self {
            order: DerivativeTestOrder::SecondOrder,
            tol: 1e-4,
            perturbation: 1e-8,
            point_perturbation_radius: Some(0.0),
            print_all: false,
        }
    }
}

/// What Ipopt's derivative checker found.
#[derive(Debug, Clone, PartialEq)]
pub struct IpoptDerivativeReport {
    /// Number of errors from Ipopt's summary line.
    pub errors: usize,
    /// The checker's lines marked with `*` (the offending entries), verbatim.
    pub flagged: Vec<String>,
    /// Ipopt's summary line.
    pub summary: String,
    /// Status of the zero-iteration solve (normally an iteration limit).
    pub status: SolveStatus,
}

fn temp_log_path() -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    std::env::temp_dir().join(format!(
        "lbmpc-ipopt-derivative-test-{}-{k}-{nanos}.log",
        std::process::id()
    ))
}

/// Parses the summary line and the `*`-flagged lines out of an Ipopt log.
pub fn parse_derivative_log(log: &str) -> Result<(usize, Vec<String>, String), SolveError> {
    let flagged: Vec<String> = log
        .lines()
        .filter(|l| l.trim_start().starts_with('*'))
        .map(|l| l.trim_end().to_string())
        .collect();
    for line in log.lines().map(str::trim) {
        if line.starts_with("No errors detected by derivative checker") {
            return Ok((0, flagged, line.to_string()));
        }
        if let Some(rest) = line.strip_prefix("Derivative checker detected ") {
            let count = rest.split_whitespace().next().and_then(|w| w.parse().ok());
            return match count {
                Some(n) => Ok((n, flagged, line.to_string())),
                None => Err(SolveError::DerivativeTest {
                    reason: format!("cannot read the error count in {line:?}"),
                }),
            };
        }
    }
    Err(SolveError::DerivativeTest {
        reason: "no derivative-checker summary line in Ipopt's output".to_string(),
    })
}

/// Runs Ipopt's derivative checker on `nlp` at `x` with `options` (plus the test's own
/// settings) and returns the number of errors and the offending lines.
pub fn ipopt_derivative_test(
    nlp: &mut dyn Nlp,
    x: &[f64],
    options: &IpoptOptions,
    test: &IpoptDerivativeTest,
) -> Result<IpoptDerivativeReport, SolveError> {
    let path = temp_log_path();
    let mut opts = options
        .clone()
        .with("derivative_test", test.order.as_str())
        .with("derivative_test_tol", test.tol)
        .with("derivative_test_perturbation", test.perturbation)
        .with(
            "derivative_test_print_all",
            if test.print_all { "yes" } else { "no" },
        )
        .max_iter(0)
        .output_file(&path, 5);
    if let Some(r) = test.point_perturbation_radius {
        opts = opts.with("point_perturbation_radius", r);
    }
    let result = solve(
        nlp,
        &opts,
        &StartPoint::Primal(x.to_vec()),
        SolveControl::new(),
    );
    let log = std::fs::read_to_string(&path);
    // Best effort: a leftover temporary file is harmless.
    let _ = std::fs::remove_file(&path);
    let solution = result?;
    let log = log.map_err(|e| SolveError::DerivativeTest {
        reason: format!("cannot read Ipopt's log {path:?}: {e}"),
    })?;
    let (errors, flagged, summary) = parse_derivative_log(&log)?;
    Ok(IpoptDerivativeReport {
        errors,
        flagged,
        summary,
        status: solution.status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_errors_and_flagged_lines() {
        let log = "Starting derivative checker for first derivatives.\n\n\
            * grad_f[    2] =  1.0e+00    ~  2.0e+00  [ 5.0e-01]\n\
            \n\
            Starting derivative checker for second derivatives.\n\n\
            *             obj_hess[    2,    1] =  1.0e+00 v  ~  0.0e+00  [ 1.0e+00]\n\
            \n\
            Derivative checker detected 2 error(s).\n";
        let (n, flagged, summary) = parse_derivative_log(log).expect("parse");
        assert_eq!(n, 2);
        assert_eq!(flagged.len(), 2);
        assert!(flagged[1].contains("obj_hess"));
        assert_eq!(summary, "Derivative checker detected 2 error(s).");
    }

    #[test]
    fn no_errors_and_missing_summary() {
        let (n, flagged, _) =
            parse_derivative_log("\nNo errors detected by derivative checker.\n").expect("parse");
        assert_eq!((n, flagged.len()), (0, 0));
        assert!(parse_derivative_log("EXIT: Optimal Solution Found.\n").is_err());
    }
}
