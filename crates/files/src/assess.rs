//! One assessment from a config file: read the config, build the loop, read the record,
//! run the pipeline, and write the reports (`y0.csv` while the second half of the
//! pipeline runs, all files renamed into place only when everything succeeded).

use std::path::{Path, PathBuf};

use nomsens_config::Config;
use nomsens_pipeline::{Names, Prepared, Report, Signals, System};

use crate::data::RawRecords;
use crate::error::{Error, Result};
use crate::load::{Loaded, load, loop_spec, pipeline_error, read_config};
use crate::write::{
    Contents, OUTPUT_FILES, Staged, commit, discard, refuse_overwriting_inputs,
    refuse_replacing_foreign, stage,
};

/// An assessment and the files written.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The assessment.
    pub report: Report,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// The loop of `config`, built before its data are read, so that a controller that does
/// not stabilise its model is reported before a large file is read.
pub fn system(config: &Config) -> Result<System> {
    let spec = loop_spec(config)?;
    System::new(&spec, config.sample_time).map_err(pipeline_error(config))
}

/// Assesses the config at `path` without writing anything.
pub fn assess_config(path: &Path) -> Result<Report> {
    let config = read_config(path)?;
    let system = system(&config)?;
    let Loaded {
        record, provenance, ..
    } = load(&config)?;
    nomsens_pipeline::assess(record, &system, &config.settings, provenance)
        .map_err(pipeline_error(&config))
}

/// Assesses the config at `config_path` and writes `report.json`, `y0.csv`, `report.md`
/// and `report.html` into `out` (created if needed), all or nothing.
///
/// When it fails, the directories it created for `out` (and only those, and only while
/// they are empty) are removed again: a failed run leaves the disk as it found it.
pub fn assess_and_write(config_path: &Path, out: &Path) -> Result<Written> {
    let created = crate::write::NewDirectories::of(out);
    let written = assess_and_write_into(config_path, out);
    if written.is_err() {
        created.remove_if_empty();
    }
    written
}

/// [`assess_and_write`] without removing what it made on failure: a batch leaves its
/// `error.txt` there.
pub(crate) fn assess_and_write_into(config_path: &Path, out: &Path) -> Result<Written> {
    let config = read_config(config_path)?;
    refuse_overwriting_inputs(out, &OUTPUT_FILES, &config.inputs())?;
    refuse_replacing_foreign(out, &OUTPUT_FILES)?;
    let system = system(&config)?;
    let Loaded {
        record,
        provenance,
        mut raw,
        segment_rows,
        headers,
    } = load(&config)?;
    let prepared = Prepared::new(record, &system, &config.settings, provenance)
        .map_err(pipeline_error(&config))?;
    // The rows of y0.csv: the input's records of the segments assessed.
    if let Some(raw) = raw.as_mut() {
        let rows: Vec<std::ops::Range<usize>> = segment_rows
            .iter()
            .zip(&prepared.data_quality().segment_starts)
            .filter(|(_, segment)| !segment.withheld)
            .map(|(rows, _)| rows.clone())
            .collect();
        if rows.iter().map(ExactSizeIterator::len).sum::<usize>() != raw.n_rows() {
            raw.select(rows);
        }
    }
    let (findings, staged_csv) = rayon::join(
        || prepared.examine(),
        || {
            stage_y0(
                out,
                prepared.signals(),
                prepared.names(),
                raw.as_ref(),
                &headers,
            )
        },
    );
    let staged_csv = staged_csv?;
    let findings = match findings {
        Ok(findings) => findings,
        Err(error) => {
            discard(&[staged_csv]);
            return Err(pipeline_error(&config)(error));
        }
    };
    let report = prepared.finish(findings);
    let files = write_reports(&report, out, vec![staged_csv])?;
    Ok(Written { report, files })
}

/// Renders and stages `report.md`, `report.html` and `report.json`, then commits them
/// together with the already `staged` files.
pub fn write_reports(
    report: &Report,
    directory: &Path,
    mut staged: Vec<Staged>,
) -> Result<Vec<PathBuf>> {
    let json = nomsens_report::json(report);
    let markdown = nomsens_report::markdown(report);
    let html = match nomsens_report::html(report) {
        Ok(html) => html,
        Err(error) => {
            discard(&staged);
            return Err(error.into());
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

/// Writes all four reports of `report` (its signals as `y0.csv` without the input's
/// records) into `directory`, created if needed.
pub fn write_all(report: &Report, directory: &Path) -> Result<Vec<PathBuf>> {
    let names = Names {
        cvs: report.cvs.iter().map(|c| c.name.clone()).collect(),
        mvs: report.mvs.iter().map(|m| m.name.clone()).collect(),
        set_points: report.cvs.iter().map(|c| c.set_point.clone()).collect(),
    };
    let csv = stage_y0(directory, &report.signals, &names, None, &[])?;
    write_reports(report, directory, vec![csv])
}

/// `name`, or `nomsens_<name>` (again until unused) when `taken` already has it.
fn unused(name: String, taken: &[String]) -> String {
    let mut name = name;
    while taken.contains(&name) {
        name = format!("nomsens_{name}");
    }
    name
}

/// The columns of `y0.csv` after the input's records: without them, the time, r, u and y;
/// then ŷ and y0 of each CV (`yhat` and `y0` for one CV, `yhat_<cv>` and `y0_<cv>` for
/// several), each renamed with a `nomsens_` prefix when the input or an earlier column
/// has its name.
pub fn y0_columns<'a>(
    signals: &'a Signals,
    names: &Names,
    with_records: bool,
    headers: &[String],
) -> Vec<(String, &'a [f64])> {
    let mut columns: Vec<(String, &'a [f64])> = Vec::new();
    let mut taken: Vec<String> = headers.to_vec();
    let mut push = |name: String, values: &'a [f64], columns: &mut Vec<(String, &'a [f64])>| {
        let name = unused(name, &taken);
        taken.push(name.clone());
        columns.push((name, values));
    };
    if !with_records {
        push("t".to_string(), &signals.time, &mut columns);
        for (name, values) in names.set_points.iter().zip(&signals.set_points) {
            push(name.clone(), values, &mut columns);
        }
        for (name, values) in names.mvs.iter().zip(&signals.inputs) {
            push(name.clone(), values, &mut columns);
        }
        for (name, values) in names.cvs.iter().zip(&signals.outputs) {
            push(name.clone(), values, &mut columns);
        }
    }
    let single = names.cvs.len() == 1;
    for (name, values) in names.cvs.iter().zip(&signals.model_outputs) {
        let header = if single {
            "yhat".to_string()
        } else {
            format!("yhat_{name}")
        };
        push(header, values, &mut columns);
    }
    for (name, values) in names.cvs.iter().zip(&signals.nominal_outputs) {
        let header = if single {
            "y0".to_string()
        } else {
            format!("y0_{name}")
        };
        push(header, values, &mut columns);
    }
    columns
}

/// Stages `y0.csv` in `out` (created if needed).
fn stage_y0(
    out: &Path,
    signals: &Signals,
    names: &Names,
    raw: Option<&RawRecords>,
    headers: &[String],
) -> Result<Staged> {
    std::fs::create_dir_all(out).map_err(|source| Error::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let named = y0_columns(signals, names, raw.is_some(), headers);
    let columns: Vec<(&str, &[f64])> = named.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    stage(
        out,
        "y0.csv",
        Contents::Table {
            raw,
            columns: &columns,
            n_rows: signals.time.len(),
        },
    )
}
