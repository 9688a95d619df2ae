//! The systems a user hands to an assessment: the controller's model G0, state-space
//! systems, and the nominal output sensitivity S0.

use nalgebra::DMatrix;
use nomsens_assess::NominalSensitivity;
use nomsens_lti::{
    ContinuousElement, ContinuousTfm, Discrete, DiscreteSs, DiscreteTf, DiscreteTfm,
};
use nomsens_pipeline::{Limits, Nominal};
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;

use crate::{files_error, value_error};

/// A discrete SISO transfer function z^(−delay)·num(z⁻¹)/den(z⁻¹) (ascending powers of
/// z⁻¹, monic denominator), used as the controller's model G0.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct DiscreteModel {
    pub(crate) tf: DiscreteTf,
}

#[pymethods]
impl DiscreteModel {
    /// A discrete model from its coefficients, as `[model] domain = "discrete"` takes them.
    #[new]
    #[pyo3(signature = (num, den, sample_time, delay = 0))]
    fn new(num: Vec<f64>, den: Vec<f64>, sample_time: f64, delay: usize) -> PyResult<Self> {
        let tf = DiscreteTf::new(num, den, sample_time)
            .map_err(value_error)?
            .with_delay(delay);
        Ok(Self { tf })
    }

    /// Numerator, ascending powers of z⁻¹ (the delay not included).
    #[getter]
    fn num<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.tf.num())
    }

    /// Monic denominator, ascending powers of z⁻¹.
    #[getter]
    fn den<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.tf.den())
    }

    /// Input delay in samples.
    #[getter]
    fn delay(&self) -> usize {
        self.tf.delay()
    }

    /// Sample time in seconds.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.tf.sample_time()
    }

    /// Steady-state gain; `None` for an integrator.
    #[getter]
    fn dc_gain(&self) -> Option<f64> {
        let gain = self.tf.dc_gain();
        gain.is_finite().then_some(gain)
    }

    /// Whether every pole lies strictly inside the unit circle.
    #[getter]
    fn stable(&self) -> PyResult<bool> {
        self.tf.is_stable().map_err(value_error)
    }

    /// The model's response to a unit step at k = 0 over `n_samples` samples.
    fn step<'py>(&self, py: Python<'py>, n_samples: usize) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.tf.step(n_samples))
    }

    /// A state-space realisation (the delay as states).
    fn to_state_space(&self) -> PyResult<StateSpace> {
        Ok(StateSpace {
            ss: self.tf.to_ss().map_err(value_error)?,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "DiscreteModel(num={:?}, den={:?}, sample_time={}, delay={})",
            self.tf.num(),
            self.tf.den(),
            self.tf.sample_time(),
            self.tf.delay()
        )
    }
}

/// The ZOH discretisation of num(s)/den(s)·e^(−dead_time·s) at `ts` seconds, as
/// `nomsens discretize` computes it (the same checks and messages).
#[pyfunction]
#[pyo3(signature = (num, den, dead_time = 0.0, *, ts))]
pub fn discretize(
    num: Vec<f64>,
    den: Vec<f64>,
    dead_time: f64,
    ts: f64,
) -> PyResult<DiscreteModel> {
    let discretized =
        nomsens_pipeline::discretize(&num, &den, dead_time, ts).map_err(|source| {
            files_error(nomsens_files::Error::Pipeline {
                path: "nomsens discretize".into(),
                source,
            })
        })?;
    let json = discretized.tf;
    let tf = DiscreteTf::new(json.num, json.den, json.sample_time)
        .map_err(value_error)?
        .with_delay(json.delay);
    Ok(DiscreteModel { tf })
}

/// A discrete state-space system x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k).
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct StateSpace {
    pub(crate) ss: DiscreteSs,
}

impl StateSpace {
    pub(crate) fn from_ss(ss: DiscreteSs) -> Self {
        Self { ss }
    }
}

/// A numpy matrix as a nalgebra one (the Python layer passes 2-D float64 arrays).
pub(crate) fn matrix(array: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let view = array.as_array();
    let shape = array.shape();
    DMatrix::from_fn(shape[0], shape[1], |i, j| view[[i, j]])
}

/// A nalgebra matrix as a new numpy one.
pub(crate) fn to_numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    PyArray2::from_owned_array(py, Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]))
}

#[pymethods]
impl StateSpace {
    /// The system from its matrices and sample time (seconds); shapes and finiteness are
    /// checked.
    #[new]
    fn new(
        a: PyReadonlyArray2<'_, f64>,
        b: PyReadonlyArray2<'_, f64>,
        c: PyReadonlyArray2<'_, f64>,
        d: PyReadonlyArray2<'_, f64>,
        sample_time: f64,
    ) -> PyResult<Self> {
        let domain = Discrete::new(sample_time).map_err(value_error)?;
        let ss = DiscreteSs::new(matrix(&a), matrix(&b), matrix(&c), matrix(&d), domain)
            .map_err(value_error)?;
        Ok(Self { ss })
    }

