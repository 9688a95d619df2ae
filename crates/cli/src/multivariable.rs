//! A multivariable loop (p CVs, m MVs; a 1 × 1 loop in the multivariable forms too): the
//! model and the controller's linear realisation from the config, y0 per CV from the
//! p × p S0, per-CV indices and diagnosis, the matched Ivar and the localisation of the
//! mismatch by channel, saturation and the regulation check, and the reports.
//!
//! The numerics are `nomsens-mpc`'s (the controller, S0 and T_r through
//! `LinearController::nominal_loop`, the innovations filter) and `nomsens-assess`'s (y0,
//! Ivar, ACF, evidence, localisation, Ljung–Box, saturation); this module wires them to
//! the data and writes what they found.

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use nomsens_assess::{
    DiagnosisSettings, EvidenceSettings, MismatchEffect, NominalModel, NominalSensitivity,
    RecordedLoop, diagnose_segmented,
};
use nomsens_lti::{ContinuousTfm, Discrete, DiscreteSs, DiscreteTfm, StateSpace};
use nomsens_mpc::{KalmanGain, LinearController, LqMpc, LqMpcConfig, MimoDmc, NominalLoop};
use rayon::prelude::*;
use serde::Serialize;

use crate::config::{
    AssessConfig, AssessSpec, Domain, MimoModelSpec, MimoNominalSpec, MimoSystem, SystemSpec,
};
use crate::data::RawRecords;
use crate::error::{Error, Result};
use crate::report::{MatchedIvarJson, OscillationJson, SqrJson, Staged, TimeRangeJson};

/// The p-value below which the innovations of a CV are called coloured.
pub const WHITENESS_LEVEL: f64 = 0.05;

/// One CV's diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvDiagnosisJson {
    /// The CV (its y column).
    pub cv: String,
    /// `"negligible"`, `"degrades"`, `"helps"`, `"inconclusive"`, or `"not defined"` (the
    /// CV's set-point does not change).
    pub effect: String,
    /// Oscillation in y − r, if any.
    pub oscillation_y: Option<OscillationJson>,
    /// Oscillation in y0 − r, if any.
    pub oscillation_y0: Option<OscillationJson>,
    /// Sentences an engineer can act on.
    pub sentences: Vec<String>,
}

/// The loop's diagnosis, over its CVs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopDiagnosisJson {
    /// The worst CV's effect: `"degrades"` when any CV degrades, else `"inconclusive"`
    /// when any is, else `"helps"` or `"negligible"`; `"not defined"` when no set-point
    /// changes.
    pub effect: String,
    /// Sentences: the CVs' verdicts, where the mismatch sits, saturation.
    pub sentences: Vec<String>,
}

/// The regulation check of one CV: the whiteness of the controller's one-step prediction
/// errors (innovations).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InnovationJson {
    /// The CV.
    pub cv: String,
    /// The Ljung–Box statistic Q over `lags` lags.
    pub statistic: f64,
    /// The lags (degrees of freedom of χ²).
    pub lags: usize,
    /// P(χ²_lags ≥ Q).
    pub p_value: f64,
    /// Whether p ≥ 0.05 (the innovations look white).
    pub white: bool,
    /// Whose innovations: `"kalman predictor"` (the offset-free LQ's estimator) or
    /// `"output bias"` (y(k) − ŷ(k) − (y(k−1) − ŷ(k−1)), DMC's and any controller's
    /// bias-corrected prediction).
    pub estimator: String,
}

/// One channel of the localisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelJson {
    /// The CV (y column).
    pub cv: String,
    /// The MV (u column).
    pub mv: String,
    /// √max(0, ‖Δŝ‖₂² − noise_norm²) over the (floored) ‖s0‖₂: the estimated model
    /// error's step response, its estimation noise removed, relative to the model's
    /// (`nomsens_assess::localise_mismatch`).
    pub score: f64,
    /// ‖Δŝ‖₂, the estimated model error's step response over the FIR window.
    pub mismatch_norm: f64,
    /// √tr Cov(Δŝ), the estimation noise's size in the same norm.
    pub noise_norm: f64,
    /// ‖s0‖₂, the model's step response over the same window.
    pub model_norm: f64,
}

/// Whether the data separate the channels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalisationJson {
    /// The variance inflation 1/(1 − ρ²) of the worst-separated MV (null when infinite).
    pub input_condition: Option<f64>,
    /// The set-points that change over the record.
    pub moving_set_points: usize,
    /// Whether the channels of one CV can be told apart.
    pub separable: bool,
    /// The model error's FIR length in samples.
    pub model_error_length: usize,
}

/// The nominal loop as built.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NominalJson {
    /// `[nominal] source`.
    pub source: String,
    /// The nominal loop's spectral radius.
    pub spectral_radius: f64,
    /// States of S0 after `minreal`.
    pub s0_order: usize,
    /// States of T_r after `minreal` (null when S0 is given without its controller).
    pub t_r_order: Option<usize>,
    /// Model states plus controller states (null when S0 is given without its
    /// controller).
    pub full_order: Option<usize>,
}

/// The signals of a multivariable record, as `y0.csv` and the plots use them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MimoSignals {
    /// The time axis (the time column, or k·ts).
    pub time: Vec<f64>,
    /// r per CV (absolute units).
    pub set_points: Vec<Vec<f64>>,
    /// u per MV.
    pub inputs: Vec<Vec<f64>>,
    /// y per CV.
    pub outputs: Vec<Vec<f64>>,
    /// ŷ per CV (absolute: G0·(u − u_offset) + y_offset).
    pub model_outputs: Vec<Vec<f64>>,
    /// y0 per CV (absolute).
    pub nominal_outputs: Vec<Vec<f64>>,
    /// The input's records, repeated in `y0.csv`.
    pub raw: Option<RawRecords>,
}

