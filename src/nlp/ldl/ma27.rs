//! [`SparseLdl`] behind Ipopt's MA27 calling convention.
//!
//! Ipopt 3.11's `Ma27TSolverInterface` calls MA27 through the function pointers of its HSL
//! loader, and its algorithm builder dlopens `libhsl.so` only when `LSL_isMA27available()`
//! says those pointers are unset. `Session::begin` sets them to the `extern "C"`
//! functions below, so `linear_solver ma27` runs this crate's LDLᵀ.
//!
//! # What Ipopt passes and reads
//! All arguments are pointers (Fortran), indices 1-based. `ma27ad` (analyse) gets the
//! triplet pattern and an `IKEEP` array of 3n integers that the same Ipopt solver object
//! passes again to every `ma27bd` (factorise) until its next analysis; Ipopt reads INFO(1)
//! (0 = ok) and the sizes INFO(5), INFO(6) of the `A` and `IW` arrays it then allocates.
//! `ma27bd` gets the values in `A` (refilled before each call), and Ipopt reads INFO(1)
//! (−3/−4: workspace too small, −5 or 3: singular, any other non-zero: fatal) and INFO(15),
//! the number of negative eigenvalues. `ma27cd` solves one right-hand side in place with
//! the `A` and `IW` of the last `ma27bd` and has no error output. There is no call that
//! frees anything.
//!
//! # Where the factors live
//! In a process-wide registry of slots, one per `ma27ad` call, owned by Rust. A slot is
//! found by the address of the `IKEEP` array (in `ma27bd`) and of the `IW` array (in
//! `ma27cd`): live Ipopt arrays have distinct addresses, and an object's `IW` is the one
//! of its last `ma27bd`. A new `ma27ad` with the `IKEEP` address of an existing slot means
//! that slot's array was freed, so the slot is dead and is dropped. Nothing is written
//! into Ipopt's arrays beyond the sizes it asks for (we ask for the smallest). Every solve
//! that uses this solver runs inside one `Session` (under `IPOPT_LOCK`), which empties
//! the registry when it ends, after `FreeIpoptProblem`. Only the analyses of the last
//! [`CACHED_PATTERNS`] patterns outlive a session (shared, immutable, bounded), so that the
//! next solve of the same NLP skips its analysis.
//!
//! # Failures
//! Each entry point runs under `catch_unwind`: a panic never crosses into Ipopt. A panic or
//! a slot that cannot be found is a fatal INFO(1) (`ma27cd`: a NaN solution) and is
//! recorded; the session hands it back and the solve returns an error.

use std::os::raw::c_int;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use ipopt_sys as ffi;

use super::{FactorError, LdlSettings, Pattern, SparseLdl};

/// INFO(1) values.
const OK: c_int = 0;
/// MA27's "N out of range".
const N_OUT_OF_RANGE: c_int = -1;
/// MA27's "NZ out of range".
const NZ_OUT_OF_RANGE: c_int = -2;
/// MA27's "matrix singular"; Ipopt then perturbs the KKT matrix and refactorises.
const SINGULAR: c_int = -5;
/// MA27's warning "an index is out of range" (Ipopt treats it as fatal, as we mean it).
const INDEX_OUT_OF_RANGE: c_int = 1;
/// Not an MA27 code: a failure of this crate (a panic, or no factor state for the arrays
/// Ipopt passed). Ipopt treats it as fatal.
const INTERNAL: c_int = -99;

/// Pivot tolerance of MA27's defaults (CNTL(1)); Ipopt overwrites it with `ma27_pivtol`
/// (1e-8) and raises it towards `ma27_pivtolmax` when it wants more accurate solves.
const DEFAULT_PIVTOL: f64 = 0.1;
/// Refinement per `ma27cd` once Ipopt has raised the pivot tolerance above its starting
/// `ma27_pivtol`, i.e. asked for more accurate solves: more steps, down to one ulp. (The
/// factors themselves do not depend on the tolerance: there is no pivoting to tighten.)
const ACCURATE_REFINEMENT_STEPS: usize = 20;
const ACCURATE_REFINEMENT_TOLERANCE: f64 = f64::EPSILON;

