//! What to change in a channel: the estimated model error ΔĜ_ij turned into the terms a
//! step test gives, a gain ratio, an added (or removed) dead time and a time-constant
//! ratio, each with an interval from the same bootstrap as the matched Ivar's.
//!
//! # The channel's family
//! The corrected channel is G0_ij + ΔĜ_ij. It is fitted to the model channel's own shape,
//! stretched and shifted: with s0 the model channel's step response, n0 its delay (the
//! samples before its step response leaves zero) and σ(x) = s0(n0 + x) its undelayed
//! shape (cubic interpolation between samples, zero before the start, held after the
//! end), the family is
//!
//! s(t; ρ, d, r) = ρ·σ((t − n0 − d)/r),
//!
//! ρ the gain ratio, d the added dead time in samples (continuous, at least −n0) and r the
//! time-constant ratio: for a first-order-plus-dead-time channel K·e^(−θs)/(τ s + 1) it
//! is (ρ·K)·e^(−(θ + d·T)s)/(r·τ s + 1), and any model (a transfer function of any order,
//! a step-response table) keeps its shape. For an integrating CV the estimate and the
//! model are the rate's (module `integrating`), so the terms are those of the level's rate:
//! ρ the integrating gain's ratio.
//!
//! # The fit
//! Least squares of the corrected step response ŝ = s0 + Δŝ over the estimate's window
//! (lags 1..=W, [`ModelErrorEstimate::length`]), ρ in closed form for each (d, r): a grid
//! of whole dead times in [−min(n0, D), D] (D = [`MAX_ADDED_DEAD_TIME`], at most W/4)
//! and of [`TIME_CONSTANT_STEPS`] log-spaced ratios over [`TIME_CONSTANT_RANGE`] (both
//! holding the model itself, d = 0, r = 1), then golden-section refinement of d and ln r
//! in turn, each accepted only where it lowers the misfit.
//!
//! # The intervals
//! Each kept bootstrap replicate ĝ + δ* of the estimate
//! ([`ModelErrorEstimate::replicate_impulses`]) is fitted the same way, searched near the
//! estimate's terms (its dead time ±3 samples, its ratio within ×/÷ 2). The intervals are
//! centred on the fit, their half-width the replicates' standard deviation (of ln r for
//! the time constant) times Student's t quantile with the CV's degrees of freedom
//! ([`ModelErrorEstimate::score_dof`], as the matched Ivar's interval is widened),
//! simultaneous over the 3·M terms of the M channels fitted (Bonferroni: each at
//! 1 − α/(3M), α = 1 − `confidence`). A term whose interval reaches a bound of its search
//! range is not identified, nor are the dead time and the time constant of a channel whose
//! gain interval holds zero: such a term's interval is its whole range. A channel is
//! **resolved** when one of its intervals excludes the unchanged value (ρ = 1, d = 0,
//! r = 1); [`ChannelProposal::evidence`] is the largest distance of a fitted term from its
//! unchanged value in units of its interval's half-width (above one: resolved).
//!
//! # What is proposed
//! A resolved channel is proposed for change, its terms the fitted ones; any other keeps
//! the model's (1, 0, 1), consistent with the model. On a loop whose verdict shows no harm
//! nothing is proposed ([`Proposal::without_harm`]): the channels of one CV can share an
//! error of the estimate along a weakly identified direction of the closed loop, which
//! their intervals, each on its own, take for a change; conditioned on the verdict, a
//! perfect model's chance of a proposal is at most the verdict's false rate.
//!
//! Channels the model does not have (a step response that is zero over the window) have
//! no terms to scale and are not fitted.

use crate::error::{Error, Result};
use crate::evidence::{ModelErrorEstimate, student_two_sided_quantile};
use crate::systems::NominalModel;

/// The time-constant ratios the fit considers, (smallest, largest).
pub const TIME_CONSTANT_RANGE: (f64, f64) = (0.25, 4.0);

