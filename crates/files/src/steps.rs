//! A DMC's step-response table (`[model] step_response`) read into
//! [`ModelSpec::StepResponse`]: one column per channel headed `CV:MV` (the CV's and the
//! MV's headers in the data, `:` between them, or their tags without a historian's
//! suffix: `TI205` for `TI205.PV`), at most one other column, an index of the
//! coefficients; the rows are the response at samples 1, 2, … (or 0, 1, … when the index
//! starts at 0, whose row must then be zero). A channel without a column has no effect.

use std::path::Path;

use nomsens_pipeline::{MAX_STEP_COEFFICIENTS, ModelSpec};

use crate::data::{ColumnRequest, csv_reader, detect_dialect, header_row, read_columns, read_file};
use crate::error::{Error, Result, listed, quoted};
use nomsens_config::number;

/// The most bytes a step-response table may have: 1000 coefficients of 1000 channels.
pub const MAX_STEP_TABLE_BYTES: u64 = 64 << 20;

/// The step-response table at `path` for a loop of CVs `cvs`, MVs `mvs` and measured
/// disturbances `dvs` (their headers in the data): G0's columns are the MVs', then the
/// DVs'.
///
/// # Errors
/// A header that is neither `CV:MV` of the loop's names nor the one index column, a
/// channel given twice, a cell that is not a number (line and column named), an index that
/// does not count 0, 1, … or 1, 2, …, a nonzero row 0, or no rows.
pub fn read_step_response(
    path: &Path,
    cvs: &[String],
    (mvs, dvs): (&[String], &[String]),
    integrating: &[bool],
) -> Result<ModelSpec> {
    let inputs: Vec<String> = mvs.iter().chain(dvs).cloned().collect();
    let names_of = |names: &[String]| listed(names.iter().map(|m| format!("\"{}\"", quoted(m))));
    let names = || {
        let cvs_and_mvs = format!("CVs {}, MVs {}", names_of(cvs), names_of(mvs));
        if dvs.is_empty() {
            cvs_and_mvs
        } else {
            format!("{cvs_and_mvs}, DVs {}", names_of(dvs))
        }
    };
    let (input_kind, input_key) = if dvs.is_empty() {
        ("MV", "[data] u")
    } else {
        ("MV or DV", "[data] u or d")
    };
    let mvs = inputs.as_slice();
    let bytes = read_file(path, Some(MAX_STEP_TABLE_BYTES))?;
    let dialect = detect_dialect(&bytes, &Default::default());
    let headers = header_row(&mut csv_reader(&bytes, dialect.delimiter), path)?;
    let bad = |what: String| Error::StepTable {
        path: path.to_path_buf(),
        what,
    };
    let mut channels: Vec<(usize, usize, usize)> = Vec::new();
    let mut index: Option<usize> = None;
    for (column, header) in headers.iter().enumerate() {
        // The split at a `:` whose two sides are a CV and an MV (tags may hold a `:`),
        // else the first, for the message.
        let splits = || {
            header
                .match_indices(':')
                .map(|(at, _)| (header[..at].trim(), header[at + 1..].trim()))
        };
        let split = splits()
            .find(|&(cv, mv)| find(cvs, cv).is_some() && find(mvs, mv).is_some())
            .or_else(|| splits().next());
        match split {
            Some((cv, mv)) => {
                let i = find(cvs, cv).ok_or_else(|| {
                    bad(format!(
                        "column \"{}\": no CV \"{}\" in [data] y ({})",
                        quoted(header),
                        quoted(cv),
                        names()
                    ))
                })?;
                let j = find(mvs, mv).ok_or_else(|| {
                    bad(format!(
                        "column \"{}\": no {input_kind} \"{}\" in {input_key} ({})",
                        quoted(header),
                        quoted(mv),
                        names()
                    ))
                })?;
                if let Some(&(_, _, first)) = channels.iter().find(|&&(a, b, _)| (a, b) == (i, j)) {
                    return Err(bad(format!(
                        "columns {} and {} are both the channel {cv}:{mv}; give it once",
                        first + 1,
                        column + 1
                    )));
                }
                channels.push((i, j, column));
            }
            None => match index {
                None => index = Some(column),
                Some(first) => {
                    return Err(bad(format!(
                        "columns \"{}\" and \"{}\" are not channels (a channel's header is CV:MV, for example \"{}:{}\"); only one index column is allowed",
                        quoted(&headers[first]),
                        quoted(header),
                        quoted(&cvs[0]),
                        quoted(&mvs[0])
                    )));
                }
            },
        }
    }
    if channels.is_empty() {
        return Err(bad(format!(
            "has no channel column: head each with CV:MV, for example \"{}:{}\" ({})",
            quoted(&cvs[0]),
            quoted(&mvs[0]),
            names()
        )));
    }
    let mut requests: Vec<ColumnRequest> = channels
        .iter()
        .map(|&(_, _, column)| {
            ColumnRequest::required(
                &headers[column],
                "a step-response channel",
                "[model] step_response",
            )
        })
        .collect();
    if let Some(column) = index {
        requests.push(ColumnRequest::required(
            &headers[column],
            "the coefficients' index",
            "[model] step_response",
        ));
    }
    let mut table = read_columns(path, &requests, None, false)?;
    if table.n_rows == 0 {
        return Err(bad("has a header but no coefficients".to_string()));
    }
    if table.n_rows > MAX_STEP_COEFFICIENTS + 1 {
        return Err(bad(format!(
            "has {} rows; a DMC's model horizon, and so a table, has at most {MAX_STEP_COEFFICIENTS} coefficients",
            table.n_rows
        )));
    }
    // Row 0 of the table is s(1), or s(0) when the index starts at 0.
    let mut skip = 0;
    if let Some(column) = index {
        let values = table.values(channels.len()).unwrap_or_default();
        let first = values[0];
        if first != 0.0 && first != 1.0 {
            return Err(bad(format!(
                "index column \"{}\" starts at {}; it counts the samples after the step, from 0 or 1",
                quoted(&headers[column]),
                number(first)
            )));
        }
        if let Some(row) = (1..values.len()).find(|&r| values[r] != values[r - 1] + 1.0) {
            return Err(bad(format!(
                "index column \"{}\", line {}: {} after {}; the index counts samples one by one",
                quoted(&headers[column]),
                row + 2,
                number(values[row]),
                number(values[row - 1])
            )));
        }
        skip = usize::from(first == 0.0);
    }
    let (p, m) = (cvs.len(), mvs.len());
    let mut steps = vec![vec![Vec::new(); m]; p];
    for (k, &(i, j, column)) in channels.iter().enumerate() {
        let (_, values) = table.take(k).expect("a required column");
        if skip == 1 && values[0] != 0.0 {
            return Err(bad(format!(
                "column \"{}\", line 2 (sample 0): {}; the response at the step's own sample must be 0 (a controller's model is strictly proper)",
                quoted(&headers[column]),
                number(values[0])
            )));
        }
        steps[i][j] = values[skip..].to_vec();
    }
    if steps.iter().flatten().all(|s| s.iter().all(|&v| v == 0.0)) {
        return Err(bad(
            "has no coefficient other than zero: the model would have no effect".to_string(),
        ));
    }
    // A channel without a column: no effect, as long as the others.
    let length = table.n_rows - skip;
    for s in steps.iter_mut().flatten() {
        if s.is_empty() {
            s.resize(length, 0.0);
        }
    }
    Ok(ModelSpec::StepResponse {
        steps,
        integrating: match integrating.len() == cvs.len() {
            true => integrating.to_vec(),
            false => vec![false; cvs.len()],
        },
    })
}

/// The channel of `headers` a table's `name` is: the header itself, or else the one header
/// that is `name` followed by a `.` and a suffix (a historian's `TI205.PV` for a
/// controller's `TI205`), when exactly one is.
fn find(headers: &[String], name: &str) -> Option<usize> {
    if let Some(i) = headers.iter().position(|h| h == name) {
        return Some(i);
    }
    let mut tagged = headers.iter().enumerate().filter(|(_, h)| {
        h.strip_prefix(name)
            .is_some_and(|rest| rest.starts_with('.') && rest.len() > 1)
    });
    match (tagged.next(), tagged.next()) {
        (Some((i, _)), None) => Some(i),
        _ => None,
    }
}
