//! The DMC, in its 1 × 1 case, against an independent numpy implementation of the SISO
//! DMC (`data/gen_dmc_reference.py`).
#![allow(clippy::print_stderr)]

mod common;

use common::{max_abs_diff, model1, model2, model3};
use nomsens_lti::DiscreteTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    sample_time: f64,
    setpoint: Vec<f64>,
    step_disturbance: Vec<f64>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    #[serde(rename = "P")]
    prediction_horizon: usize,
    #[serde(rename = "M")]
    control_horizon: usize,
    #[serde(rename = "N")]
    model_horizon: usize,
    cv_weight: f64,
    move_suppression: f64,
    convention: String,
    model: String,
    plant: String,
    filter_gain: Option<f64>,
    preview: bool,
    disturbance: bool,
    gain: Vec<f64>,
    step: Vec<f64>,
    input: Vec<f64>,
    output: Vec<f64>,
}

fn load() -> Reference {
    let text = include_str!("data/dmc_reference.json");
    serde_json::from_str(text).expect("the committed reference parses")
}

fn model_named(name: &str) -> DiscreteTf {
    match name {
        "model1" => model1(),
        "model2" => model2(),
        "model3" => model3(),
        // Model 2 with 30 s (two samples) of dead time.
        "model2_delayed" => model2().with_delay(2),
        other => panic!("unknown model {other} in the reference file"),
    }
}

fn config_of(case: &Case) -> DmcConfig {
    DmcConfig {
        prediction_horizon: case.prediction_horizon,
        control_horizon: case.control_horizon,
        model_horizon: ModelHorizon::Fixed(case.model_horizon),
        settling_tolerance: 1e-6,
        cv_weight: case.cv_weight,
        move_suppression: case.move_suppression,
        weight_convention: match case.convention.as_str() {
            "linear" => WeightConvention::Linear,
            "squared" => WeightConvention::Squared,
            other => panic!("unknown convention {other}"),
        },
        estimator: match case.filter_gain {
            None => Estimator::Bias,
            Some(gain) => Estimator::FilteredBias { gain },
        },
        preview: case.preview,
        constraints: None,
    }
}

/// Step coefficients and gain agree with numpy's to rounding (values of order 1–10, so
/// 1e-12 leaves three orders of magnitude for the different ZOH and solve routes).
#[test]
fn step_coefficients_and_gain_match_numpy() {
    let reference = load();
    assert_eq!(reference.sample_time, common::SAMPLE_TIME);
    for case in &reference.cases {
        let dmc = MimoDmc::siso(config_of(case), &model_named(&case.model)).unwrap();
        let step_err = max_abs_diff(dmc.step_coefficients(0, 0), &case.step);
        let gain_err = max_abs_diff(dmc.gain().as_slice(), &case.gain);
        assert!(
            step_err < 1e-12,
            "{}: step coefficients differ by {step_err:e}",
            case.name
        );
        assert!(
            gain_err < 1e-12,
            "{}: gain differs by {gain_err:e}",
            case.name
        );
    }
}

/// Closed-loop u and y over 600 samples of set-point steps agree with numpy's to 1e-10,
/// including the linear-convention DMC on the paper's model 3.04/(63.1 s + 1).
#[test]
fn closed_loop_matches_numpy_to_1e_10() {
    let reference = load();
    for case in &reference.cases {
        let dmc = MimoDmc::siso(config_of(case), &model_named(&case.model)).unwrap();
        let plant = model_named(&case.plant);
        let signals = ExternalSignals {
            setpoint: &reference.setpoint,
            output_disturbance: case.disturbance.then_some(&reference.step_disturbance[..]),
            measurement_noise: None,
        };
        let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
        let u_err = max_abs_diff(&run.input, &case.input);
        let y_err = max_abs_diff(&run.output, &case.output);
        assert!(u_err < 1e-10, "{}: u differs by {u_err:e}", case.name);
        assert!(y_err < 1e-10, "{}: y differs by {y_err:e}", case.name);
        eprintln!("{}: max |Δu| {u_err:.2e}, max |Δy| {y_err:.2e}", case.name);
    }
}
