//! The pipeline's one error type. A message says what failed and why; which input it
//! belongs to is [`Error::place`], so that a front end can name its file.

/// The input an error belongs to, so that a front end can name the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Place {
    /// The loop's description: the model, the controller, the settings.
    Config,
    /// The record: the signals and their segments.
    Data,
    /// The nominal closed-loop simulation an S0 is identified from.
    NominalSimulation,
    /// The base case of SQR.
    BaseCase,
}

/// Everything that can stop an assessment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A system of the loop's description is not usable (bad coefficients, improper).
    #[error("{what}: {source}")]
    Lti {
        /// Where it belongs.
        place: Place,
        /// Which system, for example `"[model] (the controller's model G0)"`.
        what: String,
        /// The reason from `nomsens-lti`.
        source: nomsens_lti::Error,
    },
    /// The controller cannot be built or its nominal loop is unusable.
    #[error("{what}: {source}")]
    Mpc {
        /// Where it belongs.
        place: Place,
        /// What was being built, for example `"[nominal.dmc]"`.
        what: String,
        /// The reason from `nomsens-mpc`.
        source: nomsens_mpc::Error,
    },
    /// A quantity of the assessment could not be computed.
    #[error("{what}: {source}")]
    Assess {
        /// Where the failing quantity comes from.
        place: Place,
        /// What was being computed.
        what: String,
        /// The reason from `nomsens-assess`.
        source: nomsens_assess::Error,
    },
    /// A value of the description or the settings is not acceptable.
    #[error("`{field}` {requirement}")]
    InvalidSetting {
        /// Where it belongs.
        place: Place,
        /// The key, dotted as a config spells it (`model.num`, `assess.acf_lags`).
        field: String,
        /// What is wrong and what is accepted.
        requirement: String,
    },
    /// The controller does not stabilise its own model: there is no S0.
    #[error(
        "the nominal loop of [nominal] source = \"{source_name}\" (the controller around its own model) is unstable: spectral radius {} ≥ 1; the controller does not stabilise its model, so S0 and y0 do not exist — check the model and the controller's tables",
        nomsens_lti::radius_text(*spectral_radius)
    )]
    UnstableNominalLoop {
        /// The `[nominal] source`.
        source_name: String,
        /// The closed loop's largest pole modulus.
        spectral_radius: f64,
    },
    /// A signal of the record does not fit the loop (channel count or length).
    #[error("{signal} {requirement}")]
    Shape {
        /// Where it belongs (the record, or the base case).
        place: Place,
        /// The signal, for example `"r"` or `"the base case"`.
        signal: String,
        /// What is wrong.
        requirement: String,
    },
    /// A sample is NaN or infinite.
    #[error(
        "{signal} has the non-finite value {value_text} at sample {sample} (counted from 0 in the record assessed)", value_text = nomsens_lti::number_text(*.value))]
    NonFinite {
        /// The signal's name.
        signal: String,
        /// The sample, from 0.
        sample: usize,
        /// The value.
        value: f64,
    },
    /// A sample is so large that its square, and so every variance, overflows.
    #[error(
        "{signal} is {value:e} at sample {sample} (counted from 0 in the record assessed); samples must lie within ±{:e}, so that their squares stay finite: rescale the column",
        crate::record::MAX_MAGNITUDE
    )]
    TooLarge {
        /// The signal's name.
        signal: String,
        /// The sample, from 0.
        sample: usize,
        /// The value.
        value: f64,
    },
    /// No segment is long enough.
    #[error(
        "{found} samples{}, but {purpose} needs at least {required}; lower acf_lags or select longer periods",
        if *segments > 1 { format!(" in the longest of {segments} segments") } else { String::new() }
    )]
    TooFewSamples {
        /// The record's segments.
        segments: usize,
        /// What needs them.
        purpose: String,
        /// The fewest samples needed.
        required: usize,
        /// The longest segment's samples.
        found: usize,
    },
}

impl Error {
    /// The input the error belongs to.
    pub fn place(&self) -> Place {
        match self {
            Self::Lti { place, .. }
            | Self::Mpc { place, .. }
            | Self::Assess { place, .. }
            | Self::InvalidSetting { place, .. }
            | Self::Shape { place, .. } => *place,
            Self::UnstableNominalLoop { .. } => Place::Config,
            Self::NonFinite { .. } | Self::TooLarge { .. } | Self::TooFewSamples { .. } => {
                Place::Data
            }
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A closure that wraps an `nomsens-assess` error with its place and what was computed.
pub(crate) fn assess_error(
    place: Place,
    what: &str,
) -> impl FnOnce(nomsens_assess::Error) -> Error {
    let what = what.to_string();
    move |source| Error::Assess {
        place,
        what,
        source,
    }
}

/// A closure that wraps an `nomsens-lti` error with its place and what was built.
pub(crate) fn lti_error(place: Place, what: &str) -> impl FnOnce(nomsens_lti::Error) -> Error {
    let what = what.to_string();
    move |source| Error::Lti {
        place,
        what,
        source,
    }
}

/// An invalid setting of the loop's description.
pub(crate) fn invalid(field: impl Into<String>, requirement: impl Into<String>) -> Error {
    Error::InvalidSetting {
        place: Place::Config,
        field: field.into(),
        requirement: requirement.into(),
    }
}
