//! The controllers whose nominal loops give S0 and T_r: the DMC (1 × 1 or multivariable),
//! the offset-free LQ MPC and a general linear controller, each built through
//! `nomsens_pipeline::Controller`, the one place the pipeline reaches `nomsens-mpc`.

use nomsens_lti::{Discrete, DiscreteSs, DiscreteTfm};
use nomsens_mpc::{KalmanGain, ModelHorizon, WeightConvention};
use nomsens_pipeline::{
    Controller, ControllerSpec, DmcEstimator, DmcSpec, Limits, LinearSpec, LqSpec, Model, Nominal,
};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::systems::{DiscreteModel, DiscreteModelMatrix, Sensitivity, StateSpace, matrix};
use crate::value_error;

/// `weight_convention` by name; there is no default, as in a config.
fn convention(name: &str) -> PyResult<WeightConvention> {
    match name {
        "linear" => Ok(WeightConvention::Linear),
        "squared" => Ok(WeightConvention::Squared),
        other => Err(value_error(format!(
            "weight_convention must be \"linear\" (textbook DMC) or \"squared\" (MATLAB MPC \
             Toolbox), not {other:?}"
        ))),
    }
}

/// MV limits from optional lists: both or neither, one per MV, u_min ≤ u_max.
fn limits(u_min: Option<Vec<f64>>, u_max: Option<Vec<f64>>, m: usize) -> PyResult<Option<Limits>> {
    match (u_min, u_max) {
        (None, None) => Ok(None),
        (Some(u_min), Some(u_max)) if u_min.len() == m && u_max.len() == m => {
            if let Some(j) =
                (0..m).find(|&j| u_min[j].is_nan() || u_max[j].is_nan() || u_min[j] > u_max[j])
            {
                return Err(value_error(format!(
                    "u_min[{j}] = {} is above u_max[{j}] = {}",
                    nomsens_lti::number_text(u_min[j]),
                    nomsens_lti::number_text(u_max[j])
                )));
            }
            Ok(Some(Limits { u_min, u_max }))
        }
        (Some(_), Some(_)) => Err(value_error(format!(
            "u_min and u_max need one value per MV ({m})"
        ))),
        _ => Err(value_error("give both u_min and u_max, or neither")),
    }
}

/// A controller and its nominal loop, with its limits and operating point for the
/// assessment.
fn nominal_of(
    spec: &ControllerSpec,
    model: &Model,
    offsets: Option<(Vec<f64>, Vec<f64>)>,
    limits: Option<Limits>,
) -> PyResult<NominalLoop> {
    let controller = Controller::new(
        spec,
        model,
        (
            offsets.as_ref().map(|(u, _)| u.as_slice()),
            offsets.as_ref().map(|(_, y)| y.as_slice()),
        ),
        limits.as_ref(),
    )
    .map_err(value_error)?;
    let nominal = controller.nominal().map_err(value_error)?;
    Ok(NominalLoop {
        nominal,
        limits,
        offsets,
    })
}

/// The DMC (unconstrained law: S0 and T_r are those of its linear realisation) on the
/// controller's model G0: a transfer function for the paper's 1 × 1 DMC.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct Dmc {
    spec: DmcSpec,
    nominal: NominalLoop,
}

/// `#[pymethods]` of a controller class that holds its `nominal: NominalLoop`: the
/// methods in the braces, and the four every such class shares (its nominal loop, S0,
/// T_r and the spectral radius).
macro_rules! with_nominal_loop {
    ($class:ident { $($methods:tt)* }) => {
        #[pymethods]
        impl $class {
            $($methods)*

            /// The nominal loop (S0, T_r, spectral radius, order; for an MPC with limits,
            /// the unclipped law around its model).
            fn nominal_loop(&self) -> NominalLoop {
                self.nominal.clone()
            }

            /// S0 (p × p), for `nomsens.assess` and `nomsens.nominal_output`.
            fn sensitivity(&self) -> Sensitivity {
                self.nominal.sensitivity_of()
            }

            /// T_r: the set-point r → y (with preview, the set-point as the realisation
            /// takes it, advanced by P samples).
            fn set_point_response(&self) -> PyResult<StateSpace> {
                self.nominal
                    .nominal
                    .set_point_response()
                    .map(|ss| StateSpace::from_ss(ss.clone()))
                    .ok_or_else(|| value_error("this nominal loop has no realisation of T_r"))
            }

            /// The nominal closed loop's spectral radius.
            #[getter]
            fn spectral_radius(&self) -> f64 {
                self.nominal.nominal.report().spectral_radius
            }
        }
    };
}

