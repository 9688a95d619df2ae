//! One assessment, from a checked config to an [`Assessment`]: load, build G0 and S0,
//! compute ŷ, y0, the indices and the diagnosis.

use std::path::{Path, PathBuf};

use nomsens_assess::{
    DiagnosisSettings, EvidenceSettings, MismatchEffect, NominalModel, NominalSensitivity,
    Oscillation, RecordedLoop, StartState, diagnose_segmented, squared_residual,
};
use nomsens_lti::DiscreteTf;
use nomsens_mpc::{DmcConfig, MimoDmc};

use crate::config::TimePoint;
use crate::config::{
    AssessConfig, GivenKind, GivenSpec, IdentifySpec, IdentifyStructure, NominalSpec,
};
use crate::data::{ColumnKind, ColumnRequest, TimeCheck, read_columns, read_columns_with};
use crate::error::{Error, Result, quoted};
use crate::model::{TfJson, controller_model};
use crate::replay::ControllerReplayJson;
use crate::report::{
    Assessment, Contents, DataQualityJson, DiagnosisJson, MatchedIvarJson, OscillationJson,
    SensitivityJson, Signal, Signals, SqrJson, TimeRangeJson, TimeStamp, standard_notes,
};
use crate::select::Segments;

/// The longest impulse response of S0 examined for its memory.
const MEMORY_HORIZON: usize = 100_000;

/// The fewest samples over which the record's start is judged.
const START_WINDOW_MIN: usize = 10;

/// The replay fit (percent) below which the configured controller is taken not to be the
/// one that made the data, and no verdict is given.
const REPLAY_VERDICT_FIT: f64 = 50.0;

/// The share of saturated samples above which a warning is given (1 %).
const SATURATION_WARNING: f64 = 0.01;

/// S0 with its reported form and provenance.
struct Sensitivity {
    filter: NominalSensitivity,
    tf: DiscreteTf,
    source: String,
    /// The controller built for S0 (`source = "dmc"`), kept for the controller replay.
    controller: Option<MimoDmc>,
}

/// Reads, checks and assesses the loop of the config at `config_path`.
pub fn assess_config_file(config_path: &Path) -> Result<Assessment> {
    let config = AssessConfig::from_file(config_path)?;
    assess(&config)
}

/// Assesses the loop `config` describes.
pub fn assess(config: &AssessConfig) -> Result<Assessment> {
    let measured = measure(config)?;
    let conclusions = conclude(config, &measured)?;
    Ok(assemble(config, measured, conclusions))
}

/// The signals of an assessment and the systems that made them, before any index.
#[derive(Debug)]
pub struct Measured {
    data_path: PathBuf,
    g0: DiscreteTf,
    s0: SensitivityJson,
    signals: Signals,
    base_output: Option<Vec<f64>>,
    data_quality: DataQualityJson,
    /// The configured controller replayed on the record (`source = "dmc"` only).
    controller_replay: Option<ControllerReplayJson>,
    /// Warnings found while reading and measuring (data quality, operating point, replay).
    warnings: Vec<String>,
    /// The matched Ivar's evidence; `None` when the record cannot give it (no set-point
    /// moves, too short).
    evidence: Option<nomsens_assess::Evidence>,
    /// The lengths of the segments concatenated in the signals.
    segment_lengths: Vec<usize>,
    /// The first and last time stamps assessed.
    time_range: TimeRangeJson,
}

impl Measured {
    /// The signals, for writing `y0.csv` while the indices are computed.
    pub fn signals(&self) -> &Signals {
        &self.signals
    }
}

/// The indices and the diagnosis of a measured loop.
#[derive(Debug)]
pub struct Conclusions {
    ivar: Option<f64>,
    matched_ivar: Option<MatchedIvarJson>,
    var_control_error: f64,
    var_nominal_control_error: f64,
    acf_band: f64,
    acf_y: Vec<f64>,
    acf_y0: Option<Vec<f64>>,
    diagnosis: DiagnosisJson,
    sqr: Option<SqrJson>,
    innovation_whiteness: Vec<crate::multivariable::InnovationJson>,
    /// Warnings about the verdict itself.
    warnings: Vec<String>,
}

/// Loads the data, builds G0 and S0 and computes ŷ and y0.
pub fn measure(config: &AssessConfig) -> Result<Measured> {
    let (mut measured, pending) = prepare(config)?;
    let examined = examine(config, &pending, &measured)?;
    measured.settle(examined, pending);
    Ok(measured)
}

/// What [`examine`] needs from [`prepare`] beyond the [`Measured`] signals.
struct Pending {
    model: NominalModel,
    sensitivity: Sensitivity,
    /// The operating point subtracted from each segment: (u, y).
    segment_offsets: Vec<(f64, f64)>,
    /// u − u0 per segment when some offset is not zero (otherwise u itself).
    input_deviation: Option<Vec<f64>>,
    /// The warning about dropped segments, which follows the replay's.
    dropped_warning: Option<String>,
}

/// What is found on the measured signals: the controller replay and the matched Ivar.
struct Examined {
    evidence: Option<nomsens_assess::Evidence>,
    controller_replay: Option<ControllerReplayJson>,
    warnings: Vec<String>,
}

impl Measured {
    /// Takes in what [`examine`] found.
    fn settle(&mut self, examined: Examined, pending: Pending) {
        self.evidence = examined.evidence;
        self.controller_replay = examined.controller_replay;
        self.warnings.extend(examined.warnings);
        self.warnings.extend(pending.dropped_warning);
    }
}

