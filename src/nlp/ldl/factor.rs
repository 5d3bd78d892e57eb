//! The factorisation: a sparse LDLᵀ of a symmetric (indefinite) matrix given as triplets,
//! on faer's sparse Cholesky machinery, with dynamic pivot regularisation, inertia,
//! iterative refinement against the unregularised matrix, and a singularity test.
//!
//! # Why this shape
//! Ipopt's KKT matrices have a zero diagonal block (the constraints) and entries up to
//! ~1e14, and faer has no pivoting across supernodes. Without pivoting, a zero diagonal
//! entry met first in the fill-reducing order stops an LDLᵀ at once. Dynamic
//! regularisation *without* prescribed signs replaces a pivot `d` with `|d| ≤ ε` by `±δ`
//! (the sign of `d`, `+` for zero): a constraint row eliminated before its primal
//! neighbours gets `+δ`, the neighbour then gets `h − a²/δ < 0`, so the pair still
//! counts one positive and one negative eigenvalue, the inertia Ipopt needs. (Prescribing
//! the signs, `+` primal and `−` dual, forces legitimately negative primal pivots positive
//! and was unusable.) The perturbed pivots cost accuracy, so every solve is refined
//! against the matrix as given, and a factorisation whose perturbation changes the
//! solution materially is reported singular (see [`SparseLdl::factorize`]).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLdltRef, CholeskySymbolicParams, LdltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use thiserror::Error;

/// Which of faer's two numeric kernels to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// faer's choice from the flop count of the symbolic factorisation.
    #[default]
    Auto,
    /// Column by column (best for very sparse factors).
    Simplicial,
    /// Dense blocks of columns with the same pattern.
    Supernodal,
}

/// Numerical settings of [`SparseLdl`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LdlSettings {
    /// A pivot with `|d| ≤ epsilon` is regularised.
    pub epsilon: f64,
    /// A regularised pivot becomes `±delta` (the sign of `d`, `+` for zero).
    pub delta: f64,
    /// At most this many steps of iterative refinement per solve (0: none). A step is
    /// taken only while the componentwise backward error is above
    /// [`refinement_tolerance`](Self::refinement_tolerance) and was at least halved by the
    /// previous step (LAPACK's `xSYRFS` rule).
    pub max_refinement_steps: usize,
    /// Componentwise backward error below which a solution is not refined.
    pub refinement_tolerance: f64,
    /// A factorisation is reported singular when one refinement step of a test solve
    /// changes the solution by more than this fraction of its size (see
    /// [`SparseLdl::factorize`]) ...
    pub singular_ratio: f64,
    /// ... or when the refined test solve ends with a larger componentwise backward error.
    pub singular_backward_error: f64,
    /// Numeric kernel.
    pub kernel: Kernel,
}

impl Default for LdlSettings {
    /// ε 1e-12 and δ 1e-8: the values that gave MUMPS's inertia on every captured LBMPC
    /// KKT matrix; up to ten refinement steps (each gains about the singularity ratio's
    /// factor, and the halving rule stops a stagnating one), none below a backward error
    /// of 4 ulps;
    /// singular above a ratio of 0.5, i.e. when the smallest eigenvalue the
    /// regularisation touched is about δ or less, or when refinement cannot bring the test
    /// solve below a backward error of 1e-10 (Ipopt's `residual_ratio_max`), i.e. when
    /// rounding in factors grown by the regularised pivots swamps the solution.
    fn default() -> Self {
        Self {
            epsilon: 1e-12,
            delta: 1e-8,
            max_refinement_steps: 10,
            refinement_tolerance: 4.0 * f64::EPSILON,
            singular_ratio: 0.5,
            singular_backward_error: 1e-10,
            kernel: Kernel::Auto,
        }
    }
}

