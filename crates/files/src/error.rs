//! The crate's one error type: every message names the file, the place in it and what to do.

use std::path::PathBuf;

/// Everything that can go wrong between reading a configuration and writing a report.
///
/// Each variant carries the file and the place (key, line, column) so that its one-line
/// message can be acted on without reading the source code.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The config (or a batch manifest) is not valid.
    #[error(transparent)]
    Config(#[from] nomsens_config::Error),
    /// The assessment stopped: the loop, the record or a quantity of it.
    #[error("{}: {source}", path.display())]
    Pipeline {
        /// The file the failure belongs to (the config, the data, the nominal
        /// simulation or the base case).
        path: PathBuf,
        /// The reason from `nomsens-pipeline`.
        source: nomsens_pipeline::Error,
    },
    /// A report could not be rendered.
    #[error(transparent)]
    Render(#[from] nomsens_report::Error),
    /// A file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A file or directory could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A column the configuration asks for is not in the header row.
    #[error(
        "{}: no column \"{}\" for {role} ({}); {}",
        path.display(),
        quoted(column),
        header_summary(headers, column),
        match suggestion {
            Some(header) => format!("did you mean \"{0}\"? If so, set {rename_key} = \"{0}\"", quoted(header)),
            None => format!("set {rename_key} = \"…\" to the header that holds it"),
        }
    )]
    MissingColumn {
        /// The CSV file.
        path: PathBuf,
        /// The header looked for.
        column: String,
        /// What the column is for, for example "the output y".
        role: String,
        /// The closest header, when one is close.
        suggestion: Option<String>,
        /// The headers that are there.
        headers: Vec<String>,
        /// The config key that renames the column, for example `[data] y`.
        rename_key: String,
    },
    /// A cell that does not parse as a number.
    #[error(
        "{} line {line}, column \"{}\": \"{}\" is not a number{hint}",
        path.display(),
        quoted(column),
        quoted(value)
    )]
    NonNumeric {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line.
        line: u64,
        /// The column's header.
        column: String,
        /// The cell as written.
        value: String,
        /// A hint naming the config key that would read it (decimal commas), starting
        /// with "; ", or empty.
        hint: String,
    },
    /// A time cell that is neither a number nor a valid ISO 8601 date-time.
    #[error(
        "{} line {line}, column \"{}\": \"{}\" is not a time stamp ({reason}); the time column takes numbers (in time_unit) or ISO 8601 date-times such as 2026-11-01T00:00:00, 2026-11-01 00:00:00.5 or 2026-11-01T00:00:00+01:00{hint}",
        path.display(),
        quoted(column),
        quoted(value)
    )]
    BadTime {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line.
        line: u64,
        /// The column's header.
        column: String,
        /// The cell as written.
        value: String,
        /// What is wrong with it.
        reason: String,
        /// A hint naming a config key (`skip_rows`), starting with "; ", or empty.
        hint: String,
    },
    /// The decimal sign is the field delimiter too.
    #[error(
        "{}: decimal = \",\" but the fields are separated by commas too; set [data] delimiter to the file's delimiter (\";\" usually goes with decimal commas)",
        path.display()
    )]
    DialectConflict {
        /// The CSV file.
        path: PathBuf,
    },
    /// An empty cell, or NaN or infinity: nomsens needs a finite value at every sample.
    #[error(
        "{} line {line}, column \"{}\": {what}; every sample needs a finite value (fill the gap or cut the record there)",
        path.display(),
        quoted(column)
    )]
    MissingValue {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line.
        line: u64,
        /// The column's header.
        column: String,
        /// "empty cell" or "\"NaN\" is not finite".
        what: String,
    },
    /// A file with no header row and no data.
    #[error("{} is empty: nomsens needs a header row and one row per sample", path.display())]
    EmptyFile {
        /// The file.
        path: PathBuf,
    },
    /// A header row that is one field holding another delimiter.
    #[error(
        "{}: the header row is a single field holding a {delimiter}: this looks like a {delimiter}-separated file; set [data] delimiter = \"{setting}\" (and decimal = \",\" if its numbers use decimal commas), or leave delimiter out to detect it",
        path.display()
    )]
    Delimiter {
        /// The file.
        path: PathBuf,
        /// The delimiter found ("semicolon", "tab").
        delimiter: String,
        /// How it is written in the config (`;`, `\t`).
        setting: String,
    },
    /// A requested header appears more than once.
    #[error(
        "{}: the header row has \"{}\" {} times (columns {}); rename all but one so that it is clear which to read",
        path.display(),
        quoted(column),
        positions.len(),
        listed(positions.iter().map(ToString::to_string))
    )]
    DuplicateColumn {
        /// The file.
        path: PathBuf,
        /// The header.
        column: String,
        /// Its 1-based column numbers.
        positions: Vec<usize>,
    },
    /// A row with a different number of fields than the header.
    #[error(
        "{} line {line}: {found} fields, but the header row has {expected}",
        path.display()
    )]
    RaggedRow {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line.
        line: u64,
        /// Fields in the header.
        expected: u64,
        /// Fields in this row.
        found: u64,
    },
    /// The CSV reader failed for another reason (invalid UTF-8 in the header, I/O).
    #[error("{}: {message}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The reader's explanation.
        message: String,
    },
    /// The time column is not uniformly sampled at the configured sample time.
    #[error(
        "{} line {line}: time column \"{}\" steps from {previous} to {current} ({} {unit}), but sample_time is {} {unit}; resample the data or cut the record at this gap",
        path.display(),
        quoted(column),
        nomsens_config::number(*step),
        nomsens_config::number(*sample_time)
    )]
    NonUniformTime {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line of the later sample.
        line: u64,
        /// The time column's header.
        column: String,
        /// The time of the previous sample, as a number or ISO text.
        previous: String,
        /// The time of this sample, as a number or ISO text.
        current: String,
        /// The step, in the time unit.
        step: f64,
        /// The configured sample time, in the time unit.
        sample_time: f64,
        /// The time unit (`s`, `min`, `h`).
        unit: String,
    },
    /// A step-response table (`[model] step_response`) that cannot be read as one.
    #[error("{}: {what}", path.display())]
    StepTable {
        /// The table.
        path: PathBuf,
        /// What is wrong and where (column, line).
        what: String,
    },
    /// The data selection (`mode`, `start`, `end`, bad values) leaves nothing to assess.
    #[error("{}: {what}", path.display())]
    NothingSelected {
        /// The data file.
        path: PathBuf,
        /// What selected nothing and what to change.
        what: String,
    },
    /// Too few samples for what was asked.
    #[error("{}: {found} samples, but {purpose} needs at least {required}", path.display())]
    TooFewSamples {
        /// The data file.
        path: PathBuf,
        /// What needs them, for example "acf_lags = 40".
        purpose: String,
        /// The minimum.
        required: usize,
        /// The number in the file.
        found: usize,
    },
    /// Two files that must be sample-aligned are not equally long.
    #[error(
        "{} has {found} samples but {} has {expected}; they must cover the same samples",
        path.display(),
        reference.display()
    )]
    LengthMismatch {
        /// The file that is off.
        path: PathBuf,
        /// The file it must match.
        reference: PathBuf,
        /// Samples in the reference.
        expected: usize,
        /// Samples in this file.
        found: usize,
    },
    /// An output file would overwrite one of the inputs.
    #[error(
        "refusing to write {}: it is the input {}; choose another --out directory",
        output.display(),
        input.display()
    )]
    OutputIsInput {
        /// The output that would be written.
        output: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// An output's name is taken by something nomsens did not write (a directory, a link,
    /// or a file of the user's): it is never replaced, moved or deleted.
    #[error(
        "refusing to write {}: it is {what} that nomsens did not write; move it or choose another --out directory",
        path.display()
    )]
    NotOurs {
        /// The output's path.
        path: PathBuf,
        /// What is there: "a directory", "a link", "a file", "a special file".
        what: &'static str,
    },
    /// An input is not a regular file.
    #[error("cannot read {}: it is {what}, not a file", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is.
        what: &'static str,
    },
    /// A config or manifest is larger than any config.
    #[error("cannot read {}: it has {bytes} bytes, more than a config's {limit}; is it the right file?", path.display())]
    TooLargeFile {
        /// The path.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The most allowed.
        limit: u64,
    },
    /// `nomsens init` would replace an existing file.
    #[error("refusing to overwrite {}: it exists; choose another -o file or add --force", path.display())]
    WouldOverwrite {
        /// The file.
        path: PathBuf,
    },
}

pub use nomsens_config::{bounded, listed, quoted};

/// What a header row holds, for a missing-column message: every header when there are a
/// few, else the count and the closest few to `wanted`; each quoted, as many as
/// [`listed`] fits.
fn header_summary(headers: &[String], wanted: &str) -> String {
    const LISTED: usize = 8;
    let names = |list: &[&String]| listed(list.iter().map(|h| format!("\"{}\"", quoted(h))));
    if headers.len() <= LISTED {
        let all: Vec<&String> = headers.iter().collect();
        return format!("the header row has: {}", names(&all));
    }
    let mut ranked: Vec<&String> = headers.iter().collect();
    ranked.sort_by_key(|h| nomsens_config::suggest::edit_distance(h, wanted));
    format!(
        "the header row has {} columns; the closest: {}",
        headers.len(),
        names(&ranked[..5])
    )
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
