//! The fuzz harness of nomsens: one `check_*` function per entry point of the front ends'
//! libraries (`nomsens-files`, `nomsens-config`, `nomsens-pipeline`), each feeding it one
//! input and asserting the contract every input must keep:
//! an `Err` whose message is one non-empty line of at most [`MAX_MESSAGE_CHARS`]
//! characters, or an `Ok` whose numbers are finite. A broken contract is a panic, which
//! libFuzzer records as a crash and `cargo test` as a failure.
//!
//! The fuzz targets in `fuzz_targets/` call these functions, and so do the tests in
//! `crates/cli/tests/fuzz_regressions.rs` and `input_properties.rs`, which include this
//! file with `#[path]` (the fuzz crate is outside the workspace), so that the contract is
//! written once. It therefore uses nothing but `std` and those three crates.
//!
//! The entry points take paths, so each input is written to a file in a scratch
//! directory first (a tmpfs one under the fuzzers: `/dev/shm`).
//!
//! Two targets build structured inputs in modules of their own: `assess_mimo`
//! ([`check_assess_mimo`]: multivariable configs with their lists, offsets, limits, `d`
//! and controllers chosen by the bytes) and `output_folder` ([`check_output_folder`]: what
//! the output folder holds before a run, and that the run keeps what nomsens did not
//! write).

use std::fmt::Write as _;
use std::path::Path;

use nomsens_config::{Config, ModelSource, NominalConfig, TimePoint};
use nomsens_files::Error;
use nomsens_files::data::{
    BadValues, ColumnKind, ColumnRequest, CsvOptions, TimeCheck, read_columns_with,
};
use nomsens_files::load::{read_config, read_manifest};
use nomsens_pipeline::{ModelSpec, Report};

mod mimo;
mod output_folder;
mod step_table;

pub use mimo::check_assess_mimo;
pub use output_folder::check_output_folder;
pub use step_table::check_step_table;

/// The longest error message accepted, in characters.
///
/// The longest messages by design are near 400 characters with a short path: a bad time
/// stamp names the column and the cell (each cut to 40 characters), three example
/// date-times and a `skip_rows` hint. What must not happen is a message that grows with
/// the input (a whole cell, a whole header row, a number written out in 300 digits).
pub const MAX_MESSAGE_CHARS: usize = 600;

/// Asserts that `error`'s message is one non-empty line of at most [`MAX_MESSAGE_CHARS`].
#[track_caller]
pub fn assert_bounded(error: &Error) {
    let message = error.to_string();
    let chars = message.chars().count();
    assert!(
        chars > 0 && chars <= MAX_MESSAGE_CHARS,
        "message of {chars} characters (at most {MAX_MESSAGE_CHARS}): {message:?}"
    );
    assert!(
        !message.contains(['\n', '\r']),
        "message on more than one line: {message:?}"
    );
}

/// Asserts that every value is finite.
#[track_caller]
pub(crate) fn assert_finite(what: &str, values: &[f64]) {
    if let Some(value) = values.iter().find(|v| !v.is_finite()) {
        panic!("{what} holds {value} in an Ok result");
    }
}

/// Writes `contents` to `scratch/name`, creating `scratch`; returns the file's path.
pub fn write_scratch(scratch: &Path, name: &str, contents: &[u8]) -> std::path::PathBuf {
    std::fs::create_dir_all(scratch).expect("create the scratch directory");
    let path = scratch.join(name);
    std::fs::write(&path, contents).expect("write a scratch file");
    path
}

/// Reads fuzz bytes as the choices of a structured input; past the end every read is 0.
#[derive(Debug)]
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// Whether every byte has been read.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next byte.
    pub fn byte(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&first, rest)) => {
                self.data = rest;
                first
            }
            None => 0,
        }
    }

    /// A number: mostly small multiples of 1/8, sometimes raw bits (any NaN, infinity or
    /// subnormal) or one of the values that break numerics.
    pub fn float(&mut self) -> f64 {
        const SPECIAL: [f64; 16] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e308,
            -1e308,
            1e-300,
            1e154,
            1e15,
            0.0,
            -0.0,
            1.0 - f64::EPSILON,
            1.0 + f64::EPSILON,
        ];
        match self.byte() {
            tag @ 0..=175 => (f64::from(tag) - 88.0) / 8.0,
            176..=239 => {
                let mut bits = [0u8; 8];
                for byte in &mut bits {
                    *byte = self.byte();
                }
                f64::from_le_bytes(bits)
            }
            tag => SPECIAL[usize::from(tag - 240)],
        }
    }

    /// The rest of the bytes.
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.data)
    }
}

