//! Which channel (CV i, MV j) of a multivariable model carries the mismatch.
//!
//! The model error ΔG is the one [`crate::mismatch_evidence_channels`] estimates for the
//! matched Ivar: for each CV, an FIR of every MV's lags (and, with the product's settings,
//! [`crate::EvidenceSettings::for_model`], a tail of Laguerre functions beyond it) fitted
//! to the residual e_i = y_i − ŷ_i by refined instrumental variables, the instruments the
//! MVs' set-point-driven parts (driven by the set-points only).
//!
//! # The ranking: harm to control
//! Channels are ranked by the harm their estimated error does to control
//! ([`crate::ModelErrorEstimate::harm`]): the matched Ivar the channel's error alone would
//! give, on the CV where it is furthest from one, V_c(ĝ − ĝ_ij)/V_c(ĝ), both variances of
//! CV c's nominal control error a_c − Φ_c·g (the quadratic form of the matched Ivar), the
//! numerator with every *other* channel's estimated error removed. A channel whose error is
//! estimation noise gives about one, whatever its gain; the mismatched channel gives about
//! the matched Ivar its error causes. A dead-time error, whose step-response error is short
//! next to the model's step response, is ranked by the harm it does, not by its size.
//!
//! # The size of the error
//! Beside the harm, each channel is scored by the size of its estimated error, with the
//! estimation noise's share removed, relative to the model's own channel (it breaks ties,
//! and says how large the error is),
//!
//! score_ij = √max(0, ‖Δŝ_ij‖₂² − tr Cov(Δŝ_ij)) / max(‖s0_ij‖₂, 0.1·max_j′ ‖s0_ij′‖₂),
//!
//! the ℓ2 norms over the estimate's window W ([`crate::ModelErrorEstimate::length`]: L_g
//! samples for an FIR alone, longer with a tail) of the step responses, Δŝ of the
//! estimated error and s0 of the model: the set-points identify the low-frequency part of
//! ΔG (gain, time constant, delay) well, while single FIR coefficients of collinear lags
//! are noisy, so the impulse responses' norms would rank the noise. The floor keeps a
//! channel that the model says is absent (s0_ij = 0) comparable with the CV's other
//! channels. Channels are ranked by score, largest first.
//!
//! # The noise's share
//! Δŝ_ij = T·ĝ_ij, T the running sum over the lags, is linear in the estimate, so its
//! squared norm is biased upward by the noise: E‖Δŝ_ij‖² = ‖Δs_ij‖² + tr Cov(Δŝ_ij). The
//! covariance is the one the block bootstrap of [`crate::mismatch_evidence_channels`]
//! gives for the estimate ĝ_i of CV i: the mean of δ*·δ*ᵀ over the replicates' changes δ*
//! of the parameters, each the estimator's map applied to the resampled blocks of its
//! estimating equations ([`crate::ModelErrorEstimate::step_noise_variance`]). Subtracting its trace makes the
//! squared norm unbiased up to the covariance's own error; a channel whose estimate is no
//! larger than its noise scores zero. Without it a channel of small gain, whose floored
//! norm divides the noise of every channel of its CV alike, could outrank the mismatched
//! one when the loop barely feels the mismatch. [`ChannelScore::noise_norm`] reports
//! √tr Cov(Δŝ_ij).
//!
//! # Closed loop, and when channels cannot be told apart
//! Least squares of e on u is biased in closed loop (u reacts to the disturbances in e);
//! the instruments remove that bias, not the FIR's truncation of a slow ΔG. A time
//! constant error leaves a tail beyond L_g, which shrinks that channel's score, and where
//! the MVs' set-point-driven parts are correlated part of it shows in the CV's other
//! channels beyond their noise: with an FIR alone, the multivariable study of
//! `nomsens-scenarios` ranks the small-gain y1 ← u2 of the Shell 3 × 3 first for a doubled
//! time constant of y1 ← u1 under DMC at the fast tuning (in a real loop that rings, at
//! spectral radius 0.993). The product's settings add one Laguerre function beyond the FIR
//! per channel ([`crate::EvidenceSettings::for_model`]), which holds that tail and names
//! y1 ← u1. The set-points are the only excitation the
//! instruments see: with fewer set-points moving than MVs, or with set-points that moved
//! the MVs together, the channels of one CV are not identifiable separately. That is
//! reported as [`Localisation::input_condition`] (the condition number of the MVs'
//! set-point-driven parts' correlation) and [`Localisation::separable`] (below
//! [`SEPARABILITY_LIMIT`]).

