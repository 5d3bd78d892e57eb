//! How a solve ended: Ipopt's return codes grouped by what the caller should do next.

use ipopt_sys::ApplicationReturnStatus as Code;

/// Which limit stopped the solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// `max_iter` reached (code -1).
    Iterations,
    /// Ipopt's `max_cpu_time` reached (code -4); this counts process CPU time.
    CpuTime,
    /// The wall-clock deadline of [`SolveControl`](super::SolveControl) passed; Ipopt saw a
    /// user stop (code 5) that this layer requested.
    Deadline,
}

/// Why Ipopt gave up on the iteration without a limit being reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stall {
    /// Search direction became too small (code 3); often at a point close to optimal.
    SearchDirectionTooSmall,
    /// Iterates diverged (code 4), usually an unbounded problem.
    DivergingIterates,
    /// The feasibility restoration phase failed (code -2).
    RestorationFailed,
    /// The step computation failed (code -3), e.g. a singular KKT system.
    StepComputation,
}

/// Outcome of a solve. The raw Ipopt code is kept beside it in
/// [`Solution::ipopt_code`](super::Solution::ipopt_code).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Converged to the requested tolerance (code 0).
    Solved,
    /// Converged to the acceptable tolerance only (code 1).
    SolvedToAcceptableLevel,
    /// A square problem's feasible point was found (code 6).
    FeasiblePointFound,
    /// Ipopt converged to a point of local infeasibility (code 2).
    Infeasible,
    /// An iteration, CPU-time or wall-clock limit stopped the solve.
    LimitReached(Limit),
    /// The per-solve intermediate callback returned false (code 5).
    UserStop,
    /// The iteration stalled or failed numerically.
    Stalled(Stall),
    /// A function or derivative could not be evaluated (code -13, invalid number), with the
    /// failing callbacks recorded in [`Solution::eval_failures`](super::Solution).
    EvaluationError,
    /// Ipopt rejected the problem (codes -10 not enough degrees of freedom, -11 invalid
    /// problem definition).
    InvalidProblem,
    /// Ipopt rejected an option during initialisation (code -12).
    InvalidOption,
    /// Ipopt failed internally (codes -100 unrecoverable exception, -101 non-Ipopt
    /// exception, -102 insufficient memory, -199 internal error).
    InternalError,
    /// A code this binding does not know.
    Unknown,
}

impl SolveStatus {
    /// Groups Ipopt's `code`; `deadline_hit` says that a user stop was the deadline's.
    pub fn from_ipopt(code: i32, deadline_hit: bool) -> Self {
        match code {
            Code::Solve_Succeeded => SolveStatus::Solved,
            Code::Solved_To_Acceptable_Level => SolveStatus::SolvedToAcceptableLevel,
            Code::Feasible_Point_Found => SolveStatus::FeasiblePointFound,
            Code::Infeasible_Problem_Detected => SolveStatus::Infeasible,
            Code::Search_Direction_Becomes_Too_Small => {
                SolveStatus::Stalled(Stall::SearchDirectionTooSmall)
            }
            Code::Diverging_Iterates => SolveStatus::Stalled(Stall::DivergingIterates),
            Code::User_Requested_Stop if deadline_hit => SolveStatus::LimitReached(Limit::Deadline),
            Code::User_Requested_Stop => SolveStatus::UserStop,
            Code::Maximum_Iterations_Exceeded => SolveStatus::LimitReached(Limit::Iterations),
            Code::Restoration_Failed => SolveStatus::Stalled(Stall::RestorationFailed),
            Code::Error_In_Step_Computation => SolveStatus::Stalled(Stall::StepComputation),
            Code::Maximum_CpuTime_Exceeded => SolveStatus::LimitReached(Limit::CpuTime),
            Code::Not_Enough_Degrees_Of_Freedom | Code::Invalid_Problem_Definition => {
                SolveStatus::InvalidProblem
            }
            Code::Invalid_Option => SolveStatus::InvalidOption,
            Code::Invalid_Number_Detected => SolveStatus::EvaluationError,
            Code::Unrecoverable_Exception
            | Code::NonIpopt_Exception_Thrown
            | Code::Insufficient_Memory
            | Code::Internal_Error => SolveStatus::InternalError,
            _ => SolveStatus::Unknown,
        }
    }

    /// True for a point that satisfies Ipopt's (possibly acceptable) optimality test, or a
    /// square problem's feasible point: the result may be applied.
    pub fn is_success(self) -> bool {
        matches!(
            self,
            SolveStatus::Solved
                | SolveStatus::SolvedToAcceptableLevel
                | SolveStatus::FeasiblePointFound
        )
    }
}

impl std::fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            SolveStatus::Solved => "solved",
            SolveStatus::SolvedToAcceptableLevel => "solved to acceptable level",
            SolveStatus::FeasiblePointFound => "feasible point found",
            SolveStatus::Infeasible => "locally infeasible",
            SolveStatus::LimitReached(Limit::Iterations) => "iteration limit reached",
            SolveStatus::LimitReached(Limit::CpuTime) => "CPU-time limit reached",
            SolveStatus::LimitReached(Limit::Deadline) => "wall-clock deadline reached",
            SolveStatus::UserStop => "stopped by the intermediate callback",
            SolveStatus::Stalled(Stall::SearchDirectionTooSmall) => {
                "search direction became too small"
            }
            SolveStatus::Stalled(Stall::DivergingIterates) => "diverging iterates",
            SolveStatus::Stalled(Stall::RestorationFailed) => "restoration failed",
            SolveStatus::Stalled(Stall::StepComputation) => "error in step computation",
            SolveStatus::EvaluationError => "evaluation error (invalid number)",
            SolveStatus::InvalidProblem => "invalid problem",
            SolveStatus::InvalidOption => "invalid option",
            SolveStatus::InternalError => "Ipopt internal error",
            SolveStatus::Unknown => "unknown Ipopt return code",
        };
        f.write_str(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_ipopt_code_has_a_group() {
        let known = [
            0, 1, 2, 3, 4, 5, 6, -1, -2, -3, -4, -10, -11, -12, -13, -100, -101, -102, -199,
        ];
        for code in known {
            assert_ne!(
                SolveStatus::from_ipopt(code, false),
                SolveStatus::Unknown,
                "{code}"
            );
        }
        assert_eq!(SolveStatus::from_ipopt(42, false), SolveStatus::Unknown);
        assert_eq!(SolveStatus::from_ipopt(-7, true), SolveStatus::Unknown);
    }

    #[test]
    fn a_deadline_stop_is_not_a_user_stop() {
        assert_eq!(SolveStatus::from_ipopt(5, false), SolveStatus::UserStop);
        assert_eq!(
            SolveStatus::from_ipopt(5, true),
            SolveStatus::LimitReached(Limit::Deadline)
        );
        // Only a user stop can be the deadline's.
        assert_eq!(SolveStatus::from_ipopt(0, true), SolveStatus::Solved);
    }

    #[test]
    fn success_means_usable() {
        assert!(SolveStatus::Solved.is_success());
        assert!(SolveStatus::SolvedToAcceptableLevel.is_success());
        assert!(!SolveStatus::Infeasible.is_success());
        assert!(!SolveStatus::LimitReached(Limit::Iterations).is_success());
    }
}
