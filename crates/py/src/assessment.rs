//! The nominal output and the assessment: of arrays (through `nomsens-pipeline`, a SISO
//! loop as the 1 × 1 case), and of a config file (through `nomsens-files`, the code of
//! `nomsens assess`). Both give the same typed report, seen through [`Assessment`] (a
//! 1 × 1 loop's scalars) or [`MultivariableAssessment`] (per CV).

use std::path::PathBuf;

use nomsens_assess::{NominalModel, NominalOutputFilter, RecordedLoop};
use nomsens_pipeline::{
    Limits, Model, Names, Provenance, Record, Report, Settings, SettingsSpec, System, TimeRange,
    TimeStamp, TimeUnit,
};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::systems::{DiscreteModel, Sensitivity};
use crate::{files_error, value_error};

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
        let (tf, filter) = (&model.tf, sensitivity.filter());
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
    let (tf, filter) = (&model.tf, sensitivity.filter());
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

/// An assessment of arrays in absolute units, one vector per channel and one segment:
/// the record, the loop (G0, S0, the operating point and limits given or the
/// controller's) and the settings, through `nomsens_pipeline::assess`.
pub(crate) struct Arrays {
    pub(crate) names: Names,
    pub(crate) set_points: Vec<Vec<f64>>,
    pub(crate) inputs: Vec<Vec<f64>>,
    pub(crate) outputs: Vec<Vec<f64>>,
    pub(crate) offsets: (Option<Vec<f64>>, Option<Vec<f64>>),
    pub(crate) limits: Option<Limits>,
    pub(crate) settings: SettingsSpec,
    /// Per CV, its zone when it is zone-controlled (none for the SISO call).
    pub(crate) zones: Vec<Option<nomsens_pipeline::Zone>>,
}

impl Arrays {
    /// Runs the pipeline; the error is its message.
    pub(crate) fn assess(self, model: Model, sensitivity: &Sensitivity) -> Result<Report, String> {
        let settings = Settings::new(self.settings).map_err(|e| e.to_string())?;
        // The controller's operating point and limits unless given.
        let controller = sensitivity.offsets.clone();
        let (u_offset, y_offset) = match (self.offsets, controller) {
            ((None, None), Some((u, y))) => (Some(u), Some(y)),
            (given, _) => given,
        };
        let limits = self.limits.or_else(|| sensitivity.limits.clone());
        let ts = model.sample_time();
        let system = System::from_parts(
            model,
            sensitivity.nominal.clone(),
            u_offset,
            y_offset,
            limits,
        )
        .map_err(|e| e.to_string())?;
        let n = self.outputs.first().map_or(0, Vec::len);
        let record = Record::new(
            self.names,
            (0..n).map(|k| k as f64 * ts).collect(),
            self.set_points,
            self.inputs,
            self.outputs,
            vec![n],
        )
        .and_then(|record| match self.zones.iter().any(Option::is_some) {
            true => record.with_zones(self.zones),
            false => Ok(record),
        })
        .map_err(|e| e.to_string())?;
        let provenance = Provenance {
            config: "<nomsens.assess>".to_string(),
            data: "<arrays>".to_string(),
            time_unit: TimeUnit::Seconds,
            time_range: TimeRange {
                first: TimeStamp::Number(0.0),
                last: TimeStamp::Number(n.saturating_sub(1) as f64 * ts),
                from_column: false,
            },
            warnings: Vec::new(),
        };
        nomsens_pipeline::assess(record, &system, &settings, provenance).map_err(|e| e.to_string())
    }
}

/// The `[assess]` settings from keyword arguments, the defaults where not given.
#[allow(clippy::too_many_arguments)]
pub(crate) fn settings(
    acf_lags: usize,
    ivar_lower: f64,
    ivar_upper: f64,
    model_error_length: Option<usize>,
    bootstrap_replicates: Option<usize>,
    confidence: Option<f64>,
    seed: Option<u64>,
) -> SettingsSpec {
    let defaults = SettingsSpec::default();
    SettingsSpec {
        acf_lags,
        ivar_lower,
        ivar_upper,
        model_error_length,
        bootstrap_replicates: bootstrap_replicates.unwrap_or(defaults.bootstrap_replicates),
        confidence: confidence.unwrap_or(defaults.confidence),
        seed: seed.unwrap_or(defaults.seed),
    }
}

