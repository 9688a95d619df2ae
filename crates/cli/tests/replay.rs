//! The controller replay (`controller_replay` in `report.json`): the configured DMC run on
//! the record explains the recorded input when it made the data, and a record made by
//! another controller or tuning gets a low fit and a warning naming the controller.

mod common;

use common::*;
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention, gaussian_noise,
    simulate_closed_loop,
};

const SAMPLE_TIME: f64 = 15.0;
const N_SAMPLES: usize = 960;
/// The tuning of `examples/m2f/m2f.toml`.
const MOVE_SUPPRESSION: f64 = 15778.794187655858;

fn setpoint() -> Vec<f64> {
    (0..N_SAMPLES)
        .map(|k| [0.0, 1.0, 0.3, -0.5][(k / 120) % 4])
        .collect()
}

/// The example's tuning under `weight_convention`, with `preview`.
fn example_tuning(weight_convention: WeightConvention, preview: bool) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        // The CLI's default (crates/cli/src/config.rs).
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: MOVE_SUPPRESSION,
        weight_convention,
        estimator: Estimator::Bias,
        preview,
        constraints: None,
    }
}

/// r, u, y of the example's mismatched plant 3.04/(960 s² + 33 s + 1) under `config`
/// (on the example's model 3.04/(63.1 s + 1)), with measurement noise.
fn dmc_loop(config: DmcConfig) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(SAMPLE_TIME)
        .unwrap();
    let plant = ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0])
        .unwrap()
        .zoh(SAMPLE_TIME)
        .unwrap();
    let dmc = MimoDmc::siso(config, &model).unwrap();
    let setpoint = setpoint();
    let noise = gaussian_noise(N_SAMPLES, 0.02, 11).unwrap();
    let signals = ExternalSignals {
        setpoint: &setpoint,
        output_disturbance: None,
        measurement_noise: Some(&noise),
    };
    let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
    (run.setpoint, run.input, run.output)
}

/// r, u, y of a discrete PI controller, u(k) = u(k−1) + Kc·(e(k) − e(k−1) + (Ts/Ti)·e(k)),
/// on the first-order-plus-dead-time plant 3.04·e^(−30 s)/(63.1 s + 1) (ZOH: two whole
/// samples of delay after the hold's one), with measurement noise.
fn pi_loop() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (gain, time_constant, delay) = (3.04, 63.1, 2);
    let a = (-SAMPLE_TIME / time_constant).exp();
    let b = gain * (1.0 - a);
    let (kc, ti) = (0.12, 63.1);
    let setpoint = setpoint();
    let noise = gaussian_noise(N_SAMPLES, 0.02, 12).unwrap();
    let (mut u, mut y) = (vec![0.0; N_SAMPLES], vec![0.0; N_SAMPLES]);
    let mut plant_output = 0.0;
    let mut previous_error = 0.0;
    for k in 0..N_SAMPLES {
        if k > 0 {
            let delayed = if k > delay { u[k - 1 - delay] } else { 0.0 };
            plant_output = a * plant_output + b * delayed;
        }
        y[k] = plant_output + noise[k];
        let error = setpoint[k] - y[k];
        let previous_input = if k > 0 { u[k - 1] } else { 0.0 };
        u[k] = previous_input + kc * (error - previous_error + SAMPLE_TIME / ti * error);
        previous_error = error;
    }
    (setpoint, u, y)
}

/// Assesses (r, u, y) against the example's config edited by `edits` and returns the
/// report's `controller_replay` and its warnings.
#[track_caller]
fn assess(
    name: &str,
    signals: (Vec<f64>, Vec<f64>, Vec<f64>),
    edits: &[(&str, &str)],
) -> (serde_json::Value, Vec<String>) {
    let directory = m2f_copy(name);
    let (r, u, y) = signals;
    write_loop_csv(&directory, &r, &u, &y);
    let config = directory.join("m2f.toml");
    edit(&config, "base = \"nominal.csv\"", "");
    for (from, to) in edits {
        edit(&config, from, to);
    }
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let report = report_json(&directory.join("out"));
    let warnings = report["warnings"]
        .as_array()
        .expect("warnings list")
        .iter()
        .map(|w| w.as_str().expect("text").to_string())
        .collect();
    let markdown = std::fs::read_to_string(directory.join("out/report.md")).unwrap();
    assert!(markdown.contains("| controller replay |"), "{markdown}");
    (report["controller_replay"].clone(), warnings)
}

fn fit(replay: &serde_json::Value) -> f64 {
    assert_eq!(replay["samples"], N_SAMPLES);
    replay["fit_percent"][0].as_f64().expect("a fit")
}

