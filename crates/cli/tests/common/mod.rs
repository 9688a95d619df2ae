//! Helpers shared by the integration tests: run the binary, make scratch copies of the
//! shipped example, read its outputs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The workspace's `examples/` directory.
pub fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// Runs `nomsens` with `args` from `directory`.
pub fn nomsens_in(directory: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nomsens"))
        .args(args)
        .current_dir(directory)
        .output()
        .expect("the nomsens binary runs")
}

/// Runs `nomsens` with `args` from the crate directory.
pub fn nomsens(args: &[&str]) -> Output {
    nomsens_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// The stderr of a run, as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The stdout of a run, as text.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A fresh, empty scratch directory named after the test.
pub fn scratch(name: &str) -> PathBuf {
    let directory = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("nomsens-cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&directory);
    std::fs::create_dir_all(&directory).expect("scratch directory");
    directory
}

/// A scratch copy of the M2F example (data.csv, nominal.csv, m2f.toml, m2f-identify.toml).
pub fn m2f_copy(name: &str) -> PathBuf {
    let directory = scratch(name);
    for file in ["data.csv", "nominal.csv", "m2f.toml", "m2f-identify.toml"] {
        std::fs::copy(examples_dir().join("m2f").join(file), directory.join(file))
            .expect("copy of the example");
    }
    directory
}

/// Replaces `from` by `to` in `file` (which must contain it).
pub fn edit(file: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(file).expect("readable file");
    assert!(
        text.contains(from),
        "{} does not contain {from:?}",
        file.display()
    );
    std::fs::write(file, text.replacen(from, to, 1)).expect("writable file");
}

/// Replaces line `line` (1-based) of `file`.
pub fn replace_line(file: &Path, line: usize, with: &str) {
    let text = std::fs::read_to_string(file).expect("readable file");
    let mut lines: Vec<&str> = text.lines().collect();
    lines[line - 1] = with;
    std::fs::write(file, lines.join("\n") + "\n").expect("writable file");
}

/// Asserts that a run failed with exit code 2 and a one-line message containing every
/// fragment, and returns the message.
#[track_caller]
pub fn assert_user_error(output: &Output, fragments: &[&str]) -> String {
    let message = stderr(output);
    assert_eq!(
        output.status.code(),
        Some(2),
        "expected exit code 2, stderr: {message}"
    );
    assert!(
        message.starts_with("nomsens: error: "),
        "message: {message}"
    );
    assert_eq!(message.trim_end().lines().count(), 1, "one line: {message}");
    for fragment in fragments {
        assert!(
            message.contains(fragment),
            "message lacks {fragment:?}: {message}"
        );
    }
    message
}

/// Reads a numeric CSV with a header into (headers, columns).
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("readable CSV");
    let mut lines = text.lines();
    let headers: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let mut columns = vec![Vec::new(); headers.len()];
    for line in lines {
        for (column, cell) in columns.iter_mut().zip(line.split(',')) {
            column.push(cell.parse::<f64>().expect("numeric cell"));
        }
    }
    (headers, columns)
}

/// The column `name` of a CSV read by [`read_csv`].
pub fn column<'a>(table: &'a (Vec<String>, Vec<Vec<f64>>), name: &str) -> &'a [f64] {
    let index = table
        .0
        .iter()
        .position(|h| h == name)
        .expect("column present");
    &table.1[index]
}

/// The population variance (divide by n).
pub fn population_variance(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64
}

/// Asserts that `out` holds no file: never a partial report that looks complete.
#[track_caller]
pub fn assert_no_output(out: &Path) {
    if let Ok(entries) = std::fs::read_dir(out) {
        let names: Vec<String> = entries
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names.is_empty(),
            "{} holds {names:?} after an error",
            out.display()
        );
    }
}

/// The 1-based number of the first line of `file` containing `needle`.
pub fn line_containing(file: &Path, needle: &str) -> usize {
    let text = std::fs::read_to_string(file).expect("readable file");
    text.lines()
        .position(|line| line.contains(needle))
        .unwrap_or_else(|| panic!("{} has no line with {needle:?}", file.display()))
        + 1
}

