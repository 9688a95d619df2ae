//! The outputs of one assessment: `report.json`, `y0.csv`, `report.md` and `report.html`.
//!
//! All four are rendered in memory first and then written under temporary names and
//! renamed into place, so that a failure never leaves a partial report that looks
//! complete next to older complete files.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use crate::data::RawRecords;
use crate::error::{Error, Result};
use crate::model::TfJson;
use crate::time::TimeUnit;

/// A named signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    /// Its column header in the input (or output) CSV.
    pub name: String,
    /// Its samples.
    pub values: Vec<f64>,
}

/// The signals of the assessed record, in the order `y0.csv` writes them.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// The time column, when the input had one.
    pub time: Option<Signal>,
    /// The set-point r.
    pub set_point: Signal,
    /// The controller output u.
    pub input: Signal,
    /// The measured output y.
    pub output: Signal,
    /// ŷ = G0·u.
    pub model_output: Vec<f64>,
    /// The nominal output y0 = y − S0·(y − ŷ).
    pub nominal_output: Vec<f64>,
    /// The header of ŷ in `y0.csv`: `yhat` (or `nomsens_yhat` if the input has a `yhat`).
    pub model_output_name: String,
    /// The header of y0 in `y0.csv`: `y0` (or `nomsens_y0` if the input has a `y0`).
    pub nominal_output_name: String,
    /// The input file's records, which `y0.csv` repeats verbatim when present.
    pub raw: Option<RawRecords>,
}

impl Signals {
    /// The time of each sample: the time column, or k·ts from zero.
    pub fn time_axis(&self, sample_time: f64) -> Vec<f64> {
        match &self.time {
            Some(time) => time.values.clone(),
            None => (0..self.set_point.values.len())
                .map(|k| k as f64 * sample_time)
                .collect(),
        }
    }
}

/// Where an ACF first changes sign and how negative it gets (oscillation flags).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OscillationJson {
    /// The first lag at which the ACF has the opposite sign to lag 0.
    pub first_sign_change: usize,
    /// The lag of the most negative value.
    pub most_negative_lag: usize,
    /// The most negative value.
    pub most_negative_value: f64,
}

/// The diagnosis as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiagnosisJson {
    /// `"negligible"`, `"degrades"`, `"helps"` (the whole interval of the matched Ivar
    /// within, above or below the thresholds) or `"inconclusive"` (it straddles one, or
    /// no verdict can be drawn: no set-point moves, a start-up transient).
    pub effect: String,
    /// The Ivar threshold below which the mismatch helps.
    pub ivar_lower: f64,
    /// The Ivar threshold above which the mismatch degrades control.
    pub ivar_upper: f64,
    /// Oscillation in the measured control error y − r, if any.
    pub oscillation_y: Option<OscillationJson>,
    /// Oscillation in the nominal control error y0 − r, if any.
    pub oscillation_y0: Option<OscillationJson>,
    /// Sentences an engineer can act on.
    pub sentences: Vec<String>,
}

/// SQR against a base case (Table 5).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SqrJson {
    /// Σ (y0 − y_base)².
    pub sum: f64,
    /// Σ / n.
    pub mean: f64,
    /// n.
    pub n_samples: usize,
    /// The base-case file.
    pub base: PathBuf,
}

/// S0 as reported: its coefficients and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityJson {
    /// The coefficients.
    #[serde(flatten)]
    pub tf: TfJson,
    /// `"dmc"`, `"identify"` or `"given"`, with details.
    pub source: String,
    /// The largest pole modulus of S0.
    pub spectral_radius: f64,
}

/// A time stamp as reported: a number in the time unit, or ISO 8601 text when the time
/// column held date-times (UTC with `Z` when they carried a zone).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TimeStamp {
    /// A time-column number (or k·sample_time without a time column).
    Number(f64),
    /// An ISO 8601 date-time.
    Iso(String),
}

impl std::fmt::Display for TimeStamp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Number(value) => write!(f, "{value}"),
            Self::Iso(text) => f.write_str(text),
        }
    }
}

