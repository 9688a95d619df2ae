//! What the evidence gives: the matched Ivar with its interval per CV, and the model
//! error it rests on.

use super::basis::laguerre_forms;
use super::dof::widened_replicates;
use crate::diagnosis::MismatchEffect;
use crate::error::{Error, Result};
/// The matched Ivar with its interval (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    pub(super) index: f64,
    pub(super) lower: f64,
    pub(super) upper: f64,
    pub(super) raw_index: f64,
    pub(super) model_error_length: usize,
    pub(super) block_length: usize,
    pub(super) replicates: usize,
    pub(super) confidence: f64,
}

impl Evidence {
    /// The matched Ivar: the median of the bootstrap's θ* (module documentation), or the
    /// plug-in index var(a)/V(ĝ) when more than half the replicates are unbounded.
    pub fn index(&self) -> f64 {
        self.index
    }
    /// The interval's lower end (not below zero; zero when every replicate is unbounded).
    pub fn lower(&self) -> f64 {
        self.lower
    }
    /// The interval's upper end.
    pub fn upper(&self) -> f64 {
        self.upper
    }
    /// θ̂ = var(y − r)/var(y − r − Φ·ĝ) at the estimate itself.
    pub fn raw_index(&self) -> f64 {
        self.raw_index
    }
    /// L_g, the model error's FIR length used (shortened from the setting only by the work
    /// budget or the record's length).
    pub fn model_error_length(&self) -> usize {
        self.model_error_length
    }
    /// The bootstrap's block length.
    pub fn block_length(&self) -> usize {
        self.block_length
    }
    /// The replicates run.
    pub fn replicates(&self) -> usize {
        self.replicates
    }
    /// The interval's coverage.
    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// The verdict the interval supports against the thresholds `ivar_lower` ≤ 1 ≤
    /// `ivar_upper`: `Degrades` when the whole interval lies above `ivar_upper`, `Helps`
    /// below `ivar_lower`, `Negligible` within both, else `Inconclusive`.
    pub fn effect(&self, ivar_lower: f64, ivar_upper: f64) -> MismatchEffect {
        if self.lower > ivar_upper {
            MismatchEffect::Degrades
        } else if self.upper < ivar_lower {
            MismatchEffect::Helps
        } else if self.lower >= ivar_lower && self.upper <= ivar_upper {
            MismatchEffect::Negligible
        } else {
            MismatchEffect::Inconclusive
        }
    }
}

/// The model error ΔG = G − G0 estimated by [`crate::mismatch_evidence_channels`]: an FIR of
/// `length` coefficients per channel (CV i, input j), lags 1..=length, in the record's
/// units, plus a constant per CV (an operating-point error). The inputs are the MVs and
/// then the record's measured disturbances (DVs), if any; a DV that held still over
/// every segment has no estimate (zero error, harm one).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelErrorEstimate {
    pub(super) n_outputs: usize,
    /// The MVs and DVs.
    pub(super) n_inputs: usize,
    pub(super) n_disturbances: usize,
    /// The score window W: L_g, and the tail's window when there is a tail.
    pub(super) length: usize,
    pub(super) fir_length: usize,
    pub(super) tail_functions: usize,
    /// Channel (i, j)'s impulse response over W at `(i·m + j)·length ..`.
    pub(super) fir: Vec<f64>,
    pub(super) constant: Vec<f64>,
    /// tr Cov(Δŝ_ij) of channel (i, j) at `i·m + j`.
    pub(super) step_noise: Vec<f64>,
    /// The harm of channel (i, j) at `i·m + j` (see [`ModelErrorEstimate::harm`]).
    pub(super) harm: Vec<f64>,
    pub(super) input_condition: f64,
    /// Channel (i, j)'s parameters in the record's units at `(i·m + j)·(L_g + K) ..`: the
    /// FIR's L_g coefficients of lags 1..=L_g, then the K tail functions' (zero for a DV
    /// that held still).
    pub(super) parameters: Vec<f64>,
    /// The tail's Laguerre pole.
    pub(super) tail_pole: f64,
    /// The K tail functions' impulse responses over the window's tail (function k at
    /// k·(W − L_g) ..), to expand parameters into impulse responses.
    pub(super) tail_basis: Vec<f64>,
    /// Per CV, the degrees of freedom of its scores' spread (Satterthwaite's effective
    /// number of blocks of its index's influence series; infinite when not formed).
    pub(super) score_dof: Vec<f64>,
    /// The kept replicates' δ* in the record's units, each laid out as `parameters` and
    /// then one constant per CV ([`crate::EvidenceSettings::kept_replicates`]).
    pub(super) replicate_parameters: Vec<Vec<f64>>,
    /// Per CV, whether it integrates: its channels and constant are then its rate's
    /// (module `integrating`), empty when none does.
    pub(super) integrating: Vec<bool>,
}

