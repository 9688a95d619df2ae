//! The checks that serde cannot express: required keys with a hint, ranges, shapes, and
//! paths resolved against the config's directory; and the helpers every table's checks
//! share (matrices, per-channel lists, limits).

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use nomsens_mpc::MAX_MIMO_CHANNELS;
use nomsens_pipeline::{Limits, Settings, SettingsSpec};

use crate::error::{Error, Result, quoted};
use crate::raw::{
    BadValuesName, DecimalName, DelimiterName, Names, RawAssess, RawData, RawLimit, RawZone, Values,
};
use crate::spec::{
    BadValues, BaseSpec, ColumnNames, CsvOptions, DataSpec, ModeSelection, Selection, TimePoint,
    ZoneLimit, ZoneSpec,
};
use crate::time::parse_iso;
use crate::toml_error::table_name;

/// Checks required keys and value ranges of one config, naming the dotted key.
pub(crate) struct Checker<'a> {
    path: &'a Path,
    directory: PathBuf,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(path: &'a Path) -> Self {
        let directory = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::new(),
        };
        Self { path, directory }
    }

    /// `value`, or an error naming the key and what to set it to.
    pub(crate) fn required<T>(
        &self,
        value: Option<T>,
        table: &str,
        key: &str,
        hint: &str,
    ) -> Result<T> {
        value.ok_or_else(|| Error::MissingKey {
            path: self.path.to_path_buf(),
            table: table_name(table),
            key: key.to_string(),
            hint: format!("; set it to {hint}"),
        })
    }

    pub(crate) fn invalid(&self, field: &str, requirement: impl Into<String>) -> Error {
        Error::InvalidSetting {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            requirement: requirement.into(),
        }
    }

    pub(crate) fn positive(&self, value: f64, field: &str) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(
                field,
                format!("must be a positive number, got {}", crate::number(value)),
            ))
        }
    }

    pub(crate) fn resolve(&self, file: &str) -> PathBuf {
        self.directory.join(file)
    }
}

