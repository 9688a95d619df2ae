//! `nomsens init`: a template config guessed from a historian export, which assesses once
//! its model placeholders are filled; it never overwrites a file without `--force`.

mod common;

use common::*;

/// A scratch copy of the historian example's data.
fn historian_copy(name: &str) -> std::path::PathBuf {
    let directory = scratch(name);
    std::fs::copy(
        examples_dir().join("historian/fic101.csv"),
        directory.join("fic101.csv"),
    )
    .expect("copy of the example data");
    directory
}

/// The placeholders of the template filled with the M2F model and calibrated tuning.
fn fill_in(config: &std::path::Path) {
    for (from, to) in [
        ("# num = [3.04]", "num = [3.04]"),
        ("# den = [63.1, 1.0]", "den = [63.1, 1.0]"),
        ("# source = \"dmc\"", "source = \"dmc\""),
        ("# [nominal.dmc]", "[nominal.dmc]"),
        ("# prediction_horizon = 32", "prediction_horizon = 32"),
        ("# control_horizon = 8", "control_horizon = 8"),
        ("# cv_weight = 1.0", "cv_weight = 550.0"),
        (
            "# move_suppression = 10.0",
            "move_suppression = 15778.794187655858",
        ),
        ("# weight_convention", "weight_convention"),
    ] {
        edit(config, from, to);
    }
}

