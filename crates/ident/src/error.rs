//! The crate's one error type.

/// Everything that can go wrong when identifying a model.
///
/// Each variant carries the data a person needs to act on it: the signal and sample, the
/// orders, the rank found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input and output signals differ in length.
    #[error("u has {u_len} samples but y has {y_len}: the signals must be equally long")]
    LengthMismatch {
        /// Length of the input signal.
        u_len: usize,
        /// Length of the output signal.
        y_len: usize,
    },
    /// A sample is NaN or infinite.
    #[error("{signal}[{sample}] is not finite ({value_text})", value_text = nomsens_lti::number_text(*.value))]
    NonFinite {
        /// The signal, `"u"` or `"y"`.
        signal: &'static str,
        /// The index of the first offending sample.
        sample: usize,
        /// The value found.
        value: f64,
    },
    /// The sample time is not a positive finite number.
    #[error("sample time must be positive and finite, got {value_text}", value_text = nomsens_lti::number_text(*.value))]
    InvalidSampleTime {
        /// The value given.
        value: f64,
    },
    /// An order is outside its allowed range.
    #[error("invalid model orders: {field} = {value}: {reason}")]
    InvalidOrders {
        /// The order, for example `"nb"`.
        field: &'static str,
        /// The value given.
        value: usize,
        /// Why it is not allowed.
        reason: &'static str,
    },
    /// An option is outside its allowed range.
    #[error("invalid option {field} = {value_text}: {reason}", value_text = nomsens_lti::number_text(*.value))]
    InvalidOption {
        /// The option, for example `"tolerance"`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is not allowed.
        reason: &'static str,
    },
    /// There are not more usable regression rows than parameters.
    #[error(
        "too few samples: {n_samples} samples give {n_rows} regression rows for {n_parameters} \
         parameters (need more rows than parameters)"
    )]
    TooFewSamples {
        /// Samples in the data.
        n_samples: usize,
        /// Regression rows left after the initial samples that lack a full regressor.
        n_rows: usize,
        /// Parameters of the model.
        n_parameters: usize,
    },
    /// The input is zero throughout, so it excites nothing.
    #[error("the input u is constant ({value_text}) over all samples: it does not excite the model", value_text = nomsens_lti::number_text(*.value))]
    ConstantInput {
        /// The constant value.
        value: f64,
    },
    /// The regressor's numerical rank is below the number of parameters.
    #[error(
        "regressor rank {rank} < {n_parameters} parameters: the input does not excite the model \
         (relative tolerance {tolerance:e} on the pivoted R diagonal)"
    )]
    RankDeficient {
        /// Numerical rank found.
        rank: usize,
        /// Number of parameters.
        n_parameters: usize,
        /// The relative rank tolerance used.
        tolerance: f64,
    },
    /// The output-error iteration produced non-finite values (a diverging simulation).
    #[error("output-error iteration failed at iteration {iteration}: {reason}")]
    OeFailed {
        /// Iteration at which it failed.
        iteration: usize,
        /// What happened.
        reason: &'static str,
    },
    /// No candidate orders were given to an order selection.
    #[error("order selection needs at least one candidate")]
    NoCandidates,
    /// Every candidate of an order selection was rank-deficient, so none could be fitted.
    #[error(
        "none of the {n_candidates} candidate orders could be fitted; the first failed with: \
         {first}"
    )]
    NoCandidateFits {
        /// Number of candidates given.
        n_candidates: usize,
        /// The error of the first candidate given.
        first: Box<Error>,
    },
    /// An error from `nomsens-lti`, for example when building the model.
    #[error(transparent)]
    Lti(#[from] nomsens_lti::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