/// What this crate's LDLᵀ did during one solve ([`LinearSolver::RustLdl`]); all zero for
/// other linear solvers.
///
/// [`LinearSolver::RustLdl`]: crate::nlp::LinearSolver::RustLdl
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LdlStats {
    /// Symbolic analyses (`ma27ad` calls: one per matrix structure).
    pub analyses: usize,
    /// Of those, the ones answered from the analyses kept from earlier calls (the same
    /// pattern, e.g. the same NLP solved again: see [`CACHED_PATTERNS`]).
    pub reused_analyses: usize,
    /// Factorisations attempted (`ma27bd` calls).
    pub factorizations: usize,
    /// Factorisations reported singular to Ipopt (non-finite entries included).
    pub singular: usize,
    /// Regularised pivots, summed over the successful factorisations.
    pub regularized_pivots: usize,
    /// Largest singularity-test ratio among the factorisations accepted as regular.
    pub max_singularity_ratio: f64,
    /// Largest backward error of the singularity test among the accepted factorisations.
    pub max_test_backward_error: f64,
    /// Right-hand sides solved (`ma27cd` calls).
    pub solves: usize,
    /// Refinement steps, summed over the solves.
    pub refinement_steps: usize,
    /// Largest componentwise backward error of a returned solution.
    pub max_backward_error: f64,
    /// Largest dimension analysed.
    pub max_dim: usize,
    /// Largest factor (entries of L and D).
    pub max_factor_nnz: usize,
    /// Wall time in `ma27ad`.
    pub analyse_time: Duration,
    /// Wall time in `ma27bd`.
    pub factor_time: Duration,
    /// Wall time in `ma27cd`.
    pub solve_time: Duration,
}

impl LdlStats {
    const ZERO: Self = Self {
        analyses: 0,
        reused_analyses: 0,
        factorizations: 0,
        singular: 0,
        regularized_pivots: 0,
        max_singularity_ratio: 0.0,
        max_test_backward_error: 0.0,
        solves: 0,
        refinement_steps: 0,
        max_backward_error: 0.0,
        max_dim: 0,
        max_factor_nnz: 0,
        analyse_time: Duration::ZERO,
        factor_time: Duration::ZERO,
        solve_time: Duration::ZERO,
    };

    /// Analyse, factorisation and solve time together.
    pub fn total_time(&self) -> Duration {
        self.analyse_time + self.factor_time + self.solve_time
    }
}

/// The factor state of one `ma27ad` call.
struct Slot {
    /// Address of the IKEEP array Ipopt passed to `ma27ad`.
    ikeep: usize,
    /// Address of the IW array of the last `ma27bd` (0 before one).
    iw: usize,
    ldl: SparseLdl,
}

struct Registry {
    slots: Vec<Slot>,
    stats: LdlStats,
    /// The first internal failure (panic, lost state) since the session began.
    failure: Option<String>,
}

/// Analyses kept across `ma27ad` calls and sessions, the most recent last. Ipopt
/// analyses the KKT pattern afresh at the start of every solve, and a controller solves
/// the same NLP every sample: the MPC's pattern, its restoration phase's, the estimator's.
/// The analysis (sorting the triplets, AMD, the elimination tree) is about a tenth of a
/// warm LBMPC solve. Bounded, so memory does not grow with the number of solves.
pub const CACHED_PATTERNS: usize = 4;

static PATTERNS: Mutex<Vec<Arc<Pattern>>> = Mutex::new(Vec::new());

/// The analysis of the pattern, from [`PATTERNS`] if it holds it (and whether it did).
fn cached_pattern(
    dim: usize,
    rows: &[usize],
    cols: &[usize],
    settings: &LdlSettings,
) -> Result<(Arc<Pattern>, bool), super::AnalyseError> {
    let mut kept = PATTERNS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(k) = kept
        .iter()
        .position(|p| p.is_for(dim, rows, cols, settings.kernel))
    {
        let p = kept.remove(k);
        kept.push(Arc::clone(&p));
        return Ok((p, true));
    }
    let p = Arc::new(Pattern::analyse(dim, rows, cols, settings.kernel)?);
    if kept.len() >= CACHED_PATTERNS {
        kept.remove(0);
    }
    kept.push(Arc::clone(&p));
    Ok((p, false))
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    slots: Vec::new(),
    stats: LdlStats::ZERO,
    failure: None,
});