/// Assesses a SISO loop from its arrays r, u, y, the model G0 and S0: the 1 × 1 case of
/// the pipeline `nomsens assess` runs, on one segment.
#[pyfunction]
#[pyo3(signature = (
    r, u, y, model, sensitivity, *, acf_lags = 30, ivar_lower = 0.95, ivar_upper = 1.05,
    u_offset = None, y_offset = None, u_min = None, u_max = None, model_error_length = None,
    bootstrap_replicates = None, confidence = None, seed = None, zone_low = None,
    zone_high = None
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
    u_min: Option<f64>,
    u_max: Option<f64>,
    model_error_length: Option<usize>,
    bootstrap_replicates: Option<usize>,
    confidence: Option<f64>,
    seed: Option<u64>,
    zone_low: Option<PyReadonlyArray1<'_, f64>>,
    zone_high: Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Assessment> {
    let zones = match (&zone_low, &zone_high) {
        (None, None) => Vec::new(),
        (Some(low), Some(high)) => crate::multivariable::zones_of(
            &[slice(low, "zone_low")?],
            &[slice(high, "zone_high")?],
        )?,
        _ => return Err(value_error("give both zone_low and zone_high, or neither")),
    };
    if sensitivity.n_outputs() != 1 {
        let p = sensitivity.n_outputs();
        return Err(value_error(format!(
            "S0 is {p} × {p} but the model is SISO: pass 2-D signals and G0 of {p} CVs"
        )));
    }
    let limits = match (u_min, u_max) {
        (None, None) => None,
        (lo, hi) => Some(Limits {
            u_min: vec![lo.unwrap_or(f64::NEG_INFINITY)],
            u_max: vec![hi.unwrap_or(f64::INFINITY)],
        }),
    };
    let arrays = Arrays {
        names: Names::numbered(1, 1),
        set_points: vec![slice(&r, "r")?.to_vec()],
        inputs: vec![slice(&u, "u")?.to_vec()],
        outputs: vec![slice(&y, "y")?.to_vec()],
        offsets: (u_offset.map(|v| vec![v]), y_offset.map(|v| vec![v])),
        limits,
        zones,
        settings: settings(
            acf_lags,
            ivar_lower,
            ivar_upper,
            model_error_length,
            bootstrap_replicates,
            confidence,
            seed,
        ),
    };
    let g0 =
        Model::from_tfm(nomsens_lti::DiscreteTfm::from(model.tf.clone())).map_err(value_error)?;
    let (inner, compute_seconds) = py
        .allow_threads(|| {
            let start = std::time::Instant::now();
            let report = arrays.assess(g0, sensitivity)?;
            Ok::<_, String>((report, start.elapsed().as_secs_f64()))
        })
        .map_err(value_error)?;
    Ok(Assessment {
        inner,
        compute_seconds,
    })
}

/// Runs the config at `path` through `nomsens-files`, the code of `nomsens assess`; with
/// `out`, writes its four reports there as the command does. A 1 × 1 loop gives an
/// [`Assessment`], a larger one a [`MultivariableAssessment`].
#[pyfunction]
#[pyo3(signature = (path, out = None))]
pub fn assess_config(py: Python<'_>, path: PathBuf, out: Option<PathBuf>) -> PyResult<Py<PyAny>> {
    let report = py
        .allow_threads(|| match &out {
            None => nomsens_files::assess::assess_config(&path),
            Some(out) => nomsens_files::assess::assess_and_write(&path, out).map(|w| w.report),
        })
        .map_err(files_error)?;
    if report.cvs.len() == 1 && report.mvs.len() == 1 {
        Ok(Assessment {
            inner: report,
            compute_seconds: f64::NAN,
        }
        .into_pyobject(py)?
        .into_any()
        .unbind())
    } else {
        Ok(MultivariableAssessment { inner: report }
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }
}

/// The loops of a batch manifest (`[[loop]]` tables with `name` and `config`), checked as
/// `nomsens assess-batch` checks them: a list of (name, config path) pairs.
#[pyfunction]
pub fn read_manifest(path: PathBuf) -> PyResult<Vec<(String, String)>> {
    let entries = nomsens_files::load::read_manifest(&path).map_err(files_error)?;
    Ok(entries
        .into_iter()
        .map(|e| (e.name, e.config.to_string_lossy().into_owned()))
        .collect())
}

/// JSON text as Python objects, by the standard library's parser.
pub(crate) fn json_to_python<'py>(py: Python<'py>, json: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (json,))
}

