//! The diagnosis of Section 3 / Fig. 2: Ivar against explicit thresholds, the ACF of the
//! measured and nominal control errors, and sentences a control engineer can act on.

use std::fmt;

use crate::error::{Error, Result};
use crate::evidence::{Evidence, EvidenceSettings};
use crate::indices::{Autocorrelation, require_changing_set_point, variance_index};

/// The thresholds of the diagnosis. The defaults are real recommendations, not
/// placeholders: ±5 % on the matched Ivar, 30 lags of ACF, and an oscillation flagged
/// when the ACF's first negative lobe reaches −0.2 (and the ±1.96/√n band).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagnosisSettings {
    /// Ivar below this means the mismatch happens to help (default 0.95; in (0, 1]).
    pub ivar_lower: f64,
    /// Ivar above this means the mismatch degrades control (default 1.05; at least 1).
    pub ivar_upper: f64,
    /// The largest ACF lag examined (default 30; at least 1 and below the record length).
    pub max_lag: usize,
    /// The depth the ACF's first negative lobe must reach, below −max(this, band), to
    /// count as an oscillation (default 0.2; in (0, 1)). The white-noise band alone is
    /// too narrow: a slowly decaying, non-oscillating error has sample ACF values beyond
    /// it at large lags.
    pub oscillation_depth: f64,
    /// How [`crate::mismatch_evidence`], on which the verdict rests, estimates (not used
    /// by [`diagnose`] itself, which takes the evidence; kept here so one settings value
    /// describes a diagnosis).
    pub evidence: EvidenceSettings,
}

impl Default for DiagnosisSettings {
    fn default() -> Self {
        Self {
            ivar_lower: 0.95,
            ivar_upper: 1.05,
            max_lag: 30,
            oscillation_depth: 0.2,
            evidence: EvidenceSettings::default(),
        }
    }
}

impl DiagnosisSettings {
    /// Checks the ranges stated on each field.
    pub fn validate(&self) -> Result<()> {
        if !(self.ivar_lower.is_finite() && self.ivar_lower > 0.0 && self.ivar_lower <= 1.0) {
            return Err(Error::InvalidSetting {
                setting: "ivar_lower",
                value: self.ivar_lower,
                requirement: "must be finite and in (0, 1]",
            });
        }
        if !(self.ivar_upper.is_finite() && self.ivar_upper >= 1.0) {
            return Err(Error::InvalidSetting {
                setting: "ivar_upper",
                value: self.ivar_upper,
                requirement: "must be finite and at least 1",
            });
        }
        if !(self.oscillation_depth > 0.0 && self.oscillation_depth < 1.0) {
            return Err(Error::InvalidSetting {
                setting: "oscillation_depth",
                value: self.oscillation_depth,
                requirement: "must lie in (0, 1)",
            });
        }
        if self.max_lag == 0 {
            return Err(Error::InvalidSetting {
                setting: "max_lag",
                value: 0.0,
                requirement: "must be at least 1",
            });
        }
        self.evidence.validate()
    }
}

/// What the mismatch does to control at the current tuning (Fig. 2), judged on the
/// matched Ivar's interval (module `evidence`), which noise and disturbances cannot
/// push above one as they push eq. 14.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MismatchEffect {
    /// The whole interval within [ivar_lower, ivar_upper]: the mismatch does not matter
    /// for control.
    Negligible,
    /// The whole interval above ivar_upper: the mismatch degrades control.
    Degrades,
    /// The whole interval below ivar_lower: the mismatch happens to help.
    Helps,
    /// The interval straddles a threshold, or the record is too short to estimate it:
    /// the data do not decide.
    Inconclusive,
}

/// Why Ivar and the verdict are not defined for a CV.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum NotDefined {
    /// The set-point does not change over the record (regulation data): y0 − r has no
    /// nominal excitation to compare with.
    RegulationData,
    /// The measured control error y − r is constant to rounding although the set-point
    /// moves: the set-point tracks the measurement (a loop in manual with set-point
    /// tracking) or both are one tag; the record holds nothing on the loop's control.
    ConstantControlError {
        /// The constant value of y − r.
        value: f64,
    },
    /// The nominal control error y0 − r is constant to rounding although the set-point
    /// moves: the nominal loop tracks the set-point exactly, so eq. 14 has no denominator.
    ConstantNominalError {
        /// The constant value of y0 − r.
        value: f64,
    },
}

