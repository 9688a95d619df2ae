//! Multivariable signals: y0 per CV and the assessment of a p × m loop from arrays,
//! through the code that `nomsens assess` runs for a multivariable config
//! (`nomsens_cli::multivariable::assess_record`).
//!
//! Signals cross the boundary as 2-D float64 arrays of shape (channels, samples), each
//! channel a contiguous row (the Python layer transposes the (samples, channels) arrays a
//! user holds, copying once), and come back the same way.

use std::path::PathBuf;

use nomsens_assess::{NominalModel, NominalOutputFilter, RecordedLoop};
use nomsens_cli::config::AssessSpec;
use nomsens_cli::multivariable::{MimoLoop, MimoRecord, MimoSource, NominalJson};
use nomsens_cli::report::{TimeRangeJson, TimeStamp};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::assessment::MultivariableAssessment;
use crate::systems::{DiscreteModel, DiscreteModelMatrix, Sensitivity, StateSpace};
use crate::{cli_error, value_error};

/// A new numpy array of channels × samples.
type Channels<'py> = Bound<'py, PyArray2<f64>>;

/// G0 from any of the model classes: a SISO `DiscreteModel`, a `DiscreteModelMatrix` or
/// a `StateSpace`.
pub(crate) fn nominal_model(model: &Bound<'_, PyAny>) -> PyResult<NominalModel> {
    let built = if let Ok(m) = model.downcast::<DiscreteModel>() {
        NominalModel::from_tf(&m.get().tf)
    } else if let Ok(m) = model.downcast::<DiscreteModelMatrix>() {
        NominalModel::from_tfm(&m.get().tfm)
    } else if let Ok(m) = model.downcast::<StateSpace>() {
        NominalModel::from_ss(m.get().ss.clone())
    } else {
        return Err(value_error(format!(
            "model must be a DiscreteModel, DiscreteModelMatrix or StateSpace, not {}",
            model.get_type().name()?
        )));
    };
    built.map_err(value_error)
}

/// The rows of a (channels, samples) array, each a contiguous slice.
fn rows<'a>(array: &'a PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<&'a [f64]>> {
    let (channels, n) = (array.shape()[0], array.shape()[1]);
    let flat = array.as_slice().map_err(|_| {
        value_error(format!(
            "{name} must be a C-contiguous float64 array of channels × samples"
        ))
    })?;
    if channels == 0 {
        return Err(value_error(format!("{name} has no channels")));
    }
    Ok(flat.chunks_exact(n.max(1)).take(channels).collect())
}

/// Channels as a new (channels, samples) numpy array.
fn to_channels<'py>(py: Python<'py>, channels: &[Vec<f64>]) -> PyResult<Channels<'py>> {
    let n = channels.first().map_or(0, Vec::len);
    let flat: Vec<f64> = channels.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([channels.len(), n])
}

/// y0 per CV in one pass from u and y through `NominalOutputFilter` (zero initial state),
/// without the GIL: u is (m, n), y is (p, n), y0 is (p, n).
#[pyfunction]
pub fn nominal_output_channels<'py>(
    py: Python<'py>,
    u: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    model: &Bound<'py, PyAny>,
    sensitivity: &Sensitivity,
) -> PyResult<Channels<'py>> {
    let model = nominal_model(model)?;
    let (u, y) = (rows(&u, "u")?, rows(&y, "y")?);
    let filter = &sensitivity.filter;
    let y0 = py
        .allow_threads(|| NominalOutputFilter::new(filter, &model)?.nominal_output_channels(&u, &y))
        .map_err(value_error)?;
    to_channels(py, &y0)
}

/// (y0, ŷ) per CV as `nomsens assess` computes them for a multivariable loop: ŷ = G0·u
/// from zero state, then y0 = y − S0·(y − ŷ) (r is checked as the record's set-points).
#[pyfunction]
pub fn nominal_output_channels_with_model_output<'py>(
    py: Python<'py>,
    r: PyReadonlyArray2<'py, f64>,
    u: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    model: &Bound<'py, PyAny>,
    sensitivity: &Sensitivity,
) -> PyResult<(Channels<'py>, Channels<'py>)> {
    let model = nominal_model(model)?;
    let (r, u, y) = (rows(&r, "r")?, rows(&u, "u")?, rows(&y, "y")?);
    let filter = &sensitivity.filter;
    let (y0, yhat) = py
        .allow_threads(|| -> nomsens_assess::Result<_> {
            let record = RecordedLoop::multivariable(&r, &u, &y, &model)?;
            let y0 = record.nominal_outputs(filter)?;
            let yhat: Vec<Vec<f64>> = record.model_outputs().iter().map(|c| c.to_vec()).collect();
            Ok((y0, yhat))
        })
        .map_err(value_error)?;
    Ok((to_channels(py, &y0)?, to_channels(py, &yhat)?))
}

/// The names of a multivariable loop's signals, as the report and `y0.csv` use them (a
/// dict with the keys cvs, mvs and set_points).
#[derive(Debug, Clone, FromPyObject)]
#[pyo3(from_item_all)]
pub struct Names {
    cvs: Vec<String>,
    mvs: Vec<String>,
    set_points: Vec<String>,
}

