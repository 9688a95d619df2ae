//! Unusable models: unstable, improper, with feedthrough, or a tuning DMC rejects.

mod common;

use common::*;

#[track_caller]
fn check(directory: &std::path::Path, fragments: &[&str]) {
    let run = nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(&run, fragments);
    assert_no_output(&directory.join("out"));
}

#[test]
fn unstable_model_is_rejected() {
    let directory = m2f_copy("unstable-model");
    edit(
        &directory.join("m2f.toml"),
        "den = [63.1, 1.0]",
        "den = [63.1, -1.0]",
    );
    check(
        &directory,
        &["m2f.toml: `model` is unstable after discretisation (largest pole modulus 1.268"],
    );
}

#[test]
fn improper_model_is_rejected() {
    let directory = m2f_copy("improper-model");
    edit(
        &directory.join("m2f.toml"),
        "num = [3.04]",
        "num = [1.0, 2.0, 3.04]",
    );
    check(
        &directory,
        &["`model.num` has degree 2 above den's 1: an improper model"],
    );
}

#[test]
fn biproper_model_is_rejected_as_feedthrough() {
    let directory = m2f_copy("biproper-model");
    edit(
        &directory.join("m2f.toml"),
        "num = [3.04]",
        "num = [1.0, 3.04]",
    );
    check(&directory, &["`model` has direct feedthrough"]);
}

#[test]
fn zero_denominator_is_rejected() {
    let directory = m2f_copy("zero-den");
    edit(
        &directory.join("m2f.toml"),
        "den = [63.1, 1.0]",
        "den = [0.0, 0.0]",
    );
    check(&directory, &["[model] (the controller's model G0)"]);
}

#[test]
fn zero_move_suppression_is_rejected_by_dmc() {
    let directory = m2f_copy("zero-move-suppression");
    edit(
        &directory.join("m2f.toml"),
        "move_suppression = 15778.794187655858",
        "move_suppression = 0.0",
    );
    check(
        &directory,
        &["[nominal.dmc]: move_suppression must be positive"],
    );
}

#[test]
fn unstable_given_sensitivity_is_rejected() {
    let directory = m2f_copy("unstable-given");
    let config = directory.join("m2f.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    let start = text.find("[nominal]").unwrap();
    let end = text.find("[assess]").unwrap();
    let given = "[nominal]\nsource = \"given\"\n\n[nominal.given]\nkind = \"s0\"\nnum = [1.0, -1.0]\nden = [1.0, -1.5]\n\n";
    std::fs::write(
        &config,
        format!("{}{given}{}", &text[..start], &text[end..]),
    )
    .unwrap();
    check(
        &directory,
        &["[nominal.given] (S0): the nominal sensitivity is not stable"],
    );
}
