//! The input contract of the fuzz targets as a short property test in `cargo test`: for
//! CSV files, config files, step-response tables, `discretize` arguments, small records assessed end to end and
//! output folders with whatever they held before, every input gives an `Err` with one
//! bounded line or an `Ok` with finite numbers (and keeps what nomsens did not write), and
//! never a panic. The checks are those of the fuzzers (`fuzz/src/lib.rs`); the inputs are
//! built from pieces that reach past the first parse error more often than raw bytes do.

use std::path::PathBuf;

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

#[allow(dead_code)]
#[path = "../../../fuzz/src/lib.rs"]
mod harness;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(17),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A scratch directory of this test and process.
fn scratch(test: &str) -> PathBuf {
    std::env::temp_dir().join(format!("nomsens-props-{test}-{}", std::process::id()))
}

/// Removes a test's scratch directory when the test ends, passed or failed.
struct Cleanup(PathBuf);

impl Drop for Cleanup {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// CSV cells, headers and separators, valid and not.
fn csv_piece() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "t",
        "r",
        "u",
        "y",
        "mode",
        "AUTO",
        "MAN",
        "0",
        "1",
        "-2.5",
        "1,5",
        "1e308",
        "1e309",
        "NaN",
        "inf",
        "",
        " ",
        "\"",
        "\"r\"",
        "x",
        "2026-11-01T00:00:00",
        "2026-11-01 00:00:01Z",
        "2026-02-30T00:00:00",
        ",",
        ";",
        "\t",
        "|",
        "\n",
        "\r\n",
        "\r",
        "\u{feff}",
        "é",
        "\0",
    ])
}

/// A CSV file: the reader's option byte, a usual header row and rows of pieces.
fn csv_file() -> impl Strategy<Value = Vec<u8>> {
    (
        any::<u8>(),
        prop::sample::select(vec![
            "t,r,u,y\n",
            "r;u;y;mode\n",
            "r,u,y\n",
            "",
            "y\tu\tr\n",
        ]),
        vec(csv_piece(), 0..80),
    )
        .prop_map(|(flags, header, pieces)| {
            let mut bytes = vec![flags];
            bytes.extend_from_slice(header.as_bytes());
            bytes.extend(pieces.concat().into_bytes());
            bytes
        })
}

/// A step-response table: byte 0 the loop's names for the harness, then a header of
/// channels (valid, unknown, duplicate, an index) and rows of CSV pieces.
fn step_table_file() -> impl Strategy<Value = Vec<u8>> {
    (
        any::<u8>(),
        vec(
            prop::sample::select(vec![
                "y:u", "y1:u1", "y2:u2", "y1:u2", "y:u1", "y:u2", "k", "t", "x:u", "y:", ":u",
                "y:u:z",
            ]),
            0..5,
        ),
        prop::sample::select(vec![",", ";", "\t"]),
        vec(
            prop::sample::select(vec![
                "0", "1", "2", "0.5", "-0.25", "1,5", "1e308", "inf", "NaN", "", "a", ",", ";",
                "\n", "\n",
            ]),
            0..60,
        ),
    )
        .prop_map(|(shape, header, delimiter, cells)| {
            let mut bytes = vec![shape];
            bytes.extend(header.join(delimiter).into_bytes());
            bytes.push(b'\n');
            bytes.extend(cells.concat().into_bytes());
            bytes
        })
}

/// The lines of a valid config, which [`config_file`] breaks.
const TEMPLATE: &[&str] = &[
    "sample_time = 15.0",
    "time_unit = \"s\"",
    "[data]",
    "path = \"data.csv\"",
    "start = 0.0",
    "end = \"2026-11-01T06:00:00\"",
    "mode = \"MODE\"",
    "auto = [\"AUTO\"]",
    "[model]",
    "num = [3.04]",
    "den = [63.1, 1.0]",
    "dead_time = 30.0",
    "u_offset = 1.0",
    "[nominal]",
    "source = \"dmc\"",
    "[nominal.dmc]",
    "prediction_horizon = 32",
    "control_horizon = 8",
    "cv_weight = 550.0",
    "move_suppression = 100.0",
    "weight_convention = \"linear\"",
    "[nominal.given]",
    "kind = \"t0\"",
    "num = [0.5]",
    "den = [1.0, -0.5]",
    "[assess]",
    "acf_lags = 40",
    "ivar_lower = 0.95",
    "bootstrap_replicates = 200",
    "[[loop]]",
    "name = \"a\"",
    "config = \"a.toml\"",
];