/// The `[data]` table: the file, the columns (one per channel), the dialect and the
/// selection.
pub(crate) fn check_data(
    c: &Checker<'_>,
    data: RawData,
    zones: Option<std::collections::BTreeMap<String, RawZone>>,
) -> Result<DataSpec> {
    let time_point = |value: Option<toml::Value>, key: &str| -> Result<Option<TimePoint>> {
        let field = format!("data.{key}");
        let date_time = |d: crate::time::DateTime| TimePoint::DateTime {
            seconds: d.seconds,
            zoned: d.zoned,
        };
        match value {
            None => Ok(None),
            Some(toml::Value::Integer(value)) => Ok(Some(TimePoint::Number(value as f64))),
            Some(toml::Value::Float(value)) if value.is_finite() => Ok(Some(TimePoint::Number(value))),
            Some(toml::Value::String(text)) => match text.trim().parse::<f64>() {
                Ok(value) if value.is_finite() => Ok(Some(TimePoint::Number(value))),
                _ => parse_iso(&text).map(|d| Some(date_time(d))).map_err(|reason| {
                    c.invalid(
                        &field,
                        format!(
                            "= \"{}\" is not a time-column value ({reason}); give a number in time_unit or an ISO 8601 date-time such as \"2026-11-01T06:00:00\"",
                            quoted(&text)
                        ),
                    )
                }),
            },
            Some(toml::Value::Datetime(value)) => parse_iso(&value.to_string())
                .map(|d| Some(date_time(d)))
                .map_err(|reason| {
                    c.invalid(&field, format!("= {value} needs a date and a time of day ({reason})"))
                }),
            Some(other) => Err(c.invalid(
                &field,
                format!("must be a number or an ISO 8601 date-time, got {}", other.type_str()),
            )),
        }
    };
    let start = time_point(data.start, "start")?;
    let end = time_point(data.end, "end")?;
    let ordered = |start: TimePoint, end: TimePoint, table: &str| -> Result<()> {
        let ordered = match (start, end) {
            (TimePoint::Number(a), TimePoint::Number(b))
            | (TimePoint::DateTime { seconds: a, .. }, TimePoint::DateTime { seconds: b, .. }) => {
                a <= b
            }
            _ => {
                return Err(c.invalid(
                    &format!("{table}end"),
                    format!("and {table}start must both be numbers or both date-times"),
                ));
            }
        };
        if ordered {
            Ok(())
        } else {
            Err(c.invalid(&format!("{table}end"), format!("is before {table}start")))
        }
    };
    if let (Some(start), Some(end)) = (start, end) {
        ordered(start, end, "data.")?;
    }
    let mut exclude = Vec::with_capacity(data.exclude.len());
    for (index, window) in data.exclude.into_iter().enumerate() {
        let key = |k: &str| format!("exclude[{}].{k}", index + 1);
        let table = format!("data.exclude #{}", index + 1);
        let hint = "the period's first (or last) time stamp: a number or an ISO 8601 date-time";
        let start = c.required(
            time_point(window.start, &key("start"))?,
            &table,
            "start",
            hint,
        )?;
        let end = c.required(time_point(window.end, &key("end"))?, &table, "end", hint)?;
        ordered(start, end, &format!("data.exclude[{}].", index + 1))?;
        exclude.push((start, end));
    }
    let mode = match (data.mode, data.auto) {
        (Some(column), auto) => {
            let auto = auto.unwrap_or_else(|| vec!["AUTO".to_string()]);
            if auto.is_empty() || auto.iter().any(|value| value.trim().is_empty()) {
                return Err(c.invalid(
                    "data.auto",
                    "must list the mode column's values that mean automatic, such as [\"AUTO\", \"CAS\"]",
                ));
            }
            Some(ModeSelection { column, auto })
        }
        (None, Some(_)) => {
            return Err(c.invalid(
                "data.auto",
                "needs data.mode, the column holding the controller's mode",
            ));
        }
        (None, None) => None,
    };
    let delimiter = data.delimiter.map(|name| match name {
        DelimiterName::Comma => b',',
        DelimiterName::Semicolon => b';',
        DelimiterName::Tab => b'\t',
        DelimiterName::Bar => b'|',
    });
    let decimal = data.decimal.map(|name| match name {
        DecimalName::Point => b'.',
        DecimalName::Comma => b',',
    });
    if delimiter == Some(b',') && decimal == Some(b',') {
        return Err(c.invalid(
            "data.decimal",
            "= \",\" cannot go with delimiter = \",\"; set delimiter to the file's (usually \";\")",
        ));
    }
    let columns = check_names(c, data.r, data.u, data.y, data.d, zones)?;
    Ok(DataSpec {
        path: c.resolve(&c.required(data.path, "data", "path", "the loop's CSV")?),
        columns: ColumnNames {
            time: match data.time {
                Some(name) => (name, true),
                None => ("t".to_string(), false),
            },
            ..columns
        },
        csv: CsvOptions {
            delimiter,
            decimal,
            skip_rows: data.skip_rows,
            bad_values: match data.bad_values {
                BadValuesName::Error => BadValues::Error,
                BadValuesName::DropSegment => BadValues::DropSegment,
            },
        },
        selection: Selection {
            start,
            end,
            mode,
            exclude,
        },
    })
}

