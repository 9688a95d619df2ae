//! Every SISO loop of the examples and of the tests, written as a 1 × 1 multivariable
//! config (one-column lists, one-element matrices, one-value lists), gives the same
//! report field by field: the SISO spelling is the 1 × 1 case of the one schema, assessed
//! by the one pipeline.
//!
//! The loops: the three SISO examples (M2F with S0 from the DMC and identified, the
//! historian export FIC101), and the M2F record as the tests vary it (given S0, the
//! filtered bias with preview, a mode column, a window and an exclusion period, bad values
//! dropping segments,
//! engineering units without offsets, MV limits).

mod common;

use std::path::{Path, PathBuf};

use common::*;
use serde_json::Value;

/// The config `text` in the list spelling: every column a one-header list, the model a
/// 1 × 1 matrix, offsets, weights, gains and limits one-value lists.
fn to_lists(text: &str) -> String {
    let mut config: toml::Table = toml::from_str(text).expect("a TOML config");
    let list = |value: &mut toml::Value| {
        if !value.is_array() {
            *value = toml::Value::Array(vec![value.clone()]);
        }
    };
    let table = |config: &mut toml::Table, name: &str| -> toml::Table {
        config
            .get(name)
            .and_then(toml::Value::as_table)
            .cloned()
            .unwrap_or_default()
    };
    let mut data = table(&mut config, "data");
    for (key, default) in [("r", "r"), ("u", "u"), ("y", "y")] {
        let mut value = data
            .get(key)
            .cloned()
            .unwrap_or_else(|| toml::Value::String(default.to_string()));
        list(&mut value);
        data.insert(key.to_string(), value);
    }
    config.insert("data".to_string(), toml::Value::Table(data));
    let mut model = table(&mut config, "model");
    for key in ["num", "den"] {
        if let Some(value) = model.get_mut(key) {
            *value = toml::Value::Array(vec![toml::Value::Array(vec![value.clone()])]);
        }
    }
    if let Some(value) = model.get_mut("dead_time") {
        *value = toml::Value::Array(vec![toml::Value::Array(vec![value.clone()])]);
    }
    for key in ["u_offset", "y_offset"] {
        if let Some(value) = model.get_mut(key) {
            list(value);
        }
    }
    config.insert("model".to_string(), toml::Value::Table(model));
    if let Some(nominal) = config
        .get_mut("nominal")
        .and_then(toml::Value::as_table_mut)
        && let Some(dmc) = nominal.get_mut("dmc").and_then(toml::Value::as_table_mut)
    {
        for key in [
            "cv_weight",
            "move_suppression",
            "bias_gain",
            "u_min",
            "u_max",
        ] {
            if let Some(value) = dmc.get_mut(key) {
                list(value);
            }
        }
    }
    if let Some(assess) = config.get_mut("assess").and_then(toml::Value::as_table_mut)
        && let Some(value) = assess.get_mut("base_column")
    {
        list(value);
    }
    toml::to_string(&config).expect("a TOML config again")
}

/// Asserts that `a` and `b` are equal at every path but `config` (the file's own name),
/// naming the first path that differs.
#[track_caller]
fn assert_same(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for key in keys {
                if path.is_empty() && key == "config" {
                    continue;
                }
                let (va, vb) = (
                    x.get(key).unwrap_or(&Value::Null),
                    y.get(key).unwrap_or(&Value::Null),
                );
                assert_same(va, vb, &format!("{path}.{key}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths differ");
            for (index, (va, vb)) in x.iter().zip(y).enumerate() {
                assert_same(va, vb, &format!("{path}[{index}]"));
            }
        }
        _ => assert_eq!(a, b, "{path} differs"),
    }
}

