//! The shipped historian-style example (`examples/historian/`, written by
//! `cargo run -p nomsens-cli --example historian_data -- examples/historian`) is what its
//! generator documents: tags, ISO time, a units row, `;` with decimal commas, engineering
//! units around OP 30 % and PV 60, a manual period in which the set-point tracks PV.
//!
//! Its config `fic101.toml` gives the operating point as `[model] u_offset`/`y_offset`,
//! keys that another branch adds; it is assessed by tests once those keys exist.

mod common;

use common::*;

#[test]
fn the_example_data_is_what_the_generator_documents() {
    let text = std::fs::read_to_string(examples_dir().join("historian/fic101.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("Timestamp;FIC101.SP;FIC101.OP;FIC101.PV;FIC101.MODE")
    );
    assert_eq!(lines.next(), Some(";m3/h;%;m3/h;"));
    let rows: Vec<Vec<&str>> = lines.map(|line| line.split(';').collect()).collect();
    assert_eq!(rows.len(), 2000);
    assert_eq!(rows[0][0], "2026-11-01 00:00:00");
    assert_eq!(rows[1999][0], "2026-11-01 08:19:45");
    let number = |cell: &str| cell.replace(',', ".").parse::<f64>().unwrap();
    for (k, row) in rows.iter().enumerate() {
        let manual = (700..1000).contains(&k);
        assert_eq!(row[4], if manual { "MAN" } else { "AUTO" }, "row {k}");
        let (sp, op, pv) = (number(row[1]), number(row[2]), number(row[3]));
        assert!((25.0..40.0).contains(&op), "row {k}: OP {op}");
        assert!((55.0..70.0).contains(&pv), "row {k}: PV {pv}");
        if manual {
            assert_eq!(sp, pv, "row {k}: the set-point tracks PV in manual");
        }
    }
    // Measurement noise: PV is not constant at rest.
    assert_ne!(rows[5][3], rows[6][3]);
}

/// The example's own config (written by `nomsens init`, then edited) assesses: two
/// automatic segments, the first at the given operating point and the second at its own
/// settled start, the configured DMC reproducing the recorded moves, and the M2F
/// mismatch called degrading with an interval well above the threshold.
#[test]
fn the_example_config_assesses_and_names_the_mismatch() {
    let directory = scratch("historian_example_config");
    for name in ["fic101.csv", "fic101.toml"] {
        std::fs::copy(
            examples_dir().join("historian").join(name),
            directory.join(name),
        )
        .unwrap();
    }
    let run = nomsens_in(&directory, &["assess", "fic101.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let text = std::fs::read_to_string(directory.join("out/report.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let quality = &json["data_quality"];
    assert_eq!(quality["segments"], 2);
    assert_eq!(quality["operating_point"], "per_segment");
    assert_eq!(quality["starts_at_rest"], true);
    assert_eq!(quality["u_offset"][0], 30.0);
    assert_eq!(quality["y_offset"][0], 60.0);
    let fit = json["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap();
    assert!(fit >= 99.0, "replay fit {fit} %");
    assert_eq!(json["verdict"]["effect"], "degrades");
    let lower = json["cvs"][0]["matched_ivar"]["lower"].as_f64().unwrap();
    assert!(lower > 1.05, "{}", json["cvs"][0]["matched_ivar"]);
    assert_eq!(json["time_range"]["first"], "2026-11-01T00:00:00");
    // The data-quality section comes before the verdict, in both reports.
    for file in ["report.html", "report.md"] {
        let text = std::fs::read_to_string(directory.join("out").join(file)).unwrap();
        let quality = text.find("Data quality").unwrap();
        let verdict = text.find("Verdict").unwrap();
        assert!(quality < verdict, "{file}");
    }
}

/// A window that starts with the loop settled a few samples before a set-point move: the
/// start is judged on the samples before the move, so the verdict stands.
#[test]
fn a_window_that_starts_just_before_a_move_keeps_its_verdict() {
    let directory = scratch("historian_example_window");
    for name in ["fic101.csv", "fic101.toml"] {
        std::fs::copy(
            examples_dir().join("historian").join(name),
            directory.join(name),
        )
        .unwrap();
    }
    edit(
        &directory.join("fic101.toml"),
        "# start = \"2026-11-01 00:00:00\"",
        "start = 2026-11-01T01:00:00",
    );
    let run = nomsens_in(&directory, &["assess", "fic101.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let text = std::fs::read_to_string(directory.join("out/report.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let warnings = json["warnings"].to_string();
    assert!(!warnings.contains("does not start at rest"), "{warnings}");
    assert_eq!(json["verdict"]["effect"], "degrades", "{warnings}");
}
