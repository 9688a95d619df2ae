//! Bad configuration: unknown keys (named, with the closest valid key), missing keys,
//! invalid values, TOML syntax; each exits with code 2 and one actionable line.

mod common;

use common::*;

#[track_caller]
fn check(directory: &std::path::Path, fragments: &[&str]) -> String {
    let run = nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"]);
    let message = assert_user_error(&run, fragments);
    assert_no_output(&directory.join("out"));
    message
}

#[test]
fn unknown_key_is_named_with_the_closest_valid_one() {
    let directory = m2f_copy("unknown-key");
    let config = directory.join("m2f.toml");
    edit(&config, "path = \"data.csv\"", "pth = \"data.csv\"");
    let line = line_containing(&config, "pth = ");
    check(
        &directory,
        &[&format!(
            "m2f.toml line {line}: unknown key `pth` in [data]; did you mean `path`?"
        )],
    );
}

#[test]
fn unknown_nested_key_is_named_with_the_closest_valid_one() {
    let directory = m2f_copy("unknown-nested-key");
    edit(
        &directory.join("m2f.toml"),
        "move_suppression = 15778.794187655858",
        "move_supression = 15778.794187655858",
    );
    check(
        &directory,
        &["unknown key `move_supression` in [nominal.dmc]; did you mean `move_suppression`?"],
    );
}

#[test]
fn unknown_table_is_named() {
    let directory = m2f_copy("unknown-table");
    edit(&directory.join("m2f.toml"), "[assess]", "[asess]");
    check(
        &directory,
        &["unknown key `asess` in the top level; did you mean `assess`?"],
    );
}

#[test]
fn unknown_key_far_from_any_gets_no_suggestion() {
    let directory = m2f_copy("unknown-key-far");
    edit(
        &directory.join("m2f.toml"),
        "[assess]",
        "[assess]\ncolour = \"red\"",
    );
    let message = check(&directory, &["unknown key `colour` in [assess]"]);
    assert!(!message.contains("did you mean"), "{message}");
}

#[test]
fn misspelled_choice_suggests_the_valid_one() {
    let directory = m2f_copy("bad-choice");
    edit(
        &directory.join("m2f.toml"),
        "weight_convention = \"linear\"",
        "weight_convention = \"linaer\"",
    );
    check(
        &directory,
        &["`nominal.dmc.weight_convention` is \"linaer\" (did you mean \"linear\"?)"],
    );
}

/// A choice whose text holds backticks and serde's own ", expected " (fuzz `config`: the
/// valid names were read from the user's text, 618 characters of it): the valid names are
/// still the five the field takes.
#[test]
fn a_choice_with_backticks_lists_only_the_valid_names() {
    let directory = m2f_copy("bad-choice-backticks");
    edit(
        &directory.join("m2f.toml"),
        "weight_convention = \"linear\"",
        "weight_convention = \"li`ne`ar`, expected `fake`, `x`` ``\"",
    );
    let message = check(&directory, &["it must be one of \"linear\", \"squared\""]);
    let (_, listed) = message.split_once("it must be one of ").unwrap();
    assert_eq!(listed.trim_end(), "\"linear\", \"squared\"", "{message}");
}

#[test]
fn missing_weight_convention_is_required() {
    let directory = m2f_copy("missing-convention");
    edit(
        &directory.join("m2f.toml"),
        "weight_convention = \"linear\"",
        "",
    );
    check(
        &directory,
        &[
            "missing key `weight_convention` in [nominal.dmc]",
            "\"linear\"",
        ],
    );
}

#[test]
fn wrong_type_reports_the_line() {
    let directory = m2f_copy("wrong-type");
    let config = directory.join("m2f.toml");
    edit(&config, "acf_lags = 40", "acf_lags = \"forty\"");
    let line = line_containing(&config, "acf_lags");
    check(
        &directory,
        &[&format!(
            "m2f.toml line {line}: invalid type: string \"forty\", expected usize"
        )],
    );
}

#[test]
fn toml_syntax_error_reports_the_line() {
    let directory = m2f_copy("syntax-error");
    let config = directory.join("m2f.toml");
    edit(&config, "cv_weight = 550.0", "cv_weight = = 550.0");
    let line = line_containing(&config, "cv_weight");
    check(&directory, &[&format!("m2f.toml line {line}: extra `=`")]);
}

#[test]
fn invalid_tuning_is_explained() {
    let directory = m2f_copy("bad-tuning");
    edit(
        &directory.join("m2f.toml"),
        "control_horizon = 8",
        "control_horizon = 40",
    );
    check(
        &directory,
        &["`nominal.dmc.control_horizon` must be between 1 and prediction_horizon = 32, got 40"],
    );
}

#[test]
fn batch_manifest_with_unknown_key_fails_the_batch() {
    let directory = scratch("batch-unknown-key");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"a\"\nconfg = \"a.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_user_error(
        &run,
        &["batch.toml line 3: unknown key `confg` in [loop]; did you mean `config`?"],
    );
}
