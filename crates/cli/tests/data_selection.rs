//! Selecting the samples to assess: a manual period removed by `[data] mode` gives the
//! Ivar of the record cut by hand (each automatic segment assessed from its own start,
//! the indices pooled), a `start`/`end` window gives that of the hand-cut window, and
//! `bad_values = "drop_segment"` ends a segment at a bad cell.

mod common;

use common::*;
use serde_json::Value;

/// The M2F record with a MODE column, `MAN` on the rows in `manual`.
fn with_mode(name: &str, manual: std::ops::Range<usize>) -> std::path::PathBuf {
    let directory = m2f_rewritten(name, "t,r,u,y,MODE", |k, f| {
        let mode = if manual.contains(&k) { "MAN" } else { "AUTO" };
        Some(format!("{},{mode}", f.join(",")))
    });
    add_to_data_table(&directory, "mode = \"MODE\"\nauto = [\"AUTO\", \"CAS\"]");
    directory
}

/// The M2F record cut by hand to the rows in `keep`.
fn hand_cut(name: &str, keep: std::ops::Range<usize>) -> std::path::PathBuf {
    m2f_rewritten(name, "t,r,u,y", |k, f| {
        keep.contains(&k).then(|| f.join(","))
    })
}

fn ivar(report: &Value) -> f64 {
    report["cvs"][0]["ivar"].as_f64().unwrap()
}

const N_ROWS: usize = 1220;

#[test]
fn a_manual_start_is_the_record_after_it() {
    let mode = with_mode("mode_start", 0..300);
    let report = assess_m2f(&mode);
    let cut = assess_m2f(&hand_cut("mode_start_cut", 300..N_ROWS));
    assert_eq!(ivar(&report), ivar(&cut));
    assert_eq!(report["cvs"][0]["acf_y"], cut["cvs"][0]["acf_y"]);
    let quality = &report["data_quality"];
    assert_eq!(quality["segments"], 1);
    assert_eq!(quality["segments_dropped"], 0);
    assert_eq!(quality["samples_used"], N_ROWS - 300);
    assert_eq!(report["time_range"]["first"], 4500.0);
    // y0.csv holds the assessed rows only.
    let y0 = std::fs::read_to_string(mode.join("out/y0.csv")).unwrap();
    assert_eq!(y0.lines().count(), 1 + N_ROWS - 300);
}

#[test]
fn a_manual_period_in_the_middle_pools_the_two_pieces() {
    let report = assess_m2f(&with_mode("mode_middle", 400..700));
    let quality = &report["data_quality"];
    assert_eq!(quality["segments"], 2);
    assert_eq!(quality["samples_used"], N_ROWS - 300);
    // The pooled Ivar from the y0.csv of each hand-cut piece, each assessed from its
    // own start: population variances over the pooled samples.
    let (mut measured, mut nominal) = (Vec::new(), Vec::new());
    for (name, keep) in [("mode_middle_a", 0..400), ("mode_middle_b", 700..N_ROWS)] {
        let piece = hand_cut(name, keep);
        assess_m2f(&piece);
        let table = read_csv(&piece.join("out/y0.csv"));
        let (r, y, y0) = (
            column(&table, "r"),
            column(&table, "y"),
            column(&table, "y0"),
        );
        measured.extend(y.iter().zip(r).map(|(y, r)| y - r));
        nominal.extend(y0.iter().zip(r).map(|(y0, r)| y0 - r));
    }
    let expected = population_variance(&measured) / population_variance(&nominal);
    let pooled = ivar(&report);
    assert!(
        (pooled - expected).abs() < 1e-12 * expected,
        "{pooled} against {expected}"
    );
    // Different from treating the record as one: the second piece restarts.
    assert_eq!(report["cvs"][0]["acf_y"][0], 1.0);
}

#[test]
fn short_automatic_segments_are_dropped_and_counted() {
    // AUTO on 0..100 (shorter than 4·acf_lags = 160), manual 100..200, AUTO after.
    let report = assess_m2f(&with_mode("mode_short", 100..200));
    let cut = assess_m2f(&hand_cut("mode_short_cut", 200..N_ROWS));
    assert_eq!(ivar(&report), ivar(&cut));
    assert_eq!(report["data_quality"]["segments"], 1);
    assert_eq!(report["data_quality"]["segments_dropped"], 1);
    let warnings = report["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("dropped")),
        "{warnings:?}"
    );
}

