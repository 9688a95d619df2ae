//! The controllers of `nomsens-mpc` and their nominal loops: where S0 and T_r come from.

use std::cmp::Ordering::{Equal, Less};

use nalgebra::DMatrix;
use nomsens_lti::DiscreteSs;
use nomsens_mpc::{
    DmcConfig, Estimator, KalmanGain, LqMpcConfig, MimoDmcConfig, MimoEstimator, ModelHorizon,
    WeightConvention,
};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::systems::{
    DiscreteModel, DiscreteModelMatrix, LoopFacts, Sensitivity, StateSpace, matrix,
};
use crate::value_error;

/// S0 of a nominal loop for `nomsens.assess`: a SISO loop's with its transfer function for
/// the report, a multivariable loop's as its p × p state-space form; either with the
/// loop's spectral radius and orders.
fn loop_sensitivity(loop_: &NominalLoop) -> PyResult<Sensitivity> {
    let nominal = &loop_.nominal;
    let s0 = nominal.output_sensitivity();
    let source = loop_.source.to_string();
    let mut sensitivity = if s0.n_inputs() == 1 && s0.n_outputs() == 1 {
        let tf = s0.to_tf().map_err(value_error)?;
        Sensitivity::of_loop(s0, tf, source)?
    } else {
        Sensitivity::of_state_space(s0, source)?
    };
    sensitivity.nominal = Some(LoopFacts {
        spectral_radius: nominal.spectral_radius(),
        t_r_order: nominal.setpoint_response().n_states(),
        full_order: nominal.full_order(),
    });
    sensitivity.innovation_filter = loop_.innovation_filter.clone();
    sensitivity.limits = loop_.limits.clone();
    sensitivity.offsets = loop_.offsets.clone();
    Ok(sensitivity)
}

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

/// The bias-corrected SISO DMC of the paper (unconstrained: S0 and T_r are those of its
/// linear law), on the controller's model G0.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct Dmc {
    dmc: nomsens_mpc::MimoDmc,
    /// The nominal loop of the tuning as configured.
    nominal: nomsens_mpc::NominalLoop,
}

