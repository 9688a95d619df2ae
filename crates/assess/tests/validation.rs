//! User input never panics: bad data, wrong lengths, unsuitable systems and settings are
//! typed errors naming the signal, sample, system or setting.

use nalgebra::DMatrix;
use nomsens_assess::{
    Autocorrelation, DiagnosisSettings, Error, Kernel, NominalModel, NominalOutputFilter,
    NominalSensitivity, RecordedLoop, diagnose, squared_residual, variance_index,
};
use nomsens_lti::{Discrete, DiscreteTf, StateSpace};

const TS: f64 = 15.0;

fn model() -> NominalModel {
    NominalModel::from_tf(
        &DiscreteTf::new(vec![0.6], vec![1.0, -0.8], TS)
            .unwrap()
            .with_delay(1),
    )
    .unwrap()
}

fn sensitivity() -> NominalSensitivity {
    NominalSensitivity::from_coefficients(vec![1.0, -1.0], vec![1.0, -0.5], TS).unwrap()
}

#[test]
fn record_lengths_are_checked_and_named() {
    let a = [0.0; 5];
    let b = [0.0; 4];
    let err = RecordedLoop::new(&a, &b, &a, &a).unwrap_err();
    assert_eq!(
        err,
        Error::LengthMismatch {
            signal: "input",
            reference: "set_point",
            expected: 5,
            found: 4
        }
    );
    let err = RecordedLoop::new(&a, &a, &b, &a).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "output",
            ..
        }
    ));
    let err = RecordedLoop::new(&a, &a, &a, &b).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "model_output",
            ..
        }
    ));
    let err = RecordedLoop::with_model(&a, &a, &b, &model()).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "output",
            ..
        }
    ));
}

#[test]
fn non_finite_samples_are_named() {
    let good = [0.0; 6];
    let mut bad = [0.0; 6];
    bad[3] = f64::NAN;
    let err = RecordedLoop::new(&good, &good, &bad, &good).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFinite {
                signal: "output",
                sample: 3,
                ..
            }
        ),
        "{err:?}"
    );
    bad[3] = f64::INFINITY;
    let err = RecordedLoop::new(&bad, &good, &good, &good).unwrap_err();
    assert!(matches!(
        err,
        Error::NonFinite {
            signal: "set_point",
            sample: 3,
            ..
        }
    ));
    let err = RecordedLoop::with_model(&good, &bad, &good, &model()).unwrap_err();
    assert!(matches!(
        err,
        Error::NonFinite {
            signal: "input",
            sample: 3,
            ..
        }
    ));
}

#[test]
fn too_short_record_is_rejected() {
    let one = [1.0];
    let err = RecordedLoop::new(&one, &one, &one, &one).unwrap_err();
    assert!(matches!(
        err,
        Error::TooFewSamples {
            required: 2,
            found: 1,
            ..
        }
    ));
}

#[test]
fn unstable_sensitivity_is_rejected() {
    let err = NominalSensitivity::from_coefficients(vec![1.0], vec![1.0, -1.2], TS).unwrap_err();
    match err {
        Error::Unstable {
            system: "nominal sensitivity",
            spectral_radius,
        } => {
            assert!((spectral_radius - 1.2).abs() < 1e-12)
        }
        other => panic!("unexpected {other:?}"),
    }
    // An integrator is not stable either: S0 must decay.
    let err = NominalSensitivity::from_coefficients(vec![1.0], vec![1.0, -1.0], TS).unwrap_err();
    assert!(matches!(err, Error::Unstable { .. }));
}

#[test]
fn shapes_that_do_not_fit_are_rejected() {
    let domain = Discrete::new(TS).unwrap();
    let two_inputs = StateSpace::new(
        DMatrix::from_element(1, 1, 0.5),
        DMatrix::from_element(1, 2, 1.0),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::zeros(1, 2),
        domain,
    )
    .unwrap();
    // S0 maps output disturbances to outputs: it must be square.
    let err = NominalSensitivity::from_ss(two_inputs.clone()).unwrap_err();
    assert!(matches!(
        err,
        Error::NotSquare {
            system: "nominal sensitivity",
            n_inputs: 2,
            n_outputs: 1,
        }
    ));
    // A two-input model is a valid model, but not of a SISO record.
    let model = NominalModel::from_ss(two_inputs).unwrap();
    assert_eq!((model.n_outputs(), model.n_inputs()), (1, 2));
    let x = [0.0, 1.0, 1.0];
    let err = RecordedLoop::with_model(&x, &x, &x, &model).unwrap_err();
    assert!(matches!(
        err,
        Error::ChannelCount {
            what: "inputs",
            expected: 2,
            found: 1,
            ..
        }
    ));
    // Its SISO simulation is refused with the shape, not run on one input.
    assert!(matches!(
        model.simulate(&x),
        Err(Error::NotSiso {
            system: "nominal model",
            n_inputs: 2,
            n_outputs: 1,
        })
    ));
    // S0 of one channel with a model of one output and two inputs: the filter checks
    // the counts of the channels it is given.
    let s0 = NominalSensitivity::from_coefficients(vec![1.0, -1.0], vec![1.0, -0.5], TS).unwrap();
    let filter = NominalOutputFilter::new(&s0, &model).unwrap();
    let err = filter.nominal_output_channels(&[&x], &[&x]).unwrap_err();
    assert!(matches!(
        err,
        Error::ChannelCount {
            what: "input",
            expected: 2,
            found: 1,
            ..
        }
    ));
}

