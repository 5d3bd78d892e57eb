//! Validation of an `Nlp`'s dimensions, bounds and sparsity before Ipopt sees them, and
//! their conversion to Ipopt's 32-bit, infinity-as-±1e19 form.

use super::{Bounds, Matrix, Nlp, SolveError, Sparsity, SparsityError};

/// A validated problem structure, in the form Ipopt's C interface takes.
#[derive(Debug, Clone)]
pub(crate) struct Structure {
    pub n: usize,
    pub m: usize,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub g_lower: Vec<f64>,
    pub g_upper: Vec<f64>,
    pub jac_rows: Vec<i32>,
    pub jac_cols: Vec<i32>,
    pub hess_rows: Vec<i32>,
    pub hess_cols: Vec<i32>,
}

impl Structure {
    /// Reads and validates `nlp`'s structure; `lower_inf`/`upper_inf` replace ±∞ bounds.
    pub fn from_nlp(nlp: &dyn Nlp, lower_inf: f64, upper_inf: f64) -> Result<Self, SolveError> {
        let dims = nlp.dims();
        let (n, m) = (dims.n_vars, dims.n_cons);
        if n == 0 || i32::try_from(n).is_err() {
            return Err(SolveError::Size {
                what: "n_vars",
                value: n,
            });
        }
        if i32::try_from(m).is_err() {
            return Err(SolveError::Size {
                what: "n_cons",
                value: m,
            });
        }
        let Bounds {
            mut x_lower,
            mut x_upper,
            mut g_lower,
            mut g_upper,
        } = nlp.bounds();
        check_len("x_lower", n, x_lower.len())?;
        check_len("x_upper", n, x_upper.len())?;
        check_len("g_lower", m, g_lower.len())?;
        check_len("g_upper", m, g_upper.len())?;
        map_bounds("x", &mut x_lower, &mut x_upper, lower_inf, upper_inf)?;
        map_bounds("g", &mut g_lower, &mut g_upper, lower_inf, upper_inf)?;

        let jac = nlp.jacobian_sparsity();
        let (jac_rows, jac_cols) = validate_pattern(Matrix::Jacobian, &jac, m, n)?;
        if m > 0 && jac_rows.is_empty() {
            return Err(SparsityError::EmptyJacobian { n_cons: m }.into());
        }
        let hess = nlp.hessian_sparsity();
        let (hess_rows, hess_cols) = validate_pattern(Matrix::Hessian, &hess, n, n)?;
        Ok(Self {
            n,
            m,
            x_lower,
            x_upper,
            g_lower,
            g_upper,
            jac_rows,
            jac_cols,
            hess_rows,
            hess_cols,
        })
    }
}

pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), SolveError> {
    if expected == found {
        Ok(())
    } else {
        Err(SolveError::Dimension {
            what,
            expected,
            found,
        })
    }
}

/// Checks that every entry of `v` is finite.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), SolveError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(SolveError::NonFiniteStart {
            what,
            index,
            value: v[index],
        }),
    }
}

fn map_bounds(
    what: &'static str,
    lower: &mut [f64],
    upper: &mut [f64],
    lower_inf: f64,
    upper_inf: f64,
) -> Result<(), SolveError> {
    for (index, (l, u)) in lower.iter_mut().zip(upper.iter_mut()).enumerate() {
        let bad =
            l.is_nan() || u.is_nan() || *l > *u || *l == f64::INFINITY || *u == f64::NEG_INFINITY;
        if bad {
            return Err(SolveError::InvalidBound {
                what,
                index,
                lower: *l,
                upper: *u,
            });
        }
        if *l == f64::NEG_INFINITY {
            *l = lower_inf;
        }
        if *u == f64::INFINITY {
            *u = upper_inf;
        }
    }
    Ok(())
}

