//! The checks of a DMC's configuration and model, and the gain they lead to.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteTf, DiscreteTfm};

use crate::config::{Bounds, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};
use crate::dmc::{
    check_dead_time, check_horizons, poles_at_one, positive_weight, settling_horizon,
};
use crate::mimo_dmc::MAX_MIMO_CHANNELS;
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
/// dead time and integrators come before any settling computation is sized.
pub(crate) fn model_horizon(config: &MimoDmcConfig, model: &DiscreteTfm) -> Result<usize> {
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
            reaches[j] |= check_dead_time(element, p).is_ok();
            let n_integrators = poles_at_one(element.den());
            if n_integrators > 0 {
                return Err(at(i, j)(Error::IntegratingModel { n_integrators }));
            }
        }
    }
    if let Some(input) = reaches.iter().position(|&r| !r) {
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
