//! The shipped M2F example, assessed end to end by the binary: the outputs exist, say what
//! they must, and agree with quantities computed here independently.

mod common;

use common::*;
use serde_json::Value;

fn report(directory: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(directory.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn dmc_example_nominal_output_is_the_nominal_loop_response() {
    let out = scratch("example-dmc");
    let run = nomsens(&[
        "assess",
        examples_dir().join("m2f/m2f.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    assert!(stdout(&run).contains("Ivar = "));
    for file in ["report.json", "y0.csv", "report.md", "report.html"] {
        assert!(out.join(file).is_file(), "{file} written");
    }

    let y0_table = read_csv(&out.join("y0.csv"));
    assert_eq!(y0_table.0, ["t", "r", "u", "y", "yhat", "y0"]);
    let nominal_table = read_csv(&examples_dir().join("m2f/nominal.csv"));
    let (r, y, y0) = (
        column(&y0_table, "r"),
        column(&y0_table, "y"),
        column(&y0_table, "y0"),
    );
    let y_nominal = column(&nominal_table, "y");
    // The bias-corrected DMC is a linear loop, so y0 = y − S0·(y − ŷ) equals the nominal
    // loop's response to the same r as an identity (docs/method.md §2). The tolerance is
    // rounding (1e3 ε on outputs of order one) plus what the reduced (order-two) S0 is
    // stated to move y0 by.
    let residual = y
        .iter()
        .zip(column(&y0_table, "yhat"))
        .fold(0.0f64, |m, (y, yh)| m.max((y - yh).abs()));
    let config = nomsens_mpc::DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: nomsens_mpc::ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 15778.794187655858,
        weight_convention: nomsens_mpc::WeightConvention::Linear,
        estimator: nomsens_mpc::Estimator::Bias,
        preview: false,
        constraints: None,
    };
    let model = nomsens_lti::ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap();
    let bound = 1e3 * f64::EPSILON + dmc_s0_bound(&config, &model, residual);
    let worst = y0
        .iter()
        .zip(y_nominal)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < bound, "max |y0 − y_nominal| = {worst}");
    let json = report(&out);
    assert_eq!(
        json["nominal"]["s0"]["den"].as_array().unwrap().len(),
        3,
        "S0 of order two"
    );

    // Ivar (eq. 14) recomputed here from the files, population variances: y0 and the
    // nominal output differ by at most `bound` per sample, so the variances of y0 − r and
    // y_nominal − r by at most 2·σ·bound + bound².
    let error = |a: &[f64]| -> Vec<f64> { a.iter().zip(r).map(|(a, r)| a - r).collect() };
    let nominal_variance = population_variance(&error(y_nominal));
    let ivar_here = population_variance(&error(y)) / nominal_variance;
    let ivar = json["cvs"][0]["ivar"].as_f64().unwrap();
    let relative = (2.0 * nominal_variance.sqrt() * bound + bound * bound) / nominal_variance;
    assert!(
        (ivar - ivar_here).abs() <= 1e-12 * ivar_here + 1.01 * relative * ivar_here,
        "{ivar} vs {ivar_here}"
    );
    let ratio = json["cvs"][0]["var_control_error"].as_f64().unwrap()
        / json["cvs"][0]["var_nominal_control_error"]
            .as_f64()
            .unwrap();
    assert!((ratio - ivar).abs() < 1e-12 * ivar, "{ratio} vs {ivar}");
    // The mismatch on M2F degrades control and makes the loop oscillate.
    assert!(ivar > 1.05);
    assert_eq!(json["verdict"]["effect"], "degrades");
    assert_eq!(json["n_samples"], 1220);
    assert_eq!(json["cvs"][0]["acf_y"].as_array().unwrap().len(), 41);
    assert_eq!(json["cvs"][0]["acf_y0"].as_array().unwrap().len(), 41);
    assert!(json["cvs"][0]["acf_y"][0].as_f64().unwrap() == 1.0);
    // The base case is the nominal loop itself, so SQR is at most n·bound².
    let n = y0.len() as f64;
    assert!(json["cvs"][0]["sqr"]["sum"].as_f64().unwrap() <= n * bound * bound + 1e-20);
}

/// The calibrated M2F Ivar that `cargo xtask reproduce-paper` computes and checks, from
/// nomsens-scenarios' golden file.
fn reproduction_ivar() -> f64 {
    let golden =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/golden/summary.json");
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(golden).unwrap()).unwrap();
    let grid = summary["grids"]
        .as_array()
        .unwrap()
        .iter()
        .find(|grid| grid["convention"] == "calibrated")
        .expect("a calibrated grid");
    let m2f = grid["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .find(|entry| entry[0] == "M2F")
        .expect("scenario M2F");
    m2f[1]["ivar"].as_f64().unwrap()
}

#[test]
fn example_ivar_is_the_reproductions() {
    let out = scratch("example-reproduction");
    let run = nomsens(&[
        "assess",
        examples_dir().join("m2f/m2f.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let ivar = report(&out)["cvs"][0]["ivar"].as_f64().unwrap();
    let expected = reproduction_ivar();
    // Same loop, same S0, same formula; the data round-trip through CSV exactly (shortest
    // round-trip numbers), so only summation order can differ: 1e-12 relative.
    assert!(
        (ivar - expected).abs() < 1e-12 * expected,
        "report {ivar} vs reproduce-paper {expected}; regenerate examples/m2f if the calibration changed"
    );
}

#[test]
fn reported_s0_coefficients_reproduce_y0() {
    let out = scratch("example-s0");
    let run = nomsens(&[
        "assess",
        examples_dir().join("m2f/m2f.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json = report(&out);
    let coefficients = |key: &str| -> Vec<f64> {
        json["nominal"]["s0"][key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let s0 = nomsens_lti::DiscreteTf::new(coefficients("num"), coefficients("den"), 15.0)
        .unwrap()
        .with_delay(json["nominal"]["s0"]["delay"].as_u64().unwrap() as usize);
    let table = read_csv(&out.join("y0.csv"));
    let (y, yhat, y0) = (
        column(&table, "y"),
        column(&table, "yhat"),
        column(&table, "y0"),
    );
    let residual: Vec<f64> = y.iter().zip(yhat).map(|(a, b)| a - b).collect();
    let filtered = s0.filter(&residual);
    // The report's S0 is the filter that made y0, up to the dropped negligible coefficients
    // (below 1e-12 relative) and rounding.
    for k in 0..y.len() {
        let again = y[k] - filtered[k];
        assert!(
            (again - y0[k]).abs() < 1e-10,
            "sample {k}: {again} vs {}",
            y0[k]
        );
    }
}

#[test]
fn identified_s0_gives_the_same_ivar_as_the_exact_one() {
    let out = scratch("example-identify");
    let run = nomsens(&[
        "assess",
        examples_dir()
            .join("m2f/m2f-identify.toml")
            .to_str()
            .unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json = report(&out);
    assert!(
        json["nominal"]["description"]
            .as_str()
            .unwrap()
            .starts_with("identify: ARX")
    );
    let exact_out = scratch("example-identify-exact");
    let exact = nomsens(&[
        "assess",
        examples_dir().join("m2f/m2f.toml").to_str().unwrap(),
        "--out",
        exact_out.to_str().unwrap(),
    ]);
    assert!(exact.status.success());
    let exact_ivar = report(&exact_out)["cvs"][0]["ivar"].as_f64().unwrap();
    let identified_ivar = json["cvs"][0]["ivar"].as_f64().unwrap();
    // The nominal simulation is noise-free, so the ARX fit of T0 is near exact; 1e-6
    // relative allows for the least-squares rounding of the identified coefficients.
    assert!(
        (identified_ivar - exact_ivar).abs() < 1e-6 * exact_ivar,
        "{identified_ivar} vs {exact_ivar}"
    );
}

#[test]
fn html_report_is_self_contained() {
    let out = scratch("example-html");
    let run = nomsens(&[
        "assess",
        examples_dir().join("m2f/m2f.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    // Three inline plots: signals, model fit, ACF.
    assert_eq!(html.matches("<svg").count(), 3);
    // Nothing is fetched: no scripts, stylesheets, images or fonts from anywhere. The only
    // URL is the SVG namespace, which browsers do not fetch.
    for forbidden in ["<script", "<link", "<img", "src=", "url(", "@import"] {
        assert!(
            !html.contains(forbidden),
            "report.html contains {forbidden}"
        );
    }
    let urls = html.matches("http").count();
    let namespaces = html.matches("http://www.w3.org/2000/svg").count();
    assert_eq!(urls, namespaces, "only SVG namespace URLs");
    assert!(html.contains("Ivar = 1."));
    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(markdown.contains("| Ivar (eq. 14) |"));
}

#[test]
fn batch_example_assesses_both_loops() {
    let out = scratch("example-batch");
    let run = nomsens(&[
        "assess-batch",
        examples_dir().join("batch.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(lines[0], "loop,status,n_samples,ivar,effect,error");
    assert!(lines[1].starts_with("m2f-dmc,ok,1220,1.12"), "{}", lines[1]);
    assert!(
        lines[2].starts_with("m2f-identify,ok,1220,1.12"),
        "{}",
        lines[2]
    );
    assert!(out.join("m2f-dmc/report.html").is_file());
    assert!(out.join("m2f-identify/report.json").is_file());
    let table = stdout(&run);
    assert!(table.contains("m2f-dmc") && table.contains("degrades"));
}