/// Why a pattern cannot be analysed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum AnalyseError {
    /// The matrix has no rows.
    #[error("the matrix has dimension 0")]
    Empty,
    /// `rows` and `cols` differ in length.
    #[error("{rows} row indices but {cols} column indices")]
    LengthMismatch {
        /// Length of `rows`.
        rows: usize,
        /// Length of `cols`.
        cols: usize,
    },
    /// An entry lies outside the n × n matrix.
    #[error("entry {entry} at ({row}, {col}) is outside the {n} x {n} matrix")]
    OutOfRange {
        /// Position of the entry.
        entry: usize,
        /// Its row (0-based).
        row: usize,
        /// Its column (0-based).
        col: usize,
        /// Dimension.
        n: usize,
    },
    /// More rows or entries than 32-bit indices can count.
    #[error("{what} = {value} does not fit a 32-bit index")]
    TooLarge {
        /// "n" or "entries".
        what: &'static str,
        /// The size.
        value: usize,
    },
    /// faer's symbolic factorisation failed (out of memory or index overflow).
    #[error("symbolic factorisation: {0}")]
    Symbolic(String),
}

/// Why a factorisation or solve did not produce a usable result.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FactorError {
    /// `values` (or the right-hand side) has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    Length {
        /// "values" or "rhs".
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// A matrix entry is NaN or infinite.
    #[error("entry {entry} is {value}")]
    NonFinite {
        /// Position of the triplet.
        entry: usize,
        /// Its value.
        value: f64,
    },
    /// The factorisation broke down (a pivot overflowed or became NaN).
    #[error("pivot {pivot} is zero or not finite")]
    Breakdown {
        /// Position of the pivot in elimination order.
        pivot: usize,
    },
    /// The matrix is singular, or so close to it that the regularised pivots change the
    /// solution materially, or so ill-conditioned that refinement cannot repair them.
    #[error("the matrix is numerically singular (refinement ratio {ratio:e}, backward error {backward_error:e})")]
    Singular {
        /// Size of the first refinement correction relative to the test solution (NaN
        /// when the test solution was not finite).
        ratio: f64,
        /// Backward error the test solve's refinement reached.
        backward_error: f64,
    },
    /// `solve_in_place` before a successful `factorize`.
    #[error("no valid factorisation to solve with")]
    NotFactorized,
}

/// Signs of the eigenvalues of a factorised matrix (Sylvester: the signs of D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inertia {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Negative eigenvalues.
    pub negative: usize,
}

/// Outcome of a successful [`SparseLdl::factorize`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Factorization {
    /// Inertia of the factorised (regularised) matrix, that of the given one when it is
    /// not singular.
    pub inertia: Inertia,
    /// Pivots replaced by ±δ.
    pub regularized_pivots: usize,
    /// The singularity test's ratio (0 when no pivot was regularised and the test was
    /// skipped): below [`LdlSettings::singular_ratio`].
    pub singularity_ratio: f64,
    /// The backward error the test solve reached (0 when skipped): below
    /// [`LdlSettings::singular_backward_error`].
    pub test_backward_error: f64,
}

/// Outcome of a [`SparseLdl::solve_in_place`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveInfo {
    /// Refinement steps taken.
    pub refinement_steps: usize,
    /// Backward error of the returned solution against the matrix as given: componentwise,
    /// and normwise on rows whose componentwise measure is negligible (see `residual`).
    pub backward_error: f64,
}

/// A sparse symmetric LDLᵀ: [`analyse`](Self::analyse) a triplet pattern once,
/// [`factorize`](Self::factorize) values in that pattern as often as needed, and
/// [`solve_in_place`](Self::solve_in_place) with the latest factors. All buffers are
/// allocated by `analyse`; factorising and solving allocate nothing.
///
/// Triplets may be in either triangle (an entry (i, j) stands for (j, i) too), repeat
/// (values are summed) and hold explicit zeros.
pub struct SparseLdl {
    n: usize,
    settings: LdlSettings,
    /// The pattern's analysis, shared by every factorisation of that pattern.
    pattern: Arc<Pattern>,
    /// The matrix as given, summed into the CSC pattern (lower triangle).
    values: Vec<f64>,
    /// The equilibrated matrix S A S that is factorised, and S.
    scaled: Vec<f64>,
    scale: Vec<f64>,
    /// ‖A_i‖∞ of each row of the matrix as given, for the backward error's normwise term.
    row_max: Vec<f64>,
    l_values: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    /// Work vectors of length n: right-hand side copy, residual, |A||x| + |b|, previous x,
    /// the singularity test's solution.
    b: Vec<f64>,
    r: Vec<f64>,
    t: Vec<f64>,
    prev: Vec<f64>,
    x: Vec<f64>,
    factorization: Option<Factorization>,
}

