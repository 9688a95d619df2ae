//! The unconstrained multivariable DMC on the Wood–Berry column: against an independent
//! numpy reference (`data/gen_mimo_dmc_reference.py`), S0 of its realisation against a
//! closed-loop experiment, offset-free control under mismatch, and typed errors for bad
//! input (the 1 × 1 case against the SISO DMC's records: `tests/siso_records.rs`).

use nalgebra::DMatrix;
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteSs, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    Error, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
    simulate_mimo_closed_loop,
};
use serde::Deserialize;

/// (gain, time constant, dead time) per element, rows = outputs.
type Table = Vec<Vec<(f64, f64, f64)>>;

#[derive(Deserialize)]
struct Reference {
    sample_time: f64,
    prediction_horizon: usize,
    control_horizon: usize,
    model_horizon: usize,
    cv_weights: Vec<f64>,
    move_suppressions: Vec<f64>,
    model: Table,
    setpoint: Vec<Vec<f64>>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    plant: Table,
    u: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
}

fn reference() -> Reference {
    serde_json::from_str(include_str!("data/mimo_dmc_reference.json")).unwrap()
}

fn wood_berry_table() -> Table {
    vec![
        vec![(12.8, 16.7, 1.0), (-18.9, 21.0, 3.0)],
        vec![(6.6, 10.9, 7.0), (-19.4, 14.4, 3.0)],
    ]
}

fn tfm(table: &Table, sample_time: f64) -> DiscreteTfm {
    let rows = table
        .iter()
        .map(|row| {
            row.iter()
                .map(|&(k, tau, dead)| {
                    ContinuousTf::new(vec![k], vec![tau, 1.0])
                        .unwrap()
                        .with_dead_time(dead)
                        .unwrap()
                })
                .collect()
        })
        .collect();
    ContinuousTfm::new(rows).unwrap().zoh(sample_time).unwrap()
}

fn config(
    prediction_horizon: usize,
    control_horizon: usize,
    model_horizon: ModelHorizon,
    move_suppressions: Vec<f64>,
) -> MimoDmcConfig {
    MimoDmcConfig {
        prediction_horizon,
        control_horizon,
        model_horizon,
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 1.0],
        move_suppressions,
        weight_convention: WeightConvention::Linear,
        estimator: MimoEstimator::Bias,
        preview: false,
        constraints: None,
    }
}

fn to_matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

/// max |a − b| / max |b|.
fn relative_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    let scale = b.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    (a - b).iter().fold(0.0f64, |acc, v| acc.max(v.abs())) / scale
}

/// Runs a discrete system from zero state on the input (time along rows).
fn simulate(sys: &DiscreteSs, input: &DMatrix<f64>) -> DMatrix<f64> {
    let mut x = nalgebra::DVector::zeros(sys.n_states());
    let mut out = DMatrix::zeros(input.nrows(), sys.n_outputs());
    for k in 0..input.nrows() {
        let v = input.row(k).transpose();
        let y = sys.c() * &x + sys.d() * &v;
        out.row_mut(k).copy_from(&y.transpose());
        x = sys.a() * &x + sys.b() * &v;
    }
    out
}

#[test]
fn wood_berry_matches_the_numpy_reference() {
    let reference = reference();
    let model = tfm(&reference.model, reference.sample_time);
    let dmc = MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: reference.prediction_horizon,
            control_horizon: reference.control_horizon,
            model_horizon: ModelHorizon::Fixed(reference.model_horizon),
            settling_tolerance: 1e-3,
            cv_weights: reference.cv_weights.clone(),
            move_suppressions: reference.move_suppressions.clone(),
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &model,
    )
    .unwrap();
    let setpoint = to_matrix(&reference.setpoint);
    assert_eq!(reference.cases.len(), 2);
    for case in &reference.cases {
        let plant = tfm(&case.plant, reference.sample_time).to_ss().unwrap();
        let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, None).unwrap();
        let u_error = relative_error(&run.input, &to_matrix(&case.u));
        let y_error = relative_error(&run.output, &to_matrix(&case.y));
        assert!(
            u_error < 1e-10,
            "{}: u relative error {u_error:e}",
            case.name
        );
        assert!(
            y_error < 1e-10,
            "{}: y relative error {y_error:e}",
            case.name
        );
    }
}