/// The first half of [`measure`]: the data, G0, S0, ŷ, y0 and the base case, with no
/// evidence or replay yet.
fn prepare(config: &AssessConfig) -> Result<(Measured, Pending)> {
    let ts = config.sample_time;
    let Some((model_spec, nominal_spec)) = config.siso() else {
        return Err(Error::InvalidSetting {
            path: config.path.clone(),
            field: "model".to_string(),
            requirement: "is multivariable; it is assessed by crate::multivariable".to_string(),
        });
    };
    let g0 = controller_model(&config.path, model_spec, ts)?;
    let assess_error = |path: &Path, what: &str| {
        let path = path.to_path_buf();
        let what = what.to_string();
        move |source| Error::Assess { path, what, source }
    };
    let model = NominalModel::from_tf(&g0).map_err(assess_error(
        &config.path,
        "[model] (the controller's model G0)",
    ))?;

    // S0 first: a bad tuning or nominal experiment is reported before a large file is read.
    let sensitivity = nominal_sensitivity(config, nominal_spec, &g0, &model)?;

    let loaded = load(config)?;
    let Loaded {
        mut table,
        segments,
        time_range,
        warnings: selection_warnings,
    } = loaded;
    let data_path = &config.data.path;
    let n_rows = table.n_rows;
    let take = |table: &mut crate::data::Columns, index| {
        table.take(index).map(|(name, values)| Signal {
            name,
            values: segments.gather(values),
        })
    };
    let time = take(&mut table, 3);
    let set_point = take(&mut table, 0).expect("required column");
    let input = take(&mut table, 1).expect("required column");
    let output = take(&mut table, 2).expect("required column");
    let segment_lengths = segments.lengths();

    let n_samples = set_point.values.len();
    let mut warnings = selection_warnings;
    // Where each segment starts decides its operating point (module docs of
    // `nomsens_assess::quality`): the given offsets, or zero, when it starts at rest there;
    // its own means when it starts settled elsewhere (a linear loop's deviations from any
    // steady state follow G0 from zero state); no verdict when it starts moving. Each
    // segment is filtered from zero state, so each needs one. The window is S0's memory.
    let memory = sensitivity
        .filter
        .memory(0.01, n_samples.min(MEMORY_HORIZON))
        .map_err(assess_error(&config.path, "the memory of S0"))?;
    let given = (model_spec.u_offset, model_spec.y_offset);
    let given_any = given.0.is_some() || given.1.is_some();
    let mut offsets = (given.0.unwrap_or(0.0), given.1.unwrap_or(0.0));
    let mut operating_point = if given_any { "given" } else { "none" };
    let mut starts_at_rest = true;
    let (mut set_point_moves, mut saturated) = (0usize, 0.0f64);
    let mut segment_offsets = Vec::with_capacity(segment_lengths.len());
    let mut offset = 0;
    for (index, &length) in segment_lengths.iter().enumerate() {
        let range = offset..offset + length;
        offset += length;
        let window = memory.clamp(START_WINDOW_MIN, (length / 10).max(START_WINDOW_MIN));
        let quality = nomsens_assess::record_quality(
            &set_point.values[range.clone()],
            &input.values[range.clone()],
            &output.values[range],
            window,
            offsets,
        )
        .map_err(assess_error(data_path, "the record"))?;
        set_point_moves += quality.set_point_moves;
        saturated += quality.saturation_fraction * length as f64;
        let which = if segment_lengths.len() == 1 {
            "The record".to_string()
        } else {
            format!("Segment {} of {}", index + 1, segment_lengths.len())
        };
        match quality.start {
            StartState::AtRest => {}
            StartState::Settled {
                input: u0,
                output: y0,
                samples,
            } => {
                warnings.push(format!(
                    "{which} starts settled at u = {u0:.6}, y = {y0:.6} (the means of its first \
                     {samples} samples){}: that steady state is its operating point, \
                     subtracted so that the model sees deviation variables{}.",
                    if index > 0 || given_any {
                        format!(", away from u = {:.6}, y = {:.6}", offsets.0, offsets.1)
                    } else {
                        String::new()
                    },
                    if index == 0 && !given_any {
                        "; state it as [model] u_offset and y_offset if it is known"
                    } else {
                        ""
                    }
                ));
                offsets = (u0, y0);
                operating_point = if index == 0 && !given_any {
                    "estimated"
                } else {
                    "per segment"
                };
            }
            _ => {
                warnings.push(format!(
                    "{which} does not start at rest{}: ŷ = G0·u from zero state then carries \
                     a start-up transient that the indices would mistake for mismatch, so the \
                     verdict is withheld. {}",
                    if given_any || index > 0 {
                        format!(" at the operating point u = {:.6}, y = {:.6}", offsets.0, offsets.1)
                    } else {
                        " and no operating point is given".to_string()
                    },
                    if given_any {
                        "Start the record (or the window) where the loop is settled, before a set-point move."
                    } else {
                        "Start the record (or the window) where the loop is settled, or give [model] u_offset and y_offset."
                    }
                ));
                starts_at_rest = false;
            }
        }
        segment_offsets.push(offsets);
    }
    let saturation_fraction = saturated / n_samples.max(1) as f64;
    if saturation_fraction > SATURATION_WARNING {
        warnings.push(format!(
            "The input sits at its recorded limits on {:.1} % of the samples: a saturated loop \
             is not the linear loop S0 describes, so the indices mix mismatch with saturation; \
             assess a window without saturation.",
            100.0 * saturation_fraction
        ));
    }
    if set_point_moves == 0 {
        warnings.push(
            "The set-point never moves: there is no set-point response to compare, so no \
             verdict can be drawn from this record (regulation data)."
                .to_string(),
        );
    }
    let first_offsets = segment_offsets.first().copied().unwrap_or(offsets);

    // Each segment is assessed from its own start: ŷ = G0·(u − u0) + y0 and the filter S0
    // from zero state, as if it were a record of its own. ŷ is simulated here and
    // borrowed by the record, so that it exists once in memory.
    let at_origin = segment_offsets.iter().all(|&o| o == (0.0, 0.0));
    let owned_input_deviation =
        (!at_origin).then(|| deviation(&input.values, &segment_lengths, &segment_offsets, |o| o.0));
    let input_deviation: &[f64] = owned_input_deviation.as_deref().unwrap_or(&input.values);
    let mut model_output = Vec::with_capacity(n_samples);
    let mut nominal_output = Vec::with_capacity(n_samples);
    let mut offset = 0;
    for (&length, &(_, y_offset)) in segment_lengths.iter().zip(&segment_offsets) {
        let range = offset..offset + length;
        offset += length;
        let mut segment_model_output = model
            .simulate(&input_deviation[range.clone()])
            .map_err(assess_error(data_path, "the model output"))?;
        if y_offset != 0.0 {
            for v in &mut segment_model_output {
                *v += y_offset;
            }
        }
        let record = RecordedLoop::new(
            &set_point.values[range.clone()],
            &input.values[range.clone()],
            &output.values[range],
            &segment_model_output,
        )
        .map_err(assess_error(data_path, "the record"))?;
        let segment_nominal_output = record
            .nominal_output(&sensitivity.filter)
            .map_err(assess_error(data_path, "the nominal output y0"))?;
        if segment_lengths.len() == 1 {
            model_output = segment_model_output;
            nominal_output = segment_nominal_output;
        } else {
            model_output.extend_from_slice(&segment_model_output);
            nominal_output.extend_from_slice(&segment_nominal_output);
        }
    }
    // The base case is input too: read it here so that a bad one fails before any output.
    let base_output = match &config.assess.base {
        None => None,
        Some(base) => {
            let mut base_table = read_columns(
                &base.path,
                &[ColumnRequest::required(
                    &base.column,
                    "the base-case output",
                    "[assess] base_column",
                )],
                None,
                false,
            )?;
            if base_table.n_rows != n_rows {
                return Err(Error::LengthMismatch {
                    path: base.path.clone(),
                    reference: data_path.clone(),
                    expected: n_rows,
                    found: base_table.n_rows,
                });
            }
            base_table
                .take(0)
                .map(|(_, values)| segments.gather(values))
        }
    };
    let dropped_warning = (segments.dropped > 0).then(|| {
        format!(
            "{} of {} selected segments were shorter than {} samples (what acf_lags = {} needs) and were dropped; {} of {} selected samples were assessed.",
            segments.dropped,
            segments.dropped + segments.kept.len(),
            minimum_samples(config),
            config.assess.acf_lags,
            set_point.values.len(),
            segments.n_selected
        )
    });
    let data_quality = DataQualityJson {
        samples_used: set_point.values.len(),
        segments: segment_lengths.len(),
        segments_dropped: segments.dropped,
        set_point_moves,
        saturation_fraction,
        starts_at_rest,
        u_offset: first_offsets.0,
        y_offset: first_offsets.1,
        operating_point: operating_point.to_string(),
    };
    let mut raw = table.raw.take();
    if let Some(raw) = raw.as_mut() {
        if !segments.is_whole(n_rows) {
            raw.select(segments.kept.iter().flat_map(Clone::clone).collect());
        }
    }
    let s0 = SensitivityJson {
        tf: TfJson::from_tf_trimmed(&sensitivity.tf),
        source: sensitivity.source.clone(),
        spectral_radius: sensitivity.filter.spectral_radius(),
    };
    let measured = Measured {
        data_path: data_path.clone(),
        base_output,
        data_quality,
        warnings,
        evidence: None,
        controller_replay: None,
        segment_lengths,
        time_range,
        s0,
        g0,
        signals: Signals {
            time,
            set_point,
            input,
            output,
            model_output_name: unused_name("yhat", &table.headers),
            nominal_output_name: unused_name("y0", &table.headers),
            model_output,
            nominal_output,
            raw,
        },
    };
    let pending = Pending {
        model,
        sensitivity,
        segment_offsets,
        input_deviation: owned_input_deviation,
        dropped_warning,
    };
    Ok((measured, pending))
}