#[test]
fn a_window_is_the_hand_cut_window() {
    let window = m2f_rewritten("window", "t,r,u,y", |_, f| Some(f.join(",")));
    // Rows 300..=1000 at 15 s.
    add_to_data_table(&window, "start = 4500\nend = 15000.0");
    let report = assess_m2f(&window);
    let cut = assess_m2f(&hand_cut("window_cut", 300..1001));
    assert_eq!(ivar(&report), ivar(&cut));
    assert_eq!(report["data_quality"]["samples_used"], 701);
    assert_eq!(report["time_range"]["last"], 15000.0);

    // The same window in date-times on an ISO record, as a string and as a TOML
    // date-time.
    for (name, bounds) in [
        (
            "window_iso_text",
            "start = \"2026-11-01T01:15:00\"\nend = \"2026-11-01 04:10:00\"",
        ),
        (
            "window_iso_toml",
            "start = 2026-11-01T01:15:00\nend = 2026-11-01T04:10:00",
        ),
    ] {
        let iso = m2f_rewritten(name, "t,r,u,y", |_, f| {
            let t: f64 = f[0].parse().unwrap();
            Some(format!(
                "{},{},{},{}",
                iso_on_first_of_november(t, 'T'),
                f[1],
                f[2],
                f[3]
            ))
        });
        add_to_data_table(&iso, bounds);
        let report = assess_m2f(&iso);
        assert_eq!(ivar(&report), ivar(&cut), "{name}");
        assert_eq!(report["time_range"]["first"], "2026-11-01T01:15:00");
        assert_eq!(report["time_range"]["last"], "2026-11-01T04:10:00");
    }
}

#[test]
fn a_bad_cell_ends_the_segment_with_drop_segment() {
    let directory = m2f_rewritten("drop_segment", "t,r,u,y", |k, f| {
        Some(if k == 399 {
            format!("{},{},,{}", f[0], f[1], f[3])
        } else if k == 400 {
            format!("{},NaN,{},{}", f[0], f[2], f[3])
        } else {
            f.join(",")
        })
    });
    // The default is an error naming the line and the column.
    let output = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(&output, &["data.csv line 401, column \"u\"", "empty cell"]);
    add_to_data_table(&directory, "bad_values = \"drop_segment\"");
    let report = assess_m2f(&directory);
    assert_eq!(report["data_quality"]["segments"], 2);
    assert_eq!(report["data_quality"]["samples_used"], N_ROWS - 2);
    // As the two pieces around the bad rows, each from its own start.
    let mode = assess_m2f(&with_mode("drop_segment_mode", 399..401));
    assert_eq!(ivar(&report), ivar(&mode));
}

/// Several `[[data.exclude]]` periods remove their rows as a mode column would: the same
/// segments, the same report.
#[test]
fn exclusion_periods_are_the_mode_columns_manual_periods() {
    // Rows 200..=299 and 700..=799 (t = 15 k s), appended as tables at the config's end.
    let excluded = m2f_rewritten("exclude", "t,r,u,y", |_, f| Some(f.join(",")));
    let config = excluded.join("m2f.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(
        &config,
        format!("{text}\n[[data.exclude]]\nstart = 3000.0\nend = 4485.0\n\n[[data.exclude]]\nstart = 10500.0\nend = 11985.0\n"),
    )
    .unwrap();
    let report = assess_m2f(&excluded);
    let manual = |k: usize| (200..300).contains(&k) || (700..800).contains(&k);
    let mode = m2f_rewritten("exclude_mode", "t,r,u,y,MODE", |k, f| {
        Some(format!(
            "{},{}",
            f.join(","),
            if manual(k) { "MAN" } else { "AUTO" }
        ))
    });
    add_to_data_table(&mode, "mode = \"MODE\"");
    let by_mode = assess_m2f(&mode);
    assert_eq!(report["data_quality"]["segments"], 3);
    assert_eq!(report["data_quality"]["samples_used"], N_ROWS - 200);
    assert_eq!(report["cvs"], by_mode["cvs"]);
    let y0 = std::fs::read_to_string(excluded.join("out/y0.csv")).unwrap();
    assert_eq!(y0.lines().count(), 1 + N_ROWS - 200);
}