#[test]
fn output_sensitivity_matches_a_closed_loop_experiment() {
    let model = tfm(&wood_berry_table(), 1.0);
    let dmc = MimoDmc::new(config(30, 5, ModelHorizon::Settled, vec![0.2, 0.5]), &model).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.spectral_radius() < 1.0);
    let s0 = nominal.output_sensitivity();
    assert_eq!((s0.n_outputs(), s0.n_inputs()), (2, 2));
    let plant = model.to_ss().unwrap();
    let n_samples = 300;
    let setpoint = DMatrix::zeros(n_samples, 2);
    // A disturbance that excites both channels: steps and a pulse at different times.
    let disturbance = DMatrix::from_fn(n_samples, 2, |k, c| match c {
        0 => f64::from(k >= 3) - 0.5 * f64::from(k >= 120),
        _ => 0.7 * f64::from(k >= 40) + f64::from(k == 200),
    });
    let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&disturbance)).unwrap();
    let predicted = simulate(s0, &disturbance);
    let error = relative_error(&predicted, &run.output);
    assert!(error < 1e-10, "S0 against the experiment: {error:e}");
    // T_r from the same realisation against a set-point experiment on the same loop.
    let setpoint = DMatrix::from_fn(n_samples, 2, |k, c| match c {
        0 => f64::from(k >= 5),
        _ => -0.5 * f64::from(k >= 60),
    });
    let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, None).unwrap();
    let predicted = simulate(nominal.setpoint_response(), &setpoint);
    let error = relative_error(&predicted, &run.output);
    assert!(error < 1e-10, "T_r against the experiment: {error:e}");
    // The bias gives integral action: S0(1) = 0.
    let step = simulate(s0, &DMatrix::from_element(n_samples, 2, 1.0));
    assert!(step.row(n_samples - 1).amax() < 1e-6);
}

#[test]
fn no_offset_under_gain_mismatch() {
    let model = tfm(&wood_berry_table(), 1.0);
    let dmc = MimoDmc::new(config(30, 5, ModelHorizon::Settled, vec![0.5, 0.5]), &model).unwrap();
    let mut plant_table = wood_berry_table();
    plant_table[0][0].0 *= 1.3;
    plant_table[1][1].0 *= 0.8;
    let plant = tfm(&plant_table, 1.0).to_ss().unwrap();
    let n_samples = 600;
    let setpoint = DMatrix::from_fn(n_samples, 2, |k, c| match c {
        0 => f64::from(k >= 5),
        _ => -0.5 * f64::from(k >= 60),
    });
    let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, None).unwrap();
    let last = n_samples - 1;
    for c in 0..2 {
        let offset = (run.output[(last, c)] - setpoint[(last, c)]).abs();
        assert!(offset < 1e-8, "output {c}: offset {offset:e}");
    }
}