use crate::error::{Error, Result};
use crate::evidence::ModelErrorEstimate;
use crate::systems::NominalModel;

/// The variance inflation above which the data are said not to separate channels: a
/// canonical correlation of one MV's set-point-driven part with the others' above
/// 0.99995. The canonical correlation of two blocks of L_g lags is high even for
/// separable data (the largest over all pairs of filters): on the Wood–Berry column
/// under DMC with independent set-point steps on both CVs it gives 1e2–1e3, with one
/// set-point moving 5e6.
pub const SEPARABILITY_LIMIT: f64 = 1e4;

/// One channel's score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelScore {
    /// The CV (output) index, from 0.
    pub output: usize,
    /// The input index, from 0: the MVs, then the DVs (measured disturbances), if any.
    pub input: usize,
    /// √max(0, ‖Δŝ_ij‖₂² − tr Cov(Δŝ_ij)) over the floored ‖s0_ij‖₂ (module
    /// documentation).
    pub score: f64,
    /// ‖Δŝ_ij‖₂, the estimated error's step response over the estimate's window W, in the record's
    /// units.
    pub mismatch_norm: f64,
    /// √tr Cov(Δŝ_ij), what the estimation noise alone is expected to give ‖Δŝ_ij‖₂
    /// (its root mean square over the bootstrap), in the same units; see
    /// [`crate::ModelErrorEstimate::step_noise_variance`].
    pub noise_norm: f64,
    /// ‖s0_ij‖₂, the model's step response over the same window.
    pub model_norm: f64,
    /// The matched Ivar this channel's estimated error alone would give
    /// ([`crate::ModelErrorEstimate::harm`]): what ranks the channels.
    pub harm: f64,
}

/// The channels ranked by harm, and whether the data separate them.
#[derive(Debug, Clone, PartialEq)]
pub struct Localisation {
    channels: Vec<ChannelScore>,
    input_condition: f64,
    moving_set_points: usize,
    n_inputs: usize,
}

impl Localisation {
    /// Every channel, the most harmful first (|ln harm|, then score).
    pub fn channels(&self) -> &[ChannelScore] {
        &self.channels
    }
    /// The most harmful channel.
    pub fn first(&self) -> ChannelScore {
        self.channels[0]
    }
    /// The variance inflation of the worst-separated MV (1 for one MV; infinite when the
    /// MVs moved as one); see [`crate::ModelErrorEstimate::input_condition`].
    pub fn input_condition(&self) -> f64 {
        self.input_condition
    }
    /// How many set-points change over the record: the independent excitations.
    pub fn moving_set_points(&self) -> usize {
        self.moving_set_points
    }
    /// Whether the data can tell one CV's channels apart: at least as many moving
    /// set-points as MVs, and [`Localisation::input_condition`] below
    /// [`SEPARABILITY_LIMIT`].
    pub fn separable(&self) -> bool {
        self.moving_set_points >= self.n_inputs && self.input_condition < SEPARABILITY_LIMIT
    }
}