/// The registry, also after a panic inside an entry point (which is recorded).
fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

impl Registry {
    fn fail(&mut self, message: String) {
        self.failure.get_or_insert(message);
    }
}

/// Records a panic caught at an entry point.
fn record_panic(entry: &str, payload: Box<dyn std::any::Any + Send>) {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    registry().fail(format!("panic in {entry}: {message}"));
}

/// One solve's use of the registry: registers the entry points, empties the registry at
/// the start, and again when it ends, freeing every factor (also on an early return).
pub(crate) struct Session(());

impl Session {
    /// Sets Ipopt's MA27 pointers to this module's functions and empties the registry.
    /// Call with `IPOPT_LOCK` held. The pointers are set before every such solve rather
    /// than once, because Ipopt's HSL loader overwrites them whenever it loads
    /// `libhsl.so` (for MA57 or MC19, on a machine that has one).
    pub(crate) fn begin() -> Self {
        register();
        reset();
        Session(())
    }

    /// The statistics and the first internal failure of the session, freeing its factors.
    /// Call after `FreeIpoptProblem`.
    pub(crate) fn finish(self) -> (LdlStats, Option<String>) {
        let mut r = registry();
        let out = (r.stats, r.failure.take());
        drop(r);
        out
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        reset();
    }
}

fn reset() {
    let mut r = registry();
    r.slots = Vec::new();
    r.stats = LdlStats::ZERO;
    r.failure = None;
}

/// Sets the HSL loader's MA27 pointers to this module's entry points.
fn register() {
    // SAFETY: LSL_setMA27 stores four function pointers in the loader's statics; the
    // functions have exactly the `ma27*_t` signatures and live for the whole process.
    // Callers hold IPOPT_LOCK, so no Ipopt solve reads the pointers meanwhile.
    unsafe { ffi::LSL_setMA27(Some(ma27ad), Some(ma27bd), Some(ma27cd), Some(ma27id)) };
}

/// Whether Ipopt's HSL loader currently has MA27 routines (ours once a session began,
/// unless a later load of `libhsl.so` replaced them).
pub fn ma27_available() -> bool {
    // SAFETY: reads four pointers of the loader's statics; no arguments.
    unsafe { ffi::LSL_isMA27available() != 0 }
}

/// `MA27ID`: MA27's default controls. Only CNTL(1), the pivot tolerance, means anything
/// here; the rest are written as MA27 would so that Ipopt finds initialised arrays
/// (ICNTL has 30 entries, CNTL 5, in MA27 and in Ipopt's interface).
unsafe extern "C" fn ma27id(icntl: *mut c_int, cntl: *mut f64) {
    let r = catch_unwind(|| {
        if !icntl.is_null() {
            // SAFETY: Ipopt passes its `ipfint icntl_[30]`.
            let icntl = unsafe { std::slice::from_raw_parts_mut(icntl, 30) };
            icntl.fill(0);
            icntl[0] = 6; // error-message stream
            icntl[1] = 6; // diagnostic stream
        }
        if !cntl.is_null() {
            // SAFETY: Ipopt passes its `double cntl_[5]`.
            let cntl = unsafe { std::slice::from_raw_parts_mut(cntl, 5) };
            cntl.copy_from_slice(&[DEFAULT_PIVTOL, 1.0, 0.0, 0.0, 0.0]);
        }
    });
    if let Err(p) = r {
        record_panic("ma27id", p);
    }
}

/// Sets INFO(1..20) to zero and INFO(1) to `code`.
///
/// # Safety
/// `info` is null or points to 20 writable integers.
unsafe fn set_info(info: *mut c_int, code: c_int) {
    if !info.is_null() {
        // SAFETY: by the caller.
        let info = unsafe { std::slice::from_raw_parts_mut(info, 20) };
        info.fill(0);
        info[0] = code;
    }
}