/// The oscillation signature in an ACF: a sign change whose first negative lobe is deep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillation {
    /// The first lag with a negative ACF.
    pub first_sign_change: usize,
    /// The lag of the most negative value of the first negative lobe.
    pub most_negative_lag: usize,
    /// That value (below −max(oscillation_depth, band)).
    pub most_negative_value: f64,
}

fn oscillation(acf: &Autocorrelation, depth: f64) -> Option<Oscillation> {
    let first_sign_change = acf.first_sign_change()?;
    let lobe = acf.values()[first_sign_change..]
        .iter()
        .take_while(|&&v| v < 0.0)
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (offset, most_negative_value) = lobe;
    (most_negative_value < -depth.max(acf.band())).then_some(Oscillation {
        first_sign_change,
        most_negative_lag: first_sign_change + offset,
        most_negative_value,
    })
}

/// The result of the diagnosis: the indices, the verdicts and the sentences.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    settings: DiagnosisSettings,
    variance_index: Option<f64>,
    evidence: Option<Evidence>,
    effect: Option<MismatchEffect>,
    not_defined: Option<NotDefined>,
    measured_acf: Option<Autocorrelation>,
    nominal_acf: Option<Autocorrelation>,
    measured_oscillation: Option<Oscillation>,
    nominal_oscillation: Option<Oscillation>,
    sentences: Vec<String>,
}

/// Diagnoses a loop from r, the measured y, the nominal output y0 and the evidence on
/// which the verdict rests ([`crate::mismatch_evidence`]; `None` when it could not be
/// formed, which makes the verdict inconclusive).
///
/// On regulation data (a set-point that does not change over the record) Ivar is not
/// defined: the diagnosis then has no Ivar and no verdict, says so in its first sentence,
/// and still reports the ACFs (the nominal one only when y0 − r is not constant, which it
/// is when the nominal loop sits at the set-point throughout). Ivar is not defined either
/// when y − r or y0 − r is constant to rounding ([`NotDefined`]); the constant one then has
/// no ACF. Any other failure of the indices, a non-finite Ivar included, is an error
/// rather than a verdict.
pub fn diagnose(
    set_point: &[f64],
    output: &[f64],
    nominal_output: &[f64],
    evidence: Option<Evidence>,
    settings: &DiagnosisSettings,
) -> Result<Diagnosis> {
    diagnose_segmented(
        set_point,
        output,
        nominal_output,
        &[set_point.len()],
        evidence,
        settings,
    )
}

/// Diagnoses a record made of separate segments (for example the automatic-mode periods
/// of a historian export), each concatenated in r, y and y0 with the lengths
/// `segment_lengths`; y0 of each segment must have been computed from that segment's
/// own start.
///
/// Ivar pools the samples: the population variances of y − r and y0 − r are taken over
/// all pooled samples, as if the segments were one record. The ACFs are pooled by
/// [`Autocorrelation::segmented`] (one mean and denominator, lagged products within
/// segments). One segment is [`diagnose`].
pub fn diagnose_segmented(
    set_point: &[f64],
    output: &[f64],
    nominal_output: &[f64],
    segment_lengths: &[usize],
    evidence: Option<Evidence>,
    settings: &DiagnosisSettings,
) -> Result<Diagnosis> {
    settings.validate()?;
    crate::error::check_len("output", output.len(), "set_point", set_point.len())?;
    crate::error::check_len(
        "nominal_output",
        nominal_output.len(),
        "set_point",
        set_point.len(),
    )?;
    let regulation = require_changing_set_point(set_point).is_err();
    let measured_error: Vec<f64> = output.iter().zip(set_point).map(|(y, r)| y - r).collect();
    let nominal_error: Vec<f64> = nominal_output
        .iter()
        .zip(set_point)
        .map(|(y, r)| y - r)
        .collect();
    // A constant error has no ACF; which one is constant decides what is not defined.
    let acf_of = |error: &[f64]| match Autocorrelation::segmented(
        error,
        segment_lengths,
        settings.max_lag,
    ) {
        Ok(acf) => Ok(Some(acf)),
        Err(Error::ZeroVariance { .. }) => Ok(None),
        Err(e) => Err(e),
    };
    let measured_acf = acf_of(&measured_error)?;
    let nominal_acf = acf_of(&nominal_error)?;
    let not_defined = if regulation {
        Some(NotDefined::RegulationData)
    } else if measured_acf.is_none() {
        Some(NotDefined::ConstantControlError {
            value: measured_error[0],
        })
    } else if nominal_acf.is_none() {
        Some(NotDefined::ConstantNominalError {
            value: nominal_error[0],
        })
    } else {
        None
    };
    let variance_index = match not_defined {
        Some(_) => None,
        None => Some(variance_index(set_point, output, nominal_output)?),
    };
    let measured_oscillation = measured_acf
        .as_ref()
        .and_then(|acf| oscillation(acf, settings.oscillation_depth));
    let nominal_oscillation = nominal_acf
        .as_ref()
        .and_then(|acf| oscillation(acf, settings.oscillation_depth));
    let diagnosis = Diagnosis {
        settings: *settings,
        variance_index,
        evidence: None,
        effect: None,
        not_defined,
        measured_acf,
        nominal_acf,
        measured_oscillation,
        nominal_oscillation,
        sentences: Vec::new(),
    };
    Ok(diagnosis.with_evidence(evidence))
}