/// The column lists: non-empty (the DVs may be none, the set-points too when every CV has
/// a zone), within the channel limit, one set-point per CV without a zone, no header used
/// twice; and the zones, each keyed by a CV's header.
fn check_names(
    c: &Checker<'_>,
    r: Option<Names>,
    u: Names,
    y: Names,
    d: Option<Names>,
    zones: Option<std::collections::BTreeMap<String, RawZone>>,
) -> Result<ColumnNames> {
    let (u, y) = (u.into_vec(), y.into_vec());
    let d = d.map(Names::into_vec).unwrap_or_default();
    for (key, names) in [("data.u", &u), ("data.y", &y)] {
        if names.is_empty() {
            return Err(c.invalid(
                key,
                "is an empty list; name one column per CV (y) or MV (u)",
            ));
        }
    }
    let zones = check_zones(c, zones.unwrap_or_default(), &y)?;
    let n_zoned = zones.iter().filter(|z| z.is_some()).count();
    let r = match r {
        Some(r) => r.into_vec(),
        None if n_zoned == y.len() => Vec::new(),
        None => vec![crate::raw::default_r()],
    };
    if r.is_empty() && n_zoned < y.len() {
        return Err(c.invalid(
            "data.r",
            "is an empty list; name one set-point column per CV without a zone",
        ));
    }
    for (key, names) in [
        ("data.r", &r),
        ("data.u", &u),
        ("data.y", &y),
        ("data.d", &d),
    ] {
        if names.len() > MAX_MIMO_CHANNELS {
            return Err(c.invalid(
                key,
                format!(
                    "lists {} columns; at most {MAX_MIMO_CHANNELS} CVs, {MAX_MIMO_CHANNELS} MVs and {MAX_MIMO_CHANNELS} DVs are supported",
                    names.len()
                ),
            ));
        }
    }
    if r.len() != y.len() - n_zoned {
        return Err(c.invalid(
            "data.r",
            if n_zoned == 0 {
                format!(
                    "lists {} set-point columns but data.y lists {} outputs; give one set-point per CV, in the order of data.y",
                    r.len(),
                    y.len()
                )
            } else {
                format!(
                    "lists {} set-point columns but {} of the {} CVs of data.y have no zone; give one set-point per CV without a zone, in the order of data.y (a CV with a zone has none)",
                    r.len(),
                    y.len() - n_zoned,
                    y.len()
                )
            },
        ));
    }
    let mut zone_columns: Vec<(String, &String)> = Vec::new();
    for (zone, cv) in zones.iter().zip(&y) {
        let Some(zone) = zone else { continue };
        for (limit, end) in [(&zone.low, "low"), (&zone.high, "high")] {
            if let ZoneLimit::Column(name) = limit {
                zone_columns.push((format!("zones.\"{}\".{end}", quoted(cv)), name));
            }
        }
    }
    let all: Vec<(String, &String)> = r
        .iter()
        .map(|n| ("data.r".to_string(), n))
        .chain(u.iter().map(|n| ("data.u".to_string(), n)))
        .chain(y.iter().map(|n| ("data.y".to_string(), n)))
        .chain(d.iter().map(|n| ("data.d".to_string(), n)))
        .chain(zone_columns)
        .collect();
    for (index, (key, name)) in all.iter().enumerate() {
        if let Some((other, _)) = all[..index].iter().find(|(_, n)| n == name) {
            return Err(c.invalid(
                key,
                format!(
                    "names the column \"{}\" that {other} names too; each set-point, MV, CV, DV and zone limit is a column of its own",
                    quoted(name)
                ),
            ));
        }
    }
    Ok(ColumnNames {
        set_points: r,
        zones,
        inputs: u,
        outputs: y,
        disturbances: d,
        time: ("t".to_string(), false),
    })
}

/// The `[zones]` tables: each keyed by a CV's header of `data.y`, with at least one
/// limit; constants not NaN, and low ≤ high where both are constants.
fn check_zones(
    c: &Checker<'_>,
    zones: std::collections::BTreeMap<String, RawZone>,
    y: &[String],
) -> Result<Vec<Option<ZoneSpec>>> {
    let mut out = vec![None; y.len()];
    for (cv, zone) in zones {
        let key = format!("zones.\"{}\"", quoted(&cv));
        let Some(index) = y.iter().position(|name| *name == cv) else {
            let hint = crate::suggest::closest(&cv, y.iter().map(String::as_str))
                .map_or_else(String::new, |name| {
                    format!(" (did you mean \"{}\"?)", quoted(name))
                });
            return Err(c.invalid(
                &key,
                format!("is not a CV: a zone is keyed by a header of data.y{hint}"),
            ));
        };
        let limit = |value: Option<RawLimit>, end: &str, open: f64| -> Result<ZoneLimit> {
            match value {
                None => Ok(ZoneLimit::Constant(open)),
                Some(RawLimit::Column(name)) if name.trim().is_empty() => Err(c.invalid(
                    &format!("{key}.{end}"),
                    "is an empty header; give a column's header or a number",
                )),
                Some(RawLimit::Column(name)) => Ok(ZoneLimit::Column(name)),
                Some(RawLimit::Constant(v)) if v.is_nan() => Err(c.invalid(
                    &format!("{key}.{end}"),
                    "is NaN; give a number (inf for an open end) or a column's header",
                )),
                Some(RawLimit::Constant(v)) => Ok(ZoneLimit::Constant(v)),
            }
        };
        if zone.low.is_none() && zone.high.is_none() {
            return Err(c.invalid(
                &key,
                "has neither low nor high; a zone needs at least one limit (a CV with neither is not controlled)",
            ));
        }
        let spec = ZoneSpec {
            low: limit(zone.low, "low", f64::NEG_INFINITY)?,
            high: limit(zone.high, "high", f64::INFINITY)?,
        };
        if let (ZoneLimit::Constant(low), ZoneLimit::Constant(high)) = (&spec.low, &spec.high)
            && !(low <= high && *low != f64::INFINITY && *high != f64::NEG_INFINITY)
        {
            return Err(c.invalid(
                &key,
                format!(
                    "has low = {} above high = {}; a zone is an interval, low ≤ high",
                    nomsens_lti::number_text(*low),
                    nomsens_lti::number_text(*high)
                ),
            ));
        }
        out[index] = Some(spec);
    }
    Ok(out)
}