/// The log-spaced time-constant ratios of the fit's grid (odd, so that 1 is one of them).
pub const TIME_CONSTANT_STEPS: usize = 25;

/// The largest dead time, in samples, that the fit adds (or removes, up to the model's).
pub const MAX_ADDED_DEAD_TIME: usize = 30;

/// The fewest kept replicates that give intervals.
pub const MIN_PROPOSAL_REPLICATES: usize = 20;

/// A channel's terms: what multiplies the model's gain and time constant, and what adds
/// to its dead time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessTerms {
    /// The gain ratio ρ (plant over model).
    pub gain_ratio: f64,
    /// The added dead time d in samples (negative: the model's is too long).
    pub dead_time: f64,
    /// The time-constant ratio r (plant over model).
    pub time_constant_ratio: f64,
}

impl ProcessTerms {
    /// The model itself: ρ = 1, d = 0, r = 1.
    pub const UNCHANGED: Self = Self {
        gain_ratio: 1.0,
        dead_time: 0.0,
        time_constant_ratio: 1.0,
    };
}

/// One channel's proposal.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelProposal {
    /// The CV (output) index, from 0.
    pub output: usize,
    /// The input index (an MV, or a DV after the MVs), from 0.
    pub input: usize,
    /// The terms fitted to the estimate.
    pub fitted: ProcessTerms,
    /// Whether the channel is proposed for change: it is resolved, and the loop's verdict
    /// shows harm (see [`Proposal::without_harm`]).
    pub changed: bool,
    /// The terms proposed: the fitted ones for a changed channel, else
    /// [`ProcessTerms::UNCHANGED`].
    pub proposed: ProcessTerms,
    /// The gain ratio's interval.
    pub gain_ratio_interval: (f64, f64),
    /// The added dead time's interval, in samples.
    pub dead_time_interval: (f64, f64),
    /// The time-constant ratio's interval.
    pub time_constant_interval: (f64, f64),
    /// The largest distance of a fitted term from its unchanged value, in units of its
    /// interval's half-width (ln r for the time constant): above one the channel is
    /// resolved; infinite when a term moved and its replicates did not.
    pub evidence: f64,
    /// √(misfit/‖ŝ‖²): how much of the corrected step response the family leaves
    /// unexplained (0: it holds it exactly).
    pub misfit: f64,
}

impl ChannelProposal {
    /// Whether the data resolve the channel's error: an interval excludes its unchanged
    /// value.
    pub fn resolved(&self) -> bool {
        self.evidence > 1.0
    }
}

/// The proposal for every channel the model has (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    channels: Vec<ChannelProposal>,
    confidence: f64,
    replicates: usize,
    harm_shown: bool,
}

impl Proposal {
    /// Every channel fitted, in the model's order (CV by CV, inputs in order).
    pub fn channels(&self) -> &[ChannelProposal] {
        &self.channels
    }
    /// The channels whose error is resolved, the strongest evidence first.
    pub fn resolved(&self) -> Vec<&ChannelProposal> {
        let mut out: Vec<&ChannelProposal> =
            self.channels.iter().filter(|c| c.resolved()).collect();
        out.sort_by(|a, b| b.evidence.total_cmp(&a.evidence));
        out
    }
    /// The channels proposed for change, the strongest evidence first.
    pub fn changed(&self) -> Vec<&ChannelProposal> {
        let mut out: Vec<&ChannelProposal> = self.channels.iter().filter(|c| c.changed).collect();
        out.sort_by(|a, b| b.evidence.total_cmp(&a.evidence));
        out
    }
    /// Whether the loop's verdict shows harm (false after [`Proposal::without_harm`]).
    pub fn harm_shown(&self) -> bool {
        self.harm_shown
    }
    /// The proposal of a loop whose verdict shows no harm (no CV `degrades`): no channel
    /// is proposed for change, each keeps the model's terms, its fit and intervals kept. A
    /// channel whose error the data resolve but which does no harm at this tuning is no
    /// reason for a step test, and conditioning on the verdict keeps a perfect model's
    /// chance of a proposal at most the verdict's false rate: a CV's channels can share
    /// one error of the estimate (a weakly identified direction of the closed loop) that
    /// the channels' intervals, each on its own, take for a change.
    pub fn without_harm(mut self) -> Self {
        for c in &mut self.channels {
            c.changed = false;
            c.proposed = ProcessTerms::UNCHANGED;
        }
        self.harm_shown = false;
        self
    }
    /// The simultaneous confidence of the intervals.
    pub fn confidence(&self) -> f64 {
        self.confidence
    }
    /// The replicates the intervals were formed from.
    pub fn replicates(&self) -> usize {
        self.replicates
    }
}

