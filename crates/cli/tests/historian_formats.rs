//! Historian exports read as the plain CSV they carry: ISO 8601 time stamps (with `T` or
//! a space, fractional seconds, a zone), a `;` delimiter with decimal commas, a units row,
//! and the time in minutes give the same Ivar as the numeric comma-separated record.

mod common;

use common::*;

/// Ivar of the plain numeric record, assessed in its own scratch directory `name`.
fn plain_ivar(name: &str) -> f64 {
    let directory = m2f_rewritten(name, "t,r,u,y", |_, f| Some(f.join(",")));
    assess_m2f(&directory)["cvs"][0]["ivar"].as_f64().unwrap()
}

/// Writes a time stamp from seconds after 2026-11-01T00:00:00.
type Stamp = fn(f64) -> String;

fn seconds(fields: &[&str]) -> f64 {
    fields[0].parse().unwrap()
}

#[test]
fn iso_time_stamps_give_the_numeric_result() {
    let ivar = plain_ivar("plain_1");
    let cases: [(&str, Stamp); 5] = [
        ("t_separator", |t| iso_on_first_of_november(t, 'T')),
        ("space_separator", |t| iso_on_first_of_november(t, ' ')),
        ("zulu", |t| iso_on_first_of_november(t, 'T') + "Z"),
        ("offset", |t| iso_on_first_of_november(t, 'T') + "+01:00"),
        ("fraction", |t| iso_on_first_of_november(t + 0.25, 'T')),
    ];
    for (name, stamp) in cases {
        let directory = m2f_rewritten(&format!("iso_{name}"), "t,r,u,y", |_, f| {
            Some(format!("{},{},{},{}", stamp(seconds(f)), f[1], f[2], f[3]))
        });
        let report = assess_m2f(&directory);
        assert_eq!(report["cvs"][0]["ivar"].as_f64().unwrap(), ivar, "{name}");
        assert_eq!(report["time_unit"], "s");
        let first = report["time_range"]["first"].as_str().unwrap();
        let last = report["time_range"]["last"].as_str().unwrap();
        match name {
            "zulu" => assert_eq!(first, "2026-11-01T00:00:00Z"),
            // Zoned stamps are reported in UTC.
            "offset" => assert_eq!(first, "2026-10-31T23:00:00Z"),
            "fraction" => assert_eq!(first, "2026-11-01T00:00:00.250"),
            _ => assert_eq!(first, "2026-11-01T00:00:00"),
        }
        let last_hour = if name == "offset" { "04" } else { "05" };
        assert!(
            last.starts_with(&format!("2026-11-01T{last_hour}:04:45")),
            "{name}: {last}"
        );
        let markdown = std::fs::read_to_string(directory.join("out/report.md")).unwrap();
        assert!(
            markdown.contains(&format!("time {first} to {last}")),
            "{markdown}"
        );
    }
}

#[test]
fn semicolons_decimal_commas_and_a_units_row_are_read() {
    let ivar = plain_ivar("plain_2");
    let comma = |cell: &str| cell.replace('.', ",");
    // Detected: the delimiter from the header, the decimal comma from the first rows.
    let detected = m2f_rewritten("semicolon_detected", "time;SP;OP;PV\ns;m;%;m", |_, f| {
        Some(format!(
            "{};{};{};{}",
            iso_on_first_of_november(seconds(f), ' '),
            comma(f[1]),
            comma(f[2]),
            comma(f[3])
        ))
    });
    add_to_data_table(
        &detected,
        "time = \"time\"\nr = \"SP\"\nu = \"OP\"\ny = \"PV\"\nskip_rows = 1",
    );
    assert_eq!(
        assess_m2f(&detected)["cvs"][0]["ivar"].as_f64().unwrap(),
        ivar
    );
    // y0.csv keeps the file's dialect.
    let y0 = std::fs::read_to_string(detected.join("out/y0.csv")).unwrap();
    let mut lines = y0.lines();
    assert_eq!(lines.next(), Some("time;SP;OP;PV;yhat;y0"));
    assert!(
        lines
            .nth(100)
            .unwrap()
            .split(';')
            .all(|cell| !cell.contains('.'))
    );

    // Set explicitly, with numeric time.
    let explicit = m2f_rewritten("semicolon_explicit", "t;r;u;y\ns;m;%;m", |_, f| {
        Some(
            f.iter()
                .map(|cell| comma(cell))
                .collect::<Vec<_>>()
                .join(";"),
        )
    });
    add_to_data_table(
        &explicit,
        "delimiter = \";\"\ndecimal = \",\"\nskip_rows = 1",
    );
    assert_eq!(
        assess_m2f(&explicit)["cvs"][0]["ivar"].as_f64().unwrap(),
        ivar
    );
}

#[test]
fn a_decimal_comma_read_with_a_point_names_the_setting() {
    let directory = m2f_rewritten("decimal_hint", "t;r;u;y", |_, f| {
        Some(
            f.iter()
                .map(|c| c.replace('.', ","))
                .collect::<Vec<_>>()
                .join(";"),
        )
    });
    add_to_data_table(&directory, "decimal = \".\"");
    let output = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(&output, &["is not a number", "[data] decimal = \",\""]);
}

#[test]
fn time_in_minutes_is_the_same_loop() {
    let ivar = plain_ivar("plain_3");
    // The same record with its time column, sample time and model in minutes.
    let directory = m2f_rewritten("minutes", "t,r,u,y", |_, f| {
        Some(format!("{},{},{},{}", seconds(f) / 60.0, f[1], f[2], f[3]))
    });
    let config = directory.join("m2f.toml");
    edit(
        &config,
        "sample_time = 15.0",
        "sample_time = 0.25\ntime_unit = \"min\"",
    );
    edit(
        &config,
        "den = [63.1, 1.0]",
        "den = [1.0516666666666667, 1.0]",
    );
    let report = assess_m2f(&directory);
    let minutes = report["cvs"][0]["ivar"].as_f64().unwrap();
    assert!(
        (minutes - ivar).abs() < 1e-9 * ivar,
        "{minutes} against {ivar}"
    );
    assert_eq!(report["time_unit"], "min");
    assert_eq!(report["sample_time"], 0.25);
    assert_eq!(report["time_range"]["first"], 0.0);
    let html = std::fs::read_to_string(directory.join("out/report.html")).unwrap();
    assert!(html.contains("samples at 0.25 min"));
}

/// A window without a zone on a column whose stamps carry one is read as UTC, and the
/// report says so; with the zone written, no warning.
#[test]
fn a_window_without_a_zone_on_a_zoned_column_is_warned() {
    for (name, start, warned) in [
        ("zone_missing", "start = \"2026-11-01 01:00:00\"", true),
        ("zone_given", "start = \"2026-11-01T01:00:00+01:00\"", false),
    ] {
        let directory = m2f_rewritten(name, "t,r,u,y", |_, f| {
            Some(format!(
                "{},{},{},{}",
                iso_on_first_of_november(seconds(f), 'T') + "+01:00",
                f[1],
                f[2],
                f[3]
            ))
        });
        add_to_data_table(&directory, start);
        let report = assess_m2f(&directory);
        let warnings = report["warnings"].to_string();
        assert_eq!(
            warnings.contains("has no zone"),
            warned,
            "{name}: {warnings}"
        );
    }
}
