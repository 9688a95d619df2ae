//! The nominal output and the assessment: of arrays, and of a CLI config file.

use std::path::PathBuf;

use nomsens_assess::{
    DiagnosisSettings, EvidenceSettings, MismatchEffect, NominalModel, NominalOutputFilter,
    Oscillation, RecordedLoop, StartState,
};
use nomsens_cli::model::TfJson;
use nomsens_cli::report::{
    DataQualityJson, DiagnosisJson, MatchedIvarJson, OscillationJson, SensitivityJson, Signal,
    Signals, TimeRangeJson, TimeStamp,
};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::systems::{DiscreteModel, Sensitivity};
use crate::{cli_error, value_error};

/// The longest impulse response of S0 and G0 examined for their memory (as the CLI).
const MEMORY_HORIZON: usize = 100_000;

/// The fewest samples over which the record's start is judged (as the CLI).
const START_WINDOW_MIN: usize = 10;

/// The share of saturated samples above which a warning is given (as the CLI).
const SATURATION_WARNING: f64 = 0.01;

/// A new numpy signal.
type Array<'py> = Bound<'py, PyArray1<f64>>;

/// A contiguous read-only view (the Python layer makes every signal one).
fn slice<'a>(array: &'a PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    array
        .as_slice()
        .map_err(|_| value_error(format!("{name} must be a contiguous 1-D float64 array")))
}

/// y0 = y − S0·(y − ŷ) with ŷ = G0·u, in one pass from u and y through
/// `nomsens_assess::NominalOutputFilter` (zero initial state), without the GIL.
#[pyfunction]
pub fn nominal_output<'py>(
    py: Python<'py>,
    u: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    model: &DiscreteModel,
    sensitivity: &Sensitivity,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    sensitivity.siso_tf()?;
    let (u_slice, y_slice) = (slice(&u, "u")?, slice(&y, "y")?);
    let out = PyArray1::<f64>::zeros(py, u_slice.len(), false);
    {
        let mut writer = out.readwrite();
        let buffer = writer
            .as_slice_mut()
            .map_err(|_| value_error("the output buffer is not contiguous"))?;
        let (tf, filter) = (&model.tf, &sensitivity.filter);
        py.allow_threads(|| {
            let model = NominalModel::from_tf(tf)?;
            NominalOutputFilter::new(filter, &model)?.nominal_output_into(u_slice, y_slice, buffer)
        })
        .map_err(value_error)?;
    }
    Ok(out)
}

/// (y0, ŷ) as `nomsens assess` computes them: ŷ = G0·u from zero state, then
/// y0 = y − S0·(y − ŷ) through the same filter on (ŷ, y).
#[pyfunction]
pub fn nominal_output_with_model_output<'py>(
    py: Python<'py>,
    r: PyReadonlyArray1<'py, f64>,
    u: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    model: &DiscreteModel,
    sensitivity: &Sensitivity,
) -> PyResult<(Array<'py>, Array<'py>)> {
    sensitivity.siso_tf()?;
    let (r, u, y) = (slice(&r, "r")?, slice(&u, "u")?, slice(&y, "y")?);
    let (tf, filter) = (&model.tf, &sensitivity.filter);
    let (y0, yhat) = py
        .allow_threads(|| -> nomsens_assess::Result<_> {
            let model = NominalModel::from_tf(tf)?;
            let record = RecordedLoop::with_model(r, u, y, &model)?;
            let y0 = record.nominal_output(filter)?;
            Ok((y0, record.model_output().to_vec()))
        })
        .map_err(value_error)?;
    Ok((PyArray1::from_vec(py, y0), PyArray1::from_vec(py, yhat)))
}

/// The settings of an assessment of arrays: those of `[assess]` in a config.
#[derive(Debug, Clone, Copy)]
struct Settings {
    acf_lags: usize,
    ivar_lower: f64,
    ivar_upper: f64,
    offsets: (Option<f64>, Option<f64>),
    model_error_length: Option<usize>,
    replicates: usize,
    confidence: f64,
    seed: u64,
}

