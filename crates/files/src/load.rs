//! A config's files read into the pipeline's inputs: the loop (with the nominal
//! simulation an S0 is identified from), and the record (the data's columns, the rows
//! selected into segments, the base case on the same rows).

use std::path::{Path, PathBuf};

use nomsens_config::{Config, ModelSource, NominalConfig, TimePoint, ZoneLimit};
use nomsens_pipeline::{
    BaseCase, Disturbances, Dropped, IdentifySpec, LoopSpec, Names, NominalSpec, Place, Provenance,
    Record, TimeRange, TimeStamp, Zone,
};

use crate::data::{
    ColumnKind, ColumnRequest, Columns, RawRecords, TimeCheck, read_columns, read_columns_with,
};
use crate::error::{Error, Result, listed, quoted};
use crate::select::Segments;

/// A pipeline error, with the file it belongs to.
pub(crate) fn pipeline_error(config: &Config) -> impl Fn(nomsens_pipeline::Error) -> Error + '_ {
    move |source| {
        let path = match source.place() {
            Place::Data => config.data.path.clone(),
            Place::NominalSimulation => match &config.nominal {
                NominalConfig::Identify(identify) => identify.path.clone(),
                _ => config.path.clone(),
            },
            Place::BaseCase => config
                .base
                .as_ref()
                .map_or_else(|| config.path.clone(), |b| b.path.clone()),
            _ => config.path.clone(),
        };
        Error::Pipeline { path, source }
    }
}

/// The loop of `config`, the nominal simulation read for an identified S0.
pub fn loop_spec(config: &Config) -> Result<LoopSpec> {
    let nominal = match &config.nominal {
        NominalConfig::Controller(spec) => NominalSpec::Controller(spec.clone()),
        NominalConfig::Given(spec) => NominalSpec::Given(spec.clone()),
        NominalConfig::Identify(file) => {
            let mut table = read_columns(
                &file.path,
                &[
                    ColumnRequest::required(
                        &file.set_point,
                        "the nominal simulation's set-point r",
                        "[nominal.identify] r",
                    ),
                    ColumnRequest::required(
                        &file.output,
                        "the nominal simulation's output y",
                        "[nominal.identify] y",
                    ),
                ],
                None,
                false,
            )?;
            let (_, set_point) = table.take(0).expect("required column");
            let (_, output) = table.take(1).expect("required column");
            NominalSpec::Identify(IdentifySpec {
                origin: file.path.display().to_string(),
                set_point,
                output,
                structure: file.structure,
                max_order: file.max_order,
            })
        }
    };
    let model = match &config.model {
        ModelSource::Given(spec) => spec.clone(),
        ModelSource::StepResponse(file) => crate::steps::read_step_response(
            &file.path,
            &config.data.columns.outputs,
            (
                &config.data.columns.inputs,
                &config.data.columns.disturbances,
            ),
            &file.integrating,
        )?,
    };
    Ok(LoopSpec {
        model,
        n_disturbances: config.data.columns.disturbances.len(),
        u_offset: config.u_offset.clone(),
        y_offset: config.y_offset.clone(),
        d_offset: config.d_offset.clone(),
        limits: config.limits.clone(),
        nominal,
    })
}

/// The record of a config, and what writing `y0.csv` needs of the file.
#[derive(Debug)]
pub struct Loaded {
    /// The record: the selected rows, in segments.
    pub record: Record,
    /// Where it comes from.
    pub provenance: Provenance,
    /// The input's records of the selected rows, repeated in `y0.csv`.
    pub raw: Option<RawRecords>,
    /// The rows of each segment in the file (0-based, under the header).
    pub segment_rows: Vec<std::ops::Range<usize>>,
    /// The header row.
    pub headers: Vec<String>,
}

