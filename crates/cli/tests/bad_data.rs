//! Bad CSV data: each case exits with code 2 and a one-line message naming the file, the
//! line and the column, and writes no report.

mod common;

use std::path::Path;

use common::*;

/// Runs `assess` on the scratch copy's m2f.toml into `<copy>/out`, expecting a user error.
#[track_caller]
fn check(directory: &Path, fragments: &[&str]) {
    let out = directory.join("out");
    let run = nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(&run, fragments);
    assert_no_output(&out);
}

#[test]
fn missing_data_file() {
    let directory = m2f_copy("missing-data-file");
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        "path = \"dat.csv\"",
    );
    check(&directory, &["cannot read", "dat.csv"]);
}

#[test]
fn missing_config_file() {
    let directory = scratch("missing-config");
    let run = nomsens_in(&directory, &["assess", "nowhere.toml"]);
    assert_user_error(&run, &["cannot read nowhere.toml"]);
}

#[test]
fn misspelled_column_in_the_data_suggests_the_closest_header() {
    let directory = m2f_copy("misspelled-header");
    replace_line(&directory.join("data.csv"), 1, "t,r,u,yy");
    check(
        &directory,
        &[
            "data.csv: no column \"y\" for the measured output y",
            "\"t\", \"r\", \"u\", \"yy\"",
            "did you mean \"yy\"? If so, set [data] y = \"yy\"",
        ],
    );
}

#[test]
fn misspelled_rename_in_the_config_suggests_the_closest_header() {
    let directory = m2f_copy("misspelled-rename");
    replace_line(&directory.join("data.csv"), 1, "t,SP,MV,CV");
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        "path = \"data.csv\"\nr = \"SP\"\nu = \"MV\"\ny = \"CVV\"",
    );
    check(
        &directory,
        &[
            "no column \"CVV\"",
            "did you mean \"CV\"? If so, set [data] y = \"CV\"",
        ],
    );
}

#[test]
fn renamed_columns_are_read() {
    let directory = m2f_copy("renamed-columns");
    replace_line(&directory.join("data.csv"), 1, "time_s,SP,MV,CV");
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        "path = \"data.csv\"\nr = \"SP\"\nu = \"MV\"\ny = \"CV\"\ntime = \"time_s\"",
    );
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let table = read_csv(&directory.join("out/y0.csv"));
    assert_eq!(table.0, ["time_s", "SP", "MV", "CV", "yhat", "y0"]);
}

#[test]
fn non_numeric_cell_reports_line_and_column() {
    let directory = m2f_copy("non-numeric");
    // Line 10 is sample 8, at t = 120 s.
    replace_line(&directory.join("data.csv"), 10, "120,0,abc,0");
    check(
        &directory,
        &["data.csv line 10, column \"u\": \"abc\" is not a number"],
    );
}

#[test]
fn nan_cell_is_rejected() {
    let directory = m2f_copy("nan-cell");
    replace_line(&directory.join("data.csv"), 12, "150,0,0,NaN");
    check(
        &directory,
        &[
            "line 12, column \"y\": \"NaN\" is not finite",
            "fill the gap",
        ],
    );
}

#[test]
fn empty_cell_is_rejected() {
    let directory = m2f_copy("empty-cell");
    replace_line(&directory.join("data.csv"), 7, "75,,0,0");
    check(&directory, &["line 7, column \"r\": empty cell"]);
}

#[test]
fn ragged_row_is_rejected() {
    let directory = m2f_copy("ragged-row");
    replace_line(&directory.join("data.csv"), 5, "45,0,0");
    check(&directory, &["line 5: 3 fields, but the header row has 4"]);
}

