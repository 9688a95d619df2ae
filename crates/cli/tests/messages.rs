//! Messages a person can act on, whatever the file holds: bounded quotes of user
//! content, the delimiter named, empty files called empty, duplicate headers refused, and
//! old Mac line ends read.

mod common;

use common::*;

/// The M2F example with `data.csv` replaced by `csv`.
fn with_data(name: &str, csv: &[u8]) -> std::path::PathBuf {
    let directory = m2f_copy(name);
    std::fs::write(directory.join("data.csv"), csv).unwrap();
    directory
}

fn run(directory: &std::path::Path) -> std::process::Output {
    nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"])
}

#[test]
fn a_huge_cell_is_not_echoed_back() {
    let mut csv = b"t,r,u,y\n0,0,0,0\n15,".to_vec();
    csv.extend(std::iter::repeat_n(b'x', 2_000_000));
    csv.extend_from_slice(b",0,0\n");
    let message = assert_user_error(
        &run(&with_data("huge_cell", &csv)),
        &["line 3", "is not a number"],
    );
    assert!(message.len() < 300, "{} bytes", message.len());
}

#[test]
fn a_huge_header_is_summarised() {
    let headers: Vec<String> = (0..5000).map(|k| format!("tag{k}")).collect();
    let mut csv = headers.join(",");
    csv.push('\n');
    csv.push_str(&vec!["0"; 5000].join(","));
    csv.push('\n');
    let message = assert_user_error(
        &run(&with_data("huge_header", csv.as_bytes())),
        &["5000 columns", "the closest"],
    );
    assert!(message.len() < 400, "{} bytes: {message}", message.len());
    let long_name = "n".repeat(1_000_000);
    let csv = format!("{long_name},r,u\n0,0,0\n");
    let message = assert_user_error(
        &run(&with_data("long_header", csv.as_bytes())),
        &["no column \"y\""],
    );
    assert!(message.len() < 400, "{} bytes", message.len());
}

#[test]
fn other_delimiters_are_named() {
    // Without `delimiter` the dialect is detected (tests/historian_formats.rs); a
    // delimiter set to a comma on another dialect's file names the setting to use.
    for (delimiter, name, setting) in [(";", "semicolon", ";"), ("\t", "tab", "\\t")] {
        let csv = ["t", "r", "u", "y"].join(delimiter) + "\n" + &["0"; 4].join(delimiter) + "\n";
        let directory = with_data(&format!("delimiter_{name}"), csv.as_bytes());
        edit(
            &directory.join("m2f.toml"),
            "path = \"data.csv\"",
            "path = \"data.csv\"\ndelimiter = \",\"",
        );
        assert_user_error(
            &run(&directory),
            &[
                &format!("{name}-separated"),
                &format!("[data] delimiter = \"{setting}\""),
            ],
        );
    }
}

#[test]
fn an_empty_file_is_called_empty() {
    for (name, bytes) in [
        ("zero", &b""[..]),
        ("blank", b"\n\n  \n"),
        ("bom", b"\xEF\xBB\xBF"),
    ] {
        assert_user_error(
            &run(&with_data(&format!("empty_{name}"), bytes)),
            &["data.csv is empty"],
        );
    }
}

#[test]
fn a_duplicated_header_is_refused() {
    let csv = b"t,r,u,y,y\n0,0,0,0,1\n";
    assert_user_error(
        &run(&with_data("duplicate_header", csv)),
        &["\"y\" 2 times", "columns 4, 5"],
    );
}

#[test]
fn cr_only_line_ends_read_as_lines() {
    let directory = m2f_copy("cr_only");
    let text = std::fs::read_to_string(directory.join("data.csv")).unwrap();
    let reference = run(&directory);
    assert_eq!(reference.status.code(), Some(0), "{}", stderr(&reference));
    let expected = std::fs::read_to_string(directory.join("out/report.json")).unwrap();
    std::fs::write(directory.join("data.csv"), text.replace('\n', "\r")).unwrap();
    let cr = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out_cr"]);
    assert_eq!(cr.status.code(), Some(0), "{}", stderr(&cr));
    let found = std::fs::read_to_string(directory.join("out_cr/report.json")).unwrap();
    let ivar = |json: &str| {
        serde_json::from_str::<serde_json::Value>(json).unwrap()["cvs"][0]["ivar"].clone()
    };
    assert_eq!(ivar(&expected), ivar(&found));
}