/// The analysis of a triplet pattern: its lower-triangle CSC structure, where each
/// triplet goes in it, the AMD ordering and faer's symbolic factorisation. It depends on
/// the pattern alone, so one analysis serves every [`SparseLdl`] built
/// [`with_pattern`](SparseLdl::with_pattern) from it (Ipopt analyses the same KKT
/// pattern at the start of every solve; the MA27 glue keeps the last few).
pub struct Pattern {
    n: usize,
    kernel: Kernel,
    /// The triplets as given, to recognise the same pattern again.
    rows: Vec<u32>,
    cols: Vec<u32>,
    /// For each triplet, its position in the lower-triangle CSC arrays.
    slot: Vec<u32>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    symbolic: SymbolicCholesky<u32>,
}

impl std::fmt::Debug for Pattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pattern")
            .field("n", &self.n)
            .field("entries", &self.slot.len())
            .field("pattern_nnz", &self.row_idx.len())
            .field("factor_nnz", &self.symbolic.len_val())
            .field("kernel", &self.kernel)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for SparseLdl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLdl")
            .field("n", &self.n)
            .field("entries", &self.pattern.slot.len())
            .field("pattern_nnz", &self.pattern.row_idx.len())
            .field("factor_nnz", &self.l_values.len())
            .field("factorization", &self.factorization)
            .finish_non_exhaustive()
    }
}

impl Pattern {
    /// Symbolic analysis of the n × n pattern `(rows[k], cols[k])` (0-based): the AMD
    /// ordering, the elimination tree and the factor's structure, for faer's `kernel`.
    pub fn analyse(
        n: usize,
        rows: &[usize],
        cols: &[usize],
        kernel: Kernel,
    ) -> Result<Self, AnalyseError> {
        if n == 0 {
            return Err(AnalyseError::Empty);
        }
        if rows.len() != cols.len() {
            return Err(AnalyseError::LengthMismatch {
                rows: rows.len(),
                cols: cols.len(),
            });
        }
        let fits = |what, value: usize| {
            u32::try_from(value)
                .map(|_| ())
                .map_err(|_| AnalyseError::TooLarge { what, value })
        };
        fits("n", n)?;
        // Every diagonal entry is added, so that a structurally missing one is a zero.
        fits("entries", rows.len() + n)?;
        // (column, row, triplet) of the lower triangle; the diagonal under u32::MAX.
        let mut keys: Vec<(u32, u32, u32)> = Vec::with_capacity(rows.len() + n);
        for (k, (&r, &c)) in rows.iter().zip(cols).enumerate() {
            if r >= n || c >= n {
                return Err(AnalyseError::OutOfRange {
                    entry: k,
                    row: r,
                    col: c,
                    n,
                });
            }
            // Checked above: n, and so r, c and k, fit in u32.
            keys.push((r.min(c) as u32, r.max(c) as u32, k as u32));
        }
        keys.extend((0..n as u32).map(|j| (j, j, u32::MAX)));
        keys.sort_unstable();

        let mut slot = vec![0u32; rows.len()];
        let mut col_ptr = vec![0u32; n + 1];
        let mut row_idx: Vec<u32> = Vec::with_capacity(keys.len());
        let mut last = None;
        for &(c, r, k) in &keys {
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c as usize + 1] += 1;
                last = Some((c, r));
            }
            if k != u32::MAX {
                slot[k as usize] = (row_idx.len() - 1) as u32;
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        drop(keys);

        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: match kernel {
                Kernel::Auto => SupernodalThreshold::AUTO,
                Kernel::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
                Kernel::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
            },
            ..Default::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|e| AnalyseError::Symbolic(format!("{e:?}")))?;
        Ok(Self {
            n,
            kernel,
            // Checked above: every index is below n, which fits in u32.
            rows: rows.iter().map(|&r| r as u32).collect(),
            cols: cols.iter().map(|&c| c as u32).collect(),
            slot,
            col_ptr,
            row_idx,
            symbolic,
        })
    }

    /// Whether this is the analysis of the n × n pattern `(rows, cols)` for `kernel`:
    /// the same triplets in the same order.
    pub fn is_for(&self, n: usize, rows: &[usize], cols: &[usize], kernel: Kernel) -> bool {
        self.n == n
            && self.kernel == kernel
            && self.rows.len() == rows.len()
            && self.cols.len() == cols.len()
            && self.rows.iter().zip(rows).all(|(&a, &b)| a as usize == b)
            && self.cols.iter().zip(cols).all(|(&a, &b)| a as usize == b)
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of triplets.
    pub fn entries(&self) -> usize {
        self.slot.len()
    }

    /// Stored entries of the factor L (and D).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }
}