/// Reads the loop's CSV (columns r, u, y, the time and the mode), selects the segments
/// to assess (the rows in the window, in automatic mode and with finite values, in runs
/// long enough for the settings), and reads the base case on the same rows.
pub fn load(config: &Config) -> Result<Loaded> {
    let columns = &config.data.columns;
    let selection = &config.data.selection;
    let unit = config.time_unit;
    let mut requests = Vec::new();
    for (names, role, key) in [
        (&columns.set_points, "the set-point r", "[data] r"),
        (&columns.inputs, "the controller output u", "[data] u"),
        (&columns.outputs, "the measured output y", "[data] y"),
        (
            &columns.disturbances,
            "the measured disturbance d",
            "[data] d",
        ),
    ] {
        for name in names {
            requests.push(ColumnRequest::required(name, role, key));
        }
    }
    // The zones' limit columns, after the signals: (CV, is high) per column read.
    let mut zone_columns = Vec::new();
    for (i, zone) in columns.zones.iter().enumerate() {
        let Some(zone) = zone else { continue };
        for (high, limit) in [(false, &zone.low), (true, &zone.high)] {
            if let ZoneLimit::Column(name) = limit {
                let end = if high { "high" } else { "low" };
                requests.push(ColumnRequest::required(
                    name,
                    &format!("the {end} limit of {}'s zone", columns.outputs[i]),
                    &format!("[zones.\"{}\"] {end}", columns.outputs[i]),
                ));
                zone_columns.push((i, high));
            }
        }
    }
    let n_signals = requests.len();
    let (time_name, explicit) = &columns.time;
    requests.push(ColumnRequest {
        header: time_name.clone(),
        role: "the time stamps".to_string(),
        rename_key: "[data] time".to_string(),
        required: *explicit,
        kind: ColumnKind::Time {
            unit_seconds: unit.seconds(),
        },
    });
    if let Some(mode) = &selection.mode {
        requests.push(ColumnRequest {
            header: mode.column.clone(),
            role: "the controller's mode".to_string(),
            rename_key: "[data] mode".to_string(),
            required: true,
            kind: ColumnKind::Flag {
                accepted: mode.auto.clone(),
            },
        });
    }
    let time_check = Some(TimeCheck {
        column: n_signals,
        sample_time: config.sample_time,
        unit: unit.symbol(),
    });
    let data_path = &config.data.path;
    let mut table = read_columns_with(data_path, &requests, time_check, true, &config.data.csv)?;
    let n_rows = table.n_rows;
    let time = table.values(n_signals);
    let zone_warnings = std::cell::RefCell::new(Vec::new());
    let window = |key: &str, point: Option<TimePoint>| -> Result<Option<f64>> {
        let Some(point) = point else {
            return Ok(None);
        };
        let invalid = |requirement: String| {
            Error::Config(nomsens_config::Error::InvalidSetting {
                path: config.path.clone(),
                field: format!("data.{key}"),
                requirement,
            })
        };
        if time.is_none() {
            return Err(invalid(format!(
                "selects by time, but {} has no time column \"{time_name}\"; set [data] time to its header",
                data_path.display()
            )));
        }
        match (point, table.iso_time) {
            (TimePoint::Number(value), None) => Ok(Some(value)),
            (TimePoint::DateTime { seconds, zoned }, Some(column_zoned)) => {
                if column_zoned && !zoned {
                    zone_warnings.borrow_mut().push(format!(
                        "[data] {key} has no zone but the time column's stamps do: it is read as UTC; add the zone (for example \"+01:00\") if it is local time."
                    ));
                }
                Ok(Some(seconds / unit.seconds()))
            }
            (TimePoint::Number(_), Some(_)) => Err(invalid(format!(
                "is a number, but the time column \"{time_name}\" holds date-times; give an ISO 8601 date-time such as \"2026-11-01T06:00:00\""
            ))),
            (TimePoint::DateTime { .. }, None) => Err(invalid(format!(
                "is a date-time, but the time column \"{time_name}\" holds numbers; give a number in time_unit ({})",
                unit.symbol()
            ))),
        }
    };
    let start = window("start", selection.start)?;
    let end = window("end", selection.end)?;
    let mut excluded = Vec::with_capacity(selection.exclude.len());
    for (index, &(first, last)) in selection.exclude.iter().enumerate() {
        let bound =
            |key: &str, point| window(&format!("exclude[{}].{key}", index + 1), Some(point));
        if let (Some(first), Some(last)) = (bound("start", first)?, bound("end", last)?) {
            excluded.push((first, last));
        }
    }
    let signals: Vec<&[f64]> = (0..n_signals)
        .map(|index| table.values(index).expect("required column"))
        .collect();
    let mode = selection
        .mode
        .as_ref()
        .and_then(|_| table.values(n_signals + 1));
    let in_window = |row: usize| {
        time.is_none_or(|time| {
            let t = time[row];
            start.is_none_or(|start| t >= start)
                && end.is_none_or(|end| t <= end)
                && !excluded
                    .iter()
                    .any(|&(first, last)| t >= first && t <= last)
        })
    };
    let keep = |row: usize| {
        in_window(row)
            && mode.is_none_or(|mode| mode[row] == 1.0)
            && signals.iter().all(|signal| signal[row].is_finite())
    };
    let required = config.settings.minimum_segment_length();
    let segments = Segments::find(n_rows, keep, required);
    if segments.kept.is_empty() {
        return Err(nothing_selected(
            config, &table, &segments, required, &in_window, n_signals,
        ));
    }
    let time_of = |row: usize| match (time, table.iso_time) {
        (Some(time), Some(zoned)) => TimeStamp::Iso(nomsens_config::time::format_iso(
            time[row] * unit.seconds(),
            zoned,
        )),
        (Some(time), None) => TimeStamp::Number(time[row]),
        (None, _) => TimeStamp::Number(row as f64 * config.sample_time),
    };
    let first = segments.kept.first().map_or(0, |range| range.start);
    let last = segments.kept.last().map_or(0, |range| range.end - 1);
    let time_range = TimeRange {
        first: time_of(first),
        last: time_of(last),
        from_column: time.is_some(),
    };
    // The time column is taken, not copied: nothing reads the table's copy again.
    let time_axis: Vec<f64> = match table.take(n_signals) {
        Some((_, time)) => segments.gather(time),
        None => segments.gather(
            (0..n_rows)
                .map(|row| row as f64 * config.sample_time)
                .collect(),
        ),
    };
    let (p, m) = (columns.outputs.len(), columns.inputs.len());
    let mut take = |index: usize| -> Vec<f64> {
        table
            .take(index)
            .map(|(_, values)| segments.gather(values))
            .unwrap_or_default()
    };
    // The set-point columns are those of the CVs without a zone.
    let n_r = columns.set_points.len();
    let q = columns.disturbances.len();
    let mut read_set_points = (0..n_r).map(&mut take).collect::<Vec<_>>().into_iter();
    let inputs: Vec<Vec<f64>> = (n_r..n_r + m).map(&mut take).collect();
    let outputs: Vec<Vec<f64>> = (n_r + m..n_r + m + p).map(&mut take).collect();
    let disturbances: Vec<Vec<f64>> = (n_r + m + p..n_r + m + p + q).map(&mut take).collect();
    let mut limit_columns = (n_r + m + p + q..n_signals).map(&mut take);
    let n_kept = time_axis.len();
    let mut zones: Vec<Option<Zone>> = columns
        .zones
        .iter()
        .map(|zone| {
            zone.as_ref().map(|zone| {
                let (low, low_name) = limit_of(&zone.low, n_kept);
                let (high, high_name) = limit_of(&zone.high, n_kept);
                Zone {
                    low_name,
                    high_name,
                    low,
                    high,
                }
            })
        })
        .collect();
    for &(i, high) in &zone_columns {
        let values = limit_columns.next().unwrap_or_default();
        if let Some(zone) = zones[i].as_mut() {
            if high {
                zone.high = values;
            } else {
                zone.low = values;
            }
        }
    }
    let mut set_point_names = columns.set_points.iter();
    let (set_points, set_point_names): (Vec<Vec<f64>>, Vec<String>) = zones
        .iter()
        .map(|zone| match zone {
            // Replaced by the zone's centre (`Record::with_zones`).
            Some(_) => (vec![0.0; n_kept], String::new()),
            None => (
                read_set_points.next().unwrap_or_default(),
                set_point_names.next().cloned().unwrap_or_default(),
            ),
        })
        .unzip();
    let zoned = zones.iter().any(Option::is_some);
    let names = Names {
        cvs: columns.outputs.clone(),
        mvs: columns.inputs.clone(),
        set_points: set_point_names,
    };
    let record = Record::new(
        names,
        time_axis,
        set_points,
        inputs,
        outputs,
        segments.lengths(),
    )
    .and_then(|record| {
        record.with_disturbances(Disturbances {
            names: columns.disturbances.clone(),
            values: disturbances,
        })
    })
    .and_then(|record| match zoned {
        true => record.with_zones(zones),
        false => Ok(record),
    })
    .map_err(pipeline_error(config))?
    .with_dropped(Dropped {
        segments: segments.dropped,
        samples: segments.n_selected
            - segments
                .kept
                .iter()
                .map(ExactSizeIterator::len)
                .sum::<usize>(),
    });
    // The base case is input too: read here so that a bad one fails before any output.
    let record = match &config.base {
        None => record,
        Some(base) => {
            let columns = match &base.columns {
                Some(columns) => columns.clone(),
                None => default_base_columns(&base.path, &columns.outputs)?,
            };
            let requests: Vec<ColumnRequest> = columns
                .iter()
                .map(|name| {
                    ColumnRequest::required(name, "the base-case output", "[assess] base_column")
                })
                .collect();
            let mut base_table = read_columns(&base.path, &requests, None, false)?;
            if base_table.n_rows != n_rows {
                return Err(Error::LengthMismatch {
                    path: base.path.clone(),
                    reference: data_path.clone(),
                    expected: n_rows,
                    found: base_table.n_rows,
                });
            }
            let outputs = (0..columns.len())
                .map(|i| {
                    base_table
                        .take(i)
                        .map(|(_, v)| segments.gather(v))
                        .unwrap_or_default()
                })
                .collect();
            record
                .with_base_case(BaseCase {
                    label: base.path.display().to_string(),
                    outputs,
                })
                .map_err(pipeline_error(config))?
        }
    };
    Ok(Loaded {
        record,
        provenance: Provenance {
            config: config.path.display().to_string(),
            data: data_path.display().to_string(),
            time_unit: unit,
            time_range,
            warnings: zone_warnings.into_inner(),
        },
        raw: table.raw.take(),
        segment_rows: segments.kept.clone(),
        headers: table.headers.clone(),
    })
}

