//! Typed Ipopt options with silent, reproducible defaults and pass-through by name.
//!
//! Every solve creates a fresh Ipopt problem and applies these options to it, so one solve
//! never inherits option state from another. The defaults make Ipopt silent (`print_level`
//! 0, `sb` yes) and stop a stray `ipopt.opt` in the working directory from changing a solve
//! (`option_file_name` ""). Ipopt itself checks names, types and ranges when the options
//! are applied; a rejection comes back as [`SolveError::Option`](super::SolveError::Option)
//! naming the option.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU8, Ordering};

/// Infinite-bound threshold Ipopt uses by default (`nlp_upper_bound_inf`): bounds at or
/// beyond ±1e19 are treated as absent.
pub const IPOPT_DEFAULT_BOUND_INF: f64 = 1e19;

/// Option names the solver sets itself from the kind of start point; a value given here
/// is rejected at solve time, because `warm_start_init_point yes` without multipliers makes
/// Ipopt 3.11 fail with code -100.
pub const SOLVER_OWNED_OPTIONS: &[&str] = &["warm_start_init_point"];

/// The value of one Ipopt option; Ipopt distinguishes the three kinds strictly (and so does
/// the JSON form, e.g. `{"num": 1e-6}`, `{"int": 500}`, `{"str": "yes"}`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptionValue {
    /// A string option (`AddIpoptStrOption`).
    Str(String),
    /// A real option (`AddIpoptNumOption`).
    Num(f64),
    /// An integer option (`AddIpoptIntOption`).
    Int(i32),
}

impl std::fmt::Display for OptionValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OptionValue::Str(s) => write!(f, "\"{s}\""),
            OptionValue::Num(v) => write!(f, "{v:e}"),
            OptionValue::Int(v) => write!(f, "{v}"),
        }
    }
}

impl From<&str> for OptionValue {
    fn from(v: &str) -> Self {
        OptionValue::Str(v.to_string())
    }
}

impl From<String> for OptionValue {
    fn from(v: String) -> Self {
        OptionValue::Str(v)
    }
}

impl From<f64> for OptionValue {
    fn from(v: f64) -> Self {
        OptionValue::Num(v)
    }
}

impl From<i32> for OptionValue {
    fn from(v: i32) -> Self {
        OptionValue::Int(v)
    }
}

impl OptionValue {
    /// Parses a command-line `NAME=VALUE`: the value is an integer if it reads as one, else
    /// a number, else a string (so a real option needs a decimal point or an exponent,
    /// `tol=1e-8`, `bound_push=1.0`). Ipopt checks the name and the type when the solve
    /// starts; here only the shape is checked.
    pub fn parse_assignment(s: &str) -> Result<(String, OptionValue), String> {
        let (name, value) = s
            .split_once('=')
            .filter(|(n, v)| !n.trim().is_empty() && !v.trim().is_empty())
            .ok_or_else(|| format!("`{s}` is not NAME=VALUE"))?;
        let (name, value) = (name.trim(), value.trim());
        let value = if let Ok(i) = value.parse::<i32>() {
            OptionValue::Int(i)
        } else if let Ok(x) = value.parse::<f64>() {
            OptionValue::Num(x)
        } else {
            OptionValue::Str(value.to_string())
        };
        Ok((name.to_string(), value))
    }
}

/// Barrier-parameter update strategy (`mu_strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MuStrategy {
    /// Fiacco-McCormick monotone decrease (Ipopt's default).
    Monotone,
    /// Adaptive update; often fewer iterations on well-scaled problems.
    Adaptive,
}

impl MuStrategy {
    fn as_str(self) -> &'static str {
        match self {
            MuStrategy::Monotone => "monotone",
            MuStrategy::Adaptive => "adaptive",
        }
    }
}

/// Sparse symmetric indefinite linear solver (`linear_solver`). Debian's Ipopt ships MUMPS
/// only; the HSL names are here for builds or machines that have them (Ipopt rejects them
/// otherwise), and [`RustLdl`](Self::RustLdl) is this crate's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LinearSolver {
    /// MUMPS (sequential in Debian's build); Ipopt's default there.
    Mumps,
    /// This crate's sparse LDLᵀ ([`ldl::SparseLdl`](super::ldl::SparseLdl), on faer),
    /// registered in the MA27 slot of Ipopt's HSL loader: Ipopt runs with `linear_solver
    /// ma27` (its log says "ma27") and needs no HSL library. Because the slot is taken,
    /// `ma27` in this crate always means this solver, never HSL's MA27.
    RustLdl,
    /// HSL MA57 (from `libhsl.so`).
    Ma57,
    /// HSL MA86 (from `libhsl.so`).
    Ma86,
    /// HSL MA97 (from `libhsl.so`).
    Ma97,
    /// Pardiso.
    Pardiso,
}

