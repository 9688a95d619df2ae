//! The verdict: each CV's effect after the withholding rules, its sentences and the
//! advice computed from the data, and the loop's verdict over its CVs.
//!
//! The rules:
//! - a CV whose set-point never moves is `not_defined`: without external excitation the
//!   model error is not identifiable from closed-loop data; what the record measures is
//!   the prediction error's level (the innovations' rms);
//! - the verdict rests on the matched Ivar's interval (`nomsens_assess::diagnose`): within
//!   the thresholds `negligible`, above `degrades`, below `helps`, straddling one or not
//!   estimable `inconclusive`;
//! - a record that starts in a transient, or whose configured controller does not make the
//!   recorded moves, withholds every judged CV's verdict (`inconclusive`, the index for
//!   information only);
//! - the loop `degrades` when any CV degrades; otherwise a CV that could not be judged
//!   makes it `inconclusive` (`not_defined` when none could, for want of set-point moves),
//!   so that `helps` and `negligible` are as well-founded as `degrades`.

use nomsens_assess::{Diagnosis, MismatchEffect, NotDefined};

use crate::record::Names;
use crate::report::{
    Advice, Channel, CvReport, Effect, Estimator, Innovations, InputKind, LoopVerdict,
    ProposalReport, Unjudged, UnjudgedCv,
};

/// Moves beyond this many times the record's are not advised: no practical record would
/// decide, the index sits at the threshold.
const MAX_ADVISED_FACTOR: f64 = 1e4;

/// What the verdict of one CV is made from.
pub(crate) struct CvEvidence<'a> {
    /// The CV.
    pub(crate) name: &'a str,
    /// Its set-point.
    pub(crate) set_point: &'a str,
    /// Whether the loop has more than one CV (its sentences then name it).
    pub(crate) named: bool,
    /// The indices and the verdict on the matched Ivar's interval.
    pub(crate) diagnosis: &'a Diagnosis,
    /// Why the matched Ivar could not be estimated, when it could not.
    pub(crate) failure: Option<&'a str>,
    /// A reason that withholds the verdict, with its sentence.
    pub(crate) withheld: Option<(Unjudged, &'a str)>,
    /// The regulation check.
    pub(crate) innovations: &'a Innovations,
    /// The set-point's moves and their mean absolute size.
    pub(crate) moves: (usize, f64),
    /// The record's duration in days.
    pub(crate) days: f64,
    /// The thresholds (ivar_lower, ivar_upper).
    pub(crate) thresholds: (f64, f64),
}

/// The verdict of one CV.
pub(crate) struct CvVerdict {
    pub(crate) effect: Effect,
    pub(crate) unjudged: Option<Unjudged>,
    pub(crate) advice: Option<Advice>,
    pub(crate) sentences: Vec<String>,
}

/// The estimator as the sentences name it, and the disturbance its innovations assume.
fn estimator_words(estimator: Estimator) -> (&'static str, &'static str) {
    match estimator {
        Estimator::OutputBias => ("output-bias estimator", "a random walk at the output"),
        Estimator::FilteredBias => (
            "filtered-bias estimator",
            "a first-order filtered output disturbance",
        ),
        Estimator::KalmanPredictor => (
            "Kalman predictor",
            "the disturbance model and noise its gain was designed for",
        ),
    }
}

/// What a record would need for the interval to decide: the index's distance to the
/// nearest threshold sets the width that decides, and widths shrink as 1/√moves (and as
/// 1/step size).
fn advice(index: f64, width: f64, evidence: &CvEvidence<'_>) -> Option<Advice> {
    let (lower, upper) = evidence.thresholds;
    let (moves, step_size) = evidence.moves;
    let distance = if index > upper {
        index - upper
    } else if index < lower {
        lower - index
    } else {
        (index - lower).min(upper - index)
    };
    let target_width = 2.0 * distance;
    // An unbounded interval (the estimate mostly noise) scales to no finite record.
    if !(target_width > 0.0 && width > 0.0 && width.is_finite() && moves > 0) {
        return None;
    }
    let moves_needed = moves as f64 * (width / target_width).powi(2);
    Some(Advice {
        width,
        target_width,
        moves,
        step_size,
        moves_needed,
        days: evidence.days,
        days_needed: evidence.days * moves_needed / moves as f64,
    })
}