/// Everything a multivariable assessment found (`report.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MimoAssessment {
    /// The nomsens version that wrote the report.
    pub nomsens_version: String,
    /// The configuration file.
    pub config: PathBuf,
    /// The data file.
    pub data: PathBuf,
    /// Samples assessed.
    pub n_samples: usize,
    /// The sample time, in `time_unit`.
    pub sample_time: f64,
    /// The time unit.
    pub time_unit: String,
    /// The CVs (y columns), in order.
    pub cvs: Vec<String>,
    /// The MVs (u columns), in order.
    pub mvs: Vec<String>,
    /// The set-point columns, in CV order.
    pub set_points: Vec<String>,
    /// Ivar (eq. 14) per CV; null where the CV's set-point does not change.
    pub ivar: Vec<Option<f64>>,
    /// The matched Ivar per CV; null where not defined or not estimable.
    pub matched_ivar: Vec<Option<MatchedIvarJson>>,
    /// ACF of y − r per CV.
    pub acf_y: Vec<Vec<f64>>,
    /// ACF of y0 − r per CV (null where y0 − r is constant).
    pub acf_y0: Vec<Option<Vec<f64>>>,
    /// The ±1.96/√n band per CV.
    pub acf_band: Vec<f64>,
    /// The diagnosis per CV.
    pub diagnosis: Vec<CvDiagnosisJson>,
    /// The loop's diagnosis.
    pub loop_diagnosis: LoopDiagnosisJson,
    /// The fraction of samples at which any MV is at or beyond a limit (null without
    /// limits).
    pub saturated_fraction: Option<f64>,
    /// Per MV, the fraction of samples at or beyond a limit.
    pub saturated_fraction_per_mv: Option<Vec<f64>>,
    /// The regulation check per CV.
    pub innovation_whiteness: Vec<InnovationJson>,
    /// The channels ranked by score, largest first (empty when the model error could not
    /// be estimated).
    pub channels: Vec<ChannelJson>,
    /// Whether the data separate the channels (null when not estimated).
    pub localisation: Option<LocalisationJson>,
    /// The nominal loop.
    pub nominal: NominalJson,
    /// SQR per CV against the base case, when one is given.
    pub sqr: Option<Vec<SqrJson>>,
    /// The first and last samples assessed.
    pub time_range: TimeRangeJson,
    /// What may make the verdict untrustworthy.
    pub warnings: Vec<String>,
    /// Caveats that hold for every report.
    pub notes: Vec<String>,
    /// The signals (not in the JSON; in `y0.csv`).
    #[serde(skip)]
    pub signals: MimoSignals,
}

/// A multivariable record in absolute units, as [`assess_record`] takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoRecord {
    /// The time axis of the samples (the time column, or k·sample_time).
    pub time: Vec<f64>,
    /// r per CV.
    pub set_points: Vec<Vec<f64>>,
    /// u per MV.
    pub inputs: Vec<Vec<f64>>,
    /// y per CV.
    pub outputs: Vec<Vec<f64>>,
    /// The continuous segments' lengths, in order (each is filtered from zero state);
    /// they add up to the record's length.
    pub segment_lengths: Vec<usize>,
    /// The input's records, repeated in `y0.csv` (none for arrays).
    pub raw: Option<RawRecords>,
    /// The first and last samples assessed.
    pub time_range: TimeRangeJson,
    /// What reading the record found that may make the verdict untrustworthy.
    pub warnings: Vec<String>,
}

/// Where a multivariable record comes from and what its signals are called, for the
/// report and the messages.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoSource {
    /// The configuration (for arrays, a placeholder name).
    pub config: PathBuf,
    /// The data file (for arrays, a placeholder name).
    pub data: PathBuf,
    /// The sample time, in `time_unit`.
    pub sample_time: f64,
    /// The time unit's symbol.
    pub time_unit: String,
    /// The CV names, in order.
    pub cvs: Vec<String>,
    /// The MV names, in order.
    pub mvs: Vec<String>,
    /// The set-point names, in CV order.
    pub set_points: Vec<String>,
}

/// The loop's model and nominal loop, as [`assess_record`] uses them: G0 and S0 in
/// deviation variables, the offsets that make them, the estimator's innovations filter
/// and the MV limits where the controller has them.
#[derive(Debug, Clone, Copy)]
pub struct MimoLoop<'a> {
    /// G0 (p × m).
    pub model: &'a NominalModel,
    /// S0 (p × p).
    pub sensitivity: &'a NominalSensitivity,
    /// The model sees u − u_offset.
    pub u_offset: &'a [f64],
    /// The model sees y − y_offset.
    pub y_offset: &'a [f64],
    /// The innovations filter ([u; y] in deviation variables to the one-step prediction
    /// errors) of a controller with a Kalman predictor; otherwise the output bias's
    /// innovations are tested.
    pub innovation_filter: Option<&'a DiscreteSs>,
    /// (u_min, u_max) per MV, absolute.
    pub limits: Option<(&'a [f64], &'a [f64])>,
    /// The nominal loop as the report states it.
    pub nominal: &'a NominalJson,
}

/// The model G0 of a multivariable config, discrete, with its transfer matrix when given
/// as one.
struct Model {
    system: DiscreteSs,
    transfer: Option<DiscreteTfm>,
}

fn lti_error(config: &Path, what: &str) -> impl FnOnce(nomsens_lti::Error) -> Error {
    let (path, what) = (config.to_path_buf(), what.to_string());
    move |source| Error::Lti { path, what, source }
}

fn assess_error(path: &Path, what: &str) -> impl FnOnce(nomsens_assess::Error) -> Error {
    let (path, what) = (path.to_path_buf(), what.to_string());
    move |source| Error::Assess { path, what, source }
}