with_nominal_loop! {
Dmc {
    /// Validates the tuning against `model`, as `[nominal.dmc]` of a config does.
    #[new]
    #[pyo3(signature = (
        model, *, prediction_horizon, control_horizon, cv_weight, move_suppression,
        weight_convention, model_horizon = None, settling_tolerance = 1e-6,
        estimator = "bias", bias_gain = None, disturbance_to_noise_ratio = None,
        preview = false, u_min = None, u_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &DiscreteModel,
        prediction_horizon: usize,
        control_horizon: usize,
        cv_weight: f64,
        move_suppression: f64,
        weight_convention: &str,
        model_horizon: Option<usize>,
        settling_tolerance: f64,
        estimator: &str,
        bias_gain: Option<f64>,
        disturbance_to_noise_ratio: Option<f64>,
        preview: bool,
        u_min: Option<f64>,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        let weight_convention = convention(weight_convention)?;
        let gain = match (estimator, bias_gain, disturbance_to_noise_ratio) {
            ("bias", None, None) => None,
            ("filtered_bias", Some(gain), None) => Some(gain),
            ("filtered_bias", None, Some(ratio)) if ratio > 0.0 => {
                Some(nomsens_mpc::kalman_bias_gain(ratio))
            }
            ("bias" | "filtered_bias", ..) => {
                return Err(value_error(
                    "estimator = \"filtered_bias\" needs exactly one of bias_gain (L in (0, 1]) \
                     or disturbance_to_noise_ratio > 0 (Kalman gain); \"bias\" takes neither",
                ));
            }
            (other, ..) => {
                return Err(value_error(format!(
                    "estimator must be \"bias\" or \"filtered_bias\", not {other:?}"
                )));
            }
        };
        if let Some(gain) = gain
            && !(gain > 0.0 && gain <= 1.0)
        {
            return Err(value_error(format!("bias_gain must be in (0, 1], got {}", nomsens_lti::number_text(gain))));
        }
        let spec = DmcSpec {
            prediction_horizon,
            control_horizon,
            model_horizon: model_horizon.map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
            settling_tolerance,
            cv_weights: vec![cv_weight],
            move_suppressions: vec![move_suppression],
            weight_convention,
            estimator: gain.map_or(DmcEstimator::Bias, |gain| DmcEstimator::FilteredBias { gains: vec![gain] }),
            preview,
            du_max: None,
        };
        let g0 = Model::from_tfm(DiscreteTfm::from(model.tf.clone())).map_err(value_error)?;
        let limits = limits(u_min.map(|v| vec![v]), u_max.map(|v| vec![v]), 1)?;
        let nominal = nominal_of(&ControllerSpec::Dmc(spec.clone()), &g0, None, limits)?;
        Ok(Self { spec, nominal })
    }

    /// The prediction horizon P.
    #[getter]
    fn prediction_horizon(&self) -> usize {
        self.spec.prediction_horizon
    }

    /// The control horizon M.
    #[getter]
    fn control_horizon(&self) -> usize {
        self.spec.control_horizon
    }

    /// The model horizon N (step coefficients).
    #[getter]
    fn model_horizon(&self) -> usize {
        self.nominal.model_horizon()
    }

    fn __repr__(&self) -> String {
        format!(
            "Dmc(P={}, M={}, N={})",
            self.spec.prediction_horizon,
            self.spec.control_horizon,
            self.nominal.model_horizon()
        )
    }
}
}

/// The multivariable DMC (unconstrained law: S0 and T_r are those of its linear
/// realisation) on a transfer-matrix model G0: a weight per CV, a move suppression per
/// MV, an output bias (or a filtered bias) per CV.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct MultivariableDmc {
    spec: DmcSpec,
    nominal: NominalLoop,
}