/// Runs `nomsens` with `args` from `directory` under a wall-clock limit of `seconds` and
/// an address-space limit of 4 GiB (`ulimit -v`), so that a hang or a runaway allocation
/// shows as a failed run (timeout's exit 124, or an abort) instead of stalling the suite.
pub fn nomsens_guarded(directory: &Path, args: &[&str], seconds: u32) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 4194304; exec timeout {seconds} \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_nomsens"))
        .args(args)
        .current_dir(directory)
        .output()
        .expect("sh runs")
}

/// The contract for any input: either exit 2 with one bounded line on stderr, or success
/// with a `report.json` in `out` (when given) whose every number is finite. Never a panic
/// (101), an abort, a kill or a time-out. Returns the exit code.
#[track_caller]
pub fn assert_contract(output: &Output, out: Option<&Path>) -> i32 {
    let message = stderr(output);
    match output.status.code() {
        Some(2) => {
            assert!(
                message.starts_with("nomsens: error: "),
                "message: {message}"
            );
            assert_eq!(message.trim_end().lines().count(), 1, "one line: {message}");
            assert!(
                message.len() < 600,
                "a bounded message, got {} bytes: {}",
                message.len(),
                &message[..message.len().min(600)]
            );
            2
        }
        Some(0) => {
            if let Some(out) = out {
                let text = std::fs::read_to_string(out.join("report.json")).expect("report.json");
                let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
                assert_finite(&json, "report");
            }
            0
        }
        other => panic!("exit {other:?} (a crash, an abort or a time-out); stderr: {message}"),
    }
}

/// Asserts that every number in `value` is finite (serde_json writes NaN as null, so a
/// non-finite index would show as a null where a number belongs: those keys are checked
/// by the tests that need them).
#[track_caller]
pub fn assert_finite(value: &serde_json::Value, at: &str) {
    match value {
        serde_json::Value::Number(n) => {
            assert!(n.as_f64().is_some_and(f64::is_finite), "{at} = {n}")
        }
        serde_json::Value::Array(items) => {
            for (index, item) in items.iter().enumerate() {
                assert_finite(item, &format!("{at}[{index}]"));
            }
        }
        serde_json::Value::Object(map) => {
            for (key, item) in map {
                assert_finite(item, &format!("{at}.{key}"));
            }
        }
        _ => {}
    }
}

/// A checksum of every file below `directory` (name and contents), to show that a run
/// left its inputs untouched.
pub fn checksums(directory: &Path) -> Vec<(String, u64)> {
    use std::hash::{Hash, Hasher};
    let mut sums: Vec<(String, u64)> = std::fs::read_dir(directory)
        .expect("readable directory")
        .filter_map(|entry| {
            let path = entry.ok()?.path();
            let bytes = std::fs::read(&path).ok()?;
            let mut hasher = std::collections::hash_map::DefaultHasher::new();
            bytes.hash(&mut hasher);
            Some((
                path.file_name()?.to_string_lossy().into_owned(),
                hasher.finish(),
            ))
        })
        .collect();
    sums.sort();
    sums
}

/// Writes `data.csv` with columns r, u, y into `directory` (Rust's shortest round-trip
/// formatting, so the values read back are the ones written).
pub fn write_loop_csv(directory: &Path, r: &[f64], u: &[f64], y: &[f64]) {
    use std::fmt::Write as _;
    let mut csv = String::from("r,u,y\n");
    for k in 0..r.len() {
        let _ = writeln!(csv, "{},{},{}", r[k], u[k], y[k]);
    }
    std::fs::write(directory.join("data.csv"), csv).expect("writable data.csv");
}

/// `report.json` of a run into `out`, parsed.
pub fn report_json(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("JSON")
}

