//! Stability without roots (Schur–Cohn, O(n²)) and the ZOH's refusal of sample times too
//! short for double precision.

use std::time::Instant;

use nalgebra::DMatrix;
use nomsens_lti::poly::{from_roots, is_schur_stable};
use nomsens_lti::{Complex, ContinuousTf, Discrete, DiscreteTf, Error, StateSpace};

#[test]
fn schur_cohn_cases() {
    assert!(is_schur_stable(&[1.0]));
    assert!(is_schur_stable(&[1.0, -0.99]));
    assert!(!is_schur_stable(&[1.0, -1.0]));
    assert!(!is_schur_stable(&[]));
    assert!(!is_schur_stable(&[0.0, 0.5]));
    assert!(!is_schur_stable(&[1.0, f64::NAN]));
    // (1 − 0.9 z⁻¹)(1 + 0.5 z⁻¹) and (1 − 1.1 z⁻¹)(1 − 0.2 z⁻¹).
    assert!(is_schur_stable(&[1.0, -0.4, -0.45]));
    assert!(!is_schur_stable(&[1.0, -1.3, 0.22]));
    // A complex pair at radius 0.99 and at 1.01.
    let pair = |r: f64| [1.0, -2.0 * r * 0.3f64.cos(), r * r];
    assert!(is_schur_stable(&pair(0.99)));
    assert!(!is_schur_stable(&pair(1.01)));
    // Not monic: the scale does not matter.
    assert!(is_schur_stable(&[4.0, -1.6, -1.8]));
}

/// The test agrees with the roots on polynomials of odd and even degree whose largest
/// root is just inside or just outside the circle.
#[test]
fn schur_cohn_agrees_with_roots() {
    for degree in 1..12 {
        for &radius in &[0.97, 1.03] {
            let mut roots: Vec<Complex<f64>> = (0..degree / 2)
                .map(|k| Complex::from_polar(0.5 + 0.04 * k as f64, 0.4 + 0.5 * k as f64))
                .flat_map(|p| [p, p.conj()])
                .collect();
            if degree % 2 == 1 {
                roots.push(Complex::new(-radius, 0.0));
            } else {
                roots[0] = Complex::from_polar(radius, 0.4);
                roots[1] = roots[0].conj();
            }
            let den = from_roots(&roots);
            assert_eq!(
                is_schur_stable(&den),
                radius < 1.0,
                "degree {degree}, {radius}"
            );
        }
    }
}

/// A 3000-coefficient denominator: stability in milliseconds, roots refused by a bound.
#[test]
fn long_denominators_are_tested_without_roots() {
    let mut den = vec![0.0; 3000];
    den[0] = 1.0;
    den[2999] = -0.5;
    let tf = DiscreteTf::new(vec![1.0], den, 1.0).unwrap();
    let start = Instant::now();
    assert!(tf.is_stable().unwrap());
    assert!(start.elapsed().as_secs_f64() < 2.0);
    assert!(matches!(tf.poles(), Err(Error::OrderTooHigh { .. })));
}

/// ZOH of a model with 4001 coefficients is refused at once instead of hanging.
#[test]
fn zoh_of_a_huge_model_is_refused() {
    let mut den = vec![0.0; 4001];
    den[0] = 1.0;
    den[4000] = 1.0;
    let g = ContinuousTf::new(vec![1.0], den).unwrap();
    let start = Instant::now();
    assert!(matches!(g.zoh(1.0), Err(Error::OrderTooHigh { .. })));
    assert!(start.elapsed().as_secs_f64() < 1.0);
}

/// At ts = 1e-300 the poles e^(p·ts) of a stable model round to 1: a typed error, not a
/// model called unstable.
#[test]
fn zoh_at_a_tiny_sample_time_is_an_error() {
    let g = ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0]).unwrap();
    let err = g.zoh(1e-300).unwrap_err();
    match err {
        Error::SampleTimeTooShort {
            sample_time,
            slowest_time_constant,
            ..
        } => {
            assert_eq!(sample_time, 1e-300);
            assert!(slowest_time_constant > 1.0, "{slowest_time_constant}");
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("too short"), "{err}");
    // An unstable model stays an unstable discrete model.
    let unstable = ContinuousTf::new(vec![1.0], vec![1.0, -1.0]).unwrap();
    assert!(!unstable.zoh(0.1).unwrap().is_stable().unwrap());
    // A normal sample time is unaffected.
    assert!(g.zoh(15.0).unwrap().is_stable().unwrap());
}