with_nominal_loop! {
MultivariableDmc {
    /// Validates the tuning against `model` (a `DiscreteModelMatrix`), as `[nominal.dmc]`
    /// of a multivariable config does. `u_min` and `u_max` (absolute, one per MV) are the
    /// limits the assessment checks for saturation; the nominal loop is the unconstrained
    /// law either way.
    #[new]
    #[pyo3(signature = (
        model, *, prediction_horizon, control_horizon, cv_weight, move_suppression,
        weight_convention, model_horizon = None, settling_tolerance = 1e-6,
        bias_gain = None, u_min = None, u_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &DiscreteModelMatrix,
        prediction_horizon: usize,
        control_horizon: usize,
        cv_weight: Vec<f64>,
        move_suppression: Vec<f64>,
        weight_convention: &str,
        model_horizon: Option<usize>,
        settling_tolerance: f64,
        bias_gain: Option<Vec<f64>>,
        u_min: Option<Vec<f64>>,
        u_max: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let (_, m) = model.tfm.shape();
        let limits = limits(u_min, u_max, m)?;
        let spec = DmcSpec {
            prediction_horizon,
            control_horizon,
            model_horizon: model_horizon.map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
            settling_tolerance,
            cv_weights: cv_weight,
            move_suppressions: move_suppression,
            weight_convention: convention(weight_convention)?,
            estimator: bias_gain.map_or(DmcEstimator::Bias, |gains| DmcEstimator::FilteredBias { gains }),
            preview: false,
            du_max: None,
        };
        let g0 = Model::from_tfm(model.tfm.clone()).map_err(value_error)?;
        let nominal = nominal_of(&ControllerSpec::Dmc(spec.clone()), &g0, None, limits)?;
        Ok(Self { spec, nominal })
    }

    /// The model horizon N (step coefficients per channel).
    #[getter]
    fn model_horizon(&self) -> usize {
        self.nominal.model_horizon()
    }

    fn __repr__(&self) -> String {
        format!(
            "MultivariableDmc(P={}, M={}, N={}, spectral_radius={:.6})",
            self.spec.prediction_horizon,
            self.spec.control_horizon,
            self.nominal.model_horizon(),
            self.nominal.nominal.report().spectral_radius
        )
    }
}
}

/// A stable nominal loop of a controller and its model: S0 and T_r.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct NominalLoop {
    nominal: Nominal,
    /// The controller's finite MV limits (absolute).
    limits: Option<Limits>,
    /// The controller's operating point (u_offset, y_offset), when it states one.
    offsets: Option<(Vec<f64>, Vec<f64>)>,
}

impl NominalLoop {
    /// The DMC's model horizon N.
    fn model_horizon(&self) -> usize {
        self.nominal
            .controller()
            .and_then(Controller::model_horizon)
            .unwrap_or(0)
    }
}

#[pymethods]
impl NominalLoop {
    /// S0 as a [`Sensitivity`] for `nomsens.assess` and `nomsens.nominal_output` (p × p;
    /// for a MIMO loop, pass 2-D signals).
    fn sensitivity(&self) -> Sensitivity {
        self.sensitivity_of()
    }

    /// S0: the additive output disturbance v → y (p × p, D = I).
    #[getter]
    fn output_sensitivity(&self) -> PyResult<StateSpace> {
        self.nominal
            .output_sensitivity()
            .map(|ss| StateSpace::from_ss(ss.clone()))
            .ok_or_else(|| value_error("this nominal loop has no realisation of S0"))
    }

    /// T_r: the set-point r → y (p × nr, D = 0).
    fn set_point_response(&self) -> PyResult<StateSpace> {
        self.nominal
            .set_point_response()
            .map(|ss| StateSpace::from_ss(ss.clone()))
            .ok_or_else(|| value_error("this nominal loop has no realisation of T_r"))
    }

    /// The closed loop's spectral radius (below one).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.nominal.report().spectral_radius
    }

    /// The order before reduction: model states plus controller states.
    #[getter]
    fn full_order(&self) -> usize {
        self.nominal.report().full_order.unwrap_or(0)
    }
}

/// The offset-free LQ MPC (estimator of an augmented disturbance model, target and LQR
/// gains) of `nomsens-mpc`, from its recorded matrices.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct OffsetFreeLq {
    nominal: NominalLoop,
}

