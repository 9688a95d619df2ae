//! Hostile inputs on a multivariable loop (the TCLab 2 × 2 under its offset-free LQ MPC):
//! each gets exit 2 and one bounded line naming the place, or a correct report — never a
//! crash, a hang or a confident answer to the wrong question.

mod common;

use std::path::{Path, PathBuf};

use common::*;

/// A scratch copy of the TCLab example `sp_cons_ml1` (its config and data side by side).
fn tclab_copy(name: &str) -> PathBuf {
    let directory = scratch(name);
    let tclab = examples_dir().join("tclab");
    std::fs::copy(
        tclab.join("runs/sp_cons_ml1.csv"),
        directory.join("data.csv"),
    )
    .expect("data");
    let config = std::fs::read_to_string(tclab.join("sp_cons_ml1.toml"))
        .expect("config")
        .replace("runs/sp_cons_ml1.csv", "data.csv");
    std::fs::write(directory.join("loop.toml"), config).expect("config");
    directory
}

/// Every data row's value of `column` replaced by `value(row, old)`.
fn rewrite_column(directory: &Path, column: &str, value: impl Fn(usize, &[&str]) -> String) {
    let path = directory.join("data.csv");
    let text = std::fs::read_to_string(&path).expect("data");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    let index = header
        .split(',')
        .position(|h| h == column)
        .expect("the column");
    let mut out = format!("{header}\n");
    for (row, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let mut owned: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
        owned[index] = value(row, &fields);
        out.push_str(&owned.join(","));
        out.push('\n');
    }
    std::fs::write(&path, out).expect("data");
}

fn column_of(directory: &Path, column: &str) -> usize {
    let text = std::fs::read_to_string(directory.join("data.csv")).expect("data");
    text.lines()
        .next()
        .expect("header")
        .split(',')
        .position(|h| h == column)
        .expect("the column")
}

fn run(directory: &Path) -> std::process::Output {
    let out = directory.join("out");
    let output = nomsens_guarded(
        directory,
        &["assess", "loop.toml", "--out", out.to_str().expect("utf-8")],
        120,
    );
    assert_contract(&output, Some(&out));
    output
}

/// Config edits and the words their one-line message must hold.
#[test]
fn bad_configs_are_named() {
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            "sample_time = 1.0",
            "sample_time = 1e308",
            "huge_sample_time",
            &["sample_time", "1e308"],
        ),
        (
            "u_offset = [50.0, 50.0]",
            "u_offset = nan",
            "nan_offset",
            &["model.u_offset", "non-finite"],
        ),
        (
            "y_offset = [54.736, 47.904]",
            "y_offset = inf",
            "inf_offset",
            &["model.y_offset", "non-finite"],
        ),
        (
            "y = [\"T1\", \"T2\"]",
            "y = [\"T1\", \"T1\"]",
            "same_cv_twice",
            &["data.y", "\"T1\""],
        ),
        (
            "y = [\"T1\", \"T2\"]",
            "y = [\"T1\", \"Q1\"]",
            "cv_is_mv",
            &["data.y", "\"Q1\"", "data.u"],
        ),
        (
            "u_max = [100.0, 100.0]",
            "u_max = [inf, inf]\nu_min = [inf, inf]",
            "infinite_limits",
            &["u_min"],
        ),
        (
            "c = [[1.0, 0.0], [0.0, 1.0]]",
            "c = [[1.0, 0.0], [0.0, 1.0]]\nd = [[0.5, 0.0], [0.0, 0.5]]",
            "feedthrough",
            &["model.d"],
        ),
        (
            "c = [[1.0, 0.0], [0.0, 1.0]]",
            "c = [[1.0, 0.0], [0.0, 1.0]]\ndead_time = [[2.0, 0.0], [0.0, 0.0]]",
            "dead_time_beside_abc",
            &["model", "dead_time"],
        ),
        (
            "path = \"data.csv\"",
            "path = \"/dev/zero\"",
            "device_as_data",
            &["/dev/zero", "not a file"],
        ),
        (
            "path = \"data.csv\"",
            "path = \".\"",
            "directory_as_data",
            &["a directory", "not a file"],
        ),
    ];
    for (from, to, name, words) in cases {
        let directory = tclab_copy(name);
        // `u_min` appears twice after the edit of the limits: drop the original line.
        edit(&directory.join("loop.toml"), from, to);
        if *name == "infinite_limits" {
            edit(&directory.join("loop.toml"), "u_min = [0.0, 0.0]\n", "");
        }
        let output = run(&directory);
        let message = assert_user_error(&output, words);
        assert!(message.len() < 600, "{name}: {message}");
    }
}

/// A CV whose set-point tracks its measurement is not judged, for that reason, while the
/// other CV is still assessed and the channels into it are not ranked.
#[test]
fn a_control_error_of_zero_leaves_its_cv_unjudged() {
    let directory = tclab_copy("set_point_is_the_output");
    let y = column_of(&directory, "T2");
    rewrite_column(&directory, "T2_sp", |_, fields| fields[y].to_string());
    let output = run(&directory);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let report = report_json(&directory.join("out"));
    let cvs = report["cvs"].as_array().expect("cvs");
    assert_eq!(cvs[1]["name"], "T2");
    assert_eq!(cvs[1]["effect"], "not_defined");
    assert_eq!(cvs[1]["unjudged"], "constant_control_error");
    assert!(cvs[1]["acf_y"].is_null());
    assert_ne!(cvs[0]["effect"], "not_defined");
    assert!(cvs[0]["matched_ivar"].is_object());
    let channels = report["channels"].as_array().expect("channels");
    assert!(!channels.is_empty());
    assert!(channels.iter().all(|c| c["cv"] == "T1"), "{channels:?}");
    assert!(
        report["verdict"]["unjudged"]
            .as_array()
            .expect("unjudged")
            .iter()
            .any(|u| u["cv"] == "T2" && u["reason"] == "constant_control_error")
    );
}

#[test]
fn a_sample_too_large_to_square_is_named() {
    let directory = tclab_copy("huge_sample");
    let y = column_of(&directory, "T1");
    rewrite_column(&directory, "T1", |row, fields| {
        if row == 500 {
            "1.7e308".to_string()
        } else {
            fields[y].to_string()
        }
    });
    let output = run(&directory);
    assert_user_error(&output, &["T1", "1.7e308", "sample 500"]);
}
