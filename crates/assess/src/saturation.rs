//! How often the MVs sat at their limits. The method assumes the unconstrained linear
//! law; while an MV is at a limit the loop runs open in that MV and y0, computed with the
//! applied inputs, is not the nominal loop's response there.

use crate::error::{Error, Result};

/// The relative tolerance, of a limit's span, within which an input counts as at it.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// The fraction of saturated samples above which a report warns.
pub const SATURATION_WARNING: f64 = 0.01;

/// The saturation of a record's inputs against their limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Saturation {
    /// The fraction of samples at which any MV is at or beyond one of its limits.
    pub any: f64,
    /// Per MV, the fraction of samples at or beyond one of its limits.
    pub per_input: Vec<f64>,
}

impl Saturation {
    /// Whether the fraction is above [`SATURATION_WARNING`].
    pub fn warrants_warning(&self) -> bool {
        self.any > SATURATION_WARNING
    }
}

/// The saturation of `inputs` (one slice per MV, as applied) against `u_min` and `u_max`
/// (one limit each per MV; ±∞ for none): a sample is at a limit when within
/// [`LIMIT_TOLERANCE`] of the span u_max − u_min (or of the limit's magnitude, for a
/// one-sided limit) or beyond it.
///
/// Fails when the counts differ, a limit is NaN, u_min > u_max, or an input is not
/// finite.
pub fn saturation(inputs: &[&[f64]], u_min: &[f64], u_max: &[f64]) -> Result<Saturation> {
    for (what, limits) in [("u_min", u_min), ("u_max", u_max)] {
        if limits.len() != inputs.len() {
            return Err(Error::ChannelCount {
                what,
                expected: inputs.len(),
                found: limits.len(),
                reason: "one limit per input",
            });
        }
    }
    crate::channels::check_finite_channels("input", inputs)?;
    let n = inputs.first().map_or(0, |c| c.len());
    crate::channels::check_channels("input", inputs, inputs.len(), "the inputs", n)?;
    let mut tolerances = Vec::with_capacity(inputs.len());
    for (&lo, &hi) in u_min.iter().zip(u_max) {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(Error::InvalidSetting {
                setting: "u_min/u_max",
                value: lo,
                requirement: "each u_min must be a number at most its u_max",
            });
        }
        let span = hi - lo;
        let scale = if span.is_finite() {
            span
        } else {
            // One-sided: the finite limit's magnitude (or 1 near zero).
            [lo, hi]
                .iter()
                .filter(|v| v.is_finite())
                .fold(1.0f64, |m, v| m.max(v.abs()))
        };
        tolerances.push(LIMIT_TOLERANCE * scale);
    }
    let at_limit =
        |j: usize, v: f64| v <= u_min[j] + tolerances[j] || v >= u_max[j] - tolerances[j];
    let mut per_input = vec![0usize; inputs.len()];
    let mut any = 0usize;
    for k in 0..n {
        let mut saturated = false;
        for (j, channel) in inputs.iter().enumerate() {
            if at_limit(j, channel[k]) {
                per_input[j] += 1;
                saturated = true;
            }
        }
        any += usize::from(saturated);
    }
    let fraction = |count: usize| if n == 0 { 0.0 } else { count as f64 / n as f64 };
    Ok(Saturation {
        any: fraction(any),
        per_input: per_input.into_iter().map(fraction).collect(),
    })
}