#[pymethods]
impl Dmc {
    /// Validates the tuning against `model`, as `[nominal.dmc]` of a config does.
    #[new]
    #[pyo3(signature = (
        model, *, prediction_horizon, control_horizon, cv_weight, move_suppression,
        weight_convention, model_horizon = None, settling_tolerance = 1e-6,
        estimator = "bias", bias_gain = None, disturbance_to_noise_ratio = None,
        preview = false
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
    ) -> PyResult<Self> {
        let weight_convention = convention(weight_convention)?;
        let estimator = match (estimator, bias_gain, disturbance_to_noise_ratio) {
            ("bias", None, None) => Estimator::Bias,
            ("filtered_bias", Some(gain), None) => Estimator::FilteredBias { gain },
            ("filtered_bias", None, Some(ratio)) if ratio > 0.0 => Estimator::FilteredBias {
                gain: nomsens_mpc::kalman_bias_gain(ratio),
            },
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
        if let Estimator::FilteredBias { gain } = estimator {
            if !(gain > 0.0 && gain <= 1.0) {
                return Err(value_error(format!(
                    "bias_gain must be in (0, 1], got {gain}"
                )));
            }
        }
        let config = DmcConfig {
            prediction_horizon,
            control_horizon,
            model_horizon: model_horizon.map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
            settling_tolerance,
            cv_weight,
            move_suppression,
            weight_convention,
            estimator,
            preview,
            constraints: None,
        };
        let dmc = nomsens_mpc::MimoDmc::siso(config, &model.tf).map_err(value_error)?;
        let nominal = dmc.nominal_loop().map_err(value_error)?;
        Ok(Self { dmc, nominal })
    }

    /// S0, exact from the controller's linear realisation, as `source = "dmc"` computes it
    /// (set-point preview does not change S0, so it is computed without).
    fn sensitivity(&self) -> PyResult<Sensitivity> {
        let config = MimoDmcConfig {
            preview: false,
            ..self.dmc.config().clone()
        };
        let dmc = nomsens_mpc::MimoDmc::new(config, self.dmc.model()).map_err(value_error)?;
        let nominal = dmc.nominal_loop().map_err(value_error)?;
        let tf = nominal.output_sensitivity().to_tf().map_err(value_error)?;
        let source = format!(
            "dmc: exact, from the controller's linear realisation (P = {}, M = {}, N = {}{})",
            dmc.config().prediction_horizon,
            dmc.config().control_horizon,
            dmc.model_horizon(),
            if self.dmc.config().preview {
                "; set-point preview does not change S0"
            } else {
                ""
            }
        );
        Sensitivity::of_loop(nominal.output_sensitivity(), tf, source)
    }

    /// T_r: the nominal loop's response from the set-point (as the realisation takes it,
    /// advanced by P samples with preview) to y.
    fn set_point_response(&self) -> StateSpace {
        StateSpace::from_ss(self.nominal.setpoint_response().clone())
    }

    /// The nominal closed loop's spectral radius (below one for a stable loop).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.nominal.spectral_radius()
    }

    /// The prediction horizon P.
    #[getter]
    fn prediction_horizon(&self) -> usize {
        self.dmc.config().prediction_horizon
    }

    /// The control horizon M.
    #[getter]
    fn control_horizon(&self) -> usize {
        self.dmc.config().control_horizon
    }

    /// The model horizon N (step coefficients).
    #[getter]
    fn model_horizon(&self) -> usize {
        self.dmc.model_horizon()
    }

    fn __repr__(&self) -> String {
        format!(
            "Dmc(P={}, M={}, N={})",
            self.dmc.config().prediction_horizon,
            self.dmc.config().control_horizon,
            self.dmc.model_horizon()
        )
    }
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
            fn sensitivity(&self) -> PyResult<Sensitivity> {
                self.nominal.sensitivity()
            }

            /// T_r: the set-point r → y.
            fn set_point_response(&self) -> StateSpace {
                self.nominal.set_point_response()
            }

            /// The nominal closed loop's spectral radius.
            #[getter]
            fn spectral_radius(&self) -> f64 {
                self.nominal.spectral_radius()
            }
        }
    };
}

/// The multivariable DMC of `nomsens-mpc` (unconstrained law: S0 and T_r are those of
/// its linear realisation) on a transfer-matrix model G0: a weight per CV, a move
/// suppression per MV, an output bias (or a filtered bias) per CV.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug)]
pub struct MultivariableDmc {
    dmc: nomsens_mpc::MimoDmc,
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
        let limits = match (u_min, u_max) {
            (None, None) => None,
            (Some(lo), Some(hi)) if lo.len() == m && hi.len() == m => {
                if let Some(j) =
                    (0..m).find(|&j| !matches!(lo[j].partial_cmp(&hi[j]), Some(Less | Equal)))
                {
                    return Err(value_error(format!(
                        "u_min[{j}] = {} is above u_max[{j}] = {}",
                        lo[j], hi[j]
                    )));
                }
                Some((lo, hi))
            }
            (Some(_), Some(_)) => {
                return Err(value_error(format!(
                    "u_min and u_max need one value per MV ({m})"
                )));
            }
            _ => return Err(value_error("give both u_min and u_max, or neither")),
        };
        let config = MimoDmcConfig {
            prediction_horizon,
            control_horizon,
            model_horizon: model_horizon.map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
            settling_tolerance,
            cv_weights: cv_weight,
            move_suppressions: move_suppression,
            weight_convention: convention(weight_convention)?,
            estimator: bias_gain.map_or(MimoEstimator::Bias, |gains| MimoEstimator::FilteredBias {
                gains,
            }),
            preview: false,
            constraints: None,
        };
        let dmc = nomsens_mpc::MimoDmc::new(config, &model.tfm).map_err(value_error)?;
        let nominal = dmc.nominal_loop().map_err(value_error)?;
        Ok(Self {
            dmc,
            nominal: NominalLoop {
                nominal,
                source: "dmc: exact, from the controller's linear realisation",
                innovation_filter: None,
                limits,
                offsets: None,
            },
        })
    }

    /// The model horizon N (step coefficients per channel).
    #[getter]
    fn model_horizon(&self) -> usize {
        self.dmc.model_horizon()
    }

    fn __repr__(&self) -> String {
        let config = self.dmc.config();
        format!(
            "MultivariableDmc(P={}, M={}, N={}, spectral_radius={:.6})",
            config.prediction_horizon,
            config.control_horizon,
            self.dmc.model_horizon(),
            self.nominal.spectral_radius()
        )
    }
}
}