/// The sentence of an [`Advice`].
fn advice_sentence(a: &Advice) -> String {
    if a.moves_needed > MAX_ADVISED_FACTOR * a.moves as f64 {
        return format!(
            "The index sits within {:.3} of a threshold: no practical record decides it (it would take about {:.1e} set-point moves at this noise level), and the mismatch's effect is of the threshold's size either way.",
            a.target_width / 2.0,
            a.moves_needed
        );
    }
    format!(
        "To decide, the interval must be narrower than {:.3} (now {:.3}, from {} set-point moves of mean size {:.4} over {:.2} days); at the noise level measured, widths shrink as 1/√moves and as 1/step size, so that takes about {:.0} moves of this size ({:.1} days at the record's rate of moves), or a quarter as many of twice the size.",
        a.target_width,
        a.width,
        a.moves,
        a.step_size,
        a.days,
        a.moves_needed.ceil(),
        a.days_needed
    )
}

/// The innovations' sentence: a check of the controller's disturbance model, never of G0
/// alone.
fn innovations_sentence(cv: &str, i: &Innovations) -> String {
    let (estimator, assumes) = estimator_words(i.estimator);
    if i.rms == 0.0 {
        format!(
            "The {estimator}'s innovations of {cv} (its one-step prediction errors) are all zero: the model predicts {cv} exactly, as it does only on a record without noise or one in which {cv} does not change; there is nothing to test for whiteness."
        )
    } else if i.white {
        format!(
            "The {estimator}'s innovations of {cv} (its one-step prediction errors, rms {:.4}) look white (Ljung–Box p = {:.3} over {} lags): consistent with the disturbance it assumes, {assumes}.",
            i.rms, i.p_value, i.lags
        )
    } else {
        format!(
            "The {estimator}'s innovations of {cv} (its one-step prediction errors, rms {:.4}) are coloured (Ljung–Box p = {:.3} over {} lags): the disturbance is not {assumes}, as the estimator assumes. This checks the controller's disturbance model, not G0: coloured innovations are expected with a perfect model under any other disturbance.",
            i.rms, i.p_value, i.lags
        )
    }
}

/// The verdict of one CV and its sentences.
pub(crate) fn judge_cv(e: &CvEvidence<'_>) -> CvVerdict {
    let d = e.diagnosis;
    let (lower, upper) = e.thresholds;
    let interval = d.evidence().map(|ev| {
        format!(
            "matched Ivar = {:.3}, {:.0} % interval [{:.3}, {:.3}]",
            ev.index(),
            100.0 * ev.confidence(),
            ev.lower(),
            ev.upper()
        )
    });
    let ivar = d.variance_index().unwrap_or(f64::NAN);
    let mut advice_found = None;
    let (effect, unjudged, first) = match (d.effect(), e.withheld) {
        (None, _) if d.not_defined() != Some(NotDefined::RegulationData) => (
            Effect::NotDefined,
            Some(Unjudged::ConstantControlError),
            d.sentences()[0].clone(),
        ),
        (None, _) => (
            Effect::NotDefined,
            Some(Unjudged::RegulationData),
            format!(
                "Ivar is not defined: the {} never moves over the record (regulation data). Without external excitation the model error is not identifiable from closed-loop data, so the record cannot say whether the mismatch matters; what it measures is the prediction error's level, rms {:.4} of the {}'s one-step errors. Move the {} (steps the process tolerates) to assess the model.",
                set_point_words(e.set_point),
                e.innovations.rms,
                estimator_words(e.innovations.estimator).0,
                if e.set_point.starts_with("zone [") {
                    "zone's limits"
                } else {
                    "set-point"
                }
            ),
        ),
        (Some(_), Some((reason, why))) => {
            let index = d
                .evidence()
                .map(|ev| {
                    format!(
                        " (matched Ivar {:.3}, interval [{:.3}, {:.3}], for information only)",
                        ev.index(),
                        ev.lower(),
                        ev.upper()
                    )
                })
                .unwrap_or_default();
            (
                Effect::Inconclusive,
                Some(reason),
                format!("Inconclusive: {why} (see the warnings){index}."),
            )
        }
        (Some(MismatchEffect::Degrades), None) => (
            Effect::Degrades,
            None,
            format!(
                "{}, all above {upper:.3}: the mismatch degrades control at this tuning; re-identify the model, or detune (more move suppression) until it is done.",
                interval.clone().unwrap_or_default()
            ),
        ),
        (Some(MismatchEffect::Helps), None) => (
            Effect::Helps,
            None,
            format!(
                "{}, all below {lower:.3}: the mismatch happens to improve control at this tuning; keep the model, but expect the benefit to vanish if the tuning changes.",
                interval.clone().unwrap_or_default()
            ),
        ),
        (Some(MismatchEffect::Negligible), None) => (
            Effect::Negligible,
            None,
            format!(
                "{}, within [{lower:.3}, {upper:.3}]: the mismatch does not matter for control at this tuning; no re-identification is needed on its account.",
                interval.clone().unwrap_or_default()
            ),
        ),
        (Some(_), None) => match d.evidence() {
            None => (
                Effect::Inconclusive,
                Some(Unjudged::NoEvidence),
                format!(
                    "Inconclusive: the matched Ivar could not be estimated{} (eq. 14 gives Ivar = {ivar:.3}, which noise alone inflates), so the record cannot separate the mismatch's effect from the disturbances.",
                    e.failure.map(|f| format!(" ({f})")).unwrap_or_default()
                ),
            ),
            Some(ev) => {
                advice_found = advice(ev.index(), ev.upper() - ev.lower(), e);
                let more = advice_found
                    .as_ref()
                    .map(advice_sentence)
                    .unwrap_or_else(|| {
                        if ev.upper().is_finite() {
                            "A record with more set-point moves would narrow it.".to_string()
                        } else {
                            "The interval is unbounded above: the record identifies the model error too weakly for any bound (more set-points moving independently, or larger moves, would identify it).".to_string()
                        }
                    });
                (
                    Effect::Inconclusive,
                    Some(Unjudged::IntervalStraddles),
                    format!(
                        "Inconclusive: {} straddles a threshold ({lower:.3} or {upper:.3}); the data do not decide whether the mismatch matters. {more}",
                        interval.clone().unwrap_or_default()
                    ),
                )
            }
        },
    };
    let named = |s: String| {
        if e.named {
            format!("{}: {s}", e.name)
        } else {
            s
        }
    };
    let mut sentences = vec![named(first)];
    sentences.extend(d.sentences().iter().skip(1).cloned().map(named));
    sentences.push(named(innovations_sentence(e.name, e.innovations)));
    CvVerdict {
        effect,
        unjudged,
        advice: advice_found,
        sentences,
    }
}