/// A float as TOML writes it (`nan`, `inf`, `-inf` or a number with a point or exponent).
pub fn toml_float(value: f64) -> String {
    if value.is_nan() {
        "nan".to_string()
    } else if value.is_infinite() {
        if value > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{value:?}")
    }
}

/// A float as a CSV cell: Rust's shortest round-trip form (`NaN`, `inf` when not finite).
fn csv_float(value: f64) -> String {
    format!("{value:?}")
}

/// Target `csv_columns`: the first byte chooses the reader's options, the rest is the file.
pub fn check_csv(scratch: &Path, data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let flags = bytes.byte();
    let options = CsvOptions {
        delimiter: [None, Some(b','), Some(b';'), Some(b'\t')][usize::from(flags & 3)],
        decimal: [None, Some(b'.'), Some(b','), None][usize::from((flags >> 2) & 3)],
        skip_rows: usize::from((flags >> 4) & 1),
        bad_values: if flags & 0x20 != 0 {
            BadValues::DropSegment
        } else {
            BadValues::Error
        },
    };
    let time_check = (flags & 0x40 != 0).then_some(TimeCheck {
        column: 0,
        sample_time: 1.0,
        unit: "s",
    });
    let keep_raw = flags & 0x80 != 0;
    let mut requests = vec![ColumnRequest {
        required: false,
        kind: ColumnKind::Time { unit_seconds: 1.0 },
        ..ColumnRequest::required("t", "the time", "[data] time")
    }];
    for (header, role) in [
        ("r", "the set-point r"),
        ("u", "the input u"),
        ("y", "the output y"),
    ] {
        requests.push(ColumnRequest::required(
            header,
            role,
            &format!("[data] {header}"),
        ));
    }
    requests.push(ColumnRequest {
        required: false,
        kind: ColumnKind::Flag {
            accepted: vec!["AUTO".to_string(), "CAS".to_string()],
        },
        ..ColumnRequest::required("mode", "the mode", "[data] mode")
    });

    let path = write_scratch(scratch, "data.csv", bytes.rest());
    let columns = match read_columns_with(&path, &requests, time_check, keep_raw, &options) {
        Ok(columns) => columns,
        Err(error) => return assert_bounded(&error),
    };
    assert_eq!(
        columns.columns.len(),
        requests.len(),
        "one entry per request"
    );
    for (request, column) in requests.iter().zip(&columns.columns) {
        let Some((_, values)) = column else {
            assert!(
                !request.required,
                "required column {} absent in Ok",
                request.header
            );
            continue;
        };
        assert_eq!(
            values.len(),
            columns.n_rows,
            "column {} length",
            request.header
        );
        match &request.kind {
            ColumnKind::Number if options.bad_values == BadValues::DropSegment => {
                let bad = values.iter().find(|v| v.is_infinite());
                assert!(bad.is_none(), "column {} holds {bad:?}", request.header);
            }
            ColumnKind::Number | ColumnKind::Time { .. } => {
                assert_finite(&request.header, values);
            }
            ColumnKind::Flag { .. } => {
                let bad = values.iter().find(|&&v| v != 0.0 && v != 1.0);
                assert!(bad.is_none(), "mode flag {bad:?}");
            }
        }
    }
    if let Some(raw) = &columns.raw {
        assert_eq!(raw.n_rows(), columns.n_rows, "raw records per data row");
        let _ = raw.header();
        let mut seen = 0;
        raw.for_each_batch(1024, |rows| {
            seen += rows.len();
            Ok(())
        })
        .expect("the records read again");
        assert_eq!(seen, raw.n_rows(), "records repeated per data row");
    }
}

