//! The model error and the matched Ivar: the one place the pipeline calls
//! `nomsens_assess::mismatch_evidence_channels` and `localise_mismatch`.

use nomsens_assess::{
    ChannelEvidence, EvidenceSettings, Localisation, NominalModel, NominalSensitivity, Proposal,
    RecordedLoop,
};

use crate::error::{Place, Result, assess_error};
use crate::settings::Settings;

/// The evidence of every CV and where the mismatch sits.
#[derive(Debug, Clone, Default)]
pub(crate) struct Mismatch {
    /// The matched Ivar of each CV and the model-error estimate; `None` when no set-point
    /// moves or the estimate could not be formed.
    pub(crate) evidence: Option<ChannelEvidence>,
    /// The channels ranked.
    pub(crate) localisation: Option<Localisation>,
    /// Each channel's error in process terms.
    pub(crate) proposal: Option<Proposal>,
    /// Why the estimate could not be formed, when it could not.
    pub(crate) failure: Option<String>,
    /// The warnings of the estimate.
    pub(crate) warnings: Vec<String>,
}

/// The record as the estimator takes it: r, y and ŷ absolute, u and y0 in deviation
/// variables (each segment's operating point subtracted), one slice per channel.
pub(crate) struct EstimatorInput<'a> {
    pub(crate) set_points: Vec<&'a [f64]>,
    pub(crate) input_deviations: Vec<&'a [f64]>,
    /// d − d_offset per DV (none without DVs).
    pub(crate) disturbance_deviations: Vec<&'a [f64]>,
    pub(crate) outputs: Vec<&'a [f64]>,
    pub(crate) model_outputs: Vec<&'a [f64]>,
    pub(crate) nominal_deviations: Vec<&'a [f64]>,
    pub(crate) segment_lengths: &'a [usize],
}

/// The evidence settings of the product for `model` and `n` samples, with the settings'
/// overrides.
pub(crate) fn evidence_settings(
    model: &NominalModel,
    n: usize,
    settings: &Settings,
) -> Result<EvidenceSettings> {
    let defaults = EvidenceSettings::for_model(model, n)
        .map_err(assess_error(Place::Config, "the model's memory and delays"))?;
    let spec = settings.spec();
    Ok(EvidenceSettings {
        model_error_length: spec
            .model_error_length
            .unwrap_or(defaults.model_error_length),
        replicates: spec.bootstrap_replicates,
        confidence: spec.confidence,
        seed: spec.seed,
        ..defaults
    })
}

/// The replicates a replay twin is re-simulated under and the proposal's terms are fitted
/// to (at most the bootstrap's).
pub(crate) const TWIN_REPLICATES: usize = 200;

/// Estimates the model error, the matched Ivar of every CV, the localisation and the
/// proposal, when a set-point moves (`moving_set_points` > 0); the replicates' changes of
/// the estimate that a replay twin is re-simulated under (and the proposal's intervals
/// are formed from) are kept.
pub(crate) fn estimate(
    input: &EstimatorInput<'_>,
    model: &NominalModel,
    sensitivity: &NominalSensitivity,
    settings: &Settings,
    moving_set_points: usize,
) -> Result<Mismatch> {
    if moving_set_points == 0 {
        return Ok(Mismatch::default());
    }
    let n = input.set_points.first().map_or(0, |r| r.len());
    let mut evidence_settings = evidence_settings(model, n, settings)?;
    evidence_settings.kept_replicates = TWIN_REPLICATES.min(evidence_settings.replicates);
    let record = RecordedLoop::multivariable_with_outputs(
        &input.set_points,
        &input.input_deviations,
        &input.outputs,
        &input.model_outputs,
    )
    .and_then(|record| record.with_disturbances(&input.disturbance_deviations))
    .map_err(assess_error(Place::Data, "the record"))?;
    let mut mismatch = Mismatch::default();
    match nomsens_assess::mismatch_evidence_channels(
        &record,
        &input.nominal_deviations,
        input.segment_lengths,
        sensitivity,
        &evidence_settings,
    ) {
        Ok(evidence) => mismatch.evidence = Some(evidence),
        Err(error) => {
            mismatch.warnings.push(format!(
                "The model error could not be estimated ({error}): no matched Ivar and no localisation, so no verdict."
            ));
            mismatch.failure = Some(error.to_string());
            return Ok(mismatch);
        }
    }
    let estimate = mismatch.evidence.as_ref().map(ChannelEvidence::model_error);
    if let Some(estimate) = estimate {
        match nomsens_assess::localise_mismatch(estimate, model, moving_set_points) {
            Ok(localisation) => mismatch.localisation = Some(localisation),
            Err(error @ nomsens_assess::Error::NonFiniteIndex { .. }) => {
                mismatch.warnings.push(format!(
                    "The channels could not be scored ({error}): no localisation."
                ));
            }
            Err(error) => return Err(assess_error(Place::Config, "the localisation")(error)),
        }
        let proposed =
            nomsens_assess::propose_channels(estimate, model, settings.spec().confidence);
        match proposed {
            Ok(proposal) => mismatch.proposal = Some(proposal),
            Err(error) => mismatch.warnings.push(format!(
                "The channels' errors could not be put in process terms ({error}): no proposal."
            )),
        }
    }
    Ok(mismatch)
}