/// Assesses `config` in `directory` as written and in the list spelling, and compares
/// the reports, `y0.csv` and the console lines.
#[track_caller]
fn check(directory: &Path, config: &str) {
    let text = std::fs::read_to_string(directory.join(config)).expect("the config");
    let listed = to_lists(&text);
    // Not vacuous: the rewrite is in the multivariable forms.
    for form in ["r = [", "u = [", "y = [", "num = [[["] {
        assert!(listed.contains(form), "{config}: no {form:?} in\n{listed}");
    }
    std::fs::write(directory.join("listed.toml"), &listed).expect("writable");
    let siso = nomsens_in(directory, &["assess", config, "--out", "out-siso"]);
    assert!(siso.status.success(), "{config}: {}", stderr(&siso));
    let lists = nomsens_in(directory, &["assess", "listed.toml", "--out", "out-lists"]);
    assert!(
        lists.status.success(),
        "{config} as lists: {}",
        stderr(&lists)
    );
    let (a, b) = (
        report_json(&directory.join("out-siso")),
        report_json(&directory.join("out-lists")),
    );
    assert_eq!(a["cvs"].as_array().map(Vec::len), Some(1));
    assert_same(&a, &b, "");
    let csv = |out: &str| std::fs::read(directory.join(out).join("y0.csv")).expect("y0.csv");
    assert_eq!(
        csv("out-siso"),
        csv("out-lists"),
        "{config}: y0.csv differs"
    );
    assert_eq!(
        stdout(&siso).replace("out-siso", "OUT"),
        stdout(&lists).replace("out-lists", "OUT")
    );
}

/// A scratch copy of an example directory.
fn example(name: &str, files: &[&str], test: &str) -> PathBuf {
    let directory = scratch(test);
    for file in files {
        std::fs::copy(examples_dir().join(name).join(file), directory.join(file)).expect("copy");
    }
    directory
}

#[test]
fn the_examples() {
    let m2f = example(
        "m2f",
        &["data.csv", "nominal.csv", "m2f.toml", "m2f-identify.toml"],
        "1x1-m2f",
    );
    check(&m2f, "m2f.toml");
    check(&m2f, "m2f-identify.toml");
    let historian = example("historian", &["fic101.csv", "fic101.toml"], "1x1-historian");
    check(&historian, "fic101.toml");
}

#[test]
fn the_test_loops() {
    // Given S0 (T0 of the DMC loop, as identified coefficients would be).
    let given = m2f_copy("1x1-given");
    edit(
        &given.join("m2f.toml"),
        "source = \"dmc\"",
        "source = \"given\"\n[nominal.given]\nkind = \"t0\"\nnum = [0.0, 0.03]\nden = [1.0, -0.97]",
    );
    check(&given, "m2f.toml");
    // Two degrees of freedom: a filtered bias and set-point preview.
    let two_dof = m2f_copy("1x1-two-dof");
    edit(
        &two_dof.join("m2f.toml"),
        "estimator = \"bias\"",
        "estimator = \"filtered_bias\"\nbias_gain = 0.5\npreview = true",
    );
    check(&two_dof, "m2f.toml");
    // A mode column with a manual period, and a window.
    let selected = m2f_rewritten("1x1-selected", "t,r,u,y,MODE", |k, f| {
        let mode = if (400..700).contains(&k) {
            "MAN"
        } else {
            "AUTO"
        };
        Some(format!("{},{mode}", f.join(",")))
    });
    add_to_data_table(&selected, "mode = \"MODE\"\nend = 17000.0");
    let config = selected.join("m2f.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(
        &config,
        format!("{text}\n[[data.exclude]]\nstart = 1500.0\nend = 2985.0\n"),
    )
    .unwrap();
    check(&selected, "m2f.toml");
    // A bad cell ending a segment.
    let dropped = m2f_rewritten("1x1-drop", "t,r,u,y", |k, f| {
        Some(if k == 500 {
            format!("{},{},x,{}", f[0], f[1], f[3])
        } else {
            f.join(",")
        })
    });
    add_to_data_table(&dropped, "bad_values = \"drop_segment\"");
    check(&dropped, "m2f.toml");
    // Engineering units without offsets: the operating point from the settled start.
    let units = m2f_rewritten("1x1-units", "t,r,u,y", |_, f| {
        let value = |i: usize, offset: f64| f[i].parse::<f64>().unwrap() + offset;
        Some(format!(
            "{},{},{},{}",
            f[0],
            value(1, 60.0),
            value(2, 30.0),
            value(3, 60.0)
        ))
    });
    check(&units, "m2f.toml");
    // MV limits for the saturation check.
    let limited = m2f_copy("1x1-limits");
    edit(
        &limited.join("m2f.toml"),
        "estimator = \"bias\"",
        "estimator = \"bias\"\nu_min = -0.5\nu_max = 0.5",
    );
    check(&limited, "m2f.toml");
}