/// Asserts that a checked config holds only finite numbers where numbers are computed.
fn assert_config_finite(config: &Config) {
    assert!(
        config.sample_time.is_finite() && config.sample_time > 0.0,
        "sample_time {}",
        config.sample_time
    );
    for offsets in [&config.u_offset, &config.y_offset].into_iter().flatten() {
        assert_finite("model offsets", offsets);
    }
    match &config.model {
        ModelSource::Given(ModelSpec::StateSpace { a, b, c, d }) => {
            for (name, m) in [
                ("model.a", a),
                ("model.b", b),
                ("model.c", c),
                ("model.d", d),
            ] {
                assert_finite(name, m.as_slice());
            }
        }
        ModelSource::Given(ModelSpec::Transfer { elements, .. }) => {
            for element in elements.iter().flatten() {
                assert_finite("model.num", &element.num);
                assert_finite("model.den", &element.den);
                assert_finite("model.dead_time", &[element.dead_time]);
            }
        }
        // The numbers are the table's, read and checked by the front end.
        ModelSource::Given(ModelSpec::StepResponse { steps, .. }) => {
            for s in steps.iter().flatten() {
                assert_finite("model.step_response", s);
            }
        }
        ModelSource::StepResponse(_) => {}
    }
    if let NominalConfig::Given(given) = &config.nominal {
        assert_finite("nominal.given.num", &given.num);
        assert_finite("nominal.given.den", &given.den);
    }
    if let Some(limits) = &config.limits {
        for (lo, hi) in limits.u_min.iter().zip(&limits.u_max) {
            assert!(
                !lo.is_nan() && !hi.is_nan() && lo <= hi,
                "limits [{lo}, {hi}]"
            );
        }
    }
    let spec = config.settings.spec();
    assert_finite(
        "assess thresholds",
        &[spec.ivar_lower, spec.ivar_upper, spec.confidence],
    );
    for point in [config.data.selection.start, config.data.selection.end]
        .into_iter()
        .flatten()
    {
        let value = match point {
            TimePoint::Number(value) => value,
            TimePoint::DateTime { seconds, .. } => seconds,
        };
        assert_finite("data.start/end", &[value]);
    }
}

/// Target `config`: the bytes are a config file, read as an assessment config and as a
/// batch manifest.
pub fn check_config(scratch: &Path, data: &[u8]) {
    let path = write_scratch(scratch, "config.toml", data);
    match read_config(&path) {
        Ok(config) => assert_config_finite(&config),
        Err(error) => assert_bounded(&error),
    }
    match read_manifest(&path) {
        Ok(entries) => {
            assert!(!entries.is_empty(), "an Ok manifest without loops");
            for entry in &entries {
                let usable = !entry.name.is_empty()
                    && !entry.name.contains(['/', '\\'])
                    && entry.name != "."
                    && entry.name != "..";
                assert!(usable, "loop name {:?} in an Ok manifest", entry.name);
            }
        }
        Err(error) => assert_bounded(&error),
    }
}

/// Target `discretize`: coefficient vectors (0–5 numerator and 0–5 denominator
/// coefficients), a dead time and a sample time.
pub fn check_discretize(data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let lengths = bytes.byte();
    let num: Vec<f64> = (0..lengths % 6).map(|_| bytes.float()).collect();
    let den: Vec<f64> = (0..(lengths / 6) % 6).map(|_| bytes.float()).collect();
    let dead_time = bytes.float();
    let sample_time = bytes.float();
    match nomsens_pipeline::discretize(&num, &den, dead_time, sample_time) {
        Ok(model) => {
            assert_finite("num", &model.tf.num);
            assert_finite("den", &model.tf.den);
            assert!(
                !model.tf.num.is_empty() && !model.tf.den.is_empty(),
                "empty polynomial"
            );
            assert_finite("sample_time", &[model.tf.sample_time]);
            assert_finite("dc_gain", &[model.dc_gain.unwrap_or(0.0)]);
        }
        Err(source) => assert_bounded(&Error::Pipeline {
            path: "nomsens discretize".into(),
            source,
        }),
    }
}