with_nominal_loop! {
OffsetFreeLq {
    /// Validates the matrices and computes the gains. Give either `kalman_gain` (the
    /// predictor-form K, (n + nd) × p) or both `process_noise` and `measurement_noise`.
    #[new]
    #[pyo3(signature = (
        a, b, c, bd, cd, *, output_weight, input_weight, sample_time, kalman_gain = None,
        process_noise = None, measurement_noise = None, u_offset = None, y_offset = None,
        u_min = None, u_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        a: PyReadonlyArray2<'_, f64>,
        b: PyReadonlyArray2<'_, f64>,
        c: PyReadonlyArray2<'_, f64>,
        bd: PyReadonlyArray2<'_, f64>,
        cd: PyReadonlyArray2<'_, f64>,
        output_weight: PyReadonlyArray2<'_, f64>,
        input_weight: PyReadonlyArray2<'_, f64>,
        sample_time: f64,
        kalman_gain: Option<PyReadonlyArray2<'_, f64>>,
        process_noise: Option<PyReadonlyArray2<'_, f64>>,
        measurement_noise: Option<PyReadonlyArray2<'_, f64>>,
        u_offset: Option<Vec<f64>>,
        y_offset: Option<Vec<f64>>,
        u_min: Option<Vec<f64>>,
        u_max: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let kalman_gain = match (kalman_gain, process_noise, measurement_noise) {
            (Some(k), None, None) => KalmanGain::Given(matrix(&k)),
            (None, Some(q), Some(r)) => KalmanGain::FromCovariances {
                process: matrix(&q),
                measurement: matrix(&r),
            },
            _ => {
                return Err(value_error(
                    "give either kalman_gain or both process_noise and measurement_noise",
                ));
            }
        };
        let (b, c) = (matrix(&b), matrix(&c));
        let (m, p) = (b.ncols(), c.nrows());
        let domain = Discrete::new(sample_time).map_err(value_error)?;
        let ss = DiscreteSs::new(matrix(&a), b, c, nalgebra::DMatrix::zeros(p, m), domain)
            .map_err(value_error)?;
        let g0 = Model::from_ss(ss).map_err(value_error)?;
        let spec = ControllerSpec::OffsetFreeLq(LqSpec {
            bd: matrix(&bd),
            cd: matrix(&cd),
            kalman_gain,
            output_weight: matrix(&output_weight),
            input_weight: matrix(&input_weight),
        });
        // The controller's operating point, when stated: the assessment's unless another
        // is given (else found from the record's start).
        let offsets = (u_offset.is_some() || y_offset.is_some()).then(|| {
            (
                u_offset.unwrap_or_else(|| vec![0.0; m]),
                y_offset.unwrap_or_else(|| vec![0.0; p]),
            )
        });
        let limits = Limits {
            u_min: u_min.unwrap_or_else(|| vec![f64::NEG_INFINITY; m]),
            u_max: u_max.unwrap_or_else(|| vec![f64::INFINITY; m]),
        };
        let nominal = nominal_of(&spec, &g0, offsets, Some(limits))?;
        // The saturation check needs finite limits; the clipping uses them as given.
        let finite = nominal
            .limits
            .as_ref()
            .is_some_and(|l| l.u_min.iter().chain(&l.u_max).all(|v| v.is_finite()));
        Ok(Self {
            nominal: NominalLoop {
                limits: if finite { nominal.limits.clone() } else { None },
                ..nominal
            },
        })
    }
}
}

/// A general linear controller x(k+1) = a x + b_r r + b_y y, u = c x + d_r r + d_y y,
/// closed around `model` (a state-space G0) into its nominal loop.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct LinearController {
    nominal: NominalLoop,
}

with_nominal_loop! {
LinearController {
    /// Checks every shape and closes the loop around `model`.
    #[new]
    #[pyo3(signature = (a, b_r, b_y, c, d_r, d_y, *, model))]
    fn new(
        a: PyReadonlyArray2<'_, f64>,
        b_r: PyReadonlyArray2<'_, f64>,
        b_y: PyReadonlyArray2<'_, f64>,
        c: PyReadonlyArray2<'_, f64>,
        d_r: PyReadonlyArray2<'_, f64>,
        d_y: PyReadonlyArray2<'_, f64>,
        model: &StateSpace,
    ) -> PyResult<Self> {
        let spec = ControllerSpec::Linear(LinearSpec {
            a: matrix(&a),
            b_r: matrix(&b_r),
            b_y: matrix(&b_y),
            c: matrix(&c),
            d_r: matrix(&d_r),
            d_y: matrix(&d_y),
        });
        let g0 = Model::from_ss(model.ss.clone()).map_err(value_error)?;
        Ok(Self {
            nominal: nominal_of(&spec, &g0, None, None)?,
        })
    }
}
}

impl NominalLoop {
    /// S0 for the assessment.
    fn sensitivity_of(&self) -> Sensitivity {
        Sensitivity::of(
            self.nominal.clone(),
            self.limits.clone(),
            self.offsets.clone(),
        )
    }
}