impl ModelErrorEstimate {
    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }
    /// The number of inputs of the model: the MVs m and the DVs q, m + q.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }
    /// The number of DVs q, the last inputs.
    pub fn n_disturbances(&self) -> usize {
        self.n_disturbances
    }
    /// W, the window of [`ModelErrorEstimate::impulse`] in samples: L_g for an FIR
    /// alone; with a tail, L_g plus the samples that hold all but 1e-4 of every tail
    /// function's energy (module documentation).
    pub fn length(&self) -> usize {
        self.length
    }
    /// L_g, the FIR part's length.
    pub fn fir_length(&self) -> usize {
        self.fir_length
    }
    /// K, the Laguerre functions of the tail (0 for an FIR alone).
    pub fn tail_functions(&self) -> usize {
        self.tail_functions
    }
    /// The impulse response of ΔG from MV `input` to CV `output`, lags 1..=W: the FIR's
    /// L_g coefficients, then the tail's (zero without a tail).
    pub fn impulse(&self, output: usize, input: usize) -> &[f64] {
        let start = (output * self.n_inputs + input) * self.length;
        &self.fir[start..start + self.length]
    }
    /// The harm of channel (`output`, `input`): the matched Ivar its estimated error alone
    /// would give, on the CV where it is furthest from one (|ln|), V_c(ĝ − ĝ_ij)/V_c(ĝ) —
    /// the variance of CV c's nominal control error with every other channel's estimated
    /// error removed, over that with all removed. One for a channel whose error does
    /// nothing to control; the channel ranking of [`crate::localise_mismatch`].
    pub fn harm(&self, output: usize, input: usize) -> f64 {
        self.harm[output * self.n_inputs + input]
    }
    /// The constant of CV `output` (its residual's offset).
    pub fn constant(&self, output: usize) -> f64 {
        self.constant[output]
    }
    /// The estimation noise's expected share of ‖Δŝ_ij‖², tr Cov(Δŝ_ij), for Δŝ_ij the
    /// step response over lags 1..=W of the channel's [`ModelErrorEstimate::impulse`]
    /// (its running sum), in the record's units squared. The covariance is the block
    /// bootstrap's (module documentation): the mean of δ*·δ*ᵀ over the replicates'
    /// changes δ* of the channel's parameters, carried through the impulse expansion and
    /// the running sum. Since E‖Δŝ_ij‖² = ‖Δs_ij‖² + tr Cov(Δŝ_ij), it is what the noise
    /// adds to the squared norm on average.
    pub fn step_noise_variance(&self, output: usize, input: usize) -> f64 {
        self.step_noise[output * self.n_inputs + input]
    }
    /// The variance inflation 1/(1 − ρ²) of the worst-separated MV, ρ the largest
    /// canonical correlation between the lags of its set-point-driven part (the
    /// instruments) and the other MVs' (the constant partialled out): 1 for
    /// one MV or uncorrelated MVs, large when the set-points moved the MVs together so
    /// that the data cannot tell their channels apart (infinite when they moved as one).
    pub fn input_condition(&self) -> f64 {
        self.input_condition
    }

    /// ΔĜ·u + ĉ per CV: the estimated model error's effect on each CV's residual, for the
    /// record's `inputs` (the MVs, then the DVs, in the units the estimate was made in)
    /// cut into segments of `segment_lengths`, each from rest as the estimate's design is.
    /// The tail is applied through its Laguerre recursion, exactly (not through the
    /// truncated impulse response of [`ModelErrorEstimate::impulse`]). With the residual
    /// e = y − ŷ, e − ΔĜ·u − ĉ is the disturbance the data show with the estimated model
    /// error removed, which the replay twin is run under (`docs/method.md` §9). For an
    /// integrating CV, whose estimate is its rate's, the effect is the rate's summed over
    /// each segment from rest: (1 − z⁻¹)⁻¹·(ΔĜ′·u + ĉ′).
    ///
    /// Fails when there is not one input per model input or their lengths are not the
    /// segments' total.
    pub fn effect(&self, inputs: &[&[f64]], segment_lengths: &[usize]) -> Result<Vec<Vec<f64>>> {
        self.effect_of(&self.parameters, &self.constant, inputs, segment_lengths)
    }

    /// The replicates whose change δ* of the estimate is kept
    /// ([`crate::EvidenceSettings::kept_replicates`]).
    pub fn kept_replicates(&self) -> usize {
        self.replicate_parameters.len()
    }

    /// [`ModelErrorEstimate::effect`] of the bootstrap's replicate `replicate` of the
    /// estimate, ĝ + δ*: what a twin that re-simulates the loop runs under for that
    /// replicate. Fails as [`ModelErrorEstimate::effect`] does, and for a replicate that is
    /// not kept.
    pub fn replicate_effect(
        &self,
        replicate: usize,
        inputs: &[&[f64]],
        segment_lengths: &[usize],
    ) -> Result<Vec<Vec<f64>>> {
        let Some(delta) = self.replicate_parameters.get(replicate) else {
            return Err(Error::InvalidSetting {
                setting: "replicate",
                value: replicate as f64,
                requirement: "must be one of the kept replicates",
            });
        };
        let split = self.parameters.len();
        let parameters: Vec<f64> = self
            .parameters
            .iter()
            .zip(&delta[..split])
            .map(|(a, b)| a + b)
            .collect();
        let constant: Vec<f64> = self
            .constant
            .iter()
            .zip(&delta[split..])
            .map(|(a, b)| a + b)
            .collect();
        self.effect_of(&parameters, &constant, inputs, segment_lengths)
    }

    /// The degrees of freedom of CV `output`'s bootstrap spread: the effective number of
    /// blocks of its index's influence series, which widens its interval from the
    /// normal's to Student's (infinite when there is no such series).
    pub fn score_dof(&self, output: usize) -> f64 {
        self.score_dof[output]
    }

    /// The impulse responses of the bootstrap's replicate `replicate` of the estimate,
    /// ĝ + δ*, laid out as [`ModelErrorEstimate::impulse`]'s: channel (i, j)'s lags
    /// 1..=W at `(i·(m + q) + j)·W ..`. Fails for a replicate that is not kept.
    pub fn replicate_impulses(&self, replicate: usize) -> Result<Vec<f64>> {
        let Some(delta) = self.replicate_parameters.get(replicate) else {
            return Err(Error::InvalidSetting {
                setting: "replicate",
                value: replicate as f64,
                requirement: "must be one of the kept replicates",
            });
        };
        let nb = self.fir_length + self.tail_functions;
        let window = self.length;
        let basis = (
            self.fir_length,
            self.tail_basis.as_slice(),
            window - self.fir_length,
        );
        let mut out = vec![0.0; self.fir.len()];
        let mut parameters = vec![0.0; nb];
        for (channel, target) in out.chunks_exact_mut(window).enumerate() {
            for (q, p) in parameters.iter_mut().enumerate() {
                *p = self.parameters[channel * nb + q] + delta[channel * nb + q];
            }
            super::basis::expand(&parameters, basis, 1.0, target);
        }
        Ok(out)
    }

    /// ΔG·u + c for the parameters `parameters` (laid out as the estimate's) and constants
    /// `constant`.
    fn effect_of(
        &self,
        parameters: &[f64],
        constant: &[f64],
        inputs: &[&[f64]],
        segment_lengths: &[usize],
    ) -> Result<Vec<Vec<f64>>> {
        let n: usize = segment_lengths.iter().sum();
        crate::channels::check_channels(
            "inputs",
            inputs,
            self.n_inputs,
            "the model-error estimate's inputs",
            n,
        )?;
        let (fir, tail) = (self.fir_length, self.tail_functions);
        let nb = fir + tail;
        let mut out: Vec<Vec<f64>> = constant.iter().map(|&c| vec![c; n]).collect();
        for (j, u) in inputs.iter().enumerate() {
            let forms = laguerre_forms(u, segment_lengths, self.tail_pole, tail);
            for (i, effect) in out.iter_mut().enumerate() {
                let theta = &parameters[(i * self.n_inputs + j) * nb..][..nb];
                if theta.iter().all(|&t| t == 0.0) {
                    continue;
                }
                let mut start = 0;
                for &length in segment_lengths {
                    for t in 0..length {
                        let at = start + t;
                        let mut sum = 0.0;
                        for (l, g) in theta[..fir].iter().enumerate() {
                            let lag = l + 1;
                            if t >= lag {
                                sum += g * u[at - lag];
                            }
                        }
                        if t > fir {
                            for (k, c) in theta[fir..].iter().enumerate() {
                                sum += c * forms[k][at - fir - 1];
                            }
                        }
                        effect[at] += sum;
                    }
                    start += length;
                }
            }
        }
        // An integrating CV's estimate is its rate's: its effect on the level is the
        // rate's effect summed, each segment from rest.
        for (effect, _) in out
            .iter_mut()
            .zip(&self.integrating)
            .filter(|(_, integrates)| **integrates)
        {
            let mut start = 0;
            for &length in segment_lengths {
                let mut level = 0.0;
                for v in &mut effect[start..start + length] {
                    level += *v;
                    *v = level;
                }
                start += length;
            }
        }
        if let Some(value) = out.iter().flatten().copied().find(|v| !v.is_finite()) {
            return Err(Error::NonFiniteIndex {
                quantity: "the model error's effect",
                value,
            });
        }
        Ok(out)
    }
}