/// `MA27AD`: analyse the pattern `IRN`/`ICN` (NZ triplets of the N × N matrix).
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn ma27ad(
    n: *mut c_int,
    nz: *mut c_int,
    irn: *const c_int,
    icn: *const c_int,
    _iw: *mut c_int,
    _liw: *mut c_int,
    ikeep: *mut c_int,
    _iw1: *mut c_int,
    nsteps: *mut c_int,
    _iflag: *mut c_int,
    _icntl: *mut c_int,
    _cntl: *mut f64,
    info: *mut c_int,
    ops: *mut f64,
) {
    let started = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: Ipopt passes valid pointers to N, NZ and arrays of NZ indices.
        unsafe { analyse(n, nz, irn, icn, ikeep, nsteps, info, ops) }
    }));
    if let Err(p) = r {
        record_panic("ma27ad", p);
        // SAFETY: Ipopt's INFO has 20 entries.
        unsafe { set_info(info, INTERNAL) };
    }
    registry().stats.analyse_time += started.elapsed();
}

/// The body of [`ma27ad`].
///
/// # Safety
/// The pointers are as Ipopt passes them to `MA27AD`.
#[allow(clippy::too_many_arguments)]
unsafe fn analyse(
    n: *mut c_int,
    nz: *mut c_int,
    irn: *const c_int,
    icn: *const c_int,
    ikeep: *mut c_int,
    nsteps: *mut c_int,
    info: *mut c_int,
    ops: *mut f64,
) {
    // SAFETY: INFO has 20 entries; N, NZ are valid integers.
    unsafe { set_info(info, OK) };
    let (n, nz) = unsafe { (*n, *nz) };
    let Ok(dim) = usize::try_from(n) else {
        return unsafe { set_info(info, N_OUT_OF_RANGE) };
    };
    let Ok(entries) = usize::try_from(nz) else {
        return unsafe { set_info(info, NZ_OUT_OF_RANGE) };
    };
    if dim == 0 {
        return unsafe { set_info(info, N_OUT_OF_RANGE) };
    }
    let (irn, icn) = if entries == 0 {
        (&[][..], &[][..])
    } else {
        // SAFETY: Ipopt's IRN and ICN have NZ entries.
        unsafe {
            (
                std::slice::from_raw_parts(irn, entries),
                std::slice::from_raw_parts(icn, entries),
            )
        }
    };
    let mut rows = Vec::with_capacity(entries);
    let mut cols = Vec::with_capacity(entries);
    for (&i, &j) in irn.iter().zip(icn) {
        if i < 1 || j < 1 || i > n || j > n {
            return unsafe { set_info(info, INDEX_OUT_OF_RANGE) };
        }
        rows.push(i as usize - 1);
        cols.push(j as usize - 1);
    }
    let settings = LdlSettings::default();
    let (ldl, reused) = match cached_pattern(dim, &rows, &cols, &settings) {
        Ok((p, reused)) => (SparseLdl::with_pattern(p, settings), reused),
        Err(e) => {
            registry().fail(format!("ma27ad: {e}"));
            return unsafe { set_info(info, INTERNAL) };
        }
    };
    let factor_nnz = ldl.factor_nnz();
    {
        let mut r = registry();
        let key = ikeep as usize;
        // A slot with this IKEEP address belongs to an array Ipopt has freed: dead.
        r.slots.retain(|s| s.ikeep != key);
        r.slots.push(Slot {
            ikeep: key,
            iw: 0,
            ldl,
        });
        r.stats.analyses += 1;
        r.stats.reused_analyses += usize::from(reused);
        r.stats.max_dim = r.stats.max_dim.max(dim);
        r.stats.max_factor_nnz = r.stats.max_factor_nnz.max(factor_nnz);
    }
    // SAFETY: valid pointers to Ipopt's NSTEPS, OPS and INFO(20).
    unsafe {
        // The smallest sizes: Ipopt then allocates A with NZ entries (it needs them for
        // the values) and an IW, W and IW1 of a few entries, none of which we use.
        *nsteps = 1;
        if !ops.is_null() {
            *ops = factor_nnz as f64;
        }
        let info = std::slice::from_raw_parts_mut(info, 20);
        info[4] = 1; // NRLNEC: Ipopt allocates max(NZ, 5·NRLNEC) reals
        info[5] = 1; // NIRNEC: ... and 5·NIRNEC integers
        info[6] = 0; // NRLADU
        info[7] = 0; // NIRADU
        info[8] = factor_nnz.min(c_int::MAX as usize) as c_int; // NRLTOT, for Ipopt's log
    }
}