/// Assesses a SISO loop from its arrays r, u, y, the model G0 and S0: ŷ, y0, Ivar, the
/// ACFs, the matched Ivar and the diagnosis, as `nomsens assess` does for one segment.
#[pyfunction]
#[pyo3(signature = (
    r, u, y, model, sensitivity, *, acf_lags = 30, ivar_lower = 0.95, ivar_upper = 1.05,
    u_offset = None, y_offset = None, model_error_length = None, bootstrap_replicates = None,
    confidence = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub fn assess(
    py: Python<'_>,
    r: PyReadonlyArray1<'_, f64>,
    u: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    model: &DiscreteModel,
    sensitivity: &Sensitivity,
    acf_lags: usize,
    ivar_lower: f64,
    ivar_upper: f64,
    u_offset: Option<f64>,
    y_offset: Option<f64>,
    model_error_length: Option<usize>,
    bootstrap_replicates: Option<usize>,
    confidence: Option<f64>,
    seed: Option<u64>,
) -> PyResult<Assessment> {
    let defaults = EvidenceSettings::default();
    let settings = Settings {
        acf_lags,
        ivar_lower,
        ivar_upper,
        offsets: (u_offset, y_offset),
        model_error_length,
        replicates: bootstrap_replicates.unwrap_or(defaults.replicates),
        confidence: confidence.unwrap_or(defaults.confidence),
        seed: seed.unwrap_or(nomsens_assess::DEFAULT_SEED),
    };
    let (r, u, y) = (slice(&r, "r")?, slice(&u, "u")?, slice(&y, "y")?);
    let (inner, compute_seconds) = py
        .allow_threads(|| {
            let start = std::time::Instant::now();
            let inner = assess_arrays(r, u, y, model, sensitivity, &settings)?;
            Ok::<_, String>((inner, start.elapsed().as_secs_f64()))
        })
        .map_err(value_error)?;
    Ok(Assessment {
        inner,
        compute_seconds,
    })
}