fn build_model(config: &AssessConfig, spec: &MimoModelSpec) -> Result<Model> {
    const WHAT: &str = "[model] (the controller's model G0)";
    let ts = config.sample_time;
    let lti = |e| lti_error(&config.path, WHAT)(e);
    match &spec.system {
        MimoSystem::StateSpace { a, b, c, d } => {
            let system = StateSpace::new(
                a.clone(),
                b.clone(),
                c.clone(),
                d.clone(),
                Discrete::new(ts).map_err(lti)?,
            )
            .map_err(lti)?;
            Ok(Model {
                system,
                transfer: None,
            })
        }
        MimoSystem::Transfer {
            num,
            den,
            dead_time,
            domain,
        } => {
            let tfm = match domain {
                Domain::Continuous => {
                    let rows = (0..num.len())
                        .map(|i| {
                            (0..num[i].len())
                                .map(|j| (num[i][j].clone(), den[i][j].clone(), dead_time[i][j]))
                                .collect()
                        })
                        .collect();
                    ContinuousTfm::from_parts(rows)
                        .and_then(|g| g.zoh(ts))
                        .map_err(lti)?
                }
                Domain::Discrete => {
                    let rows = (0..num.len())
                        .map(|i| {
                            (0..num[i].len())
                                .map(|j| {
                                    let delay = (dead_time[i][j] / ts).round() as usize;
                                    (num[i][j].clone(), den[i][j].clone(), delay)
                                })
                                .collect()
                        })
                        .collect();
                    DiscreteTfm::from_parts(rows, ts).map_err(lti)?
                }
            };
            Ok(Model {
                system: tfm.to_ss().map_err(lti)?,
                transfer: Some(tfm),
            })
        }
    }
}

/// The controller's realisation and what it says about the loop.
struct Controller {
    nominal: NominalLoop,
    /// The estimator's innovations filter (inputs [u; y] in deviation variables), when
    /// the controller has a Kalman predictor.
    innovation_filter: Option<DiscreteSs>,
}

fn build_controller(
    config: &AssessConfig,
    model: &Model,
    spec: &MimoModelSpec,
    nominal: &MimoNominalSpec,
) -> Result<Controller> {
    let path = &config.path;
    let what = format!("[nominal.{}]", nominal.source());
    let mpc_error = |source: nomsens_mpc::Error| match source {
        nomsens_mpc::Error::UnstableLoop { spectral_radius } => Error::UnstableNominalLoop {
            path: path.clone(),
            source_name: nominal.source().to_string(),
            spectral_radius,
        },
        source => Error::Mpc {
            path: path.clone(),
            what: what.clone(),
            source,
        },
    };
    match nominal {
        MimoNominalSpec::OffsetFreeLq(lq) => {
            let (a, b, c) = (model.system.a(), model.system.b(), model.system.c());
            let mpc = LqMpc::new(LqMpcConfig {
                a: a.clone(),
                b: b.clone(),
                c: c.clone(),
                bd: lq.bd.clone(),
                cd: lq.cd.clone(),
                kalman_gain: KalmanGain::Given(lq.kalman_gain.clone()),
                output_weight: lq.output_weight.clone(),
                input_weight: lq.input_weight.clone(),
                u_offset: spec.u_offset.clone(),
                y_offset: spec.y_offset.clone(),
                u_min: lq.u_min.clone(),
                u_max: lq.u_max.clone(),
                sample_time: config.sample_time,
            })
            .map_err(mpc_error)?;
            Ok(Controller {
                nominal: mpc.nominal_loop().map_err(mpc_error)?,
                innovation_filter: Some(mpc.innovation_filter().map_err(mpc_error)?),
            })
        }
        MimoNominalSpec::Controller { controller, .. } => {
            let law = LinearController::new(
                controller.a.clone(),
                controller.b_r.clone(),
                controller.b_y.clone(),
                controller.c.clone(),
                controller.d_r.clone(),
                controller.d_y.clone(),
            )
            .map_err(mpc_error)?;
            Ok(Controller {
                nominal: law.nominal_loop(&model.system).map_err(mpc_error)?,
                innovation_filter: None,
            })
        }
        MimoNominalSpec::Dmc { config: tuning, .. } => {
            let tfm = model
                .transfer
                .as_ref()
                .expect("the config check requires a transfer matrix for dmc");
            let dmc = MimoDmc::new(tuning.clone(), tfm).map_err(mpc_error)?;
            Ok(Controller {
                nominal: dmc.nominal_loop().map_err(mpc_error)?,
                innovation_filter: None,
            })
        }
    }
}

/// Assesses a multivariable config.
pub fn assess(config: &AssessConfig) -> Result<MimoAssessment> {
    assess_staging(config, None).map(|(assessment, _)| assessment)
}