/// The time range analysed: the first and last samples assessed (of the first and last
/// segment).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeRangeJson {
    /// The time stamp of the first sample assessed.
    pub first: TimeStamp,
    /// The time stamp of the last sample assessed.
    pub last: TimeStamp,
    /// Whether the stamps come from the time column (else k·sample_time from row 0).
    pub from_column: bool,
}

/// What the record looks like, before any verdict: whether the verdict can be trusted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataQualityJson {
    /// Samples that entered the indices.
    pub samples_used: usize,
    /// Continuous segments assessed (each from its own start).
    pub segments: usize,
    /// Segments dropped as too short, when a mode column selected the samples.
    pub segments_dropped: usize,
    /// Samples at which the set-point changes.
    pub set_point_moves: usize,
    /// The share of samples (0–1) at which u sits at its recorded minimum or maximum for
    /// at least three samples in a row: a saturated input, which no linear S0 describes.
    pub saturation_fraction: f64,
    /// Whether the record starts at rest at the operating point (near it, or steady at an
    /// estimated one), as ŷ = G0·u from zero state assumes in deviation variables.
    pub starts_at_rest: bool,
    /// The input's operating point subtracted before ŷ = G0·(u − u_offset) + y_offset.
    pub u_offset: f64,
    /// The output's operating point (added back to ŷ, so ŷ and y0 are in y's units).
    pub y_offset: f64,
    /// `"given"` (the config's `[model]` offsets), `"estimated"` (the means of a settled
    /// start) or `"none"` (the record is in deviation variables).
    pub operating_point: String,
}

/// The matched Ivar with its bootstrap interval: the index the verdict rests on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MatchedIvarJson {
    /// var(y − r)/var(y_nom − r), y_nom = y − S0·(ΔG·u) the nominal loop under the same
    /// disturbances, ΔG estimated with y0 as instrument; bias-corrected.
    pub index: f64,
    /// The interval's lower end.
    pub lower: f64,
    /// The interval's upper end.
    pub upper: f64,
    /// The interval's coverage.
    pub confidence: f64,
    /// The model error's FIR length L_g in samples.
    pub model_error_length: usize,
    /// The bootstrap's block length in samples.
    pub block_length: usize,
    /// The bootstrap replicates run.
    pub replicates: usize,
}

impl From<&nomsens_assess::Evidence> for MatchedIvarJson {
    fn from(e: &nomsens_assess::Evidence) -> Self {
        Self {
            index: e.index(),
            lower: e.lower(),
            upper: e.upper(),
            confidence: e.confidence(),
            model_error_length: e.model_error_length(),
            block_length: e.block_length(),
            replicates: e.replicates(),
        }
    }
}

/// Everything one assessment found, ready to be written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    /// The nomsens version that wrote the report.
    pub nomsens_version: String,
    /// The configuration file.
    pub config: PathBuf,
    /// The data file.
    pub data: PathBuf,
    /// Number of samples assessed.
    pub n_samples: usize,
    /// Sample time, in `time_unit`.
    pub sample_time: f64,
    /// The unit of the sample time, the time column and G0's sample time: `"s"`,
    /// `"min"` or `"h"`.
    pub time_unit: TimeUnit,
    /// The first and last time stamps assessed.
    pub time_range: TimeRangeJson,
    /// Ivar = var(y − r)/var(y0 − r) (eq. 14), population variances; `None` (null) when
    /// it is not defined: the set-point does not change over the record.
    pub ivar: Option<f64>,
    /// The matched Ivar (the loop against its nominal twin under the same disturbances)
    /// and its interval, on which the verdict rests; `None` (null) on regulation data and
    /// records too short for it.
    pub matched_ivar: Option<MatchedIvarJson>,
    /// var(y − r), population variance (divide by n).
    pub var_control_error: f64,
    /// var(y0 − r), population variance (divide by n).
    pub var_nominal_control_error: f64,
    /// The largest ACF lag.
    pub acf_lags: usize,
    /// The ±1.96/√n band of the ACFs.
    pub acf_band: f64,
    /// ACF of y − r at lags 0..=acf_lags.
    pub acf_y: Vec<f64>,
    /// ACF of y0 − r at lags 0..=acf_lags; `None` when y0 − r is constant.
    pub acf_y0: Option<Vec<f64>>,
    /// The diagnosis.
    pub diagnosis: DiagnosisJson,
    /// The controller's model G0, discrete.
    pub g0: TfJson,
    /// The nominal output sensitivity S0.
    pub s0: SensitivityJson,
    /// SQR, when a base case was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sqr: Option<SqrJson>,
    /// The record's quality, reported before the verdict.
    pub data_quality: DataQualityJson,
    /// The configured controller replayed on the record (`source = "dmc"`): how well it
    /// reproduces the recorded u; `None` (null) for the other sources, which configure no
    /// controller.
    pub controller_replay: Option<crate::replay::ControllerReplayJson>,
    /// The regulation check, defined where Ivar is not: the whiteness (Ljung–Box over
    /// `acf_lags`) of the output-bias predictor's one-step errors, one entry (the CV). It
    /// mixes model and disturbance-model errors.
    pub innovation_whiteness: Vec<crate::multivariable::InnovationJson>,
    /// What may make this verdict untrustworthy (empty when nothing was found): each a
    /// sentence naming the cause and what to do.
    pub warnings: Vec<String>,
    /// Caveats that hold for every report (disturbances, variance convention).
    pub notes: Vec<String>,
    /// The signals, written to `y0.csv` and plotted, not put in the JSON.
    #[serde(skip)]
    pub signals: Signals,
}