/// The assessment of one segment of arrays, step by step as `nomsens_cli::assess::measure`
/// and `conclude` take it for a record without a time column, window or mode column.
fn assess_arrays(
    r: &[f64],
    u: &[f64],
    y: &[f64],
    model: &DiscreteModel,
    sensitivity: &Sensitivity,
    settings: &Settings,
) -> Result<nomsens_cli::report::Assessment, String> {
    let err = |what: &str| {
        let what = what.to_string();
        move |source: nomsens_assess::Error| format!("{what}: {source}")
    };
    let n = r.len();
    let required = settings
        .acf_lags
        .saturating_mul(4)
        .max(nomsens_assess::MIN_SAMPLES);
    if n < required {
        return Err(format!(
            "{n} samples, but acf_lags = {} (at most a quarter of the record) needs at least {required}",
            settings.acf_lags
        ));
    }
    let s0_tf = sensitivity.tf.as_ref().ok_or_else(|| {
        let p = sensitivity.n_outputs();
        format!("S0 is {p} × {p} but the model is SISO: pass 2-D signals and G0 of {p} CVs")
    })?;
    let g0 = &model.tf;
    let nominal_model = NominalModel::from_tf(g0).map_err(err("the controller's model G0"))?;
    let filter = &sensitivity.filter;
    let memory = filter
        .memory(0.01, n.min(MEMORY_HORIZON))
        .map_err(err("the memory of S0"))?;
    let given = settings.offsets;
    let given_any = given.0.is_some() || given.1.is_some();
    let mut offsets = (given.0.unwrap_or(0.0), given.1.unwrap_or(0.0));
    let mut operating_point = if given_any { "given" } else { "none" };
    let mut warnings = Vec::new();
    let window = memory.clamp(START_WINDOW_MIN, (n / 10).max(START_WINDOW_MIN));
    let quality =
        nomsens_assess::record_quality(r, u, y, window, offsets).map_err(err("the record"))?;
    let mut starts_at_rest = true;
    match quality.start {
        StartState::AtRest => {}
        StartState::Settled {
            input,
            output,
            samples,
        } => {
            // As the CLI: that steady state is the operating point, given or not.
            warnings.push(format!(
                "The record starts settled at u = {input:.6}, y = {output:.6} (the means of its \
                 first {samples} samples){}: that steady state is its operating point, \
                 subtracted so that the model sees deviation variables{}.",
                if given_any {
                    format!(", away from u = {:.6}, y = {:.6}", offsets.0, offsets.1)
                } else {
                    String::new()
                },
                if given_any {
                    ""
                } else {
                    "; pass u_offset and y_offset if it is known"
                }
            ));
            offsets = (input, output);
            operating_point = if given_any {
                "per segment"
            } else {
                "estimated"
            };
        }
        _ => {
            warnings.push(
                "The record does not start at rest at the operating point: ŷ = G0·u from zero \
                 state then carries a start-up transient that the indices would mistake for \
                 mismatch, so the verdict is withheld."
                    .to_string(),
            );
            starts_at_rest = false;
        }
    }
    if quality.saturation_fraction > SATURATION_WARNING {
        warnings.push(format!(
            "The input sits at its recorded limits on {:.1} % of the samples: a saturated loop \
             is not the linear loop S0 describes, so the indices mix mismatch with saturation.",
            100.0 * quality.saturation_fraction
        ));
    }
    if quality.set_point_moves == 0 {
        warnings.push(
            "The set-point never moves: there is no set-point response to compare, so no \
             verdict can be drawn from this record (regulation data)."
                .to_string(),
        );
    }

    // ŷ = G0·(u − u0) + y0 and y0 through S0 from zero state, as the CLI computes them.
    let input_deviation: Vec<f64> = u.iter().map(|v| v - offsets.0).collect();
    let mut model_output = nominal_model
        .simulate(&input_deviation)
        .map_err(err("the model output"))?;
    if offsets.1 != 0.0 {
        for v in &mut model_output {
            *v += offsets.1;
        }
    }
    let record = RecordedLoop::new(r, u, y, &model_output).map_err(err("the record"))?;
    let nominal_output = record
        .nominal_output(filter)
        .map_err(err("the nominal output y0"))?;
    let nominal_deviation: Vec<f64> = nominal_output.iter().map(|v| v - offsets.1).collect();

    // The matched Ivar's evidence, with the CLI's defaults for the FIR length and lead.
    let defaults =
        EvidenceSettings::for_model(&nominal_model, n).map_err(err("the memory of G0"))?;
    let model_delay = g0.delay() + usize::from(g0.num().first().is_none_or(|&b| b == 0.0));
    let evidence_settings = EvidenceSettings {
        model_error_length: settings
            .model_error_length
            .unwrap_or(defaults.model_error_length),
        instrument_lead: model_delay,
        replicates: settings.replicates,
        confidence: settings.confidence,
        seed: settings.seed,
        ..defaults
    };
    let deviation_record =
        RecordedLoop::new(r, &input_deviation, y, &model_output).map_err(err("the record"))?;
    let evidence = match nomsens_assess::mismatch_evidence(
        &deviation_record,
        &nominal_deviation,
        &[n],
        filter,
        &evidence_settings,
    ) {
        Ok(evidence) => Some(evidence),
        Err(
            nomsens_assess::Error::ConstantSetPoint { .. }
            | nomsens_assess::Error::TooFewSamples { .. }
            | nomsens_assess::Error::ZeroVariance { .. },
        ) => None,
        Err(source) => return Err(format!("the matched Ivar: {source}")),
    };

    let diagnosis_settings = DiagnosisSettings {
        ivar_lower: settings.ivar_lower,
        ivar_upper: settings.ivar_upper,
        max_lag: settings.acf_lags,
        ..DiagnosisSettings::default()
    };
    let diagnosis = nomsens_assess::diagnose_segmented(
        r,
        y,
        &nominal_output,
        &[n],
        evidence,
        &diagnosis_settings,
    )
    .map_err(err("the diagnosis"))?;
    let variance = |signal: &[f64]| {
        nomsens_assess::control_error_variance(signal, r).map_err(err("the control-error variance"))
    };
    let var_control_error = variance(y)?;
    let var_nominal_control_error = variance(&nominal_output)?;
    let effect = match diagnosis.effect() {
        _ if !starts_at_rest => "inconclusive",
        Some(MismatchEffect::Degrades) => "degrades",
        Some(MismatchEffect::Helps) => "helps",
        Some(MismatchEffect::Negligible) => "negligible",
        _ => "inconclusive",
    };
    let mut sentences = diagnosis.sentences().to_vec();
    if !starts_at_rest {
        let first = "Inconclusive: the record does not start at rest at the operating point, so \
                     the indices carry a start-up transient (see the warnings)."
            .to_string();
        match sentences.first_mut() {
            Some(sentence) => *sentence = first,
            None => sentences.push(first),
        }
    }
    let oscillation = |o: Option<Oscillation>| {
        o.map(|o| OscillationJson {
            first_sign_change: o.first_sign_change,
            most_negative_lag: o.most_negative_lag,
            most_negative_value: o.most_negative_value,
        })
    };
    let innovation_whiteness = vec![
        nomsens_cli::assess::innovation_whiteness("y", y, &model_output, &[n], settings.acf_lags)
            .map_err(err("the innovations"))?,
    ];
    let sample_time = g0.sample_time();
    let signal = |name: &str, values: &[f64]| Signal {
        name: name.to_string(),
        values: values.to_vec(),
    };
    Ok(nomsens_cli::report::Assessment {
        nomsens_version: env!("CARGO_PKG_VERSION").to_string(),
        config: PathBuf::from("<nomsens.assess>"),
        data: PathBuf::from("<arrays>"),
        n_samples: n,
        sample_time,
        time_unit: nomsens_cli::time::TimeUnit::Seconds,
        time_range: TimeRangeJson {
            first: TimeStamp::Number(0.0),
            last: TimeStamp::Number((n - 1) as f64 * sample_time),
            from_column: false,
        },
        ivar: diagnosis.variance_index(),
        matched_ivar: diagnosis.evidence().map(MatchedIvarJson::from),
        var_control_error,
        var_nominal_control_error,
        acf_lags: settings.acf_lags,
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
        g0: TfJson::from_tf(g0),
        s0: SensitivityJson {
            tf: TfJson::from_tf_trimmed(s0_tf),
            source: sensitivity.source.clone(),
            spectral_radius: filter.spectral_radius(),
        },
        sqr: None,
        data_quality: DataQualityJson {
            samples_used: n,
            segments: 1,
            segments_dropped: 0,
            set_point_moves: quality.set_point_moves,
            saturation_fraction: quality.saturation_fraction,
            starts_at_rest,
            u_offset: offsets.0,
            y_offset: offsets.1,
            operating_point: operating_point.to_string(),
        },
        controller_replay: None,
        innovation_whiteness,
        warnings,
        notes: nomsens_cli::report::standard_notes(),
        signals: Signals {
            time: None,
            set_point: signal("r", r),
            input: signal("u", u),
            output: signal("y", y),
            model_output,
            nominal_output,
            model_output_name: "yhat".to_string(),
            nominal_output_name: "y0".to_string(),
            raw: None,
        },
    })
}