/// A serialisable value as Python objects.
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(value)
        .map_err(|e| value_error(format!("cannot serialise the report: {e}")))?;
    json_to_python(py, &json)
}

/// The report as `report.json` of `nomsens assess` holds it, as a dict.
fn report_dict<'py>(py: Python<'py>, report: &Report) -> PyResult<Bound<'py, PyDict>> {
    Ok(to_python(py, report)?.downcast_into::<PyDict>()?)
}

/// Writes the page of `nomsens assess` (`report.html`) of `report` to `path`.
fn write_html(py: Python<'_>, report: &Report, path: PathBuf) -> PyResult<()> {
    py.allow_threads(|| {
        let html = nomsens_report::html(report).map_err(nomsens_files::Error::from)?;
        std::fs::write(&path, html).map_err(|source| nomsens_files::Error::Write {
            path: path.clone(),
            source,
        })
    })
    .map_err(files_error)
}

/// The result of a 1 × 1 assessment: the indices, the verdict and the signals, with the
/// report of `nomsens assess` as a dict (`to_dict`), as JSON (`to_json`) and as its HTML
/// page (`to_html`).
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct Assessment {
    inner: Report,
    /// How long the Rust assessment of arrays took (NaN for a config), for the benchmark
    /// of the binding's overhead (`crates/py/bench/nominal_output.py`).
    compute_seconds: f64,
}

impl Assessment {
    fn cv(&self) -> &nomsens_pipeline::CvReport {
        &self.inner.cvs[0]
    }
}

/// `#[pymethods]` of a class that holds a report in `inner`: the methods in the braces, and
/// the four every such class shares (the warnings, the report as a dict and as JSON, the
/// HTML page).
macro_rules! with_report {
    ($class:ident { $($methods:tt)* }) => {
        #[pymethods]
        impl $class {
            $($methods)*

            /// The warnings of the assessment.
            #[getter]
            fn warnings(&self) -> Vec<String> {
                self.inner.warnings.clone()
            }

            /// What to change in the model, as `report.json`'s `proposal` holds it (a dict
            /// with `confidence`, `replicates` and `channels`: per channel `cv`, `mv`,
            /// `changed`, `gain_ratio`, `dead_time_samples`, `time_constant_ratio` and
            /// their intervals); `None` when the model error could not be estimated.
            #[getter]
            fn proposal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                to_python(py, &self.inner.proposal)
            }

            /// The report as `report.json` of `nomsens assess` holds it.
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                report_dict(py, &self.inner)
            }

            /// The report as the JSON text of `report.json`.
            fn to_json(&self) -> String {
                nomsens_report::json(&self.inner)
            }

            /// Writes the self-contained HTML page of `nomsens assess` (`report.html`) to
            /// `path`.
            fn to_html(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
                write_html(py, &self.inner, path)
            }
        }
    };
}