/// Fits every channel of `model` to the estimate and its kept replicates (module
/// documentation), the intervals simultaneous at `confidence`.
///
/// `model` is the one the estimate was made against (for integrating CVs, their rates).
/// Fails when the estimate's shape is not the model's, when fewer than
/// [`MIN_PROPOSAL_REPLICATES`] replicates were kept
/// ([`crate::EvidenceSettings::kept_replicates`]), or when `confidence` is not in (0, 1).
pub fn propose_channels(
    estimate: &ModelErrorEstimate,
    model: &NominalModel,
    confidence: f64,
) -> Result<Proposal> {
    let (p, m) = (model.n_outputs(), model.n_inputs());
    crate::localise::check_shape(estimate, model)?;
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(Error::InvalidSetting {
            setting: "confidence",
            value: confidence,
            requirement: "must lie in (0, 1)",
        });
    }
    let replicates = estimate.kept_replicates();
    if replicates < MIN_PROPOSAL_REPLICATES {
        return Err(Error::InvalidSetting {
            setting: "kept_replicates",
            value: replicates as f64,
            requirement: "must be at least 20 for the proposal's intervals",
        });
    }
    let window = estimate.length();
    let replicate_impulses: Vec<Vec<f64>> = (0..replicates)
        .map(|b| estimate.replicate_impulses(b))
        .collect::<Result<_>>()?;
    // The model's step responses, long enough for the slowest stretch of the window.
    let horizon = 5 * window + 2;
    let mut shapes: Vec<Option<Shape>> = vec![None; p * m];
    for j in 0..m {
        let mut step = vec![vec![0.0; horizon + 1]; m];
        step[j].fill(1.0);
        let inputs: Vec<&[f64]> = step.iter().map(Vec::as_slice).collect();
        for (i, response) in model.simulate_channels(&inputs)?.into_iter().enumerate() {
            shapes[i * m + j] = Shape::new(response, window);
        }
    }
    let fitted_count = shapes.iter().flatten().count();
    let alpha = (1.0 - confidence) / (3 * fitted_count.max(1)) as f64;
    let mut channels = Vec::with_capacity(fitted_count);
    let mut target = vec![0.0; window];
    for i in 0..p {
        let t = student_two_sided_quantile(alpha, estimate.score_dof(i));
        for j in 0..m {
            let Some(shape) = &shapes[i * m + j] else {
                continue;
            };
            shape.corrected(estimate.impulse(i, j), &mut target);
            let point = shape.fit(&target, None);
            let mut terms: Vec<[f64; 3]> = Vec::with_capacity(replicates);
            for impulses in &replicate_impulses {
                let channel = (i * m + j) * window;
                shape.corrected(&impulses[channel..channel + window], &mut target);
                let fit = shape.fit(&target, Some(&point));
                terms.push([fit.gain, fit.dead_time, fit.time_constant.ln()]);
            }
            channels.push(proposal_of((i, j), &point, &terms, t, shape.bounds()));
        }
    }
    if let Some(value) = channels
        .iter()
        .flat_map(|c| [c.fitted.gain_ratio, c.fitted.dead_time, c.misfit])
        .find(|v| !v.is_finite())
    {
        return Err(Error::NonFiniteIndex {
            quantity: "a channel's fitted terms",
            value,
        });
    }
    Ok(Proposal {
        channels,
        confidence,
        replicates,
        harm_shown: true,
    })
}