/// The second half of [`measure`]: the controller replay and the matched Ivar, on the
/// signals [`prepare`] measured (they can be written meanwhile).
fn examine(config: &AssessConfig, pending: &Pending, measured: &Measured) -> Result<Examined> {
    let Some((_, nominal_spec)) = config.siso() else {
        unreachable!("prepare assesses SISO configs only")
    };
    let Pending {
        model,
        sensitivity,
        segment_offsets,
        ..
    } = pending;
    let signals = &measured.signals;
    let (set_point, output) = (&signals.set_point, &signals.output);
    let input_deviation: &[f64] = pending
        .input_deviation
        .as_deref()
        .unwrap_or(&signals.input.values);
    let nominal_output = &signals.nominal_output;
    let model_output = &signals.model_output;
    let segment_lengths = &measured.segment_lengths;
    let g0 = &measured.g0;
    let starts_at_rest = measured.data_quality.starts_at_rest;
    let at_origin = segment_offsets.iter().all(|&o| o == (0.0, 0.0));
    let mut warnings = Vec::new();
    // The replay runs the controller on the longest segment, in the same deviation
    // variables as the model.
    let (longest_index, longest_start, longest) = segment_lengths
        .iter()
        .enumerate()
        .scan(0, |start, (index, &length)| {
            let here = *start;
            *start += length;
            Some((index, here, length))
        })
        .max_by_key(|&(_, _, length)| length)
        .unwrap_or((0, 0, 0));
    let longest = longest_start..longest_start + longest;
    let y_offset = segment_offsets.get(longest_index).map_or(0.0, |o| o.1);
    let shifted = |values: &[f64]| -> Vec<f64> { values.iter().map(|v| v - y_offset).collect() };
    let replay = || {
        crate::replay::for_nominal(
            nominal_spec,
            sensitivity.controller.as_ref(),
            &shifted(&set_point.values[longest.clone()]),
            &input_deviation[longest.clone()],
            &shifted(&output.values[longest.clone()]),
        )
    };
    // The instruments are y0's own samples: in deviation variables, so that the edges of a
    // segment carry no step of the operating point's size.
    let owned_nominal_deviation =
        (!at_origin).then(|| deviation(nominal_output, segment_lengths, segment_offsets, |o| o.1));
    let nominal_deviation: &[f64] = owned_nominal_deviation.as_deref().unwrap_or(nominal_output);
    let evidence = || {
        matched_evidence(
            config,
            g0,
            model,
            &sensitivity.filter,
            segment_lengths,
            &set_point.values,
            input_deviation,
            &output.values,
            model_output,
            nominal_deviation,
        )
    };
    // The two are independent, and each is deterministic on its own.
    let ((controller_replay, replay_warning), evidence) = rayon::join(replay, evidence);
    let evidence = evidence?;
    if starts_at_rest {
        warnings.extend(replay_warning);
    } else if replay_warning.is_some() {
        warnings.push(
            "The controller replay starts at rest, as ŷ does; on a record that does not, its \
             low fit says nothing about the controller."
                .to_string(),
        );
    }
    Ok(Examined {
        evidence,
        controller_replay,
        warnings,
    })
}

