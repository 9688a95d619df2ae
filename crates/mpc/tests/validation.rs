//! Configuration and input validation of the DMC in its 1 × 1 spelling (`MimoDmc::siso`):
//! every bad value is a typed error naming its field.

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, paper_config};
use nomsens_lti::DiscreteTf;
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Error, Estimator, ExternalSignals, MimoDmc, ModelHorizon,
    WeightConvention, gaussian_noise, simulate_closed_loop,
};

fn base() -> DmcConfig {
    paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
}

fn check(config: DmcConfig, model: &DiscreteTf, expected: Error) {
    match MimoDmc::siso(config, model) {
        Err(e) => assert_eq!(e, expected, "message: {e}"),
        Ok(_) => panic!("expected {expected:?}, got a controller"),
    }
}

#[test]
fn horizons_are_checked() {
    let model = model1();
    check(
        DmcConfig {
            prediction_horizon: 0,
            ..base()
        },
        &model,
        Error::ZeroHorizon {
            field: "prediction_horizon",
        },
    );
    check(
        DmcConfig {
            control_horizon: 0,
            ..base()
        },
        &model,
        Error::ZeroHorizon {
            field: "control_horizon",
        },
    );
    check(
        DmcConfig {
            model_horizon: ModelHorizon::Fixed(0),
            ..base()
        },
        &model,
        Error::ZeroHorizon {
            field: "model_horizon",
        },
    );
    check(
        DmcConfig {
            control_horizon: 33,
            ..base()
        },
        &model,
        Error::ControlHorizonExceedsPrediction {
            control_horizon: 33,
            prediction_horizon: 32,
        },
    );
}

#[test]
fn weights_are_checked() {
    let model = model1();
    for value in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = MimoDmc::siso(
            DmcConfig {
                cv_weight: value,
                ..base()
            },
            &model,
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidWeight {
                    field: "cv_weight",
                    ..
                }
            ),
            "{e}"
        );
        let e = MimoDmc::siso(
            DmcConfig {
                move_suppression: value,
                ..base()
            },
            &model,
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidWeight {
                    field: "move_suppression",
                    ..
                }
            ),
            "{e}"
        );
        let e = MimoDmc::siso(
            DmcConfig {
                settling_tolerance: value,
                ..base()
            },
            &model,
        )
        .unwrap_err();
        assert!(matches!(e, Error::InvalidSettlingTolerance { .. }), "{e}");
    }
    for gain in [0.0, 1.5, f64::NAN] {
        let config = DmcConfig {
            estimator: Estimator::FilteredBias { gain },
            ..base()
        };
        let e = MimoDmc::siso(config, &model).unwrap_err();
        assert!(
            matches!(e, Error::InvalidChannelEstimatorGain { index: 0, .. }),
            "{e}"
        );
    }
}