impl SparseLdl {
    /// Symbolic analysis of the n × n pattern `(rows[k], cols[k])` (0-based), see
    /// [`Pattern::analyse`], and every buffer.
    pub fn analyse(
        n: usize,
        rows: &[usize],
        cols: &[usize],
        settings: LdlSettings,
    ) -> Result<Self, AnalyseError> {
        let pattern = Pattern::analyse(n, rows, cols, settings.kernel)?;
        Ok(Self::with_pattern(Arc::new(pattern), settings))
    }

    /// A factorisation of matrices in an analysed pattern, with buffers of its own. The
    /// pattern's kernel replaces `settings.kernel`.
    pub fn with_pattern(pattern: Arc<Pattern>, settings: LdlSettings) -> Self {
        let symbolic = &pattern.symbolic;
        let factor_mem = MemBuffer::new(
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
        );
        let solve_mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let (n, nnz) = (pattern.n, pattern.row_idx.len());
        Self {
            n,
            settings: LdlSettings {
                kernel: pattern.kernel,
                ..settings
            },
            values: vec![0.0; nnz],
            scaled: vec![0.0; nnz],
            scale: vec![1.0; n],
            row_max: vec![0.0; n],
            l_values: vec![0.0; symbolic.len_val()],
            factor_mem,
            solve_mem,
            b: vec![0.0; n],
            r: vec![0.0; n],
            t: vec![0.0; n],
            prev: vec![0.0; n],
            x: vec![0.0; n],
            factorization: None,
            pattern,
        }
    }