/// `values` less each segment's offset (`pick` chooses u's or y's).
fn deviation(
    values: &[f64],
    segment_lengths: &[usize],
    segment_offsets: &[(f64, f64)],
    pick: fn((f64, f64)) -> f64,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut offset = 0;
    for (&length, &o) in segment_lengths.iter().zip(segment_offsets) {
        out.extend(values[offset..offset + length].iter().map(|v| v - pick(o)));
        offset += length;
    }
    out
}

/// The fewest samples a segment needs: the ACF at lag L averages n − L products, and
/// past n/4 it says little (Box and Jenkins' rule), and it costs n·L.
fn minimum_samples(config: &AssessConfig) -> usize {
    config
        .assess
        .acf_lags
        .saturating_mul(4)
        .max(nomsens_assess::MIN_SAMPLES)
}

/// The loop's table and the segments selected from it.
pub(crate) struct Loaded {
    pub(crate) table: crate::data::Columns,
    pub(crate) segments: Segments,
    pub(crate) time_range: TimeRangeJson,
    /// Warnings about how the rows were selected.
    pub(crate) warnings: Vec<String>,
}

/// Reads the loop's CSV (columns r, u, y, the time and the mode) and selects the
/// segments to assess: the rows in the window, in automatic mode and with finite values.
pub(crate) fn load(config: &AssessConfig) -> Result<Loaded> {
    let columns = &config.data.columns;
    let selection = &config.data.selection;
    let unit = config.time_unit;
    // The set-points, the inputs and the outputs, in that order (one each for SISO),
    // then the time and the mode.
    let mut requests = Vec::new();
    for (names, role, key) in [
        (&columns.set_points, "the set-point r", "[data] r"),
        (&columns.inputs, "the controller output u", "[data] u"),
        (&columns.outputs, "the measured output y", "[data] y"),
    ] {
        for name in names {
            requests.push(ColumnRequest::required(name, role, key));
        }
    }
    let n_signals = requests.len();
    let (name, explicit) = &columns.time;
    requests.push(ColumnRequest {
        header: name.clone(),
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
    let table = read_columns_with(data_path, &requests, time_check, true, &config.data.csv)?;
    let n_rows = table.n_rows;
    let time = table.values(n_signals);
    let zone_warnings = std::cell::RefCell::new(Vec::new());
    let window = |key: &str, point: Option<TimePoint>| -> Result<Option<f64>> {
        let Some(point) = point else {
            return Ok(None);
        };
        let invalid = |requirement: String| Error::InvalidSetting {
            path: config.path.clone(),
            field: format!("data.{key}"),
            requirement,
        };
        if time.is_none() {
            return Err(invalid(format!(
                "selects by time, but {} has no time column \"{name}\"; set [data] time to its header",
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
                "is a number, but the time column \"{name}\" holds date-times; give an ISO 8601 date-time such as \"2026-11-01T06:00:00\""
            ))),
            (TimePoint::DateTime { .. }, None) => Err(invalid(format!(
                "is a date-time, but the time column \"{name}\" holds numbers; give a number in time_unit ({})",
                unit.symbol()
            ))),
        }
    };
    let start = window("start", selection.start)?;
    let end = window("end", selection.end)?;
    let signals: Vec<&[f64]> = (0..n_signals)
        .map(|index| table.values(index).expect("required column"))
        .collect();
    let mode = selection
        .mode
        .as_ref()
        .and_then(|_| table.values(n_signals + 1));
    let in_window = |row: usize| {
        time.is_none_or(|time| {
            start.is_none_or(|start| time[row] >= start) && end.is_none_or(|end| time[row] <= end)
        })
    };
    let keep = |row: usize| {
        in_window(row)
            && mode.is_none_or(|mode| mode[row] == 1.0)
            && signals.iter().all(|signal| signal[row].is_finite())
    };
    let required = minimum_samples(config);
    let segments = Segments::find(n_rows, keep, required);
    if segments.kept.is_empty() {
        return Err(nothing_selected(
            config, &table, &segments, required, &in_window, n_signals,
        ));
    }
    let time_of = |row: usize| match (time, table.iso_time) {
        (Some(time), Some(zoned)) => {
            TimeStamp::Iso(crate::time::format_iso(time[row] * unit.seconds(), zoned))
        }
        (Some(time), None) => TimeStamp::Number(time[row]),
        (None, _) => TimeStamp::Number(row as f64 * config.sample_time),
    };
    let first = segments.kept.first().map_or(0, |range| range.start);
    let last = segments.kept.last().map_or(0, |range| range.end - 1);
    let time_range = TimeRangeJson {
        first: time_of(first),
        last: time_of(last),
        from_column: time.is_some(),
    };
    Ok(Loaded {
        table,
        segments,
        time_range,
        warnings: zone_warnings.into_inner(),
    })
}

/// The error when no segment is left: too short a record, a window or a mode that
/// selects nothing, or bad values everywhere.
fn nothing_selected(
    config: &AssessConfig,
    table: &crate::data::Columns,
    segments: &Segments,
    required: usize,
    in_window: &dyn Fn(usize) -> bool,
    n_signals: usize,
) -> Error {
    let path = config.data.path.clone();
    let selection = &config.data.selection;
    let n_rows = table.n_rows;
    let purpose = format!(
        "acf_lags = {} (at most a quarter of the record)",
        config.assess.acf_lags
    );
    let plain = selection.mode.is_none()
        && selection.start.is_none()
        && selection.end.is_none()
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
    if let (Some(mode), Some(flags)) = (&selection.mode, flags) {
        if !flags.contains(&1.0) {
            let listed: Vec<String> = mode
                .auto
                .iter()
                .map(|a| format!("\"{}\"", quoted(a)))
                .collect();
            return Error::NothingSelected {
                path,
                what: format!(
                    "no sample of the mode column \"{}\" is one of {} ([data] auto): the loop is never in automatic; list its automatic values in [data] auto",
                    quoted(&mode.column),
                    listed.join(", ")
                ),
            };
        }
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

/// Computes the indices and the diagnosis (and SQR against the base case, if any).
pub fn conclude(config: &AssessConfig, measured: &Measured) -> Result<Conclusions> {
    conclude_with(
        config,
        measured,
        measured.evidence,
        measured.controller_replay.as_ref(),
    )
}

/// [`conclude`] with the matched Ivar's evidence and the replay given apart, so that
/// the indices can be computed before they are part of `measured`.
fn conclude_with(
    config: &AssessConfig,
    measured: &Measured,
    evidence: Option<nomsens_assess::Evidence>,
    controller_replay: Option<&ControllerReplayJson>,
) -> Result<Conclusions> {
    let assess_error = |path: &Path, what: &str| {
        let path = path.to_path_buf();
        let what = what.to_string();
        move |source| Error::Assess { path, what, source }
    };
    let data_path = &measured.data_path;
    let signals = &measured.signals;
    let (output, nominal_output) = (&signals.output, &signals.nominal_output);
    let r = &signals.set_point.values;

    let settings = DiagnosisSettings {
        ivar_lower: config.assess.ivar_lower,
        ivar_upper: config.assess.ivar_upper,
        max_lag: config.assess.acf_lags,
        ..DiagnosisSettings::default()
    };
    let diagnosis = diagnose_segmented(
        r,
        &output.values,
        nominal_output,
        &measured.segment_lengths,
        evidence,
        &settings,
    )
    .map_err(assess_error(data_path, "the diagnosis"))?;
    let variance = |signal: &[f64]| {
        // Beyond the range of f64 the variance is infinite, which a report cannot show.
        nomsens_assess::control_error_variance(signal, r)
            .and_then(|value| match value.is_finite() {
                true => Ok(value),
                false => Err(nomsens_assess::Error::NonFiniteIndex {
                    quantity: "the control-error variance",
                    value,
                }),
            })
            .map_err(assess_error(data_path, "the control-error variance"))
    };
    let var_control_error = variance(&output.values)?;
    let var_nominal_control_error = variance(nominal_output)?;

    let sqr = match (&config.assess.base, &measured.base_output) {
        (Some(base), Some(base_output)) => {
            let sqr = squared_residual(nominal_output, base_output)
                .map_err(assess_error(&base.path, "SQR against the base case"))?;
            Some(SqrJson {
                sum: sqr.sum,
                mean: sqr.mean,
                n_samples: sqr.n_samples,
                base: base.path.clone(),
            })
        }
        _ => None,
    };

    let oscillation = oscillation_json;
    // No verdict from a record that starts in a transient, nor from one the configured
    // controller did not make (its replay explains less than half of the moves).
    let start_withheld = !measured.data_quality.starts_at_rest;
    let replay_withheld = controller_replay
        .and_then(|replay| replay.fit_percent)
        .is_some_and(|fit| fit < REPLAY_VERDICT_FIT);
    let withheld = start_withheld || replay_withheld;
    let effect = match diagnosis.effect() {
        _ if withheld => "inconclusive",
        Some(MismatchEffect::Degrades) => "degrades",
        Some(MismatchEffect::Helps) => "helps",
        Some(MismatchEffect::Negligible) => "negligible",
        _ => "inconclusive",
    };
    let mut sentences = diagnosis.sentences().to_vec();
    if withheld {
        // The index sentence would read as a verdict: it is replaced by why there is none.
        let why = if start_withheld {
            "the record does not start at rest at the operating point, so the indices carry a \
             start-up transient"
        } else {
            "the configured controller does not reproduce the recorded moves (its replay fit is \
             below 50 %), so S0 is not this loop's"
        };
        let index = evidence
            .map(|e| {
                format!(
                    " (matched Ivar {:.3}, interval [{:.3}, {:.3}], for information only)",
                    e.index(),
                    e.lower(),
                    e.upper()
                )
            })
            .unwrap_or_default();
        let first = format!("Inconclusive: {why} (see the warnings){index}.");
        match sentences.first_mut() {
            Some(sentence) => *sentence = first,
            None => sentences.push(first),
        }
    }
    let matched_ivar = diagnosis.evidence().map(MatchedIvarJson::from);
    Ok(Conclusions {
        ivar: diagnosis.variance_index(),
        matched_ivar,
        var_control_error,
        var_nominal_control_error,
        acf_band: diagnosis.measured_acf().band(),
        acf_y: diagnosis.measured_acf().values().to_vec(),
        acf_y0: diagnosis.nominal_acf().map(|acf| acf.values().to_vec()),
        diagnosis: DiagnosisJson {
            effect: effect.to_string(),
            ivar_lower: settings.ivar_lower,
            ivar_upper: settings.ivar_upper,
            oscillation_y: oscillation(diagnosis.measured_oscillation()),
            oscillation_y0: oscillation(diagnosis.nominal_oscillation()),
            sentences,
        },
        sqr,
        innovation_whiteness: vec![
            innovation_whiteness(
                &output.name,
                &output.values,
                &signals.model_output,
                &measured.segment_lengths,
                config.assess.acf_lags,
            )
            .map_err(assess_error(data_path, "the innovations"))?,
        ],
        warnings: Vec::new(),
    })
}

/// The regulation check of a SISO loop: Ljung–Box on the output-bias predictor's one-step
/// errors, (y − ŷ)(k) − (y − ŷ)(k − 1), each segment on its own.
pub fn innovation_whiteness(
    name: &str,
    output: &[f64],
    model_output: &[f64],
    segment_lengths: &[usize],
    lags: usize,
) -> std::result::Result<crate::multivariable::InnovationJson, nomsens_assess::Error> {
    let mut innovations = Vec::with_capacity(output.len());
    let mut offset = 0;
    for &length in segment_lengths {
        let residual: Vec<f64> = output[offset..offset + length]
            .iter()
            .zip(&model_output[offset..offset + length])
            .map(|(y, yh)| y - yh)
            .collect();
        innovations.extend(nomsens_assess::bias_innovations(&residual));
        offset += length;
    }
    let test = nomsens_assess::ljung_box(&innovations, lags)?;
    Ok(crate::multivariable::InnovationJson {
        cv: name.to_string(),
        statistic: test.statistic,
        lags: test.lags,
        p_value: test.p_value,
        white: test.p_value >= crate::multivariable::WHITENESS_LEVEL,
        estimator: "output bias".to_string(),
    })
}

/// An oscillation signature as reported.
pub(crate) fn oscillation_json(o: Option<Oscillation>) -> Option<OscillationJson> {
    o.map(|o| OscillationJson {
        first_sign_change: o.first_sign_change,
        most_negative_lag: o.most_negative_lag,
        most_negative_value: o.most_negative_value,
    })
}

/// The matched Ivar's evidence (`nomsens_assess::mismatch_evidence`) for the record, with
/// the model error's FIR over the model's memory and the instruments led by its delay.
#[allow(clippy::too_many_arguments)]
fn matched_evidence(
    config: &AssessConfig,
    g0: &DiscreteTf,
    model: &NominalModel,
    sensitivity: &NominalSensitivity,
    segment_lengths: &[usize],
    set_point: &[f64],
    input_deviation: &[f64],
    output: &[f64],
    model_output: &[f64],
    nominal_deviation: &[f64],
) -> Result<Option<nomsens_assess::Evidence>> {
    let n = set_point.len();
    // The product's rule for L_g and the tail (`nomsens-assess`); the lead is G0's own
    // delay nk (0 for a direct term).
    let defaults = EvidenceSettings::for_model(model, n).map_err(|source| Error::Assess {
        path: config.path.clone(),
        what: "the memory of G0".to_string(),
        source,
    })?;
    let model_delay = g0.delay() + usize::from(g0.num().first().is_none_or(|&b| b == 0.0));
    let settings = EvidenceSettings {
        model_error_length: config
            .assess
            .model_error_length
            .unwrap_or(defaults.model_error_length),
        instrument_lead: model_delay,
        replicates: config.assess.bootstrap_replicates,
        confidence: config.assess.confidence,
        seed: config.assess.seed,
        ..defaults
    };
    let record =
        RecordedLoop::new(set_point, input_deviation, output, model_output).map_err(|source| {
            Error::Assess {
                path: config.data.path.clone(),
                what: "the record".to_string(),
                source,
            }
        })?;
    match nomsens_assess::mismatch_evidence(
        &record,
        nominal_deviation,
        segment_lengths,
        sensitivity,
        &settings,
    ) {
        Ok(evidence) => Ok(Some(evidence)),
        Err(
            nomsens_assess::Error::ConstantSetPoint { .. }
            | nomsens_assess::Error::TooFewSamples { .. }
            | nomsens_assess::Error::ZeroVariance { .. },
        ) => Ok(None),
        Err(source) => Err(Error::Assess {
            path: config.data.path.clone(),
            what: "the matched Ivar".to_string(),
            source,
        }),
    }
}

/// The assessment from its two halves.
pub fn assemble(config: &AssessConfig, measured: Measured, conclusions: Conclusions) -> Assessment {
    Assessment {
        nomsens_version: env!("CARGO_PKG_VERSION").to_string(),
        config: config.path.clone(),
        data: measured.data_path,
        n_samples: measured.signals.nominal_output.len(),
        sample_time: config.sample_time,
        time_unit: config.time_unit,
        time_range: measured.time_range,
        ivar: conclusions.ivar,
        matched_ivar: conclusions.matched_ivar,
        var_control_error: conclusions.var_control_error,
        var_nominal_control_error: conclusions.var_nominal_control_error,
        acf_lags: config.assess.acf_lags,
        acf_band: conclusions.acf_band,
        acf_y: conclusions.acf_y,
        acf_y0: conclusions.acf_y0,
        diagnosis: conclusions.diagnosis,
        g0: TfJson::from_tf(&measured.g0),
        s0: measured.s0,
        sqr: conclusions.sqr,
        data_quality: measured.data_quality,
        controller_replay: measured.controller_replay,
        innovation_whiteness: conclusions.innovation_whiteness,
        warnings: measured
            .warnings
            .into_iter()
            .chain(conclusions.warnings)
            .collect(),
        notes: standard_notes(),
        signals: measured.signals,
    }
}

/// `name`, or `nomsens_<name>` when the input already has a column of that name.
fn unused_name(name: &str, headers: &[String]) -> String {
    if headers.iter().any(|h| h == name) {
        format!("nomsens_{name}")
    } else {
        name.to_string()
    }
}

/// The highest order of a DMC loop's S0 that is filtered as its realisation; above it, S0
/// runs in transfer-function form.
const REALISED_S0_MAX_ORDER: usize = 64;

/// S0 from the configured source.
fn nominal_sensitivity(
    config: &AssessConfig,
    nominal: &NominalSpec,
    g0: &DiscreteTf,
    model: &NominalModel,
) -> Result<Sensitivity> {
    let path = &config.path;
    let assess_error = |path: &Path, what: &str| {
        let path = path.to_path_buf();
        let what = what.to_string();
        move |source| Error::Assess { path, what, source }
    };
    match nominal {
        NominalSpec::Dmc(spec) => {
            const WHAT: &str = "[nominal.dmc]";
            let mpc_error = |source| Error::Mpc {
                path: path.clone(),
                what: WHAT.to_string(),
                source,
            };
            // S0 = 1/(1 + G0·C_y) depends only on how u responds to y; preview changes
            // only how future set-points enter (C_r), so the loop without preview has the
            // same S0 (tests/dmc_two_dof.rs checks it against a simulated preview loop).
            // Its realisation is smaller too: with preview the nominal loop carries the
            // P future set-points as extra states, which S0 would filter for nothing.
            let dmc_config = DmcConfig {
                preview: false,
                ..spec.clone()
            };
            let dmc = MimoDmc::siso(dmc_config, g0).map_err(mpc_error)?;
            let nominal = dmc.nominal_loop().map_err(mpc_error)?;
            let s0 = nominal.output_sensitivity();
            let tf = s0
                .to_tf()
                .map_err(|source| mpc_error(nomsens_mpc::Error::Lti(source)))?;
            // S0 is of low order (nomsens_mpc::MimoDmc::nominal_loop) and filtered as its
            // realisation; a larger one, in transfer-function form at O(order) per sample.
            let filter = if s0.n_states() <= REALISED_S0_MAX_ORDER {
                NominalSensitivity::from_ss(s0.clone())
            } else {
                NominalSensitivity::from_tf(&tf)
            }
            .map_err(assess_error(
                path,
                "S0 of [nominal.dmc] (the nominal loop of this tuning)",
            ))?;
            Ok(Sensitivity {
                filter,
                tf,
                source: format!(
                    "dmc: exact, from the controller's linear realisation (P = {}, M = {}, N = {}{})",
                    dmc.config().prediction_horizon,
                    dmc.config().control_horizon,
                    dmc.model_horizon(),
                    if spec.preview {
                        "; set-point preview does not change S0"
                    } else {
                        ""
                    }
                ),
                controller: Some(dmc),
            })
        }
        NominalSpec::Identify(spec) => identified_sensitivity(spec, g0),
        NominalSpec::Given(spec) => given_sensitivity(config, spec, model),
    }
}

fn given_sensitivity(
    config: &AssessConfig,
    spec: &GivenSpec,
    _model: &NominalModel,
) -> Result<Sensitivity> {
    let path = &config.path;
    let (name, what) = match spec.kind {
        GivenKind::Complementary => ("T0", "[nominal.given] (T0, S0 = 1 − T0)"),
        GivenKind::Sensitivity => ("S0", "[nominal.given] (S0)"),
    };
    let given = DiscreteTf::new(spec.num.clone(), spec.den.clone(), config.sample_time)
        .map_err(|source| Error::Lti {
            path: path.clone(),
            what: what.to_string(),
            source,
        })?
        .with_delay(spec.delay);
    let tf = match spec.kind {
        GivenKind::Complementary => given.one_minus().map_err(|source| Error::Lti {
            path: path.clone(),
            what: what.to_string(),
            source,
        })?,
        GivenKind::Sensitivity => given,
    };
    let filter = NominalSensitivity::from_tf(&tf).map_err(|source| Error::Assess {
        path: path.clone(),
        what: what.to_string(),
        source,
    })?;
    Ok(Sensitivity {
        filter,
        tf,
        source: format!("given: {name} coefficients from the config"),
        controller: None,
    })
}

fn identified_sensitivity(spec: &IdentifySpec, g0: &DiscreteTf) -> Result<Sensitivity> {
    use nomsens_assess::T0Structure;
    use nomsens_ident::{ArxOrders, FirOrders};
    let mut table = read_columns(
        &spec.path,
        &[
            ColumnRequest::required(
                &spec.set_point,
                "the nominal simulation's set-point r",
                "[nominal.identify] r",
            ),
            ColumnRequest::required(
                &spec.output,
                "the nominal simulation's output y",
                "[nominal.identify] y",
            ),
        ],
        None,
        false,
    )?;
    let (_, r) = table.take(0).expect("required column");
    let (_, y) = table.take(1).expect("required column");
    // T0 = G0·Q has the model's delay: Q passes r(k) to u(k) without delay.
    let model_nk = g0.delay() + usize::from(g0.num().first().is_none_or(|&b| b == 0.0));
    let structure = match spec.structure {
        IdentifyStructure::Arx { orders, nk } => T0Structure::Arx {
            orders: orders.map(|(na, nb)| ArxOrders {
                na,
                nb,
                nk: nk.unwrap_or(model_nk),
            }),
        },
        IdentifyStructure::Fir { length, nk } => T0Structure::Fir {
            orders: length.map(|length| FirOrders {
                length,
                nk: nk.unwrap_or(model_nk),
            }),
        },
    };
    let identified =
        nomsens_assess::identify_sensitivity_from_set_point(&r, &y, g0, structure, spec.max_order)
            .map_err(|source| Error::Assess {
                path: spec.path.clone(),
                what: format!("T0 identified from {}", spec.path.display()),
                source,
            })?;
    let how = if identified.automatic() {
        ", selected automatically"
    } else {
        ""
    };
    let description = match identified.orders() {
        nomsens_assess::T0Orders::Arx(o) => format!(
            "identify: ARX r → y (na = {}, nb = {}, nk = {}{how}), S0 = 1 − T0",
            o.na, o.nb, o.nk
        ),
        nomsens_assess::T0Orders::Fir(o) => format!(
            "identify: FIR r → y (length = {}, nk = {}{how}), S0 = 1 − T0",
            o.length, o.nk
        ),
        _ => "identify: S0 = 1 − T0".to_string(),
    };
    Ok(Sensitivity {
        filter: identified.sensitivity().clone(),
        tf: identified.transfer().clone(),
        source: format!(
            "{description}; fit {:.2} % on {}",
            identified.fit_percent(),
            spec.path.display()
        ),
        controller: None,
    })
}

/// What an assessment found: a SISO loop's report, or a multivariable one's.
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    /// A loop in the SISO forms.
    Siso(Box<Assessment>),
    /// A loop in the multivariable forms.
    Multivariable(Box<crate::multivariable::MimoAssessment>),
}

impl Report {
    /// The lines `nomsens assess` prints: the verdict, the warnings, the sentences.
    pub fn console_text(&self) -> String {
        match self {
            Self::Siso(a) => {
                let mut text = format!(
                    "{}: {} (Ivar of eq. 14 = {}), {} samples\n",
                    a.verdict_text(3),
                    a.diagnosis.effect,
                    a.ivar_text(4),
                    a.n_samples
                );
                for warning in &a.warnings {
                    text.push_str(&format!("  warning: {warning}\n"));
                }
                for sentence in &a.diagnosis.sentences {
                    text.push_str(&format!("  {sentence}\n"));
                }
                text
            }
            Self::Multivariable(a) => a.console_text(),
        }
    }

    /// The numbers `assess-batch` puts in its summary: for a multivariable loop, the
    /// largest defined Ivar of its CVs and the loop's effect.
    pub fn loop_summary(&self) -> crate::batch::LoopSummary {
        match self {
            Self::Siso(a) => crate::batch::LoopSummary {
                n_samples: a.n_samples,
                ivar: a.ivar,
                effect: a.diagnosis.effect.clone(),
                verdict: a.diagnosis.sentences.first().cloned().unwrap_or_default(),
            },
            Self::Multivariable(a) => crate::batch::LoopSummary {
                n_samples: a.n_samples,
                ivar: a.ivar.iter().flatten().copied().reduce(f64::max),
                effect: a.loop_diagnosis.effect.clone(),
                verdict: a
                    .loop_diagnosis
                    .sentences
                    .first()
                    .cloned()
                    .unwrap_or_default(),
            },
        }
    }
}

/// Assesses the config at `config_path`, SISO or multivariable, without writing anything.
pub fn assess_config_report(config_path: &Path) -> Result<Report> {
    let config = AssessConfig::from_file(config_path)?;
    if config.siso().is_none() {
        return Ok(Report::Multivariable(Box::new(
            crate::multivariable::assess(&config)?,
        )));
    }
    Ok(Report::Siso(Box::new(assess(&config)?)))
}

/// Where the outputs of an assessment go and which files were written.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The assessment.
    pub report: Report,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// Assesses the config at `config_path` and writes the reports into `out`.
///
/// `y0.csv`, the largest output, is written (under a temporary name) while the indices
/// are computed, since it needs only the signals; all files are renamed into place only
/// once everything has succeeded.
pub fn assess_and_write(config_path: &Path, out: &Path) -> Result<Written> {
    let config = AssessConfig::from_file(config_path)?;
    crate::report::refuse_overwriting_inputs(out, &crate::report::OUTPUT_FILES, &config.inputs())?;
    if config.siso().is_none() {
        let (assessment, files) = crate::multivariable::assess_and_write(&config, out)?;
        return Ok(Written {
            report: Report::Multivariable(Box::new(assessment)),
            files,
        });
    }
    let (mut measured, pending) = prepare(&config)?;
    let (found, staged_csv) = rayon::join(
        || {
            let examined = examine(&config, &pending, &measured)?;
            let conclusions = conclude_with(
                &config,
                &measured,
                examined.evidence,
                examined.controller_replay.as_ref(),
            )?;
            Ok((examined, conclusions))
        },
        || {
            std::fs::create_dir_all(out).map_err(|source| Error::Write {
                path: out.to_path_buf(),
                source,
            })?;
            crate::report::stage(out, "y0.csv", Contents::Csv(measured.signals()))
        },
    );
    let staged_csv = staged_csv?;
    let (examined, conclusions) = match found {
        Ok(found) => found,
        Err(error) => {
            crate::report::discard(&[staged_csv]);
            return Err(error);
        }
    };
    measured.settle(examined, pending);
    let assessment = assemble(&config, measured, conclusions);
    let files = crate::report::write_reports(&assessment, out, vec![staged_csv])?;
    Ok(Written {
        report: Report::Siso(Box::new(assessment)),
        files,
    })
}
