//! Regulation data (a set-point that does not change over the record): Ivar is not
//! defined and is reported as such, never as a number; the ACFs are still reported.

use nomsens_assess::{DiagnosisSettings, Error, diagnose, variance_index};

const N: usize = 1000;

/// A disturbance response: a slowly varying error around a constant set-point.
fn disturbed(set_point: f64, gain: f64) -> Vec<f64> {
    (0..N)
        .map(|k| set_point + gain * ((0.05 * k as f64).sin() + 0.3 * (0.31 * k as f64).cos()))
        .collect()
}

#[test]
fn ivar_is_not_defined_and_the_acfs_are_reported() {
    let r = vec![2.5; N];
    let y = disturbed(2.5, 1.0);
    let y0 = disturbed(2.5, 0.1);
    let err = variance_index(&r, &y, &y0).unwrap_err();
    assert!(
        matches!(err, Error::ConstantSetPoint { value: 2.5 }),
        "{err:?}"
    );

    let d = diagnose(&r, &y, &y0, None, &DiagnosisSettings::default()).unwrap();
    assert_eq!(d.variance_index(), None);
    assert_eq!(d.effect(), None);
    let first = &d.sentences()[0];
    assert!(
        first.contains("set-point") && first.contains("does not change"),
        "{first}"
    );
    assert!(!first.contains("Ivar ="), "{first}");
    assert_eq!(d.measured_acf().unwrap().values().len(), 31);
    assert!(d.nominal_acf().is_some());
}

/// The nominal loop at the set-point throughout: y0 − r is zero, its ACF does not exist,
/// and the diagnosis says so instead of failing.
#[test]
fn a_constant_nominal_error_has_no_acf() {
    let r = vec![0.0; N];
    let y = disturbed(0.0, 1.0);
    let d = diagnose(&r, &y, &r, None, &DiagnosisSettings::default()).unwrap();
    assert_eq!(d.variance_index(), None);
    assert!(d.nominal_acf().is_none());
    assert!(d.nominal_oscillation().is_none());
    assert!(
        d.to_string().contains("The ACF of y0 − r is not defined"),
        "{d}"
    );
}