/// The `[assess]` table: the settings (validated by the pipeline) and the base case.
pub(crate) fn check_assess(
    c: &Checker<'_>,
    assess: RawAssess,
    cvs: &[String],
) -> Result<(Settings, Option<BaseSpec>)> {
    let settings = Settings::new(SettingsSpec {
        acf_lags: assess.acf_lags,
        ivar_lower: assess.ivar_lower,
        ivar_upper: assess.ivar_upper,
        model_error_length: assess.model_error_length,
        bootstrap_replicates: assess.bootstrap_replicates,
        confidence: assess.confidence,
        seed: assess.seed,
    })
    .map_err(|error| pipeline_setting(c, error))?;
    let base = match assess.base {
        None => None,
        Some(base) => {
            let columns = assess.base_column.map(Names::into_vec);
            if let Some(columns) = &columns
                && columns.len() != cvs.len()
            {
                return Err(c.invalid(
                    "assess.base_column",
                    format!(
                        "lists {} columns; give one per CV ({}), in the order of data.y",
                        columns.len(),
                        cvs.len()
                    ),
                ));
            }
            Some(BaseSpec {
                path: c.resolve(&base),
                columns,
            })
        }
    };
    Ok((settings, base))
}

/// A pipeline's invalid setting as this config's.
pub(crate) fn pipeline_setting(c: &Checker<'_>, error: nomsens_pipeline::Error) -> Error {
    match error {
        nomsens_pipeline::Error::InvalidSetting {
            field, requirement, ..
        } => c.invalid(&field, requirement),
        other => c.invalid("assess", other.to_string()),
    }
}

/// The most states a model, a disturbance model or a controller may have: their nominal
/// loop is reduced by dense algebra (`minreal`), O(n³).
const MAX_STATES: usize = nomsens_lti::MAX_DENSE_ORDER;

/// Refuses a dimension above [`MAX_STATES`] before anything is sized by it.
pub(crate) fn bounded_states(c: &Checker<'_>, key: &str, n: usize) -> Result<usize> {
    if n > MAX_STATES {
        return Err(c.invalid(
            key,
            format!("has {n} rows (states); at most {MAX_STATES} are supported"),
        ));
    }
    Ok(n)
}

/// A matrix written as rows, checked to be `expected` (rows, columns) and finite;
/// `meaning` explains the expected shape.
pub(crate) fn matrix(
    c: &Checker<'_>,
    key: &str,
    rows: Vec<Vec<f64>>,
    expected: (usize, usize),
    meaning: &str,
) -> Result<DMatrix<f64>> {
    if let Some(first) = rows.first()
        && let Some((index, row)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != first.len())
    {
        return Err(c.invalid(
            key,
            format!(
                "has ragged rows: row {} has {} entries, row 1 has {}; every row of a matrix must be equally long",
                index + 1,
                row.len(),
                first.len()
            ),
        ));
    }
    // An empty list is a matrix with no rows: any column count fits it.
    let found = if rows.is_empty() {
        (0, expected.1)
    } else {
        (rows.len(), rows[0].len())
    };
    if found != expected {
        return Err(c.invalid(
            key,
            format!(
                "must be {} × {} ({meaning}), got {} × {}",
                expected.0, expected.1, found.0, found.1
            ),
        ));
    }
    if let Some((i, j)) = rows
        .iter()
        .enumerate()
        .find_map(|(i, r)| r.iter().position(|v| !v.is_finite()).map(|j| (i, j)))
    {
        return Err(c.invalid(
            key,
            format!("has a non-finite entry at row {}, column {}", i + 1, j + 1),
        ));
    }
    Ok(DMatrix::from_fn(expected.0, expected.1, |i, j| rows[i][j]))
}

