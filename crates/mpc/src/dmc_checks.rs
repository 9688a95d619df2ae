//! The checks of a DMC's configuration and model, and the gain they lead to.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteTf, DiscreteTfm};

use crate::config::{Bounds, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};
use crate::dmc::{
    MAX_CONTROL_HORIZON, MAX_MIMO_CHANNELS, MAX_MODEL_HORIZON, MAX_PREDICTION_HORIZON,
};
use crate::{Error, Result};

/// A measurement (or any per-sample signal of a step) has `expected` values, all finite.
#[inline]
pub(crate) fn check_measurement(
    field: &'static str,
    values: &[f64],
    expected: usize,
    step_idx: usize,
) -> Result<()> {
    if values.len() != expected {
        return Err(Error::LengthMismatch {
            field,
            expected,
            found: values.len(),
        });
    }
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(Error::NonFiniteSample {
            field,
            sample_idx: step_idx,
            value,
        }),
        None => Ok(()),
    }
}

pub(crate) fn is_zero(element: &DiscreteTf) -> bool {
    element.num().iter().all(|&c| c == 0.0)
}

pub(crate) fn validate(config: &MimoDmcConfig, ny: usize, nu: usize) -> Result<()> {
    check_horizons(
        config.prediction_horizon,
        config.control_horizon,
        config.model_horizon,
        &[
            ("n_outputs", ny, MAX_MIMO_CHANNELS),
            ("n_inputs", nu, MAX_MIMO_CHANNELS),
        ],
    )?;
    if config.cv_weights.len() != ny {
        return Err(Error::ShapeMismatch {
            field: "cv_weights",
            expected: (ny, 1),
            found: (config.cv_weights.len(), 1),
        });
    }
    if config.move_suppressions.len() != nu {
        return Err(Error::ShapeMismatch {
            field: "move_suppressions",
            expected: (nu, 1),
            found: (config.move_suppressions.len(), 1),
        });
    }
    for (field, weights) in [
        ("cv_weights", &config.cv_weights),
        ("move_suppressions", &config.move_suppressions),
    ] {
        if let Some(index) = weights.iter().position(|&w| !(w.is_finite() && w > 0.0)) {
            return Err(Error::InvalidChannelWeight {
                field,
                index,
                value: weights[index],
            });
        }
    }
    let tolerance = config.settling_tolerance;
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(Error::InvalidSettlingTolerance { value: tolerance });
    }
    if let MimoEstimator::FilteredBias { gains } = &config.estimator {
        if gains.len() != ny {
            return Err(Error::ShapeMismatch {
                field: "estimator.gains",
                expected: (ny, 1),
                found: (gains.len(), 1),
            });
        }
        if let Some(index) = gains
            .iter()
            .position(|&g| !(g.is_finite() && g > 0.0 && g <= 1.0))
        {
            return Err(Error::InvalidChannelEstimatorGain {
                index,
                value: gains[index],
            });
        }
    }
    if let Some(constraints) = &config.constraints {
        for (field, bounds, channels) in [
            ("constraints.input", &constraints.input, nu),
            ("constraints.rate", &constraints.rate, nu),
            ("constraints.output", &constraints.output, ny),
        ] {
            if bounds.len() != channels {
                return Err(Error::ShapeMismatch {
                    field,
                    expected: (channels, 1),
                    found: (bounds.len(), 1),
                });
            }
            for (index, b) in bounds.iter().enumerate() {
                if b.validate(field).is_err() {
                    return Err(Error::InvalidChannelBounds {
                        field,
                        index,
                        min: b.min,
                        max: b.max,
                    });
                }
            }
        }
        if constraints.output.iter().any(Bounds::is_bounded) {
            positive_weight(
                "constraints.output_slack_weight",
                constraints.output_slack_weight,
            )?;
        }
    }
    Ok(())
}