/// [`assess`], and with `out` `y0.csv` staged there while the indices are computed (see
/// [`run_record`]).
fn assess_staging(
    config: &AssessConfig,
    out: Option<&Path>,
) -> Result<(MimoAssessment, Option<Staged>)> {
    let SystemSpec::Multivariable {
        model: model_spec,
        nominal: nominal_spec,
    } = &config.system
    else {
        return Err(Error::InvalidSetting {
            path: config.path.clone(),
            field: "model".to_string(),
            requirement: "is in the SISO forms; it is assessed by crate::assess".to_string(),
        });
    };
    let config_path = &config.path;
    let data_path = &config.data.path;
    // The model and the nominal loop first: a controller that does not stabilise its
    // model is reported before a large file is read.
    let model = build_model(config, model_spec)?;
    let controller = build_controller(config, &model, model_spec, nominal_spec)?;
    let nominal_model = NominalModel::from_ss(model.system.clone())
        .map_err(assess_error(config_path, "[model]"))?;
    let sensitivity = NominalSensitivity::from_ss(controller.nominal.output_sensitivity().clone())
        .map_err(assess_error(config_path, "S0 of the nominal loop"))?;

    let loaded = crate::assess::load(config)?;
    let columns = &config.data.columns;
    let (p, m) = (columns.outputs.len(), columns.inputs.len());
    let crate::assess::Loaded {
        mut table,
        segments,
        time_range,
        mut warnings,
    } = loaded;
    let n_signals = 2 * p + m;
    let mut take = |index: usize| -> Vec<f64> {
        table
            .take(index)
            .map(|(_, values)| segments.gather(values))
            .unwrap_or_default()
    };
    let set_points: Vec<Vec<f64>> = (0..p).map(&mut take).collect();
    let inputs: Vec<Vec<f64>> = (p..p + m).map(&mut take).collect();
    let outputs: Vec<Vec<f64>> = (p + m..n_signals).map(&mut take).collect();
    let time_column = take(n_signals);
    let segment_lengths = segments.lengths();
    let n = set_points[0].len();
    let mut raw = table.raw.take();
    if let Some(raw) = raw.as_mut()
        && !segments.is_whole(table.n_rows)
    {
        raw.select(segments.kept.iter().flat_map(Clone::clone).collect());
    }
    let time = if time_column.len() == n {
        time_column
    } else {
        (0..n).map(|k| k as f64 * config.sample_time).collect()
    };
    let record = MimoRecord {
        time,
        set_points,
        inputs,
        outputs,
        segment_lengths,
        raw,
        time_range,
        warnings: std::mem::take(&mut warnings),
    };
    let nominal = NominalJson {
        source: nominal_spec.source().to_string(),
        spectral_radius: controller.nominal.spectral_radius(),
        s0_order: controller.nominal.output_sensitivity().n_states(),
        t_r_order: Some(controller.nominal.setpoint_response().n_states()),
        full_order: Some(controller.nominal.full_order()),
    };
    let system = MimoLoop {
        model: &nominal_model,
        sensitivity: &sensitivity,
        u_offset: &model_spec.u_offset,
        y_offset: &model_spec.y_offset,
        innovation_filter: controller.innovation_filter.as_ref(),
        limits: nominal_spec.limits(),
        nominal: &nominal,
    };
    let source = MimoSource {
        config: config_path.clone(),
        data: data_path.clone(),
        sample_time: config.sample_time,
        time_unit: config.time_unit.symbol().to_string(),
        cvs: columns.outputs.clone(),
        mvs: columns.inputs.clone(),
        set_points: config.data.columns.set_points.clone(),
    };
    run_record(record, &system, &config.assess, &source, out)
}

/// Assesses a multivariable record (absolute units) with the loop's model and nominal
/// loop: what `nomsens assess` does once the config and the data are read, and what the
/// Python package runs for arrays.
///
/// # Errors
/// A record that does not match the model's shape, non-finite values (named by signal and
/// sample), too few samples, a base case that cannot be read or does not match.
pub fn assess_record(
    record: MimoRecord,
    system: &MimoLoop<'_>,
    settings: &AssessSpec,
    source: &MimoSource,
) -> Result<MimoAssessment> {
    run_record(record, system, settings, source, None).map(|(assessment, _)| assessment)
}