/// Target `assess`: byte 0 chooses the loop's shape: even, a 1 × 1 loop
/// ([`check_assess_1x1`] of the rest); odd, a 2 × 2 one ([`check_assess_2x2`]). Both go
/// through the one pipeline and are held to the one contract.
pub fn check_assess(scratch: &Path, data: &[u8]) {
    match data.split_first() {
        Some((shape, rest)) if shape & 1 == 1 => check_assess_2x2(scratch, rest),
        Some((_, rest)) => check_assess_1x1(scratch, rest),
        None => check_assess_1x1(scratch, data),
    }
}

/// The 1 × 1 form of target `assess`: a short record (up to 400 samples of r, u, y; values from the bytes,
/// then a deterministic step test once they run out) and a small config around it
/// (nominal source, model, bad-value handling, time and mode columns, ACF lags chosen by
/// the first bytes), assessed end to end.
pub fn check_assess_1x1(scratch: &Path, data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let flags = bytes.byte();
    let n_samples = usize::from(bytes.byte()) + usize::from(bytes.byte() & 0x90);
    let acf_lags = [1, 2, 5, 10][usize::from((flags >> 4) & 3)];
    let given = flags & 1 != 0;
    let drop_segment = flags & 2 != 0;
    let with_time = flags & 4 != 0;
    let discrete = flags & 8 != 0;
    let with_mode = flags & 0x40 != 0;
    let with_offsets = flags & 0x80 != 0;

    let mut config = String::from("sample_time = 1.0\n[data]\npath = \"data.csv\"\n");
    if drop_segment {
        config.push_str("bad_values = \"drop_segment\"\n");
    }
    if with_mode {
        config.push_str("mode = \"mode\"\n");
    }
    let fuzzed_model = bytes.byte() >= 128;
    let (num, den, dead_time) = match (fuzzed_model, discrete) {
        (false, false) => (vec![3.04], vec![63.1, 1.0], 0.0),
        (false, true) => (vec![0.0, 0.5], vec![1.0, -0.8], 1.0),
        (true, false) => (
            vec![bytes.float()],
            vec![bytes.float(), 1.0],
            f64::from(bytes.byte() % 4),
        ),
        (true, true) => (
            vec![0.0, bytes.float()],
            vec![1.0, bytes.float()],
            f64::from(bytes.byte() % 4),
        ),
    };
    let list = |values: &[f64]| {
        values
            .iter()
            .map(|&v| toml_float(v))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        config,
        "[model]\nnum = [{}]\nden = [{}]\ndead_time = {}",
        list(&num),
        list(&den),
        toml_float(dead_time)
    );
    if discrete {
        config.push_str("domain = \"discrete\"\n");
    }
    if with_offsets {
        let _ = writeln!(
            config,
            "u_offset = {}\ny_offset = {}",
            toml_float(bytes.float()),
            toml_float(bytes.float())
        );
    }
    if given {
        let _ = writeln!(
            config,
            "[nominal]\nsource = \"given\"\n[nominal.given]\nkind = \"t0\"\nnum = [{}]\nden = [1.0, {}]\ndelay = {}",
            toml_float(bytes.float()),
            toml_float(bytes.float()),
            bytes.byte() % 4
        );
    } else {
        let prediction = 1 + usize::from(bytes.byte() % 16);
        let control = 1 + usize::from(bytes.byte()) % prediction;
        let _ = writeln!(
            config,
            "[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = {prediction}\ncontrol_horizon = {control}\nmodel_horizon = {}\ncv_weight = 1.0\nmove_suppression = {}\nweight_convention = \"linear\"",
            prediction + usize::from(bytes.byte() % 32),
            toml_float(bytes.float())
        );
    }
    let _ = writeln!(
        config,
        "[assess]\nacf_lags = {acf_lags}\nbootstrap_replicates = {}",
        nomsens_assess_min_replicates()
    );

    let mut csv = String::new();
    csv.push_str(if with_time { "t,r,u,y" } else { "r,u,y" });
    csv.push_str(if with_mode { ",mode\n" } else { "\n" });
    let (mut u_state, mut y_state) = (0.0f64, 0.0f64);
    for k in 0..n_samples {
        let r = if (k / 50) % 2 == 1 { 1.0 } else { 0.0 };
        let (r, u, y) = if bytes.is_empty() {
            u_state = 0.9 * u_state + 0.5 * (r - y_state);
            y_state = 0.8 * y_state + 0.2 * u_state;
            (r, u_state, y_state)
        } else {
            (bytes.float(), bytes.float(), bytes.float())
        };
        if with_time {
            let _ = write!(csv, "{k},");
        }
        let _ = write!(csv, "{},{},{}", csv_float(r), csv_float(u), csv_float(y));
        if with_mode {
            csv.push_str(if k % 97 == 96 { ",MAN" } else { ",AUTO" });
        }
        csv.push('\n');
    }
    write_scratch(scratch, "data.csv", csv.as_bytes());
    let config_path = write_scratch(scratch, "config.toml", config.as_bytes());
    match nomsens_files::assess::assess_config(&config_path) {
        Ok(report) => assert_report_finite(&report),
        Err(error) => assert_bounded(&error),
    }
}

