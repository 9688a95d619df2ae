//! The crate's one error type.

/// Everything that can go wrong when assessing a recorded loop.
///
/// Each variant names the offending signal, sample, setting or system, so that the
/// message can be acted on without reading the code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Two signals that must be equally long are not.
    #[error("{signal} has {found} samples, expected {expected} (the length of {reference})")]
    LengthMismatch {
        /// The signal whose length is wrong, for example `"output"`.
        signal: &'static str,
        /// The signal that fixes the length, for example `"set_point"`.
        reference: &'static str,
        /// The length required.
        expected: usize,
        /// The length found.
        found: usize,
    },
    /// A sample is NaN or infinite.
    #[error("{signal}[{sample}] is not finite ({value_text})", value_text = nomsens_lti::number_text(*.value))]
    NonFinite {
        /// The signal, for example `"input"`.
        signal: &'static str,
        /// The index of the first offending sample.
        sample: usize,
        /// The value found.
        value: f64,
    },
    /// A sample of one channel of a multivariable signal is NaN or infinite.
    #[error("{signal} {channel}[{sample}] is not finite ({value_text})", value_text = nomsens_lti::number_text(*.value))]
    NonFiniteChannel {
        /// The signal, for example `"output"`.
        signal: &'static str,
        /// The channel (CV or MV index, from 0).
        channel: usize,
        /// The index of the first offending sample.
        sample: usize,
        /// The value found.
        value: f64,
    },
    /// One channel of a multivariable signal is not as long as the record.
    #[error(
        "{signal} {channel} has {found} samples, expected {expected} (the length of set_point 0)"
    )]
    ChannelLength {
        /// The signal, for example `"input"`.
        signal: &'static str,
        /// The channel (from 0).
        channel: usize,
        /// The length required.
        expected: usize,
        /// The length found.
        found: usize,
    },
    /// A multivariable signal or system has the wrong number of channels.
    #[error("{what} has {found} channels, expected {expected} ({reason})")]
    ChannelCount {
        /// What has the wrong count, for example `"set_points"`.
        what: &'static str,
        /// The count required.
        expected: usize,
        /// The count found.
        found: usize,
        /// Where the expected count comes from, for example `"the model's outputs"`.
        reason: &'static str,
    },
    /// The record is too short for what was asked of it.
    #[error("{purpose} needs at least {required} samples, the record has {found}")]
    TooFewSamples {
        /// What needs the samples, for example `"the ACF up to lag 40"`.
        purpose: &'static str,
        /// The number of samples needed.
        required: usize,
        /// The number of samples available.
        found: usize,
    },
    /// A system that must be single-input single-output is not.
    #[error("{system} must be SISO, got {n_inputs} inputs and {n_outputs} outputs")]
    NotSiso {
        /// The system, for example `"nominal sensitivity"`.
        system: &'static str,
        /// Its number of inputs.
        n_inputs: usize,
        /// Its number of outputs.
        n_outputs: usize,
    },
    /// A system that must be square (as many inputs as outputs) is not.
    #[error("{system} must be square, got {n_inputs} inputs and {n_outputs} outputs")]
    NotSquare {
        /// The system, for example `"nominal sensitivity"`.
        system: &'static str,
        /// Its number of inputs.
        n_inputs: usize,
        /// Its number of outputs.
        n_outputs: usize,
    },
    /// A system that must be stable (all poles strictly inside the unit circle) is not.
    #[error(
        "the {system} is not stable: its spectral radius is {} (must be below 1); \
         filtering by it would diverge",
        nomsens_lti::radius_text(*spectral_radius)
    )]
    Unstable {
        /// The system, for example `"nominal sensitivity"`.
        system: &'static str,
        /// The largest pole modulus.
        spectral_radius: f64,
    },
    /// S0 does not vanish at z = 1 on an integrating CV: the loop does not remove a constant
    /// there, so the rate form S0·(1 − z⁻¹)⁻¹ the matched Ivar needs is not stable.
    #[error(
        "the nominal sensitivity does not vanish at z = 1 on integrating CV {channel} (its \
         column's DC gain is {}): a loop around an integrating CV removes a constant there, \
         so S0 and the model disagree",
        nomsens_lti::number_text(*dc_gain)
    )]
    NoIntegralAction {
        /// The CV (column of S0).
        channel: usize,
        /// The largest |S0_ik(1)| over the column's rows.
        dc_gain: f64,
    },
    /// Two systems or a system and a record that must share a sample time do not.
    #[error("sample times differ: the {left} has {left_time_text} s, the {right} has {right_time_text} s", left_time_text = nomsens_lti::number_text(*.left_time), right_time_text = nomsens_lti::number_text(*.right_time))]
    SampleTimeMismatch {
        /// The first system.
        left: &'static str,
        /// Its sample time in seconds.
        left_time: f64,
        /// The second system.
        right: &'static str,
        /// Its sample time in seconds.
        right_time: f64,
    },
    /// A signal whose variance is a denominator is constant.
    #[error("{signal} is constant (variance {variance_text}): {quantity} is undefined", variance_text = nomsens_lti::number_text(*.variance))]
    ZeroVariance {
        /// The constant signal, for example `"y0 - r"`.
        signal: &'static str,
        /// The quantity that cannot be formed, for example `"Ivar"`.
        quantity: &'static str,
        /// The variance found (zero, or denormal).
        variance: f64,
    },
    /// The set-point does not change over the record (regulation data): Ivar compares the
    /// responses to set-point changes and is not defined without any.
    #[error(
        "the set-point does not change over the record (every sample is {value_text}): Ivar is \
         not defined for regulation data",
        value_text = nomsens_lti::number_text(*.value)
    )]
    ConstantSetPoint {
        /// The set-point's one value.
        value: f64,
    },
    /// An index came out NaN or infinite (a ratio beyond the range of `f64`); it is never
    /// turned into a verdict.
    #[error("{quantity} is not finite ({value_text}): no verdict can be drawn from it", value_text = nomsens_lti::number_text(*.value))]
    NonFiniteIndex {
        /// The index, for example `"Ivar"`.
        quantity: &'static str,
        /// The value found.
        value: f64,
    },
    /// A diagnosis or method setting is out of range.
    #[error("setting {setting} = {value_text} is invalid: {requirement}", value_text = nomsens_lti::number_text(*.value))]
    InvalidSetting {
        /// The setting, for example `"ivar_upper"`.
        setting: &'static str,
        /// The value given.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// An error from the LTI layer (building, converting or simulating a system).
    #[error("LTI error: {0}")]
    Lti(#[from] nomsens_lti::Error),
    /// An error from system identification (orders, rank, OE convergence).
    #[error("identification error: {0}")]
    Ident(#[from] nomsens_ident::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that every sample is finite, naming the signal and the first bad sample.
pub(crate) fn check_finite(signal: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(sample) => Err(Error::NonFinite {
            signal,
            sample,
            value: values[sample],
        }),
        None => Ok(()),
    }
}

/// Checks that `signal` is as long as `reference`.
pub(crate) fn check_len(
    signal: &'static str,
    found: usize,
    reference: &'static str,
    expected: usize,
) -> Result<()> {
    if found == expected {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            signal,
            reference,
            expected,
            found,
        })
    }
}

/// Checks that two sample times are the same clock (equal to rounding).
pub(crate) fn check_same_sample_time(
    left: &'static str,
    left_time: f64,
    right: &'static str,
    right_time: f64,
) -> Result<()> {
    if (left_time - right_time).abs() <= 1e-12 * left_time.abs().max(right_time.abs()) {
        Ok(())
    } else {
        Err(Error::SampleTimeMismatch {
            left,
            left_time,
            right,
            right_time,
        })
    }
}