/// How the interval of [`crate::mismatch_evidence_channels`] was formed, for every CV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct IntervalSettings {
    pub(super) model_error_length: usize,
    pub(super) block_length: usize,
    pub(super) replicates: usize,
    pub(super) confidence: f64,
}

impl IntervalSettings {
    /// The evidence of the replicates' indices `th` (θ* = var(a)/(V − D*), widened) and
    /// the plug-in index `raw_index`: the median and the percentile interval.
    pub(super) fn evidence(&self, mut th: Vec<f64>, raw_index: f64) -> Result<Evidence> {
        if !raw_index.is_finite() || raw_index < 0.0 || th.iter().any(|t| t.is_nan()) {
            return Err(Error::NonFiniteIndex {
                quantity: "the matched Ivar",
                value: raw_index,
            });
        }
        let replicates = self.replicates;
        let alpha = 1.0 - self.confidence;
        th.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            let position = q * (replicates - 1) as f64;
            let (lo, frac) = (position.floor() as usize, position.fract());
            let hi = (lo + 1).min(replicates - 1);
            if frac == 0.0 {
                th[lo]
            } else {
                th[lo] * (1.0 - frac) + th[hi] * frac
            }
        };
        // More than half the replicates without a positive nominal variance (an estimate
        // mostly noise) leave no median: the plug-in index stands, the interval unbounded.
        let median = quantile(0.5);
        // When even the interval's lower end is unbounded, the replicates say nothing about
        // the matched Ivar: the interval is everything, [0, ∞].
        let lower = quantile(alpha / 2.0);
        Ok(Evidence {
            index: if median.is_finite() {
                median
            } else {
                raw_index
            },
            lower: if lower.is_finite() { lower } else { 0.0 },
            upper: quantile(1.0 - alpha / 2.0),
            raw_index,
            model_error_length: self.model_error_length,
            block_length: self.block_length,
            replicates,
            confidence: self.confidence,
        })
    }
}