/// Runs the CLI config at `path` through `nomsens_cli::assess`, the code path of
/// `nomsens assess`; with `out`, writes its four reports there as the command does.
#[pyfunction]
#[pyo3(signature = (path, out = None))]
pub fn assess_config(py: Python<'_>, path: PathBuf, out: Option<PathBuf>) -> PyResult<Py<PyAny>> {
    let inner = py
        .allow_threads(|| match &out {
            None => nomsens_cli::assess::assess_config_report(&path),
            Some(out) => nomsens_cli::assess::assess_and_write(&path, out).map(|w| w.report),
        })
        .map_err(cli_error)?;
    match inner {
        nomsens_cli::assess::Report::Siso(inner) => Ok(Assessment {
            inner: *inner,
            compute_seconds: f64::NAN,
        }
        .into_pyobject(py)?
        .into_any()
        .unbind()),
        nomsens_cli::assess::Report::Multivariable(inner) => {
            Ok(MultivariableAssessment { inner: *inner }
                .into_pyobject(py)?
                .into_any()
                .unbind())
        }
    }
}

/// The result of a multivariable config (lists of columns, a transfer matrix or state
/// space, `offset_free_lq` / `controller` / `dmc`): per-CV indices, the loop's verdict
/// and the channels ranked, with `report.json` as a dict and the HTML page.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct MultivariableAssessment {
    pub(crate) inner: nomsens_cli::multivariable::MimoAssessment,
}