    /// The analysis this factorisation works in.
    pub fn pattern(&self) -> &Arc<Pattern> {
        &self.pattern
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of triplets the pattern was given with (the length `factorize` expects).
    pub fn entries(&self) -> usize {
        self.pattern.slot.len()
    }

    /// Stored entries of the factor L (and D).
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Whether faer chose (or was told to use) the supernodal kernel.
    pub fn is_supernodal(&self) -> bool {
        matches!(
            self.pattern.symbolic.raw(),
            SymbolicCholeskyRaw::Supernodal(_)
        )
    }

    /// The settings in force.
    pub fn settings(&self) -> &LdlSettings {
        &self.settings
    }

    /// The settings, to change them between factorisations (the kernel is fixed by
    /// `analyse`).
    pub fn settings_mut(&mut self) -> &mut LdlSettings {
        &mut self.settings
    }

    /// The last successful factorisation, if the factors are valid.
    pub fn factorization(&self) -> Option<&Factorization> {
        self.factorization.as_ref()
    }

    /// Factorises the matrix with triplet values `values` (one per analysed triplet).
    ///
    /// When a pivot was regularised, a test solve checks that the perturbation did not
    /// change the matrix materially: with a fixed right-hand side b, x₀ = (LDLᵀ)⁻¹b and
    /// one refinement correction d = (LDLᵀ)⁻¹(b − A x₀). For a regular A the correction
    /// is tiny (rounding and δ-sized); for a singular A the regularised pivots stand in
    /// for a zero eigenvalue, x₀ grows like 1/δ along its eigenvector and so does every
    /// correction, ‖d‖ ≈ ‖x₀‖. A ratio ‖d‖∞/‖x₀‖∞ above
    /// [`LdlSettings::singular_ratio`] is [`FactorError::Singular`], and so is a test
    /// solve that refinement cannot bring below
    /// [`LdlSettings::singular_backward_error`] (on late interior-point iterations the
    /// regularised pivots can grow the factors until rounding swamps the solution). The
    /// test costs one refined solve per factorisation.
    pub fn factorize(&mut self, values: &[f64]) -> Result<Factorization, FactorError> {
        self.factorization = None;
        if values.len() != self.pattern.slot.len() {
            return Err(FactorError::Length {
                what: "values",
                expected: self.pattern.slot.len(),
                found: values.len(),
            });
        }
        if let Some((entry, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FactorError::NonFinite { entry, value });
        }
        self.values.fill(0.0);
        for (&s, &v) in self.pattern.slot.iter().zip(values) {
            self.values[s as usize] += v;
        }
        self.equilibrate();
        let (eps, delta) = (self.settings.epsilon, self.settings.delta);
        {
            // SAFETY (of the unchecked view): col_ptr and row_idx were built by `analyse`
            // and checked by `new_checked` there; neither has changed since.
            let pattern = unsafe {
                SymbolicSparseColMatRef::new_unchecked(
                    self.n,
                    self.n,
                    &self.pattern.col_ptr,
                    None,
                    &self.pattern.row_idx,
                )
            };
            let a = SparseColMatRef::new(pattern, &self.scaled);
            let regularization = LdltRegularization {
                dynamic_regularization_signs: None,
                dynamic_regularization_delta: delta,
                dynamic_regularization_epsilon: eps,
            };
            let stack = MemStack::new(&mut self.factor_mem);
            if let Err(e) = self.pattern.symbolic.factorize_numeric_ldlt(
                &mut self.l_values,
                a,
                Side::Lower,
                regularization,
                Par::Seq,
                stack,
                Default::default(),
            ) {
                let faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } = e;
                return Err(FactorError::Breakdown { pivot: index });
            }
        }
        let mut inertia = Inertia::default();
        let mut regularized = 0;
        let mut breakdown = None;
        self.for_each_pivot(|k, d| {
            if d > 0.0 {
                inertia.positive += 1;
            } else if d < 0.0 {
                inertia.negative += 1;
            } else if breakdown.is_none() {
                breakdown = Some(k);
            }
            if !d.is_finite() && breakdown.is_none() {
                breakdown = Some(k);
            }
            if d.abs() == delta {
                regularized += 1;
            }
        });
        if let Some(pivot) = breakdown {
            return Err(FactorError::Breakdown { pivot });
        }
        let mut f = Factorization {
            inertia,
            regularized_pivots: regularized,
            singularity_ratio: 0.0,
            test_backward_error: 0.0,
        };
        if regularized > 0 {
            let (ratio, berr) = self.singularity_test();
            f.singularity_ratio = ratio;
            f.test_backward_error = berr;
            // NaN (a non-finite test solution) is singular too.
            if !(ratio <= self.settings.singular_ratio
                && berr <= self.settings.singular_backward_error)
            {
                return Err(FactorError::Singular {
                    ratio,
                    backward_error: berr,
                });
            }
        }
        self.factorization = Some(f);
        Ok(f)
    }