#[test]
fn sample_time_mismatch_is_rejected() {
    let other =
        NominalSensitivity::from_coefficients(vec![1.0, -1.0], vec![1.0, -0.5], 1.0).unwrap();
    let err = NominalOutputFilter::new(&other, &model()).unwrap_err();
    assert!(matches!(
        err,
        Error::SampleTimeMismatch {
            left_time: 1.0,
            right_time: 15.0,
            ..
        }
    ));
    let controller = DiscreteTf::new(vec![0.1], vec![1.0, -1.0], 1.0).unwrap();
    let err = NominalSensitivity::from_loop_tf(&model(), &controller).unwrap_err();
    assert!(matches!(err, Error::SampleTimeMismatch { .. }));
}

#[test]
fn lti_errors_are_wrapped() {
    let err = NominalSensitivity::from_coefficients(vec![1.0], vec![0.0, 1.0], TS).unwrap_err();
    assert!(
        matches!(err, Error::Lti(nomsens_lti::Error::LeadingZero { .. })),
        "{err:?}"
    );
}

#[test]
fn one_pass_filter_checks_lengths_and_samples() {
    let filter = NominalOutputFilter::new(&sensitivity(), &model()).unwrap();
    let u = vec![0.0; 10];
    let mut out = vec![0.0; 9];
    let err = filter.nominal_output_into(&u, &u, &mut out).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "nominal_output",
            ..
        }
    ));
    let err = filter.nominal_output(&u, &u[..9]).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "output",
            ..
        }
    ));
    // A bad sample far into the record, past the first chunks, is found and named.
    let mut y = vec![0.0; 10_000];
    y[7777] = f64::NAN;
    let u = vec![0.0; 10_000];
    let err = filter.nominal_output(&u, &y).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFinite {
                signal: "output",
                sample: 7777,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn one_pass_filter_reports_overflow_of_finite_data() {
    let filter = NominalOutputFilter::new(&sensitivity(), &model()).unwrap();
    assert_eq!(filter.kernel(), Kernel::Cascade);
    let u = vec![f64::MAX; 100];
    let y = vec![0.0; 100];
    let err = filter.nominal_output(&u, &y).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFinite {
                signal: "nominal_output",
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn blocked_filter_checks_samples_too() {
    // An order-20 sensitivity puts the combined system on the blocked kernel.
    let mut den = vec![1.0];
    for _ in 0..20 {
        den = nomsens_lti::poly::mul(&den, &[1.0, -0.5]);
    }
    let sensitivity = NominalSensitivity::from_coefficients(den.clone(), den, TS).unwrap();
    let filter = NominalOutputFilter::new(&sensitivity, &model()).unwrap();
    assert_ne!(filter.kernel(), Kernel::Cascade);
    let mut u = vec![0.0; 5000];
    let y = vec![0.0; 5000];
    u[4999] = f64::NEG_INFINITY;
    let err = filter.nominal_output(&u, &y).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFinite {
                signal: "input",
                sample: 4999,
                ..
            }
        ),
        "{err:?}"
    );
    u[4999] = 0.0;
    u[12] = f64::NAN;
    let err = filter.nominal_output(&u, &y).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFinite {
                signal: "input",
                sample: 12,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn index_inputs_are_checked() {
    let r = vec![0.0; 50];
    let y: Vec<f64> = (0..50).map(|k| (k as f64 * 0.3).sin()).collect();
    // Regulation data: Ivar is not defined.
    let err = variance_index(&r, &y, &y).unwrap_err();
    assert!(
        matches!(err, Error::ConstantSetPoint { value: 0.0 }),
        "{err:?}"
    );
    let steps: Vec<f64> = (0..50).map(|k| (k / 10) as f64).collect();
    let err = variance_index(&steps, &y, &steps).unwrap_err();
    assert!(matches!(
        err,
        Error::ZeroVariance {
            signal: "y0 - r",
            quantity: "Ivar",
            ..
        }
    ));
    let err = variance_index(&r, &y[..49], &y).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "output",
            ..
        }
    ));
    let err = Autocorrelation::new(&y, 50).unwrap_err();
    assert!(matches!(
        err,
        Error::TooFewSamples {
            required: 51,
            found: 50,
            ..
        }
    ));
    let err = Autocorrelation::new(&r, 5).unwrap_err();
    assert!(matches!(err, Error::ZeroVariance { .. }));
    let err = squared_residual(&y, &y[..10]).unwrap_err();
    assert!(matches!(
        err,
        Error::LengthMismatch {
            signal: "base_output",
            ..
        }
    ));
    let mut bad = y.clone();
    bad[5] = f64::NAN;
    let err = squared_residual(&y, &bad).unwrap_err();
    assert!(matches!(
        err,
        Error::NonFinite {
            signal: "base_output",
            sample: 5,
            ..
        }
    ));
}