impl LinearSolver {
    /// Every variant, in declaration order.
    pub const ALL: [LinearSolver; 6] = [
        LinearSolver::Mumps,
        LinearSolver::RustLdl,
        LinearSolver::Ma57,
        LinearSolver::Ma86,
        LinearSolver::Ma97,
        LinearSolver::Pardiso,
    ];

    /// The value of Ipopt's `linear_solver` option that selects it.
    pub fn ipopt_name(self) -> &'static str {
        match self {
            LinearSolver::Mumps => "mumps",
            LinearSolver::RustLdl => "ma27",
            LinearSolver::Ma57 => "ma57",
            LinearSolver::Ma86 => "ma86",
            LinearSolver::Ma97 => "ma97",
            LinearSolver::Pardiso => "pardiso",
        }
    }

    /// The solver a `linear_solver` value selects (`ma27` is [`RustLdl`](Self::RustLdl));
    /// case-insensitive, as Ipopt reads string options.
    pub fn from_ipopt_name(name: &str) -> Option<LinearSolver> {
        Self::ALL
            .into_iter()
            .find(|s| s.ipopt_name().eq_ignore_ascii_case(name))
    }

    /// The solver of every solve whose options leave `linear_solver` unset: [`RustLdl`]
    /// unless [`set_default`](Self::set_default) chose another for this process.
    ///
    /// [`RustLdl`]: Self::RustLdl
    pub fn default_for_process() -> LinearSolver {
        Self::ALL[DEFAULT_LINEAR_SOLVER.load(Ordering::Relaxed) as usize]
    }

    /// Makes `self` the solver of every later solve whose options leave `linear_solver`
    /// unset, in this process (a command line's `--linear-solver`; options that name a
    /// solver are not affected).
    pub fn set_default(self) {
        let index = Self::ALL.iter().position(|&s| s == self).unwrap_or(0);
        DEFAULT_LINEAR_SOLVER.store(index as u8, Ordering::Relaxed);
    }

    /// Ipopt options this solver needs with it, applied unless the options set them.
    /// [`RustLdl`](Self::RustLdl) does not pivot, so a zero constraint block costs it a
    /// factorisation that it must report singular before Ipopt adds its regularisation
    /// δ_c; `perturb_always_cd yes` adds δ_c (1e-8·μ^¼, vanishing with μ) from the start.
    /// On the EXMPC instances this halved the factorisations of warm solves, at the same
    /// optimum. It also refines every solve against the unperturbed matrix to a few ulps
    /// itself, so Ipopt's own compulsory refinement step (`min_refinement_steps` 1, a
    /// second solve per iteration that MUMPS needs) is dropped: `min_refinement_steps 0`
    /// keeps Ipopt's residual test (it still refines above `residual_ratio_max`) and
    /// halved the solves at the same iterations (docs/benchmarks.md).
    pub fn companion_options(self) -> Vec<(&'static str, OptionValue)> {
        match self {
            LinearSolver::RustLdl => vec![
                ("perturb_always_cd", "yes".into()),
                ("min_refinement_steps", OptionValue::Int(0)),
            ],
            _ => Vec::new(),
        }
    }

    /// Its name on this crate's command lines and in reports: `mumps`, `rust-ldl`, `ma57`,
    /// `ma86`, `ma97`, `pardiso`.
    pub fn name(self) -> &'static str {
        match self {
            LinearSolver::RustLdl => "rust-ldl",
            other => other.ipopt_name(),
        }
    }
}

impl std::fmt::Display for LinearSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LinearSolver {
    type Err = String;

    /// Parses [`name`](Self::name) (`mumps`, `rust-ldl`, ...).
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                format!("unknown linear solver `{s}` (one of {})", names.join(", "))
            })
    }
}

/// Index into [`LinearSolver::ALL`] of the process default (1: `RustLdl`).
static DEFAULT_LINEAR_SOLVER: AtomicU8 = AtomicU8::new(1);

/// Source of the Lagrangian Hessian (`hessian_approximation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HessianApproximation {
    /// The analytic Hessian from `Nlp::hessian_values` (default).
    Exact,
    /// L-BFGS; `Nlp::hessian_values` is then never called.
    LimitedMemory,
}

