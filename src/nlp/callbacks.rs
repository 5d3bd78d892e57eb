//! The `extern "C"` trampolines Ipopt calls, and the per-solve state they share.
//!
//! Every trampoline runs user code inside `catch_unwind`: a panic never crosses the FFI
//! boundary. After a panic every callback returns false without calling user code again,
//! and the intermediate callback stops the solve; the panic comes back as
//! [`SolveError::Panic`](super::SolveError::Panic) once `IpoptSolve` has returned.
//! Non-finite values and `Err`s from the `Nlp` make the callback return false (Ipopt then
//! backtracks) and are recorded for the [`Solution`](super::Solution).

use std::any::Any;
use std::os::raw::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use ipopt_sys::{Bool, Index, Number, UserDataPtr};

use super::solution::MAX_RECORDED_FAILURES;
use super::structure::Structure;
use super::{Callback, EvalError, EvalFailure, IterationInfo, Nlp, SolveStats};

const TRUE: Bool = 1;
const FALSE: Bool = 0;

/// The per-iteration hook of a solve: return false to stop.
pub type IterationCallback<'a> = &'a mut dyn FnMut(&IterationInfo) -> bool;

/// A caught panic: where it happened and its message.
#[derive(Debug)]
pub(crate) struct PanicRecord {
    pub callback: Callback,
    pub message: String,
}

/// Everything the trampolines need during one `IpoptSolve`; `user_data` points here.
pub(crate) struct CallbackState<'a> {
    nlp: &'a mut dyn Nlp,
    structure: &'a Structure,
    on_iteration: Option<IterationCallback<'a>>,
    deadline: Option<Instant>,
    pub last_iteration: Option<IterationInfo>,
    pub deadline_hit: bool,
    pub panic: Option<PanicRecord>,
    pub failures: Vec<EvalFailure>,
    pub failure_count: usize,
    pub stats: SolveStats,
}

impl<'a> CallbackState<'a> {
    pub fn new(
        nlp: &'a mut dyn Nlp,
        structure: &'a Structure,
        on_iteration: Option<IterationCallback<'a>>,
        deadline: Option<Instant>,
    ) -> Self {
        Self {
            nlp,
            structure,
            on_iteration,
            deadline,
            last_iteration: None,
            deadline_hit: false,
            panic: None,
            failures: Vec::new(),
            failure_count: 0,
            stats: SolveStats::default(),
        }
    }

    /// The pointer handed to `IpoptSolve` as `user_data`.
    pub fn as_user_data(&mut self) -> UserDataPtr {
        (self as *mut Self).cast::<c_void>()
    }

    fn record_failure(&mut self, callback: Callback, message: String) {
        self.failure_count += 1;
        if self.failures.len() < MAX_RECORDED_FAILURES {
            self.failures.push(EvalFailure {
                callback,
                message,
                iteration: self.last_iteration.map(|it| it.iteration),
            });
        }
    }

    /// Runs one evaluation of user code, catching panics and recording failures.
    fn run(
        &mut self,
        callback: Callback,
        f: impl FnOnce(&mut dyn Nlp, &Structure) -> Result<(), EvalError>,
    ) -> Bool {
        if self.panic.is_some() {
            return FALSE;
        }
        let structure = self.structure;
        let nlp = &mut *self.nlp;
        let started = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| f(nlp, structure)));
        if let Some(c) = self.stats.slot(callback) {
            c.calls += 1;
            c.time += started.elapsed();
        }
        match result {
            Ok(Ok(())) => TRUE,
            Ok(Err(e)) => {
                self.record_failure(callback, e.message);
                FALSE
            }
            Err(payload) => {
                self.panic = Some(PanicRecord {
                    callback,
                    message: panic_message(payload.as_ref()),
                });
                FALSE
            }
        }
    }
}

fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// # Safety
/// `user_data` must be the pointer from [`CallbackState::as_user_data`] of a state that
/// outlives the solve, and Ipopt must be the only one using it.
unsafe fn state<'s>(user_data: UserDataPtr) -> Option<&'s mut CallbackState<'s>> {
    // SAFETY: the caller guarantees the pointer is a live, exclusively used CallbackState.
    unsafe { user_data.cast::<CallbackState<'s>>().as_mut() }
}

