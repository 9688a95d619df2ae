//! `source = "dmc"` computes the S0 of two-degree-of-freedom DMC variants (filtered bias,
//! set-point preview), for which 1 − T0 would be wrong (docs/method.md §2): y0 must equal
//! the nominal loop's response, simulated here with nomsens-mpc, within the distance the
//! nominal loop states for its reduced S0.

mod common;

use std::fmt::Write as _;

use common::*;
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

#[track_caller]
fn check(name: &str, estimator: Estimator, preview: bool, toml_lines: &str) {
    let ts = 15.0;
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(ts)
        .unwrap();
    let plant = ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0])
        .unwrap()
        .zoh(ts)
        .unwrap();
    let config = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 5000.0,
        weight_convention: WeightConvention::Linear,
        estimator,
        preview,
        constraints: None,
    };
    let dmc = MimoDmc::siso(config.clone(), &model).unwrap();
    let setpoint: Vec<f64> = (0..480)
        .map(|k| [0.0, 1.0, 0.3, -0.5][(k / 120) % 4])
        .collect();
    let signals = ExternalSignals::setpoint_only(&setpoint);
    let measured = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
    let nominal = simulate_closed_loop(&dmc, &model, &signals).unwrap();

    let directory = m2f_copy(name);
    let mut csv = String::from("r,u,y\n");
    for k in 0..setpoint.len() {
        let _ = writeln!(
            csv,
            "{},{},{}",
            setpoint[k], measured.input[k], measured.output[k]
        );
    }
    std::fs::write(directory.join("data.csv"), csv).unwrap();
    let config_path = directory.join("m2f.toml");
    edit(&config_path, "estimator = \"bias\"", toml_lines);
    edit(&config_path, "base = \"nominal.csv\"", "");
    edit(
        &config_path,
        "move_suppression = 15778.794187655858",
        "move_suppression = 5000.0",
    );
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let table = read_csv(&directory.join("out/y0.csv"));
    // The identity holds to rounding (1e3 ε on outputs of order one) plus what the reduced
    // S0 is stated to move y0 by.
    let residual = measured
        .output
        .iter()
        .zip(&measured.model_output)
        .fold(0.0f64, |m, (y, yh)| m.max((y - yh).abs()));
    let tolerance = 1e3 * f64::EPSILON + dmc_s0_bound(&config, &model, residual);
    for (k, (y0, y)) in column(&table, "y0").iter().zip(&nominal.output).enumerate() {
        assert!((y0 - y).abs() < tolerance, "sample {k}: {y0} vs {y}");
    }
}

#[test]
fn filtered_bias_dmc_gives_the_nominal_output() {
    check(
        "dmc-filtered-bias",
        Estimator::FilteredBias { gain: 0.5 },
        false,
        "estimator = \"filtered_bias\"\nbias_gain = 0.5",
    );
}

#[test]
fn kalman_gain_from_the_noise_ratio_gives_the_nominal_output() {
    check(
        "dmc-kalman",
        Estimator::FilteredBias {
            gain: nomsens_mpc::kalman_bias_gain(1.0),
        },
        false,
        "estimator = \"filtered_bias\"\ndisturbance_to_noise_ratio = 1.0",
    );
}

#[test]
fn preview_dmc_gives_the_nominal_output() {
    check(
        "dmc-preview",
        Estimator::Bias,
        true,
        "estimator = \"bias\"\npreview = true",
    );
}