/// Scores and ranks the channels of `model` by the estimated model error (module
/// documentation).
///
/// Fails when the estimate's shape is not the model's, and with [`Error::NonFiniteIndex`]
/// when a score is beyond the range of `f64` (an estimate of signals near its ends).
/// `moving_set_points` is how many set-points change over the record.
pub fn localise_mismatch(
    estimate: &ModelErrorEstimate,
    model: &NominalModel,
    moving_set_points: usize,
) -> Result<Localisation> {
    let (p, m) = (model.n_outputs(), model.n_inputs());
    check_shape(estimate, model)?;
    // Step responses over the estimate's window: the set-points identify the low-frequency
    // part of ΔG (its gain, its time constant, its delay) far better than individual FIR
    // coefficients, which collinear lags make noisy; their sum over a step is what an
    // engineer calls the channel's error.
    let length = estimate.length();
    let model_norms = step_norms(model, length)?;
    let mut channels = Vec::with_capacity(p * m);
    for i in 0..p {
        let row_largest = (0..m).fold(0.0f64, |a, j| a.max(model_norms[i * m + j]));
        for j in 0..m {
            let mismatch_norm = l2_norm(estimate.impulse(i, j).iter().scan(0.0, |step, v| {
                *step += v;
                Some(*step)
            }));
            let noise_norm = estimate.step_noise_variance(i, j).max(0.0).sqrt();
            // √(‖Δŝ‖² − tr Cov), formed from the ratio so that no square overflows.
            let debiased_norm = if mismatch_norm > noise_norm {
                let ratio = noise_norm / mismatch_norm;
                mismatch_norm * (1.0 - ratio * ratio).sqrt()
            } else {
                0.0
            };
            let model_norm = model_norms[i * m + j];
            let floor = model_norm.max(0.1 * row_largest);
            let score = if floor > 0.0 {
                debiased_norm / floor
            } else {
                debiased_norm
            };
            channels.push(ChannelScore {
                output: i,
                input: j,
                score,
                mismatch_norm,
                noise_norm,
                model_norm,
                harm: estimate.harm(i, j),
            });
        }
    }
    // Scores of an estimate near the ends of f64's range can overflow; they rank nothing.
    for c in &channels {
        for (quantity, value) in [
            ("a channel's score", c.score),
            ("a channel's estimation noise", c.noise_norm),
        ] {
            if !value.is_finite() {
                return Err(Error::NonFiniteIndex { quantity, value });
            }
        }
    }
    // By the harm to control, |ln harm| (an error that helps as far as one that degrades),
    // the size of the error breaking ties.
    channels.sort_by(|a, b| {
        (b.harm.ln().abs())
            .total_cmp(&a.harm.ln().abs())
            .then(b.score.total_cmp(&a.score))
    });
    Ok(Localisation {
        channels,
        input_condition: estimate.input_condition(),
        moving_set_points,
        // The DVs excite their own channels; the MVs need the set-points'.
        n_inputs: m - estimate.n_disturbances(),
    })
}

/// Fails unless `estimate` has one channel per channel of `model`.
pub(crate) fn check_shape(estimate: &ModelErrorEstimate, model: &NominalModel) -> Result<()> {
    let (p, m) = (model.n_outputs(), model.n_inputs());
    if (estimate.n_outputs(), estimate.n_inputs()) != (p, m) {
        return Err(Error::ChannelCount {
            what: "model-error estimate",
            expected: p * m,
            found: estimate.n_outputs() * estimate.n_inputs(),
            reason: "one estimate per channel of the model",
        });
    }
    Ok(())
}

/// ‖s0_ij‖₂ of G0's step response over samples 1..=`length`, channel (i, j) at i·m + j.
fn step_norms(model: &NominalModel, length: usize) -> Result<Vec<f64>> {
    let (p, m) = (model.n_outputs(), model.n_inputs());
    let mut norms = vec![0.0; p * m];
    for j in 0..m {
        let mut step = vec![vec![0.0; length + 1]; m];
        step[j].fill(1.0);
        let inputs: Vec<&[f64]> = step.iter().map(Vec::as_slice).collect();
        let response = model.simulate_channels(&inputs)?;
        for (i, r) in response.iter().enumerate() {
            norms[i * m + j] = l2_norm(r[1..].iter().copied());
        }
    }
    Ok(norms)
}

/// ‖v‖₂ without overflow or underflow of the squares: scaled by the largest magnitude.
fn l2_norm(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let largest = values.clone().fold(0.0f64, |a, v| a.max(v.abs()));
    if largest == 0.0 || !largest.is_finite() {
        return largest;
    }
    largest * values.map(|v| (v / largest).powi(2)).sum::<f64>().sqrt()
}