/// A read-only view of an Ipopt array, or an error naming it if it is NULL.
///
/// # Safety
/// A non-NULL `ptr` must point to `len` readable values for the duration of the callback.
unsafe fn view<'s>(ptr: *const Number, len: usize, name: &str) -> Result<&'s [f64], EvalError> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(EvalError::new(format!("Ipopt passed a NULL {name}")));
    }
    // SAFETY: non-NULL and, by the caller's guarantee, `len` valid values.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// A writable view of an Ipopt array, or an error naming it if it is NULL.
///
/// # Safety
/// A non-NULL `ptr` must point to `len` writable values not aliased during the callback.
unsafe fn view_mut<'s>(
    ptr: *mut Number,
    len: usize,
    name: &str,
) -> Result<&'s mut [f64], EvalError> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(EvalError::new(format!("Ipopt passed a NULL {name}")));
    }
    // SAFETY: non-NULL and, by the caller's guarantee, `len` exclusive values.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

fn check_size(name: &str, got: Index, expected: usize) -> Result<(), EvalError> {
    if usize::try_from(got).ok() == Some(expected) {
        Ok(())
    } else {
        Err(EvalError::new(format!(
            "Ipopt passed {name} = {got}, the problem has {expected}"
        )))
    }
}

/// First non-finite entry of `v`, as an error.
fn first_non_finite(v: &[f64], describe: impl Fn(usize) -> String) -> Result<(), EvalError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => Err(EvalError::new(format!(
            "non-finite value {} at {}",
            v[k],
            describe(k)
        ))),
    }
}

/// Copies a validated pattern into Ipopt's index arrays (the structure call).
///
/// # Safety
/// Non-NULL pointers must each point to `src.len()` writable indices.
unsafe fn write_pattern(
    rows: *mut Index,
    cols: *mut Index,
    src_rows: &[i32],
    src_cols: &[i32],
) -> Result<(), EvalError> {
    if src_rows.is_empty() {
        return Ok(());
    }
    if rows.is_null() || cols.is_null() {
        return Err(EvalError::new(
            "Ipopt passed NULL index arrays for the structure",
        ));
    }
    // SAFETY: non-NULL, and Ipopt allocated nele entries, which equals the pattern length.
    unsafe {
        std::slice::from_raw_parts_mut(rows, src_rows.len()).copy_from_slice(src_rows);
        std::slice::from_raw_parts_mut(cols, src_cols.len()).copy_from_slice(src_cols);
    }
    Ok(())
}

pub(crate) unsafe extern "C" fn eval_f(
    n: Index,
    x: *mut Number,
    new_x: Bool,
    obj_value: *mut Number,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    state.run(Callback::Objective, |nlp, s| {
        check_size("n", n, s.n)?;
        // SAFETY: Ipopt's x has n entries.
        let x = unsafe { view(x, s.n, "x") }?;
        if obj_value.is_null() {
            return Err(EvalError::new("Ipopt passed a NULL obj_value"));
        }
        let f = nlp.objective(x, new_x != 0)?;
        if !f.is_finite() {
            return Err(EvalError::new(format!("non-finite objective value {f}")));
        }
        // SAFETY: non-NULL output scalar owned by Ipopt.
        unsafe { *obj_value = f };
        Ok(())
    })
}

pub(crate) unsafe extern "C" fn eval_grad_f(
    n: Index,
    x: *mut Number,
    new_x: Bool,
    grad_f: *mut Number,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    state.run(Callback::Gradient, |nlp, s| {
        check_size("n", n, s.n)?;
        // SAFETY: Ipopt's x and grad_f have n entries each and do not alias.
        let (x, grad) = unsafe { (view(x, s.n, "x")?, view_mut(grad_f, s.n, "grad_f")?) };
        nlp.gradient(x, new_x != 0, grad)?;
        first_non_finite(grad, |k| format!("gradient[{k}]"))
    })
}

