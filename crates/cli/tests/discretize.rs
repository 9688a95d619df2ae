//! `nomsens discretize` against the closed form of a first-order lag's ZOH.

mod common;

use common::*;
use serde_json::Value;

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn first_order_lag_with_whole_dead_time_matches_the_closed_form() {
    // K/(τ s + 1)·e^(−θ s) at ts: den = [1, −a], num = [K (1 − a)], a = e^(−ts/τ), delay
    // = 1 (the hold) + θ/ts.
    let run = nomsens(&[
        "discretize",
        "--num",
        "3.04",
        "--den",
        "63.1",
        "1",
        "--dead-time",
        "30",
        "--ts",
        "15",
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json: Value = serde_json::from_str(&stdout(&run)).unwrap();
    let a = (-15.0f64 / 63.1).exp();
    let (num, den) = (numbers(&json["num"]), numbers(&json["den"]));
    // The matrix exponential is accurate to a few ε; 8 ε on coefficients of order one.
    let tolerance = 8.0 * f64::EPSILON;
    assert_eq!(num.len(), 1);
    assert!(
        (num[0] - 3.04 * (1.0 - a)).abs() < tolerance * 3.04,
        "{num:?}"
    );
    assert_eq!(den.len(), 2);
    assert_eq!(den[0], 1.0);
    assert!((den[1] + a).abs() < tolerance, "{den:?}");
    assert_eq!(json["delay"], 3);
    assert_eq!(json["sample_time"], 15.0);
    assert_eq!(json["stable"], true);
    assert!((json["dc_gain"].as_f64().unwrap() - 3.04).abs() < 1e-13);
}

#[test]
fn comma_separated_coefficients_are_accepted() {
    let spaced = nomsens(&[
        "discretize",
        "--num",
        "3.04",
        "--den",
        "960",
        "33",
        "1",
        "--ts",
        "15",
    ]);
    let commas = nomsens(&[
        "discretize",
        "--num",
        "3.04",
        "--den",
        "960,33,1",
        "--ts",
        "15",
    ]);
    assert!(spaced.status.success() && commas.status.success());
    assert_eq!(stdout(&spaced), stdout(&commas));
}

#[test]
fn improper_model_is_an_error() {
    let run = nomsens(&[
        "discretize",
        "--num",
        "1",
        "2",
        "3",
        "--den",
        "1",
        "1",
        "--ts",
        "1",
    ]);
    assert_user_error(&run, &["`num` has degree 2 above den's 1"]);
}

#[test]
fn non_positive_sample_time_is_an_error() {
    let run = nomsens(&["discretize", "--num", "1", "--den", "1", "1", "--ts", "-1"]);
    assert_user_error(&run, &["sample time must be positive and finite, got -1"]);
}

#[test]
fn non_numeric_coefficient_is_a_usage_error() {
    let run = nomsens(&["discretize", "--num", "x", "--den", "1", "1", "--ts", "1"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("invalid value 'x' for '--num"));
}