/// `MA27BD`: factorise the values in `A` (NZ of them, in the analysed pattern).
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn ma27bd(
    n: *mut c_int,
    nz: *mut c_int,
    _irn: *const c_int,
    _icn: *const c_int,
    a: *mut f64,
    _la: *mut c_int,
    iw: *mut c_int,
    _liw: *mut c_int,
    ikeep: *mut c_int,
    nsteps: *mut c_int,
    maxfrt: *mut c_int,
    _iw1: *mut c_int,
    _icntl: *mut c_int,
    cntl: *mut f64,
    info: *mut c_int,
) {
    let started = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: Ipopt passes valid pointers as for MA27BD.
        unsafe { factorize(n, nz, a, iw, ikeep, nsteps, maxfrt, cntl, info) }
    }));
    if let Err(p) = r {
        record_panic("ma27bd", p);
        // SAFETY: Ipopt's INFO has 20 entries.
        unsafe { set_info(info, INTERNAL) };
    }
    registry().stats.factor_time += started.elapsed();
}

/// The body of [`ma27bd`].
///
/// # Safety
/// The pointers are as Ipopt passes them to `MA27BD`.
#[allow(clippy::too_many_arguments)]
unsafe fn factorize(
    n: *mut c_int,
    nz: *mut c_int,
    a: *mut f64,
    iw: *mut c_int,
    ikeep: *mut c_int,
    nsteps: *mut c_int,
    maxfrt: *mut c_int,
    cntl: *mut f64,
    info: *mut c_int,
) {
    // SAFETY: INFO has 20 entries; N, NZ, NSTEPS, MAXFRT are valid integers, CNTL has 5
    // reals.
    unsafe {
        set_info(info, OK);
        *nsteps = 1;
        *maxfrt = 1; // Ipopt allocates W with MAXFRT reals for MA27CD
    }
    let (n, nz) = unsafe { (*n, *nz) };
    let pivtol = if cntl.is_null() {
        DEFAULT_PIVTOL
    } else {
        unsafe { *cntl }
    };
    let mut r = registry();
    let key = ikeep as usize;
    let Some(index) = r.slots.iter().position(|s| s.ikeep == key) else {
        r.fail(format!(
            "ma27bd: no analysis for this IKEEP array (n = {n}, nz = {nz})"
        ));
        return unsafe { set_info(info, INTERNAL) };
    };
    let iw_key = iw as usize;
    // The IW address now belongs to this slot only (another slot's IW was freed).
    for s in r.slots.iter_mut() {
        if s.iw == iw_key {
            s.iw = 0;
        }
    }
    let registry = &mut *r;
    let slot = &mut registry.slots[index];
    slot.iw = iw_key;
    let ldl = &mut slot.ldl;
    if usize::try_from(n).ok() != Some(ldl.dim()) || usize::try_from(nz).ok() != Some(ldl.entries())
    {
        let message = format!(
            "ma27bd: n = {n}, nz = {nz} but the analysis had n = {}, nz = {}",
            ldl.dim(),
            ldl.entries()
        );
        registry.failure.get_or_insert(message);
        return unsafe { set_info(info, INTERNAL) };
    }
    // Ipopt starts from `ma27_pivtol` (1e-8) and raises it when it wants more accurate
    // solves: we refine further then.
    let settings = ldl.settings_mut();
    let default = LdlSettings::default();
    (settings.max_refinement_steps, settings.refinement_tolerance) = if pivtol > 1.01e-8 {
        (ACCURATE_REFINEMENT_STEPS, ACCURATE_REFINEMENT_TOLERANCE)
    } else {
        (default.max_refinement_steps, default.refinement_tolerance)
    };
    let values = if ldl.entries() == 0 {
        &[][..]
    } else {
        // SAFETY: Ipopt's A holds at least NZ values (LA ≥ NZ).
        unsafe { std::slice::from_raw_parts(a, ldl.entries()) }
    };
    let stats = &mut registry.stats;
    stats.factorizations += 1;
    match ldl.factorize(values) {
        Ok(f) => {
            stats.regularized_pivots += f.regularized_pivots;
            stats.max_singularity_ratio = stats.max_singularity_ratio.max(f.singularity_ratio);
            stats.max_test_backward_error =
                stats.max_test_backward_error.max(f.test_backward_error);
            // SAFETY: INFO has 20 entries.
            unsafe {
                let info = std::slice::from_raw_parts_mut(info, 20);
                info[14] = f.inertia.negative.min(c_int::MAX as usize) as c_int;
            }
        }
        Err(FactorError::NonFinite { .. } | FactorError::Singular { .. }) => {
            stats.singular += 1;
            unsafe { set_info(info, SINGULAR) };
        }
        Err(FactorError::Breakdown { .. }) => {
            // An overflow inside the factorisation: as singular, Ipopt perturbs the matrix.
            stats.singular += 1;
            unsafe { set_info(info, SINGULAR) };
        }
        Err(e @ (FactorError::Length { .. } | FactorError::NotFactorized)) => {
            registry.failure.get_or_insert(format!("ma27bd: {e}"));
            unsafe { set_info(info, INTERNAL) };
        }
    }
}