/// One CV's bootstrap of the estimate's effect on the nominal variance, in the record's
/// units: D*'s replicates, their widening, and var(y − r).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct TwinReplicates {
    pub(super) changes: Vec<f64>,
    /// For the kept replicates, the linear twin's V(ĝ + δ*) − V(ĝ) alone (without the
    /// index's own resampling).
    pub(super) linear_changes: Vec<f64>,
    pub(super) widening: f64,
    pub(super) error_variance: f64,
    /// The linear twin's nominal variance V(ĝ).
    pub(super) linear_variance: f64,
    /// Whether the CV has evidence at all.
    pub(super) defined: bool,
}

/// The matched Ivar of every CV of a record, and the model-error estimate it rests on.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEvidence {
    pub(super) evidence: Vec<Option<Evidence>>,
    pub(super) model_error: ModelErrorEstimate,
    pub(super) twin: Vec<TwinReplicates>,
    pub(super) interval: IntervalSettings,
}

impl ChannelEvidence {
    /// Per CV, the matched Ivar with its interval; `None` for a CV whose set-point does
    /// not change (Ivar is not defined there) or whose control error is constant.
    pub fn evidence(&self) -> &[Option<Evidence>] {
        &self.evidence
    }
    /// The estimated model error ΔG, for localisation.
    pub fn model_error(&self) -> &ModelErrorEstimate {
        &self.model_error
    }