    /// Calls `f(k, d_k)` for every pivot, in elimination order.
    fn for_each_pivot(&self, mut f: impl FnMut(usize, f64)) {
        match self.pattern.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                // faer's simplicial LDLᵀ keeps d_j as the first entry of column j.
                for (j, &start) in s.col_ptr()[..self.n].iter().enumerate() {
                    f(j, self.l_values[start as usize]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                // ... and the supernodal one on the diagonal of each supernode's block.
                let l = SupernodalLdltRef::new(s, &self.l_values);
                let mut k = 0;
                for sn in 0..s.n_supernodes() {
                    let block = l.supernode(sn).val();
                    for i in 0..block.ncols() {
                        f(k, block[(i, i)]);
                        k += 1;
                    }
                }
            }
        }
    }

    /// [`factorize`](Self::factorize)'s singularity test: the first correction's ratio
    /// and the backward error the refinement reached.
    fn singularity_test(&mut self) -> (f64, f64) {
        // A fixed right-hand side with entries of both signs in [0.5, 1.5), so that it has
        // a component along any null vector (a constant vector could miss one).
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for v in self.b.iter_mut() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            *v = if state & 1 == 0 { 0.5 + u } else { -0.5 - u };
        }
        let mut x = std::mem::take(&mut self.x);
        x.copy_from_slice(&self.b);
        // At least the default refinement, so that solves configured without refinement
        // do not make every regularised factorisation singular; and no further than needed
        // to decide (a hundredth of the threshold), which saves steps on regular matrices.
        let (steps, tolerance) = (
            self.settings.max_refinement_steps,
            self.settings.refinement_tolerance,
        );
        self.settings.max_refinement_steps = steps.max(LdlSettings::default().max_refinement_steps);
        self.settings.refinement_tolerance = 0.01 * self.settings.singular_backward_error;
        let (info, ratio) = self.solve_refined(&mut x);
        (
            self.settings.max_refinement_steps,
            self.settings.refinement_tolerance,
        ) = (steps, tolerance);
        self.x = x;
        (ratio, info.backward_error)
    }

    /// x ← (LDLᵀ)⁻¹ x with the current factors, no refinement.
    fn raw_solve(&mut self, x: &mut [f64]) {
        // A⁻¹ = S (SAS)⁻¹ S.
        for (x, s) in x.iter_mut().zip(&self.scale) {
            *x *= s;
        }
        let l = LdltRef::new(&self.pattern.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.solve_mem);
        l.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, self.n, 1),
            Par::Seq,
            stack,
        );
        for (x, s) in x.iter_mut().zip(&self.scale) {
            *x *= s;
        }
    }

    /// Symmetric equilibration (Ruiz): S = diag(s) with every row of S A S of largest
    /// entry about 1, into `scaled`. The regularisation's ε and δ are then relative to
    /// the matrix rather than to entries that range over 1e-8…1e14: a constraint coupled
    /// only to a variable with a barrier term of 1e14 has a true pivot of 1e-14 that δ
    /// would swamp, but after scaling the pair is O(1). A congruence keeps the inertia,
    /// and the componentwise backward error does not see the scaling.
    fn equilibrate(&mut self) {
        let p = Arc::clone(&self.pattern);
        self.scale.fill(1.0);
        self.scaled.copy_from_slice(&self.values);
        for pass in 0..EQUILIBRATION_PASSES {
            self.t.fill(0.0);
            for j in 0..self.n {
                let (start, end) = (p.col_ptr[j] as usize, p.col_ptr[j + 1] as usize);
                for (&i, &v) in p.row_idx[start..end].iter().zip(&self.scaled[start..end]) {
                    let (i, v) = (i as usize, v.abs());
                    self.t[i] = self.t[i].max(v);
                    self.t[j] = self.t[j].max(v);
                }
            }
            if pass == 0 {
                self.row_max.copy_from_slice(&self.t);
            }
            // Balanced: every row's largest entry within the tolerance's factor of 1 (an
            // empty row cannot be scaled and does not count). No logarithms: this loop runs
            // n times a pass.
            let mut balanced = true;
            for (r, &t) in self.r.iter_mut().zip(&self.t) {
                *r = if t > 0.0 { 1.0 / t.sqrt() } else { 1.0 };
                balanced &=
                    t == 0.0 || (t < EQUILIBRATION_TOLERANCE && t * EQUILIBRATION_TOLERANCE > 1.0);
            }
            if balanced {
                break;
            }
            for (s, r) in self.scale.iter_mut().zip(&self.r) {
                *s *= r;
            }
            for j in 0..self.n {
                let (start, end) = (p.col_ptr[j] as usize, p.col_ptr[j + 1] as usize);
                for (&i, v) in p.row_idx[start..end]
                    .iter()
                    .zip(&mut self.scaled[start..end])
                {
                    *v *= self.r[i as usize] * self.r[j];
                }
            }
        }
    }

    /// Solves A x = rhs in place with the factors of the last successful `factorize`,
    /// refining against A as given (see [`LdlSettings::max_refinement_steps`]).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<SolveInfo, FactorError> {
        if self.factorization.is_none() {
            return Err(FactorError::NotFactorized);
        }
        if rhs.len() != self.n {
            return Err(FactorError::Length {
                what: "rhs",
                expected: self.n,
                found: rhs.len(),
            });
        }
        self.b.copy_from_slice(rhs);
        Ok(self.solve_refined(rhs).0)
    }

    /// The backward error of `x` for the matrix as given and `self.b` (see [`residual`]),
    /// leaving the residual b − Ax in `self.r`.
    fn backward_error(&mut self, x: &[f64]) -> f64 {
        residual(
            Matrix {
                col_ptr: &self.pattern.col_ptr,
                row_idx: &self.pattern.row_idx,
                values: &self.values,
                row_max: &self.row_max,
            },
            x,
            &self.b,
            &mut self.r,
            &mut self.t,
        )
    }

    /// x ← A⁻¹b with b in `self.b` and x a copy of it on entry, refined: the solve info
    /// and the size of the first correction relative to the unrefined solution (0 without
    /// one).
    fn solve_refined(&mut self, rhs: &mut [f64]) -> (SolveInfo, f64) {
        self.raw_solve(rhs);
        let mut first_ratio = 0.0;
        let mut berr = self.backward_error(rhs);
        let mut steps = 0;
        while steps < self.settings.max_refinement_steps
            && berr > self.settings.refinement_tolerance
        {
            self.prev.copy_from_slice(rhs);
            let mut d = std::mem::take(&mut self.r);
            self.raw_solve(&mut d);
            if steps == 0 {
                first_ratio = inf_norm(&d) / inf_norm(rhs);
            }
            for (x, d) in rhs.iter_mut().zip(&d) {
                *x += d;
            }
            self.r = d;
            steps += 1;
            let next = self.backward_error(rhs);
            // A step that did not help is undone; one that did not halve the error ends
            // the refinement (LAPACK's rule).
            if next >= berr || next.is_nan() {
                rhs.copy_from_slice(&self.prev);
                break;
            }
            let halved = next <= 0.5 * berr;
            berr = next;
            if !halved {
                break;
            }
        }
        (
            SolveInfo {
                refinement_steps: steps,
                backward_error: berr,
            },
            first_ratio,
        )
    }
}