    /// A (n × n).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.ss.a())
    }

    /// B (n × m).
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.ss.b())
    }

    /// C (p × n).
    #[getter]
    fn c<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.ss.c())
    }

    /// D (p × m).
    #[getter]
    fn d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, self.ss.d())
    }

    /// Sample time in seconds.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.ss.domain().sample_time()
    }

    /// The number of states n.
    #[getter]
    fn n_states(&self) -> usize {
        self.ss.n_states()
    }

    /// The number of inputs m.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.ss.n_inputs()
    }

    /// The number of outputs p.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.ss.n_outputs()
    }

    /// The largest pole magnitude.
    #[getter]
    fn spectral_radius(&self) -> PyResult<f64> {
        self.ss.spectral_radius().map_err(value_error)
    }

    fn __repr__(&self) -> String {
        format!(
            "StateSpace(n_states={}, n_inputs={}, n_outputs={}, sample_time={})",
            self.ss.n_states(),
            self.ss.n_inputs(),
            self.ss.n_outputs(),
            self.ss.domain().sample_time()
        )
    }
}

/// S0, the nominal output sensitivity of a loop (p × p; 1 × 1 for a SISO loop), ready
/// for filtering, with what the assessment needs to know of the loop it comes from (the
/// controller to replay, its estimator, its limits and operating point).
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct Sensitivity {
    pub(crate) nominal: Nominal,
    /// The controller's MV limits (absolute), when it has finite ones.
    pub(crate) limits: Option<Limits>,
    /// The controller's operating point (u_offset, y_offset), when it states one.
    pub(crate) offsets: Option<(Vec<f64>, Vec<f64>)>,
}

impl Sensitivity {
    /// S0 of a nominal loop, with the controller's limits and operating point.
    pub(crate) fn of(
        nominal: Nominal,
        limits: Option<Limits>,
        offsets: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Self {
        Self {
            nominal,
            limits,
            offsets,
        }
    }

    /// S0 as `nomsens-assess` filters it.
    pub(crate) fn filter(&self) -> &NominalSensitivity {
        self.nominal.sensitivity()
    }

    /// The transfer function of a SISO S0; a MIMO S0 has none.
    pub(crate) fn siso_tf(&self) -> PyResult<&DiscreteTf> {
        self.nominal.transfer_function().ok_or_else(|| {
            let p = self.n_outputs();
            value_error(format!(
                "S0 is {p} × {p}: a multivariable S0 has no single transfer function; pass \
                 2-D signals (one column per CV) to assess and nominal_output"
            ))
        })
    }

    /// The number of CVs p (S0 is p × p).
    pub(crate) fn n_outputs(&self) -> usize {
        self.nominal.n_outputs()
    }
}

#[pymethods]
impl Sensitivity {
    /// S0 from coefficients in z⁻¹ at `sample_time`, as `[nominal.given]` takes them:
    /// `kind = "s0"` for S0 itself, `"t0"` for T0 (then S0 = 1 − T0).
    #[new]
    #[pyo3(signature = (num, den, sample_time, delay = 0, kind = "s0"))]
    fn new(
        num: Vec<f64>,
        den: Vec<f64>,
        sample_time: f64,
        delay: usize,
        kind: &str,
    ) -> PyResult<Self> {
        let given = DiscreteTf::new(num, den, sample_time)
            .map_err(value_error)?
            .with_delay(delay);
        let (tf, name) = match kind {
            "s0" => (given, "S0"),
            "t0" => (given.one_minus().map_err(value_error)?, "T0"),
            other => {
                return Err(value_error(format!(
                    "kind must be \"s0\" or \"t0\", not {other:?}"
                )));
            }
        };
        let filter = NominalSensitivity::from_tf(&tf).map_err(value_error)?;
        Ok(Self::of(
            Nominal::from_sensitivity(
                filter,
                Some(&tf),
                "given",
                format!("given: {name} coefficients"),
            ),
            None,
            None,
        ))
    }

    /// S0 given as a discrete state-space system (p × p: the output sensitivity of a
    /// multivariable loop, or 1 × 1), for `nominal_output` and `assess` of 2-D signals.
    #[staticmethod]
    fn from_state_space(system: &StateSpace) -> PyResult<Self> {
        let ss = &system.ss;
        if ss.n_inputs() != ss.n_outputs() {
            return Err(value_error(format!(
                "S0 must be square (p × p, from the output disturbance to the output), not \
                 {} × {}",
                ss.n_outputs(),
                ss.n_inputs()
            )));
        }
        let filter = NominalSensitivity::from_ss(ss.clone()).map_err(value_error)?;
        let tf = (ss.n_inputs() == 1).then(|| ss.to_tf().ok()).flatten();
        Ok(Self::of(
            Nominal::from_sensitivity(
                filter,
                tf.as_ref(),
                "given",
                "given: S0 state space".to_string(),
            ),
            None,
            None,
        ))
    }

    /// (p, p): S0 maps an output disturbance of the p CVs to the p CVs.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        let p = self.n_outputs();
        (p, p)
    }

