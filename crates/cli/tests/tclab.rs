//! The shipped TCLab runs (a real 2 × 2 loop under an offset-free LQ MPC), assessed end to
//! end by the binary and checked against `tests/data/gen_tclab_reference.py`, which
//! rebuilds the controller independently and computes eq. 4 by simulating the nominal
//! loop under the residual as output disturbance (S0 never formed).

mod common;

use common::*;
use serde::Deserialize;
use serde_json::Value;

#[derive(Deserialize)]
struct Reference {
    y0: Vec<Vec<f64>>,
    ivar: Vec<f64>,
}

fn reference(run: &str) -> Reference {
    let text = include_str!("data/tclab_reference.json");
    let mut all: std::collections::BTreeMap<String, Reference> =
        serde_json::from_str(text).expect("reference JSON");
    all.remove(run).expect("run in the reference")
}

fn assess(run: &str, out: &std::path::Path) -> std::process::Output {
    let config = examples_dir().join("tclab").join(format!("{run}.toml"));
    nomsens(&[
        "assess",
        config.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ])
}

fn report(out: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

#[test]
fn set_point_runs_match_the_independent_reference() {
    for (run, saturated) in [("sp_aug_pca", 0.015), ("sp_cons_ml1", 0.05)] {
        let out = scratch(&format!("tclab-{run}"));
        let output = assess(run, &out);
        assert!(output.status.success(), "{run}: {}", stderr(&output));
        let expected = reference(run);
        let table = read_csv(&out.join("y0.csv"));
        let scale = ["T1", "T2"]
            .iter()
            .flat_map(|c| column(&table, c))
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, cv) in ["T1", "T2"].iter().enumerate() {
            let y0 = column(&table, &format!("y0_{cv}"));
            assert_eq!(y0.len(), expected.y0[i].len());
            let worst = y0
                .iter()
                .zip(&expected.y0[i])
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            // 1e-6 of the scale (the bound); the reduction of S0 by minreal at
            // 1e-10 relative ℓ1 and rounding over 5100 samples stay far below it.
            assert!(worst < 1e-6 * scale, "{run} {cv}: worst |Δy0| = {worst:e}");
        }
        let json = report(&out);
        for i in 0..2 {
            let ivar = json["cvs"][i]["ivar"].as_f64().expect("Ivar defined");
            let rel = (ivar - expected.ivar[i]).abs() / expected.ivar[i];
            assert!(
                rel < 1e-6,
                "{run} CV {i}: Ivar {ivar} vs {}",
                expected.ivar[i]
            );
        }
        // The heaters' saturation, as the data's README states it.
        let fraction = json["data_quality"]["saturated_fraction"].as_f64().unwrap();
        assert!((fraction - saturated).abs() < 0.006, "{run}: {fraction}");
        assert_eq!(json["channels"].as_array().unwrap().len(), 4);
        assert!(
            json["cvs"]
                .as_array()
                .unwrap()
                .iter()
                .all(|cv| cv["innovations"]["estimator"] == "kalman_predictor")
        );
        let y0_columns: Vec<&String> = table.0.iter().filter(|h| h.starts_with("y")).collect();
        assert!(y0_columns.len() >= 4, "{:?}", table.0);
        for file in ["report.md", "report.html"] {
            assert!(out.join(file).is_file());
        }
    }
}

#[test]
fn the_unstable_nominal_loop_is_refused() {
    let out = scratch("tclab-sp_unreg_ml");
    let output = assess("sp_unreg_ml", &out);
    assert_user_error(&output, &["unstable", "1.002"]);
    assert!(
        !out.join("report.json").exists(),
        "no report for an unstable loop"
    );
}

#[test]
fn disturbance_runs_have_no_ivar_and_say_why() {
    for run in ["dist_aug_arx", "dist_cons_ml2"] {
        let out = scratch(&format!("tclab-{run}"));
        let output = assess(run, &out);
        assert!(output.status.success(), "{run}: {}", stderr(&output));
        let json = report(&out);
        assert_eq!(json["verdict"]["effect"], "not_defined", "{run}");
        for cv in json["cvs"].as_array().unwrap() {
            assert_eq!(cv["ivar"], serde_json::Value::Null, "{run}");
            let text = cv["sentences"].to_string();
            assert!(
                text.contains("never moves") && text.contains("not identifiable"),
                "{text}"
            );
            assert_eq!(cv["effect"], "not_defined");
            assert_eq!(cv["unjudged"], "regulation_data");
            // What the record measures there: the prediction error's level and the
            // regulation check of the estimator's disturbance model.
            let innovations = &cv["innovations"];
            let p = innovations["p_value"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&p));
            assert!(innovations["statistic"].as_f64().unwrap() > 0.0);
            assert!(innovations["rms"].as_f64().unwrap() > 0.0);
        }
    }
}