    /// The matched Ivar of CV `cv` against another nominal twin than the linear one:
    /// `twin_variance` is var(y_twin − r) in the record's units, y_twin the configured
    /// controller run on G0 under the disturbance the data show with the estimated model
    /// error removed (the replay twin of a constrained loop, `docs/method.md` §9). The
    /// index is var(y − r)/var(y_twin − r); its interval takes the bootstrap's changes D*
    /// of the nominal variance that the estimate's error makes, widened as for the linear
    /// twin: θ* = var(y − r)/(V_twin − D*). For a linear controller V_twin is the linear
    /// twin's V(ĝ) and this is [`ChannelEvidence::evidence`]'s.
    ///
    /// `None` for a CV without evidence or a twin variance that is not positive and
    /// finite; fails as the evidence does for an index that is not finite.
    pub fn twin_evidence(&self, cv: usize, twin_variance: f64) -> Result<Option<Evidence>> {
        self.twin_evidence_resampled(cv, twin_variance, None)
    }

    /// [`ChannelEvidence::twin_evidence`] with the twin re-simulated under each kept
    /// replicate of the estimate: `replicate_variances[b]` is the twin's nominal variance
    /// under ĝ + δ*_b ([`ModelErrorEstimate::replicate_effect`]). The replicate's change
    /// is the linear bootstrap's D*_b with its linear twin's own part V(ĝ + δ*_b) − V(ĝ)
    /// replaced by the twin's V_twin(ĝ + δ*_b) − V_twin(ĝ): it keeps the joint resampling
    /// of the estimate's error and the index's scores, and takes the twin's sensitivity to
    /// the estimate's error (where a limit binds, the loop passes a model error at low
    /// frequencies that S0 would attenuate). For a linear controller the two parts are
    /// equal and this is the linear twin's interval over those replicates. The interval is
    /// formed from the kept replicates, widened as the linear twin's. `None` as
    /// [`ChannelEvidence::twin_evidence`], and when fewer than [`crate::MIN_REPLICATES`]
    /// variances, or more than were kept, are given.
    pub fn twin_evidence_resampled(
        &self,
        cv: usize,
        twin_variance: f64,
        replicate_variances: Option<&[f64]>,
    ) -> Result<Option<Evidence>> {
        let Some(twin) = self.twin.get(cv).filter(|t| t.defined) else {
            return Ok(None);
        };
        if !(twin_variance.is_finite() && twin_variance > 0.0) {
            return Ok(None);
        }
        let (changes, interval) = match replicate_variances {
            None => (twin.changes.clone(), self.interval),
            Some(variances) => {
                if variances.len() < super::MIN_REPLICATES
                    || variances.len() > twin.linear_changes.len()
                {
                    return Ok(None);
                }
                let changes: Vec<f64> = variances
                    .iter()
                    .zip(&twin.linear_changes)
                    .zip(&twin.changes)
                    .map(|((v, linear), d)| d - linear + (v - twin_variance))
                    .collect();
                let interval = IntervalSettings {
                    replicates: changes.len(),
                    ..self.interval
                };
                (changes, interval)
            }
        };
        let th = widened_replicates(&changes, twin.widening, twin.error_variance, twin_variance);
        interval
            .evidence(th, twin.error_variance / twin_variance)
            .map(Some)
    }