with_report! {
Assessment {
    /// Ivar = var(y − r)/var(y0 − r) (eq. 14); `None` when the set-point never moves.
    #[getter]
    fn ivar(&self) -> Option<f64> {
        self.cv().ivar
    }

    /// The matched Ivar (the verdict's index) and its interval, as a dict; `None` when the
    /// record cannot give it.
    #[getter]
    fn matched_ivar<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.cv()
            .matched_ivar
            .as_ref()
            .map(|m| to_python(py, m))
            .transpose()
    }

    /// The ACF of y − r at lags 0..=acf_lags; `None` when y − r is constant.
    #[getter]
    fn acf_y<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.cv()
            .acf_y
            .as_ref()
            .map(|acf| PyArray1::from_slice(py, acf))
    }

    /// The ACF of y0 − r at lags 0..=acf_lags; `None` when y0 − r is constant.
    #[getter]
    fn acf_y0<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.cv()
            .acf_y0
            .as_ref()
            .map(|acf| PyArray1::from_slice(py, acf))
    }

    /// The ACFs' ±band, 1.96/√n.
    #[getter]
    fn acf_band(&self) -> f64 {
        self.cv().acf_band
    }

    /// The CV's findings as a dict (the report's `cvs[0]`): effect, indices, innovations,
    /// advice, sentences.
    #[getter]
    fn diagnosis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.cv())
    }

    /// `"negligible"`, `"degrades"`, `"helps"`, `"inconclusive"` or `"not_defined"`.
    #[getter]
    fn effect(&self) -> &'static str {
        self.inner.verdict.effect.as_str()
    }

    /// Samples assessed.
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.n_samples
    }


    /// The nominal output y0 of the samples assessed.
    #[getter]
    fn nominal_output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.signals.nominal_outputs[0])
    }

    /// ŷ = G0·u of the samples assessed.
    #[getter]
    fn model_output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.signals.model_outputs[0])
    }

    /// Seconds the Rust assessment of arrays took inside the call, without the binding's
    /// conversions (NaN for `assess_config`); for benchmarks.
    #[getter]
    fn _compute_seconds(&self) -> f64 {
        self.compute_seconds
    }



    fn __repr__(&self) -> String {
        format!(
            "Assessment(n_samples={}, ivar={}, effect={:?})",
            self.inner.n_samples,
            self.cv()
                .ivar
                .map_or_else(|| "None".to_string(), |v| format!("{v:.6}")),
            self.inner.verdict.effect.as_str()
        )
    }
}
}

/// The result of a p × m assessment: per-CV indices, the loop's verdict and the channels
/// ranked, with `report.json` as a dict and the HTML page.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct MultivariableAssessment {
    pub(crate) inner: Report,
}

with_report! {
MultivariableAssessment {
    /// Ivar (eq. 14) per CV, in CV order; `None` where the CV's set-point never moves.
    #[getter]
    fn ivar(&self) -> Vec<Option<f64>> {
        self.inner.cvs.iter().map(|c| c.ivar).collect()
    }

    /// The CVs (y columns).
    #[getter]
    fn cvs(&self) -> Vec<String> {
        self.inner.cvs.iter().map(|c| c.name.clone()).collect()
    }

    /// The MVs (u columns).
    #[getter]
    fn mvs(&self) -> Vec<String> {
        self.inner.mvs.iter().map(|m| m.name.clone()).collect()
    }

    /// The channels ranked by score, largest first, as dicts (cv, mv, score, ...).
    #[getter]
    fn channels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.channels)
    }

    /// The loop's verdict: `"degrades"`, `"inconclusive"`, `"helps"`, `"negligible"` or
    /// `"not_defined"`.
    #[getter]
    fn effect(&self) -> &'static str {
        self.inner.verdict.effect.as_str()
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




    fn __repr__(&self) -> String {
        let ivar: Vec<String> = self
            .inner
            .cvs
            .iter()
            .map(|c| {
                c.ivar
                    .map_or_else(|| "None".to_string(), |v| format!("{v:.6}"))
            })
            .collect();
        format!(
            "MultivariableAssessment({} x {}, n_samples={}, ivar=[{}], effect={:?})",
            self.inner.cvs.len(),
            self.inner.mvs.len(),
            self.inner.n_samples,
            ivar.join(", "),
            self.inner.verdict.effect.as_str()
        )
    }
}
}
