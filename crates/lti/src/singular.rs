//! Singular value decompositions that neither panic nor overflow.
//!
//! nalgebra's ordered SVD sorts its singular values with `partial_cmp(..).expect(..)`, so
//! one NaN among them is a panic ("Singular value was NaN"), and a NaN comes from a
//! non-finite entry or from an overflow inside the iteration when the entries are finite
//! but near `f64::MAX` (the Householder norms square them). Here the matrix is first
//! scaled by the power of two that brings its largest entry into [1, 2) (exact: only the
//! exponents change, apart from entries below 2⁻¹⁰²² of the largest, which become
//! subnormal or zero; the SVD resolves singular values only to about ε·σ_max anyway), the
//! unordered decomposition is run with a bounded number of iterations, and the values are
//! scaled back and sorted descending.
//! Every nalgebra SVD in the workspace goes through [`singular_values`] or [`svd`].

use nalgebra::{ComplexField, DMatrix, Dyn, SVD};

/// The iterations allowed to the implicit-shift QR of the bidiagonal form: far above the
/// two or three per singular value it takes, so that reaching it means a matrix the
/// iteration does not converge on rather than a slow one.
fn max_iterations(rows: usize, columns: usize) -> usize {
    1000 + 100 * rows.min(columns)
}

/// The largest |re| or |im| of an entry, `None` when an entry is not finite.
fn largest_part<T: ComplexField<RealField = f64>>(m: &DMatrix<T>) -> Option<f64> {
    let mut largest: f64 = 0.0;
    for v in m.iter() {
        let part = v.clone().real().abs().max(v.clone().imaginary().abs());
        if !part.is_finite() {
            return None;
        }
        largest = largest.max(part);
    }
    Some(largest)
}

/// 2^e as two factors, each a normal number for |e| ≤ 2148 (2^1074 alone overflows).
fn power_of_two(e: i32) -> (f64, f64) {
    let half = e / 2;
    (2f64.powi(half), 2f64.powi(e - half))
}

/// The SVD of `m` (real or complex) with singular values sorted descending and `U`, `Vᴴ`
/// when asked for; `None` when `m` is empty, an entry is not finite, or the iteration did
/// not converge (module documentation).
pub fn svd<T: ComplexField<RealField = f64>>(
    m: &DMatrix<T>,
    compute_u: bool,
    compute_v: bool,
) -> Option<SVD<T, Dyn, Dyn>> {
    if m.is_empty() {
        return None;
    }
    let largest = largest_part(m)?;
    let exponent = if largest > 0.0 {
        largest.log2().floor() as i32
    } else {
        0
    };
    let (down_a, down_b) = power_of_two(-exponent);
    let scaled = m.map(|v| v.scale(down_a).scale(down_b));
    let (rows, columns) = m.shape();
    let mut svd = SVD::try_new_unordered(
        scaled,
        compute_u,
        compute_v,
        f64::EPSILON,
        max_iterations(rows, columns),
    )?;
    if svd.singular_values.iter().any(|s| !s.is_finite()) {
        return None;
    }
    let (up_a, up_b) = power_of_two(exponent);
    svd.singular_values
        .iter_mut()
        .for_each(|s| *s = *s * up_a * up_b);
    // No NaN is left, so the sort cannot panic.
    svd.sort_by_singular_values();
    Some(svd)
}

/// (σ_max, σ_min) of `m` (real or complex), as [`singular_values`] gives them; both NaN
/// when `m` is empty, an entry is not finite or the iteration did not converge, so that a
/// comparison with them fails (a conditioning check refuses the matrix).
pub fn singular_value_extremes<T: ComplexField<RealField = f64>>(m: &DMatrix<T>) -> (f64, f64) {
    match singular_values(m) {
        Some(sv) if !sv.is_empty() => (sv[0], sv[sv.len() - 1]),
        _ => (f64::NAN, f64::NAN),
    }
}

/// The singular values of `m` (real or complex), descending; empty for an empty matrix;
/// `None` when an entry is not finite or the iteration did not converge (module
/// documentation). A value may be infinite when the matrix's norm exceeds `f64::MAX`.
///
/// ```
/// use nomsens_lti::{DMatrix, singular_values};
/// let m = DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, -4.0]);
/// assert_eq!(singular_values(&m), Some(vec![4.0, 3.0]));
/// // Finite entries whose singular values (√2 · 1.7e308) exceed f64::MAX: no panic.
/// let huge = DMatrix::from_row_slice(2, 2, &[1.7e308, 1.7e308, 1.7e308, -1.7e308]);
/// assert!(singular_values(&huge).unwrap().iter().all(|s| s.is_infinite()));
/// let scaled = DMatrix::from_row_slice(2, 2, &[1e300, 0.0, 0.0, 2e299]);
/// assert_eq!(singular_values(&scaled), Some(vec![1e300, 2e299]));
/// assert_eq!(singular_values(&DMatrix::from_element(1, 1, f64::NAN)), None);
/// ```
pub fn singular_values<T: ComplexField<RealField = f64>>(m: &DMatrix<T>) -> Option<Vec<f64>> {
    if m.is_empty() {
        return Some(Vec::new());
    }
    svd(m, false, false).map(|s| s.singular_values.iter().copied().collect())
}