#[test]
fn diagnosis_settings_are_checked() {
    let r = vec![0.0; 100];
    let y: Vec<f64> = (0..100).map(|k| (k as f64 * 0.3).sin()).collect();
    for (settings, name) in [
        (
            DiagnosisSettings {
                ivar_lower: 1.2,
                ..DiagnosisSettings::default()
            },
            "ivar_lower",
        ),
        (
            DiagnosisSettings {
                ivar_lower: f64::NAN,
                ..DiagnosisSettings::default()
            },
            "ivar_lower",
        ),
        (
            DiagnosisSettings {
                ivar_upper: 0.9,
                ..DiagnosisSettings::default()
            },
            "ivar_upper",
        ),
        (
            DiagnosisSettings {
                max_lag: 0,
                ..DiagnosisSettings::default()
            },
            "max_lag",
        ),
        (
            DiagnosisSettings {
                oscillation_depth: 1.0,
                ..DiagnosisSettings::default()
            },
            "oscillation_depth",
        ),
    ] {
        let err = diagnose(&r, &y, &y, None, &settings).unwrap_err();
        assert!(
            matches!(err, Error::InvalidSetting { setting, .. } if setting == name),
            "{err:?}"
        );
    }
    let long_lag = DiagnosisSettings {
        max_lag: 100,
        ..DiagnosisSettings::default()
    };
    assert!(matches!(
        diagnose(&r, &y, &y, None, &long_lag),
        Err(Error::TooFewSamples { .. })
    ));
}

/// Absurd orders fail the sample check instead of overflowing it, and an unstable model
/// that overflows on finite data is an error from every kernel of the one-pass filter.
#[test]
fn absurd_orders_and_overflowing_models_are_errors() {
    use nomsens_assess::{
        BadweSettings, Error, NominalModel, NominalOutputFilter, NominalSensitivity, RecordedLoop,
        badwe_nominal_output, complementary_from_set_point_experiment,
    };
    use nomsens_ident::{ArxOrders, OeOrders};
    use nomsens_lti::DiscreteTf;
    let r: Vec<f64> = (0..200)
        .map(|k| if (k / 20) % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let y: Vec<f64> = r.iter().map(|v| 0.5 * v).collect();
    let orders = ArxOrders {
        na: usize::MAX / 2,
        nb: 1,
        nk: 1,
    };
    assert!(matches!(
        complementary_from_set_point_experiment(&r, &y, 1.0, orders),
        Err(Error::TooFewSamples { .. })
    ));
    let data = RecordedLoop::new(&r, &r, &y, &y).unwrap();
    let settings = BadweSettings {
        sensitivity_orders: OeOrders {
            nb: usize::MAX / 2,
            nf: 3,
            nk: 0,
        },
        ..BadweSettings::default()
    };
    assert!(matches!(
        badwe_nominal_output(&data, 1.0, &settings),
        Err(Error::TooFewSamples { .. })
    ));
    // An unstable G0 (pole 1.5) padded to several orders, so each kernel runs.
    let s0 = NominalSensitivity::from_tf(
        &DiscreteTf::new(vec![1.0, -0.8], vec![1.0, -0.5], 1.0).unwrap(),
    )
    .unwrap();
    let u = vec![1.0; 3000];
    for extra in [0usize, 8, 30] {
        let mut den = vec![1.0, -1.5];
        den.extend(std::iter::repeat_n(0.0, extra));
        let g0 =
            NominalModel::from_tf(&DiscreteTf::new(vec![0.0, 1.0], den, 1.0).unwrap()).unwrap();
        let filter = NominalOutputFilter::new(&s0, &g0).unwrap();
        let result = filter.nominal_output(&u, &u);
        assert!(
            matches!(
                result,
                Err(Error::NonFinite {
                    signal: "nominal_output",
                    ..
                })
            ),
            "{extra} extra states: {:?}",
            result.map(|v| v.iter().filter(|x| !x.is_finite()).count())
        );
    }
}