/// Values a broken config line gets.
fn toml_value() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "0",
        "-1",
        "1e308",
        "1e400",
        "nan",
        "inf",
        "-inf",
        "99999999999999999999",
        "1.5",
        "\"x\"",
        "\"\"",
        "[]",
        "[nan]",
        "[0.0]",
        "[1e308, 1e-308]",
        "true",
        "{}",
        "\"..\"",
        "\"2026-13-01T00:00:00\"",
        "1979-05-27",
        "\"discrete\"",
        "\"identify\"",
        "\"given\"",
        "\"squared\"",
        "\"min\"",
        "\"drop_segment\"",
        "4294967296",
        "\"é\"",
    ])
}

/// A config file: the template's lines, each kept, dropped, given another value or
/// doubled.
fn config_file() -> impl Strategy<Value = Vec<u8>> {
    vec((0u8..8, toml_value()), TEMPLATE.len()).prop_map(|edits| {
        let mut text = String::new();
        for (line, (edit, value)) in TEMPLATE.iter().zip(edits) {
            let key = line.split(" = ").next().unwrap_or(line);
            match edit {
                0 => {}
                1 if line.contains(" = ") => text.push_str(&format!("{key} = {value}\n")),
                2 => text.push_str(&format!("{line}\n{line}\n")),
                3 => text.push_str(&format!("{key}x = {value}\n")),
                _ => text.push_str(&format!("{line}\n")),
            }
        }
        text.into_bytes()
    })
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn csv_files_give_columns_or_a_bounded_error(file in csv_file()) {
        let dir = scratch("csv");
        let _cleanup = Cleanup(dir.clone());
        harness::check_csv(&dir, &file);
    }

    #[test]
    fn config_files_give_a_checked_config_or_a_bounded_error(file in config_file()) {
        let dir = scratch("config");
        let _cleanup = Cleanup(dir.clone());
        harness::check_config(&dir, &file);
    }

    #[test]
    fn step_tables_give_a_finite_model_or_a_bounded_error(file in step_table_file()) {
        let dir = scratch("step-table");
        let _cleanup = Cleanup(dir.clone());
        harness::check_step_table(&dir, &file);
    }

    #[test]
    fn discretize_gives_a_finite_model_or_a_bounded_error(args in vec(any::<u8>(), 0..64)) {
        harness::check_discretize(&args);
    }
}

proptest! {
    #![proptest_config(config(210))]

    /// Byte 0 of a record chooses its shape (even: 1 × 1, odd: 2 × 2), so both shapes are
    /// drawn.
    #[test]
    fn short_records_give_finite_indices_or_a_bounded_error(record in vec(any::<u8>(), 0..400)) {
        let dir = scratch("assess");
        let _cleanup = Cleanup(dir.clone());
        harness::check_assess(&dir, &record);
    }
}

/// The harness reaches whole assessments of both shapes, not only early errors: a
/// simulated-looking record under each controller kind gives a report of its shape.
#[test]
fn the_harness_reaches_whole_assessments() {
    // 2 × 2: the flags choose the controller and limits, the record is simulated. 1 × 1:
    // the fixed model and a given T0 = 0.5/(1 − 0.5 z⁻¹) (bytes 92 and 84 are 0.5 and
    // −0.5), with and without a time column.
    let inputs: [(&[u8], usize); 6] = [
        (&[1, 0x00, 250, 0x90], 2),
        (&[1, 0x01, 250, 0x90], 2),
        (&[1, 0x05, 250, 0x90], 2),
        (&[1, 0x30, 250, 0x90], 2),
        (&[0, 0x01, 250, 0x90, 0, 92, 84, 0], 1),
        (&[0, 0x05, 250, 0x90, 0, 92, 84, 0], 1),
    ];
    for (bytes, p) in inputs {
        let dir = scratch("assess-whole");
        let _cleanup = Cleanup(dir.clone());
        std::fs::create_dir_all(&dir).unwrap();
        harness::check_assess(&dir, bytes);
        let report = nomsens_files::assess::assess_config(&dir.join("config.toml"));
        assert!(
            report.as_ref().is_ok_and(|r| r.cvs.len() == p),
            "input {bytes:?}: {:?}",
            report.err().map(|e| e.to_string())
        );
    }
}