/// The loop's effect over its CVs': `degrades` when any CV degrades; otherwise
/// `not_defined` when no CV could be judged for want of set-point moves, `inconclusive`
/// when any CV is not judged; otherwise `helps` when any CV helps, else `negligible`.
/// A loop opens green only when every CV was judged.
pub fn loop_effect(effects: &[Effect]) -> Effect {
    if effects.contains(&Effect::Degrades) {
        Effect::Degrades
    } else if effects.iter().all(|&e| e == Effect::NotDefined) {
        Effect::NotDefined
    } else if effects.iter().any(|e| !e.is_judged()) {
        Effect::Inconclusive
    } else if effects.contains(&Effect::Helps) {
        Effect::Helps
    } else {
        Effect::Negligible
    }
}

/// The words for why a CV was not judged.
pub(crate) fn unjudged_words(reason: Unjudged) -> &'static str {
    match reason {
        Unjudged::RegulationData => "its set-point never moves",
        Unjudged::IntervalStraddles => "its interval straddles a threshold",
        Unjudged::NoEvidence => "its matched Ivar could not be estimated",
        Unjudged::StartsInTransient => "the record starts in a transient",
        Unjudged::ConstantControlError => "its control error does not change",
        Unjudged::ControllerMismatch => {
            "the configured controller does not make the recorded moves"
        }
    }
}

/// The loop's verdict: its effect, the CVs not judged, and its sentences (the verdict;
/// then `extra`: where the mismatch sits, saturation).
pub(crate) fn loop_verdict(cvs: &[CvReport], extra: Vec<String>) -> LoopVerdict {
    let effects: Vec<Effect> = cvs.iter().map(|c| c.effect).collect();
    let effect = loop_effect(&effects);
    let unjudged: Vec<UnjudgedCv> = cvs
        .iter()
        .filter_map(|c| {
            c.unjudged.map(|reason| UnjudgedCv {
                cv: c.name.clone(),
                reason,
            })
        })
        .collect();
    let mut sentences = Vec::new();
    if let [only] = cvs {
        sentences.push(only.sentences[0].clone());
    } else {
        let listed: Vec<String> = cvs
            .iter()
            .map(|c| format!("{}: {}", c.name, c.effect.as_str().replace('_', " ")))
            .collect();
        sentences.push(format!(
            "Per CV, the mismatch's effect on control: {}.",
            listed.join("; ")
        ));
    }
    if !unjudged.is_empty() && cvs.len() > 1 {
        let listed: Vec<String> = unjudged
            .iter()
            .map(|u| format!("{} ({})", u.cv, unjudged_words(u.reason)))
            .collect();
        sentences.push(match effect {
            Effect::Degrades => format!(
                "Not judged: {}; the loop degrades on the CVs that could be judged.",
                listed.join(", ")
            ),
            _ => format!(
                "Not judged: {}; the loop's verdict cannot be better than inconclusive while a CV is not judged.",
                listed.join(", ")
            ),
        });
    }
    sentences.extend(extra);
    LoopVerdict {
        effect,
        unjudged,
        sentences,
    }
}