/// `MA27CD`: solve with the factors of the last `ma27bd` on this `IW`, RHS in place.
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn ma27cd(
    n: *mut c_int,
    _a: *mut f64,
    _la: *mut c_int,
    iw: *mut c_int,
    _liw: *mut c_int,
    _w: *mut f64,
    _maxfrt: *mut c_int,
    rhs: *mut f64,
    _iw1: *mut c_int,
    _nsteps: *mut c_int,
    _icntl: *mut c_int,
    _cntl: *mut f64,
) {
    let started = Instant::now();
    // SAFETY: N is a valid integer.
    let dim = usize::try_from(unsafe { *n }).unwrap_or(0);
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: Ipopt's RHS holds N reals.
        unsafe { solve(dim, iw, rhs) }
    }));
    if let Err(p) = r {
        record_panic("ma27cd", p);
        // SAFETY: as above.
        unsafe { poison(dim, rhs) };
    }
    registry().stats.solve_time += started.elapsed();
}

/// Fills the right-hand side with NaN: `ma27cd` has no error output, and a NaN step makes
/// Ipopt stop rather than go on with a wrong one.
///
/// # Safety
/// `rhs` is null or holds `dim` reals.
unsafe fn poison(dim: usize, rhs: *mut f64) {
    if !rhs.is_null() && dim > 0 {
        // SAFETY: by the caller.
        unsafe { std::slice::from_raw_parts_mut(rhs, dim) }.fill(f64::NAN);
    }
}

/// The body of [`ma27cd`].
///
/// # Safety
/// `rhs` holds `dim` reals.
unsafe fn solve(dim: usize, iw: *mut c_int, rhs: *mut f64) {
    let mut r = registry();
    let key = iw as usize;
    let registry = &mut *r;
    let Some(slot) = registry.slots.iter_mut().find(|s| s.iw == key) else {
        registry.fail(format!(
            "ma27cd: no factorisation for this IW array (n = {dim})"
        ));
        return unsafe { poison(dim, rhs) };
    };
    if dim != slot.ldl.dim() || rhs.is_null() {
        let message = format!(
            "ma27cd: n = {dim} but the factorisation has n = {}",
            slot.ldl.dim()
        );
        registry.failure.get_or_insert(message);
        return unsafe { poison(dim, rhs) };
    }
    // SAFETY: by the caller.
    let x = unsafe { std::slice::from_raw_parts_mut(rhs, dim) };
    match slot.ldl.solve_in_place(x) {
        Ok(s) => {
            let stats = &mut registry.stats;
            stats.solves += 1;
            stats.refinement_steps += s.refinement_steps;
            // NaN, once seen, stays (`f64::max` would drop it).
            if s.backward_error.is_nan() || s.backward_error > stats.max_backward_error {
                stats.max_backward_error = s.backward_error;
            }
        }
        Err(e) => {
            registry.failure.get_or_insert(format!("ma27cd: {e}"));
            x.fill(f64::NAN);
        }
    }
}