#[pymethods]
impl MultivariableAssessment {
    /// Ivar (eq. 14) per CV, in CV order; `None` where the CV's set-point never moves.
    #[getter]
    fn ivar(&self) -> Vec<Option<f64>> {
        self.inner.ivar.clone()
    }

    /// The CVs (y columns) and MVs (u columns).
    #[getter]
    fn cvs(&self) -> Vec<String> {
        self.inner.cvs.clone()
    }

    /// The MVs (u columns).
    #[getter]
    fn mvs(&self) -> Vec<String> {
        self.inner.mvs.clone()
    }

    /// The channels ranked by score, largest first, as dicts (cv, mv, score, ...).
    #[getter]
    fn channels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(&self.inner.channels)
            .map_err(|e| value_error(format!("cannot serialise the channels: {e}")))?;
        json_to_python(py, &json)
    }

    /// The loop's verdict: "degrades", "inconclusive", "helps", "negligible" or "not
    /// defined".
    #[getter]
    fn effect(&self) -> String {
        self.inner.loop_diagnosis.effect.clone()
    }

    /// y0 per CV, as a list of arrays.
    #[getter]
    fn y0<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        self.inner
            .signals
            .nominal_outputs
            .iter()
            .map(|c| PyArray1::from_slice(py, c))
            .collect()
    }

    /// The report as `report.json` of `nomsens assess` holds it.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let json = serde_json::to_string(&self.inner)
            .map_err(|e| value_error(format!("cannot serialise the report: {e}")))?;
        Ok(json_to_python(py, &json)?.downcast_into::<PyDict>()?)
    }

    /// Writes the HTML page of `nomsens assess` (`report.html`) to `path`.
    fn to_html(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let inner = &self.inner;
        py.allow_threads(|| {
            let html = nomsens_cli::render_multivariable_html(inner)?;
            std::fs::write(&path, html).map_err(|source| nomsens_cli::Error::Write {
                path: path.clone(),
                source,
            })
        })
        .map_err(cli_error)
    }

    fn __repr__(&self) -> String {
        let ivar: Vec<String> = self
            .inner
            .ivar
            .iter()
            .map(|v| v.map_or_else(|| "None".to_string(), |v| format!("{v:.6}")))
            .collect();
        format!(
            "MultivariableAssessment({} x {}, n_samples={}, ivar=[{}], effect={:?})",
            self.inner.cvs.len(),
            self.inner.mvs.len(),
            self.inner.n_samples,
            ivar.join(", "),
            self.inner.loop_diagnosis.effect
        )
    }
}

/// The loops of a batch manifest (`[[loop]]` tables with `name` and `config`), checked as
/// `nomsens assess-batch` checks them: a list of (name, config path) pairs.
#[pyfunction]
pub fn read_manifest(path: PathBuf) -> PyResult<Vec<(String, String)>> {
    let entries = nomsens_cli::config::read_manifest(&path).map_err(cli_error)?;
    Ok(entries
        .into_iter()
        .map(|e| (e.name, e.config.to_string_lossy().into_owned()))
        .collect())
}