/// A stable nominal loop of a linear controller and its model: S0 and T_r.
#[pyclass(module = "nomsens", frozen)]
#[derive(Debug, Clone)]
pub struct NominalLoop {
    nominal: nomsens_mpc::NominalLoop,
    source: &'static str,
    /// The controller's innovations filter, when it has a Kalman predictor.
    innovation_filter: Option<DiscreteSs>,
    /// The controller's finite MV limits (absolute).
    limits: Option<(Vec<f64>, Vec<f64>)>,
    /// The controller's operating point (u_offset, y_offset), when it states one.
    offsets: Option<(Vec<f64>, Vec<f64>)>,
}

#[pymethods]
impl NominalLoop {
    /// S0 as a [`Sensitivity`] for `nomsens.assess` and `nomsens.nominal_output` (p × p;
    /// for a MIMO loop, pass 2-D signals).
    fn sensitivity(&self) -> PyResult<Sensitivity> {
        loop_sensitivity(self)
    }

    /// S0: the additive output disturbance v → y (p × p, D = I).
    #[getter]
    fn output_sensitivity(&self) -> StateSpace {
        StateSpace::from_ss(self.nominal.output_sensitivity().clone())
    }

    /// T_r: the set-point r → y (p × nr, D = 0).
    fn set_point_response(&self) -> StateSpace {
        StateSpace::from_ss(self.nominal.setpoint_response().clone())
    }

    /// The closed loop's spectral radius (below one).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.nominal.spectral_radius()
    }

    /// The order before reduction: model states plus controller states.
    #[getter]
    fn full_order(&self) -> usize {
        self.nominal.full_order()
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
        let b = matrix(&b);
        let c = matrix(&c);
        let (m, p) = (b.ncols(), c.nrows());
        let config = LqMpcConfig {
            a: matrix(&a),
            b,
            c,
            bd: matrix(&bd),
            cd: matrix(&cd),
            kalman_gain,
            output_weight: matrix(&output_weight),
            input_weight: matrix(&input_weight),
            u_offset: u_offset.unwrap_or_else(|| vec![0.0; m]),
            y_offset: y_offset.unwrap_or_else(|| vec![0.0; p]),
            u_min: u_min.unwrap_or_else(|| vec![f64::NEG_INFINITY; m]),
            u_max: u_max.unwrap_or_else(|| vec![f64::INFINITY; m]),
            sample_time,
        };
        let limits = (config.u_min.clone(), config.u_max.clone());
        let offsets = (config.u_offset.clone(), config.y_offset.clone());
        let finite = limits.0.iter().chain(&limits.1).all(|v| v.is_finite());
        let mpc = nomsens_mpc::LqMpc::new(config).map_err(value_error)?;
        let nominal = mpc.nominal_loop().map_err(value_error)?;
        Ok(Self {
            nominal: NominalLoop {
                nominal,
                source: "offset-free LQ MPC: exact, from its linear controller's nominal loop",
                innovation_filter: Some(mpc.innovation_filter().map_err(value_error)?),
                limits: finite.then_some(limits),
                offsets: Some(offsets),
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
        let m = |x: &PyReadonlyArray2<'_, f64>| -> DMatrix<f64> { matrix(x) };
        let controller =
            nomsens_mpc::LinearController::new(m(&a), m(&b_r), m(&b_y), m(&c), m(&d_r), m(&d_y))
                .map_err(value_error)?;
        let nominal = controller.nominal_loop(&model.ss).map_err(value_error)?;
        Ok(Self {
            nominal: NominalLoop {
                nominal,
                source: "linear controller: exact, from its nominal loop",
                innovation_filter: None,
                limits: None,
                offsets: None,
            },
        })
    }
}
}
