//! The safe Ipopt solver: one locked create-solve-free section per solve.
//!
//! # Concurrency
//! Debian's Ipopt 3.11 with sequential MUMPS crashes when two threads solve at once, and
//! also when a problem is freed during another solve. Every solve therefore creates its
//! Ipopt problem, applies the options, solves and frees it inside one section guarded by a
//! process-wide lock ([`IPOPT_LOCK`]): the Ipopt handle never exists outside it, and each
//! solve is independent of any option state left by another. Solves from several threads
//! are safe but run one at a time; parallel solves need several processes.
//!
//! [`IpoptSolver<P>`] holds no raw pointer, so it is `Send` exactly when `P` is:
//!
//! ```compile_fail
//! fn assert_send<T: Send>() {}
//! assert_send::<lbmpc::nlp::IpoptSolver<std::rc::Rc<u8>>>();
//! ```

use std::ffi::CString;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use ipopt_sys as ffi;

use super::callbacks::{self, CallbackState, IterationCallback};
use super::ldl::ma27::Session;
use super::structure::{check_finite, check_len, Structure};
use super::{
    IpoptOptions, LinearSolver, Nlp, OptionValue, Solution, SolveError, SolveStats, SolveStatus,
    StartPoint, SOLVER_OWNED_OPTIONS,
};

/// The process-wide lock that serialises every Ipopt create, solve and free.
pub static IPOPT_LOCK: Mutex<()> = Mutex::new(());

/// Takes [`IPOPT_LOCK`]. A poisoned lock is taken anyway: its guard protects no data, and
/// no panic can happen inside the locked section with Ipopt in an inconsistent state,
/// because user code runs under `catch_unwind`.
fn ipopt_lock() -> MutexGuard<'static, ()> {
    IPOPT_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Per-solve controls: a wall-clock deadline and an intermediate callback.
#[derive(Default)]
pub struct SolveControl<'a> {
    /// Stop (status `LimitReached(Deadline)`) at the first iteration at or after this time.
    pub deadline: Option<Instant>,
    /// Called once per iteration (after iteration 0 too); return false to stop the solve.
    pub on_iteration: Option<IterationCallback<'a>>,
}

impl<'a> SolveControl<'a> {
    /// No deadline, no callback.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stop at the first iteration at or after `deadline`.
    pub fn deadline(mut self, deadline: Instant) -> Self {
        self.deadline = Some(deadline);
        self
    }

    /// Stop at the first iteration `limit` or more after now (no limit when `limit` is too
    /// far ahead for an `Instant`).
    pub fn time_limit(mut self, limit: Duration) -> Self {
        self.deadline = Instant::now().checked_add(limit);
        self
    }

    /// Called at every iteration; returning false stops the solve (status `UserStop`).
    pub fn on_iteration(mut self, f: IterationCallback<'a>) -> Self {
        self.on_iteration = Some(f);
        self
    }
}

/// An `Nlp` together with the Ipopt options it is solved with.
#[derive(Debug, Clone)]
pub struct IpoptSolver<P> {
    problem: P,
    options: IpoptOptions,
}

impl<P: Nlp> IpoptSolver<P> {
    /// A solver for `problem` with `options`.
    pub fn new(problem: P, options: IpoptOptions) -> Self {
        Self { problem, options }
    }

    /// Cold solve from `Nlp::initial_point`.
    pub fn solve(&mut self) -> Result<Solution, SolveError> {
        self.solve_with(&StartPoint::Cold, SolveControl::new())
    }

    /// Solve from `start`.
    pub fn solve_from(&mut self, start: &StartPoint) -> Result<Solution, SolveError> {
        self.solve_with(start, SolveControl::new())
    }

    /// Solve from `start` with a deadline and/or intermediate callback.
    pub fn solve_with(
        &mut self,
        start: &StartPoint,
        control: SolveControl<'_>,
    ) -> Result<Solution, SolveError> {
        solve(&mut self.problem, &self.options, start, control)
    }

    /// The problem.
    pub fn problem(&self) -> &P {
        &self.problem
    }

    /// The problem, to change its data between solves.
    pub fn problem_mut(&mut self) -> &mut P {
        &mut self.problem
    }

    /// Gives the problem back.
    pub fn into_problem(self) -> P {
        self.problem
    }

    /// The options.
    pub fn options(&self) -> &IpoptOptions {
        &self.options
    }

    /// The options, to change them between solves.
    pub fn options_mut(&mut self) -> &mut IpoptOptions {
        &mut self.options
    }
}

/// An Ipopt problem handle, freed on drop. Only created inside the locked section, and
/// dropped before the lock guard.
struct Handle(ffi::IpoptProblem);

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: a non-NULL handle from CreateIpoptProblem, freed exactly once, with the
        // Ipopt lock held by the creating scope.
        unsafe { ffi::FreeIpoptProblem(self.0) };
    }
}

fn c_string(name: &str, s: &str) -> Result<CString, SolveError> {
    CString::new(s).map_err(|_| SolveError::OptionNul {
        name: name.to_string(),
    })
}