/// A closed loop's state matrix (a 2 × 2 model with three equal first-order elements
/// under a DMC whose prediction is the model's: cancelled modes repeat its poles, a
/// defective eigenvalue) on which nalgebra's QR iteration does not converge. The poles
/// still come out (faer's iteration), and they are this matrix's: their sum is its trace
/// and their product its determinant (to 1e-12 of the scale), and A − λI is singular at
/// each (its smallest singular value below 1e-6 of ‖A‖: a defective eigenvalue is only
/// that accurate, √ε).
#[test]
fn poles_of_a_matrix_on_which_qr_cycles() {
    let rows: [[f64; 10]; 10] = [
        [
            -2.856485614868256e-2,
            -7.162610459600843e-2,
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            6.810382295977291e-2,
            7.114871082562244e-2,
            6.810382295977291e-2,
            4.648055425937147e-2,
            -9.848969594575256e-2,
            -2.5947922440481743e-3,
        ],
        [
            -6.856485614868256e-2,
            -3.162610459600843e-2,
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            6.810382295977291e-2,
            7.114871082562244e-2,
            6.810382295977291e-2,
            4.648055425937147e-2,
            -9.848969594575256e-2,
            -2.5947922440481743e-3,
        ],
        [
            -7.142995189880004e-2,
            4.9492345669685245e-2,
            -3.142995189880004e-2,
            4.9492345669685245e-2,
            7.094965367668818e-2,
            -4.932638497628675e-2,
            7.094965367668818e-2,
            -3.491015574932018e-2,
            2.5947922440481734e-3,
            1.0249682286887898e-1,
        ],
        [
            2.165220416932376e-2,
            -1.500236728112334e-2,
            2.165220416932376e-2,
            6.939976327188766e-1,
            -2.1506613770746103e-2,
            1.4952060445936919e-2,
            -2.1506613770746103e-2,
            1.058214096151268e-2,
            -7.865463989771026e-4,
            -3.1069349432128943e-2,
        ],
        [
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            1.0810382295977292e-1,
            7.114871082562244e-2,
            6.810382295977291e-2,
            4.648055425937147e-2,
            -9.848969594575256e-2,
            -2.5947922440481743e-3,
        ],
        [
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            -6.856485614868256e-2,
            -7.162610459600843e-2,
            6.810382295977291e-2,
            1.1114871082562244e-1,
            6.810382295977291e-2,
            4.648055425937147e-2,
            -9.848969594575256e-2,
            -2.5947922440481743e-3,
        ],
        [
            -7.142995189880004e-2,
            4.9492345669685245e-2,
            -7.142995189880004e-2,
            4.9492345669685245e-2,
            7.094965367668818e-2,
            -4.932638497628675e-2,
            1.1094965367668819e-1,
            -3.491015574932018e-2,
            2.5947922440481734e-3,
            1.0249682286887898e-1,
        ],
        [
            2.165220416932376e-2,
            -1.500236728112334e-2,
            2.165220416932376e-2,
            -1.500236728112334e-2,
            -2.1506613770746103e-2,
            1.4952060445936919e-2,
            -2.1506613770746103e-2,
            7.195821409615126e-1,
            -7.865463989771026e-4,
            -3.1069349432128943e-2,
        ],
        [
            5.951810429573139e-1,
            6.217543801736843e-1,
            5.951810429573139e-1,
            6.217543801736843e-1,
            -5.911790187480287e-1,
            -6.176103370279725e-1,
            -5.911790187480287e-1,
            -4.0347703350148845e-1,
            8.549452773068799e-1,
            2.2524238229584846e-2,
        ],
        [
            -6.200516657881948e-1,
            4.296210561604622e-1,
            -6.200516657881948e-1,
            4.296210561604622e-1,
            6.158824103879182e-1,
            -4.28180425141378e-1,
            6.158824103879182e-1,
            -3.03039546435071e-1,
            2.252423822958484e-2,
            8.897293651812412e-1,
        ],
    ];
    let a = DMatrix::from_fn(10, 10, |i, j| rows[i][j]);
    let sys = StateSpace::new(
        a.clone(),
        DMatrix::zeros(10, 1),
        DMatrix::zeros(1, 10),
        DMatrix::zeros(1, 1),
        Discrete::new(1.0).unwrap(),
    )
    .unwrap();
    let poles = sys.poles().unwrap();
    assert_eq!(poles.len(), 10);
    let sum: Complex<f64> = poles.iter().sum();
    let product: Complex<f64> = poles.iter().product();
    assert!(
        (sum.re - a.trace()).abs() < 1e-12 && sum.im.abs() < 1e-12,
        "{sum}"
    );
    let det = a.clone().determinant();
    assert!(
        (product.re - det).abs() < 1e-12 && product.im.abs() < 1e-12,
        "{product} vs {det}"
    );
    let size = a.norm();
    for pole in &poles {
        let shifted = DMatrix::from_fn(10, 10, |i, j| {
            Complex::new(a[(i, j)], 0.0)
                - if i == j {
                    *pole
                } else {
                    Complex::new(0.0, 0.0)
                }
        });
        let smallest = shifted.singular_values().min();
        assert!(smallest < 1e-6 * size, "{pole}: σ_min {smallest:e}");
    }
    let radius = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    assert!((sys.spectral_radius().unwrap() - radius).abs() < 1e-15);
}