#[test]
fn long_config_values_are_not_echoed_back() {
    let directory = m2f_copy("long_config_value");
    let long = "z".repeat(1_000_000);
    edit(
        &directory.join("m2f.toml"),
        "weight_convention = \"linear\"",
        &format!("weight_convention = \"{long}\""),
    );
    let message = assert_user_error(&run(&directory), &["weight_convention"]);
    assert!(message.len() < 400, "{} bytes", message.len());
    let directory = m2f_copy("long_config_key");
    edit(
        &directory.join("m2f.toml"),
        "[assess]",
        &format!("[assess]\n{long} = 1"),
    );
    let message = assert_user_error(&run(&directory), &["unknown key"]);
    assert!(message.len() < 400, "{} bytes", message.len());
}

/// Lists taken from the input (headers, column numbers, mode values, row lengths) are cut
/// in a message, with a count of the rest, so that the message does not grow with them.
#[test]
fn long_lists_are_cut_in_messages() {
    let long = |k: usize| format!("{k}{}", "h".repeat(100));
    let headers: Vec<String> = (0..8).map(long).collect();
    let csv = format!("{}\n{}\n", headers.join(","), ["0"; 8].join(","));
    let message = assert_user_error(
        &run(&with_data("eight_long_headers", csv.as_bytes())),
        &["no column \"r\"", "and 5 more"],
    );
    assert!(message.len() < 500, "{} bytes: {message}", message.len());

    let mut csv = String::from("t,r,u");
    csv.push_str(&",y".repeat(3000));
    csv.push_str("\n0,0,0");
    csv.push_str(&",0".repeat(3000));
    csv.push('\n');
    let message = assert_user_error(
        &run(&with_data("many_duplicates", csv.as_bytes())),
        &["\"y\" 3000 times", "columns 4, 5, 6", "more"],
    );
    assert!(message.len() < 500, "{} bytes: {message}", message.len());

    let mut csv = String::from("t,r,u,y,mode\n");
    for k in 0..200 {
        csv.push_str(&format!("{},0,0,0,MAN\n", 15 * k));
    }
    let directory = with_data("long_auto_list", csv.as_bytes());
    let auto: Vec<String> = (0..3000).map(|k| format!("\"A{k}\"")).collect();
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        &format!(
            "path = \"data.csv\"\nmode = \"mode\"\nauto = [{}]",
            auto.join(", ")
        ),
    );
    let message = assert_user_error(&run(&directory), &["[data] auto", "more"]);
    assert!(message.len() < 600, "{} bytes: {message}", message.len());

    let directory = m2f_copy("long_num_matrix");
    edit(
        &directory.join("m2f.toml"),
        "num = [3.04]",
        &format!("num = [{}]", vec!["[[3.04]]"; 3000].join(", ")),
    );
    let message = assert_user_error(&run(&directory), &["model.num", "3000 rows", "more"]);
    assert!(message.len() < 500, "{} bytes: {message}", message.len());
}

/// A number out of range is quoted in exponent form, not digit by digit (−1e300 would be
/// 301 characters): each message names its key and stays short.
#[test]
fn huge_and_tiny_numbers_are_quoted_in_exponent_form() {
    for (name, from, to, key) in [
        (
            "dead_time",
            "dead_time = 0.0",
            "dead_time = -1e300",
            "dead_time",
        ),
        (
            "cv_weight",
            "cv_weight = 550.0",
            "cv_weight = -1e300",
            "cv_weight",
        ),
        (
            "move_suppression",
            "move_suppression = 15778.794187655858",
            "move_suppression = -1e300",
            "move_suppression",
        ),
        (
            "sample_time",
            "sample_time = 15.0 ",
            "sample_time = -1e300 ",
            "sample_time",
        ),
        (
            "confidence",
            "[assess]",
            "[assess]\nconfidence = 1e300",
            "confidence",
        ),
        (
            "ivar_lower",
            "[assess]",
            "[assess]\nivar_lower = -2.2e-308",
            "ivar_lower",
        ),
        (
            "settling_tolerance",
            "estimator = \"bias\"",
            "estimator = \"bias\"\nsettling_tolerance = 1e300",
            "settling_tolerance",
        ),
        (
            "effective_weights",
            "cv_weight = 550.0\nmove_suppression = 15778.794187655858",
            "cv_weight = 1e307\nmove_suppression = 2.2e-308",
            "effective weights",
        ),
        (
            "model_horizon_too_short",
            "estimator = \"bias\"",
            "estimator = \"bias\"\nmodel_horizon = 5\nsettling_tolerance = 2.2e-308",
            "model_horizon",
        ),
    ] {
        let directory = m2f_copy(&format!("huge_number_{name}"));
        edit(&directory.join("m2f.toml"), from, to);
        let message = assert_user_error(&run(&directory), &[key]);
        assert!(
            message.contains("e300") || message.contains("e-308"),
            "{name}: {message}"
        );
        assert!(
            message.len() < 300,
            "{name}: {} bytes: {message}",
            message.len()
        );
    }
}