    /// The zone index of a zone-controlled CV `cv` against its replay twin:
    /// `loop_variance` is the variance of the loop's zone violation y − clamp(y, low,
    /// high), `twin_variance` that of the twin's (the configured controller, its zones
    /// included, run on G0 under the disturbance the data show with the estimated model
    /// error removed), both in the record's units, and `replicate_variances[b]` the
    /// twin's under the kept replicate b of the estimate
    /// ([`ModelErrorEstimate::replicate_effect`]). The index is
    /// loop_variance/twin_variance. Its interval takes, per kept replicate, the twin's
    /// change V_b − V_twin plus the bootstrap's joint part (D*_b less the linear twin's
    /// own change V(ĝ + δ*_b) − V(ĝ): the estimate's error against the index's own
    /// scores), scaled by V_twin/V(ĝ) since a violation has no scores of its own; widened
    /// about the median as the set-point index's, θ*_b = loop_variance/(V_twin − D*_b)
    /// (`docs/method.md` §9).
    ///
    /// `None` for a CV without evidence (its zone never moves, or no set-point moves
    /// excite it), a twin or loop variance that is not positive and finite, or fewer
    /// replicates than [`crate::MIN_REPLICATES`] (or more than were kept).
    ///
    /// # Errors
    /// As [`ChannelEvidence::twin_evidence`].
    pub fn zone_evidence(
        &self,
        cv: usize,
        loop_variance: f64,
        twin_variance: f64,
        replicate_variances: &[f64],
    ) -> Result<Option<Evidence>> {
        let Some(twin) = self.twin.get(cv).filter(|t| t.defined) else {
            return Ok(None);
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(twin_variance) && positive(loop_variance) && positive(twin.linear_variance))
            || replicate_variances.len() < super::MIN_REPLICATES
            || replicate_variances.len() > twin.linear_changes.len()
        {
            return Ok(None);
        }
        // The bootstrap's joint part (the estimate's error against the index's own
        // scores, D* less the linear twin's own change), taken relative to the linear
        // twin's variance and carried over to the zone's: the violation has no scores of
        // its own, and without this part the interval is too narrow.
        let relative = twin_variance / twin.linear_variance;
        let changes: Vec<f64> = replicate_variances
            .iter()
            .zip(&twin.linear_changes)
            .zip(&twin.changes)
            .map(|((v, linear), d)| relative * (d - linear) + (v - twin_variance))
            .collect();
        let interval = IntervalSettings {
            replicates: changes.len(),
            ..self.interval
        };
        let th = widened_replicates(&changes, twin.widening, loop_variance, twin_variance);
        interval
            .evidence(th, loop_variance / twin_variance)
            .map(Some)
    }
}
