//! CSV variants a historian export may have: quotes, CRLF line ends, empty lines, extra
//! text columns, and files large enough to be parsed in several parallel chunks. Each must
//! give the same assessment as the plain file, and errors must still name the right line.

mod common;

use std::path::Path;

use common::*;
use serde_json::Value;

fn assess(directory: &Path) -> (Value, String) {
    let run = nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json = std::fs::read_to_string(directory.join("out/report.json")).unwrap();
    let csv = std::fs::read_to_string(directory.join("out/y0.csv")).unwrap();
    (serde_json::from_str(&json).unwrap(), csv)
}

/// Ivar of the unmodified example, in its own scratch copy (tests run in parallel).
fn plain_ivar(name: &str) -> f64 {
    let directory = m2f_copy(&format!("{name}-plain"));
    assess(&directory).0["cvs"][0]["ivar"].as_f64().unwrap()
}

/// Rewrites data.csv line by line.
fn rewrite(directory: &Path, separator: &str, map: impl Fn(usize, &str) -> String) {
    let data = directory.join("data.csv");
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<String> = text.lines().enumerate().map(|(i, l)| map(i, l)).collect();
    std::fs::write(&data, lines.join(separator) + separator).unwrap();
}

#[test]
fn quoted_fields_and_text_columns_are_read_and_repeated() {
    let directory = m2f_copy("formats-quoted");
    rewrite(&directory, "\n", |index, line| {
        let quoted: Vec<String> = line.split(',').map(|f| format!("\"{f}\"")).collect();
        let tag = if index == 0 {
            "tag".to_string()
        } else {
            format!("\"FIC-{index}, ok\"")
        };
        format!("{},{tag}", quoted.join(","))
    });
    let (json, csv) = assess(&directory);
    assert_eq!(
        json["cvs"][0]["ivar"].as_f64().unwrap(),
        plain_ivar("formats-quoted")
    );
    let mut lines = csv.lines();
    // The input rows are repeated as written, quotes and all, then ŷ and y0.
    assert_eq!(lines.next().unwrap(), "\"t\",\"r\",\"u\",\"y\",tag,yhat,y0");
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("\"0\",\"0\",\"0\",\"0\",\"FIC-1, ok\",")
    );
}

#[test]
fn crlf_line_ends_and_empty_lines_are_accepted() {
    let directory = m2f_copy("formats-crlf");
    rewrite(&directory, "\r\n", |index, line| {
        // An empty line after line 50 (so file line 52 holds data line 51).
        if index == 50 {
            format!("{line}\r\n")
        } else {
            line.to_string()
        }
    });
    let (json, csv) = assess(&directory);
    assert_eq!(
        json["cvs"][0]["ivar"].as_f64().unwrap(),
        plain_ivar("formats-crlf")
    );
    assert_eq!(json["n_samples"], 1220);
    assert!(!csv.contains('\r'), "y0.csv uses \\n line ends");
    assert_eq!(csv.lines().count(), 1221);
}

#[test]
fn line_numbers_count_empty_lines() {
    let directory = m2f_copy("formats-empty-line-error");
    rewrite(&directory, "\n", |index, line| match index {
        10 => format!("{line}\n"),
        // Data line 21 is now file line 22.
        20 => "285,0,x,0".to_string(),
        _ => line.to_string(),
    });
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(
        &run,
        &["data.csv line 22, column \"u\": \"x\" is not a number"],
    );
}

/// Pads every row of data.csv with a text column so that the file spans several of the
/// reader's 4 MiB chunks (about 7.3 MB for 1220 rows: two chunks).
fn pad(directory: &Path, map: impl Fn(usize, &str) -> String) {
    let padding = "x".repeat(6000);
    rewrite(directory, "\n", |index, line| {
        let line = map(index, line);
        if index == 0 {
            format!("{line},note")
        } else {
            format!("{line},{padding}")
        }
    });
}

#[test]
fn multi_chunk_file_gives_the_same_assessment() {
    let directory = m2f_copy("formats-chunks");
    pad(&directory, |_, line| line.to_string());
    assert!(std::fs::metadata(directory.join("data.csv")).unwrap().len() > 4 << 20);
    let (json, csv) = assess(&directory);
    assert_eq!(
        json["cvs"][0]["ivar"].as_f64().unwrap(),
        plain_ivar("formats-chunks")
    );
    assert_eq!(csv.lines().count(), 1221);
}

#[test]
fn multi_chunk_errors_name_the_right_line() {
    // Line 900 is in the second chunk (past 4 MiB at about 6 kB per line).
    let directory = m2f_copy("formats-chunks-cell");
    pad(&directory, |index, line| {
        if index == 899 {
            "13470,0,0,oops".to_string()
        } else {
            line.to_string()
        }
    });
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(
        &run,
        &["data.csv line 900, column \"y\": \"oops\" is not a number"],
    );
}

/// The first line of the second chunk: the reader cuts the body (after the header line)
/// at the first line end at or after 4 MiB.
fn second_chunk_first_line(directory: &Path) -> usize {
    let bytes = std::fs::read(directory.join("data.csv")).unwrap();
    let body_start = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    let cut = body_start + (4 << 20);
    let end = cut + bytes[cut..].iter().position(|&b| b == b'\n').unwrap();
    bytes[..=end].iter().filter(|&&b| b == b'\n').count() + 1
}

#[test]
fn time_gap_at_a_chunk_boundary_is_found() {
    let probe = m2f_copy("formats-chunks-probe");
    pad(&probe, |_, line| line.to_string());
    let boundary = second_chunk_first_line(&probe);
    // The gap just before, at and just after the boundary: the step into the second
    // chunk's first line is checked across chunks, the others within one.
    for gap_line in [boundary - 1, boundary, boundary + 1] {
        let directory = m2f_copy(&format!("formats-chunks-time-{gap_line}"));
        pad(&directory, |index, line| {
            // Data line `index` is file line index + 1.
            if index + 1 >= gap_line {
                let (time, rest) = line.split_once(',').unwrap();
                format!("{},{rest}", time.parse::<f64>().unwrap() + 15.0)
            } else {
                line.to_string()
            }
        });
        let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
        assert_user_error(
            &run,
            &[&format!(
                "data.csv line {gap_line}: time column \"t\" steps from"
            )],
        );
    }
}