#[test]
fn non_uniform_time_reports_where() {
    let directory = m2f_copy("non-uniform-time");
    // A gap: line 101 (t = 1485 s) is followed by t = 1515 s instead of 1500 s.
    let data = directory.join("data.csv");
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut shifted: Vec<String> = lines[..101].iter().map(|l| l.to_string()).collect();
    for line in &lines[101..] {
        let (time, rest) = line.split_once(',').unwrap();
        shifted.push(format!("{},{rest}", time.parse::<f64>().unwrap() + 15.0));
    }
    std::fs::write(&data, shifted.join("\n") + "\n").unwrap();
    check(
        &directory,
        &[
            "data.csv line 102: time column \"t\" steps from 1485 to 1515 (30 s)",
            "sample_time is 15 s",
        ],
    );
}

#[test]
fn fewer_samples_than_the_acf_lags_need() {
    let directory = m2f_copy("too-few-samples");
    let data = directory.join("data.csv");
    let text = std::fs::read_to_string(&data).unwrap();
    let head: Vec<&str> = text.lines().take(31).collect();
    std::fs::write(&data, head.join("\n") + "\n").unwrap();
    check(
        &directory,
        &[
            "data.csv: 30 samples, but acf_lags = 40 (at most a quarter of the record) needs at least 160",
        ],
    );
}

#[test]
fn fewer_samples_than_the_identification_orders_need() {
    let directory = m2f_copy("too-few-for-orders");
    let nominal = directory.join("nominal.csv");
    let text = std::fs::read_to_string(&nominal).unwrap();
    let head: Vec<&str> = text.lines().take(13).collect();
    std::fs::write(&nominal, head.join("\n") + "\n").unwrap();
    let run = nomsens_in(&directory, &["assess", "m2f-identify.toml", "--out", "out"]);
    assert_user_error(
        &run,
        &[
            "the ARX fit of T0 with orders up to max_order needs at least 21 samples, the record has 12",
        ],
    );
    assert_no_output(&directory.join("out"));
}

#[test]
fn base_case_of_another_length_is_rejected() {
    let directory = m2f_copy("base-length");
    let nominal = directory.join("nominal.csv");
    let text = std::fs::read_to_string(&nominal).unwrap();
    let head: Vec<&str> = text.lines().take(501).collect();
    std::fs::write(&nominal, head.join("\n") + "\n").unwrap();
    check(
        &directory,
        &["nominal.csv has 500 samples but", "data.csv has 1220"],
    );
}

/// A record in which nothing changes is reported as not defined, without a claim on its
/// innovations beyond that they are zero.
#[test]
fn constant_record_is_not_defined() {
    let directory = m2f_copy("constant-record");
    let mut csv = String::from("t,r,u,y\n");
    for k in 0..200 {
        csv.push_str(&format!("{},1,0,0\n", 15 * k));
    }
    std::fs::write(directory.join("data.csv"), csv).unwrap();
    edit(&directory.join("m2f.toml"), "base = \"nominal.csv\"", "");
    let report = assess_m2f(&directory);
    assert_eq!(report["verdict"]["effect"], "not_defined");
    let cv = &report["cvs"][0];
    assert_eq!(cv["unjudged"], "regulation_data");
    assert!(cv["acf_y"].is_null() && cv["acf_y0"].is_null());
    let sentences = cv["sentences"].to_string();
    assert!(sentences.contains("all zero"), "{sentences}");
    assert!(!sentences.contains("look white"), "{sentences}");
}

/// A set-point that tracks the measurement (r = y, as in manual with set-point tracking)
/// leaves the CV not defined, with its reason, rather than failing the run.
#[test]
fn set_point_tracking_the_output_is_not_defined() {
    let directory = m2f_rewritten("set-point-is-output", "t,r,u,y", |_, f| {
        Some(format!("{},{},{},{}", f[0], f[3], f[2], f[3]))
    });
    let report = assess_m2f(&directory);
    assert_eq!(report["verdict"]["effect"], "not_defined");
    let cv = &report["cvs"][0];
    assert_eq!(cv["unjudged"], "constant_control_error");
    assert!(cv["ivar"].is_null() && cv["matched_ivar"].is_null());
    assert!(cv["acf_y"].is_null());
    assert!(
        cv["sentences"][0]
            .as_str()
            .unwrap()
            .contains("y − r is constant")
    );
}
