//! `assess-batch`: many loops in parallel, each failing on its own.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::Result;
use crate::load::read_manifest;

/// What became of one loop of a batch.
#[derive(Debug)]
pub struct LoopOutcome {
    /// The loop's name from the manifest.
    pub name: String,
    /// Its output directory.
    pub out: PathBuf,
    /// Its result: the summary numbers, or the error that failed it.
    pub result: Result<LoopSummary>,
}

/// The numbers of one assessed loop that go into the batch summary.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopSummary {
    /// Samples assessed.
    pub n_samples: usize,
    /// The largest defined Ivar of eq. 14 over the CVs.
    pub ivar: Option<f64>,
    /// The loop's verdict.
    pub effect: nomsens_pipeline::Effect,
    /// The first sentence of the loop's verdict.
    pub verdict: String,
}

impl LoopSummary {
    /// The summary of `report`.
    pub fn of(report: &nomsens_pipeline::Report) -> Self {
        Self {
            n_samples: report.n_samples,
            ivar: report.cvs.iter().filter_map(|c| c.ivar).reduce(f64::max),
            effect: report.verdict.effect,
            verdict: report
                .verdict
                .sentences
                .first()
                .cloned()
                .unwrap_or_default(),
        }
    }
}

/// Runs every loop of the manifest at `manifest` in parallel, writing each loop's reports
/// to `out/<name>/`, calling `on_done` with the loop's name as each finishes.
///
/// Only an unreadable or invalid manifest is an error of the batch; a loop's own error is
/// kept in its [`LoopOutcome`].
pub fn run_batch(
    manifest: &Path,
    out: &Path,
    on_done: &(dyn Fn(&str) + Sync),
) -> Result<Vec<LoopOutcome>> {
    let entries = read_manifest(manifest)?;
    crate::write::refuse_overwriting_inputs(out, &["summary.csv"], &[manifest])?;
    crate::write::refuse_replacing_foreign(out, &["summary.csv"])?;
    Ok(entries
        .par_iter()
        .map(|entry| {
            let loop_out = out.join(&entry.name);
            let result = crate::assess::assess_and_write_into(&entry.config, &loop_out)
                .map(|written| LoopSummary::of(&written.report));
            match &result {
                Ok(_) => crate::write::clear_failed(&loop_out),
                Err(error) => crate::write::mark_failed(&loop_out, &error.to_string()),
            }
            on_done(&entry.name);
            LoopOutcome {
                name: entry.name.clone(),
                out: loop_out,
                result,
            }
        })
        .collect())
}

/// `summary.csv`: one row per loop, in manifest order.
pub fn summary_csv(outcomes: &[LoopOutcome]) -> Vec<u8> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let rows = outcomes.iter().map(|o| match &o.result {
        Ok(s) => [
            o.name.clone(),
            "ok".to_string(),
            s.n_samples.to_string(),
            s.ivar.map_or_else(String::new, |ivar| format!("{ivar}")),
            s.effect.to_string(),
            String::new(),
        ],
        Err(e) => [
            o.name.clone(),
            "failed".to_string(),
            String::new(),
            String::new(),
            String::new(),
            e.to_string(),
        ],
    });
    // Writing into a Vec cannot fail.
    let _ = writer.write_record(["loop", "status", "n_samples", "ivar", "effect", "error"]);
    for row in rows {
        let _ = writer.write_record(&row);
    }
    writer.into_inner().unwrap_or_default()
}

/// The summary as an aligned text table, one row per loop.
pub fn summary_table(outcomes: &[LoopOutcome]) -> String {
    let rows: Vec<[String; 4]> = outcomes
        .iter()
        .map(|o| match &o.result {
            Ok(s) => [
                o.name.clone(),
                s.ivar
                    .map_or_else(|| "not defined".to_string(), |ivar| format!("{ivar:.4}")),
                s.effect.to_string(),
                format!(
                    "{} samples, {}",
                    s.n_samples,
                    o.out.join("report.html").display()
                ),
            ],
            Err(e) => [o.name.clone(), "-".into(), "FAILED".into(), e.to_string()],
        })
        .collect();
    let header = ["loop", "Ivar", "diagnosis", "details"];
    let widths: Vec<usize> = (0..3)
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut table = String::new();
    let mut line = |cells: [&str; 4]| {
        for c in 0..3 {
            table.push_str(cells[c]);
            table.push_str(&" ".repeat(widths[c] - cells[c].chars().count() + 2));
        }
        table.push_str(cells[3]);
        table.push('\n');
    };
    line(header);
    for row in &rows {
        line([&row[0], &row[1], &row[2], &row[3]]);
    }
    table
}