proptest! {
    #![proptest_config(config(60))]

    /// What the output folder holds before a run (user files under the outputs' names,
    /// directories, links, FIFOs, staging names, manifests true and false), with or
    /// without an earlier run, for `assess` and `assess-batch`.
    #[test]
    fn output_folders_keep_what_nomsens_did_not_write(input in vec(any::<u8>(), 0..96)) {
        let dir = scratch("output-folder");
        let _cleanup = Cleanup(dir.clone());
        harness::check_output_folder(&dir, &input);
    }
}

/// The committed seeds of the `assess_mimo` target (named `PxM-…` after their shape)
/// reach whole assessments of their shape, under each controller kind, so that the
/// target exercises the pipeline and not only the config's checks.
#[test]
fn the_multivariable_harness_reaches_whole_assessments() {
    let seeds =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/assess_mimo");
    let mut kinds = std::collections::BTreeSet::new();
    for entry in std::fs::read_dir(&seeds).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let shape: Vec<usize> = name[..3].split('x').map(|d| d.parse().unwrap()).collect();
        let dir = scratch("mimo-whole");
        let _cleanup = Cleanup(dir.clone());
        harness::check_assess_mimo(&dir, &std::fs::read(&path).unwrap());
        let report = nomsens_files::assess::assess_config(&dir.join("config.toml"));
        assert!(
            report
                .as_ref()
                .is_ok_and(|r| (r.cvs.len(), r.mvs.len()) == (shape[0], shape[1])),
            "seed {name}: {:?}",
            report.err().map(|e| e.to_string())
        );
        kinds.insert(name[4..].to_string());
    }
    for kind in ["tf-dmc", "ss-offset_free_lq", "ss-controller"] {
        assert!(kinds.contains(kind), "no seed of kind {kind}: {kinds:?}");
    }
}

/// The output-folder harness reaches successful runs, first and repeated, of both
/// commands: byte 0 chooses the command and the earlier run, nothing else is changed;
/// the folder it leaves takes one more run of the same command.
#[test]
fn the_output_folder_harness_reaches_successful_runs() {
    for (setup, outputs) in [
        (
            0x00u8,
            &[
                "report.json",
                "report.html",
                "report.md",
                "y0.csv",
                ".nomsens-files",
            ][..],
        ),
        (
            0x02,
            &[
                "report.json",
                "report.html",
                "report.md",
                "y0.csv",
                ".nomsens-files",
            ][..],
        ),
        (
            0x01,
            &[
                "summary.csv",
                "L1/report.json",
                "L1/y0.csv",
                "L1/.nomsens-files",
            ][..],
        ),
        (
            0x03,
            &[
                "summary.csv",
                "L1/report.json",
                "L1/y0.csv",
                "L1/.nomsens-files",
            ][..],
        ),
    ] {
        let dir = scratch("output-folder-runs");
        let _cleanup = Cleanup(dir.clone());
        harness::check_output_folder(&dir, &[setup, 0, 0]);
        let (inputs, out) = (dir.join("inputs"), dir.join("out"));
        if setup & 1 == 0 {
            let again = nomsens_files::assess::assess_and_write(&inputs.join("config.toml"), &out);
            assert!(
                again.is_ok(),
                "setup {setup:#x}: {:?}",
                again.err().map(|e| e.to_string())
            );
        } else {
            let again = nomsens_files::batch::run_batch(&inputs.join("batch.toml"), &out, &|_| {})
                .expect("the batch runs");
            for outcome in &again {
                assert!(
                    outcome.result.is_ok(),
                    "setup {setup:#x}: {:?}",
                    outcome.result
                );
            }
        }
        for output in outputs {
            let path = dir.join("out").join(output);
            assert!(path.is_file(), "setup {setup:#x}: no {}", path.display());
        }
    }
}