/// The result of an assessment: the indices, the diagnosis and the signals, with the
/// report of `nomsens assess` as a dict (`to_dict`) and as its HTML page (`to_html`).
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct Assessment {
    inner: nomsens_cli::report::Assessment,
    /// How long the Rust assessment of arrays took (NaN for a config), for the benchmark
    /// of the binding's overhead (`crates/py/bench/nominal_output.py`).
    compute_seconds: f64,
}

#[pymethods]
impl Assessment {
    /// Ivar = var(y − r)/var(y0 − r) (eq. 14); `None` when the set-point never moves.
    #[getter]
    fn ivar(&self) -> Option<f64> {
        self.inner.ivar
    }

    /// The matched Ivar (the verdict's index) and its interval, as a dict; `None` when the
    /// record cannot give it.
    #[getter]
    fn matched_ivar<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .matched_ivar
            .as_ref()
            .map(|m| json_to_python(py, &serde_json::to_string(m).unwrap_or_default()))
            .transpose()
    }

    /// The ACF of y − r at lags 0..=acf_lags.
    #[getter]
    fn acf_y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.acf_y)
    }

    /// The ACF of y0 − r at lags 0..=acf_lags; `None` when y0 − r is constant.
    #[getter]
    fn acf_y0<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .acf_y0
            .as_ref()
            .map(|acf| PyArray1::from_slice(py, acf))
    }

    /// The ACFs' ±band, 1.96/√n.
    #[getter]
    fn acf_band(&self) -> f64 {
        self.inner.acf_band
    }

    /// The diagnosis as a dict: `effect`, the thresholds, the oscillation flags and the
    /// sentences.
    #[getter]
    fn diagnosis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_python(
            py,
            &serde_json::to_string(&self.inner.diagnosis).unwrap_or_default(),
        )
    }

    /// `"negligible"`, `"degrades"`, `"helps"` or `"inconclusive"`.
    #[getter]
    fn effect(&self) -> &str {
        &self.inner.diagnosis.effect
    }

    /// Samples assessed.
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.n_samples
    }

    /// The warnings of the assessment.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// The nominal output y0 of the samples assessed.
    #[getter]
    fn nominal_output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.signals.nominal_output)
    }

    /// ŷ = G0·u of the samples assessed.
    #[getter]
    fn model_output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.signals.model_output)
    }

    /// Seconds the Rust assessment of arrays took inside the call, without the binding's
    /// conversions (NaN for `assess_config`); for benchmarks.
    #[getter]
    fn _compute_seconds(&self) -> f64 {
        self.compute_seconds
    }

    /// The report as `report.json` of `nomsens assess` holds it.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let json = serde_json::to_string(&self.inner)
            .map_err(|e| value_error(format!("cannot serialise the report: {e}")))?;
        Ok(json_to_python(py, &json)?.downcast_into::<PyDict>()?)
    }

    /// The report as the JSON text of `report.json`.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.inner)
            .map_err(|e| value_error(format!("cannot serialise the report: {e}")))
    }

    /// Writes the self-contained HTML page of `nomsens assess` (`report.html`) to `path`.
    fn to_html(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let inner = &self.inner;
        py.allow_threads(|| {
            let html = nomsens_cli::render_html(inner)?;
            std::fs::write(&path, html).map_err(|source| nomsens_cli::Error::Write {
                path: path.clone(),
                source,
            })
        })
        .map_err(cli_error)
    }

    fn __repr__(&self) -> String {
        format!(
            "Assessment(n_samples={}, ivar={}, effect={:?})",
            self.inner.n_samples,
            self.inner
                .ivar
                .map_or_else(|| "None".to_string(), |v| format!("{v:.6}")),
            self.inner.diagnosis.effect
        )
    }
}

/// JSON text as Python objects, by the standard library's parser.
fn json_to_python<'py>(py: Python<'py>, json: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (json,))
}