#[test]
fn the_template_guesses_the_historian_export() {
    let directory = historian_copy("init_guess");
    let output = nomsens_in(&directory, &["init", "fic101.csv"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let template = stdout(&output);
    for line in [
        "sample_time = 15.0",
        "path = \"fic101.csv\"",
        "r = \"FIC101.SP\"",
        "u = \"FIC101.OP\"",
        "y = \"FIC101.PV\"",
        "time = \"Timestamp\"",
        "delimiter = \";\"",
        "decimal = \",\"",
        "skip_rows = 1",
        "mode = \"FIC101.MODE\"",
        "auto = [\"AUTO\"]",
        "docs/config.md",
    ] {
        assert!(template.contains(line), "lacks {line:?}:\n{template}");
    }
}

#[test]
fn the_filled_template_assesses() {
    let directory = historian_copy("init_assess");
    let output = nomsens_in(&directory, &["init", "fic101.csv", "-o", "loop.toml"]);
    assert!(output.status.success(), "{}", stderr(&output));
    // Unfilled, the config check names the first placeholder.
    let unfilled = nomsens_in(&directory, &["assess", "loop.toml", "--out", "out"]);
    assert_user_error(&unfilled, &["missing key `num` in [model]"]);
    fill_in(&directory.join("loop.toml"));
    let output = nomsens_in(&directory, &["assess", "loop.toml", "--out", "out"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(directory.join("out/report.json")).unwrap())
            .unwrap();
    // The manual period is removed: two automatic segments.
    assert_eq!(report["data_quality"]["segments"], 2);
    assert_eq!(report["data_quality"]["samples_used"], 1700);
    assert_eq!(report["time_range"]["first"], "2026-11-01T00:00:00");
    assert_eq!(report["time_range"]["last"], "2026-11-01T08:19:45");
    assert!(
        report["cvs"][0]["ivar"]
            .as_f64()
            .is_some_and(f64::is_finite)
    );
}

#[test]
fn an_existing_file_is_kept_without_force() {
    let directory = historian_copy("init_force");
    std::fs::write(directory.join("loop.toml"), "# mine\n").unwrap();
    let output = nomsens_in(&directory, &["init", "fic101.csv", "-o", "loop.toml"]);
    assert_user_error(&output, &["refusing to overwrite loop.toml", "--force"]);
    assert_eq!(
        std::fs::read_to_string(directory.join("loop.toml")).unwrap(),
        "# mine\n"
    );
    let output = nomsens_in(
        &directory,
        &["init", "fic101.csv", "-o", "loop.toml", "--force"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        std::fs::read_to_string(directory.join("loop.toml"))
            .unwrap()
            .contains("FIC101.PV")
    );
}

#[test]
fn a_missing_file_is_a_user_error() {
    let directory = scratch("init_missing");
    let output = nomsens_in(&directory, &["init", "nothing.csv"]);
    assert_user_error(&output, &["cannot read nothing.csv"]);
}

#[test]
fn help_points_at_init_and_the_config_reference() {
    for args in [&["--help"][..], &["assess", "--help"]] {
        let text = stdout(&nomsens(args));
        assert!(text.contains("nomsens init"), "{args:?}: {text}");
        assert!(text.contains("docs/config.md"), "{args:?}: {text}");
    }
}

/// Tags in other vendors' spellings: DeltaV's attribute suffix (`LIC_300/SP.CV`, where CV
/// is the attribute, not the controlled variable) and spelled-out names; no column gets
/// two roles.
#[test]
fn other_tag_spellings_get_their_roles() {
    for (name, header, r, u, y) in [
        (
            "init_deltav",
            "time\tLIC_300/SP.CV\tLIC_300/OUT.CV\tLIC_300/PV.CV",
            "LIC_300/SP.CV",
            "LIC_300/OUT.CV",
            "LIC_300/PV.CV",
        ),
        (
            "init_spelled",
            "Time,TIC-205 Setpoint,TIC-205 Output,TIC-205 Process Value",
            "TIC-205 Setpoint",
            "TIC-205 Output",
            "TIC-205 Process Value",
        ),
    ] {
        let directory = scratch(name);
        let delimiter = if header.contains('\t') { "\t" } else { "," };
        let rows: String = (0..5)
            .map(|k| format!("{}{delimiter}1{delimiter}2{delimiter}3\n", 60 * k))
            .collect();
        std::fs::write(directory.join("data.csv"), format!("{header}\n{rows}")).unwrap();
        let output = nomsens_in(&directory, &["init", "data.csv"]);
        assert!(output.status.success(), "{}", stderr(&output));
        let text = stdout(&output);
        for (key, value) in [("r", r), ("u", u), ("y", y)] {
            let line = format!("{key} = \"{value}\"");
            assert!(
                text.lines().any(|l| l.starts_with(&line)),
                "{line} in:\n{text}"
            );
        }
    }
}

/// A multivariable historian export (the TCLab run `sp_aug_pca` under instrument tags,
/// columns out of order) in a data folder beside the config: `init` lists every CV and
/// MV, pairs each CV with the set-point of its own tag, names the data relative to the
/// config, and the template, its model and controller filled in from the run's config,
/// gives the run's own report.
#[test]
fn a_multivariable_export_gives_lists_and_a_relative_path() {
    let directory = scratch("init_multivariable");
    std::fs::create_dir_all(directory.join("exports")).unwrap();
    let run = std::fs::read_to_string(examples_dir().join("tclab/runs/sp_aug_pca.csv")).unwrap();
    // t, T1_sp, T2_sp, Q1, Q2, T1, T2 as Time, TI2.SP, TI1.PV, HTR1.OP, TI1.SP, TI2.PV, HTR2.OP.
    let order = [0, 2, 5, 3, 1, 6, 4];
    let mut csv = String::from("Time,TI2.SP,TI1.PV,HTR1.OP,TI1.SP,TI2.PV,HTR2.OP\n");
    for line in run.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let row: Vec<&str> = order.iter().map(|&i| cells[i]).collect();
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    std::fs::write(directory.join("exports/run.csv"), csv).unwrap();
    std::fs::create_dir_all(directory.join("configs")).unwrap();
    let output = nomsens_in(
        &directory,
        &["init", "exports/run.csv", "-o", "configs/loop.toml"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let template = std::fs::read_to_string(directory.join("configs/loop.toml")).unwrap();
    for line in [
        "path = \"../exports/run.csv\"",
        "r = [\"TI1.SP\", \"TI2.SP\"]",
        "u = [\"HTR1.OP\", \"HTR2.OP\"]",
        "y = [\"TI1.PV\", \"TI2.PV\"]",
        "time = \"Time\"",
        "sample_time = 1.0",
        "2 × 2",
    ] {
        assert!(template.contains(line), "lacks {line:?}:\n{template}");
    }
    // Filled in: the run's [model], [nominal] and [assess] tables in place of the
    // placeholders.
    let reference = std::fs::read_to_string(examples_dir().join("tclab/sp_aug_pca.toml")).unwrap();
    let tables = &reference[reference.find("[model]").unwrap()..];
    let head = &template[..template.find("\n[model]").unwrap()];
    std::fs::write(
        directory.join("configs/loop.toml"),
        format!("{head}\n{tables}"),
    )
    .unwrap();
    let assessed = nomsens_in(&directory, &["assess", "configs/loop.toml", "--out", "out"]);
    assert!(assessed.status.success(), "{}", stderr(&assessed));
    let report = report_json(&directory.join("out"));
    let expected_out = scratch("init_multivariable_reference");
    let reference_run = nomsens(&[
        "assess",
        examples_dir()
            .join("tclab/sp_aug_pca.toml")
            .to_str()
            .unwrap(),
        "--out",
        expected_out.to_str().unwrap(),
    ]);
    assert!(reference_run.status.success(), "{}", stderr(&reference_run));
    let expected = report_json(&expected_out);
    for i in 0..2 {
        assert_eq!(
            report["cvs"][i]["ivar"], expected["cvs"][i]["ivar"],
            "CV {i}"
        );
        assert_eq!(
            report["cvs"][i]["matched_ivar"], expected["cvs"][i]["matched_ivar"],
            "CV {i}"
        );
    }
    assert_eq!(report["cvs"][0]["name"], "TI1.PV");
    assert_eq!(report["mvs"][1]["name"], "HTR2.OP");
}
