//! The SISO spelling of the matched Ivar: the 1 × 1 case of
//! [`super::mismatch_evidence_channels`].

use super::{Evidence, EvidenceSettings, mismatch_evidence_channels};
use crate::error::{Error, Result, check_len};
use crate::indices::require_changing_set_point;
use crate::record::RecordedLoop;
use crate::systems::NominalSensitivity;

/// The matched Ivar of a SISO record (r, u, y, ŷ, y0) under the nominal sensitivity S0,
/// and its bootstrap interval (see the module documentation for the method and its
/// assumptions): [`mismatch_evidence_channels`] of the 1 × 1 loop.
/// The record may be made of segments concatenated with the lengths `segment_lengths`
/// (`&[n]` for one), each filtered from its own start as y0 was: no lag reaches across a
/// segment's edge.
/// The record's input must be in deviation variables (the operating point subtracted), as
/// the model saw it.
///
/// Fails when the lengths differ, a sample is not finite, the set-point does not change,
/// the record has fewer than [`super::SAMPLES_PER_PARAMETER`] samples per parameter (L_g at least
/// 4), y − r has no variance, or a setting is out of range.
pub fn mismatch_evidence(
    record: &RecordedLoop<'_>,
    nominal_output: &[f64],
    segment_lengths: &[usize],
    sensitivity: &NominalSensitivity,
    settings: &EvidenceSettings,
) -> Result<Evidence> {
    record.require_siso("the matched Ivar's record")?;
    check_len(
        "nominal_output",
        nominal_output.len(),
        "set_point",
        record.n_samples(),
    )?;
    require_changing_set_point(record.set_point())?;
    let channels = mismatch_evidence_channels(
        record,
        &[nominal_output],
        segment_lengths,
        sensitivity,
        settings,
    )?;
    channels.evidence[0].ok_or(Error::ZeroVariance {
        signal: "y - r",
        quantity: "the matched Ivar",
        variance: 0.0,
    })
}