/// The base case's columns by default: the CVs' own headers, or for one CV `y` when the
/// file has no column of its header (the historical default of a SISO config).
fn default_base_columns(path: &Path, cvs: &[String]) -> Result<Vec<String>> {
    if let [cv] = cvs
        && cv != "y"
    {
        let optional = |name: &str| ColumnRequest {
            required: false,
            ..ColumnRequest::required(name, "the base-case output", "[assess] base_column")
        };
        let table = read_columns(path, &[optional(cv), optional("y")], None, false)?;
        if table.values(0).is_none() && table.values(1).is_some() {
            return Ok(vec!["y".to_string()]);
        }
    }
    Ok(cvs.to_vec())
}

/// The error when no segment is left: too short a record, a window or a mode that
/// selects nothing, or bad values everywhere.
fn nothing_selected(
    config: &Config,
    table: &Columns,
    segments: &Segments,
    required: usize,
    in_window: &dyn Fn(usize) -> bool,
    n_signals: usize,
) -> Error {
    let path: PathBuf = config.data.path.clone();
    let selection = &config.data.selection;
    let n_rows = table.n_rows;
    let purpose = format!(
        "acf_lags = {} (at most a quarter of the record)",
        config.settings.acf_lags()
    );
    let plain = selection.mode.is_none()
        && selection.start.is_none()
        && selection.end.is_none()
        && selection.exclude.is_empty()
        && segments.n_selected == n_rows;
    if plain {
        return Error::TooFewSamples {
            path,
            purpose,
            required,
            found: n_rows,
        };
    }
    let windowed = selection.start.is_some() || selection.end.is_some();
    if windowed && !(0..n_rows).any(in_window) {
        return Error::NothingSelected {
            path,
            what: "no sample lies between [data] start and end; check them against the time column"
                .to_string(),
        };
    }
    // The mode column is requested only with a mode selection.
    let flags = selection
        .mode
        .as_ref()
        .and_then(|_| table.values(n_signals + 1));
    if let (Some(mode), Some(flags)) = (&selection.mode, flags)
        && !flags.contains(&1.0)
    {
        return Error::NothingSelected {
            path,
            what: format!(
                "no sample of the mode column \"{}\" is one of {} ([data] auto): the loop is never in automatic; list its automatic values in [data] auto",
                quoted(&mode.column),
                listed(mode.auto.iter().map(|a| format!("\"{}\"", quoted(a))))
            ),
        };
    }
    if segments.n_selected == 0 {
        return Error::NothingSelected {
            path,
            what:
                "every selected sample has a bad value in r, u or y (bad_values = \"drop_segment\")"
                    .to_string(),
        };
    }
    Error::NothingSelected {
        path,
        what: format!(
            "{} selected segments, the longest {} samples, but {purpose} needs at least {required} in a segment; lower acf_lags or select longer periods",
            segments.dropped, segments.longest
        ),
    }
}

