//! Evidence that noise cannot fake: the loop compared with its nominal twin under the
//! *same* disturbances, the model error estimated by refined instrumental variables, and
//! a block-bootstrap interval whose coverage the calibration study of
//! `nomsens-scenarios` measures.
//!
//! # Why Ivar alone misleads on noisy data
//! For a linear controller, y = T0_r·r + S0·e with e = y − ŷ the model residual (eq. 4,
//! `docs/method.md` §2), and y0 = T0_r·r is what the loop would have done with a perfect
//! model *and no disturbances*. The residual is e = ΔG·u + v: the model error ΔG = G − G0
//! acting on the input, plus every disturbance and the noise, v. Eq. 14,
//! Ivar = var(y − r)/var(y0 − r), therefore exceeds one for a perfect model as soon as
//! there is noise: its numerator carries var(S0·v), its denominator nothing of the kind.
//!
//! # What this module computes instead
//! The nominal loop facing the same disturbances outputs y_nom = T0_r·r + S0·v, and since
//! y = T0_r·r + S0·(ΔG·u + v) exactly, **y_nom = y − S0·(ΔG·u)**. The **matched Ivar**
//! var(y − r)/var(y_nom − r) is one for a perfect model at any noise level and grows with
//! the harm the mismatch does, in tracking and in disturbance rejection alike. It needs
//! ΔG, which least squares on (u, e) cannot give in closed loop: u reacts to v.
//!
//! # The model error
//! Each channel's ΔG_ij is an FIR of lags 1..=L_g followed by K discrete Laguerre
//! functions of pole a starting at lag L_g + 1,
//! ΔG_ij(q) = Σ_(l ≤ L_g) g_l·q⁻ˡ + q^(−L_g)·Σ_(k < K) c_k·L_k(q),
//! L_k(q) = √(1 − a²)/(q − a)·((1 − a·q)/(q − a))^k, plus a constant per CV (an
//! operating-point error). The FIR holds the delays and the sharp start of the error, the
//! orthonormal Laguerre functions its smooth tail with few parameters (a tail of pole b is
//! held to within |(b − a)/(1 − a·b)|^K); [`EvidenceSettings::for_model`] sizes both from
//! the model. Few parameters matter: on the calibration study an FIR of 60 lags per
//! channel gave the matched Ivar five to twenty times the spread of this form.
//!
//! # Measured disturbances
//! A record with measured disturbances d (DVs, [`RecordedLoop::with_disturbances`]) has
//! ŷ = G0·u + G0d·d, so e = ΔG·u + ΔGd·d + v and y_nom = y − S0·(ΔG·u + ΔGd·d): each DV
//! is one more source of the model error, with its own FIR-and-tail channel per CV. A
//! measured DV is external to the loop (not computed from y; assumed independent of the
//! unmeasured disturbance v), so it is its own instrument, and it joins the set-points in
//! the first stage: the MVs' instruments are their parts driven by r and d. A DV that
//! holds still in every segment is a constant there, which the constant takes; its
//! channels are reported as no error.
//!
//! # The estimator, stage by stage
//! 1. **Instruments.** The set-point is external to the loop, so any function of it alone
//!    is uncorrelated with v. The best such instrument of u(t − l) is u's set-point-driven
//!    part ū = T_ur·r: it is estimated by least squares of each MV on the set-points'
//!    lags 0..[`FIRST_STAGE_LAGS`] and Laguerre forms (as many of [`FIRST_STAGE_TAILS`] as
//!    BIC chooses: a real loop that rings needs more than a damped one; pole S0's
//!    spectral radius, the nominal loop's slowest mode), and its lags and Laguerre forms
//!    instrument the regressors one for one (exactly identified). Each sample's fitted
//!    value comes from the fit without its fold ([`FIRST_STAGE_FOLDS`] folds of blocks
//!    of the nominal loop's settling time): a fit that saw the sample's disturbance would
//!    carry the feedback's response to it into the instrument and pull the estimate
//!    towards least squares.
//! 2. **Initial estimate.** Instrumental variables on the unfiltered equation.
//! 3. **Refinement** ([`EvidenceSettings::refinements`] times): an autoregressive model
//!    A(q) of the residual v̂ = e − U·ĝ (order by BIC up to
//!    [`EvidenceSettings::noise_order`]) whitens the equation, A·e = ΔG·(A·u) + A·v, and
//!    the instrumental-variable estimate is formed again on the filtered signals, each
//!    segment's first samples only as history (refined instrumental variables: Young;
//!    Gilson and Van den Hof for closed loops). Slow, drifting and stepping disturbances
//!    leave a nearly white equation error, which keeps the estimate efficient and its
//!    scores short-lived. A constant in the filtered equation is A(1)·c; where A(1) is
//!    near zero (a disturbance with a unit root) the level c is not identified and is
//!    taken as zero.
//! 4. **The index.** With Φ_i the columns of S0's row i applied to each regressor, the
//!    nominal control error is a_i − Φ_i·ĝ (a_i = y_i − r_i), and
//!    θ_i = var(a_i)/var(a_i − Φ_i·ĝ); its numerator is observed exactly.
//! 5. **The interval.** The truth differs from the estimate only through ĝ − g:
//!    D = V(ĝ) − V(g) = −2·(ĝ − g)ᵀc + (ĝ − g)ᵀH(ĝ − g), with c = Φᵀ(a − Φg − mean)/n
//!    and H the centred Gram of Φ. The estimate's error is linear in the scores,
//!    ĝ − g = K·Σ_t z̃(t)·ε(t), and c is a sum over samples too, so both are resampled
//!    together in moving blocks (the block bootstrap of the estimating equations and of
//!    the index's score), which keeps the correlation between the estimate's error and
//!    the index it enters: each replicate gives D*, and θ* = var(a)/(V(ĝ) − D*). The
//!    interval is the percentile interval of θ*, the index its median, with D*'s spread
//!    about its median widened by t_ν/z for the degrees of freedom ν of the scores'
//!    spread (Satterthwaite's effective number of blocks of the index's influence series,
//!    `dof.rs`): when the transients after a few set-point moves carry most of the
//!    scores, the spread is estimated from those few, and the standardised error has
//!    Student's tails (on the calibration study's slow disturbances ν is 10–40, the
//!    number of moves' order, and the normal interval covered 91–92 %). The block length
//!    is Politis and White's rule on the index's influence series, the blocks are drawn
//!    on a grid of sub-blocks from a ChaCha generator seeded by
//!    [`EvidenceSettings::seed`], so the same data give the same interval.
//!
//! # Assumptions
//! The set-point is external (not computed from y), it moves enough to identify ΔG (the
//! interval says how well it did), ΔG lies in the FIR-and-tail form, and the loop is
//! linear over the record (no saturation). Without set-point moves nothing identifies ΔG
//! and there is no verdict.
//!
//! # Cost
//! The designs are never formed: their cross products are sums of lagged products,
//! Toeplitz up to the rows' edges, formed in O(n·L) per pair of signals
//! (`lags.rs`), every sum of a Gram in one pass over the rows (chunk by chunk, so that each
//! signal is read from memory once), and their products with coefficients are FIR filters.
//! The sums are added in a fixed order, so the result does not depend on the number of
//! threads. No design's signals are held over the record: the regressors, the
//! instruments, the filtered equation and S0's rows of the design are formed a run of
//! samples at a time, each pass over them again (`stream.rs`), and what stays is a few
//! vectors per CV (its residuals and its influence series).

