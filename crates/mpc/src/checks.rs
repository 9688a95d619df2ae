//! Shape and finiteness checks of matrices and vectors given by the user.

use nalgebra::DMatrix;

use crate::{Error, Result};

/// Checks a matrix's shape and that every entry is finite.
pub(crate) fn check_matrix(
    field: &'static str,
    m: &DMatrix<f64>,
    expected: (usize, usize),
) -> Result<()> {
    if m.shape() != expected {
        return Err(Error::ShapeMismatch {
            field,
            expected,
            found: m.shape(),
        });
    }
    check_finite_matrix(field, m)
}

/// Checks that every entry is finite, naming the first bad one.
pub(crate) fn check_finite_matrix(field: &'static str, m: &DMatrix<f64>) -> Result<()> {
    for col in 0..m.ncols() {
        for row in 0..m.nrows() {
            let value = m[(row, col)];
            if !value.is_finite() {
                return Err(Error::NonFiniteEntry {
                    field,
                    row,
                    col,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// Checks a vector's length and finiteness (as an n × 1 matrix in the error).
pub(crate) fn check_vector(field: &'static str, v: &[f64], expected: usize) -> Result<()> {
    if v.len() != expected {
        return Err(Error::ShapeMismatch {
            field,
            expected: (expected, 1),
            found: (v.len(), 1),
        });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(row) => Err(Error::NonFiniteEntry {
            field,
            row,
            col: 0,
            value: v[row],
        }),
        None => Ok(()),
    }
}

/// `Err(LengthMismatch)` unless `found` is `expected`.
pub(crate) fn check_length(field: &'static str, expected: usize, found: usize) -> Result<()> {
    if expected == found {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            field,
            expected,
            found,
        })
    }
}

/// A dot product with four accumulators, so the additions can overlap.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        let i = 4 * c;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
        acc[3] += a[i + 3] * b[i + 3];
    }
    let mut tail = 0.0;
    for i in 4 * chunks..a.len() {
        tail += a[i] * b[i];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}