impl Assessment {
    /// The verdict's index: "matched Ivar = x [lo, hi]" at `digits` decimals, or why
    /// there is none.
    pub fn verdict_text(&self, digits: usize) -> String {
        match &self.matched_ivar {
            Some(e) => format!(
                "matched Ivar = {:.digits$}, {:.0} % interval [{:.digits$}, {:.digits$}]",
                e.index,
                100.0 * e.confidence,
                e.lower,
                e.upper
            ),
            None => "matched Ivar not defined".to_string(),
        }
    }

    /// Ivar with `digits` decimals, or "not defined".
    pub fn ivar_text(&self, digits: usize) -> String {
        match self.ivar {
            Some(ivar) => format!("{ivar:.digits$}"),
            None => "not defined".to_string(),
        }
    }
}

/// The notes every report carries, since they change how Ivar is read (docs/method.md §2–3).
pub fn standard_notes() -> Vec<String> {
    vec![
        "Variances are population variances (divided by n).".to_string(),
        "y0 removes the effect of unmeasured disturbances and noise as well as of the mismatch, so Ivar of eq. 14 exceeds 1 with any noise; the verdict rests on the matched Ivar, which compares the loop with the nominal loop under the same disturbances (the model error estimated with y0 as instrument), with a block-bootstrap interval.".to_string(),
        "ŷ = G0·(u − u_offset) + y_offset is simulated from zero initial state: the loop must be at rest at the operating point when the record starts (see the data-quality section).".to_string(),
    ]
}

