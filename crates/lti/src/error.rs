//! The crate's one error type.

/// Everything that can go wrong when building, converting or simulating a system.
///
/// Each variant names the offending field so that a message can be acted on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A coefficient vector is empty.
    #[error("{field} is empty: give at least one coefficient")]
    EmptyPolynomial {
        /// The field, for example `"den"`.
        field: &'static str,
    },
    /// A coefficient vector has only zeros.
    #[error("{field} is all zeros")]
    ZeroPolynomial {
        /// The field, for example `"den"`.
        field: &'static str,
    },
    /// The leading denominator coefficient is zero.
    #[error("{field}[0] is zero: the leading denominator coefficient must be non-zero")]
    LeadingZero {
        /// The field, for example `"den"`.
        field: &'static str,
    },
    /// A coefficient, matrix entry or signal sample is NaN or infinite.
    #[error("{field}[{index}] is not finite ({value_text})", value_text = crate::number_text(*.value))]
    NonFinite {
        /// The field, for example `"num"` or `"a"`.
        field: &'static str,
        /// The position of the value (column-major for matrices).
        index: usize,
        /// The value found.
        value: f64,
    },
    /// The numerator degree exceeds the denominator degree.
    #[error(
        "improper transfer function: numerator degree {num_degree} > denominator degree {den_degree}"
    )]
    Improper {
        /// Degree of the numerator.
        num_degree: usize,
        /// Degree of the denominator.
        den_degree: usize,
    },
    /// The sample time is not a positive finite number.
    #[error("sample time must be positive and finite, got {}", Short(*value))]
    InvalidSampleTime {
        /// The value given.
        value: f64,
    },
    /// The dead time is negative or not finite.
    #[error("dead time must be non-negative and finite, got {}", Short(*value))]
    InvalidDeadTime {
        /// The value given.
        value: f64,
    },
    /// A state-space matrix or a vector has the wrong shape.
    #[error("{field} has shape {found:?}, expected {expected:?}")]
    ShapeMismatch {
        /// The field, for example `"b"` or `"x0"`.
        field: &'static str,
        /// The shape required by the other fields (rows, columns).
        expected: (usize, usize),
        /// The shape given (rows, columns).
        found: (usize, usize),
    },
    /// Two signals that must be equally long are not.
    #[error("{field} has length {found}, expected {expected}")]
    LengthMismatch {
        /// The field, for example `"y"` or `"initial_state"`.
        field: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An operation on two discrete systems with different sample times.
    #[error("sample times differ: {} s and {} s", Short(*left), Short(*right))]
    SampleTimeMismatch {
        /// Sample time of the left operand.
        left: f64,
        /// Sample time of the right operand.
        right: f64,
    },
    /// A feedback loop whose algebraic loop has no solution (1 + G(∞)H(∞) = 0).
    #[error("ill-posed feedback: 1 + G·H has no direct term (algebraic loop with gain -1)")]
    IllPosedFeedback,
    /// A method that cannot represent a dead time that is not a multiple of the sample time.
    #[error(
        "{method} cannot represent a dead time of {} s at sample time {} s \
         (not a whole number of samples); use the ZOH method",
        Short(*dead_time),
        Short(*sample_time)
    )]
    FractionalDelay {
        /// The discretisation method.
        method: &'static str,
        /// The dead time in seconds.
        dead_time: f64,
        /// The sample time in seconds.
        sample_time: f64,
    },
    /// The operation is defined here for single-input single-output systems only.
    #[error("{operation} needs a SISO system, got {n_inputs} inputs and {n_outputs} outputs")]
    NotSiso {
        /// What was asked for.
        operation: &'static str,
        /// Number of inputs.
        n_inputs: usize,
        /// Number of outputs.
        n_outputs: usize,
    },
    /// A dead time longer than [`crate::MAX_DELAY_SAMPLES`] samples.
    #[error(
        "dead time of {} s is {samples} samples at sample time {} s, more than the {max} supported",
        Short(*dead_time),
        Short(*sample_time)
    )]
    DelayTooLong {
        /// The dead time in seconds.
        dead_time: f64,
        /// The sample time in seconds.
        sample_time: f64,
        /// The delay in samples (saturated).
        samples: usize,
        /// The limit.
        max: usize,
    },
    /// A discrete delay longer than [`crate::MAX_DELAY_SAMPLES`] samples.
    #[error("delay of {delay} samples is more than the {max} supported")]
    DelayTooLongSamples {
        /// The delay in samples.
        delay: usize,
        /// The limit.
        max: usize,
    },
    /// An order beyond what an operation accepts (see [`crate::MAX_DENSE_ORDER`] and
    /// [`crate::MAX_ROOT_ORDER`]).
    #[error("{operation} supports orders up to {max}, got {order}")]
    OrderTooHigh {
        /// What was asked for, for example `"a state-space realisation"`.
        operation: &'static str,
        /// The order (state dimension or polynomial degree, delay included where it counts).
        order: usize,
        /// The limit.
        max: usize,
    },
    /// A ZOH whose sample time is so short against the model's time constants that the
    /// discrete poles e^(p·ts) round to 1 in double precision: a stable model would come
    /// out marginally stable or unstable.
    #[error(
        "sample time {} s is too short for the model's time constants in double \
         precision (slowest {} s, fastest {} s): \
         the discrete poles e^(p·ts) round to 1 and the stable model would be called unstable",
        Short(*sample_time),
        Short(*slowest_time_constant),
        Short(*fastest_time_constant)
    )]
    SampleTimeTooShort {
        /// The sample time in seconds.
        sample_time: f64,
        /// 1/min|Re p| over the continuous poles, in seconds.
        slowest_time_constant: f64,
        /// 1/max|p| over the continuous poles, in seconds.
        fastest_time_constant: f64,
    },
    /// The eigenvalue iteration did not converge.
    #[error("eigenvalue computation of {field} did not converge")]
    EigenFailed {
        /// The matrix, for example `"a"` or `"den"`.
        field: &'static str,
    },
    /// Tustin's method needs `2/ts` not to be an eigenvalue of `A` (a pole at s = 2/ts).
    #[error("Tustin discretisation is singular: the system has a pole at s = 2/ts = {pole_text}", pole_text = crate::number_text(*.pole))]
    SingularTustin {
        /// The offending value 2/ts.
        pole: f64,
    },
    /// A sample of a multichannel signal is NaN or infinite.
    #[error("{field}: signal {signal} at sample {sample} is not finite ({value_text})", value_text = crate::number_text(*.value))]
    NonFiniteSample {
        /// The signal buffer, for example `"u"`.
        field: &'static str,
        /// The channel (input or output index, from 0).
        signal: usize,
        /// The sample index, from 0.
        sample: usize,
        /// The value found.
        value: f64,
    },
    /// A sample-major buffer whose length is not a whole number of samples.
    #[error("{field} has length {len}, not a multiple of its {channels} channels per sample")]
    RaggedSignal {
        /// The buffer, for example `"u"`.
        field: &'static str,
        /// The length given.
        len: usize,
        /// The channels per sample.
        channels: usize,
    },
    /// Two systems whose shapes (outputs × inputs) do not fit the interconnection.
    #[error(
        "{operation}: shapes {left:?} and {right:?} (outputs × inputs) do not fit: {requirement}"
    )]
    IncompatibleShapes {
        /// The interconnection, for example `"series"`.
        operation: &'static str,
        /// Shape of the left operand (`self`), (outputs, inputs).
        left: (usize, usize),
        /// Shape of the right operand, (outputs, inputs).
        right: (usize, usize),
        /// What the operation needs, in words.
        requirement: &'static str,
    },
    /// A steady-state gain asked of a system with a pole at the DC point (z = 1 in discrete,
    /// s = 0 in continuous time): an integrator, whose DC gain is infinite.
    #[error(
        "{operation}: pole at {pole} is the DC point {point_text} (an integrator): the DC gain is infinite", point_text = crate::number_text(*.point))]
    IntegratingSystem {
        /// What was asked for.
        operation: &'static str,
        /// The pole found at the DC point (within the tolerance stated in the method).
        pole: nalgebra::Complex<f64>,
        /// The DC point, 1 (discrete) or 0 (continuous).
        point: f64,
    },
    /// A frequency response evaluated on a pole: zI − A is singular there.
    #[error("the frequency response at ω = {frequency_text} rad per time unit lies on a pole", frequency_text = crate::number_text(*.frequency))]
    PoleAtFrequency {
        /// The frequency in rad per time unit.
        frequency: f64,
    },
    /// A transfer matrix with no rows or no columns.
    #[error("transfer matrix is empty ({n_outputs} × {n_inputs}): give at least one element")]
    EmptyTransferMatrix {
        /// Rows given.
        n_outputs: usize,
        /// Columns in the first row.
        n_inputs: usize,
    },
    /// A transfer matrix whose rows are not equally long.
    #[error("transfer matrix row {row} has {found} elements, expected {expected} (row 0's length)")]
    RaggedTransferMatrix {
        /// The offending row.
        row: usize,
        /// The length of row 0.
        expected: usize,
        /// The length of this row.
        found: usize,
    },
    /// An element of a transfer matrix is invalid, or an operation on it failed; `source`
    /// says what (for example [`Error::InvalidDeadTime`] or [`Error::Improper`]).
    #[error("element ({row}, {column}) of the transfer matrix: {source}")]
    InvalidElement {
        /// Output index (row), from 0.
        row: usize,
        /// Input index (column), from 0.
        column: usize,
        /// What is wrong with it.
        source: Box<Error>,
    },
    /// A discrete system with no continuous equivalent under the inverse zero-order hold.
    #[error("no continuous ZOH equivalent: {reason} (value {value_text})", value_text = crate::number_text(*.value))]
    NoContinuousEquivalent {
        /// Why, for example "pole on the negative real axis or at zero".
        reason: &'static str,
        /// The offending value (a pole's real part, a delay, …).
        value: f64,
    },
    /// A tolerance that is not a finite number in [0, 1).
    #[error("{field} must be finite and in [0, 1), got {value_text}", value_text = crate::number_text(*.value))]
    InvalidTolerance {
        /// The parameter, for example `"tol"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// An operation that needs a stable system (spectral radius below 1).
    #[error("{operation} needs a stable system, spectral radius is {}", radius_text(*spectral_radius))]
    NotStable {
        /// What was asked for, for example `"Hankel singular values"`.
        operation: &'static str,
        /// The spectral radius found (NaN when the Gramian iteration failed to converge).
        spectral_radius: f64,
    },
}

