//! The paper's indices: Ivar (eq. 14), the ACF of the control errors, and SQR.

use crate::error::{Error, Result, check_finite, check_len};

/// The 97.5 % quantile of the standard normal distribution: the ACF band is ±1.96/√n.
pub const ACF_BAND_QUANTILE: f64 = 1.96;

/// The mean of `values` (not empty).
fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The population variance (divided by n), in two passes for accuracy.
pub fn population_variance(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let m = mean(values);
    values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / values.len() as f64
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
/// the loop; below 1 it happens to help. Fails when y0 − r is constant.
pub fn variance_index(set_point: &[f64], output: &[f64], nominal_output: &[f64]) -> Result<f64> {
    check_signals(
        set_point,
        &[("output", output), ("nominal_output", nominal_output)],
        2,
        "Ivar",
    )?;
    let nominal_variance = population_variance(&difference(nominal_output, set_point));
    if nominal_variance <= f64::MIN_POSITIVE {
        return Err(Error::ZeroVariance {
            signal: "y0 - r",
            quantity: "Ivar",
            variance: nominal_variance,
        });
    }
    Ok(population_variance(&difference(output, set_point)) / nominal_variance)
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
        check_finite("signal", signal)?;
        let n = signal.len();
        if n <= max_lag || n < 2 {
            return Err(Error::TooFewSamples {
                purpose: "the ACF up to the requested lag",
                required: (max_lag + 1).max(2),
                found: n,
            });
        }
        let m = mean(signal);
        let centred: Vec<f64> = signal.iter().map(|v| v - m).collect();
        // All lags per block of samples, so each block is read from cache max_lag + 1
        // times instead of the whole signal from memory.
        let mut sums = vec![0.0; max_lag + 1];
        for start in (0..n).step_by(ACF_BLOCK) {
            let end = (start + ACF_BLOCK).min(n);
            for (lag, sum) in sums.iter_mut().enumerate() {
                let stop = end.min(n - lag);
                if stop > start {
                    *sum += dot(&centred[start..stop], &centred[start + lag..stop + lag]);
                }
            }
        }
        // The lag-0 sum is the denominator, so ρ(0) = 1 exactly.
        let denominator = sums[0];
        if denominator <= f64::MIN_POSITIVE {
            return Err(Error::ZeroVariance {
                signal: "signal",
                quantity: "the ACF",
                variance: denominator / n as f64,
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