mod basis;
mod bootstrap;
mod design;
mod dof;
mod fit;
mod index;
mod instruments;
mod lags;
mod laguerre_products;
mod noise;
mod outcome;
mod settings;
mod siso;
mod stream;
#[cfg(test)]
mod test_support;
#[cfg(test)]
pub(crate) use test_support::{direct_prefilter, test_signal};

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result, check_len};
use crate::indices::{population_variance_of, require_changing_set_point};
use crate::record::RecordedLoop;
use crate::systems::NominalSensitivity;
use basis::{expand, laguerre_impulses};
use bootstrap::{BlockBootstrap, grid, politis_white};
use design::{Layout, SegmentRows, apply_within, block_sums, cross, gram};
pub(crate) use dof::student_two_sided_quantile;
use dof::{effective_blocks, t_widening, widened_replicates};
use fit::{CvFit, design_in, filtered_sources, fit_cv};
use index::{IndexForm, channel_design, index_sources};
use instruments::{first_stage, input_condition, inverse};
pub use outcome::{ChannelEvidence, Evidence, ModelErrorEstimate};
use outcome::{IntervalSettings, TwinReplicates};
use settings::MIN_MODEL_ERROR_LENGTH;
pub use settings::{
    DEFAULT_MODEL_ERROR_LENGTH, DEFAULT_NOISE_ORDER, DEFAULT_SEED, DEFAULT_TAIL_FUNCTIONS,
    EvidenceSettings, FIR_BEYOND_DELAY, FIRST_STAGE_FOLDS, FIRST_STAGE_LAGS, FIRST_STAGE_TAILS,
    MAX_NOISE_ORDER, MAX_TAIL_FUNCTIONS, MEMORY_HORIZON, MIN_REPLICATES, SAMPLES_PER_PARAMETER,
};
pub use siso::mismatch_evidence;
use stream::Runs;

