//! `singular_values` and `svd`: the values of nalgebra's SVD on ordinary matrices, the
//! same values scaled on matrices whose entries are near the ends of f64's range (where
//! nalgebra's own SVD overflows and panics), and `None` for an entry that is not finite.

use nalgebra::DMatrix;
use nomsens_lti::{Complex, singular_values, svd};
use proptest::prelude::*;

fn matrix(rows: usize, columns: usize, entries: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(rows, columns, |i, j| {
        entries[(i * columns + j) % entries.len()]
    })
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    let size = b.first().copied().unwrap_or(0.0);
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * size)
}

proptest! {
    /// Within 1e-13 of σ_max of nalgebra's sorted values, and for M·2^k (k up to ±1000,
    /// where M·2^k has entries near 1e±300) the same values times 2^k to 1e-13.
    #[test]
    fn values_match_nalgebra_and_scale_with_the_matrix(
        rows in 1usize..7,
        columns in 1usize..7,
        entries in prop::collection::vec(-10.0f64..10.0, 1..50),
        k in -1000i32..1000,
    ) {
        let m = matrix(rows, columns, &entries);
        let ours = singular_values(&m).unwrap();
        let theirs: Vec<f64> = m.singular_values().iter().copied().collect();
        prop_assert!(close(&ours, &theirs, 1e-13), "{ours:?} vs {theirs:?}");
        prop_assert!(ours.windows(2).all(|w| w[0] >= w[1]));
        let factor = 2f64.powi(k / 2) * 2f64.powi(k - k / 2);
        let scaled = singular_values(&(&m * factor)).unwrap();
        let expected: Vec<f64> = ours.iter().map(|s| s * factor).collect();
        prop_assert!(close(&scaled, &expected, 1e-13), "{scaled:?} vs {expected:?}");
    }
}

#[test]
fn an_entry_that_is_not_finite_gives_none() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut m = DMatrix::from_element(3, 2, 1.0);
        m[(2, 1)] = bad;
        assert_eq!(singular_values(&m), None, "{bad}");
        assert!(svd(&m, true, true).is_none(), "{bad}");
    }
}

#[test]
fn entries_near_f64_max_give_values_not_a_panic() {
    // σ_max = √(1.7² + 1)·1e308 ≈ 1.97e308 is beyond f64::MAX: infinite, not NaN.
    let m = DMatrix::from_row_slice(2, 2, &[1.7e308, 1e308, 0.0, 1e-300]);
    let sv = singular_values(&m).unwrap();
    assert!(sv[0].is_infinite(), "{sv:?}");
    assert!(sv[1] >= 0.0 && sv[1] < 1e-290, "{sv:?}");
    // Halved, the largest value is finite: √(1.7² + 1)/2·1e308 ≈ 0.986e308.
    let half = singular_values(&(m * 0.5)).unwrap();
    assert!((half[0] / 0.986_154e308 - 1.0).abs() < 1e-5, "{half:?}");
}

#[test]
fn complex_matrices_and_the_factors() {
    // A unitary times diag(5, 2): singular values 5 and 2, whatever the unitary.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let u = DMatrix::from_row_slice(
        2,
        2,
        &[
            Complex::new(s, 0.0),
            Complex::new(0.0, s),
            Complex::new(0.0, s),
            Complex::new(s, 0.0),
        ],
    );
    let d = DMatrix::from_row_slice(
        2,
        2,
        &[
            Complex::new(2.0, 0.0),
            Complex::new(0.0, 0.0),
            Complex::new(0.0, 0.0),
            Complex::new(5.0, 0.0),
        ],
    );
    let m = &u * &d;
    let sv = singular_values(&m).unwrap();
    assert!(close(&sv, &[5.0, 2.0], 1e-15), "{sv:?}");
    let f = svd(&m, true, true).unwrap();
    let (left, right) = (f.u.unwrap(), f.v_t.unwrap());
    let sigma = DMatrix::from_diagonal(&f.singular_values.map(|v| Complex::new(v, 0.0)));
    let back = left * sigma * right;
    assert!((back - m).norm() < 1e-14);
}