fn controller_warnings(warnings: &[String]) -> Vec<&String> {
    warnings
        .iter()
        .filter(|w| w.contains("controller"))
        .collect()
}

#[test]
fn a_pi_loop_is_not_the_configured_dmc() {
    let (replay, warnings) = assess(
        "replay-pi",
        pi_loop(),
        &[("dead_time = 0.0", "dead_time = 30.0")],
    );
    let fit = fit(&replay);
    assert!(fit < 50.0, "fit {fit}");
    let found = controller_warnings(&warnings);
    assert_eq!(found.len(), 1, "{warnings:?}");
    assert!(
        found[0].contains("another controller or tuning"),
        "{}",
        found[0]
    );
    // Below a fit of 50 % the configured S0 is not this loop's: no verdict.
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("nomsens-cli/replay-pi/out");
    let report = report_json(&out);
    assert_eq!(report["verdict"]["effect"], "inconclusive");
    let first = report["cvs"][0]["sentences"][0].as_str().unwrap();
    assert!(
        first.starts_with("Inconclusive: the configured controller"),
        "{first}"
    );
}

/// The record is the configured controller's own (on a mismatched plant, with noise), so
/// the replay reproduces u: the CSV round trip is exact and the replay bit-exact.
#[test]
fn the_loops_own_dmc_explains_its_input() {
    for (name, preview, edits) in [
        ("replay-own", false, vec![]),
        (
            "replay-own-preview",
            true,
            vec![(
                "estimator = \"bias\"",
                "estimator = \"bias\"\npreview = true",
            )],
        ),
    ] {
        let signals = dmc_loop(example_tuning(WeightConvention::Linear, preview));
        let (replay, warnings) = assess(name, signals, &edits);
        let fit = fit(&replay);
        assert!(fit >= 99.0, "{name}: fit {fit}");
        assert!(
            controller_warnings(&warnings).is_empty(),
            "{name}: {warnings:?}"
        );
    }
}

/// Preview matters to the replay (not to S0): a previewing loop assessed as one without
/// preview is not explained.
#[test]
fn a_preview_loop_is_not_the_configured_dmc_without_preview() {
    let signals = dmc_loop(example_tuning(WeightConvention::Linear, true));
    let (replay, warnings) = assess("replay-preview-missing", signals, &[]);
    let fit = fit(&replay);
    assert!(fit < 90.0, "fit {fit}");
    assert_eq!(controller_warnings(&warnings).len(), 1, "{warnings:?}");
}

/// The data were made with the weights read linearly (q = 550, λ = 15779); the config
/// says squared (q = 550², λ = 15779²: a move suppression relative to the CV weight 29
/// times larger), a different law.
#[test]
fn the_wrong_weight_convention_is_not_the_configured_dmc() {
    let signals = dmc_loop(example_tuning(WeightConvention::Linear, false));
    let (replay, warnings) = assess(
        "replay-convention",
        signals,
        &[(
            "weight_convention = \"linear\"",
            "weight_convention = \"squared\"",
        )],
    );
    let fit = fit(&replay);
    assert!(fit < 90.0, "fit {fit}");
    assert_eq!(controller_warnings(&warnings).len(), 1, "{warnings:?}");
}

/// Sources other than `dmc` configure no controller: `controller_replay` is null.
#[test]
fn other_sources_have_no_controller_to_replay() {
    let directory = m2f_copy("replay-identify");
    let run = nomsens_in(&directory, &["assess", "m2f-identify.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let report = report_json(&directory.join("out"));
    assert!(report["controller_replay"].is_null(), "{report}");
}

/// A historian that stores u and y to three decimals (u reaches 0.38, the rms move is
/// 0.017) still lets the loop's own DMC explain its input (97.9 % when written; at two
/// decimals, steps of 0.01 beside moves of 0.017, the fit falls to 79 %: docs/method.md §8).
#[test]
fn the_loops_own_dmc_explains_a_rounded_record() {
    let (r, u, y) = dmc_loop(example_tuning(WeightConvention::Linear, false));
    let round = |values: &[f64]| -> Vec<f64> {
        values
            .iter()
            .map(|v| format!("{v:.3}").parse().unwrap())
            .collect()
    };
    let (replay, warnings) = assess("replay-rounded", (r, round(&u), round(&y)), &[]);
    let fit = fit(&replay);
    assert!(fit > 95.0, "fit {fit}");
    assert!(controller_warnings(&warnings).is_empty(), "{warnings:?}");
}
