//! The crate's one error type.

pub use clarabel::solver::SolverStatus;

/// Everything that can go wrong when configuring, running or analysing a DMC.
///
/// Each variant names the offending field, sample or solver status so that a message can
/// be acted on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An error from the LTI layer (building, converting or simulating a system).
    #[error(transparent)]
    Lti(#[from] nomsens_lti::Error),
    /// A horizon is zero.
    #[error("{field} is zero: horizons must be at least one sample")]
    ZeroHorizon {
        /// `"prediction_horizon"`, `"control_horizon"` or `"model_horizon"`.
        field: &'static str,
    },
    /// The control horizon M exceeds the prediction horizon P.
    #[error(
        "control_horizon M = {control_horizon} exceeds prediction_horizon P = {prediction_horizon}: \
         moves beyond P have no effect on the cost"
    )]
    ControlHorizonExceedsPrediction {
        /// M.
        control_horizon: usize,
        /// P.
        prediction_horizon: usize,
    },
    /// A weight is zero, negative or not finite.
    #[error("{field} must be positive and finite, got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidWeight {
        /// `"constraints.output_slack_weight"`; for [`crate::MimoDmc::siso`] also
        /// `"cv_weight"` or `"move_suppression"` (the per-channel weights of the general
        /// config are [`Error::InvalidChannelWeight`]).
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The settling tolerance is not a positive number below one.
    #[error("settling_tolerance must lie in (0, 1), got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidSettlingTolerance {
        /// The value given.
        value: f64,
    },
    /// The controller's model is not stable, so its step response never settles.
    #[error(
        "the model is unstable (spectral radius {}): DMC needs a stable model \
         whose step response settles",
        nomsens_lti::radius_text(*spectral_radius)
    )]
    UnstableModel {
        /// The largest pole modulus of the model.
        spectral_radius: f64,
    },
    /// The controller's model has direct feedthrough, which the timing convention forbids.
    #[error(
        "the model has direct feedthrough: y(k) must not depend on u(k) (measure, then compute, \
         then hold)"
    )]
    ModelNotStrictlyProper,
    /// The model has poles at z = 1: an integrator, whose step response ramps for ever.
    #[error(
        "the model has {n_integrators} pole(s) at z = 1 (an integrating model): its step \
         response never settles, and DMC's step-response model needs one that does"
    )]
    IntegratingModel {
        /// How many poles lie at z = 1.
        n_integrators: usize,
    },
    /// An integrating channel under the filtered bias, whose truncated model output of an
    /// integrating channel would need the whole history of the inputs.
    #[error(
        "the channel from input {input} to output {output} integrates: an integrating CV \
         needs the plain output bias (estimator = \"bias\"), not the filtered bias"
    )]
    IntegratingWithFilteredBias {
        /// The CV (row of the model).
        output: usize,
        /// The MV (column of the model).
        input: usize,
    },
    /// A configuration value that sizes the controller's arrays exceeds its documented limit.
    #[error("{field} = {value} exceeds the limit of {limit}")]
    HorizonTooLarge {
        /// `"prediction_horizon"`, `"control_horizon"` or `"model_horizon"`; for a
        /// [`crate::MimoDmc`] also `"n_outputs"` or `"n_inputs"` (limit
        /// [`crate::MAX_MIMO_CHANNELS`]).
        field: &'static str,
        /// The value given.
        value: usize,
        /// The limit ([`crate::MAX_PREDICTION_HORIZON`], [`crate::MAX_CONTROL_HORIZON`] or
        /// [`crate::MAX_MODEL_HORIZON`]).
        limit: usize,
    },
    /// The given model horizon N ends before the step response has settled.
    #[error(
        "model_horizon N = {model_horizon} is too short: the step response settles to within \
         {tolerance_text} (relative) only from sample {required} on",
        tolerance_text = nomsens_lti::number_text(*.tolerance)
    )]
    ModelHorizonTooShort {
        /// The N given.
        model_horizon: usize,
        /// The smallest N that settles.
        required: usize,
        /// The relative settling tolerance.
        tolerance: f64,
    },
    /// The weights, as the convention applies them, overflow or underflow in floating point
    /// so that the Hessian q·AᵀA + λI is not numerically positive definite.
    #[error(
        "the effective weights q = {q_text} and λ = {lambda_text} (cv_weight and \
         move_suppression under the weight convention) make q·AᵀA + λI singular or infinite \
         in floating point: bring the weights closer to each other and to one",
        q_text = nomsens_lti::number_text(*.cv_weight_effective),
        lambda_text = nomsens_lti::number_text(*.move_suppression_effective)
    )]
    WeightsOutOfRange {
        /// q as applied.
        cv_weight_effective: f64,
        /// λ as applied.
        move_suppression_effective: f64,
    },
    /// A run-time state made by another controller.
    #[error(
        "the state holds {found} past moves, this controller needs {expected}: make it with this controller's new_state()"
    )]
    ForeignState {
        /// Past moves this controller keeps (N − 1).
        expected: usize,
        /// Past moves the state holds.
        found: usize,
    },
    /// The model settles so slowly that the model horizon would exceed the limit.
    #[error(
        "the model needs a model horizon above {limit} samples to settle to within {tolerance_text}", tolerance_text = nomsens_lti::number_text(*.tolerance))]
    ModelTooSlow {
        /// [`crate::MAX_MODEL_HORIZON`].
        limit: usize,
        /// The relative settling tolerance.
        tolerance: f64,
    },
    /// A bound pair is NaN or has min > max.
    #[error("constraints.{field}: min = {min_text} and max = {max_text} are not a valid interval", min_text = nomsens_lti::number_text(*.min), max_text = nomsens_lti::number_text(*.max))]
    InvalidBounds {
        /// `"input"`, `"rate"` or `"output"`.
        field: &'static str,
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
    /// A CV's zone at a control step is not an interval: an end is NaN, low > high, or
    /// low = +∞ or high = −∞.
    #[error("the zone of CV {output} at control step {step_idx} is [{low_text}, {high_text}], not an interval", low_text = nomsens_lti::number_text(*.low), high_text = nomsens_lti::number_text(*.high))]
    InvalidZone {
        /// The CV (output index).
        output: usize,
        /// The control step (sample) index.
        step_idx: usize,
        /// The zone's low limit.
        low: f64,
        /// The zone's high limit.
        high: f64,
    },
    /// Zone control was asked of a DMC with preview: a zone has no future set-points.
    #[error(
        "zone control needs a DMC without preview (a zone has no future set-points to preview)"
    )]
    ZonesWithPreview,
    /// One channel's bound pair of a multivariable controller is NaN or has min > max.
    #[error("{field}[{index}]: min = {min_text} and max = {max_text} are not a valid interval", min_text = nomsens_lti::number_text(*.min), max_text = nomsens_lti::number_text(*.max))]
    InvalidChannelBounds {
        /// `"constraints.input"` or `"constraints.rate"`.
        field: &'static str,
        /// The channel (MV) index.
        index: usize,
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
    /// A noise standard deviation is negative or not finite.
    #[error("standard_deviation must be non-negative and finite, got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidStandardDeviation {
        /// The value given.
        value: f64,
    },
    /// A signal sample is NaN or infinite.
    #[error("{field}[{sample_idx}] is not finite ({value_text})", value_text = nomsens_lti::number_text(*.value))]
    NonFiniteSample {
        /// The signal, for example `"setpoint"` or `"measured_output"`.
        field: &'static str,
        /// The sample index.
        sample_idx: usize,
        /// The value found.
        value: f64,
    },
    /// Two signals that must be equally long are not, or one that must be non-empty is empty.
    #[error("{field} has length {found}, expected {expected}")]
    LengthMismatch {
        /// The signal, for example `"output_disturbance"`.
        field: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// Plant and model run on different clocks.
    #[error("the plant's sample time {plant_text} s differs from the model's {model_text} s", plant_text = nomsens_lti::number_text(*.plant), model_text = nomsens_lti::number_text(*.model))]
    SampleTimeMismatch {
        /// The model's sample time.
        model: f64,
        /// The plant's sample time.
        plant: f64,
    },
    /// The plant has direct feedthrough (or is not SISO), so the loop would be algebraic.
    #[error("the plant must be SISO and strictly proper (D = 0): {reason}")]
    InvalidPlant {
        /// What is wrong.
        reason: &'static str,
    },
    /// The unconstrained closed loop is unstable: simulating it would only produce growth.
    #[error("the closed loop is unstable: spectral radius {} ≥ 1", nomsens_lti::radius_text(*spectral_radius))]
    UnstableLoop {
        /// The largest closed-loop pole modulus.
        spectral_radius: f64,
    },
    /// A constrained closed-loop simulation grew without bound.
    #[error(
        "the closed loop diverged at sample {sample_idx} (|y| or |u| = {}); the \
         unconstrained law's closed-loop spectral radius is {}",
        nomsens_lti::number_text(*magnitude),
        nomsens_lti::radius_text(*unconstrained_spectral_radius)
    )]
    Diverged {
        /// The first sample where the divergence test fired.
        sample_idx: usize,
        /// The offending magnitude.
        magnitude: f64,
        /// The spectral radius of the loop under the unconstrained law (its linearisation
        /// when no constraint is active).
        unconstrained_spectral_radius: f64,
    },
    /// Clarabel could not be set up with the QP data.
    #[error("QP setup failed: {message}")]
    QpSetup {
        /// Clarabel's message.
        message: String,
    },
    /// The per-step QP was infeasible or the solver failed.
    #[error("QP at control step {step_idx} returned {status:?}")]
    QpFailed {
        /// The control step (sample) index.
        step_idx: usize,
        /// Clarabel's status.
        status: SolverStatus,
    },
    /// A matrix or vector has the wrong shape for the model or controller it belongs to.
    #[error("{field} has shape {found:?}, expected {expected:?} (rows, columns)")]
    ShapeMismatch {
        /// The matrix, for example `"b_y"` or `"kalman_gain"`.
        field: &'static str,
        /// The shape required.
        expected: (usize, usize),
        /// The shape given.
        found: (usize, usize),
    },
    /// A matrix entry is NaN or infinite.
    #[error("{field}[({row}, {col})] is not finite ({value})")]
    NonFiniteEntry {
        /// The matrix.
        field: &'static str,
        /// Row of the first bad entry.
        row: usize,
        /// Column of the first bad entry.
        col: usize,
        /// The value found.
        value: f64,
    },
    /// A weight or covariance matrix is not symmetric, or not positive (semi)definite.
    #[error("{field} must be symmetric positive {requirement}: {reason}")]
    NotPositiveDefinite {
        /// The matrix, for example `"q"`, `"r"` or `"input_weight"`.
        field: &'static str,
        /// `"definite"` or `"semidefinite"`.
        requirement: &'static str,
        /// What failed, with the offending value.
        reason: String,
    },
    /// A matrix that must be symmetric is not (to 1e-12 of its largest entry).
    #[error("{field} must be symmetric: its largest |m − mᵀ| entry is {asymmetry:e}")]
    NotSymmetric {
        /// The matrix, for example `"q"` or `"r"`.
        field: &'static str,
        /// The largest entry of |m − mᵀ|.
        asymmetry: f64,
    },
    /// The Riccati equation has no stabilising solution (for example (A, B) is not
    /// stabilisable, or a mode on the unit circle is unobservable through Q).
    #[error("the discrete Riccati equation has no stabilising solution: {reason}")]
    NoStabilisingSolution {
        /// What was found.
        reason: String,
    },
    /// The steady-state target has no unique solution: for a square model the target system
    /// [I − A, −B; C, 0] is singular (G0(1) singular); for a non-square one I − A is
    /// singular (an integrator) or the steady-state gain G0(1) is not of full rank.
    #[error(
        "the steady-state target is not unique ({n_outputs} outputs, {n_inputs} inputs, \
         reciprocal condition {rcond:e}): G0(1) must be invertible (square model) or of full \
         rank with no integrator (non-square model)"
    )]
    SingularTargetSystem {
        /// Outputs p of the model.
        n_outputs: usize,
        /// Inputs m of the model.
        n_inputs: usize,
        /// The reciprocal condition estimate (smallest over largest singular value) of the
        /// matrix that could not be inverted.
        rcond: f64,
    },
    /// A matrix of the offset-free LQ's steady-state target has an entry that is not
    /// finite: the model's steady-state gain overflows f64.
    #[error(
        "the steady-state target cannot be formed: {matrix} is not finite (the model's \
         steady-state gain is beyond the range of f64)"
    )]
    TargetNotFinite {
        /// The matrix, for example `"G·Rs⁻¹·Gᵀ"`.
        matrix: &'static str,
    },
    /// A channel (element) of a MIMO model is unusable; the inner error says why.
    #[error("model channel from input {input} to output {output}: {source}")]
    MimoChannel {
        /// The output (row) of the element, 0-based.
        output: usize,
        /// The input (column) of the element, 0-based.
        input: usize,
        /// What is wrong with that element.
        source: Box<Error>,
    },
    /// An input of a MIMO model affects no output within the prediction horizon.
    #[error(
        "input {input} affects no output within prediction_horizon P = {prediction_horizon}: \
         its moves would not enter the cost"
    )]
    InputWithoutEffect {
        /// The input (column), 0-based.
        input: usize,
        /// P.
        prediction_horizon: usize,
    },
    /// A per-channel weight is zero, negative or not finite.
    #[error("{field}[{index}] must be positive and finite, got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidChannelWeight {
        /// `"cv_weights"` or `"move_suppressions"`.
        field: &'static str,
        /// The channel, 0-based.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A filtered-bias gain of a multivariable DMC is outside (0, 1].
    #[error("estimator.gains[{index}] must lie in (0, 1], got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidChannelEstimatorGain {
        /// The CV, 0-based.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A MIMO plant does not fit the controller or has direct feedthrough.
    #[error("invalid MIMO plant: {reason}")]
    InvalidMimoPlant {
        /// What is wrong.
        reason: &'static str,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that every sample is finite, naming the signal and the first bad sample.
pub(crate) fn check_finite_signal(field: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(sample_idx) => Err(Error::NonFiniteSample {
            field,
            sample_idx,
            value: values[sample_idx],
        }),
        None => Ok(()),
    }
}
