//! The proposal in the report: each channel's estimated error in process terms
//! (`nomsens_assess::propose_channels`), and the loop's sentence on what to change.

use crate::record::Names;
use crate::report::{FittedTerms, InputKind, ProposalReport, ProposedChannel};

/// The report's proposal: every channel of the model whose input moves (a DV that holds
/// still identifies none of its channels), with the names of the record.
pub(crate) fn proposal_report(
    proposal: &nomsens_assess::Proposal,
    (names, dvs, dv_moving): (&Names, &[String], &[bool]),
    sample_time: f64,
) -> ProposalReport {
    let m = names.mvs.len();
    let channels = proposal
        .channels()
        .iter()
        .filter(|c| c.input < m || dv_moving[c.input - m])
        .map(|c| {
            let (mv, kind) = if c.input < m {
                (names.mvs[c.input].clone(), InputKind::Mv)
            } else {
                (dvs[c.input - m].clone(), InputKind::Dv)
            };
            let interval = |(lo, hi): (f64, f64)| [lo, hi];
            ProposedChannel {
                cv: names.cvs[c.output].clone(),
                mv,
                kind,
                changed: c.changed,
                resolved: c.resolved(),
                gain_ratio: c.proposed.gain_ratio,
                gain_ratio_interval: interval(c.gain_ratio_interval),
                dead_time_samples: c.proposed.dead_time,
                dead_time_interval: interval(c.dead_time_interval),
                dead_time: c.proposed.dead_time * sample_time,
                time_constant_ratio: c.proposed.time_constant_ratio,
                time_constant_interval: interval(c.time_constant_interval),
                evidence: c.evidence.is_finite().then_some(c.evidence),
                misfit: c.misfit,
                fitted: FittedTerms {
                    gain_ratio: c.fitted.gain_ratio,
                    dead_time_samples: c.fitted.dead_time,
                    time_constant_ratio: c.fitted.time_constant_ratio,
                },
            }
        })
        .collect();
    ProposalReport {
        confidence: proposal.confidence(),
        replicates: proposal.replicates(),
        harm_shown: proposal.harm_shown(),
        channels,
    }
}

/// A channel's changed terms in words: those whose interval excludes no change, each with
/// its interval ("gain ×0.62 [0.55, 0.70]"), then the terms consistent with the model.
pub(crate) fn terms_words(c: &ProposedChannel, unit: &str, sample_time: f64) -> String {
    let gain_changed = !(c.gain_ratio_interval[0] <= 1.0 && 1.0 <= c.gain_ratio_interval[1]);
    let dead_changed = !(c.dead_time_interval[0] <= 0.0 && 0.0 <= c.dead_time_interval[1]);
    let tau_changed = !(c.time_constant_interval[0] <= 1.0 && 1.0 <= c.time_constant_interval[1]);
    let mut changed = Vec::new();
    let mut same = Vec::new();
    let mut push = |is_changed: bool, text: String, name: &'static str| {
        if is_changed {
            changed.push(text);
        } else {
            same.push(name);
        }
    };
    push(
        gain_changed,
        format!(
            "gain ×{:.3} [{:.3}, {:.3}]",
            c.gain_ratio, c.gain_ratio_interval[0], c.gain_ratio_interval[1]
        ),
        "gain",
    );
    push(
        dead_changed,
        format!(
            "dead time {:+.1} samples ({:+.3} {unit}) [{:+.1}, {:+.1}]",
            c.dead_time_samples,
            c.dead_time_samples * sample_time,
            c.dead_time_interval[0],
            c.dead_time_interval[1]
        ),
        "dead time",
    );
    push(
        tau_changed,
        format!(
            "time constant ×{:.3} [{:.3}, {:.3}]",
            c.time_constant_ratio, c.time_constant_interval[0], c.time_constant_interval[1]
        ),
        "time constant",
    );
    let mut words = changed.join(", ");
    if !same.is_empty() {
        words.push_str(&format!(
            " ({} consistent with the model)",
            same.join(" and ")
        ));
    }
    words
}

/// The loop's sentence on what to change in the model.
pub(crate) fn proposal_sentence(report: &ProposalReport, unit: &str, sample_time: f64) -> String {
    let percent = 100.0 * report.confidence;
    let changed: Vec<String> = report
        .channels
        .iter()
        .filter(|c| c.changed)
        .map(|c| {
            let dv = if c.kind == InputKind::Dv { " (DV)" } else { "" };
            format!(
                "{} ← {}{dv}: {}",
                c.cv,
                c.mv,
                terms_words(c, unit, sample_time)
            )
        })
        .collect();
    let resolved = report.channels.iter().filter(|c| c.resolved).count();
    if !report.harm_shown {
        format!(
            "No change to the model is proposed: no CV degrades at this tuning ({resolved} channel(s) with an error the data resolve, listed under what to change, do no harm the verdict can show)."
        )
    } else if changed.is_empty() {
        format!(
            "No channel's model error is resolved: every channel is consistent with the model (gain, dead time and time constant, intervals at {percent:.0} % simultaneous over the channels); nothing to change on this evidence."
        )
    } else {
        format!(
            "What to change in the model (intervals at {percent:.0} % simultaneous over the channels): {}.",
            changed.join("; ")
        )
    }
}