/// The model horizon over all channels, after checking every element; the checks on
/// dead time and integrators come before any settling computation is sized. The first
/// `manipulated` inputs are MVs, each of which must act within the prediction horizon;
/// the others are measured disturbances.
pub(crate) fn model_horizon(
    config: &MimoDmcConfig,
    model: &DiscreteTfm,
    manipulated: usize,
) -> Result<usize> {
    let (ny, nu) = model.shape();
    let p = config.prediction_horizon;
    let tolerance = config.settling_tolerance;
    let at = |output: usize, input: usize| {
        move |source: Error| Error::MimoChannel {
            output,
            input,
            source: Box::new(source),
        }
    };
    let mut reaches = vec![false; nu];
    for i in 0..ny {
        for j in 0..nu {
            let element = model.element(i, j);
            if !element.is_strictly_proper() {
                return Err(at(i, j)(Error::ModelNotStrictlyProper));
            }
            if is_zero(element) {
                continue;
            }
            reaches[j] |= acts_within(element, p);
            let n_integrators = element.poles_at_one();
            // An MV channel may integrate once (a level, DMC's ramp CV); a DV's may not.
            if n_integrators > usize::from(j < manipulated) {
                return Err(at(i, j)(Error::IntegratingModel { n_integrators }));
            }
            if n_integrators > 0 && config.estimator != crate::MimoEstimator::Bias {
                return Err(Error::IntegratingWithFilteredBias {
                    output: i,
                    input: j,
                });
            }
        }
    }
    if let Some(input) = reaches.iter().take(manipulated).position(|&r| !r) {
        return Err(Error::InputWithoutEffect {
            input,
            prediction_horizon: p,
        });
    }
    let mut required = 1;
    for i in 0..ny {
        for j in 0..nu {
            let element = model.element(i, j);
            if is_zero(element) {
                continue;
            }
            // An integrating channel settles in its rate: its impulse response.
            let rate = element.rate();
            let element = rate.as_ref().unwrap_or(element);
            let spectral_radius = element.spectral_radius().map_err(|e| at(i, j)(e.into()))?;
            if spectral_radius.is_nan() || spectral_radius >= 1.0 {
                return Err(at(i, j)(Error::UnstableModel { spectral_radius }));
            }
            let channel = settling_horizon(element, spectral_radius, tolerance)?;
            if let ModelHorizon::Fixed(n) = config.model_horizon
                && n < channel
            {
                return Err(at(i, j)(Error::ModelHorizonTooShort {
                    model_horizon: n,
                    required: channel,
                    tolerance,
                }));
            }
            required = required.max(channel);
        }
    }
    Ok(match config.model_horizon {
        ModelHorizon::Fixed(n) => n,
        ModelHorizon::Settled => required,
    })
}

pub(crate) fn effective_weights(config: &MimoDmcConfig) -> (Vec<f64>, Vec<f64>) {
    let apply = |w: &[f64]| -> Vec<f64> {
        match config.weight_convention {
            WeightConvention::Linear => w.to_vec(),
            WeightConvention::Squared => w.iter().map(|v| v * v).collect(),
        }
    };
    (apply(&config.cv_weights), apply(&config.move_suppressions))
}

/// The first nu rows of (AᵀQA + Λ)⁻¹AᵀQ, Q = diag(q) repeated over the horizon, Λ =
/// diag(λ) repeated over the moves; by Cholesky, since the Hessian is positive definite.
pub(crate) fn first_moves_gain(
    dynamic_matrix: &DMatrix<f64>,
    q: &[f64],
    lambda: &[f64],
    ny: usize,
    nu: usize,
) -> Result<DMatrix<f64>> {
    let out_of_range = || Error::WeightsOutOfRange {
        cv_weight_effective: q.iter().copied().fold(f64::NAN, f64::max),
        move_suppression_effective: lambda.iter().copied().fold(f64::NAN, f64::min),
    };
    if q.iter().chain(lambda).any(|&w| !(w.is_finite() && w > 0.0)) {
        return Err(out_of_range());
    }
    let mut weighted_t = dynamic_matrix.transpose();
    for (col, mut column) in weighted_t.column_iter_mut().enumerate() {
        column *= q[col % ny];
    }
    let mut hessian = &weighted_t * dynamic_matrix;
    for d in 0..hessian.nrows() {
        hessian[(d, d)] += lambda[d % nu];
    }
    if hessian.iter().any(|v| !v.is_finite()) {
        return Err(out_of_range());
    }
    let cholesky = hessian.cholesky().ok_or_else(out_of_range)?;
    let full_gain = cholesky.solve(&weighted_t);
    Ok(full_gain.rows(0, nu).into_owned())
}

/// A weight is positive and finite.
pub(crate) fn positive_weight(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidWeight { field, value })
    }
}

