//! Bad input gets a typed error naming the problem.

mod common;

use common::white_noise;
use nomsens_ident::{
    ArxOrders, Error, FirOrders, IdData, OeOptions, OeOrders, OrderCriterion, arx, fir, oe,
    oe_from, residual_analysis, select_arx_orders,
};

#[test]
fn lengths_differ() {
    let u = vec![0.0; 10];
    let y = vec![0.0; 9];
    assert_eq!(
        IdData::new(&u, &y, 1.0).unwrap_err(),
        Error::LengthMismatch {
            u_len: 10,
            y_len: 9
        }
    );
}

#[test]
fn non_finite_samples_are_named() {
    let mut u = vec![1.0; 10];
    let y = vec![0.0; 10];
    u[3] = f64::NAN;
    match IdData::new(&u, &y, 1.0).unwrap_err() {
        Error::NonFinite {
            signal,
            sample,
            value,
        } => {
            assert_eq!((signal, sample), ("u", 3));
            assert!(value.is_nan());
        }
        other => panic!("unexpected {other:?}"),
    }
    let u = vec![1.0; 10];
    let mut y = vec![0.0; 10];
    y[7] = f64::INFINITY;
    assert_eq!(
        IdData::new(&u, &y, 1.0).unwrap_err(),
        Error::NonFinite {
            signal: "y",
            sample: 7,
            value: f64::INFINITY
        }
    );
}

#[test]
fn sample_time_must_be_positive() {
    let u = vec![0.0; 4];
    for ts in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            IdData::new(&u, &u, ts).unwrap_err(),
            Error::InvalidSampleTime { .. }
        ));
    }
}

#[test]
fn too_few_samples_for_the_orders() {
    let u = white_noise(1, 12, 1.0);
    let y = white_noise(2, 12, 1.0);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    assert_eq!(
        fir(&data, FirOrders { length: 8, nk: 1 }).unwrap_err(),
        Error::TooFewSamples {
            n_samples: 12,
            n_rows: 4,
            n_parameters: 8
        }
    );
    assert!(matches!(
        oe(
            &data,
            OeOrders {
                nb: 4,
                nf: 4,
                nk: 1
            },
            &OeOptions::default()
        )
        .unwrap_err(),
        Error::TooFewSamples {
            n_parameters: 8,
            ..
        }
    ));
}

#[test]
fn constant_input_does_not_excite() {
    let u = vec![2.5; 100];
    let y = white_noise(3, 100, 1.0);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    assert_eq!(
        arx(
            &data,
            ArxOrders {
                na: 1,
                nb: 1,
                nk: 1
            }
        )
        .unwrap_err(),
        Error::ConstantInput { value: 2.5 }
    );
    assert_eq!(
        oe(
            &data,
            OeOrders {
                nb: 1,
                nf: 1,
                nk: 1
            },
            &OeOptions::default()
        )
        .unwrap_err(),
        Error::ConstantInput { value: 2.5 }
    );
}

/// A sinusoid excites two parameters only: FIR(6) on it has rank 2.
#[test]
fn rank_deficient_regressor_reports_rank() {
    let u: Vec<f64> = (0..400).map(|k| (0.3 * k as f64).sin()).collect();
    let y: Vec<f64> = (0..400).map(|k| (0.3 * k as f64 - 0.4).sin()).collect();
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let err = fir(&data, FirOrders { length: 6, nk: 0 }).unwrap_err();
    match &err {
        Error::RankDeficient {
            rank, n_parameters, ..
        } => {
            assert_eq!((*rank, *n_parameters), (2, 6));
        }
        other => panic!("unexpected {other:?}"),
    }
    let message = err.to_string();
    assert!(
        message.starts_with("regressor rank 2 < 6 parameters: the input does not excite the model")
    );
}

#[test]
fn invalid_orders_and_options() {
    let u = white_noise(4, 100, 1.0);
    let data = IdData::new(&u, &u, 1.0).unwrap();
    assert!(matches!(
        fir(&data, FirOrders { length: 0, nk: 0 }).unwrap_err(),
        Error::InvalidOrders {
            field: "length",
            ..
        }
    ));
    assert!(matches!(
        arx(
            &data,
            ArxOrders {
                na: 1,
                nb: 0,
                nk: 0
            }
        )
        .unwrap_err(),
        Error::InvalidOrders { field: "nb", .. }
    ));
    let options = OeOptions {
        tolerance: 0.0,
        ..OeOptions::default()
    };
    assert!(matches!(
        oe(
            &data,
            OeOrders {
                nb: 1,
                nf: 1,
                nk: 0
            },
            &options
        )
        .unwrap_err(),
        Error::InvalidOption {
            field: "tolerance",
            ..
        }
    ));
    let options = OeOptions {
        max_iterations: 0,
        ..OeOptions::default()
    };
    assert!(matches!(
        oe(
            &data,
            OeOrders {
                nb: 1,
                nf: 1,
                nk: 0
            },
            &options
        )
        .unwrap_err(),
        Error::InvalidOption {
            field: "max_iterations",
            ..
        }
    ));
    assert_eq!(
        select_arx_orders(&data, &[], OrderCriterion::Aic).unwrap_err(),
        Error::NoCandidates
    );
    assert!(matches!(
        residual_analysis(&u, &u[..50], 5, 2.58).unwrap_err(),
        Error::LengthMismatch { .. }
    ));
}

#[test]
fn oe_from_checks_the_initial_model_against_the_orders() {
    let u = white_noise(5, 200, 1.0);
    let data = IdData::new(&u, &u, 1.0).unwrap();
    let orders = OeOrders {
        nb: 2,
        nf: 1,
        nk: 1,
    };
    let options = OeOptions::default();
    let wrong_num = nomsens_lti::DiscreteTf::new(vec![1.0], vec![1.0, -0.5], 1.0)
        .unwrap()
        .with_delay(1);
    assert!(matches!(
        oe_from(&data, orders, &options, &wrong_num).unwrap_err(),
        Error::InvalidOrders {
            field: "initial.num",
            ..
        }
    ));
    let wrong_delay = nomsens_lti::DiscreteTf::new(vec![1.0, 0.5], vec![1.0, -0.5], 1.0).unwrap();
    assert!(matches!(
        oe_from(&data, orders, &options, &wrong_delay).unwrap_err(),
        Error::InvalidOrders {
            field: "initial.delay",
            ..
        }
    ));
    // An unstable initial F is reflected into the unit circle, not refused.
    let unstable = nomsens_lti::DiscreteTf::new(vec![1.0, 0.5], vec![1.0, -2.0], 1.0)
        .unwrap()
        .with_delay(1);
    let fit = oe_from(&data, orders, &options, &unstable).unwrap();
    assert!(fit.model().is_stable().unwrap());
}
