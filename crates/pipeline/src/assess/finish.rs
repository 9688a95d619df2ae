//! The second half's end: the withholding rules, each CV's verdict, the loop's, and the
//! report.

use nomsens_assess::ACF_BAND_QUANTILE;

use crate::proposal::{proposal_report, proposal_sentence};
use crate::replay::REPLAY_VERDICT_FIT;
use crate::report::{
    CvReport, DvReport, Localisation, MatchedIvar, MvReport, Oscillation, Report, SaturationSource,
    Twin, Unjudged, ZoneReport,
};
use crate::verdict::{CvEvidence, judge_cv, loop_verdict, ranked_channels};

use super::{Findings, Prepared, notes};

impl Prepared<'_> {
    /// The report: the withholding rules, each CV's verdict and the loop's.
    pub fn finish(self, findings: Findings) -> Report {
        let Findings {
            twin,
            zones,
            mismatch,
            replay,
            diagnoses,
            innovations,
            variances,
            sqr,
        } = findings;
        let mut warnings = self.warnings;
        let names = &self.names;
        let (p, m) = (names.cvs.len(), names.mvs.len());
        let spec = self.settings.spec();
        // The replay's warning; on a record that does not start at rest its low fit says
        // nothing about the controller.
        let mut replay_withholds = false;
        let controller_replay = replay.and_then(|replayed| {
            if let Some(warning) = replayed.warning {
                if self.start_withheld {
                    warnings.push(
                        "The controller replay starts at rest, as ŷ does; on a record that does not, its low fit says nothing about the controller."
                            .to_string(),
                    );
                } else {
                    warnings.push(warning);
                }
            }
            replay_withholds = replayed.withholds && !self.start_withheld;
            replayed.report
        });
        warnings.extend(mismatch.warnings.iter().cloned());
        let withheld = if self.start_withheld {
            Some((
                Unjudged::StartsInTransient,
                "the record does not start at rest at the operating point, so the indices carry a start-up transient".to_string(),
            ))
        } else if replay_withholds {
            Some((
                Unjudged::ControllerMismatch,
                format!(
                    "the configured controller does not reproduce the recorded moves (its replay fit is below {REPLAY_VERDICT_FIT} %), so S0 is not this loop's"
                ),
            ))
        } else {
            None
        };
        // The model's sample time is in the record's time unit.
        let days = self.signals.time.len() as f64
            * self.system.model.sample_time()
            * self.provenance.time_unit.seconds()
            / 86_400.0;
        let cvs: Vec<CvReport> = (0..p)
            .map(|i| {
                let d = &diagnoses[i];
                let verdict = judge_cv(&CvEvidence {
                    name: &names.cvs[i],
                    set_point: &names.set_points[i],
                    named: p > 1,
                    diagnosis: d,
                    failure: mismatch.failure.as_deref(),
                    withheld: withheld
                        .as_ref()
                        .map(|(reason, why)| (*reason, why.as_str())),
                    innovations: &innovations[i],
                    moves: (self.set_point_moves[i], self.step_sizes[i]),
                    days,
                    thresholds: (spec.ivar_lower, spec.ivar_upper),
                });
                let zone = self.zones[i].as_ref().map(|zone| {
                    let measures = zones[i].as_ref();
                    let n = self.signals.time.len();
                    let outside = (0..n)
                        .filter(|&k| zone.violation(k, self.signals.outputs[i][k]) != 0.0)
                        .count();
                    ZoneReport {
                        low: zone.low_name.clone(),
                        high: zone.high_name.clone(),
                        time_outside: outside as f64 / n.max(1) as f64,
                        twin_time_outside: measures.map(|z| z.twin_outside),
                        violation_variance: variances[i].0,
                        twin_violation_variance: measures.map(|z| z.twin_variance),
                    }
                });
                let mut sentences = verdict.sentences;
                if let Some(z) = &zone {
                    sentences.insert(sentences.len().min(1), zone_sentence(&names.cvs[i], z));
                }
                CvReport {
                    name: names.cvs[i].clone(),
                    set_point: names.set_points[i].clone(),
                    set_point_moves: self.set_point_moves[i],
                    ivar: d.variance_index(),
                    matched_ivar: d.evidence().map(|e| MatchedIvar {
                        twin: if twin { Twin::Replay } else { Twin::Linear },
                        ..MatchedIvar::from(e)
                    }),
                    var_control_error: variances[i].0,
                    var_nominal_control_error: variances[i].1,
                    acf_band: ACF_BAND_QUANTILE
                        / (self.signals.segment_lengths.iter().sum::<usize>() as f64).sqrt(),
                    acf_y: d.measured_acf().map(|a| a.values().to_vec()),
                    acf_y0: d.nominal_acf().map(|a| a.values().to_vec()),
                    oscillation_y: d.measured_oscillation().map(Oscillation::from),
                    oscillation_y0: d.nominal_oscillation().map(Oscillation::from),
                    zone: zone.clone(),
                    effect: verdict.effect,
                    unjudged: verdict.unjudged,
                    innovations: innovations[i],
                    advice: verdict.advice,
                    sqr: sqr.as_ref().map(|s| s[i].clone()),
                    sentences,
                }
            })
            .collect();
        let mvs: Vec<MvReport> = (0..m)
            .map(|j| MvReport {
                name: names.mvs[j].clone(),
                saturated_fraction: self.saturation[j],
            })
            .collect();
        let localisation = mismatch.localisation.as_ref();
        let inputs = (
            names,
            self.disturbances.names.as_slice(),
            self.dv_moving.as_slice(),
        );
        let sample_time = self.system.model.sample_time();
        // Channels are proposed for change only where a CV degrades.
        let degrades = cvs
            .iter()
            .any(|c| c.effect == crate::report::Effect::Degrades);
        let proposal = mismatch.proposal.clone().map(|p| {
            let p = if degrades { p } else { p.without_harm() };
            proposal_report(&p, inputs, sample_time)
        });
        let (channels, mut extra) = localisation.map_or((Vec::new(), Vec::new()), |l| {
            ranked_channels(l, inputs, &diagnoses, proposal.as_ref(), &mut warnings)
        });
        if let Some(p) = &proposal {
            extra.push(proposal_sentence(
                p,
                self.provenance.time_unit.symbol(),
                sample_time,
            ));
        }
        let dvs: Vec<DvReport> = self
            .disturbances
            .names
            .iter()
            .zip(&self.dv_moving)
            .map(|(name, &moving)| DvReport {
                name: name.clone(),
                moving,
            })
            .collect();
        if twin && self.quality.saturated_fraction > 0.0 {
            extra.push(format!(
                "MVs at their limits on {:.1} % of the samples: the configured controller holds them, so the matched Ivar compares the loop with its replay twin (the controller itself, its limits included, run on G0 under the disturbance the data show with the estimated model error removed) rather than with S0's unconstrained loop; y0 and Ivar (eq. 14) remain the unconstrained law's.",
                100.0 * self.quality.saturated_fraction
            ));
        } else if self.quality.saturated_fraction > 0.0
            && self.quality.saturation_source == SaturationSource::Limits
        {
            extra.push(format!(
                "MVs at their limits on {:.1} % of the samples: there u is not the unconstrained law that S0 describes, and y0 = T_r·r + S0·G0·δ with δ the clipping (applied minus unclipped input), so y0 carries the nominal loop's response to the clipping. Saturation alone does not fake a mismatch (with a perfect model y0 = y still), but with one it biases the verdict, the more the longer the MVs sit at their limits.",
                100.0 * self.quality.saturated_fraction
            ));
        }
        let verdict = loop_verdict(&cvs, extra);
        let localisation = localisation.map(|l| Localisation {
            input_condition: l
                .input_condition()
                .is_finite()
                .then_some(l.input_condition()),
            moving_set_points: l.moving_set_points(),
            separable: l.separable(),
            model_error_length: mismatch
                .evidence
                .as_ref()
                .map_or(0, |e| e.model_error().length()),
        });
        Report {
            nomsens_version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.provenance.config,
            data: self.provenance.data,
            n_samples: self.signals.time.len(),
            sample_time: self.system.model.sample_time(),
            time_unit: self.provenance.time_unit,
            time_range: self.provenance.time_range,
            acf_lags: spec.acf_lags,
            ivar_lower: spec.ivar_lower,
            ivar_upper: spec.ivar_upper,
            verdict,
            cvs,
            mvs,
            dvs,
            channels,
            localisation,
            proposal,
            data_quality: self.quality,
            controller_replay,
            g0: self.system.model.report().clone(),
            nominal: self.system.nominal.report().clone(),
            warnings,
            notes: {
                let mut notes = notes();
                notes.extend(integrating_note(
                    &self.names.cvs,
                    &self.system.model.integrating_outputs(),
                ));
                notes
            },
            signals: self.signals,
        }
    }
}