/// The matched Ivar of each CV of a record of any shape (p CVs, m MVs; SISO is the 1 × 1
/// case) under the p × p nominal sensitivity S0, with bootstrap intervals, and the
/// model-error estimate ΔĜ (p × m FIRs with their tails) they rest on (module
/// documentation). One bootstrap draw of blocks serves every CV, so that the replicates
/// keep the CVs' joint errors.
///
/// `nominal_outputs` holds y0 per CV, as [`RecordedLoop::nominal_outputs`] gives it.
/// The record's measured disturbances, if any, are sources of the model error beside the
/// MVs (module documentation): ΔĜ then has m + q inputs, the DVs last.
/// Fails as [`mismatch_evidence`] does, and when no set-point changes at all.
pub fn mismatch_evidence_channels(
    record: &RecordedLoop<'_>,
    nominal_outputs: &[&[f64]],
    segment_lengths: &[usize],
    sensitivity: &NominalSensitivity,
    settings: &EvidenceSettings,
) -> Result<ChannelEvidence> {
    use rayon::prelude::*;

    settings.validate()?;
    let (p, n_mvs) = (record.n_outputs(), record.n_inputs());
    let n = record.n_samples();
    // The DVs that move within a segment are regressors and their own instruments; a DV
    // that holds still in every segment is a constant there, which the constant takes (its
    // channels are not identified: reported as no error).
    let moving_disturbances: Vec<usize> = record
        .disturbances()
        .iter()
        .enumerate()
        .filter(|(_, d)| {
            segment_lengths
                .iter()
                .scan(0usize, |start, &length| {
                    let segment = &d[*start..*start + length];
                    *start += length;
                    Some(segment.iter().any(|v| *v != segment[0]))
                })
                .any(|moves| moves)
        })
        .map(|(v, _)| v)
        .collect();
    // The sources of ΔG: the MVs, then the moving DVs.
    let m = n_mvs + moving_disturbances.len();
    crate::channels::check_channels(
        "nominal_output",
        nominal_outputs,
        p,
        "the record's outputs",
        n,
    )?;
    crate::channels::check_finite_channels("nominal_output", nominal_outputs)?;
    if sensitivity.n_channels() != p {
        return Err(Error::ChannelCount {
            what: "nominal sensitivity",
            expected: p,
            found: sensitivity.n_channels(),
            reason: "the record's outputs",
        });
    }
    let set_points = record.set_points();
    let moving: Vec<bool> = set_points
        .iter()
        .map(|r| require_changing_set_point(r).is_ok())
        .collect();
    if !moving.iter().any(|&b| b) {
        require_changing_set_point(set_points[0])?;
    }
    let total: usize = segment_lengths.iter().sum();
    check_len("segment lengths (their sum)", total, "set_point", n)?;
    // L_g within the record: SAMPLES_PER_PARAMETER samples per parameter of a CV's row and
    // of the first stage.
    let k_tail = settings.tail_functions;
    let parameters = n / SAMPLES_PER_PARAMETER;
    let first_stage_parameters =
        (p + moving_disturbances.len()) * (FIRST_STAGE_LAGS + FIRST_STAGE_TAILS[0]);
    let l_g = settings
        .model_error_length
        .min((parameters.saturating_sub(1) / m).saturating_sub(k_tail));
    let shortest = MIN_MODEL_ERROR_LENGTH.min(settings.model_error_length);
    if l_g < shortest || first_stage_parameters > parameters {
        return Err(Error::TooFewSamples {
            purpose: "the matched Ivar (10 samples per parameter)",
            required: SAMPLES_PER_PARAMETER
                * (m * (shortest + k_tail) + 1).max(first_stage_parameters),
            found: n,
        });
    }
    let layout = Layout {
        sources: m,
        fir: l_g,
        tail: k_tail,
        first_lag: 1,
    };
    let pg = layout.columns();
    let nb = layout.block();

    // Scale-free arithmetic: each CV's y-like signals divided by their largest |value|,
    // each MV by its own.
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let reciprocal = |m: f64| if m > 0.0 { 1.0 / m } else { 1.0 };
    let model_outputs = record.model_outputs();
    let outputs = record.outputs();
    let sy: Vec<f64> = (0..p)
        .map(|i| {
            reciprocal(
                largest(set_points[i])
                    .max(largest(outputs[i]))
                    .max(largest(model_outputs[i]))
                    .max(largest(nominal_outputs[i])),
            )
        })
        .collect();
    let sources: Vec<&[f64]> = record
        .inputs()
        .iter()
        .copied()
        .chain(
            moving_disturbances
                .iter()
                .map(|&v| record.disturbances()[v]),
        )
        .collect();
    let su: Vec<f64> = sources.iter().map(|u| reciprocal(largest(u))).collect();
    let scaled = |v: &[f64], s: f64| -> Vec<f64> { v.iter().map(|x| x * s).collect() };
    let difference = |x: &[f64], y: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(y).map(|(x, y)| (x - y) * s).collect()
    };
    // An integrating CV's equation is its rate's (module `integrating`).
    let e: Vec<Vec<f64>> = (0..p)
        .map(|i| {
            sensitivity.equation_of(
                i,
                difference(outputs[i], model_outputs[i], sy[i]),
                segment_lengths,
            )
        })
        .collect();
    let a: Vec<Vec<f64>> = (0..p)
        .map(|i| difference(outputs[i], set_points[i], sy[i]))
        .collect();
    let error_variance: Vec<f64> = (0..p)
        .map(|i| population_variance_of(|| a[i].iter().copied()))
        .collect();
    if p == 1 && (error_variance[0].is_nan() || error_variance[0] <= 0.0) {
        return Err(Error::ZeroVariance {
            signal: "y - r",
            quantity: "the matched Ivar",
            variance: error_variance[0],
        });
    }
    let segments: Vec<SegmentRows> = segment_lengths
        .iter()
        .scan(0usize, |start, &length| {
            let segment = (*start, *start..*start + length);
            *start += length;
            Some(segment)
        })
        .collect();
    let pole = settings.tail_pole;
    let u: Vec<Vec<f64>> = (0..m).map(|j| scaled(sources[j], su[j])).collect();

    // Stage 1: the instruments, the MVs' parts driven by the set-points and the DVs
    // (external both), and each DV itself.
    // The first stage's Laguerre pole follows the nominal loop's slowest mode.
    let first_pole = sensitivity.spectral_radius().clamp(0.0, 0.999);
    let exogenous: Vec<Vec<f64>> = (0..p)
        .map(|c| scaled(set_points[c], sy[c]))
        .chain(u[n_mvs..].iter().cloned())
        .collect();
    let mut u0 = first_stage(&u[..n_mvs], exogenous, &segments, first_pole, parameters)?;
    u0.extend(u[n_mvs..].iter().cloned());
    // The unfiltered equation's normal equations, the instruments' Gram and each CV's
    // cross products, the regressors (the MVs and their forms) and the instruments
    // streamed.
    let history = layout.first_lag + layout.fir;
    let width = m * (1 + k_tail);
    let mut unfiltered = Runs {
        sources: filtered_sources(&u, &[1.0], k_tail)
            .chain(filtered_sources(&u0, &[1.0], k_tail))
            .collect(),
        segments: &segments,
        pole,
        history,
    };
    let mut normal = DMatrix::zeros(pg, pg);
    let mut instruments_gram = DMatrix::zeros(pg, pg);
    let mut crosses = vec![DVector::zeros(pg); p];
    unfiltered.for_each_run(|run, rows| {
        let (x, z) = (design_in(layout, run, 0), design_in(layout, run, width));
        let piece = [(0, rows.clone())];
        normal += gram(&z, &x, &piece);
        if m > 1 {
            instruments_gram += gram(&z, &z, &piece);
        }
        for (sum, e) in crosses.iter_mut().zip(&e) {
            *sum += cross(&z, &e[run.origin..run.origin + rows.end], &piece);
        }
    })?;
    drop(unfiltered);
    let quantity = "the model-error estimate (its normal equations)";
    let initial_gain = inverse(&normal).ok_or(Error::NonFiniteIndex {
        quantity,
        value: f64::NAN,
    })?;
    // The MVs' separation (one MV is separated from none).
    let condition = if m > 1 {
        input_condition(&instruments_gram, m, l_g, k_tail)
    } else {
        1.0
    };

    // Stages 2 and 3, CV by CV.
    let fits: Vec<CvFit> = (0..p)
        .into_par_iter()
        .map(|i| {
            let theta = (&initial_gain * &crosses[i]).iter().copied().collect();
            fit_cv(
                &e[i],
                (layout, &u, &u0),
                (initial_gain.clone(), theta),
                &segments,
                settings,
                quantity,
            )
        })
        .collect::<Result<_>>()?;
    // The residuals e are done with.
    drop(e);
    let stacked = DVector::from_iterator(p * pg, fits.iter().flat_map(|f| f.theta.iter().copied()));
    if let Some(&value) = stacked.iter().find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteIndex {
            quantity: "the model error estimate",
            value,
        });
    }

    // Stage 4: each CV's index as a quadratic form and the gradient of its index, its
    // design streamed (`index.rs`).
    let filters = sensitivity.estimator_column_filters()?;
    let stream_of = |i: usize| Runs {
        sources: index_sources(&filters, i, (&u, &sy), k_tail),
        segments: &segments,
        pole,
        history: layout.first_lag + layout.fir,
    };
    struct CvIndex {
        form: IndexForm,
        variance: f64,
        /// The nominal control error's mean, (Σa − sᵀĝ)/n.
        mean: f64,
        /// ĉ = Φᵀ(â − mean)/n.
        gradient_part: DVector<f64>,
    }
    let indices: Vec<CvIndex> = (0..p)
        .into_par_iter()
        .map(|i| {
            let mut h = DMatrix::zeros(p * pg, p * pg);
            let (mut b, mut s) = (DVector::zeros(p * pg), DVector::zeros(p * pg));
            stream_of(i).for_each_run(|run, rows| {
                let design = |k: usize| channel_design(layout, run, k);
                let piece = [(0, rows.clone())];
                let len = rows.end;
                for k in 0..p {
                    for l in k..p {
                        let g = gram(&design(k), &design(l), &piece);
                        let mut block = h.view_mut((k * pg, l * pg), (pg, pg));
                        block += g;
                    }
                    let at = run.origin;
                    let mut part = b.rows_mut(k * pg, pg);
                    part += cross(&design(k), &a[i][at..at + len], &piece);
                    let mut part = s.rows_mut(k * pg, pg);
                    part += cross(&design(k), run.ones, &piece);
                }
            })?;
            for k in 0..p {
                for l in k + 1..p {
                    let upper = h.view((k * pg, l * pg), (pg, pg)).transpose();
                    h.view_mut((l * pg, k * pg), (pg, pg)).copy_from(&upper);
                }
            }
            let form = IndexForm {
                h,
                b,
                s,
                a_sum: a[i].iter().sum(),
                a_squares: lags::dot(&a[i], &a[i]),
                n: n as f64,
            };
            let variance = form.variance(&stacked);
            // Φᵀ(a − Φĝ − mean) = b − Hĝ − mean·s, with the mean (Σa − sᵀĝ)/n.
            let mean = (form.a_sum - form.s.dot(&stacked)) / n as f64;
            let gradient_part = (&form.b - &form.h * &stacked - &form.s * mean) / n as f64;
            Ok(CvIndex {
                form,
                variance,
                mean,
                gradient_part,
            })
        })
        .collect::<Result<_>>()?;

    // Stage 5: the block length from each index's influence series,
    // s_i(t) = Σ_k ε̂_k(t)·(Z̃_k·K_kᵀ·∇_k θ_i)(t), and the bootstrap.
    // Each fit's instruments z̃ (its prefilter applied to the set-point-driven parts, and
    // their forms), streamed over its rows.
    let instrument_runs = |k: usize| Runs {
        sources: filtered_sources(&u0, &fits[k].prefilter, k_tail).collect(),
        segments: &fits[k].rows,
        pole,
        history,
    };
    // Per CV: the rule's block length of its influence series, and its index's widening
    // for the degrees of freedom of its spread (`dof.rs`), from the series' sums over
    // blocks of that length.
    let rules: Vec<Option<(f64, f64, f64)>> = indices
        .par_iter()
        .enumerate()
        .map(|(i, index)| {
            if index.variance.is_nan() || index.variance <= 0.0 {
                return Ok(None);
            }
            let scale = 2.0 * error_variance[i] / (index.variance * index.variance);
            let mut influence = vec![0.0; n];
            let mut weighted = Vec::new();
            for (k, fit) in fits.iter().enumerate() {
                let grad = index.gradient_part.rows(k * pg, pg) * scale;
                let w = fit.gain.transpose() * grad;
                instrument_runs(k).for_each_run(|run, rows| {
                    weighted.resize(rows.end, 0.0);
                    let z = design_in(layout, run, 0);
                    apply_within(&z, w.as_slice(), &[(0, rows.clone())], &mut weighted);
                    let at = run.origin;
                    for t in rows {
                        influence[at + t] += fit.residual[at + t] * weighted[t];
                    }
                })?;
            }
            let own = politis_white(&influence);
            let length = (own.ceil() as usize).clamp(1, (n / 20).max(1));
            let dof = effective_blocks(&influence, length).unwrap_or(f64::INFINITY);
            Ok(Some((own, t_widening(dof, settings.confidence), dof)))
        })
        .collect::<Result<_>>()?;
    let mut block = 1.0f64;
    let mut widening = vec![1.0f64; p];
    let mut score_dof = vec![f64::INFINITY; p];
    for (i, rule) in rules.iter().enumerate() {
        if let Some((own, w, dof)) = *rule {
            block = block.max(own);
            widening[i] = w;
            score_dof[i] = dof;
        }
    }
    let block = (block.ceil() as usize).clamp(1, (n / 20).max(1));
    let (sub, per_block) = grid(n, block);
    let n_sub = n.div_ceil(sub);
    let fit_changes: Vec<DMatrix<f64>> = fits
        .par_iter()
        .enumerate()
        .map(|(k, fit)| {
            let mut scores = DMatrix::zeros(pg, n_sub);
            instrument_runs(k).for_each_run(|run, rows| {
                let z = design_in(layout, run, 0);
                let at = run.origin;
                let residual = &fit.residual[at..at + rows.end];
                block_sums(&z, residual, &[(0, rows)], sub, &mut scores, (at, 0));
            })?;
            Ok(&fit.gain * scores)
        })
        .collect::<Result<_>>()?;
    let mut changes = DMatrix::zeros(p * pg, n_sub);
    for (k, part) in fit_changes.iter().enumerate() {
        changes.rows_mut(k * pg, pg).copy_from(part);
    }
    // Centred: the bootstrap resamples scores of mean zero.
    let mean_change = changes.column_mean();
    for mut column in changes.column_iter_mut() {
        column -= &mean_change;
    }
    // Each CV's index scores per sub-block, Σ Φ(t)·(â(t) − mean), its design streamed
    // again with the nominal control error formed run by run.
    let index_scores: Vec<DMatrix<f64>> = indices
        .par_iter()
        .enumerate()
        .map(|(i, index)| {
            let mut sums = DMatrix::zeros(p * pg, n_sub);
            let mut nominal_error = Vec::new();
            let mut effect = Vec::new();
            stream_of(i).for_each_run(|run, rows| {
                let design = |k: usize| channel_design(layout, run, k);
                let piece = [(0, rows.clone())];
                let at = run.origin;
                nominal_error.clear();
                nominal_error.extend(a[i][at..at + rows.end].iter().map(|x| x - index.mean));
                effect.resize(rows.end, 0.0);
                for (k, fit) in fits.iter().enumerate() {
                    apply_within(&design(k), &fit.theta, &piece, &mut effect);
                    nominal_error[rows.clone()]
                        .iter_mut()
                        .zip(&effect[rows.clone()])
                        .for_each(|(x, f)| *x -= f);
                }
                for k in 0..p {
                    block_sums(
                        &design(k),
                        &nominal_error,
                        &piece,
                        sub,
                        &mut sums,
                        (at, k * pg),
                    );
                }
            })?;
            Ok(sums)
        })
        .collect::<Result<_>>()?;
    let centred: Vec<DMatrix<f64>> = indices.iter().map(|x| x.form.centred()).collect();
    let mut series: Vec<&DMatrix<f64>> = vec![&changes];
    series.extend(index_scores.iter());
    let mut bootstrap = BlockBootstrap::new(&series, per_block, settings.seed);
    let replicates = settings.replicates;
    let mut draws: Vec<DVector<f64>> = series.iter().map(|s| DVector::zeros(s.nrows())).collect();
    let mut thetas: Vec<Vec<f64>> = vec![Vec::new(); p];
    let mut channel_cov = vec![DMatrix::<f64>::zeros(nb, nb); p * m];
    let nf = n as f64;
    let replicate_sums = bootstrap.replicates(replicates);
    let mut changes_of_variance: Vec<Vec<f64>> = vec![Vec::with_capacity(replicates); p];
    // The first replicates' δ* (the stacked scaled parameters), for a twin that re-simulates.
    let mut kept_deltas: Vec<DVector<f64>> = Vec::with_capacity(settings.kept_replicates);
    for sums in replicate_sums.column_iter() {
        bootstrap.split(sums.as_slice(), &mut draws);
        let (delta, index_draws) = draws.split_first().expect("the changes come first");
        if kept_deltas.len() < settings.kept_replicates {
            kept_deltas.push(delta.clone());
        }
        for (i, q) in index_draws.iter().enumerate() {
            changes_of_variance[i]
                .push(-2.0 * delta.dot(q) / nf + delta.dot(&(&centred[i] * delta)));
        }
        for i in 0..p {
            for j in 0..m {
                let part = delta.rows(i * pg + j * nb, nb);
                channel_cov[i * m + j] += part * part.transpose();
            }
        }
    }
    // θ* = var(a)/(V(ĝ) − D*), with D*'s spread about its median widened for its degrees
    // of freedom (θ is monotone in D, so its quantiles follow D's).
    for (i, d) in changes_of_variance.iter().enumerate() {
        thetas[i] = widened_replicates(d, widening[i], error_variance[i], indices[i].variance);
    }
    let interval = IntervalSettings {
        model_error_length: l_g,
        block_length: sub * per_block,
        replicates,
        confidence: settings.confidence,
    };
    let mut evidence = Vec::with_capacity(p);
    for (i, th) in thetas.into_iter().enumerate() {
        if !moving[i] || error_variance[i].is_nan() || error_variance[i] <= 0.0 {
            evidence.push(None);
            continue;
        }
        let raw_index = error_variance[i] / indices[i].variance;
        evidence.push(Some(interval.evidence(th, raw_index)?));
    }
    // What an interval about another nominal variance needs (the replay twin's): per CV,
    // D*'s replicates and widening, in the record's units.
    let replicate_changes: Vec<TwinReplicates> = (0..p)
        .map(|i| {
            let to_record = 1.0 / (sy[i] * sy[i]);
            // The linear twin's own change of V under each kept replicate, V(ĝ + δ*) − V(ĝ).
            let linear_changes = kept_deltas
                .iter()
                .map(|delta| {
                    (indices[i].form.variance(&(&stacked + delta)) - indices[i].variance)
                        * to_record
                })
                .collect();
            TwinReplicates {
                linear_changes,
                changes: changes_of_variance[i]
                    .iter()
                    .map(|d| d * to_record)
                    .collect(),
                widening: widening[i],
                error_variance: error_variance[i] * to_record,
                linear_variance: indices[i].variance * to_record,
                defined: evidence[i].is_some(),
            }
        })
        .collect();

    // ΔĜ in the record's units: g_ij = ĝ_ij·su_j/sy_i, and the noise of its step response.
    // Each channel's harm: the matched Ivar its estimated error alone would give, on the
    // CV it moves most (in the sense of |ln|), V_i(ĝ − ĝ_kj)/V_i(ĝ): the nominal control
    // error with that channel's error put back.
    // Per channel of the record's inputs (the MVs, then every DV): the estimated source
    // of each, `None` for a DV that held still.
    let n_all = n_mvs + record.n_disturbances();
    let source_of: Vec<Option<usize>> = (0..n_all)
        .map(|j| {
            if j < n_mvs {
                Some(j)
            } else {
                moving_disturbances
                    .iter()
                    .position(|&v| v == j - n_mvs)
                    .map(|position| n_mvs + position)
            }
        })
        .collect();
    let mut harm = vec![1.0; p * m];
    for k in 0..p {
        for j in 0..m {
            // ĝ without channel (k, j): every other estimated error removed from the loop.
            let mut others_removed = stacked.clone();
            others_removed.rows_mut(k * pg + j * nb, nb).fill(0.0);
            let mut worst = 1.0f64;
            for index in &indices {
                if index.variance.is_nan() || index.variance <= 0.0 {
                    continue;
                }
                let ratio = index.form.variance(&others_removed) / index.variance;
                if ratio.is_finite() && ratio > 0.0 && ratio.ln().abs() > worst.ln().abs() {
                    worst = ratio;
                }
            }
            harm[k * m + j] = worst;
        }
    }

    let (tail_impulses, tail_window) = laguerre_impulses(pole, k_tail);
    let window = l_g + tail_window;
    let basis = (l_g, tail_impulses.as_slice(), tail_window);
    let mut fir = vec![0.0; p * n_all * window];
    let mut parameters = vec![0.0; p * n_all * nb];
    let mut constant = vec![0.0; p];
    let mut step_noise = vec![0.0; p * n_all];
    let mut channel_harm = vec![1.0; p * n_all];
    let mut steps = DMatrix::zeros(window, nb);
    let mut impulse = vec![0.0; window];
    for (i, fit) in fits.iter().enumerate() {
        for (column, &source) in source_of.iter().enumerate() {
            let Some(j) = source else { continue };
            let channel = i * n_all + column;
            channel_harm[channel] = harm[i * m + j];
            let scale = su[j] / sy[i];
            for (target, theta) in parameters[channel * nb..(channel + 1) * nb]
                .iter_mut()
                .zip(&fit.theta[j * nb..(j + 1) * nb])
            {
                *target = theta * scale;
            }
            let target = &mut fir[channel * window..(channel + 1) * window];
            expand(&fit.theta[j * nb..(j + 1) * nb], basis, scale, target);
            // Each parameter's step response, then tr(S·C·Sᵀ).
            for q in 0..nb {
                let mut unit = vec![0.0; nb];
                unit[q] = 1.0;
                expand(&unit, basis, scale, &mut impulse);
                let mut step = 0.0;
                for (t, h) in impulse.iter().enumerate() {
                    step += h;
                    steps[(t, q)] = step;
                }
            }
            let cov = &channel_cov[i * m + j] / replicates as f64;
            step_noise[channel] = (&steps * cov * steps.transpose()).trace().max(0.0);
        }
        constant[i] = fit.theta[layout.constant()] / sy[i];
    }
    // Scaled back to the record's units, an estimate of signals near the ends of f64's
    // range can overflow; it is then no estimate.
    if let Some(&value) = fir.iter().chain(&constant).find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteIndex {
            quantity: "the model error estimate",
            value,
        });
    }
    // The kept δ* in the record's units, laid out as `parameters` and then the constants.
    let replicate_parameters: Vec<Vec<f64>> = kept_deltas
        .iter()
        .map(|delta| {
            let mut out = vec![0.0; p * n_all * nb + p];
            for i in 0..p {
                for (column, &source) in source_of.iter().enumerate() {
                    let Some(j) = source else { continue };
                    let scale = su[j] / sy[i];
                    let channel = i * n_all + column;
                    for q in 0..nb {
                        out[channel * nb + q] = delta[i * pg + j * nb + q] * scale;
                    }
                }
                out[p * n_all * nb + i] = delta[i * pg + layout.constant()] / sy[i];
            }
            out
        })
        .collect();
    let model_error = ModelErrorEstimate {
        replicate_parameters,
        n_outputs: p,
        n_inputs: n_all,
        n_disturbances: record.n_disturbances(),
        length: window,
        fir_length: l_g,
        tail_functions: k_tail,
        fir,
        constant,
        step_noise,
        harm: channel_harm,
        parameters,
        tail_pole: pole,
        tail_basis: tail_impulses,
        score_dof,
        input_condition: condition,
        integrating: sensitivity.integrating.clone(),
    };
    Ok(ChannelEvidence {
        evidence,
        model_error,
        twin: replicate_changes,
        interval,
    })
}
