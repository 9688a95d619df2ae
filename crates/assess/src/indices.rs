//! The paper's indices: Ivar (eq. 14), the ACF of the control errors, and SQR.

use crate::error::{Error, Result, check_finite, check_len};

/// The 97.5 % quantile of the standard normal distribution: the ACF band is ±1.96/√n.
pub const ACF_BAND_QUANTILE: f64 = 1.96;

/// The largest |value|, or 0 for an empty slice (NaN never wins: inputs are checked finite).
fn max_abs(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0f64, |m, v| m.max(v.abs()))
}

/// A variance as `scale² · reduced`, with `reduced` the population variance of the data
/// divided by `scale` (its largest |value|), so that neither underflows nor overflows: the
/// squares of data near 1e160 overflow and those of data near 1e-170 underflow, while the
/// reduced variance is at most 1 and is computed to the same relative accuracy whatever
/// the data's magnitude (division by a power of two would be exact; dividing by the
/// maximum itself adds one rounding per sample, a relative error of at most ε).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ScaledVariance {
    scale: f64,
    reduced: f64,
}

impl ScaledVariance {
    /// Two passes (mean, then squared deviations) over `values()` divided by their maximum
    /// modulus; `values` is called three times and must yield the same finite values.
    fn of<I: Iterator<Item = f64>>(values: impl Fn() -> I) -> Self {
        let scale = max_abs(values());
        let n = values().count();
        if scale == 0.0 || n == 0 {
            return Self {
                scale: 0.0,
                reduced: 0.0,
            };
        }
        let mean = values().map(|v| v / scale).sum::<f64>() / n as f64;
        let reduced = values()
            .map(|v| {
                let d = v / scale - mean;
                d * d
            })
            .sum::<f64>()
            / n as f64;
        Self { scale, reduced }
    }

    /// The variance itself, scale² · reduced (overflows to ∞ or underflows to 0 only when
    /// the variance is not representable).
    fn value(self) -> f64 {
        self.reduced * self.scale * self.scale
    }

    /// True when the signal is constant to rounding: its standard deviation is below
    /// machine epsilon times its largest |value| (the rounding of the reduced mean alone
    /// leaves deviations of that size in a constant signal that is not a power of two).
    fn is_constant(self) -> bool {
        self.reduced <= f64::EPSILON * f64::EPSILON
    }
}

/// The population variance (divided by n), in two passes, on the data divided by its
/// largest |value| so that the squares neither overflow nor underflow; 0 for an empty or
/// all-zero slice. The result itself is ∞ (or 0) only when the variance is beyond (or
/// below) the range of `f64`; the ratios [`variance_index`] forms never are.
pub fn population_variance(values: &[f64]) -> f64 {
    population_variance_of(|| values.iter().copied())
}

/// [`population_variance`] of the values an iterator yields (each call of `values` must
/// yield the same ones), for a signal that is not formed.
pub(crate) fn population_variance_of<I: Iterator<Item = f64>>(values: impl Fn() -> I) -> f64 {
    ScaledVariance::of(values).value()
}

/// The population variance of the control error `signal − set_point` (divided by n), as
/// [`population_variance`] computes it (two passes on scaled data), without forming the
/// error signal: the variances a report shows next to Ivar.
///
/// Fails when the lengths differ, a sample is not finite, or an error sample overflows
/// (two finite values of opposite sign near the largest `f64`).
pub fn control_error_variance(signal: &[f64], set_point: &[f64]) -> Result<f64> {
    check_len("signal", signal.len(), "set_point", set_point.len())?;
    check_finite("signal", signal)?;
    check_finite("set_point", set_point)?;
    Ok(error_variance("signal - set_point", signal, set_point)?.value())
}

/// The scaled variance of `signal − set_point`, checked for an overflowing difference.
fn error_variance(name: &'static str, signal: &[f64], set_point: &[f64]) -> Result<ScaledVariance> {
    let errors = || signal.iter().zip(set_point).map(|(s, r)| s - r);
    if let Some(sample) = errors().position(|e| !e.is_finite()) {
        return Err(Error::NonFinite {
            signal: name,
            sample,
            value: signal[sample] - set_point[sample],
        });
    }
    Ok(ScaledVariance::of(errors))
}