/// The 2 × 2 form of target `assess`: a continuous transfer matrix (fuzzed gains, time
/// constants and dead times, or Wood–Berry) under a multivariable DMC with lists or a
/// given PI controller per loop, optional MV limits, and a record that is fuzzed or a
/// simulated-looking one, assessed end to end.
pub fn check_assess_2x2(scratch: &Path, data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let flags = bytes.byte();
    let n_samples = usize::from(bytes.byte()) + usize::from(bytes.byte() & 0x90);
    let acf_lags = [1, 2, 5, 10][usize::from((flags >> 4) & 3)];
    let dmc = flags & 1 != 0;
    let fuzzed_model = flags & 2 != 0;
    let limits = flags & 4 != 0;
    let with_offsets = flags & 8 != 0;
    // Otherwise a tuning that stabilises Wood–Berry, so that whole assessments are reached.
    let fuzzed_tuning = flags & 0x40 != 0;
    let tuning = |bytes: &mut Bytes<'_>, fixed: f64| {
        if fuzzed_tuning { bytes.float() } else { fixed }
    };

    let mut config = String::from(
        "sample_time = 1.0\n[data]\npath = \"data.csv\"\nr = [\"r1\", \"r2\"]\nu = [\"u1\", \"u2\"]\ny = [\"y1\", \"y2\"]\n",
    );
    let wood_berry = [
        (12.8, 16.7, 1.0),
        (-18.9, 21.0, 3.0),
        (6.6, 10.9, 7.0),
        (-19.4, 14.4, 3.0),
    ];
    let elements: Vec<(f64, f64, f64)> = wood_berry
        .iter()
        .map(|&element| {
            if fuzzed_model {
                (bytes.float(), bytes.float(), f64::from(bytes.byte() % 4))
            } else {
                element
            }
        })
        .collect();
    let matrix = |f: &dyn Fn(&(f64, f64, f64)) -> String| {
        format!(
            "[[{}, {}], [{}, {}]]",
            f(&elements[0]),
            f(&elements[1]),
            f(&elements[2]),
            f(&elements[3])
        )
    };
    let _ = writeln!(
        config,
        "[model]\nnum = {}\nden = {}\ndead_time = {}",
        matrix(&|e| format!("[{}]", toml_float(e.0))),
        matrix(&|e| format!("[{}, 1.0]", toml_float(e.1))),
        matrix(&|e| toml_float(e.2)),
    );
    if with_offsets {
        let _ = writeln!(
            config,
            "u_offset = [{}, {}]\ny_offset = [{}, {}]",
            toml_float(bytes.float()),
            toml_float(bytes.float()),
            toml_float(bytes.float()),
            toml_float(bytes.float())
        );
    }
    if dmc {
        let (prediction, control) = if fuzzed_tuning {
            let prediction = 1 + usize::from(bytes.byte() % 16);
            (prediction, 1 + usize::from(bytes.byte()) % prediction)
        } else {
            (30, 5)
        };
        let _ = writeln!(
            config,
            "[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = {prediction}\ncontrol_horizon = {control}\nsettling_tolerance = 1e-3\ncv_weight = [1.0, {}]\nmove_suppression = [{}, {}]\nweight_convention = \"linear\"",
            toml_float(tuning(&mut bytes, 2.0)),
            toml_float(tuning(&mut bytes, 2.0)),
            toml_float(tuning(&mut bytes, 3.0))
        );
    } else {
        // Integral action alone with small gains of the diagonal's signs is stable on
        // Wood–Berry (its relative gains are positive).
        let (kc, ki) = (
            [tuning(&mut bytes, 0.0), tuning(&mut bytes, 0.0)],
            [tuning(&mut bytes, 0.002), tuning(&mut bytes, -0.002)],
        );
        let _ = writeln!(
            config,
            "[nominal]\nsource = \"controller\"\n[nominal.controller]\na = [[1.0, 0.0], [0.0, 1.0]]\nb_r = [[1.0, 0.0], [0.0, 1.0]]\nb_y = [[-1.0, 0.0], [0.0, -1.0]]\nc = [[{}, 0.0], [0.0, {}]]\nd_r = [[{}, 0.0], [0.0, {}]]\nd_y = [[{}, 0.0], [0.0, {}]]",
            toml_float(ki[0]),
            toml_float(ki[1]),
            toml_float(kc[0]),
            toml_float(kc[1]),
            toml_float(-kc[0]),
            toml_float(-kc[1])
        );
    }
    if limits {
        let _ = writeln!(
            config,
            "u_min = [{}, {}]\nu_max = [{}, {}]",
            toml_float(bytes.float()),
            toml_float(bytes.float()),
            toml_float(bytes.float()),
            toml_float(bytes.float())
        );
    }
    let _ = writeln!(
        config,
        "[assess]\nacf_lags = {acf_lags}\nbootstrap_replicates = {}",
        nomsens_assess_min_replicates()
    );

    let mut csv = String::from("r1,r2,u1,u2,y1,y2\n");
    let (mut u, mut y) = ([0.0f64; 2], [0.0f64; 2]);
    for k in 0..n_samples {
        let r = [
            if (k / 50) % 2 == 1 { 1.0 } else { 0.0 },
            if (k / 70) % 2 == 1 { -0.5 } else { 0.0 },
        ];
        let row = if bytes.is_empty() {
            for i in 0..2 {
                u[i] = 0.9 * u[i] + 0.05 * (r[i] - y[i]);
                y[i] = 0.8 * y[i] + 0.2 * u[i] + 0.05 * u[1 - i];
            }
            [r[0], r[1], u[0], u[1], y[0], y[1]]
        } else {
            std::array::from_fn(|_| bytes.float())
        };
        let cells: Vec<String> = row.iter().map(|&v| csv_float(v)).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    write_scratch(scratch, "data.csv", csv.as_bytes());
    let config_path = write_scratch(scratch, "config.toml", config.as_bytes());
    match nomsens_files::assess::assess_config(&config_path) {
        Ok(report) => assert_report_finite(&report),
        Err(error) => assert_bounded(&error),
    }
}