    /// Numerator of a SISO S0, ascending powers of z⁻¹ (ValueError for MIMO).
    #[getter]
    fn num<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, self.siso_tf()?.num()))
    }

    /// Monic denominator of a SISO S0, ascending powers of z⁻¹ (ValueError for MIMO).
    #[getter]
    fn den<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, self.siso_tf()?.den()))
    }

    /// Delay of a SISO S0's numerator in samples (ValueError for MIMO).
    #[getter]
    fn delay(&self) -> PyResult<usize> {
        Ok(self.siso_tf()?.delay())
    }

    /// The number of states of S0 as filtered.
    #[getter]
    fn order(&self) -> usize {
        self.nominal.report().s0_order
    }

    /// Sample time in seconds.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.filter().sample_time()
    }

    /// The largest pole magnitude of S0 (below one).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.filter().spectral_radius()
    }

    /// Where S0 comes from, as the report's `nominal.source` names it (`dmc`,
    /// `offset_free_lq`, `controller`, `given`).
    #[getter]
    fn source(&self) -> &str {
        &self.nominal.report().source
    }

    /// How S0 was obtained, in words (the report's `nominal.description`).
    #[getter]
    fn description(&self) -> &str {
        &self.nominal.report().description
    }

    fn __repr__(&self) -> String {
        let p = self.n_outputs();
        let source = &self.nominal.report().description;
        match self.nominal.transfer_function() {
            Some(tf) => format!(
                "Sensitivity(order={}, delay={}, spectral_radius={:.6}, description={:?})",
                tf.order(),
                tf.delay(),
                self.filter().spectral_radius(),
                source
            ),
            None => format!(
                "Sensitivity(shape=({p}, {p}), order={}, spectral_radius={:.6}, description={:?})",
                self.nominal.report().s0_order,
                self.filter().spectral_radius(),
                source
            ),
        }
    }
}

/// A discrete transfer matrix G0 (p outputs × m inputs, a delay per element), for MIMO
/// loops.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct DiscreteModelMatrix {
    pub(crate) tfm: DiscreteTfm,
}

#[pymethods]
impl DiscreteModelMatrix {
    /// (p, m): outputs × inputs.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.tfm.shape()
    }

    /// Sample time in seconds.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.tfm.sample_time()
    }

    /// The element from input `column` to output `row` as a SISO model.
    fn element(&self, row: usize, column: usize) -> PyResult<DiscreteModel> {
        let (p, m) = self.tfm.shape();
        if row >= p || column >= m {
            return Err(PyIndexError::new_err(format!(
                "element ({row}, {column}) is outside the {p} × {m} transfer matrix"
            )));
        }
        Ok(DiscreteModel {
            tf: self.tfm.element(row, column).clone(),
        })
    }

    /// The steady-state gain matrix (p × m).
    #[getter]
    fn dc_gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy(py, &self.tfm.dc_gain())
    }

    /// A state-space realisation (p outputs, m inputs).
    fn to_state_space(&self) -> PyResult<StateSpace> {
        Ok(StateSpace {
            ss: self.tfm.to_ss().map_err(value_error)?,
        })
    }

    fn __repr__(&self) -> String {
        let (p, m) = self.tfm.shape();
        format!(
            "DiscreteModelMatrix(shape=({p}, {m}), sample_time={})",
            self.tfm.sample_time()
        )
    }
}

/// The ZOH discretisation of a continuous transfer matrix at `ts` seconds: `num[i][j]`,
/// `den[i][j]` (descending powers of s) and `dead_time[i][j]` (seconds, zero when left
/// out) of the element from input j to output i.
#[pyfunction]
#[pyo3(signature = (num, den, dead_time = None, *, ts))]
pub fn discretize_matrix(
    num: Vec<Vec<Vec<f64>>>,
    den: Vec<Vec<Vec<f64>>>,
    dead_time: Option<Vec<Vec<f64>>>,
    ts: f64,
) -> PyResult<DiscreteModelMatrix> {
    let shape = |rows: &[Vec<Vec<f64>>]| rows.iter().map(Vec::len).collect::<Vec<_>>();
    if shape(&num) != shape(&den) {
        return Err(value_error(
            "num and den must have the same shape: one polynomial per element",
        ));
    }
    let dead_time =
        dead_time.unwrap_or_else(|| num.iter().map(|row| vec![0.0; row.len()]).collect());
    if dead_time.iter().map(Vec::len).collect::<Vec<_>>() != shape(&num) {
        return Err(value_error(
            "dead_time must have the shape of num: one dead time per element",
        ));
    }
    let rows: Vec<Vec<ContinuousElement>> = num
        .into_iter()
        .zip(den)
        .zip(dead_time)
        .map(|((num_row, den_row), dead_row)| {
            num_row
                .into_iter()
                .zip(den_row)
                .zip(dead_row)
                .map(|((n, d), t)| (n, d, t))
                .collect()
        })
        .collect();
    let tfm = ContinuousTfm::from_parts(rows)
        .and_then(|g| g.zoh(ts))
        .map_err(value_error)?;
    Ok(DiscreteModelMatrix { tfm })
}
