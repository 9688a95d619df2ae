//! The proposal's part of the calibration study: what the corrected channel recovers of
//! the true mismatch, and how often a perfect model has a channel proposed for change.

use nomsens_assess::{ProcessTerms, Proposal};

use super::{CaseOutcome, Mismatch, POWER_THRESHOLD};

/// The gain ratio's tolerance: within this fraction of the truth.
pub const GAIN_TOLERANCE: f64 = 0.15;
/// The added dead time's tolerance, in samples.
pub const DEAD_TIME_TOLERANCE: f64 = 1.0;
/// The time-constant ratio's tolerance: within this fraction of the truth.
pub const TIME_CONSTANT_TOLERANCE: f64 = 0.30;

/// What a case's proposal says.
#[derive(Debug, Clone, PartialEq)]
pub struct RepairOutcome {
    /// The channels (CV, input) proposed for change, the strongest evidence first.
    pub proposed: Vec<(usize, usize)>,
    /// The mismatched channel's proposed terms (the model's when it is not resolved);
    /// `None` when the model does not have the channel.
    pub channel: Option<ProcessTerms>,
}

impl RepairOutcome {
    /// The outcome of `proposal` (after [`nomsens_assess::Proposal::without_harm`] where no
    /// CV degrades, as the product does) for the case's `channel` (CV, input).
    pub fn of(proposal: &Proposal, channel: (usize, usize)) -> Self {
        Self {
            proposed: proposal
                .changed()
                .iter()
                .map(|c| (c.output, c.input))
                .collect(),
            channel: proposal
                .channels()
                .iter()
                .find(|c| (c.output, c.input) == channel)
                .map(|c| c.proposed),
        }
    }
}

/// The terms the plant's channel truly has against the model's.
pub fn true_terms(mismatch: Mismatch) -> ProcessTerms {
    let unchanged = ProcessTerms::UNCHANGED;
    match mismatch {
        Mismatch::None => unchanged,
        Mismatch::Gain(f) => ProcessTerms {
            gain_ratio: f,
            ..unchanged
        },
        Mismatch::DeadTime(d) => ProcessTerms {
            dead_time: d as f64,
            ..unchanged
        },
        Mismatch::TimeConstant(f) => ProcessTerms {
            time_constant_ratio: f,
            ..unchanged
        },
    }
}

/// Whether `proposed` recovers `truth` within the tolerances.
pub fn recovers(proposed: ProcessTerms, truth: ProcessTerms) -> bool {
    (proposed.gain_ratio / truth.gain_ratio - 1.0).abs() <= GAIN_TOLERANCE
        && (proposed.dead_time - truth.dead_time).abs() <= DEAD_TIME_TOLERANCE
        && (proposed.time_constant_ratio / truth.time_constant_ratio - 1.0).abs()
            <= TIME_CONSTANT_TOLERANCE
}

/// The proposal's counts of a group of cases.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RepairCounts {
    /// Mismatched cases whose largest true matched Ivar is at least [`POWER_THRESHOLD`].
    pub strong: usize,
    /// Of those, the cases whose mismatched channel's proposed terms recover the truth.
    pub recovered: usize,
    /// Of those, the cases with another channel proposed for change.
    pub other_proposed: usize,
    /// Perfect-model cases.
    pub perfect: usize,
    /// Of those, the cases with a channel proposed for change.
    pub proposed: usize,
}

/// The proposal's counts over `outcomes` (assessed cases only).
pub fn repair_counts<'a>(outcomes: impl Iterator<Item = &'a CaseOutcome>) -> RepairCounts {
    let mut counts = RepairCounts::default();
    for o in outcomes.filter(|o| o.unstable.is_none()) {
        if o.case.mismatch == Mismatch::None {
            counts.perfect += 1;
            counts.proposed +=
                usize::from(o.repair.as_ref().is_some_and(|r| !r.proposed.is_empty()));
        } else if o.cvs.iter().any(|cv| cv.truth >= POWER_THRESHOLD) {
            counts.strong += 1;
            let truth = true_terms(o.case.mismatch);
            counts.recovered += usize::from(
                o.repair
                    .as_ref()
                    .and_then(|r| r.channel)
                    .is_some_and(|terms| recovers(terms, truth)),
            );
            counts.other_proposed += usize::from(
                o.repair
                    .as_ref()
                    .is_some_and(|r| r.proposed.iter().any(|&c| c != o.case.channel)),
            );
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each mismatch's true terms, and the tolerances' edges.
    #[test]
    fn true_terms_and_tolerances() {
        assert_eq!(true_terms(Mismatch::Gain(0.6)).gain_ratio, 0.6);
        assert_eq!(true_terms(Mismatch::DeadTime(2)).dead_time, 2.0);
        assert_eq!(
            true_terms(Mismatch::TimeConstant(2.0)).time_constant_ratio,
            2.0
        );
        assert_eq!(true_terms(Mismatch::None), ProcessTerms::UNCHANGED);
        let truth = true_terms(Mismatch::TimeConstant(2.0));
        let near = ProcessTerms {
            gain_ratio: 1.14,
            dead_time: -0.99,
            time_constant_ratio: 2.59,
        };
        assert!(recovers(near, truth));
        let far = ProcessTerms {
            time_constant_ratio: 2.7,
            ..near
        };
        assert!(!recovers(far, truth));
        assert!(!recovers(ProcessTerms::UNCHANGED, truth));
    }
}