impl Diagnosis {
    /// The diagnosis with the matched Ivar `evidence` (and its verdict and sentences) in
    /// place of what it had: [`diagnose_segmented`] of the same record with that
    /// evidence, so that the indices and ACFs can be formed while the evidence is
    /// estimated. Where Ivar is not defined the evidence is left out, as there.
    #[must_use]
    pub fn with_evidence(mut self, evidence: Option<Evidence>) -> Self {
        let defined = self.not_defined.is_none();
        self.evidence = if defined { evidence } else { None };
        self.effect = defined.then(|| {
            self.evidence.map_or(MismatchEffect::Inconclusive, |e| {
                e.effect(self.settings.ivar_lower, self.settings.ivar_upper)
            })
        });
        self.sentences = self.compose();
        self
    }

    /// Ivar (eq. 14); `None` when it is not defined (the set-point does not change over
    /// the record).
    pub fn variance_index(&self) -> Option<f64> {
        self.variance_index
    }
    /// The matched Ivar with its interval; `None` on regulation data and when none was
    /// given.
    pub fn evidence(&self) -> Option<&Evidence> {
        self.evidence.as_ref()
    }
    /// The verdict on the matched Ivar's interval; `None` when Ivar is not defined
    /// ([`Diagnosis::not_defined`]).
    pub fn effect(&self) -> Option<MismatchEffect> {
        self.effect
    }
    /// Why Ivar and the verdict are not defined; `None` when they are.
    pub fn not_defined(&self) -> Option<NotDefined> {
        self.not_defined
    }
    /// The settings used.
    pub fn settings(&self) -> &DiagnosisSettings {
        &self.settings
    }
    /// The ACF of y − r; `None` when y − r is constant, where no ACF exists.
    pub fn measured_acf(&self) -> Option<&Autocorrelation> {
        self.measured_acf.as_ref()
    }
    /// The ACF of y0 − r; `None` when y0 − r is constant (the nominal loop at the
    /// set-point throughout), where no ACF exists.
    pub fn nominal_acf(&self) -> Option<&Autocorrelation> {
        self.nominal_acf.as_ref()
    }
    /// The oscillation signature in the ACF of y − r, if any.
    pub fn measured_oscillation(&self) -> Option<Oscillation> {
        self.measured_oscillation
    }
    /// The oscillation signature in the ACF of y0 − r, if any.
    pub fn nominal_oscillation(&self) -> Option<Oscillation> {
        self.nominal_oscillation
    }
    /// The findings, one sentence each, in the order: Ivar, ACF, caveat.
    pub fn sentences(&self) -> &[String] {
        &self.sentences
    }