impl HessianApproximation {
    fn as_str(self) -> &'static str {
        match self {
            HessianApproximation::Exact => "exact",
            HessianApproximation::LimitedMemory => "limited-memory",
        }
    }
}

/// How a warm start (primal point and all multipliers) is pushed into the interior.
///
/// Ipopt's defaults (bound push 1e-3, μ 0.1) move a good warm start far from the previous
/// optimum; a warm start wants small pushes and a small initial barrier parameter. These
/// are applied only to solves started from a [`WarmStart`](super::WarmStart), after the
/// pass-through options, so they win over a cold-start `mu_init`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WarmStartOptions {
    /// `warm_start_bound_push` and `warm_start_slack_bound_push`.
    pub bound_push: f64,
    /// `warm_start_bound_frac` and `warm_start_slack_bound_frac`.
    pub bound_frac: f64,
    /// `warm_start_mult_bound_push`: smallest bound multiplier accepted from the start.
    pub mult_bound_push: f64,
    /// `mu_init` for warm solves; `None` keeps the cold-start value.
    pub mu_init: Option<f64>,
}

impl Default for WarmStartOptions {
    fn default() -> Self {
        Self {
            bound_push: 1e-8,
            bound_frac: 1e-8,
            mult_bound_push: 1e-8,
            mu_init: Some(1e-6),
        }
    }
}

/// An Ipopt output file (`OpenIpoptOutputFile`) with its own print level, for debugging and
/// for parsing Ipopt's derivative checker; the console stays silent.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputFile {
    /// Path of the file (overwritten).
    pub path: PathBuf,
    /// Ipopt print level of the file, 0-12.
    pub print_level: i32,
}

/// Ipopt options for one solver: an ordered list of (name, value) plus warm-start settings.
/// Serialised (for problem instances) without the debugging output file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IpoptOptions {
    entries: Vec<(String, OptionValue)>,
    warm_start: WarmStartOptions,
    #[serde(skip)]
    output_file: Option<OutputFile>,
}

impl Default for IpoptOptions {
    fn default() -> Self {
        Self::new()
    }
}

impl IpoptOptions {
    /// Silent defaults: `print_level` 0, `sb` yes, `option_file_name` "".
    pub fn new() -> Self {
        let mut o = Self {
            entries: Vec::new(),
            warm_start: WarmStartOptions::default(),
            output_file: None,
        };
        o.set("print_level", 0);
        o.set("sb", "yes");
        o.set("option_file_name", "");
        o
    }

    /// Sets (or replaces) an option by Ipopt name; the value's kind picks the Ipopt call.
    pub fn set(&mut self, name: &str, value: impl Into<OptionValue>) -> &mut Self {
        let value = value.into();
        match self.entries.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
        self
    }

    /// Sets (or replaces) each of `entries` in order, as [`set`](Self::set) would: options
    /// from the command line or another option set, on top of these.
    pub fn set_all(&mut self, entries: &[(String, OptionValue)]) -> &mut Self {
        for (name, value) in entries {
            self.set(name, value.clone());
        }
        self
    }

    /// Builder form of [`set`](Self::set): any Ipopt option by name.
    pub fn with(mut self, name: &str, value: impl Into<OptionValue>) -> Self {
        self.set(name, value);
        self
    }

    /// Builder: a string option by name.
    pub fn str_option(self, name: &str, value: &str) -> Self {
        self.with(name, value)
    }

    /// Builder: a real option by name.
    pub fn num_option(self, name: &str, value: f64) -> Self {
        self.with(name, value)
    }

    /// Builder: an integer option by name.
    pub fn int_option(self, name: &str, value: i32) -> Self {
        self.with(name, value)
    }

    /// The value set for `name`, if any.
    pub fn get(&self, name: &str) -> Option<&OptionValue> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// Removes an option so that Ipopt's default applies.
    pub fn remove(&mut self, name: &str) -> Option<OptionValue> {
        let i = self.entries.iter().position(|(n, _)| n == name)?;
        Some(self.entries.remove(i).1)
    }

    /// All options in the order they are applied.
    pub fn entries(&self) -> &[(String, OptionValue)] {
        &self.entries
    }

    /// Desired relative convergence tolerance (`tol`).
    pub fn tol(self, v: f64) -> Self {
        self.with("tol", v)
    }

    /// Tolerance for "solved to acceptable level" (`acceptable_tol`).
    pub fn acceptable_tol(self, v: f64) -> Self {
        self.with("acceptable_tol", v)
    }

    /// Consecutive acceptable iterations before stopping there (`acceptable_iter`).
    pub fn acceptable_iter(self, v: u32) -> Self {
        self.with("acceptable_iter", saturate(v))
    }