fn check_signals(
    set_point: &[f64],
    signals: &[(&'static str, &[f64])],
    min_samples: usize,
    purpose: &'static str,
) -> Result<()> {
    check_finite("set_point", set_point)?;
    for &(name, signal) in signals {
        check_len(name, signal.len(), "set_point", set_point.len())?;
        check_finite(name, signal)?;
    }
    if set_point.len() < min_samples {
        return Err(Error::TooFewSamples {
            purpose,
            required: min_samples,
            found: set_point.len(),
        });
    }
    Ok(())
}

fn difference(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// Ivar = var(y − r) / var(y0 − r) (eq. 14), with population variances (divided by n).
///
/// Ivar ≈ 1: the mismatch does not matter for control at this tuning; above 1 it degrades
/// the loop; below 1 it happens to help. The variances are formed on scaled data, so that
/// Ivar does not depend on the units of the signals (data times 1e160 or 1e-170 give the
/// Ivar of the data itself to rounding).
///
/// Fails with [`Error::ConstantSetPoint`] when the set-point does not change over the
/// record (regulation data: y0 − r then has no nominal excitation and Ivar is not
/// defined), with [`Error::ZeroVariance`] when y0 − r is constant to rounding, and with
/// [`Error::NonFiniteIndex`] when the ratio is beyond the range of `f64`.
pub fn variance_index(set_point: &[f64], output: &[f64], nominal_output: &[f64]) -> Result<f64> {
    check_signals(
        set_point,
        &[("output", output), ("nominal_output", nominal_output)],
        2,
        "Ivar",
    )?;
    require_changing_set_point(set_point)?;
    let nominal = error_variance("nominal_output - set_point", nominal_output, set_point)?;
    if nominal.is_constant() {
        return Err(Error::ZeroVariance {
            signal: "y0 - r",
            quantity: "Ivar",
            variance: nominal.value(),
        });
    }
    let measured = error_variance("output - set_point", output, set_point)?;
    // (s_m² v_m)/(s_n² v_n) = (v_m/v_n)·(s_m/s_n)²: no square of the data is formed.
    let ratio = measured.scale / nominal.scale;
    let ivar = measured.reduced / nominal.reduced * ratio * ratio;
    if !ivar.is_finite() {
        return Err(Error::NonFiniteIndex {
            quantity: "Ivar",
            value: ivar,
        });
    }
    Ok(ivar)
}

/// Fails with [`Error::ConstantSetPoint`] when every sample of the set-point is equal.
pub(crate) fn require_changing_set_point(set_point: &[f64]) -> Result<()> {
    match set_point.first() {
        Some(&first) if set_point.iter().all(|&r| r == first) => {
            Err(Error::ConstantSetPoint { value: first })
        }
        _ => Ok(()),
    }
}

/// The sample autocorrelation of a signal at lags 0..=max_lag, with its ±1.96/√n band.
///
/// The estimator is the usual biased one (as `statsmodels.tsa.acf`):
/// ρ(k) = Σ_{t<n−k} (x_t − x̄)(x_{t+k} − x̄) / Σ_t (x_t − x̄)², so ρ(0) = 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Autocorrelation {
    values: Vec<f64>,
    band: f64,
}

/// Samples per block of the ACF: 2 × 32 KiB, about what the first-level cache holds.
const ACF_BLOCK: usize = 4096;

/// A dot product with eight independent accumulators, so that it vectorises.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().sum::<f64>() + tail
}

impl Autocorrelation {
    /// The ACF of `signal` up to `max_lag`; needs more than `max_lag` samples and a
    /// signal that is not constant.
    pub fn new(signal: &[f64], max_lag: usize) -> Result<Self> {
        Self::segmented(signal, &[signal.len()], max_lag)
    }

    /// The pooled ACF of a record made of separate segments, concatenated in `signal`
    /// with the lengths `segment_lengths` (which must add up to its length).
    ///
    /// The segments share one mean (that of all pooled samples) and one denominator (the
    /// sum of squares of all pooled samples); the lag-k products are summed within each
    /// segment only, never across a boundary, since consecutive segments are not
    /// consecutive in time: ρ(k) = Σ_s Σ_{t<n_s−k} (x_{s,t} − x̄)(x_{s,t+k} − x̄) /
    /// Σ_s Σ_t (x_{s,t} − x̄)². This is the estimator of one long record with the
    /// cross-boundary products left out, so one segment gives [`Autocorrelation::new`]
    /// exactly; the band is ±1.96/√N with N the pooled number of samples.
    pub fn segmented(signal: &[f64], segment_lengths: &[usize], max_lag: usize) -> Result<Self> {
        check_finite("signal", signal)?;
        let n = signal.len();
        check_len(
            "sum of segment_lengths",
            segment_lengths.iter().sum(),
            "signal",
            n,
        )?;
        if n <= max_lag || n < 2 {
            return Err(Error::TooFewSamples {
                purpose: "the ACF up to the requested lag",
                required: (max_lag + 1).max(2),
                found: n,
            });
        }
        // Scaled by the largest |value| first, so that the products below neither overflow
        // nor underflow: the ACF is a ratio and does not depend on the scale.
        let scale = max_abs(signal.iter().copied());
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let m = signal.iter().map(|v| v / scale).sum::<f64>() / n as f64;
        let centred: Vec<f64> = signal.iter().map(|v| v / scale - m).collect();
        let mut sums = vec![0.0; max_lag + 1];
        let mut segment_start = 0;
        for &length in segment_lengths {
            let segment = &centred[segment_start..segment_start + length];
            segment_start += length;
            // All lags per block of samples, so each block is read from cache max_lag + 1
            // times instead of the whole signal from memory.
            for start in (0..length).step_by(ACF_BLOCK) {
                let end = (start + ACF_BLOCK).min(length);
                for (lag, sum) in sums.iter_mut().enumerate() {
                    let stop = end.min(length.saturating_sub(lag));
                    if stop > start {
                        *sum += dot(&segment[start..stop], &segment[start + lag..stop + lag]);
                    }
                }
            }
        }
        // The lag-0 sum is the denominator, so ρ(0) = 1 exactly.
        let denominator = sums[0];
        // Constant to rounding: a standard deviation below ε times the largest |value|.
        if denominator <= n as f64 * f64::EPSILON * f64::EPSILON {
            return Err(Error::ZeroVariance {
                signal: "signal",
                quantity: "the ACF",
                variance: denominator / n as f64 * scale * scale,
            });
        }
        let values = sums.iter().map(|s| s / denominator).collect();
        Ok(Self {
            values,
            band: ACF_BAND_QUANTILE / (n as f64).sqrt(),
        })
    }

    /// ρ(0), ρ(1), …, ρ(max_lag).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The half-width 1.96/√n of the band within which a white signal's ACF stays with
    /// 95 % probability at each lag.
    pub fn band(&self) -> f64 {
        self.band
    }

    /// The largest lag computed.
    pub fn max_lag(&self) -> usize {
        self.values.len() - 1
    }

    /// The first lag at which the ACF is negative (it starts at ρ(0) = 1), if any.
    pub fn first_sign_change(&self) -> Option<usize> {
        self.values.iter().position(|&v| v < 0.0)
    }

    /// The most negative value and its lag, if any value is negative.
    pub fn most_negative(&self) -> Option<(usize, f64)> {
        self.values
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, v)| v < 0.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// True when some lag has a value below −band: a significant negative correlation,
    /// the signature of an oscillation rather than of a slowly decaying error.
    pub fn has_significant_negative(&self) -> bool {
        self.values.iter().any(|&v| v < -self.band)
    }

    /// The number of lags (from 1) whose value lies outside ±band.
    pub fn n_lags_outside_band(&self) -> usize {
        self.values[1..]
            .iter()
            .filter(|v| v.abs() > self.band)
            .count()
    }
}

/// The ACF of the measured control error y − r up to `max_lag`.
pub fn control_error_acf(
    set_point: &[f64],
    output: &[f64],
    max_lag: usize,
) -> Result<Autocorrelation> {
    check_signals(set_point, &[("output", output)], 2, "the ACF")?;
    Autocorrelation::new(&difference(output, set_point), max_lag)
}

/// The squared residual against a base case, Σ and Σ/n (Table 5; the paper's eq. 18 is
/// missing from its text).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquaredResidual {
    /// Σ_k (y0(k) − y_base(k))².
    pub sum: f64,
    /// The sum divided by the number of samples.
    pub mean: f64,
    /// The number of samples.
    pub n_samples: usize,
}

/// SQR between a nominal-output estimate and the base case of the same tuning.
pub fn squared_residual(nominal_output: &[f64], base_output: &[f64]) -> Result<SquaredResidual> {
    check_finite("nominal_output", nominal_output)?;
    check_len(
        "base_output",
        base_output.len(),
        "nominal_output",
        nominal_output.len(),
    )?;
    check_finite("base_output", base_output)?;
    if nominal_output.is_empty() {
        return Err(Error::TooFewSamples {
            purpose: "SQR",
            required: 1,
            found: 0,
        });
    }
    let sum: f64 = nominal_output
        .iter()
        .zip(base_output)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    Ok(SquaredResidual {
        sum,
        mean: sum / nominal_output.len() as f64,
        n_samples: nominal_output.len(),
    })
}