    fn compose(&self) -> Vec<String> {
        let s = &self.settings;
        let ivar = self.variance_index.unwrap_or(f64::NAN);
        let (index, lower, upper, level) = self
            .evidence
            .map_or((f64::NAN, f64::NAN, f64::NAN, 0.0), |e| {
                (e.index(), e.lower(), e.upper(), 100.0 * e.confidence())
            });
        let interval =
            format!("matched Ivar = {index:.3}, {level:.0} % interval [{lower:.3}, {upper:.3}]");
        let ivar_sentence = match (self.effect, self.not_defined) {
            (_, Some(NotDefined::ConstantControlError { value })) => format!(
                "Ivar is not defined: the control error y − r is constant ({value:.6}) \
                 although the set-point moves, so the set-point tracks the measurement (a \
                 loop in manual with set-point tracking) or both are one tag; the record \
                 holds nothing on how the loop controls. Assess a period in automatic."
            ),
            (_, Some(NotDefined::ConstantNominalError { value })) => format!(
                "Ivar is not defined: the nominal control error y0 − r is constant \
                 ({value:.6}), so the nominal loop tracks the set-point exactly and eq. 14 \
                 has no denominator; check the model and the controller's settings."
            ),
            (None, _) => "Ivar is not defined: the set-point does not change over the record \
                     (regulation data), so y0 − r has no nominal excitation to compare with; \
                     judge the model by the innovations (the controller's one-step prediction \
                     errors), which are white under a right model and disturbance model."
                .to_string(),
            (Some(MismatchEffect::Degrades), _) => format!(
                "{interval}, all above {:.3}: the mismatch degrades control at this tuning; \
                 re-identify the model, or detune (more move suppression) until it is done.",
                s.ivar_upper
            ),
            (Some(MismatchEffect::Helps), _) => format!(
                "{interval}, all below {:.3}: the mismatch happens to improve control at this \
                 tuning; keep the model, but expect the benefit to vanish if the tuning changes.",
                s.ivar_lower
            ),
            (Some(MismatchEffect::Negligible), _) => format!(
                "{interval}, within [{:.3}, {:.3}]: the mismatch does not matter for \
                 control at this tuning; no re-identification is needed on its account.",
                s.ivar_lower, s.ivar_upper
            ),
            (Some(_), _) if self.evidence.is_none() => format!(
                "Inconclusive: the record is too short to separate the mismatch's effect from \
                 noise (eq. 14 gives Ivar = {ivar:.3}, which noise alone inflates); record \
                 more set-point moves."
            ),
            (Some(_), _) => format!(
                "Inconclusive: {interval} straddles a threshold ({:.3} or {:.3}); the data do \
                 not decide whether the mismatch matters. Record more set-point moves (a longer \
                 record, larger steps) to narrow the interval.",
                s.ivar_lower, s.ivar_upper
            ),
        };
        let band = self
            .measured_acf
            .as_ref()
            .or(self.nominal_acf.as_ref())
            .map_or(f64::NAN, Autocorrelation::band);
        let lags = s.max_lag;
        let depth = -s.oscillation_depth.max(band);
        let acf_sentence = match (self.measured_oscillation, self.nominal_oscillation) {
            (Some(m), None) => format!(
                "The ACF of y − r changes sign at lag {} and reaches {:.2} at lag {} \
                 (band ±{band:.2}): oscillation, which the nominal loop does not show \
                 (the ACF of y0 − r has no negative lobe below {depth:.2} up to lag {lags}), \
                 so the mismatch causes it.",
                m.first_sign_change, m.most_negative_value, m.most_negative_lag
            ),
            (Some(m), Some(nominal)) => format!(
                "The ACF of y − r changes sign at lag {} and reaches {:.2} at lag {} \
                 (band ±{band:.2}): oscillation; the nominal loop oscillates too (the ACF of \
                 y0 − r changes sign at lag {}), so the tuning itself is oscillatory.",
                m.first_sign_change,
                m.most_negative_value,
                m.most_negative_lag,
                nominal.first_sign_change
            ),
            (None, Some(nominal)) => format!(
                "The ACF of y0 − r changes sign at lag {} and reaches {:.2} (band ±{band:.2}), \
                 that of y − r has no negative lobe below {depth:.2} up to lag {lags}: the \
                 nominal loop would oscillate and the mismatch damps it.",
                nominal.first_sign_change, nominal.most_negative_value
            ),
            (None, None) => format!(
                "The ACF of y − r has no negative lobe below {depth:.2} up to lag {lags} \
                 (band ±{band:.2}): no oscillation."
            ),
        };
        let acf_sentence = match (&self.measured_acf, &self.nominal_acf) {
            (Some(_), Some(_)) => acf_sentence,
            (Some(_), None) => format!(
                "{acf_sentence} The ACF of y0 − r is not defined: y0 − r is constant, the \
                 nominal loop stays at the set-point throughout."
            ),
            (None, Some(_)) => "The ACF of y − r is not defined: y − r is constant.".to_string(),
            (None, None) => {
                "The ACFs of y − r and y0 − r are not defined: both are constant.".to_string()
            }
        };
        let caveat = if ivar.is_finite() {
            format!(
                "Ivar of eq. 14 is {ivar:.3}: y0 also removes unmeasured disturbances and \
                 measurement noise, so eq. 14 exceeds 1 with any noise; the verdict rests on the \
                 matched Ivar, which compares the loop with its nominal twin under the same \
                 disturbances."
            )
        } else {
            "Ivar of eq. 14 is not defined here; where it is, y0 also removes unmeasured \
             disturbances and measurement noise, so it exceeds 1 with any noise, and the verdict \
             rests on the matched Ivar instead."
                .to_string()
        };
        vec![ivar_sentence, acf_sentence, caveat]
    }
}

impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.sentences.join(" "))
    }
}
