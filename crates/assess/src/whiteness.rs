//! The regulation check: are the controller's one-step prediction errors (innovations)
//! white? Defined where Ivar is not (a set-point that never moves), it is the Ljung–Box
//! portmanteau test on each CV's innovations.
//!
//! With a right model *and* a right disturbance model, the estimator's one-step
//! prediction errors are white; with either wrong, they are coloured. The test therefore
//! mixes model and disturbance-model errors: a rejection says that the pair is wrong, not
//! which of the two.

use crate::error::{Error, Result};
use crate::indices::Autocorrelation;

/// The Ljung–Box test of whiteness over lags 1..=h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LjungBox {
    /// Q = n(n + 2) Σ_{k=1}^{h} ρ_k² / (n − k).
    pub statistic: f64,
    /// The number of lags h (the χ² distribution's degrees of freedom).
    pub lags: usize,
    /// P(χ²_h ≥ Q): small values reject whiteness.
    pub p_value: f64,
}

/// The Ljung–Box test of `series` over lags 1..=`lags` (Ljung and Box, 1978), against
/// the χ² distribution with `lags` degrees of freedom.
///
/// A constant series (zero innovations: a perfect model without noise) has Q = 0 and
/// p = 1. Fails when the series is shorter than `lags` + 2 samples or has a non-finite
/// sample.
pub fn ljung_box(series: &[f64], lags: usize) -> Result<LjungBox> {
    ljung_box_segmented(series, &[series.len()], lags)
}

/// [`ljung_box`] of a series made of separate segments concatenated with the lengths
/// `segment_lengths`: Q = N(N + 2) Σ_{k=1}^{h} ρ_k² / (N − k) with ρ the pooled ACF
/// ([`Autocorrelation::segmented`]: lagged products within segments only) and N the pooled
/// number of samples. One segment is [`ljung_box`].
pub fn ljung_box_segmented(
    series: &[f64],
    segment_lengths: &[usize],
    lags: usize,
) -> Result<LjungBox> {
    if lags == 0 {
        return Err(Error::InvalidSetting {
            setting: "lags",
            value: 0.0,
            requirement: "must be at least 1",
        });
    }
    if series.len() > lags + 1 && series.iter().all(|v| *v == series[0]) {
        // A constant series is perfectly predictable: no autocorrelation to test, and
        // nothing to reject (a perfect model without noise leaves zero innovations).
        if series[0].is_finite() {
            return Ok(LjungBox {
                statistic: 0.0,
                lags,
                p_value: 1.0,
            });
        }
    }
    let acf = Autocorrelation::segmented(series, segment_lengths, lags)?;
    let n = series.len() as f64;
    let statistic = n
        * (n + 2.0)
        * acf.values()[1..]
            .iter()
            .enumerate()
            .map(|(k, rho)| rho * rho / (n - (k + 1) as f64))
            .sum::<f64>();
    Ok(LjungBox {
        statistic,
        lags,
        p_value: chi_square_survival(statistic, lags as f64),
    })
}

/// The one-step prediction errors of the output-bias predictor on a model residual
/// e = y − ŷ: the prediction of y(k) made at k − 1 is ŷ(k) + e(k − 1), so the
/// innovation is e(k) − e(k − 1) (the first sample has none and is dropped). This is
/// the estimator of DMC and of any controller that corrects its model by the last
/// measured output error.
pub fn bias_innovations(residual: &[f64]) -> Vec<f64> {
    residual.windows(2).map(|w| w[1] - w[0]).collect()
}

/// The one-step prediction errors of a filtered-bias predictor of gain `gain` in (0, 1]
/// on a model residual e = y − ŷ: the estimate d̂(k) = d̂(k − 1) + gain·(e(k) − d̂(k − 1))
/// starts at e(0), the prediction of y(k) made at k − 1 is ŷ(k) + d̂(k − 1), so the
/// innovation is e(k) − d̂(k − 1) (the first sample has none and is dropped). The gain 1 is
/// the output bias ([`bias_innovations`]).
pub fn filtered_bias_innovations(residual: &[f64], gain: f64) -> Vec<f64> {
    let Some((&first, rest)) = residual.split_first() else {
        return Vec::new();
    };
    let mut estimate = first;
    rest.iter()
        .map(|&e| {
            let innovation = e - estimate;
            estimate += gain * innovation;
            innovation
        })
        .collect()
}

/// The innovations of an estimator given as a filter (inputs [u; y] in deviation
/// variables, m + p; outputs the p innovations), run on the record from zero state:
/// one series per CV.
///
/// Fails when the filter's inputs are not m + p or its outputs not p, or a signal is not
/// finite.
pub fn filter_innovations(
    filter: &nomsens_lti::DiscreteSs,
    inputs: &[&[f64]],
    outputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>> {
    let (m, p) = (inputs.len(), outputs.len());
    if filter.n_inputs() != m + p || filter.n_outputs() != p {
        return Err(Error::ChannelCount {
            what: "innovation filter",
            expected: m + p,
            found: filter.n_inputs(),
            reason: "one input per MV and CV, one output per CV",
        });
    }
    let signals: Vec<&[f64]> = inputs.iter().chain(outputs).copied().collect();
    let n = outputs.first().map_or(0, |c| c.len());
    crate::channels::check_channels("innovation input", &signals, m + p, "the MVs and CVs", n)?;
    let mut innovations = vec![vec![0.0; n]; p];
    crate::channels::run_channels(
        &mut nomsens_lti::MimoSimulator::new(filter),
        &signals,
        &mut innovations,
        "innovation input",
        "innovation",
    )?;
    Ok(innovations)
}

/// P(χ²_ν ≥ x), the regularised upper incomplete gamma function Q(ν/2, x/2).
pub fn chi_square_survival(x: f64, dof: f64) -> f64 {
    if x.is_nan() || dof.is_nan() || dof <= 0.0 {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 1.0;
    }
    upper_regularised_gamma(0.5 * dof, 0.5 * x)
}

/// Q(a, x) = Γ(a, x)/Γ(a): the series of P(a, x) below x < a + 1, Lentz's continued
/// fraction of Q above (both converge fast there), each to a relative 1e-15.
fn upper_regularised_gamma(a: f64, x: f64) -> f64 {
    let log_prefactor = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * log_prefactor.exp()).max(0.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (log_prefactor.exp() * h).clamp(0.0, 1.0)
    }
}

/// ln Γ(a) for a > 0 by the Lanczos approximation (g = 7, nine coefficients), relative
/// error below 1e-15 over the range used here; reflection is not needed (a ≥ 1/2).
pub(crate) fn ln_gamma(a: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        // Γ(a)Γ(1 − a) = π / sin(πa).
        let pi = std::f64::consts::PI;
        return (pi / (pi * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let x = a - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (i, c) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}