/// Assesses a multivariable loop from its arrays (absolute units): per-CV Ivar, ACFs and
/// diagnosis, the matched Ivar, the channels ranked, saturation against the controller's
/// (or the given) MV limits and the innovations' whiteness, as `nomsens assess` does for
/// one segment of a multivariable config.
#[pyfunction]
#[pyo3(signature = (
    r, u, y, model, sensitivity, names, *, acf_lags = 30, ivar_lower = 0.95,
    ivar_upper = 1.05, u_offset = None, y_offset = None, u_min = None, u_max = None,
    model_error_length = None, bootstrap_replicates = None, confidence = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub fn assess_channels(
    py: Python<'_>,
    r: PyReadonlyArray2<'_, f64>,
    u: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray2<'_, f64>,
    model: &Bound<'_, PyAny>,
    sensitivity: &Sensitivity,
    names: Names,
    acf_lags: usize,
    ivar_lower: f64,
    ivar_upper: f64,
    u_offset: Option<Vec<f64>>,
    y_offset: Option<Vec<f64>>,
    u_min: Option<Vec<f64>>,
    u_max: Option<Vec<f64>>,
    model_error_length: Option<usize>,
    bootstrap_replicates: Option<usize>,
    confidence: Option<f64>,
    seed: Option<u64>,
) -> PyResult<MultivariableAssessment> {
    let g0 = nominal_model(model)?;
    let (p, m) = (g0.n_outputs(), g0.n_inputs());
    if sensitivity.n_outputs() != p {
        let q = sensitivity.n_outputs();
        return Err(value_error(format!(
            "S0 is {q} × {q} but the model G0 has {p} CVs: S0 must be {p} × {p}"
        )));
    }
    let vector = |values: Option<Vec<f64>>, name: &str, len: usize| -> PyResult<Vec<f64>> {
        let values = values.unwrap_or_else(|| vec![0.0; len]);
        if values.len() != len {
            return Err(value_error(format!(
                "{name} has {} values; the model needs one per {} ({len})",
                values.len(),
                if name.starts_with('y') { "CV" } else { "MV" }
            )));
        }
        Ok(values)
    };
    // The controller's operating point unless one is given.
    let (u_offset, y_offset) = match (&sensitivity.offsets, u_offset, y_offset) {
        (Some((u0, y0)), None, None) => (u0.clone(), y0.clone()),
        (_, u_offset, y_offset) => (
            vector(u_offset, "u_offset", m)?,
            vector(y_offset, "y_offset", p)?,
        ),
    };
    let limits = match (u_min, u_max) {
        (None, None) => sensitivity.limits.clone(),
        (Some(lo), Some(hi)) => {
            Some((vector(Some(lo), "u_min", m)?, vector(Some(hi), "u_max", m)?))
        }
        _ => return Err(value_error("give both u_min and u_max, or neither")),
    };
    let defaults = nomsens_assess::EvidenceSettings::default();
    let settings = AssessSpec {
        acf_lags,
        base: None,
        ivar_lower,
        ivar_upper,
        model_error_length,
        bootstrap_replicates: bootstrap_replicates.unwrap_or(defaults.replicates),
        confidence: confidence.unwrap_or(defaults.confidence),
        seed: seed.unwrap_or(nomsens_assess::DEFAULT_SEED),
    };
    let own = |array: &PyReadonlyArray2<'_, f64>, name: &str| -> PyResult<Vec<Vec<f64>>> {
        Ok(rows(array, name)?
            .into_iter()
            .map(<[f64]>::to_vec)
            .collect())
    };
    let (set_points, inputs, outputs) = (own(&r, "r")?, own(&u, "u")?, own(&y, "y")?);
    let n = set_points[0].len();
    let sample_time = g0.sample_time();
    let record = MimoRecord {
        time: (0..n).map(|k| k as f64 * sample_time).collect(),
        set_points,
        inputs,
        outputs,
        segment_lengths: vec![n],
        raw: None,
        time_range: TimeRangeJson {
            first: TimeStamp::Number(0.0),
            last: TimeStamp::Number(n.saturating_sub(1) as f64 * sample_time),
            from_column: false,
        },
        warnings: Vec::new(),
    };
    let nominal = NominalJson {
        source: sensitivity.source.clone(),
        spectral_radius: sensitivity
            .nominal
            .map_or(sensitivity.filter.spectral_radius(), |f| f.spectral_radius),
        s0_order: sensitivity.order,
        t_r_order: sensitivity.nominal.map(|f| f.t_r_order),
        full_order: sensitivity.nominal.map(|f| f.full_order),
    };
    let source = MimoSource {
        config: PathBuf::from("<nomsens.assess>"),
        data: PathBuf::from("<arrays>"),
        sample_time,
        time_unit: "s".to_string(),
        cvs: names.cvs,
        mvs: names.mvs,
        set_points: names.set_points,
    };
    let filter = &sensitivity.filter;
    let innovation_filter = sensitivity.innovation_filter.as_ref();
    let inner = py
        .allow_threads(|| {
            let system = MimoLoop {
                model: &g0,
                sensitivity: filter,
                u_offset: &u_offset,
                y_offset: &y_offset,
                innovation_filter,
                limits: limits
                    .as_ref()
                    .map(|(lo, hi)| (lo.as_slice(), hi.as_slice())),
                nominal: &nominal,
            };
            nomsens_cli::multivariable::assess_record(record, &system, &settings, &source)
        })
        .map_err(cli_error)?;
    Ok(MultivariableAssessment { inner })
}