    /// Absolute constraint-violation tolerance (`constr_viol_tol`).
    pub fn constr_viol_tol(self, v: f64) -> Self {
        self.with("constr_viol_tol", v)
    }

    /// Iteration limit (`max_iter`).
    pub fn max_iter(self, v: u32) -> Self {
        self.with("max_iter", saturate(v))
    }

    /// Initial barrier parameter (`mu_init`) of cold solves.
    pub fn mu_init(self, v: f64) -> Self {
        self.with("mu_init", v)
    }

    /// Barrier update strategy (`mu_strategy`).
    pub fn mu_strategy(self, v: MuStrategy) -> Self {
        self.with("mu_strategy", v.as_str())
    }

    /// Linear solver (`linear_solver`).
    pub fn linear_solver(self, v: LinearSolver) -> Self {
        self.with("linear_solver", v.ipopt_name())
    }

    /// The linear solver these options select: the `linear_solver` option if it names one
    /// of [`LinearSolver`], [`LinearSolver::default_for_process`] when it is unset, `None`
    /// for a value this crate does not know (which Ipopt rejects at solve time).
    pub fn selected_linear_solver(&self) -> Option<LinearSolver> {
        match self.get("linear_solver") {
            None => Some(LinearSolver::default_for_process()),
            Some(OptionValue::Str(s)) => LinearSolver::from_ipopt_name(s),
            Some(_) => None,
        }
    }

    /// Exact or quasi-Newton Hessian (`hessian_approximation`).
    pub fn hessian_approximation(self, v: HessianApproximation) -> Self {
        self.with("hessian_approximation", v.as_str())
    }

    /// Console print level (`print_level`, 0-12); 0 is silent.
    pub fn print_level(self, v: i32) -> Self {
        self.with("print_level", v)
    }

    /// Cold-start bound push (`bound_push`).
    pub fn bound_push(self, v: f64) -> Self {
        self.with("bound_push", v)
    }

    /// Cold-start bound fraction (`bound_frac`).
    pub fn bound_frac(self, v: f64) -> Self {
        self.with("bound_frac", v)
    }

    /// NLP scaling (`nlp_scaling_method`: "gradient-based", "none", ...).
    pub fn nlp_scaling_method(self, v: &str) -> Self {
        self.with("nlp_scaling_method", v)
    }

    /// Ipopt's own CPU-time limit (`max_cpu_time`, s). It counts process CPU time, so with
    /// several threads busy it fires early; prefer a wall-clock deadline in
    /// [`SolveControl`](super::SolveControl).
    pub fn max_cpu_time(self, v: f64) -> Self {
        self.with("max_cpu_time", v)
    }

    /// Settings for solves started from a warm start.
    pub fn warm_start_options(mut self, v: WarmStartOptions) -> Self {
        self.warm_start = v;
        self
    }

    /// The warm-start settings in force.
    pub fn warm_start(&self) -> &WarmStartOptions {
        &self.warm_start
    }

    /// Writes Ipopt's log to a file at `print_level` (the console stays as configured).
    pub fn output_file(mut self, path: impl Into<PathBuf>, print_level: i32) -> Self {
        self.output_file = Some(OutputFile {
            path: path.into(),
            print_level,
        });
        self
    }

    /// The output file, if one is configured.
    pub fn output(&self) -> Option<&OutputFile> {
        self.output_file.as_ref()
    }

    /// Value Ipopt treats as +∞ for bounds: `nlp_upper_bound_inf` if set, else 1e19.
    pub(crate) fn upper_bound_inf(&self) -> f64 {
        match self.get("nlp_upper_bound_inf") {
            Some(OptionValue::Num(v)) if v.is_finite() => v.max(IPOPT_DEFAULT_BOUND_INF),
            _ => IPOPT_DEFAULT_BOUND_INF,
        }
    }

    /// Value Ipopt treats as −∞ for bounds: `nlp_lower_bound_inf` if set, else −1e19.
    pub(crate) fn lower_bound_inf(&self) -> f64 {
        match self.get("nlp_lower_bound_inf") {
            Some(OptionValue::Num(v)) if v.is_finite() => v.min(-IPOPT_DEFAULT_BOUND_INF),
            _ => -IPOPT_DEFAULT_BOUND_INF,
        }
    }
}

