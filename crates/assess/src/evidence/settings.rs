//! The evidence's settings and the product's rules for them.

use crate::error::{Error, Result};
use crate::systems::NominalModel;
/// The default seed of the bootstrap's generator.
pub const DEFAULT_SEED: u64 = 0x006e_6f6d_7365_6e73;

/// The fewest replicates a setting may ask for.
pub const MIN_REPLICATES: usize = 40;

/// The record's samples per parameter of the model error's row (each CV's FIR and tail
/// over every MV, and the constant): L_g is shortened to keep at least this many.
pub const SAMPLES_PER_PARAMETER: usize = 10;

/// The shortest L_g the record's length may impose.
pub(super) const MIN_MODEL_ERROR_LENGTH: usize = 4;

/// The most Laguerre functions a setting may ask for the model error's tail.
pub const MAX_TAIL_FUNCTIONS: usize = 12;

/// The highest order a setting may ask for the noise model.
pub const MAX_NOISE_ORDER: usize = 200;

/// The bounds of the default L_g, [`EvidenceSettings::model_error_length_for`], in samples.
pub const DEFAULT_MODEL_ERROR_LENGTH: (usize, usize) = (10, 60);

/// The samples the default FIR reaches beyond the model's largest delay
/// ([`EvidenceSettings::model_error_length_for`]): room for a longer dead time and the
/// sharp start of the error; the tail holds what follows.
pub const FIR_BEYOND_DELAY: usize = 14;

/// The Laguerre functions of the default tail ([`EvidenceSettings::for_model`]).
pub const DEFAULT_TAIL_FUNCTIONS: usize = 2;

/// The default highest order of the noise model.
pub const DEFAULT_NOISE_ORDER: usize = 24;

/// The set-points' lags of the first stage (lags 0..this), before its Laguerre forms.
pub const FIRST_STAGE_LAGS: usize = 10;

/// The numbers of the set-points' Laguerre forms the first stage chooses from by BIC.
pub const FIRST_STAGE_TAILS: [usize; 4] = [6, 12, 18, 24];

/// The folds of the first stage's cross-fitting: each sample's instrument comes from the
/// fit without the tenth of the record its neighbourhood was dealt to.
pub const FIRST_STAGE_FOLDS: usize = 10;

/// The horizon, in samples, over which [`EvidenceSettings::for_model`] looks for the
/// model's memory and delays.
pub const MEMORY_HORIZON: usize = 100_000;

/// How [`crate::mismatch_evidence`] estimates and bootstraps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvidenceSettings {
    /// L_g, the FIR length of the model error ΔG in samples (default 30): the delays and
    /// the sharp start of the error; the tail holds the rest.
    pub model_error_length: usize,
    /// K, the discrete Laguerre functions that hold ΔG's tail beyond the FIR's L_g lags
    /// (module documentation; 0, the default, for an FIR alone; at most
    /// [`MAX_TAIL_FUNCTIONS`]).
    pub tail_functions: usize,
    /// The Laguerre functions' pole a, in [0, 1): the tail's decay per sample (default 0;
    /// [`EvidenceSettings::for_model`] takes it from the model's memory).
    pub tail_pole: f64,
    /// The highest order of the autoregressive noise model that prefilters the equation
    /// (default [`DEFAULT_NOISE_ORDER`]; 0 for none; at most [`MAX_NOISE_ORDER`]).
    pub noise_order: usize,
    /// The refinements of the noise model and the estimate (default 2).
    pub refinements: usize,
    /// Bootstrap replicates (default 500; at least [`MIN_REPLICATES`]).
    pub replicates: usize,
    /// The interval's coverage (default 0.95; in (0.5, 1)).
    pub confidence: f64,
    /// The generator's seed (default [`DEFAULT_SEED`]).
    pub seed: u64,
    /// How many of the replicates keep their change of the model-error estimate, δ*, for
    /// a twin that re-simulates the loop under each ([`crate::ModelErrorEstimate::replicate_effect`];
    /// default 0, at most `replicates`).
    pub kept_replicates: usize,
}

impl Default for EvidenceSettings {
    fn default() -> Self {
        Self {
            model_error_length: 30,
            tail_functions: 0,
            tail_pole: 0.0,
            noise_order: DEFAULT_NOISE_ORDER,
            refinements: 2,
            replicates: 500,
            confidence: 0.95,
            seed: DEFAULT_SEED,
            kept_replicates: 0,
        }
    }
}

impl EvidenceSettings {
    /// The default L_g for a model of `memory` samples (its [`NominalModel::memory`] at
    /// 1 %) whose largest channel delay is `delay` samples: the smaller of memory + 5 and
    /// delay + [`FIR_BEYOND_DELAY`], within [`DEFAULT_MODEL_ERROR_LENGTH`].
    pub fn model_error_length_for(memory: usize, delay: usize) -> usize {
        (memory + 5)
            .min(delay + FIR_BEYOND_DELAY)
            .clamp(DEFAULT_MODEL_ERROR_LENGTH.0, DEFAULT_MODEL_ERROR_LENGTH.1)
    }

    /// The settings the product uses for `model` and a record of `n_samples` samples, the
    /// others at their defaults: L_g by [`EvidenceSettings::model_error_length_for`] and a
    /// tail of [`DEFAULT_TAIL_FUNCTIONS`] Laguerre functions whose pole
    /// a = 0.01^(1/memory) decays to 1 % over the model's memory. The memory and the delays
    /// are looked for within `n_samples` (at most [`MEMORY_HORIZON`]).
    pub fn for_model(model: &NominalModel, n_samples: usize) -> Result<Self> {
        let horizon = n_samples.clamp(1, MEMORY_HORIZON);
        let memory = model.memory(0.01, horizon)?;
        let delay = model.largest_delay(horizon)?;
        Ok(Self {
            model_error_length: Self::model_error_length_for(memory, delay),
            tail_functions: DEFAULT_TAIL_FUNCTIONS,
            tail_pole: 0.01f64.powf(1.0 / memory.max(1) as f64),
            ..Self::default()
        })
    }

    /// Checks the ranges stated on each field.
    pub fn validate(&self) -> Result<()> {
        let invalid = |setting, value: f64, requirement| {
            Err(Error::InvalidSetting {
                setting,
                value,
                requirement,
            })
        };
        if self.replicates < MIN_REPLICATES {
            return invalid("replicates", self.replicates as f64, "must be at least 40");
        }
        if self.kept_replicates > self.replicates {
            return invalid(
                "kept_replicates",
                self.kept_replicates as f64,
                "must be at most the replicates",
            );
        }
        if !(self.confidence > 0.5 && self.confidence < 1.0) {
            return invalid("confidence", self.confidence, "must lie in (0.5, 1)");
        }
        if self.model_error_length == 0 {
            return invalid("model_error_length", 0.0, "must be at least 1");
        }
        if self.tail_functions > MAX_TAIL_FUNCTIONS {
            return invalid(
                "tail_functions",
                self.tail_functions as f64,
                "must be at most 12",
            );
        }
        if !(self.tail_pole >= 0.0 && self.tail_pole < 1.0) {
            return invalid("tail_pole", self.tail_pole, "must lie in [0, 1)");
        }
        if self.noise_order > MAX_NOISE_ORDER {
            return invalid(
                "noise_order",
                self.noise_order as f64,
                "must be at most 200",
            );
        }
        Ok(())
    }
}