/// [`assess_record`], and with `out` (an existing directory) `y0.csv` staged there under
/// a temporary name while the indices are computed, since it needs only the signals; it
/// is discarded again when the assessment fails.
fn run_record(
    record: MimoRecord,
    system: &MimoLoop<'_>,
    settings: &AssessSpec,
    source: &MimoSource,
    out: Option<&Path>,
) -> Result<(MimoAssessment, Option<Staged>)> {
    let MimoRecord {
        time,
        set_points,
        inputs,
        outputs,
        segment_lengths,
        raw,
        time_range,
        mut warnings,
    } = record;
    let (config_path, data_path) = (&source.config, &source.data);
    let (p, m) = (source.cvs.len(), source.mvs.len());
    let shapes = [
        ("r", set_points.len(), p),
        ("u", inputs.len(), m),
        ("y", outputs.len(), p),
    ];
    for (signal, found, expected) in shapes {
        if found != expected {
            return Err(Error::InvalidSetting {
                path: data_path.clone(),
                field: signal.to_string(),
                requirement: format!(
                    "has {found} channels; the model is {} × {} (CVs × MVs), so it needs {expected}",
                    system.model.n_outputs(),
                    system.model.n_inputs()
                ),
            });
        }
    }
    if system.model.n_outputs() != p || system.model.n_inputs() != m {
        return Err(Error::InvalidSetting {
            path: config_path.clone(),
            field: "model".to_string(),
            requirement: format!(
                "is {} × {}; the record names {p} CVs and {m} MVs",
                system.model.n_outputs(),
                system.model.n_inputs()
            ),
        });
    }
    let n = set_points.first().map_or(0, Vec::len);
    if segment_lengths.iter().sum::<usize>() != n {
        return Err(Error::InvalidSetting {
            path: data_path.clone(),
            field: "segments".to_string(),
            requirement: format!(
                "cover {} samples; the record has {n}",
                segment_lengths.iter().sum::<usize>()
            ),
        });
    }
    let required = settings
        .acf_lags
        .saturating_mul(4)
        .max(nomsens_assess::MIN_SAMPLES);
    if let Some(&short) = segment_lengths.iter().find(|&&length| length < required) {
        return Err(Error::TooFewSamples {
            path: data_path.clone(),
            purpose: format!(
                "acf_lags = {} (at most a quarter of the record)",
                settings.acf_lags
            ),
            required,
            found: short,
        });
    }
    let (nominal_model, sensitivity) = (system.model, system.sensitivity);
    let (u_offset, y_offset) = (system.u_offset, system.y_offset);

    // Deviation variables, as the model and the controller see them.
    let shift =
        |values: &[f64], offset: f64| -> Vec<f64> { values.iter().map(|v| v - offset).collect() };
    let r_dev: Vec<Vec<f64>> = (0..p).map(|i| shift(&set_points[i], y_offset[i])).collect();
    let y_dev: Vec<Vec<f64>> = (0..p).map(|i| shift(&outputs[i], y_offset[i])).collect();
    let u_dev: Vec<Vec<f64>> = (0..m).map(|j| shift(&inputs[j], u_offset[j])).collect();

    // ŷ and y0, each segment from zero state.
    let reserve = if segment_lengths.len() == 1 { 0 } else { n };
    let mut model_dev = vec![Vec::with_capacity(reserve); p];
    let mut nominal_dev = vec![Vec::with_capacity(reserve); p];
    let mut offset = 0;
    for &length in &segment_lengths {
        let range = offset..offset + length;
        offset += length;
        let u_segment = slices(&u_dev, range.clone());
        let model_output = nominal_model
            .simulate_channels(&u_segment)
            .map_err(assess_error(data_path, "the model output"))?;
        let record = RecordedLoop::multivariable_with_outputs(
            &slices(&r_dev, range.clone()),
            &u_segment,
            &slices(&y_dev, range.clone()),
            &refs(&model_output),
        )
        .map_err(assess_error(data_path, "the record"))?;
        let y0 = record
            .nominal_outputs(sensitivity)
            .map_err(assess_error(data_path, "the nominal output y0"))?;
        if segment_lengths.len() == 1 {
            // One segment: its signals are the record's, without a copy.
            (model_dev, nominal_dev) = (model_output, y0);
        } else {
            for i in 0..p {
                model_dev[i].extend_from_slice(&model_output[i]);
                nominal_dev[i].extend_from_slice(&y0[i]);
            }
        }
    }

    let absolute = |channels: &[Vec<f64>]| -> Vec<Vec<f64>> {
        channels
            .iter()
            .zip(y_offset)
            .map(|(c, o)| c.iter().map(|v| v + o).collect())
            .collect()
    };
    let signals = MimoSignals {
        time,
        set_points,
        inputs,
        outputs,
        model_outputs: absolute(&model_dev),
        nominal_outputs: absolute(&nominal_dev),
        raw,
    };
    let stage_csv = || -> Result<Staged> {
        let out = out.expect("only staged with a directory");
        std::fs::create_dir_all(out).map_err(|source| Error::Write {
            path: out.to_path_buf(),
            source,
        })?;
        let named = csv_columns(&signals, source);
        let columns: Vec<(&str, &[f64])> = named.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let contents = crate::report::Contents::Table {
            raw: signals.raw.as_ref(),
            columns: &columns,
            n_rows: n,
        };
        crate::report::stage(out, "y0.csv", contents)
    };
    let conclude = || -> Result<MimoAssessment> {
        let (set_points, inputs) = (&signals.set_points, &signals.inputs);
        // The matched Ivar and the model error, over every segment.
        // The product's rule (`nomsens-assess`): L_g from the model's memory, every channel's
        // delay within the instruments' lead (docs/method.md §7).
        let defaults = EvidenceSettings::for_model(nominal_model, n)
            .map_err(assess_error(config_path, "the model's memory and delays"))?;
        let evidence_settings = EvidenceSettings {
            model_error_length: settings
                .model_error_length
                .unwrap_or(defaults.model_error_length),
            replicates: settings.bootstrap_replicates,
            confidence: settings.confidence,
            seed: settings.seed,
            ..defaults
        };
        let moving: Vec<bool> = set_points
            .iter()
            .map(|r| r.iter().any(|v| *v != r[0]))
            .collect();
        let moving_set_points = moving.iter().filter(|&&b| b).count();
        let record = RecordedLoop::multivariable_with_outputs(
            &refs(&r_dev),
            &refs(&u_dev),
            &refs(&y_dev),
            &refs(&model_dev),
        )
        .map_err(assess_error(data_path, "the record"))?;
        let evidence = if moving_set_points == 0 {
            None
        } else {
            match nomsens_assess::mismatch_evidence_channels(
                &record,
                &refs(&nominal_dev),
                &segment_lengths,
                sensitivity,
                &evidence_settings,
            ) {
                Ok(evidence) => Some(evidence),
                Err(error) => {
                    warnings.push(format!(
                    "The model error could not be estimated ({error}): no matched Ivar and no localisation."
                ));
                    None
                }
            }
        };
        let localisation = match &evidence {
            Some(evidence) => match nomsens_assess::localise_mismatch(
                evidence.model_error(),
                nominal_model,
                moving_set_points,
            ) {
                Ok(localisation) => Some(localisation),
                Err(error @ nomsens_assess::Error::NonFiniteIndex { .. }) => {
                    warnings.push(format!(
                        "The channels could not be scored ({error}): no localisation."
                    ));
                    None
                }
                Err(error) => return Err(assess_error(config_path, "the localisation")(error)),
            },
            None => None,
        };

        // Per CV: Ivar, ACFs and the diagnosis.
        let diagnosis_settings = DiagnosisSettings {
            ivar_lower: settings.ivar_lower,
            ivar_upper: settings.ivar_upper,
            max_lag: settings.acf_lags,
            ..DiagnosisSettings::default()
        };
        // The CVs' diagnoses in parallel, beside the regulation check (the innovations).
        let diagnose = || -> Result<Vec<_>> {
            (0..p)
                .into_par_iter()
                .map(|i| {
                    let e = evidence.as_ref().and_then(|e| e.evidence()[i]);
                    diagnose_segmented(
                        &r_dev[i],
                        &y_dev[i],
                        &nominal_dev[i],
                        &segment_lengths,
                        e,
                        &diagnosis_settings,
                    )
                    .map_err(assess_error(data_path, "the diagnosis"))
                })
                .collect()
        };
        let lags = settings.acf_lags;
        let skip = sensitivity
            .memory(0.01, n.min(10_000))
            .map_err(assess_error(config_path, "the memory of S0"))?
            .min(n / 4);
        let whiteness = || -> Result<_> {
            Ok(match system.innovation_filter {
                Some(filter) => {
                    let tests = nomsens_assess::innovation_whiteness(
                        filter,
                        &refs(&u_dev),
                        &refs(&y_dev),
                        lags,
                        skip,
                    )
                    .map_err(assess_error(data_path, "the innovations"))?;
                    innovation_json(&source.cvs, tests, "kalman predictor")
                }
                None => {
                    let mut tests = Vec::with_capacity(p);
                    for i in 0..p {
                        let residual: Vec<f64> = y_dev[i]
                            .iter()
                            .zip(&model_dev[i])
                            .map(|(y, yh)| y - yh)
                            .collect();
                        let innovations = nomsens_assess::bias_innovations(&residual);
                        tests.push(
                            nomsens_assess::ljung_box(
                                &innovations[skip.min(innovations.len())..],
                                lags,
                            )
                            .map_err(assess_error(data_path, "the innovations"))?,
                        );
                    }
                    innovation_json(&source.cvs, tests, "output bias")
                }
            })
        };
        let (diagnoses, innovation_whiteness) = rayon::join(diagnose, whiteness);
        let (diagnoses, innovation_whiteness) = (diagnoses?, innovation_whiteness?);

        // Saturation and the regulation check.
        let limits = system.limits;
        let saturation = match limits {
            Some((lo, hi)) => Some(
                nomsens_assess::saturation(&refs(inputs), lo, hi)
                    .map_err(assess_error(data_path, "the saturation check"))?,
            ),
            None => None,
        };
        if let Some(s) = &saturation
            && s.warrants_warning()
        {
            warnings.push(format!(
            "An MV sits at or beyond a limit on {:.1} % of the samples: the loop then runs open in that MV, not the unconstrained linear law that S0 describes, so y0 and the indices mix mismatch with saturation there; assess a window without saturation where you can.",
            100.0 * s.any
        ));
        }
        // SQR against a base case holding the CVs under their own headers.
        let sqr = match &settings.base {
            None => None,
            Some(base) => Some(base_sqr(base, &source.cvs, &nominal_dev, y_offset)?),
        };

        let mut cv_diagnoses = Vec::with_capacity(p);
        for (i, diagnosis) in diagnoses.iter().enumerate() {
            let mut sentences = diagnosis.sentences().to_vec();
            if let Some(first) = sentences.first_mut() {
                *first = format!("{}: {first}", source.cvs[i]);
            }
            cv_diagnoses.push(CvDiagnosisJson {
                cv: source.cvs[i].clone(),
                effect: effect_name(diagnosis.effect()).to_string(),
                oscillation_y: crate::assess::oscillation_json(diagnosis.measured_oscillation()),
                oscillation_y0: crate::assess::oscillation_json(diagnosis.nominal_oscillation()),
                sentences,
            });
        }
        for (i, is_moving) in moving.iter().enumerate() {
            if !is_moving {
                warnings.push(format!(
                "The set-point {} of {} does not change over the record: Ivar is not defined for that CV (null); judge it by the innovations' whiteness.",
                source.set_points[i], source.cvs[i]
            ));
            }
        }
        let loop_diagnosis = loop_diagnosis(
            &cv_diagnoses,
            localisation.as_ref(),
            &source.cvs,
            &source.mvs,
            saturation.as_ref(),
        );
        if let Some(l) = &localisation
            && !l.separable()
        {
            warnings.push(localisation_caveat(l, m));
        }
        let channels = localisation
            .as_ref()
            .map(|l| {
                l.channels()
                    .iter()
                    .map(|c| ChannelJson {
                        cv: source.cvs[c.output].clone(),
                        mv: source.mvs[c.input].clone(),
                        score: c.score,
                        mismatch_norm: c.mismatch_norm,
                        noise_norm: c.noise_norm,
                        model_norm: c.model_norm,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let nominal = system.nominal.clone();
        let matched_ivar = diagnoses
            .iter()
            .map(|d| d.evidence().map(MatchedIvarJson::from))
            .collect();
        Ok(MimoAssessment {
            nomsens_version: env!("CARGO_PKG_VERSION").to_string(),
            config: config_path.clone(),
            data: data_path.clone(),
            n_samples: n,
            sample_time: source.sample_time,
            time_unit: source.time_unit.clone(),
            cvs: source.cvs.clone(),
            mvs: source.mvs.clone(),
            set_points: source.set_points.clone(),
            ivar: diagnoses.iter().map(|d| d.variance_index()).collect(),
            matched_ivar,
            acf_y: diagnoses
                .iter()
                .map(|d| d.measured_acf().values().to_vec())
                .collect(),
            acf_y0: diagnoses
                .iter()
                .map(|d| d.nominal_acf().map(|a| a.values().to_vec()))
                .collect(),
            acf_band: diagnoses.iter().map(|d| d.measured_acf().band()).collect(),
            diagnosis: cv_diagnoses,
            loop_diagnosis,
            saturated_fraction: saturation.as_ref().map(|s| s.any),
            saturated_fraction_per_mv: saturation.as_ref().map(|s| s.per_input.clone()),
            innovation_whiteness,
            channels,
            localisation: localisation.as_ref().map(|l| LocalisationJson {
                input_condition: l
                    .input_condition()
                    .is_finite()
                    .then_some(l.input_condition()),
                moving_set_points: l.moving_set_points(),
                separable: l.separable(),
                model_error_length: evidence.as_ref().map_or(0, |e| e.model_error().length()),
            }),
            nominal,
            sqr,
            time_range,
            warnings,
            notes: notes(),
            signals: MimoSignals::default(),
        })
    };
    let (concluded, staged) = match out {
        Some(_) => {
            let (concluded, staged) = rayon::join(conclude, stage_csv);
            (concluded, Some(staged?))
        }
        None => (conclude(), None),
    };
    match concluded {
        Ok(mut assessment) => {
            assessment.signals = signals;
            Ok((assessment, staged))
        }
        Err(error) => {
            crate::report::discard(staged.as_slice());
            Err(error)
        }
    }
}

/// Each channel's samples `range`.
fn slices(channels: &[Vec<f64>], range: std::ops::Range<usize>) -> Vec<&[f64]> {
    channels.iter().map(|c| &c[range.clone()]).collect()
}

/// Each channel whole.
fn refs(channels: &[Vec<f64>]) -> Vec<&[f64]> {
    channels.iter().map(Vec::as_slice).collect()
}

fn effect_name(effect: Option<MismatchEffect>) -> &'static str {
    match effect {
        None => "not defined",
        Some(MismatchEffect::Degrades) => "degrades",
        Some(MismatchEffect::Helps) => "helps",
        Some(MismatchEffect::Negligible) => "negligible",
        Some(_) => "inconclusive",
    }
}

fn innovation_json(
    cvs: &[String],
    tests: Vec<nomsens_assess::LjungBox>,
    estimator: &str,
) -> Vec<InnovationJson> {
    cvs.iter()
        .zip(tests)
        .map(|(cv, t)| InnovationJson {
            cv: cv.clone(),
            statistic: t.statistic,
            lags: t.lags,
            p_value: t.p_value,
            white: t.p_value >= WHITENESS_LEVEL,
            estimator: estimator.to_string(),
        })
        .collect()
}

fn localisation_caveat(l: &nomsens_assess::Localisation, m: usize) -> String {
    if l.moving_set_points() < m {
        format!(
            "Only {} set-point(s) move for {m} MVs: the data cannot tell the channels of one CV apart (the set-points are the only excitation the estimate uses); the channel ranking is not reliable. Move more set-points independently.",
            l.moving_set_points()
        )
    } else {
        format!(
            "The MVs moved together (variance inflation {:.3e} ≥ {:.0e}): the data cannot tell the channels of one CV apart; the channel ranking is not reliable. Move the set-points independently.",
            l.input_condition(),
            nomsens_assess::SEPARABILITY_LIMIT
        )
    }
}

fn loop_diagnosis(
    cvs: &[CvDiagnosisJson],
    localisation: Option<&nomsens_assess::Localisation>,
    cv_names: &[String],
    mv_names: &[String],
    saturation: Option<&nomsens_assess::Saturation>,
) -> LoopDiagnosisJson {
    let effects: Vec<&str> = cvs.iter().map(|c| c.effect.as_str()).collect();
    let effect = if effects.contains(&"degrades") {
        "degrades"
    } else if effects.contains(&"inconclusive") {
        "inconclusive"
    } else if effects.contains(&"helps") {
        "helps"
    } else if effects.contains(&"negligible") {
        "negligible"
    } else {
        "not defined"
    };
    let listed: Vec<String> = cvs
        .iter()
        .map(|c| format!("{}: {}", c.cv, c.effect))
        .collect();
    let mut sentences = vec![format!(
        "Per CV, the mismatch's effect on control: {}.",
        listed.join("; ")
    )];
    if let Some(l) = localisation {
        let ranked: Vec<String> = l
            .channels()
            .iter()
            .take(3)
            .map(|c| {
                format!(
                    "{} ← {} (score {:.3})",
                    cv_names[c.output], mv_names[c.input], c.score
                )
            })
            .collect();
        sentences.push(if l.separable() {
            format!(
                "The model error sits mostly in channel {}; the channels ranked: {}.",
                ranked[0],
                ranked.join(", ")
            )
        } else {
            format!(
                "The data cannot tell the channels apart (see the warnings); the ranking, for information only: {}.",
                ranked.join(", ")
            )
        });
    }
    if let Some(s) = saturation
        && s.any > 0.0
    {
        sentences.push(format!(
            "MVs at their limits on {:.1} % of the samples: there u is not the unconstrained law that S0 describes, and y0 = T_r·r + S0·G0·δ with δ the clipping (applied minus unclipped input), so y0 carries the nominal loop's response to the clipping. Saturation alone does not fake a mismatch (with a perfect model y0 = y still), but with one it biases the verdict, the more the longer the MVs sit at their limits.",
            100.0 * s.any
        ));
    }
    LoopDiagnosisJson {
        effect: effect.to_string(),
        sentences,
    }
}

fn notes() -> Vec<String> {
    vec![
        "Variances are population variances (divided by n).".to_string(),
        "y0 = y − S0·(y − ŷ) with the p × p output sensitivity S0 of the controller's linear realisation around its model; it equals the nominal set-point response T_r·r for any linear controller.".to_string(),
        "The model sees deviation variables: u − u_offset and y − y_offset (r − y_offset for the set-points); ŷ and y0 are reported in absolute units.".to_string(),
        "The innovations' whiteness mixes model and disturbance-model errors: coloured innovations say that the pair is wrong, not which.".to_string(),
    ]
}

fn base_sqr(
    base: &crate::config::BaseSpec,
    cvs: &[String],
    nominal_dev: &[Vec<f64>],
    y_offset: &[f64],
) -> Result<Vec<SqrJson>> {
    let requests: Vec<crate::data::ColumnRequest> = cvs
        .iter()
        .map(|cv| crate::data::ColumnRequest::required(cv, "the base case's CV", "[data] y"))
        .collect();
    let table = crate::data::read_columns(&base.path, &requests, None, false)?;
    let mut sqr = Vec::with_capacity(cvs.len());
    for (i, _) in cvs.iter().enumerate() {
        let base_values = table.values(i).expect("required column");
        let y0: Vec<f64> = nominal_dev[i].iter().map(|v| v + y_offset[i]).collect();
        if base_values.len() != y0.len() {
            return Err(Error::LengthMismatch {
                path: base.path.clone(),
                reference: PathBuf::from(&base.path),
                expected: y0.len(),
                found: base_values.len(),
            });
        }
        let s = nomsens_assess::squared_residual(&y0, base_values)
            .map_err(assess_error(&base.path, "SQR against the base case"))?;
        sqr.push(SqrJson {
            sum: s.sum,
            mean: s.mean,
            n_samples: s.n_samples,
            base: base.path.clone(),
        });
    }
    Ok(sqr)
}

impl MimoAssessment {
    /// The lines `nomsens assess` prints.
    pub fn console_text(&self) -> String {
        let ivar: Vec<String> = self
            .cvs
            .iter()
            .zip(&self.ivar)
            .map(|(cv, v)| match v {
                Some(v) => format!("{cv} {v:.4}"),
                None => format!("{cv} not defined"),
            })
            .collect();
        let mut text = format!(
            "{} ({}×{} loop; Ivar of eq. 14: {}), {} samples\n",
            self.loop_diagnosis.effect,
            self.cvs.len(),
            self.mvs.len(),
            ivar.join(", "),
            self.n_samples
        );
        for warning in &self.warnings {
            text.push_str(&format!("  warning: {warning}\n"));
        }
        for sentence in &self.loop_diagnosis.sentences {
            text.push_str(&format!("  {sentence}\n"));
        }
        text
    }

    /// The `y0.csv` columns after the input's: `yhat_<cv>` and `y0_<cv>` per CV, and the
    /// input columns themselves when the records are not repeated.
    pub fn csv_columns(&self) -> Vec<(String, &[f64])> {
        let names = Names {
            set_points: &self.set_points,
            mvs: &self.mvs,
            cvs: &self.cvs,
        };
        columns_of(&self.signals, names)
    }
}

/// The column names of a multivariable record.
#[derive(Clone, Copy)]
struct Names<'a> {
    set_points: &'a [String],
    mvs: &'a [String],
    cvs: &'a [String],
}

/// [`MimoAssessment::csv_columns`] of `signals` under the names of `source`.
fn csv_columns<'a>(signals: &'a MimoSignals, source: &'a MimoSource) -> Vec<(String, &'a [f64])> {
    let names = Names {
        set_points: &source.set_points,
        mvs: &source.mvs,
        cvs: &source.cvs,
    };
    columns_of(signals, names)
}

fn columns_of<'a>(s: &'a MimoSignals, names: Names<'a>) -> Vec<(String, &'a [f64])> {
    let mut columns: Vec<(String, &[f64])> = Vec::new();
    if s.raw.is_none() {
        columns.push(("t".to_string(), &s.time));
        for (name, values) in names.set_points.iter().zip(&s.set_points) {
            columns.push((name.clone(), values));
        }
        for (name, values) in names.mvs.iter().zip(&s.inputs) {
            columns.push((name.clone(), values));
        }
        for (name, values) in names.cvs.iter().zip(&s.outputs) {
            columns.push((name.clone(), values));
        }
    }
    for (name, values) in names.cvs.iter().zip(&s.model_outputs) {
        columns.push((format!("yhat_{name}"), values));
    }
    for (name, values) in names.cvs.iter().zip(&s.nominal_outputs) {
        columns.push((format!("y0_{name}"), values));
    }
    columns
}