fn saturate(v: u32) -> i32 {
    i32::try_from(v).unwrap_or(i32::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_silent_and_ignore_option_files() {
        let o = IpoptOptions::new();
        assert_eq!(o.get("print_level"), Some(&OptionValue::Int(0)));
        assert_eq!(o.get("sb"), Some(&OptionValue::Str("yes".into())));
        assert_eq!(
            o.get("option_file_name"),
            Some(&OptionValue::Str(String::new()))
        );
    }

    #[test]
    fn setting_twice_replaces_in_place() {
        let o = IpoptOptions::new().tol(1e-6).max_iter(10).tol(1e-9);
        assert_eq!(o.get("tol"), Some(&OptionValue::Num(1e-9)));
        let names: Vec<_> = o.entries().iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["print_level", "sb", "option_file_name", "tol", "max_iter"]
        );
        assert_eq!(o.get("max_iter"), Some(&OptionValue::Int(10)));
    }

    #[test]
    fn typed_setters_write_ipopt_spellings() {
        let o = IpoptOptions::new()
            .mu_strategy(MuStrategy::Adaptive)
            .hessian_approximation(HessianApproximation::LimitedMemory)
            .linear_solver(LinearSolver::Mumps)
            .max_iter(u32::MAX);
        assert_eq!(o.get("mu_strategy"), Some(&"adaptive".into()));
        assert_eq!(
            o.get("hessian_approximation"),
            Some(&"limited-memory".into())
        );
        assert_eq!(o.get("linear_solver"), Some(&"mumps".into()));
        assert_eq!(o.get("max_iter"), Some(&OptionValue::Int(i32::MAX)));
    }

    #[test]
    fn linear_solver_names_round_trip_and_ma27_is_ours() {
        for s in LinearSolver::ALL {
            assert_eq!(LinearSolver::from_ipopt_name(s.ipopt_name()), Some(s));
            assert_eq!(s.name().parse::<LinearSolver>(), Ok(s));
            let o = IpoptOptions::new().linear_solver(s);
            assert_eq!(o.selected_linear_solver(), Some(s));
        }
        for name in ["ma27", "MA27", "Ma27"] {
            assert_eq!(
                LinearSolver::from_ipopt_name(name),
                Some(LinearSolver::RustLdl)
            );
        }
        // Unset: the process default, ours unless a command line chose another (no test
        // of this binary does; tests/linear_solver_default.rs changes it in its own).
        assert_eq!(
            IpoptOptions::new().selected_linear_solver(),
            Some(LinearSolver::RustLdl)
        );
        assert_eq!(
            IpoptOptions::new()
                .with("linear_solver", "wsmp")
                .selected_linear_solver(),
            None
        );
        let e = "ma27".parse::<LinearSolver>().unwrap_err();
        assert!(e.contains("rust-ldl"), "{e}");
    }

    #[test]
    fn set_all_replaces_and_appends_in_order() {
        let mut o = IpoptOptions::new().with("tol", 1e-6);
        let extra = vec![
            ("tol".to_string(), OptionValue::Num(1e-8)),
            ("mumps_scaling".to_string(), OptionValue::Int(0)),
            ("mumps_scaling".to_string(), OptionValue::Int(77)),
        ];
        o.set_all(&extra);
        assert_eq!(o.get("tol"), Some(&OptionValue::Num(1e-8)));
        assert_eq!(o.get("mumps_scaling"), Some(&OptionValue::Int(77)));
        let names: Vec<&str> = o.entries().iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names.iter().filter(|&&n| n == "tol").count(), 1);
    }

    #[test]
    fn assignments_parse_by_kind_and_bad_shapes_are_named() {
        let p = OptionValue::parse_assignment;
        assert_eq!(
            p("max_iter=40"),
            Ok(("max_iter".into(), OptionValue::Int(40)))
        );
        assert_eq!(p(" tol = 1e-8"), Ok(("tol".into(), OptionValue::Num(1e-8))));
        assert_eq!(
            p("mu_strategy=adaptive"),
            Ok(("mu_strategy".into(), OptionValue::Str("adaptive".into())))
        );
        for bad in ["tol", "=1", "tol=", ""] {
            let e = p(bad).unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{e}");
        }
    }

    #[test]
    fn infinite_bound_threshold_follows_the_option() {
        let o = IpoptOptions::new();
        assert_eq!(o.upper_bound_inf(), 1e19);
        assert_eq!(o.lower_bound_inf(), -1e19);
        let o = o
            .num_option("nlp_upper_bound_inf", 1e25)
            .num_option("nlp_lower_bound_inf", -1e22);
        assert_eq!(o.upper_bound_inf(), 1e25);
        assert_eq!(o.lower_bound_inf(), -1e22);
    }
}