pub(crate) unsafe extern "C" fn eval_g(
    n: Index,
    x: *mut Number,
    new_x: Bool,
    m: Index,
    g: *mut Number,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    state.run(Callback::Constraints, |nlp, s| {
        check_size("n", n, s.n)?;
        check_size("m", m, s.m)?;
        // SAFETY: Ipopt's x has n entries, g has m, and they do not alias.
        let (x, g) = unsafe { (view(x, s.n, "x")?, view_mut(g, s.m, "g")?) };
        nlp.constraints(x, new_x != 0, g)?;
        first_non_finite(g, |k| format!("g[{k}]"))
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn eval_jac_g(
    n: Index,
    x: *mut Number,
    new_x: Bool,
    m: Index,
    nele_jac: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    state.run(Callback::Jacobian, |nlp, s| {
        check_size("n", n, s.n)?;
        check_size("m", m, s.m)?;
        check_size("nele_jac", nele_jac, s.jac_rows.len())?;
        if values.is_null() {
            // Structure call: x is NULL here.
            // SAFETY: Ipopt's index arrays have nele_jac entries.
            return unsafe { write_pattern(i_row, j_col, &s.jac_rows, &s.jac_cols) };
        }
        // SAFETY: x has n entries, values has nele_jac, no aliasing.
        let (x, vals) = unsafe {
            (
                view(x, s.n, "x")?,
                view_mut(values, s.jac_rows.len(), "values")?,
            )
        };
        nlp.jacobian_values(x, new_x != 0, vals)?;
        first_non_finite(vals, |k| {
            format!(
                "Jacobian nonzero {k} ({}, {})",
                s.jac_rows[k], s.jac_cols[k]
            )
        })
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn eval_h(
    n: Index,
    x: *mut Number,
    new_x: Bool,
    obj_factor: Number,
    m: Index,
    lambda: *mut Number,
    _new_lambda: Bool,
    nele_hess: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    state.run(Callback::Hessian, |nlp, s| {
        check_size("n", n, s.n)?;
        check_size("m", m, s.m)?;
        check_size("nele_hess", nele_hess, s.hess_rows.len())?;
        if values.is_null() {
            // Structure call: x and lambda are NULL here.
            // SAFETY: Ipopt's index arrays have nele_hess entries.
            return unsafe { write_pattern(i_row, j_col, &s.hess_rows, &s.hess_cols) };
        }
        // SAFETY: x has n entries, lambda m, values nele_hess; no aliasing.
        let (x, lambda, vals) = unsafe {
            (
                view(x, s.n, "x")?,
                view(lambda, s.m, "lambda")?,
                view_mut(values, s.hess_rows.len(), "values")?,
            )
        };
        nlp.hessian_values(x, new_x != 0, obj_factor, lambda, vals)?;
        first_non_finite(vals, |k| {
            format!(
                "Hessian nonzero {k} ({}, {})",
                s.hess_rows[k], s.hess_cols[k]
            )
        })
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn intermediate(
    alg_mod: Index,
    iter_count: Index,
    obj_value: Number,
    inf_pr: Number,
    inf_du: Number,
    mu: Number,
    d_norm: Number,
    regularization_size: Number,
    alpha_du: Number,
    alpha_pr: Number,
    ls_trials: Index,
    user_data: UserDataPtr,
) -> Bool {
    // SAFETY: Ipopt passes back the user_data given to IpoptSolve.
    let Some(state) = (unsafe { state(user_data) }) else {
        return FALSE;
    };
    let info = IterationInfo {
        iteration: usize::try_from(iter_count).unwrap_or(0),
        objective: obj_value,
        inf_pr,
        inf_du,
        mu,
        d_norm,
        regularization: regularization_size,
        alpha_du,
        alpha_pr,
        ls_trials: usize::try_from(ls_trials).unwrap_or(0),
        restoration: alg_mod == ipopt_sys::AlgorithmMode::RestorationPhaseMode as Index,
    };
    state.last_iteration = Some(info);
    if state.panic.is_some() {
        return FALSE;
    }
    if let Some(cb) = state.on_iteration.as_mut() {
        match catch_unwind(AssertUnwindSafe(|| cb(&info))) {
            Ok(true) => {}
            Ok(false) => return FALSE,
            Err(payload) => {
                state.panic = Some(PanicRecord {
                    callback: Callback::Intermediate,
                    message: panic_message(payload.as_ref()),
                });
                return FALSE;
            }
        }
    }
    if let Some(deadline) = state.deadline {
        if Instant::now() >= deadline {
            state.deadline_hit = true;
            return FALSE;
        }
    }
    TRUE
}
