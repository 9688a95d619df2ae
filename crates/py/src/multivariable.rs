//! Multivariable signals: y0 per CV and the assessment of a p × m loop from arrays,
//! through the pipeline `nomsens assess` runs (`nomsens_pipeline::assess`).
//!
//! Signals cross the boundary as 2-D float64 arrays of shape (channels, samples), each
//! channel a contiguous row (the Python layer transposes the (samples, channels) arrays a
//! user holds, copying once), and come back the same way.

use nomsens_assess::{NominalModel, NominalOutputFilter, RecordedLoop};
use nomsens_pipeline::{Limits, Model, Names, Zone};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::assessment::{Arrays, MultivariableAssessment, settings};
use crate::systems::{DiscreteModel, DiscreteModelMatrix, Sensitivity, StateSpace};
use crate::value_error;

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

/// G0 from any of the model classes, as the pipeline checks it.
fn pipeline_model(model: &Bound<'_, PyAny>) -> PyResult<Model> {
    let built = if let Ok(m) = model.downcast::<DiscreteModel>() {
        Model::from_tfm(nomsens_lti::DiscreteTfm::from(m.get().tf.clone()))
    } else if let Ok(m) = model.downcast::<DiscreteModelMatrix>() {
        Model::from_tfm(m.get().tfm.clone())
    } else if let Ok(m) = model.downcast::<StateSpace>() {
        Model::from_ss(m.get().ss.clone())
    } else {
        return Err(value_error(format!(
            "model must be a DiscreteModel, DiscreteModelMatrix or StateSpace, not {}",
            model.get_type().name()?
        )));
    };
    built.map_err(value_error)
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
    let filter = sensitivity.filter();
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
    let filter = sensitivity.filter();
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
pub struct ChannelNames {
    cvs: Vec<String>,
    mvs: Vec<String>,
    set_points: Vec<String>,
}

/// Assesses a multivariable loop from its arrays (absolute units): per-CV Ivar, ACFs and
/// verdict, the matched Ivar, the channels ranked, saturation against the controller's
/// (or the given) MV limits and the innovations' whiteness, as `nomsens assess` does for
/// one segment of a multivariable config.
#[pyfunction]
#[pyo3(signature = (
    r, u, y, model, sensitivity, names, *, acf_lags = 30, ivar_lower = 0.95,
    ivar_upper = 1.05, u_offset = None, y_offset = None, u_min = None, u_max = None,
    model_error_length = None, bootstrap_replicates = None, confidence = None, seed = None,
    zone_low = None, zone_high = None
))]
#[allow(clippy::too_many_arguments)]
pub fn assess_channels(
    py: Python<'_>,
    r: PyReadonlyArray2<'_, f64>,
    u: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray2<'_, f64>,
    model: &Bound<'_, PyAny>,
    sensitivity: &Sensitivity,
    names: ChannelNames,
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
    zone_low: Option<PyReadonlyArray2<'_, f64>>,
    zone_high: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<MultivariableAssessment> {
    let g0 = pipeline_model(model)?;
    let zones = match (&zone_low, &zone_high) {
        (None, None) => Vec::new(),
        (Some(low), Some(high)) => zones_of(&rows(low, "zone_low")?, &rows(high, "zone_high")?)?,
        _ => return Err(value_error("give both zone_low and zone_high, or neither")),
    };
    let limits = match (u_min, u_max) {
        (None, None) => None,
        (Some(u_min), Some(u_max)) => Some(Limits { u_min, u_max }),
        _ => return Err(value_error("give both u_min and u_max, or neither")),
    };
    let own = |array: &PyReadonlyArray2<'_, f64>, name: &str| -> PyResult<Vec<Vec<f64>>> {
        Ok(rows(array, name)?
            .into_iter()
            .map(<[f64]>::to_vec)
            .collect())
    };
    let arrays = Arrays {
        names: Names {
            cvs: names.cvs,
            mvs: names.mvs,
            set_points: names.set_points,
        },
        set_points: own(&r, "r")?,
        inputs: own(&u, "u")?,
        outputs: own(&y, "y")?,
        offsets: (u_offset, y_offset),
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
    let inner = py
        .allow_threads(|| arrays.assess(g0, sensitivity))
        .map_err(value_error)?;
    Ok(MultivariableAssessment { inner })
}

/// Per CV its zone from the limits' channels (low and high of every CV, ±∞ for an open
/// side): a CV whose low and high are NaN at every sample has none. A limit constant over
/// the record is named by its value, one that moves `zone_low[i]` or `zone_high[i]`.
pub(crate) fn zones_of(low: &[&[f64]], high: &[&[f64]]) -> PyResult<Vec<Option<Zone>>> {
    if low.len() != high.len() {
        return Err(value_error(format!(
            "zone_low has {} channels and zone_high {}; give one per CV",
            low.len(),
            high.len()
        )));
    }
    let name = |values: &[f64], key: &str, i: usize| match values.first() {
        Some(&first) if values.iter().all(|&v| v == first) => first.to_string(),
        _ => format!("{key}[{i}]"),
    };
    Ok(low
        .iter()
        .zip(high)
        .enumerate()
        .map(|(i, (low, high))| {
            let none = low.iter().chain(high.iter()).all(|v| v.is_nan());
            (!none).then(|| Zone {
                low_name: name(low, "zone_low", i),
                high_name: name(high, "zone_high", i),
                low: low.to_vec(),
                high: high.to_vec(),
            })
        })
        .collect())
}