/// The channels ranked by the localisation, for the report, and the loop's sentence on
/// where the model error sits (none for a 1 × 1 loop); a warning when the data cannot tell
/// the channels apart. A CV whose control error does not change holds nothing on its
/// channels' effect on control: they are not ranked.
pub(crate) fn ranked_channels(
    l: &nomsens_assess::Localisation,
    (names, dvs, dv_moving): (&Names, &[String], &[bool]),
    diagnoses: &[Diagnosis],
    proposal: Option<&ProposalReport>,
    warnings: &mut Vec<String>,
) -> (Vec<Channel>, Vec<String>) {
    let m = names.mvs.len();
    let channels: Vec<Channel> = l
        .channels()
        .iter()
        .filter(|c| {
            matches!(
                diagnoses[c.output].not_defined(),
                None | Some(NotDefined::RegulationData)
            )
        })
        // A DV that holds still identifies none of its channels.
        .filter(|c| c.input < m || dv_moving[c.input - m])
        .map(|c| Channel {
            cv: names.cvs[c.output].clone(),
            mv: if c.input < m {
                names.mvs[c.input].clone()
            } else {
                dvs[c.input - m].clone()
            },
            kind: if c.input < m {
                InputKind::Mv
            } else {
                InputKind::Dv
            },
            harm: c.harm,
            score: c.score,
            mismatch_norm: c.mismatch_norm,
            noise_norm: c.noise_norm,
            model_norm: c.model_norm,
        })
        .collect();
    let mut extra = Vec::new();
    if names.cvs.len() * (m + dvs.len()) <= 1 || channels.is_empty() {
        return (channels, extra);
    }
    let ranked: Vec<String> = channels
        .iter()
        .take(3)
        .map(|c| {
            let dv = if c.kind == InputKind::Dv { " (DV)" } else { "" };
            format!(
                "{} ← {}{dv} (its error alone: matched Ivar {:.3}; its size {:.1} % of the model's channel)",
                c.cv,
                c.mv,
                c.harm,
                100.0 * c.score
            )
        })
        .collect();
    // The first channel is named as the error's seat only when the data resolve its error.
    let first_changed = proposal.is_none_or(|p| {
        p.channels
            .iter()
            .any(|c| c.changed && c.cv == channels[0].cv && c.mv == channels[0].mv)
    });
    extra.push(if l.separable() && first_changed {
        format!(
            "The model error sits mostly in channel {}; the channels ranked: {}.",
            ranked[0],
            ranked.join(", ")
        )
    } else if l.separable() {
        format!(
            "The channels ranked by the harm their estimated error alone would do (none of the first's terms is resolved, see what to change): {}.",
            ranked.join(", ")
        )
    } else {
        format!(
            "The data cannot tell the channels apart (see the warnings); the ranking, for information only: {}.",
            ranked.join(", ")
        )
    });
    if !l.separable() {
        warnings.push(if l.moving_set_points() < m {
            format!(
                "Only {} set-point(s) move for {m} MVs: the data cannot tell the channels of one CV apart (the set-points are the only excitation the estimate uses); the channel ranking is not reliable. Move more set-points independently.",
                l.moving_set_points()
            )
        } else {
            format!(
                "The MVs moved together (variance inflation {:.3e} ≥ {:.0e}): the data cannot tell the channels of one CV apart; the channel ranking is not reliable. Move the set-points independently.",
                l.input_condition(),
                nomsens_assess::SEPARABILITY_LIMIT
            )
        });
    }
    (channels, extra)
}

/// A set-point as a sentence names it: `set-point SP`, or a zone CV's `zone [low, high]`.
pub(crate) fn set_point_words(set_point: &str) -> String {
    if set_point.starts_with("zone [") {
        set_point.to_string()
    } else {
        format!("set-point {set_point}")
    }
}