/// The larger of `m` and `e`, NaN if either is (`f64::max` would drop a NaN).
fn nan_max(m: f64, e: f64) -> f64 {
    if e.is_nan() || e > m {
        e
    } else {
        m
    }
}

/// At most this many passes of [`SparseLdl::equilibrate`]; each halves the logarithm of
/// the rows' imbalance, so 1e14 comes to within a factor of 2 in about six.
const EQUILIBRATION_PASSES: usize = 8;
/// Equilibration stops once every row's largest entry is within this factor of 1.
const EQUILIBRATION_TOLERANCE: f64 = 2.0;

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| nan_max(m, x.abs()))
}

/// A symmetric matrix stored as its lower triangle (CSC), with each row's largest |entry|.
#[derive(Clone, Copy)]
struct Matrix<'a> {
    col_ptr: &'a [u32],
    row_idx: &'a [u32],
    values: &'a [f64],
    row_max: &'a [f64],
}

/// r = b − A x, and the backward error of Arioli, Demmel and Duff (1989), the measure
/// sparse direct solvers refine against: componentwise, |r_i| / (|A||x| + |b|)_i, on
/// every row where that denominator is not negligible, and on the others (rows whose
/// terms are all near zero, where a rounding-level x_j would otherwise count as an error
/// of 1) |r_i| / ((|A||x|)_i + ‖A_i‖∞‖x‖∞). A row's denominator is negligible below
/// 1000·n·ε·(‖A_i‖∞‖x‖∞ + |b_i|). NaN if anything is not finite. `t` is workspace.
fn residual(a: Matrix<'_>, x: &[f64], b: &[f64], r: &mut [f64], t: &mut [f64]) -> f64 {
    r.copy_from_slice(b);
    t.fill(0.0);
    for j in 0..x.len() {
        let (start, end) = (a.col_ptr[j] as usize, a.col_ptr[j + 1] as usize);
        let xj = x[j];
        for (&i, &v) in a.row_idx[start..end].iter().zip(&a.values[start..end]) {
            let i = i as usize;
            let p = v * xj;
            r[i] -= p;
            t[i] += p.abs();
            if i != j {
                let q = v * x[i];
                r[j] -= q;
                t[j] += q.abs();
            }
        }
    }
    let x_norm = inf_norm(x);
    let tau = 1000.0 * x.len() as f64 * f64::EPSILON;
    let mut berr = 0.0;
    for i in 0..x.len() {
        let (ri, ax, bi) = (r[i].abs(), t[i], b[i].abs());
        let normwise = a.row_max[i] * x_norm;
        let componentwise = ax + bi;
        let e = if componentwise > tau * (normwise + bi) {
            ri / componentwise
        } else if ax + normwise > 0.0 {
            ri / (ax + normwise)
        } else {
            // A zero row with b_i = 0 (then r_i = 0), or x = 0: the residual itself.
            ri
        };
        berr = nan_max(berr, e);
    }
    berr
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The identity of order 2 as a lower-triangle CSC matrix.
    fn identity() -> (Vec<u32>, Vec<u32>, Vec<f64>, Vec<f64>) {
        (vec![0, 1, 2], vec![0, 1], vec![1.0, 1.0], vec![1.0, 1.0])
    }

    fn berr(x: &[f64], b: &[f64]) -> f64 {
        let (col_ptr, row_idx, values, row_max) = identity();
        let a = Matrix {
            col_ptr: &col_ptr,
            row_idx: &row_idx,
            values: &values,
            row_max: &row_max,
        };
        let (mut r, mut t) = (vec![0.0; 2], vec![0.0; 2]);
        residual(a, x, b, &mut r, &mut t)
    }

    #[test]
    fn a_rounding_level_entry_where_b_is_zero_is_not_an_error_of_one() {
        // Row 2 has b = 0 and a solution entry of 1e-30: componentwise that row's error is
        // 1e-30 / 1e-30 = 1, though x is exact to 1e-30 in every norm.
        let e = berr(&[1.0, 1e-30], &[1.0, 0.0]);
        assert!(e < 1e-29, "{e}");
    }

    #[test]
    fn a_real_error_is_still_measured_componentwise() {
        assert_eq!(berr(&[1.0, 1e-3], &[1.0, 0.0]), 1.0);
        let e = berr(&[1.0 + 1e-10, 0.0], &[1.0, 0.0]);
        assert!((e - 0.5e-10).abs() < 1e-15, "{e}");
        assert!(berr(&[f64::NAN, 0.0], &[1.0, 0.0]).is_nan());
    }
}