/// The proposal of channel (`output`, `input`) from its fit and its replicates' terms
/// (ρ, d, ln r), at the simultaneous quantile `z`; `bounds` are the search ranges of d
/// and ln r. A term whose interval reaches a bound of its range is not identified by the
/// data (the search cannot see the values it allows), nor are the dead time and time
/// constant of a channel whose gain interval holds zero: such a term's interval is its
/// whole range, and it resolves nothing.
fn proposal_of(
    (output, input): (usize, usize),
    point: &Fit,
    terms: &[[f64; 3]],
    z: f64,
    bounds: [(f64, f64); 2],
) -> ChannelProposal {
    let spread = |k: usize| {
        let n = terms.len() as f64;
        let mean = terms.iter().map(|t| t[k]).sum::<f64>() / n;
        (terms.iter().map(|t| (t[k] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    let centre = [point.gain, point.dead_time, point.time_constant.ln()];
    let unchanged = [1.0, 0.0, 0.0];
    let mut evidence = 0.0f64;
    let mut intervals = [(0.0, 0.0); 3];
    // A gain whose interval holds zero does not show the channel at all: its shape (dead
    // time, time constant) is then not identified either.
    let gain_half = z * spread(0);
    let shown = (point.gain - gain_half) * (point.gain + gain_half) > 0.0;
    for k in 0..3 {
        let half = z * spread(k);
        if k > 0 {
            let (lo, hi) = bounds[k - 1];
            if !shown || centre[k] - half <= lo || centre[k] + half >= hi {
                intervals[k] = (lo, hi);
                continue;
            }
        }
        let distance = (centre[k] - unchanged[k]).abs();
        let standardised = if distance == 0.0 {
            0.0
        } else if half > 0.0 {
            distance / half
        } else {
            f64::INFINITY
        };
        evidence = evidence.max(standardised);
        intervals[k] = (centre[k] - half, centre[k] + half);
    }
    let fitted = ProcessTerms {
        gain_ratio: point.gain,
        dead_time: point.dead_time,
        time_constant_ratio: point.time_constant,
    };
    ChannelProposal {
        output,
        input,
        fitted,
        changed: evidence > 1.0,
        proposed: if evidence > 1.0 {
            fitted
        } else {
            ProcessTerms::UNCHANGED
        },
        gain_ratio_interval: intervals[0],
        dead_time_interval: intervals[1],
        time_constant_interval: (intervals[2].0.exp(), intervals[2].1.exp()),
        evidence,
        misfit: point.misfit,
    }
}

/// A model channel's step response and its undelayed shape.
#[derive(Debug, Clone)]
struct Shape {
    /// s0(t), t = 0 ..= horizon (s0(0) = 0).
    step: Vec<f64>,
    /// n0: s0(t) = 0 for t ≤ n0.
    delay: usize,
    /// The estimate's window W.
    window: usize,
}

/// One fit: the terms and the relative misfit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Fit {
    gain: f64,
    dead_time: f64,
    time_constant: f64,
    misfit: f64,
}

impl Shape {
    /// The shape of a step response `step` (from sample 0), or `None` when it is zero over
    /// the window (a channel the model does not have, or whose delay the window does not
    /// reach).
    fn new(step: Vec<f64>, window: usize) -> Option<Self> {
        let largest = step[1..=window].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !(largest > 0.0 && largest.is_finite()) {
            return None;
        }
        let first = step[1..].iter().position(|v| v.abs() > 1e-12 * largest)? + 1;
        Some(Self {
            step,
            delay: first - 1,
            window,
        })
    }

    /// ŝ = s0 + Δŝ over lags 1..=W into `out`, from the error's impulse response.
    fn corrected(&self, error_impulse: &[f64], out: &mut [f64]) {
        let mut error_step = 0.0;
        for (t, (o, h)) in out.iter_mut().zip(error_impulse).enumerate() {
            error_step += h;
            *o = self.step[t + 1] + error_step;
        }
    }

    /// σ(x) = s0(n0 + x): zero before the start, cubic (Catmull–Rom) between samples, held
    /// after the end.
    fn sigma(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let last = self.step.len() - 1;
        let position = self.delay as f64 + x;
        if position >= last as f64 {
            return self.step[last];
        }
        let k = position.floor() as usize;
        let f = position - k as f64;
        let at = |i: isize| -> f64 {
            if i <= self.delay as isize {
                0.0
            } else {
                self.step[(i as usize).min(last)]
            }
        };
        let k = k as isize;
        let (p0, p1, p2, p3) = (at(k - 1), at(k), at(k + 1), at(k + 2));
        p1 + 0.5
            * f
            * (p2 - p0
                + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0)))
    }

    /// The search ranges of the added dead time d and of ln r.
    fn bounds(&self) -> [(f64, f64); 2] {
        let d_max = MAX_ADDED_DEAD_TIME.min(self.window / 4).max(2) as f64;
        [
            (-(self.delay as f64).min(d_max), d_max),
            (TIME_CONSTANT_RANGE.0.ln(), TIME_CONSTANT_RANGE.1.ln()),
        ]
    }

    /// The misfit and gain of (d, r) against `target`: Σŝ² − (Σŝσ)²/Σσ² and the gain.
    fn evaluate(&self, target: &[f64], dead_time: f64, ratio: f64) -> (f64, f64) {
        let (mut cross, mut energy, mut own) = (0.0, 0.0, 0.0);
        for (t, s) in target.iter().enumerate() {
            let g = self.sigma((t as f64 + 1.0 - self.delay as f64 - dead_time) / ratio);
            cross += s * g;
            energy += g * g;
            own += s * s;
        }
        if energy > 0.0 {
            ((own - cross * cross / energy).max(0.0), cross / energy)
        } else {
            (own, 0.0)
        }
    }

    /// The least-squares terms of `target` (module documentation); with `near`, the grid
    /// is the one about a fit's terms.
    fn fit(&self, target: &[f64], near: Option<&Fit>) -> Fit {
        let [(d_min, d_max), (r_min, r_max)] = self.bounds();
        let log_step = (r_max - r_min) / (TIME_CONSTANT_STEPS - 1) as f64;
        let (dead_times, log_ratios): (Vec<f64>, Vec<f64>) = match near {
            None => (
                (d_min as i64..=d_max as i64).map(|d| d as f64).collect(),
                (0..TIME_CONSTANT_STEPS)
                    .map(|k| (k as f64 - (TIME_CONSTANT_STEPS / 2) as f64) * log_step)
                    .collect(),
            ),
            Some(near) => {
                let d0 = near.dead_time.round();
                let l0 = near.time_constant.ln();
                (
                    (-3..=3)
                        .map(|k| d0 + k as f64)
                        .filter(|d| (d_min..=d_max).contains(d))
                        .collect(),
                    (-6..=6)
                        .map(|k| l0 + k as f64 * (2.0f64.ln() / 6.0))
                        .filter(|l| (r_min..=r_max).contains(l))
                        .collect(),
                )
            }
        };
        let own: f64 = target.iter().map(|s| s * s).sum();
        let mut best = (f64::INFINITY, 0.0, 0.0, 1.0);
        for &d in &dead_times {
            for &l in &log_ratios {
                let (misfit, gain) = self.evaluate(target, d, l.exp());
                if misfit < best.0 {
                    best = (misfit, gain, d, l);
                }
            }
        }
        // Refinement: d and ln r in turn, each accepted only where it lowers the misfit
        // beyond rounding.
        let tolerance = 1e-12 * own;
        for _ in 0..3 {
            let (misfit, _, d, l) = best;
            let (lo, hi) = ((d - 1.0).max(d_min), (d + 1.0).min(d_max));
            let (x, value, g) = golden(lo, hi, |x| self.evaluate(target, x, l.exp()));
            if value < misfit - tolerance {
                best = (value, g, x, l);
            }
            let (misfit, _, d, l) = best;
            let (lo, hi) = ((l - log_step).max(r_min), (l + log_step).min(r_max));
            let (x, value, g) = golden(lo, hi, |x| self.evaluate(target, d, x.exp()));
            if value < misfit - tolerance {
                best = (value, g, d, x);
            }
        }
        let (misfit, gain, dead_time, log_ratio) = best;
        Fit {
            gain,
            dead_time,
            time_constant: log_ratio.exp(),
            misfit: if own > 0.0 {
                (misfit / own).sqrt()
            } else {
                0.0
            },
        }
    }
}

/// The minimum of `f` (value and gain) over [lo, hi] by golden-section search: the
/// point, its value and its gain.
fn golden(lo: f64, hi: f64, f: impl Fn(f64) -> (f64, f64)) -> (f64, f64, f64) {
    const RATIO: f64 = 0.618_033_988_749_894_8;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - RATIO * (b - a);
    let mut d = a + RATIO * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..30 {
        if fc.0 < fd.0 {
            b = d;
            d = c;
            fd = fc;
            c = b - RATIO * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + RATIO * (b - a);
            fd = f(d);
        }
    }
    if fc.0 < fd.0 {
        (c, fc.0, fc.1)
    } else {
        (d, fd.0, fd.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(gain: f64, pole: f64, delay: usize, horizon: usize) -> Vec<f64> {
        (0..=horizon)
            .map(|t| {
                if t <= delay {
                    0.0
                } else {
                    gain * (1.0 - pole.powi((t - delay) as i32))
                }
            })
            .collect()
    }

    /// The model itself is fitted as unchanged, exactly.
    #[test]
    fn the_model_fits_itself() {
        let w = 60;
        let shape = Shape::new(first_order(2.0, 0.9, 3, 5 * w + 2), w).expect("a channel");
        let mut target = vec![0.0; w];
        shape.corrected(&vec![0.0; w], &mut target);
        let fit = shape.fit(&target, None);
        assert_eq!(
            (fit.gain, fit.dead_time, fit.time_constant),
            (1.0, 0.0, 1.0)
        );
        assert_eq!(fit.misfit, 0.0);
    }

    /// A first-order channel's gain, dead time and time constant changed are recovered:
    /// the gain to 1e-3, the dead time to 0.05 samples, the time constant to 2 %.
    #[test]
    fn a_first_order_channels_terms_are_recovered() {
        let w = 120;
        let tau = 12.0f64;
        let pole = (-1.0 / tau).exp();
        let shape = Shape::new(first_order(1.5, pole, 4, 5 * w + 2), w).expect("a channel");
        for (gain, extra, ratio) in [(0.6, 0, 1.0), (1.0, 2, 1.0), (1.0, 0, 2.0), (1.3, 1, 0.5)] {
            let plant = first_order(1.5 * gain, (-1.0 / (ratio * tau)).exp(), 4 + extra, w + 1);
            let target: Vec<f64> = plant[1..=w].to_vec();
            let fit = shape.fit(&target, None);
            assert!((fit.gain - gain).abs() < 1e-3, "{gain}: {fit:?}");
            assert!(
                (fit.dead_time - extra as f64).abs() < 0.05,
                "{extra}: {fit:?}"
            );
            assert!(
                (fit.time_constant / ratio - 1.0).abs() < 0.02,
                "{ratio}: {fit:?}"
            );
        }
    }

    /// Golden-section search finds a parabola's minimum to 1e-6.
    #[test]
    fn golden_finds_a_minimum() {
        let (x, value, _) = golden(-1.0, 2.0, |x| ((x - 0.3).powi(2), 0.0));
        assert!((x - 0.3).abs() < 1e-6 && value < 1e-12);
    }
}
