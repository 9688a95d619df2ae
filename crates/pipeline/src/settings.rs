//! The assessment's settings: plain [`SettingsSpec`] in, validated [`Settings`] out.

use crate::error::{Result, invalid};

/// The largest number of ACF lags: the ACF costs n·lags, and oscillation shows within a
/// few settling times, far below this.
pub const MAX_ACF_LAGS: usize = 5000;

/// The longest model-error FIR the matched Ivar may be given: it sizes about 2·L
/// regressors and instruments, whose cross products cost (2·L)² per sample.
pub const MAX_MODEL_ERROR_LENGTH: usize = 1000;

/// The most bootstrap replicates: each costs a pass over the record.
pub const MAX_REPLICATES: usize = 10_000;

/// The settings as given (a config's `[assess]` table, or keyword arguments).
#[derive(Debug, Clone, PartialEq)]
pub struct SettingsSpec {
    /// The ACFs' largest lag (1..=[`MAX_ACF_LAGS`]).
    pub acf_lags: usize,
    /// The whole interval of the matched Ivar below this: the mismatch helps (in (0, 1]).
    pub ivar_lower: f64,
    /// The whole interval above this: the mismatch degrades control (at least 1).
    pub ivar_upper: f64,
    /// L_g, the model error's FIR length in samples; `None`: the product's rule
    /// (`nomsens_assess::EvidenceSettings::for_model`).
    pub model_error_length: Option<usize>,
    /// Bootstrap replicates of the interval.
    pub bootstrap_replicates: usize,
    /// The interval's coverage, in (0.5, 1).
    pub confidence: f64,
    /// The bootstrap generator's seed.
    pub seed: u64,
}

impl Default for SettingsSpec {
    /// The defaults of a config's `[assess]` table.
    fn default() -> Self {
        let evidence = nomsens_assess::EvidenceSettings::default();
        Self {
            acf_lags: 30,
            ivar_lower: 0.95,
            ivar_upper: 1.05,
            model_error_length: None,
            bootstrap_replicates: evidence.replicates,
            confidence: evidence.confidence,
            seed: nomsens_assess::DEFAULT_SEED,
        }
    }
}

/// Validated settings: every range of [`SettingsSpec`] checked; the default is
/// [`SettingsSpec`]'s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Settings {
    spec: SettingsSpec,
}

impl Settings {
    /// Checks every range; an error names the `[assess]` key.
    pub fn new(spec: SettingsSpec) -> Result<Self> {
        let field = |key: &str| format!("assess.{key}");
        if !(1..=MAX_ACF_LAGS).contains(&spec.acf_lags) {
            return Err(invalid(
                field("acf_lags"),
                format!(
                    "must be between 1 and {MAX_ACF_LAGS}, got {}",
                    spec.acf_lags
                ),
            ));
        }
        if !(spec.ivar_lower > 0.0 && spec.ivar_lower <= 1.0) {
            return Err(invalid(
                field("ivar_lower"),
                format!(
                    "must be in (0, 1], got {}",
                    nomsens_lti::number_text(spec.ivar_lower)
                ),
            ));
        }
        if !(spec.ivar_upper.is_finite() && spec.ivar_upper >= 1.0) {
            return Err(invalid(
                field("ivar_upper"),
                format!(
                    "must be at least 1, got {}",
                    nomsens_lti::number_text(spec.ivar_upper)
                ),
            ));
        }
        if let Some(length) = spec.model_error_length
            && !(1..=MAX_MODEL_ERROR_LENGTH).contains(&length)
        {
            return Err(invalid(
                field("model_error_length"),
                format!("must be between 1 and {MAX_MODEL_ERROR_LENGTH} samples, got {length}"),
            ));
        }
        let min = nomsens_assess::MIN_REPLICATES;
        if !(min..=MAX_REPLICATES).contains(&spec.bootstrap_replicates) {
            return Err(invalid(
                field("bootstrap_replicates"),
                format!(
                    "must be between {min} and {MAX_REPLICATES}, got {}",
                    spec.bootstrap_replicates
                ),
            ));
        }
        if !(spec.confidence > 0.5 && spec.confidence < 1.0) {
            return Err(invalid(
                field("confidence"),
                format!(
                    "must lie in (0.5, 1), got {}",
                    nomsens_lti::number_text(spec.confidence)
                ),
            ));
        }
        Ok(Self { spec })
    }

    /// The settings as given.
    pub fn spec(&self) -> &SettingsSpec {
        &self.spec
    }

    /// The ACFs' largest lag.
    pub fn acf_lags(&self) -> usize {
        self.spec.acf_lags
    }

    /// The fewest samples a segment needs: the ACF at lag L averages n − L products, and
    /// past n/4 it says little (Box and Jenkins' rule), and it costs n·L.
    pub fn minimum_segment_length(&self) -> usize {
        self.spec
            .acf_lags
            .saturating_mul(4)
            .max(nomsens_assess::MIN_SAMPLES)
    }
}