/// The config at `path`: its text read, then parsed and checked.
pub fn read_config(path: &Path) -> Result<Config> {
    let text = read_text(path)?;
    Ok(Config::from_toml(&text, path)?)
}

/// The batch manifest at `path`: `[[loop]]` tables, each with a name and a config.
pub fn read_manifest(path: &Path) -> Result<Vec<nomsens_config::LoopEntry>> {
    let text = read_text(path)?;
    Ok(nomsens_config::parse_manifest(&text, path)?)
}

/// The most bytes a config or a batch manifest may have.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// A config's or manifest's text: a regular file of at most [`MAX_CONFIG_BYTES`], UTF-8.
fn read_text(path: &Path) -> Result<String> {
    let bytes = crate::data::read_file(path, Some(MAX_CONFIG_BYTES))?;
    String::from_utf8(bytes).map_err(|error| Error::Read {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, error),
    })
}

/// A zone limit's values over `n` samples and its name: a column's are read later (an
/// empty vector here, its header as the name), a constant's repeated.
fn limit_of(limit: &ZoneLimit, n: usize) -> (Vec<f64>, String) {
    match limit {
        ZoneLimit::Column(name) => (Vec::new(), name.clone()),
        ZoneLimit::Constant(value) => (vec![*value; n], value.to_string()),
    }
}