/// Applies one option to a live problem, mapping Ipopt's `false` to an error naming it.
fn apply_option(handle: &Handle, name: &str, value: &OptionValue) -> Result<(), SolveError> {
    let key = c_string(name, name)?;
    // SAFETY: live handle; Ipopt copies the NUL-terminated strings and does not keep or
    // modify them (the C API lacks `const`).
    let ok = unsafe {
        match value {
            OptionValue::Str(s) => {
                let val = c_string(name, s)?;
                ffi::AddIpoptStrOption(handle.0, key.as_ptr().cast_mut(), val.as_ptr().cast_mut())
            }
            OptionValue::Num(v) => ffi::AddIpoptNumOption(handle.0, key.as_ptr().cast_mut(), *v),
            OptionValue::Int(v) => ffi::AddIpoptIntOption(handle.0, key.as_ptr().cast_mut(), *v),
        }
    };
    if ok != 0 {
        Ok(())
    } else {
        Err(SolveError::Option {
            name: name.to_string(),
            value: value.to_string(),
        })
    }
}

/// Applies the user's options, then the warm-start ones when `warm`, then the option the
/// solver owns (`warm_start_init_point`).
/// Applies `options`, with `linear_solver` (their [`IpoptOptions::selected_linear_solver`],
/// resolved once by the caller so that a concurrent change of the process default cannot
/// make the solve and its MA27 session disagree) where they name none.
fn apply_options(
    handle: &Handle,
    options: &IpoptOptions,
    warm: bool,
    linear_solver: Option<LinearSolver>,
) -> Result<(), SolveError> {
    for (name, value) in options.entries() {
        if SOLVER_OWNED_OPTIONS.contains(&name.as_str()) {
            return Err(SolveError::ReservedOption { name: name.clone() });
        }
        apply_option(handle, name, value)?;
    }
    // The process default when the options name no linear solver, and what the selected
    // one needs with it where the options are silent.
    if let Some(ls) = linear_solver {
        if options.get("linear_solver").is_none() {
            apply_option(handle, "linear_solver", &ls.ipopt_name().into())?;
        }
        for (name, value) in ls.companion_options() {
            if options.get(name).is_none() {
                apply_option(handle, name, &value)?;
            }
        }
    }
    if warm {
        let w = options.warm_start();
        apply_option(handle, "warm_start_bound_push", &w.bound_push.into())?;
        apply_option(handle, "warm_start_slack_bound_push", &w.bound_push.into())?;
        apply_option(handle, "warm_start_bound_frac", &w.bound_frac.into())?;
        apply_option(handle, "warm_start_slack_bound_frac", &w.bound_frac.into())?;
        apply_option(
            handle,
            "warm_start_mult_bound_push",
            &w.mult_bound_push.into(),
        )?;
        if let Some(mu) = w.mu_init {
            apply_option(handle, "mu_init", &mu.into())?;
        }
    }
    let init = if warm { "yes" } else { "no" };
    apply_option(handle, "warm_start_init_point", &init.into())
}

/// Checks `options` against Ipopt's option registry without solving (creates and frees a
/// one-variable problem under the lock).
pub fn validate_options(options: &IpoptOptions) -> Result<(), SolveError> {
    let mut lower = [0.0];
    let mut upper = [1.0];
    let _guard = ipopt_lock();
    // SAFETY: valid bound arrays of length n = 1, m = 0, no Jacobian; the callbacks are
    // never called because this problem is never solved.
    let raw = unsafe {
        ffi::CreateIpoptProblem(
            1,
            lower.as_mut_ptr(),
            upper.as_mut_ptr(),
            0,
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            0,
            0,
            0,
            Some(callbacks::eval_f),
            Some(callbacks::eval_g),
            Some(callbacks::eval_grad_f),
            Some(callbacks::eval_jac_g),
            Some(callbacks::eval_h),
        )
    };
    if raw.is_null() {
        return Err(SolveError::CreateFailed {
            n_vars: 1,
            n_cons: 0,
        });
    }
    let handle = Handle(raw);
    apply_options(&handle, options, false, options.selected_linear_solver())
}