/// A scratch copy of the M2F example without its base case (so that cut records can be
/// assessed too), whose `data.csv` is rewritten: `header` replaces the header row, and
/// `row(k, fields)` each data row `k` (0-based) from its fields t, r, u, y; `None` drops
/// the row.
pub fn m2f_rewritten(
    name: &str,
    header: &str,
    row: impl Fn(usize, &[&str]) -> Option<String>,
) -> PathBuf {
    let directory = m2f_copy(name);
    let config = directory.join("m2f.toml");
    let text = std::fs::read_to_string(&config).expect("config");
    let text: Vec<&str> = text
        .lines()
        .filter(|line| !line.starts_with("base ="))
        .collect();
    std::fs::write(&config, text.join("\n") + "\n").expect("config written");
    let data = directory.join("data.csv");
    let text = std::fs::read_to_string(&data).expect("data");
    let mut out = String::from(header);
    out.push('\n');
    for (k, line) in text.lines().skip(1).enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if let Some(line) = row(k, &fields) {
            out.push_str(&line);
            out.push('\n');
        }
    }
    std::fs::write(&data, out).expect("data written");
    directory
}

/// Adds `lines` to the `[data]` table of `directory/m2f.toml`.
pub fn add_to_data_table(directory: &Path, lines: &str) {
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        &format!("path = \"data.csv\"\n{lines}"),
    );
}

/// Assesses `directory/m2f.toml` into `directory/out` and returns report.json; panics
/// with stderr when the run fails.
#[track_caller]
pub fn assess_m2f(directory: &Path) -> serde_json::Value {
    let output = nomsens_in(directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(output.status.success(), "stderr: {}", stderr(&output));
    let text = std::fs::read_to_string(directory.join("out/report.json")).expect("report");
    serde_json::from_str(&text).expect("JSON")
}

/// Seconds since 1970 of 2026-11-01T00:00:00, the start of the ISO records of the tests.
pub const ISO_ORIGIN: i64 = 1_793_491_200;

/// `seconds` after 2026-11-01T00:00:00 (within that day) as `2026-11-01Thh:mm:ss`.
pub fn iso_on_first_of_november(seconds: f64, separator: char) -> String {
    let whole = seconds.floor() as i64;
    let fraction = seconds - whole as f64;
    let day = 1 + whole / 86_400;
    let in_day = whole % 86_400;
    let mut text = format!(
        "2026-11-{day:02}{separator}{:02}:{:02}:{:02}",
        in_day / 3600,
        in_day % 3600 / 60,
        in_day % 60
    );
    if fraction > 0.0 {
        text.push_str(&format!("{:.3}", fraction)[1..]);
    }
    text
}

/// The bound on |y0 − y_nominal| that the reduction of a SISO DMC's S0 allows for residuals
/// y − ŷ of at most `max_residual`: e·‖h‖₁·max|y − ŷ|, e the distance of the nominal loop's
/// S0 from the law that runs (`NominalLoop::output_sensitivity_error`), ‖h‖₁ its impulse
/// response's ℓ1 norm. The controller is built without preview, as `source = "dmc"` builds
/// it for S0.
pub fn dmc_s0_bound(
    config: &nomsens_mpc::DmcConfig,
    model: &nomsens_lti::DiscreteTf,
    max_residual: f64,
) -> f64 {
    let config = nomsens_mpc::DmcConfig {
        preview: false,
        ..config.clone()
    };
    let nominal = nomsens_mpc::MimoDmc::siso(config, model)
        .unwrap()
        .nominal_loop()
        .unwrap();
    let s0 = nominal.output_sensitivity();
    let l1: f64 = s0.impulse(20_000).unwrap().iter().map(|v| v.abs()).sum();
    nominal.output_sensitivity_error() * l1 * max_residual
}

/// The Wood–Berry tests' multivariable DMC tuning: P = 30, M = 5, N settled to 1e-3, CV
/// weights 1 and 2, move suppressions 2 and 3 (linear), the plain bias, unconstrained; the
/// config `[nominal.dmc]` that the tests write spells the same.
pub fn wood_berry_dmc_config() -> nomsens_mpc::MimoDmcConfig {
    nomsens_mpc::MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: nomsens_mpc::ModelHorizon::Settled,
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 2.0],
        move_suppressions: vec![2.0, 3.0],
        weight_convention: nomsens_mpc::WeightConvention::Linear,
        estimator: nomsens_mpc::MimoEstimator::Bias,
        preview: false,
        constraints: None,
    }
}