/// The fewest bootstrap replicates a config accepts (`nomsens_assess::MIN_REPLICATES`,
/// restated since the harness depends on the front ends' libraries alone), to keep each
/// run short.
fn nomsens_assess_min_replicates() -> usize {
    40
}

/// Asserts that every number of a report is finite (null where a value is not defined).
#[track_caller]
fn assert_report_finite(a: &Report) {
    for cv in &a.cvs {
        assert_finite("ivar", &[cv.ivar.unwrap_or(0.0)]);
        if let Some(m) = &cv.matched_ivar {
            // An interval may be unbounded above (`null` in report.json), never below.
            assert_finite("matched_ivar", &[m.index, m.lower, m.confidence]);
            assert!(
                m.upper == f64::INFINITY || m.upper.is_finite(),
                "matched_ivar.upper {} in an Ok result",
                m.upper
            );
            assert!(
                m.lower <= m.upper,
                "matched_ivar [{}, {}]",
                m.lower,
                m.upper
            );
        }
        assert_finite(
            "variances and band",
            &[
                cv.var_control_error,
                cv.var_nominal_control_error,
                cv.acf_band,
            ],
        );
        assert_finite("acf_y", cv.acf_y.as_deref().unwrap_or(&[]));
        assert_finite("acf_y0", cv.acf_y0.as_deref().unwrap_or(&[]));
        for oscillation in [&cv.oscillation_y, &cv.oscillation_y0]
            .into_iter()
            .flatten()
        {
            assert_finite("oscillation", &[oscillation.most_negative_value]);
        }
        let i = &cv.innovations;
        assert_finite("innovations", &[i.rms, i.statistic, i.p_value]);
        if let Some(advice) = &cv.advice {
            assert!(
                !advice.moves_needed.is_nan() && !advice.days_needed.is_nan(),
                "advice {advice:?}"
            );
        }
        if let Some(sqr) = &cv.sqr {
            assert_finite("sqr", &[sqr.sum, sqr.mean]);
        }
    }
    for mv in &a.mvs {
        assert_finite("saturated_fraction", &[mv.saturated_fraction]);
    }
    for channel in &a.channels {
        assert_finite(
            "channels",
            &[
                channel.score,
                channel.mismatch_norm,
                channel.noise_norm,
                channel.model_norm,
            ],
        );
    }
    for tf in a.g0.elements.iter().flatten().flatten() {
        assert_finite("g0.num", &tf.num);
        assert_finite("g0.den", &tf.den);
    }
    if let Some(s0) = &a.nominal.s0 {
        assert_finite("s0.num", &s0.num);
        assert_finite("s0.den", &s0.den);
    }
    assert_finite("nominal.spectral_radius", &[a.nominal.spectral_radius]);
    let q = &a.data_quality;
    assert_finite("data_quality", &[q.saturated_fraction]);
    assert_finite("data_quality offsets", &q.u_offset);
    assert_finite("data_quality offsets", &q.y_offset);
    if let Some(replay) = &a.controller_replay {
        let fits: Vec<f64> = replay.fit_percent.iter().flatten().copied().collect();
        assert_finite("controller_replay", &fits);
    }
    for (signal, channels) in [
        ("yhat", &a.signals.model_outputs),
        ("y0", &a.signals.nominal_outputs),
    ] {
        for values in channels {
            assert_finite(signal, values);
        }
    }
}