/// Validates a pattern (lengths, ranges, lower triangle for the Hessian, no duplicates) and
/// converts it to Ipopt's 0-based `i32` indices.
pub(crate) fn validate_pattern(
    matrix: Matrix,
    p: &Sparsity,
    n_rows: usize,
    n_cols: usize,
) -> Result<(Vec<i32>, Vec<i32>), SparsityError> {
    if p.rows.len() != p.cols.len() {
        return Err(SparsityError::LengthMismatch {
            matrix,
            rows: p.rows.len(),
            cols: p.cols.len(),
        });
    }
    let nnz = p.rows.len();
    if i32::try_from(nnz).is_err() {
        return Err(SparsityError::TooLarge { matrix, nnz });
    }
    for (entry, (&row, &col)) in p.rows.iter().zip(&p.cols).enumerate() {
        if row >= n_rows || col >= n_cols {
            return Err(SparsityError::OutOfRange {
                matrix,
                entry,
                row,
                col,
                n_rows,
                n_cols,
            });
        }
        if matrix == Matrix::Hessian && row < col {
            return Err(SparsityError::UpperTriangle { entry, row, col });
        }
    }
    let mut order: Vec<usize> = (0..nnz).collect();
    order.sort_unstable_by_key(|&k| (p.rows[k], p.cols[k], k));
    for w in order.windows(2) {
        let (a, b) = (w[0], w[1]);
        if p.rows[a] == p.rows[b] && p.cols[a] == p.cols[b] {
            return Err(SparsityError::Duplicate {
                matrix,
                first: a,
                second: b,
                row: p.rows[a],
                col: p.cols[a],
            });
        }
    }
    // Ranges were checked against n_rows, n_cols <= i32::MAX, so the casts are exact.
    let rows = p.rows.iter().map(|&r| r as i32).collect();
    let cols = p.cols.iter().map(|&c| c as i32).collect();
    Ok((rows, cols))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern(entries: &[(usize, usize)]) -> Sparsity {
        let mut s = Sparsity::default();
        for &(r, c) in entries {
            s.push(r, c);
        }
        s
    }

    #[test]
    fn accepts_a_valid_lower_triangle() {
        let (r, c) = validate_pattern(Matrix::Hessian, &pattern(&[(0, 0), (2, 1), (1, 0)]), 3, 3)
            .expect("valid");
        assert_eq!(r, vec![0, 2, 1]);
        assert_eq!(c, vec![0, 1, 0]);
    }

    #[test]
    fn rejects_each_kind_of_bad_pattern() {
        let e = validate_pattern(Matrix::Hessian, &pattern(&[(0, 1)]), 2, 2).unwrap_err();
        assert_eq!(
            e,
            SparsityError::UpperTriangle {
                entry: 0,
                row: 0,
                col: 1
            }
        );
        let e = validate_pattern(Matrix::Jacobian, &pattern(&[(0, 0), (1, 3)]), 2, 3).unwrap_err();
        assert!(matches!(
            e,
            SparsityError::OutOfRange {
                entry: 1,
                row: 1,
                col: 3,
                ..
            }
        ));
        let e = validate_pattern(Matrix::Jacobian, &pattern(&[(1, 2), (0, 0), (1, 2)]), 2, 3)
            .unwrap_err();
        assert_eq!(
            e,
            SparsityError::Duplicate {
                matrix: Matrix::Jacobian,
                first: 0,
                second: 2,
                row: 1,
                col: 2
            }
        );
        let mut p = pattern(&[(0, 0)]);
        p.cols.push(1);
        let e = validate_pattern(Matrix::Jacobian, &p, 2, 3).unwrap_err();
        assert!(matches!(
            e,
            SparsityError::LengthMismatch {
                rows: 1,
                cols: 2,
                ..
            }
        ));
    }

    #[test]
    fn infinite_bounds_become_ipopt_infinity_and_bad_ones_are_named() {
        let mut l = vec![f64::NEG_INFINITY, 0.0];
        let mut u = vec![1.0, f64::INFINITY];
        map_bounds("x", &mut l, &mut u, -1e19, 1e19).expect("valid");
        assert_eq!((l, u), (vec![-1e19, 0.0], vec![1.0, 1e19]));
        let mut l = vec![0.0, 2.0];
        let mut u = vec![1.0, 1.0];
        let e = map_bounds("g", &mut l, &mut u, -1e19, 1e19).unwrap_err();
        assert!(matches!(
            e,
            SolveError::InvalidBound {
                what: "g",
                index: 1,
                ..
            }
        ));
        let mut l = vec![f64::NAN];
        let mut u = vec![1.0];
        assert!(map_bounds("x", &mut l, &mut u, -1e19, 1e19).is_err());
    }
}