/// A number as a message shows it: as written for everyday magnitudes, in scientific
/// notation when that would take hundreds of digits (`5e-324`, not `0.000…005`), so that a
/// message stays one short line whatever the value.
struct Short(f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let magnitude = self.0.abs();
        if magnitude != 0.0 && magnitude.is_finite() && !(1e-6..1e16).contains(&magnitude) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that every value is finite, naming the field and index of the first that is not.
pub(crate) fn check_finite(field: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            field,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Validates a sample time.
pub(crate) fn check_sample_time(ts: f64) -> Result<f64> {
    if ts.is_finite() && ts > 0.0 {
        Ok(ts)
    } else {
        Err(Error::InvalidSampleTime { value: ts })
    }
}

/// A number as a message shows it: the shortest form that reads back, in exponent form
/// when it is very large or very small (`{}` of an f64 writes every digit of 2.2e-308 or
/// 1e300 out in full).
pub fn number_text(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-6..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A spectral radius (or any pole modulus) as a message shows it: to three decimals, with
/// its exact value when that rounds to 1 (0.9996 is not unstable), in exponent form when
/// it is large or not a number, so that a runaway loop's message stays one short line.
pub fn radius_text(x: f64) -> String {
    if x.is_nan() || x.abs() >= 1e6 {
        format!("{x:.3e}")
    } else if format!("{x:.3}") == "1.000" {
        format!("{x:.3} ({x})")
    } else {
        format!("{x:.3}")
    }
}