fn expect_error(config: MimoDmcConfig, model: &DiscreteTfm, check: impl Fn(&Error) -> bool) {
    match MimoDmc::new(config, model) {
        Err(e) => assert!(check(&e), "unexpected error {e:?}"),
        Ok(_) => panic!("accepted a bad configuration"),
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let model = tfm(&wood_berry_table(), 1.0);
    let good = || config(30, 5, ModelHorizon::Settled, vec![0.2, 0.5]);
    expect_error(
        MimoDmcConfig {
            cv_weights: vec![1.0],
            ..good()
        },
        &model,
        |e| {
            matches!(
                e,
                Error::ShapeMismatch {
                    field: "cv_weights",
                    expected: (2, 1),
                    found: (1, 1)
                }
            )
        },
    );
    expect_error(
        MimoDmcConfig {
            move_suppressions: vec![0.2, 0.5, 1.0],
            ..good()
        },
        &model,
        |e| {
            matches!(
                e,
                Error::ShapeMismatch {
                    field: "move_suppressions",
                    ..
                }
            )
        },
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        expect_error(
            MimoDmcConfig {
                cv_weights: vec![1.0, bad],
                ..good()
            },
            &model,
            |e| {
                matches!(
                    e,
                    Error::InvalidChannelWeight {
                        field: "cv_weights",
                        index: 1,
                        ..
                    }
                )
            },
        );
        expect_error(
            MimoDmcConfig {
                move_suppressions: vec![bad, 0.5],
                ..good()
            },
            &model,
            |e| {
                matches!(
                    e,
                    Error::InvalidChannelWeight {
                        field: "move_suppressions",
                        index: 0,
                        ..
                    }
                )
            },
        );
    }
    expect_error(
        config(4, 5, ModelHorizon::Settled, vec![0.2, 0.5]),
        &model,
        |e| {
            matches!(
                e,
                Error::ControlHorizonExceedsPrediction {
                    control_horizon: 5,
                    prediction_horizon: 4
                }
            )
        },
    );
    expect_error(
        config(0, 0, ModelHorizon::Settled, vec![0.2, 0.5]),
        &model,
        |e| matches!(e, Error::ZeroHorizon { .. }),
    );
    expect_error(
        config(30, 5, ModelHorizon::Fixed(20), vec![0.2, 0.5]),
        &model,
        |e| matches!(e, Error::MimoChannel { .. }),
    );
    // A doubly integrating channel: 1/(z − 1)² from input 1 to output 0 (one integrator
    // is a ramp CV, tests/integrating.rs).
    let mut rows: Vec<Vec<DiscreteTf>> = (0..2)
        .map(|i| (0..2).map(|j| model.element(i, j).clone()).collect())
        .collect();
    rows[0][1] = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -2.0, 1.0], 1.0).unwrap();
    let integrating = DiscreteTfm::new(rows.clone()).unwrap();
    expect_error(good(), &integrating, |e| match e {
        Error::MimoChannel {
            output: 0,
            input: 1,
            source,
        } => {
            matches!(**source, Error::IntegratingModel { n_integrators: 2 })
        }
        _ => false,
    });
    // An input whose every channel waits beyond P.
    rows[0][1] = model.element(0, 1).clone().with_delay(40);
    rows[1][1] = model.element(1, 1).clone().with_delay(40);
    let late = DiscreteTfm::new(rows).unwrap();
    expect_error(good(), &late, |e| {
        matches!(
            e,
            Error::InputWithoutEffect {
                input: 1,
                prediction_horizon: 30
            }
        )
    });

    expect_error(
        MimoDmcConfig {
            estimator: MimoEstimator::FilteredBias { gains: vec![0.5] },
            ..good()
        },
        &model,
        |e| {
            matches!(
                e,
                Error::ShapeMismatch {
                    field: "estimator.gains",
                    ..
                }
            )
        },
    );
    for bad in [0.0, -0.1, 1.5, f64::NAN] {
        expect_error(
            MimoDmcConfig {
                estimator: MimoEstimator::FilteredBias {
                    gains: vec![0.5, bad],
                },
                ..good()
            },
            &model,
            |e| matches!(e, Error::InvalidChannelEstimatorGain { index: 1, .. }),
        );
    }

    // Run-time shapes.
    let dmc = MimoDmc::new(good(), &model).unwrap();
    let mut state = dmc.new_state().unwrap();
    assert!(matches!(
        dmc.step(&mut state, &[0.0], &[0.0, 0.0]),
        Err(Error::LengthMismatch {
            field: "measured_output",
            expected: 2,
            found: 1
        })
    ));
    assert!(matches!(
        dmc.step(&mut state, &[0.0, f64::NAN], &[0.0, 0.0]),
        Err(Error::NonFiniteSample {
            field: "measured_output",
            ..
        })
    ));
    let other = MimoDmc::new(
        config(30, 5, ModelHorizon::Fixed(250), vec![0.2, 0.5]),
        &model,
    )
    .unwrap();
    assert!(matches!(
        other.step(&mut state, &[0.0, 0.0], &[0.0, 0.0]),
        Err(Error::ForeignState { .. })
    ));
    // A state without room for the preview is foreign to the same controller with it.
    let previewing = MimoDmc::new(
        MimoDmcConfig {
            preview: true,
            ..dmc.config().clone()
        },
        &model,
    )
    .unwrap();
    let mut plain_state = dmc.new_state().unwrap();
    assert!(matches!(
        previewing.step(&mut plain_state, &[0.0, 0.0], &[0.0, 0.0]),
        Err(Error::ForeignState { .. })
    ));
    // Set-points as a whole number of samples: three values for two CVs are refused.
    let mut state = previewing.new_state().unwrap();
    assert!(matches!(
        previewing.step(&mut state, &[0.0, 0.0], &[0.0, 0.0, 1.0]),
        Err(Error::LengthMismatch {
            field: "setpoint",
            expected: 2,
            found: 3
        })
    ));
    // With preview a non-finite set-point ahead is refused, one beyond P is not read.
    let p = previewing.config().prediction_horizon;
    let mut ahead = vec![0.0; 2 * (p + 2)];
    ahead[2 * p] = f64::NAN;
    assert!(matches!(
        previewing.step(&mut state, &[0.0, 0.0], &ahead),
        Err(Error::NonFiniteSample {
            field: "setpoint",
            ..
        })
    ));
    ahead[2 * p] = 0.0;
    ahead[2 * (p + 1)] = f64::NAN;
    assert!(previewing.step(&mut state, &[0.0, 0.0], &ahead).is_ok());
    let wrong_plant = DiscreteTfm::from(model.element(0, 0).clone())
        .to_ss()
        .unwrap();
    let setpoint = DMatrix::zeros(10, 2);
    assert!(matches!(
        simulate_mimo_closed_loop(&dmc, &wrong_plant, &setpoint, None),
        Err(Error::InvalidMimoPlant { .. })
    ));
    let plant = model.to_ss().unwrap();
    assert!(matches!(
        simulate_mimo_closed_loop(&dmc, &plant, &DMatrix::zeros(10, 3), None),
        Err(Error::ShapeMismatch {
            field: "setpoint",
            ..
        })
    ));
    assert!(matches!(
        simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&DMatrix::zeros(9, 2))),
        Err(Error::ShapeMismatch {
            field: "output_disturbance",
            ..
        })
    ));
}

#[test]
fn squared_convention_squares_the_weights() {
    let model = tfm(&wood_berry_table(), 1.0);
    let linear = MimoDmc::new(
        MimoDmcConfig {
            cv_weights: vec![4.0, 9.0],
            ..config(30, 5, ModelHorizon::Settled, vec![0.25, 0.64])
        },
        &model,
    )
    .unwrap();
    let squared = MimoDmc::new(
        MimoDmcConfig {
            cv_weights: vec![2.0, 3.0],
            weight_convention: WeightConvention::Squared,
            ..config(30, 5, ModelHorizon::Settled, vec![0.5, 0.8])
        },
        &model,
    )
    .unwrap();
    let error = relative_error(squared.gain(), linear.gain());
    assert!(error < 1e-12, "gain: {error:e}");
    assert_eq!(linear.gain().shape(), (2, 60));
    assert_eq!(linear.dynamic_matrix().shape(), (60, 10));
}
