//! The crate's one error type.

/// What can go wrong while running a scenario.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A system could not be built or converted.
    #[error(transparent)]
    Lti(#[from] nomsens_lti::Error),
    /// The controller could not be built or the loop could not be simulated.
    #[error(transparent)]
    Mpc(#[from] nomsens_mpc::Error),
    /// The assessment failed.
    #[error(transparent)]
    Assess(#[from] nomsens_assess::Error),
    /// A scenario id that Table 3 does not have.
    #[error("unknown scenario {id:?}: Table 3 has BS, BF, M2S, M2F, M3S and M3F")]
    UnknownScenario {
        /// The id asked for.
        id: String,
    },
    /// A base case (BS, BF) was unstable, so the mismatch scenarios have no reference.
    #[error(
        "the base case {id} is unstable (spectral radius {}) under {convention}",
        nomsens_lti::radius_text(*spectral_radius)
    )]
    UnstableBase {
        /// The base scenario.
        id: &'static str,
        /// Its closed-loop spectral radius.
        spectral_radius: f64,
        /// The convention's name.
        convention: &'static str,
    },
    /// The calibration search found no move suppression with a stable loop for every
    /// scenario of the tuning.
    #[error(
        "calibration of the {tuning} tuning found no stable move suppression in [{low_text}, {high_text}]", low_text = nomsens_lti::number_text(*.low), high_text = nomsens_lti::number_text(*.high))]
    CalibrationFailed {
        /// The tuning's name.
        tuning: &'static str,
        /// The search interval.
        low: f64,
        /// The search interval.
        high: f64,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
