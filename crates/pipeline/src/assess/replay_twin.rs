//! The replay twin of a loop whose controller holds limits of its own or keeps CVs in
//! zones (module `twin`), joined to the second half: its inputs from the record, and the
//! zone CVs' diagnoses from its violations.

use std::borrow::Cow;

use nomsens_assess::{Diagnosis, DiagnosisSettings};

use crate::error::{Place, Result, assess_error};
use crate::mismatch::Mismatch;
use crate::record::ranges;
use crate::replay::SegmentZones;
use crate::twin::TwinOutcome;

use super::Prepared;

impl Prepared<'_> {
    /// The replay twin's outcome, when the controller holds limits of its own or a CV is
    /// zone-controlled (`u_dev`: G0's inputs less their operating point); a twin that
    /// cannot run is a warning in `mismatch` and `None`.
    ///
    /// # Errors
    /// G0's realisation for the twin failing.
    pub(super) fn replay_twin(
        &self,
        mismatch: &mut Mismatch,
        u_dev: &[&[f64]],
    ) -> Result<Option<TwinOutcome>> {
        let s = &self.signals;
        let lengths = &s.segment_lengths;
        let (p, m) = (s.outputs.len(), s.inputs.len());
        let zoned = self.zones.iter().any(Option::is_some);
        // A controller that holds limits of its own, or keeps CVs in zones, is compared
        // with its replay twin.
        Ok(match self.system.nominal.controller() {
            Some(controller) if controller.is_constrained() || zoned => {
                // A channel of CV i less that CV's operating point, segment by segment.
                let deviation = |values: &[f64], i: usize| -> Vec<f64> {
                    let mut out = Vec::with_capacity(s.time.len());
                    for (range, (_, y_off)) in ranges(lengths).into_iter().zip(&self.offsets) {
                        out.extend(values[range].iter().map(|v| v - y_off[i]));
                    }
                    out
                };
                let zones: Vec<Option<(Vec<f64>, Vec<f64>)>> = self
                    .zones
                    .iter()
                    .enumerate()
                    .map(|(i, zone)| {
                        zone.as_ref()
                            .map(|zone| (deviation(&zone.low, i), deviation(&zone.high, i)))
                    })
                    .collect();
                let inputs = crate::twin::TwinInputs {
                    set_points: (0..p).map(|i| deviation(&s.set_points[i], i)).collect(),
                    zones,
                    residuals: (0..p)
                        .map(|i| {
                            s.outputs[i]
                                .iter()
                                .zip(&s.model_outputs[i])
                                .map(|(y, y_hat)| y - y_hat)
                                .collect()
                        })
                        .collect(),
                    outputs: (0..p).map(|i| deviation(&s.outputs[i], i)).collect(),
                    inputs: u_dev,
                    u_offsets: self.offsets.iter().map(|(u, _)| &u[..m]).collect(),
                    segment_lengths: lengths,
                };
                let model =
                    crate::twin_plant::TwinPlant::new(self.system.model.transfer(), || {
                        self.system.model.state_space()
                    })?;
                let twin = crate::twin::twin_evidence(
                    controller,
                    &model,
                    mismatch.evidence.as_ref(),
                    &inputs,
                )
                .map_err(|error| error.to_string());
                match twin {
                    Ok(twin) => twin,
                    Err(error) if zoned => {
                        mismatch.warnings.push(format!(
                            "The replay twin could not be run ({error}): the zone-controlled CVs are not judged, and the matched Ivar of the others compares the loop with S0's unconstrained twin, which does not know the zones."
                        ));
                        None
                    }
                    Err(error) => {
                        mismatch.warnings.push(format!(
                            "The replay twin could not be run ({error}): the matched Ivar compares the loop with S0's unconstrained twin instead, which mixes mismatch with saturation where a limit binds."
                        ));
                        None
                    }
                }
            }
            _ => None,
        })
    }

    /// The diagnoses with the matched Ivar joined: the twin's where there is one, else the
    /// linear estimate's; a zone CV's formed anew from its violations against the twin's.
    ///
    /// # Errors
    /// A zone CV's diagnosis failing.
    pub(super) fn with_twin(
        &self,
        diagnoses: Vec<Diagnosis>,
        mismatch: &Mismatch,
        twin: Option<&TwinOutcome>,
        diagnosis_settings: &DiagnosisSettings,
    ) -> Result<Vec<Diagnosis>> {
        let s = &self.signals;
        let lengths = &s.segment_lengths;
        diagnoses
            .into_iter()
            .enumerate()
            .map(|(i, diagnosis)| {
                let Some(zone) = &self.zones[i] else {
                    let evidence = match &twin {
                        Some(twin) => twin.evidence[i],
                        None => mismatch.evidence.as_ref().and_then(|e| e.evidence()[i]),
                    };
                    return Ok(diagnosis.with_evidence(evidence));
                };
                // A zone CV's indices are those of its violation against the replay
                // twin's: the centre stands in for r, so that y − r is the violation.
                let measures = twin.as_ref().and_then(|t| t.zones[i].as_ref());
                let n = s.time.len();
                let centre: Vec<f64> = (0..n).map(|k| zone.centre(k)).collect();
                let (measured, nominal): (Vec<f64>, Vec<f64>) = match measures {
                    Some(z) => (0..n)
                        .map(|k| {
                            (
                                centre[k] + z.loop_violation[k],
                                centre[k] + z.twin_violation[k],
                            )
                        })
                        .unzip(),
                    // No twin: nothing to compare with, so no index (as a CV whose
                    // nominal error is constant).
                    None => (0..n)
                        .map(|k| (centre[k] + zone.violation(k, s.outputs[i][k]), centre[k]))
                        .unzip(),
                };
                nomsens_assess::diagnose_segmented(
                    &centre,
                    &measured,
                    &nominal,
                    lengths,
                    twin.as_ref().and_then(|t| t.evidence[i]),
                    diagnosis_settings,
                )
                .map_err(assess_error(
                    Place::Data,
                    &format!("CV {}'s zone violation in the diagnosis", self.names.cvs[i]),
                ))
            })
            .collect()
    }

    /// Each CV's zone over `range` less its `y_offset` (low, high), a set-point CV's both
    /// its r − y_offset.
    pub(super) fn zone_deviations<'a>(
        &'a self,
        y_offset: &[f64],
        range: &std::ops::Range<usize>,
    ) -> SegmentZones<'a> {
        let s = &self.signals;
        let shift = |values: &'a [f64], offset: f64| -> Cow<'a, [f64]> {
            let part = &values[range.clone()];
            if offset == 0.0 {
                Cow::Borrowed(part)
            } else {
                Cow::Owned(part.iter().map(|v| v - offset).collect())
            }
        };
        let (low, high) = (0..s.outputs.len())
            .map(|i| match &self.zones[i] {
                Some(zone) => (
                    shift(&zone.low, y_offset[i]),
                    shift(&zone.high, y_offset[i]),
                ),
                None => (
                    shift(&s.set_points[i], y_offset[i]),
                    shift(&s.set_points[i], y_offset[i]),
                ),
            })
            .unzip();
        [low, high]
    }
}