/// Solves `nlp` with `options` from `start`: the function behind [`IpoptSolver`].
pub fn solve(
    nlp: &mut dyn Nlp,
    options: &IpoptOptions,
    start: &StartPoint,
    control: SolveControl<'_>,
) -> Result<Solution, SolveError> {
    let entered = Instant::now();
    let s = Structure::from_nlp(nlp, options.lower_bound_inf(), options.upper_bound_inf())?;
    let (n, m) = (s.n, s.m);

    let (mut x, mut lambda, mut z_lower, mut z_upper, warm) = match start {
        StartPoint::Cold => (
            nlp.initial_point(),
            vec![0.0; m],
            vec![0.0; n],
            vec![0.0; n],
            false,
        ),
        StartPoint::Primal(x) => (x.clone(), vec![0.0; m], vec![0.0; n], vec![0.0; n], false),
        StartPoint::Warm(w) => {
            check_len("warm start lambda", m, w.lambda.len())?;
            check_len("warm start z_lower", n, w.z_lower.len())?;
            check_len("warm start z_upper", n, w.z_upper.len())?;
            check_finite("warm start lambda", &w.lambda)?;
            check_finite("warm start z_lower", &w.z_lower)?;
            check_finite("warm start z_upper", &w.z_upper)?;
            (
                w.x.clone(),
                w.lambda.clone(),
                w.z_lower.clone(),
                w.z_upper.clone(),
                true,
            )
        }
    };
    check_len("start x", n, x.len())?;
    check_finite("start x", &x)?;
    let output = match options.output() {
        Some(o) => Some((
            c_string("output_file", &o.path.to_string_lossy())?,
            o.path.clone(),
            o.print_level,
        )),
        None => None,
    };

    let mut g = vec![0.0; m];
    let mut objective = f64::NAN;
    let mut lower = s.x_lower.clone();
    let mut upper = s.x_upper.clone();
    let mut g_lower = s.g_lower.clone();
    let mut g_upper = s.g_upper.clone();
    let SolveControl {
        deadline,
        on_iteration,
    } = control;
    // Shorten the callback's trait-object lifetime to this call (no coercion inside Option).
    let on_iteration = on_iteration.map(|f| f as &mut dyn FnMut(&_) -> bool);
    let mut state = CallbackState::new(nlp, &s, on_iteration, deadline);

    let linear_solver = options.selected_linear_solver();
    let guard = ipopt_lock();
    let lock_wait = entered.elapsed();
    // Declared before the handle, so dropped after FreeIpoptProblem on every path: the
    // session owns the factors of this solve's MA27 calls and frees them at its end.
    let mut ldl_session = (linear_solver == Some(LinearSolver::RustLdl)).then(Session::begin);
    // Sizes were checked to fit in i32 by Structure::from_nlp.
    let (n_i, m_i) = (n as i32, m as i32);
    let (nnz_j, nnz_h) = (s.jac_rows.len() as i32, s.hess_rows.len() as i32);
    // SAFETY: bound arrays of lengths n and m that outlive the call (Ipopt copies them);
    // the callbacks match the C signatures.
    let raw = unsafe {
        ffi::CreateIpoptProblem(
            n_i,
            lower.as_mut_ptr(),
            upper.as_mut_ptr(),
            m_i,
            g_lower.as_mut_ptr(),
            g_upper.as_mut_ptr(),
            nnz_j,
            nnz_h,
            0,
            Some(callbacks::eval_f),
            Some(callbacks::eval_g),
            Some(callbacks::eval_grad_f),
            Some(callbacks::eval_jac_g),
            Some(callbacks::eval_h),
        )
    };
    if raw.is_null() {
        return Err(SolveError::CreateFailed {
            n_vars: n,
            n_cons: m,
        });
    }
    let handle = Handle(raw);
    apply_options(&handle, options, warm, linear_solver)?;
    if let Some((c_path, path, level)) = &output {
        // SAFETY: live handle and a NUL-terminated path that Ipopt copies.
        let ok = unsafe { ffi::OpenIpoptOutputFile(handle.0, c_path.as_ptr().cast_mut(), *level) };
        if ok == 0 {
            return Err(SolveError::OutputFile { path: path.clone() });
        }
    }
    // SAFETY: live handle; the callback matches Intermediate_CB.
    unsafe { ffi::SetIntermediateCallback(handle.0, Some(callbacks::intermediate)) };

    let started = Instant::now();
    let setup = started.duration_since(entered).saturating_sub(lock_wait);
    // SAFETY: x, g, lambda, z_L, z_U have lengths n, m, m, n, n as Ipopt expects; `state`
    // outlives the call and is used by nothing else while Ipopt runs; the lock is held.
    let code = unsafe {
        ffi::IpoptSolve(
            handle.0,
            x.as_mut_ptr(),
            g.as_mut_ptr(),
            &mut objective,
            lambda.as_mut_ptr(),
            z_lower.as_mut_ptr(),
            z_upper.as_mut_ptr(),
            state.as_user_data(),
        )
    };
    let solve_time = started.elapsed();
    drop(handle);
    let (ldl, ldl_failure) = ldl_session
        .take()
        .map_or((Default::default(), None), Session::finish);
    drop(guard);

    if let Some(p) = state.panic.take() {
        return Err(SolveError::Panic {
            callback: p.callback,
            message: p.message,
        });
    }
    if let Some(message) = ldl_failure {
        return Err(SolveError::LinearSolver {
            solver: LinearSolver::RustLdl,
            message,
        });
    }
    Ok(Solution {
        status: SolveStatus::from_ipopt(code, state.deadline_hit),
        ipopt_code: code,
        x,
        lambda,
        z_lower,
        z_upper,
        g,
        objective,
        iterations: state.last_iteration.map_or(0, |it| it.iteration),
        last_iteration: state.last_iteration,
        solve_time,
        lock_wait,
        eval_failures: std::mem::take(&mut state.failures),
        eval_failure_count: state.failure_count,
        stats: SolveStats {
            setup,
            solve: solve_time,
            linear_solver,
            ldl,
            ..state.stats
        },
    })
}