/// The scratch directory of this process under a fuzzer: `/dev/shm/nomsens-fuzz-<pid>`
/// (tmpfs, so the files each input is written to never reach a disk), else in the
/// system's temporary directory. A fuzzer ends its processes without letting them clean
/// up, so the first call of a process removes the scratch directories of processes that
/// have ended (on Linux, where `/proc` tells): only those that hold [`SCRATCH_MARKER`],
/// which this function writes into each directory it makes.
pub fn scratch_dir() -> std::path::PathBuf {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    let base = Path::new("/dev/shm");
    let base = if base.is_dir() {
        base.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    SWEPT.call_once(|| sweep_scratch(&base));
    let dir = base.join(format!("{SCRATCH_PREFIX}{}", std::process::id()));
    if !dir.join(SCRATCH_MARKER).is_file() {
        std::fs::create_dir_all(&dir).expect("create the scratch directory");
        std::fs::write(dir.join(SCRATCH_MARKER), b"").expect("mark the scratch directory");
    }
    dir
}

/// The name of a fuzz process's scratch directory, before its process id.
const SCRATCH_PREFIX: &str = "nomsens-fuzz-";

/// The file that marks a scratch directory as made by [`scratch_dir`].
pub const SCRATCH_MARKER: &str = ".nomsens-fuzz-scratch";

/// Removes the marked scratch directories under `base` whose process has ended.
pub fn sweep_scratch(base: &Path) {
    if !Path::new("/proc/self").is_dir() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(base) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(SCRATCH_PREFIX))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        let path = entry.path();
        let ended = !Path::new(&format!("/proc/{pid}")).exists();
        if ended && path.join(SCRATCH_MARKER).is_file() {
            // Another process may sweep it at the same time; either removal will do.
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}
