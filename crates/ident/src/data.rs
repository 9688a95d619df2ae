//! Validated input–output data.

use crate::{Error, Result};

/// Equally long, finite input and output signals with their sample time.
///
/// The invariant (equal lengths, finite samples, positive sample time) is checked once in
/// [`IdData::new`], so that the estimators need not check it again.
#[derive(Debug, Clone, Copy)]
pub struct IdData<'a> {
    u: &'a [f64],
    y: &'a [f64],
    sample_time: f64,
}

impl<'a> IdData<'a> {
    /// Validates equal lengths, finite values and a positive sample time; errors name the
    /// signal and the sample.
    pub fn new(u: &'a [f64], y: &'a [f64], sample_time: f64) -> Result<Self> {
        if u.len() != y.len() {
            return Err(Error::LengthMismatch {
                u_len: u.len(),
                y_len: y.len(),
            });
        }
        check_finite("u", u)?;
        check_finite("y", y)?;
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(Error::InvalidSampleTime { value: sample_time });
        }
        Ok(Self { u, y, sample_time })
    }

    /// The input signal.
    pub fn u(&self) -> &'a [f64] {
        self.u
    }

    /// The output signal.
    pub fn y(&self) -> &'a [f64] {
        self.y
    }

    /// Sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.sample_time
    }

    /// Number of samples.
    pub fn n_samples(&self) -> usize {
        self.u.len()
    }

    /// Fails with [`Error::ConstantInput`] when every input sample is zero.
    ///
    /// A constant non-zero input is a step from the zero initial state the models assume
    /// (the textbook experiment for T0), so it is accepted; whether it excites the chosen
    /// orders is for the rank test to say.
    pub(crate) fn check_input_varies(&self) -> Result<()> {
        if !self.u.is_empty() && self.u.iter().all(|&v| v == 0.0) {
            return Err(Error::ConstantInput { value: 0.0 });
        }
        Ok(())
    }
}

fn check_finite(signal: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(sample) => Err(Error::NonFinite {
            signal,
            sample,
            value: values[sample],
        }),
        None => Ok(()),
    }
}