#[test]
fn models_are_checked() {
    let unstable = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -1.1], 15.0).unwrap();
    let e = MimoDmc::siso(base(), &unstable).unwrap_err();
    assert!(
        matches!(e, Error::UnstableModel { spectral_radius } if (spectral_radius - 1.1).abs() < 1e-12),
        "{e}"
    );
    // One integrator is a ramp CV (tests/integrating.rs); a double one is named as such,
    // not as a model too slow to settle, and counts both poles.
    let integrator = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -1.0], 15.0).unwrap();
    assert!(MimoDmc::siso(base(), &integrator).unwrap().is_integrating());
    let double = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -2.0, 1.0], 15.0).unwrap();
    let e = MimoDmc::siso(base(), &double).unwrap_err();
    assert_eq!(e, Error::IntegratingModel { n_integrators: 2 });
    assert!(e.to_string().contains("z = 1"), "{e}");
    // The ZOH of 3/(s (10 s + 1)): an integrator with a lag, poles at 1 and e^(−1.5); its
    // ramp's slope is the integrator's gain per sample, 3·15.
    let lagged = nomsens_lti::ContinuousTf::new(vec![3.0], vec![10.0, 1.0, 0.0])
        .unwrap()
        .zoh(15.0)
        .unwrap();
    let dmc = MimoDmc::siso(base(), &lagged).unwrap();
    assert!(
        (dmc.ramp_slope(0, 0) - 45.0).abs() < 1e-6 * 45.0,
        "{}",
        dmc.ramp_slope(0, 0)
    );
    let feedthrough = DiscreteTf::new(vec![1.0, 0.5], vec![1.0, -0.5], 15.0).unwrap();
    check(base(), &feedthrough, Error::ModelNotStrictlyProper);
    let dead = model1().with_delay(40);
    check(
        base(),
        &dead,
        Error::InputWithoutEffect {
            input: 0,
            prediction_horizon: 32,
        },
    );
    // A dead time of 3000 samples (or the saturated maximum) is refused from the
    // coefficients, before any step response of that length is computed.
    for delay in [3000, usize::MAX] {
        let e = MimoDmc::siso(base(), &model1().with_delay(delay)).unwrap_err();
        assert!(
            matches!(
                e,
                Error::InputWithoutEffect {
                    input: 0,
                    prediction_horizon: 32
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("affects no output"), "{e}");
    }
    // Dead time P − 1 still leaves the last prediction for the first move to act on.
    assert!(MimoDmc::siso(base(), &model1().with_delay(31)).is_ok());
    let slow = DiscreteTf::new(vec![0.0, 1e-7], vec![1.0, -(1.0 - 1e-7)], 15.0).unwrap();
    let e = MimoDmc::siso(base(), &slow).unwrap_err();
    assert!(matches!(e, Error::ModelTooSlow { .. }), "{e}");
}

/// Model 1 settles to 1e-6 (relative) after ln(1e-6)/ln(e^(−15/63.1)) ≈ 58.1 samples, so a
/// fixed N = 40 is too short and the error says from where on it settles.
#[test]
fn model_horizon_must_cover_settling() {
    let config = DmcConfig {
        model_horizon: ModelHorizon::Fixed(40),
        settling_tolerance: 1e-6,
        ..base()
    };
    match MimoDmc::siso(config.clone(), &model1()) {
        Err(Error::ModelHorizonTooShort {
            model_horizon: 40,
            required,
            tolerance,
        }) => {
            assert_eq!(required, 59);
            assert_eq!(tolerance, 1e-6);
        }
        other => panic!("expected ModelHorizonTooShort, got {other:?}"),
    }
    let settled = MimoDmc::siso(
        DmcConfig {
            model_horizon: ModelHorizon::Settled,
            ..config.clone()
        },
        &model1(),
    );
    assert_eq!(settled.unwrap().model_horizon(), 59);
    let fixed = MimoDmc::siso(
        DmcConfig {
            model_horizon: ModelHorizon::Fixed(59),
            ..config
        },
        &model1(),
    );
    assert_eq!(fixed.unwrap().model_horizon(), 59);
}

#[test]
fn constraints_are_checked() {
    let good = Constraints {
        input: Bounds::UNBOUNDED,
        rate: Bounds::UNBOUNDED,
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let cases = [
        (
            Constraints {
                input: Bounds::new(1.0, 0.0),
                ..good
            },
            "input",
        ),
        (
            Constraints {
                rate: Bounds::new(f64::NAN, 1.0),
                ..good
            },
            "rate",
        ),
        (
            Constraints {
                output: Bounds::new(f64::INFINITY, f64::INFINITY),
                ..good
            },
            "output",
        ),
    ];
    for (constraints, field) in cases {
        let e = MimoDmc::siso(
            DmcConfig {
                constraints: Some(constraints),
                ..base()
            },
            &model1(),
        )
        .unwrap_err();
        assert!(
            matches!(e, Error::InvalidBounds { field: f, .. } if f == field),
            "{e}"
        );
    }
    let soft = Constraints {
        output: Bounds::new(-1.0, 1.0),
        output_slack_weight: 0.0,
        ..good
    };
    let e = MimoDmc::siso(
        DmcConfig {
            constraints: Some(soft),
            ..base()
        },
        &model1(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidWeight {
                field: "constraints.output_slack_weight",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn signals_are_checked() {
    let dmc = MimoDmc::siso(base(), &model1()).unwrap();
    let model = model1();
    let mut setpoint = vec![1.0; 50];
    let short = vec![0.0; 49];
    let signals = ExternalSignals {
        output_disturbance: Some(&short),
        ..ExternalSignals::setpoint_only(&setpoint)
    };
    assert_eq!(
        simulate_closed_loop(&dmc, &model, &signals).unwrap_err(),
        Error::LengthMismatch {
            field: "output_disturbance",
            expected: 50,
            found: 49
        }
    );
    let mut noise = vec![0.0; 50];
    noise[7] = f64::NAN;
    let signals = ExternalSignals {
        measurement_noise: Some(&noise),
        ..ExternalSignals::setpoint_only(&setpoint)
    };
    assert!(matches!(
        simulate_closed_loop(&dmc, &model, &signals),
        Err(Error::NonFiniteSample {
            field: "measurement_noise",
            sample_idx: 7,
            ..
        })
    ));
    setpoint[3] = f64::INFINITY;
    assert!(matches!(
        simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&setpoint)),
        Err(Error::NonFiniteSample {
            field: "setpoint",
            sample_idx: 3,
            ..
        })
    ));
    let mut state = dmc.new_state().unwrap();
    assert!(matches!(
        dmc.step(&mut state, &[f64::NAN], &[1.0]),
        Err(Error::NonFiniteSample {
            field: "measured_output",
            sample_idx: 0,
            ..
        })
    ));
    assert!(matches!(
        dmc.step(&mut state, &[0.0], &[]),
        Err(Error::LengthMismatch {
            field: "setpoint",
            ..
        })
    ));
    let other_clock = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -0.5], 1.0).unwrap();
    assert!(matches!(
        simulate_closed_loop(
            &dmc,
            &other_clock,
            &ExternalSignals::setpoint_only(&[1.0; 5])
        ),
        Err(Error::SampleTimeMismatch { .. })
    ));
    let feedthrough = DiscreteTf::new(vec![1.0], vec![1.0, -0.5], 15.0).unwrap();
    assert!(matches!(
        simulate_closed_loop(
            &dmc,
            &feedthrough,
            &ExternalSignals::setpoint_only(&[1.0; 5])
        ),
        Err(Error::InvalidPlant { .. })
    ));
    assert!(matches!(
        gaussian_noise(10, -1.0, 0),
        Err(Error::InvalidStandardDeviation { .. })
    ));
}

/// Weights that are valid as given but overflow or underflow under the convention, a fixed
/// model horizon beyond the limit, and a state made by another controller: typed errors.
#[test]
fn extreme_weights_huge_horizons_and_foreign_states_are_errors() {
    use nomsens_mpc::{Error, MAX_MODEL_HORIZON, ModelHorizon};
    let cases = [
        (1e160, 100.0, WeightConvention::Squared),
        (550.0, 1e-170, WeightConvention::Squared),
        (1e308, 100.0, WeightConvention::Linear),
    ];
    for (cv_weight, move_suppression, convention) in cases {
        let config = DmcConfig {
            cv_weight,
            move_suppression,
            ..paper_config(100.0, convention)
        };
        let err = MimoDmc::siso(config, &model1()).unwrap_err();
        assert!(
            matches!(err, Error::WeightsOutOfRange { .. }),
            "{cv_weight} {move_suppression}: {err:?}"
        );
        assert!(err.to_string().contains("cv_weight and move_suppression"));
    }
    for n in [MAX_MODEL_HORIZON + 1, usize::MAX] {
        let config = DmcConfig {
            model_horizon: ModelHorizon::Fixed(n),
            ..paper_config(100.0, WeightConvention::Linear)
        };
        assert_eq!(
            MimoDmc::siso(config, &model1()).unwrap_err(),
            Error::HorizonTooLarge {
                field: "model_horizon",
                value: n,
                limit: MAX_MODEL_HORIZON
            }
        );
    }
    let short = MimoDmc::siso(
        DmcConfig {
            model_horizon: ModelHorizon::Fixed(100),
            ..paper_config(100.0, WeightConvention::Linear)
        },
        &model1(),
    )
    .unwrap();
    let long = MimoDmc::siso(
        DmcConfig {
            model_horizon: ModelHorizon::Fixed(120),
            ..paper_config(100.0, WeightConvention::Linear)
        },
        &model1(),
    )
    .unwrap();
    let mut foreign = short.new_state().unwrap();
    let err = long.step(&mut foreign, &[0.0], &[1.0]).unwrap_err();
    assert!(
        matches!(
            err,
            Error::ForeignState {
                expected: 119,
                found: 99
            }
        ),
        "{err:?}"
    );
}

/// Every configuration value that sizes an allocation is checked against its documented
/// limit before anything is allocated: values far beyond it (which used to abort on
/// allocation) are typed errors naming the field and the limit.
#[test]
fn sizing_values_are_bounded_before_allocation() {
    use nomsens_mpc::{MAX_CONTROL_HORIZON, MAX_MODEL_HORIZON, MAX_PREDICTION_HORIZON};
    let base = paper_config(100.0, WeightConvention::Linear);
    let cases = [
        (
            DmcConfig {
                prediction_horizon: 1_000_000_000,
                ..base.clone()
            },
            "prediction_horizon",
            1_000_000_000,
            MAX_PREDICTION_HORIZON,
        ),
        (
            DmcConfig {
                prediction_horizon: MAX_PREDICTION_HORIZON,
                control_horizon: 100_000,
                ..base.clone()
            },
            "control_horizon",
            100_000,
            MAX_CONTROL_HORIZON,
        ),
        (
            DmcConfig {
                prediction_horizon: usize::MAX,
                control_horizon: usize::MAX,
                ..base.clone()
            },
            "prediction_horizon",
            usize::MAX,
            MAX_PREDICTION_HORIZON,
        ),
    ];
    for (config, field, value, limit) in cases {
        let e = MimoDmc::siso(config, &model1()).unwrap_err();
        assert_eq!(
            e,
            Error::HorizonTooLarge {
                field,
                value,
                limit
            }
        );
        assert!(e.to_string().contains(field) && e.to_string().contains(&limit.to_string()));
    }
    // The limits themselves are accepted, and the nominal loop they make is formed from
    // the low-order realisation (the truncated one has about N states).
    let at_limit = DmcConfig {
        model_horizon: nomsens_mpc::ModelHorizon::Fixed(MAX_MODEL_HORIZON),
        ..base.clone()
    };
    let dmc = MimoDmc::siso(at_limit, &model1()).unwrap();
    assert_eq!(dmc.model_horizon(), MAX_MODEL_HORIZON);
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.spectral_radius() < 1.0);
    assert_eq!(nominal.output_sensitivity().n_states(), 2);
    let wide = DmcConfig {
        prediction_horizon: MAX_PREDICTION_HORIZON,
        control_horizon: MAX_CONTROL_HORIZON,
        ..base
    };
    assert!(MimoDmc::siso(wide, &model1()).is_ok());
}
