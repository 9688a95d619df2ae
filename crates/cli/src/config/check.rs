//! The checks that serde cannot express, which turn the raw `[data]`, `[model]` and
//! `[assess]` tables into checked specs: required keys with a hint, ranges, limits that
//! size allocations, and paths resolved against the config's directory.

use std::path::{Path, PathBuf};

use nomsens_lti::MAX_DELAY_SAMPLES;

use super::raw::{BadValuesName, DecimalName, DelimiterName, RawAssess, RawData, RawModel};
use super::spec::{
    AssessSpec, BaseSpec, ColumnNames, DataSpec, Domain, ModeSelection, ModelSpec, Selection,
    TimePoint,
};
use super::toml_error::table_name;
use super::{MAX_ACF_LAGS, MAX_MODEL_ERROR_LENGTH, MAX_REPLICATES, multivariable};
use crate::data::{BadValues, CsvOptions};
use crate::error::{Error, Result, quoted};
use crate::time::{TimeUnit, parse_iso};

pub(super) fn check_data(c: &Checker<'_>, data: RawData, multivariable: bool) -> Result<DataSpec> {
    let time_point = |value: Option<toml::Value>, key: &str| -> Result<Option<TimePoint>> {
        let field = format!("data.{key}");
        match value {
            None => Ok(None),
            Some(toml::Value::Integer(value)) => Ok(Some(TimePoint::Number(value as f64))),
            Some(toml::Value::Float(value)) if value.is_finite() => {
                Ok(Some(TimePoint::Number(value)))
            }
            Some(toml::Value::String(text)) => match text.trim().parse::<f64>() {
                Ok(value) if value.is_finite() => Ok(Some(TimePoint::Number(value))),
                _ => parse_iso(&text)
                    .map(|date_time| {
                        Some(TimePoint::DateTime {
                            seconds: date_time.seconds,
                            zoned: date_time.zoned,
                        })
                    })
                    .map_err(|reason| {
                        c.invalid(
                            &field,
                            format!(
                                "= \"{}\" is not a time-column value ({reason}); give a number in time_unit or an ISO 8601 date-time such as \"2026-11-01T06:00:00\"",
                                quoted(&text)
                            ),
                        )
                    }),
            },
            Some(toml::Value::Datetime(date_time)) => parse_iso(&date_time.to_string())
                .map(|date_time| {
                        Some(TimePoint::DateTime {
                            seconds: date_time.seconds,
                            zoned: date_time.zoned,
                        })
                    })
                .map_err(|reason| {
                    c.invalid(&field, format!("= {date_time} needs a date and a time of day ({reason})"))
                }),
            Some(other) => Err(c.invalid(
                &field,
                format!(
                    "must be a number or an ISO 8601 date-time, got {}",
                    other.type_str()
                ),
            )),
        }
    };
    let start = time_point(data.start, "start")?;
    let end = time_point(data.end, "end")?;
    if let (Some(start), Some(end)) = (start, end) {
        let ordered = match (start, end) {
            (TimePoint::Number(a), TimePoint::Number(b))
            | (TimePoint::DateTime { seconds: a, .. }, TimePoint::DateTime { seconds: b, .. }) => {
                a <= b
            }
            _ => {
                return Err(c.invalid(
                    "data.end",
                    "and data.start must both be numbers or both date-times",
                ));
            }
        };
        if !ordered {
            return Err(c.invalid("data.end", "is before data.start"));
        }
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
    if multivariable {
        multivariable::check_names(c, &data.r, &data.u, &data.y)?;
    }
    Ok(DataSpec {
        path: c.resolve(&c.required(data.path, "data", "path", "the loop's CSV")?),
        columns: ColumnNames {
            set_points: data.r.into_vec(),
            inputs: data.u.into_vec(),
            outputs: data.y.into_vec(),
            time: match data.time {
                Some(name) => (name, true),
                None => ("t".to_string(), false),
            },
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
        selection: Selection { start, end, mode },
    })
}

pub(super) fn check_model(
    c: &Checker<'_>,
    model: RawModel,
    sample_time: f64,
    unit: TimeUnit,
) -> Result<ModelSpec> {
    multivariable::refuse_state_space_keys(c, &model)?;
    let dead_time = match model.dead_time {
        None => 0.0,
        Some(multivariable::DeadTimes::Scalar(value)) => value,
        Some(multivariable::DeadTimes::Matrix(_)) => {
            return Err(c.invalid(
                "model.dead_time",
                "is a matrix, but num and den are one transfer function; give one dead time",
            ));
        }
    };
    let unit = unit.symbol();
    if !(dead_time.is_finite() && dead_time >= 0.0) {
        return Err(c.invalid(
            "model.dead_time",
            format!("must be a non-negative time in time_unit ({unit}), got {dead_time}"),
        ));
    }
    let samples = dead_time / sample_time;
    // Checked here, before anything is sized by it: the delay becomes a shift register.
    if samples > MAX_DELAY_SAMPLES as f64 {
        return Err(c.invalid(
            "model.dead_time",
            format!(
                "= {dead_time} {unit} is {samples:.3e} samples of {sample_time} {unit}; at most {MAX_DELAY_SAMPLES} samples are supported"
            ),
        ));
    }
    if model.domain == Domain::Discrete
        && (samples - samples.round()).abs() > 1e-9 * samples.max(1.0)
    {
        let (below, above) = (samples.floor(), samples.ceil());
        return Err(c.invalid(
            "model.dead_time",
            format!(
                "= {dead_time} {unit} is {samples:.4} samples of {sample_time} {unit}, but a discrete model's dead time is a whole number of samples, given in {unit}: write dead_time = {} ({below} samples) or {} ({above} samples)",
                below * sample_time,
                above * sample_time
            ),
        ));
    }
    let mut offsets = [None, None];
    for (slot, (key, value)) in offsets.iter_mut().zip([
        ("model.u_offset", model.u_offset),
        ("model.y_offset", model.y_offset),
    ]) {
        *slot = match value {
            None => None,
            Some(multivariable::Values::Scalar(v)) if v.is_finite() => Some(v),
            Some(multivariable::Values::Scalar(_)) => {
                return Err(c.invalid(key, "must be a finite number (in the data's units)"));
            }
            Some(multivariable::Values::List(_)) => {
                return Err(c.invalid(
                    key,
                    "is a list, but the loop has one MV and one CV; give one number",
                ));
            }
        };
    }
    let siso = |value: Option<multivariable::Polynomials>, key: &str, hint: &str| {
        match c.required(value, "model", key, hint)? {
            multivariable::Polynomials::Siso(coefficients) => Ok(coefficients),
            multivariable::Polynomials::Mimo(_) => Err(c.invalid(
                &format!("model.{key}"),
                "is a transfer matrix, but [data] names one r, u and y column; list the columns, one per CV and MV",
            )),
        }
    };
    Ok(ModelSpec {
        num: siso(model.num, "num", "the numerator coefficients")?,
        den: siso(model.den, "den", "the denominator coefficients")?,
        dead_time,
        domain: model.domain,
        u_offset: offsets[0],
        y_offset: offsets[1],
    })
}

pub(super) fn check_assess(c: &Checker<'_>, assess: RawAssess) -> Result<AssessSpec> {
    if !(1..=MAX_ACF_LAGS).contains(&assess.acf_lags) {
        return Err(c.invalid(
            "assess.acf_lags",
            format!(
                "must be between 1 and {MAX_ACF_LAGS}, got {}",
                assess.acf_lags
            ),
        ));
    }
    if !(assess.ivar_lower > 0.0 && assess.ivar_lower <= 1.0) {
        return Err(c.invalid(
            "assess.ivar_lower",
            format!("must be in (0, 1], got {}", assess.ivar_lower),
        ));
    }
    if !(assess.ivar_upper.is_finite() && assess.ivar_upper >= 1.0) {
        return Err(c.invalid(
            "assess.ivar_upper",
            format!("must be at least 1, got {}", assess.ivar_upper),
        ));
    }
    if assess
        .model_error_length
        .is_some_and(|l| !(1..=MAX_MODEL_ERROR_LENGTH).contains(&l))
    {
        return Err(c.invalid(
            "assess.model_error_length",
            format!(
                "must be between 1 and {MAX_MODEL_ERROR_LENGTH} samples, got {}",
                assess.model_error_length.unwrap_or(0)
            ),
        ));
    }
    let min = nomsens_assess::MIN_REPLICATES;
    if !(min..=MAX_REPLICATES).contains(&assess.bootstrap_replicates) {
        return Err(c.invalid(
            "assess.bootstrap_replicates",
            format!(
                "must be between {min} and {MAX_REPLICATES}, got {}",
                assess.bootstrap_replicates
            ),
        ));
    }
    if !(assess.confidence > 0.5 && assess.confidence < 1.0) {
        return Err(c.invalid(
            "assess.confidence",
            format!("must lie in (0.5, 1), got {}", assess.confidence),
        ));
    }
    Ok(AssessSpec {
        acf_lags: assess.acf_lags,
        base: assess.base.map(|base| BaseSpec {
            path: c.resolve(&base),
            column: assess.base_column,
        }),
        ivar_lower: assess.ivar_lower,
        ivar_upper: assess.ivar_upper,
        model_error_length: assess.model_error_length,
        bootstrap_replicates: assess.bootstrap_replicates,
        confidence: assess.confidence,
        seed: assess.seed,
    })
}

/// Checks required keys and value ranges of one config, naming the dotted key.
pub(super) struct Checker<'a> {
    path: &'a Path,
    directory: PathBuf,
}

impl<'a> Checker<'a> {
    pub(super) fn new(path: &'a Path) -> Self {
        let directory = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::new(),
        };
        Self { path, directory }
    }

    /// `value`, or an error naming the key and what to set it to.
    pub(super) fn required<T>(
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

    pub(super) fn invalid(&self, field: &str, requirement: impl Into<String>) -> Error {
        Error::InvalidSetting {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            requirement: requirement.into(),
        }
    }

    pub(super) fn positive(&self, value: f64, field: &str) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(field, format!("must be a positive number, got {value}")))
        }
    }

    pub(super) fn resolve(&self, file: &str) -> PathBuf {
        self.directory.join(file)
    }
}