/// What to write into one file.
#[derive(Debug, Clone, Copy)]
pub enum Contents<'a> {
    /// These bytes.
    Bytes(&'a [u8]),
    /// `y0.csv` of these signals, rendered while writing (see [`write_csv`]).
    Csv(&'a Signals),
    /// A CSV of the input's records (when kept) followed by these named columns, all
    /// `n_rows` long (see [`write_table`]).
    Table {
        /// The input's records, repeated verbatim.
        raw: Option<&'a RawRecords>,
        /// The columns written after them.
        columns: &'a [(&'a str, &'a [f64])],
        /// The number of rows.
        n_rows: usize,
    },
}

/// Writes the four outputs into `directory` (created if needed).
pub fn write_all(assessment: &Assessment, directory: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(directory).map_err(|source| Error::Write {
        path: directory.to_path_buf(),
        source,
    })?;
    let csv = stage(directory, "y0.csv", Contents::Csv(&assessment.signals))?;
    write_reports(assessment, directory, vec![csv])
}

/// Renders and stages `report.md`, `report.html` and `report.json`, then commits them
/// together with the already `staged` files.
pub fn write_reports(
    assessment: &Assessment,
    directory: &Path,
    mut staged: Vec<Staged>,
) -> Result<Vec<PathBuf>> {
    let json = serde_json::to_string_pretty(assessment).expect("the report has only plain fields");
    let markdown = crate::html::render_markdown(assessment);
    let rendered =
        crate::html::render_html(assessment).map_err(|message| Error::Render { message });
    let html = match rendered {
        Ok(html) => html,
        Err(error) => {
            discard(&staged);
            return Err(error);
        }
    };
    for (name, bytes) in [
        ("report.md", markdown.as_bytes()),
        ("report.html", html.as_bytes()),
        ("report.json", json.as_bytes()),
    ] {
        match stage(directory, name, Contents::Bytes(bytes)) {
            Ok(file) => staged.push(file),
            Err(error) => {
                discard(&staged);
                return Err(error);
            }
        }
    }
    commit(staged)
}

/// A file written under a temporary name, waiting to be renamed into place.
#[derive(Debug)]
pub struct Staged {
    temporary: PathBuf,
    target: PathBuf,
}

/// Writes `contents` to a temporary file beside `directory/name` (the directory must exist).
pub fn stage(directory: &Path, name: &str, contents: Contents<'_>) -> Result<Staged> {
    let target = directory.join(name);
    let temporary = directory.join(format!(".{name}.partial"));
    let result = std::fs::File::create(&temporary).and_then(|file| {
        let mut file = std::io::BufWriter::with_capacity(1 << 20, file);
        match contents {
            Contents::Bytes(bytes) => file.write_all(bytes)?,
            Contents::Csv(signals) => write_csv(&mut file, signals)?,
            Contents::Table {
                raw,
                columns,
                n_rows,
            } => write_table(&mut file, raw, columns, n_rows)?,
        }
        file.flush()
    });
    match result {
        Ok(()) => Ok(Staged { temporary, target }),
        Err(source) => {
            // Removal is best effort: the write error is the one worth reporting.
            let _ = std::fs::remove_file(&temporary);
            Err(Error::Write {
                path: temporary,
                source,
            })
        }
    }
}

/// Removes staged files (best effort: used on the way out of an error).
pub fn discard(staged: &[Staged]) {
    for file in staged {
        let _ = std::fs::remove_file(&file.temporary);
    }
}

/// Renames every staged file into place, all or nothing.
///
/// Files being replaced are first moved aside (`.NAME.previous`); only when every new
/// file is in place are they removed. If a rename fails, the new files already in place
/// are removed again and the previous ones restored, so the directory holds either the
/// old report or the new one, never a mix.
pub fn commit(staged: Vec<Staged>) -> Result<Vec<PathBuf>> {
    let aside = |file: &Staged| {
        let name = file
            .target
            .file_name()
            .unwrap_or_default()
            .to_string_lossy();
        file.target.with_file_name(format!(".{name}.previous"))
    };
    let mut moved: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut placed: Vec<&Path> = Vec::new();
    let mut failure = None;
    for file in &staged {
        if file.target.exists() {
            let previous = aside(file);
            if let Err(source) = std::fs::rename(&file.target, &previous) {
                failure = Some((file.target.clone(), source));
                break;
            }
            moved.push((previous, file.target.clone()));
        }
        if let Err(source) = std::fs::rename(&file.temporary, &file.target) {
            failure = Some((file.target.clone(), source));
            break;
        }
        placed.push(&file.target);
    }
    if let Some((path, source)) = failure {
        // Roll back (best effort: the first error is the one worth reporting).
        for target in placed {
            let _ = std::fs::remove_file(target);
        }
        for (previous, target) in &moved {
            let _ = std::fs::rename(previous, target);
        }
        discard(&staged);
        return Err(Error::Write { path, source });
    }
    for (previous, _) in &moved {
        let _ = std::fs::remove_file(previous);
    }
    Ok(staged.into_iter().map(|file| file.target).collect())
}

/// The files an assessment writes into its output directory.
pub const OUTPUT_FILES: [&str; 4] = ["y0.csv", "report.md", "report.html", "report.json"];

/// Refuses to write `names` into `directory` when one of them is (by canonical path, or
/// as the same file through a link) one of `inputs`: a report must never overwrite the
/// data, the config or a base case it was made from.
///
/// The directory is created first, so that `..` and links in its path resolve.
pub fn refuse_overwriting_inputs(directory: &Path, names: &[&str], inputs: &[&Path]) -> Result<()> {
    std::fs::create_dir_all(directory).map_err(|source| Error::Write {
        path: directory.to_path_buf(),
        source,
    })?;
    let inputs: Vec<(PathBuf, std::fs::Metadata)> = inputs
        .iter()
        .filter_map(|input| Some((input.canonicalize().ok()?, std::fs::metadata(input).ok()?)))
        .collect();
    for name in names {
        let target = directory.join(name);
        let Ok(canonical) = target.canonicalize() else {
            continue; // It does not exist, so it is no input.
        };
        let metadata = std::fs::metadata(&target).ok();
        for (input, input_metadata) in &inputs {
            if canonical == *input
                || metadata
                    .as_ref()
                    .is_some_and(|m| same_file(m, input_metadata))
            {
                return Err(Error::OutputIsInput {
                    output: target,
                    input: input.clone(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// After a loop failed, removes the report it wrote on an earlier run, so that nothing in
/// `directory` looks like a current result, and leaves `error.txt` with the reason.
///
/// Only files that nomsens wrote are removed (recognised by their content), since the
/// same names could be a user's input files; `y0.csv` is left, since without
/// `report.json` nothing presents it as a result.
pub fn mark_failed(directory: &Path, message: &str) {
    let ours = |name: &str, marker: &str| {
        std::fs::read(directory.join(name)).is_ok_and(|bytes| {
            let head = &bytes[..bytes.len().min(4096)];
            String::from_utf8_lossy(head).contains(marker)
        })
    };
    for (name, marker) in [
        ("report.json", "\"nomsens_version\""),
        ("report.md", "nomsens"),
        ("report.html", "nomsens"),
    ] {
        if ours(name, marker) {
            let _ = std::fs::remove_file(directory.join(name));
        }
    }
    if directory.is_dir() {
        let _ = std::fs::write(
            directory.join("error.txt"),
            format!("this loop failed on the last run: {message}\n"),
        );
    }
}

/// Writes each file under a temporary name, then renames them all into place; on any
/// failure the temporary files are removed and nothing is renamed.
pub fn write_files(directory: &Path, files: &[(&str, Contents<'_>)]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(directory).map_err(|source| Error::Write {
        path: directory.to_path_buf(),
        source,
    })?;
    write_files_after(directory, Vec::with_capacity(files.len()), files)
}

/// [`write_files`] into an existing `directory`, after the files already `staged` there
/// (renamed into place with them, or discarded with them on failure).
pub fn write_files_after(
    directory: &Path,
    mut staged: Vec<Staged>,
    files: &[(&str, Contents<'_>)],
) -> Result<Vec<PathBuf>> {
    for (name, contents) in files {
        match stage(directory, name, *contents) {
            Ok(file) => staged.push(file),
            Err(error) => {
                discard(&staged);
                return Err(error);
            }
        }
    }
    commit(staged)
}

/// Rows per piece of `y0.csv`; pieces are rendered in parallel, a batch at a time.
const CSV_ROWS_PER_PIECE: usize = 1 << 15;
/// Pieces per batch: enough to keep every core busy, few enough that the reused buffers
/// stay small (a few tens of megabytes) whatever the record length.
const CSV_PIECES_PER_BATCH: usize = 8;

/// Writes `y0.csv`: the input's columns, then ŷ and y0.
///
/// When the input's records are kept ([`Signals::raw`]) each row repeats the input row
/// verbatim, every column and the user's number format included; otherwise the columns
/// used (time, r, u, y) are written under their headers. ŷ and y0 are written in the
/// shortest form that reads back to the same f64. Rows are rendered in parallel into
/// reused buffers and written in order.
pub fn write_csv(writer: &mut (impl Write + Send), signals: &Signals) -> std::io::Result<()> {
    let mut columns: Vec<(&str, &[f64])> = Vec::with_capacity(6);
    if signals.raw.is_none() {
        if let Some(time) = &signals.time {
            columns.push((&time.name, &time.values));
        }
        columns.push((&signals.set_point.name, &signals.set_point.values));
        columns.push((&signals.input.name, &signals.input.values));
        columns.push((&signals.output.name, &signals.output.values));
    }
    columns.push((&signals.model_output_name, &signals.model_output));
    columns.push((&signals.nominal_output_name, &signals.nominal_output));
    write_table(
        writer,
        signals.raw.as_ref(),
        &columns,
        signals.set_point.values.len(),
    )
}

/// Writes a CSV: each of `raw`'s records (when given) verbatim, followed by `columns`,
/// every row rendered in the shortest form that reads back to the same f64, in the
/// input's dialect. Rows are rendered in parallel into reused buffers and written in
/// order.
pub fn write_table(
    writer: &mut (impl Write + Send),
    raw: Option<&RawRecords>,
    columns: &[(&str, &[f64])],
    n_rows: usize,
) -> std::io::Result<()> {
    // Appended columns follow the input's dialect, so that a `;` file with decimal
    // commas stays one.
    let (delimiter, decimal_comma) = raw.map_or((b',', false), |raw| {
        let dialect = raw.dialect();
        (dialect.delimiter, dialect.decimal == b',')
    });
    let header: Vec<String> = columns.iter().map(|(name, _)| csv_field(name)).collect();
    if let Some(raw) = raw {
        assert_eq!(
            raw.n_rows(),
            n_rows,
            "raw records and signals must be equally long"
        );
        writer.write_all(raw.header())?;
        writer.write_all(&[delimiter])?;
    }
    writer.write_all(
        header
            .join(char::from(delimiter).to_string().as_str())
            .as_bytes(),
    )?;
    writer.write_all(b"\n")?;
    let n_pieces = n_rows.div_ceil(CSV_ROWS_PER_PIECE);
    // 25 bytes holds the longest shortest-form f64 plus its separator; raw rows are
    // appended to the same buffers, which grow once to fit.
    let mut buffers: Vec<Vec<u8>> = (0..CSV_PIECES_PER_BATCH.min(n_pieces))
        .map(|_| Vec::with_capacity(CSV_ROWS_PER_PIECE * columns.len() * 25))
        .collect();
    let render = |batch_start: usize, buffers: &mut [Vec<u8>]| {
        let in_batch = CSV_PIECES_PER_BATCH.min(n_pieces.saturating_sub(batch_start));
        buffers[..in_batch]
            .par_iter_mut()
            .enumerate()
            .for_each(|(offset, out)| {
                let piece = batch_start + offset;
                let rows =
                    piece * CSV_ROWS_PER_PIECE..((piece + 1) * CSV_ROWS_PER_PIECE).min(n_rows);
                out.clear();
                let mut buffer = zmij::Buffer::new();
                for row in rows {
                    if let Some(raw) = raw {
                        out.extend_from_slice(raw.row(row));
                        out.push(delimiter);
                    }
                    for (index, (_, values)) in columns.iter().enumerate() {
                        if index > 0 {
                            out.push(delimiter);
                        }
                        let text = buffer.format(values[row]).as_bytes();
                        if decimal_comma {
                            out.extend(text.iter().map(|&b| if b == b'.' { b',' } else { b }));
                        } else {
                            out.extend_from_slice(text);
                        }
                    }
                    out.push(b'\n');
                }
            });
        in_batch
    };
    // Double buffering: the next batch is rendered while this one is written.
    let mut next: Vec<Vec<u8>> = buffers.clone();
    let mut in_batch = render(0, &mut buffers);
    let mut batch_start = 0;
    while in_batch > 0 {
        let following = batch_start + CSV_PIECES_PER_BATCH;
        let (written, in_next) = rayon::join(
            || -> std::io::Result<()> {
                for out in &buffers[..in_batch] {
                    writer.write_all(out)?;
                }
                Ok(())
            },
            || render(following, &mut next),
        );
        written?;
        std::mem::swap(&mut buffers, &mut next);
        in_batch = in_next;
        batch_start = following;
    }
    Ok(())
}

/// A header quoted when it needs to be.
fn csv_field(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}