/// The number of rows of a required matrix (its first dimension), or an error.
pub(crate) fn rows_of(
    c: &Checker<'_>,
    table: &str,
    key: &str,
    value: &Option<Vec<Vec<f64>>>,
    hint: &str,
) -> Result<usize> {
    match value {
        Some(rows) => Ok(rows.len()),
        None => Err(c.required::<()>(None, table, key, hint).unwrap_err()),
    }
}

/// A vector of `expected` values, finite (or ±∞ where `infinite_ok`).
pub(crate) fn vector(
    c: &Checker<'_>,
    key: &str,
    values: Vec<f64>,
    expected: usize,
    meaning: &str,
    infinite_ok: bool,
) -> Result<Vec<f64>> {
    if values.len() != expected {
        return Err(c.invalid(
            key,
            format!(
                "must list {expected} values ({meaning}), got {}",
                values.len()
            ),
        ));
    }
    if let Some(index) = values
        .iter()
        .position(|v| v.is_nan() || (!infinite_ok && v.is_infinite()))
    {
        return Err(c.invalid(
            key,
            if expected == 1 {
                "must be a finite number".to_string()
            } else {
                format!("has a non-finite value at position {}", index + 1)
            },
        ));
    }
    Ok(values)
}

/// A per-channel list, or one number for every channel; finite.
pub(crate) fn per_channel(
    c: &Checker<'_>,
    key: &str,
    value: Values,
    expected: usize,
    meaning: &str,
) -> Result<Vec<f64>> {
    per_channel_with(c, key, value, (expected, meaning), false)
}

/// As [`per_channel`], ±∞ allowed where `infinite_ok` (a limit that is none).
pub(crate) fn per_channel_with(
    c: &Checker<'_>,
    key: &str,
    value: Values,
    (expected, meaning): (usize, &str),
    infinite_ok: bool,
) -> Result<Vec<f64>> {
    match value {
        Values::Scalar(v) => vector(c, key, vec![v; expected], expected, meaning, infinite_ok),
        Values::List(list) => vector(c, key, list, expected, meaning, infinite_ok),
    }
}

/// MV limits: `u_min`, `u_max` or both (the other side unbounded), one number for every MV
/// or one per MV, u_min ≤ u_max, neither holding every sample at a limit.
pub(crate) fn limits(
    c: &Checker<'_>,
    table: &str,
    u_min: Option<Values>,
    u_max: Option<Values>,
    m: usize,
) -> Result<Option<Limits>> {
    let expand = |value: Values| match value {
        Values::Scalar(v) => vec![v; m],
        Values::List(list) => list,
    };
    let (lo, hi) = match (u_min.map(expand), u_max.map(expand)) {
        (None, None) => return Ok(None),
        (Some(lo), None) => (lo, vec![f64::INFINITY; m]),
        (None, Some(hi)) => (vec![f64::NEG_INFINITY; m], hi),
        (Some(lo), Some(hi)) => (lo, hi),
    };
    let lo = vector(c, &format!("{table}.u_min"), lo, m, "one per MV", true)?;
    let hi = vector(c, &format!("{table}.u_max"), hi, m, "one per MV", true)?;
    if let Some(j) = (0..m).find(|&j| lo[j] > hi[j]) {
        return Err(c.invalid(
            &format!("{table}.u_min"),
            format!(
                "is above u_max for MV {} ({} > {}); each lower limit must be at most its upper limit",
                j + 1,
                crate::number(lo[j]),
                crate::number(hi[j])
            ),
        ));
    }
    if let Some(j) = (0..m).find(|&j| lo[j] == f64::INFINITY || hi[j] == f64::NEG_INFINITY) {
        return Err(c.invalid(
            &format!("{table}.u_min"),
            format!("and u_max leave no value for MV {}: a lower limit of +inf or an upper limit of -inf holds every sample at a limit", j + 1),
        ));
    }
    Ok(Some(Limits {
        u_min: lo,
        u_max: hi,
    }))
}