/// The horizon checks every DMC shares, in this order: none is zero, each (and each of the
/// `extra` sizes, as (field, value, limit)) is within its bound, and M ≤ P.
pub(crate) fn check_horizons(
    prediction_horizon: usize,
    control_horizon: usize,
    model_horizon: ModelHorizon,
    extra: &[(&'static str, usize, usize)],
) -> Result<()> {
    for (field, value) in [
        ("prediction_horizon", prediction_horizon),
        ("control_horizon", control_horizon),
    ] {
        if value == 0 {
            return Err(Error::ZeroHorizon { field });
        }
    }
    if model_horizon == ModelHorizon::Fixed(0) {
        return Err(Error::ZeroHorizon {
            field: "model_horizon",
        });
    }
    let fixed_model_horizon = match model_horizon {
        ModelHorizon::Fixed(n) => n,
        ModelHorizon::Settled => 0,
    };
    let bounds = [
        (
            "prediction_horizon",
            prediction_horizon,
            MAX_PREDICTION_HORIZON,
        ),
        ("control_horizon", control_horizon, MAX_CONTROL_HORIZON),
        ("model_horizon", fixed_model_horizon, MAX_MODEL_HORIZON),
    ];
    for &(field, value, limit) in bounds.iter().chain(extra) {
        if value > limit {
            return Err(Error::HorizonTooLarge {
                field,
                value,
                limit,
            });
        }
    }
    if control_horizon > prediction_horizon {
        return Err(Error::ControlHorizonExceedsPrediction {
            control_horizon,
            prediction_horizon,
        });
    }
    Ok(())
}

/// Whether a move of the model's input shows in its output within the prediction
/// horizon: its first non-zero Markov parameter comes at sample P or earlier. Works on the
/// coefficients alone, so a dead time of any length costs nothing.
pub(crate) fn acts_within(model: &DiscreteTf, prediction_horizon: usize) -> bool {
    // With a monic denominator the first non-zero impulse sample is at the index of the
    // first non-zero coefficient of the delayed numerator.
    model
        .num()
        .iter()
        .position(|&c| c != 0.0)
        .map(|lead| lead.saturating_add(model.delay()))
        .is_some_and(|first| first <= prediction_horizon)
}

/// The smallest N from which on |s_m − s_∞| ≤ tolerance·max|s| for all m.
///
/// The residual s_∞ − s_m of a stable model decays like ρ^m (times a polynomial in m for
/// repeated poles), so the step response is computed far enough that ρ^m has fallen a
/// further factor of 10⁻³ below the tolerance, and twice that for margin against the
/// polynomial factor; beyond that the residual cannot climb back above the tolerance.
pub(crate) fn settling_horizon(
    model: &DiscreteTf,
    spectral_radius: f64,
    tolerance: f64,
) -> Result<usize> {
    let transient = model.order() + model.delay() + 1;
    let decay = if spectral_radius > 0.0 {
        2.0 * ((tolerance * 1e-3).ln() / spectral_radius.ln()).ceil()
    } else {
        0.0
    };
    let horizon = transient as f64 + decay;
    if horizon > MAX_MODEL_HORIZON as f64 {
        return Err(Error::ModelTooSlow {
            limit: MAX_MODEL_HORIZON,
            tolerance,
        });
    }
    let horizon = horizon as usize;
    let step = model.step(horizon + 1);
    let final_value = model.dc_gain();
    let scale = step
        .iter()
        .fold(final_value.abs(), |acc, v| acc.max(v.abs()));
    let threshold = tolerance * scale;
    let last_unsettled = step
        .iter()
        .rposition(|&s| (s - final_value).abs() > threshold);
    let required = match last_unsettled {
        Some(idx) => idx + 1,
        None => 1,
    };
    Ok(required.max(1))
}

/// The step coefficients s_ij(0..=N) of every channel of `model` (N = `n`), channel
/// (i, j) at `(i·nu + j)·(N + 1) ..`; zero for a channel without effect.
pub(crate) fn step_table(model: &DiscreteTfm, n: usize) -> Vec<f64> {
    let (ny, nu) = model.shape();
    let mut table = vec![0.0; ny * nu * (n + 1)];
    for i in 0..ny {
        for j in 0..nu {
            let element = model.element(i, j);
            if !is_zero(element) {
                let start = (i * nu + j) * (n + 1);
                table[start..start + n + 1].copy_from_slice(&element.step(n + 1));
            }
        }
    }
    table
}