/// Assesses and writes `y0.csv`, `report.md`, `report.html` and `report.json` into
/// `out`, all or nothing. `y0.csv`, the largest, is written (under a temporary name)
/// while the indices are computed, as for a SISO loop.
pub fn assess_and_write(
    config: &AssessConfig,
    out: &Path,
) -> Result<(MimoAssessment, Vec<PathBuf>)> {
    let (assessment, staged) = assess_staging(config, Some(out))?;
    let staged = staged.into_iter().collect::<Vec<_>>();
    let json = serde_json::to_string_pretty(&assessment).expect("the report has only plain fields");
    let markdown = crate::html::render_mimo_markdown(&assessment);
    let html = match crate::html::render_mimo_html(&assessment) {
        Ok(html) => html,
        Err(message) => {
            crate::report::discard(&staged);
            return Err(Error::Render { message });
        }
    };
    let files = crate::report::write_files_after(
        out,
        staged,
        &[
            (
                "report.md",
                crate::report::Contents::Bytes(markdown.as_bytes()),
            ),
            (
                "report.html",
                crate::report::Contents::Bytes(html.as_bytes()),
            ),
            (
                "report.json",
                crate::report::Contents::Bytes(json.as_bytes()),
            ),
        ],
    )?;
    Ok((assessment, files))
}

/// A p × m matrix of the channels' scores, CV rows, MV columns (zero where not scored).
pub fn score_matrix(assessment: &MimoAssessment) -> DMatrix<f64> {
    let (p, m) = (assessment.cvs.len(), assessment.mvs.len());
    let mut scores = DMatrix::zeros(p, m);
    for channel in &assessment.channels {
        let i = assessment.cvs.iter().position(|c| *c == channel.cv);
        let j = assessment.mvs.iter().position(|c| *c == channel.mv);
        if let (Some(i), Some(j)) = (i, j) {
            scores[(i, j)] = channel.score;
        }
    }
    scores
}