/// The note on the CVs that integrate (levels), when there are any.
fn integrating_note(cvs: &[String], integrating: &[bool]) -> Option<String> {
    let names: Vec<&str> = cvs
        .iter()
        .zip(integrating)
        .filter(|(_, b)| **b)
        .map(|(name, _)| name.as_str())
        .collect();
    (!names.is_empty()).then(|| {
        format!(
            "{} integrate{} (a pole of G0 at z = 1: a level): the model error of such a CV is estimated on its rate, (1 − z⁻¹)·(y − ŷ), and its harm through S0·(1 − z⁻¹)⁻¹, which S0's zero at z = 1 keeps stable; a constant error of the MVs' operating point is a ramp of ŷ there, which the estimate's constant takes (docs/method.md §9).",
            names.join(", "),
            if names.len() == 1 { "s" } else { "" }
        )
    })
}

/// What a zone-controlled CV's record shows of its zone, beside its replay twin.
fn zone_sentence(cv: &str, zone: &ZoneReport) -> String {
    let twin = match (zone.twin_time_outside, zone.twin_violation_variance) {
        (Some(outside), Some(variance)) => format!(
            " (its replay twin, the DMC's zone law on G0 under the same disturbances: {:.1} % and {variance:.3e})",
            100.0 * outside
        ),
        _ => " (no replay twin could be run)".to_string(),
    };
    format!(
        "{cv} is zone-controlled within [{}, {}]: outside its zone on {:.1} % of the samples, the variance of its zone violation {:.3e}{twin}; its indices are those of the violation.",
        zone.low,
        zone.high,
        100.0 * zone.time_outside,
        zone.violation_variance
    )
}
