//! Evidence that noise cannot fake: the loop compared with its nominal twin under the
//! *same* disturbances, the model error estimated with the set-point as instrument, and a
//! block-bootstrap confidence interval.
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
//! y = T0_r·r + S0·(ΔG·u + v) exactly,
//!
//! **y_nom = y − S0·(ΔG·u)**: the recorded output with the mismatch's effect removed.
//!
//! The **matched Ivar** var(y − r)/var(y_nom − r) is one for a perfect model at any noise
//! level and grows with the harm the mismatch does, in tracking and in disturbance
//! rejection alike. It needs ΔG, which least squares on (u, e) cannot give in closed loop
//! (u reacts to v, so it is correlated with it). The set-point is external to the loop and
//! uncorrelated with v, so anything computed from it alone is a valid instrument. The best
//! such signal at hand is y0 = T0_r·r itself: noise-free, driven by r only, and strongly
//! correlated with the input's set-point-driven part. ΔG is estimated as an FIR of `L_g`
//! coefficients (plus a constant, for an operating-point error) by two-stage least squares
//! with instruments y0(k + lead − j), j < L_z = L_g + [`OVER_IDENTIFICATION`], and 1 (lead
//! = the model's input delay nk, [`EvidenceSettings::instrument_lead`]). The model error
//! is an open-loop quantity, short-lived even when the real loop rings for a long time.
//!
//! # The tail
//! A plant slower than its model (a time-constant error) has a ΔG that outlives any FIR
//! the record can afford: the part beyond L_g is left in the residual, and where the MVs'
//! set-point-driven parts are correlated the fit moves it into the CV's other channels.
//! With [`EvidenceSettings::tail_functions`] K > 0 each channel's ΔG is the FIR of lags
//! 1..=L_g followed by K discrete Laguerre functions of pole a
//! ([`EvidenceSettings::tail_pole`]) starting at lag L_g + 1,
//!
//! ΔG_ij(q) = Σ_(l ≤ L_g) g_l·q⁻ˡ + q^(−L_g)·Σ_(k < K) c_k·L_k(q),
//! L_k(q) = √(1 − a²)/(q − a)·((1 − a·q)/(q − a))^k,
//!
//! an orthonormal basis of decaying responses that holds a slow tail with K parameters:
//! a tail of pole b is held to within |(b − a)/(1 − a·b)|^K of its energy. The regressors
//! of the tail are the MVs' Laguerre-filtered forms (one first-order recursion per
//! function, from each segment's zero state) at lag L_g + 1, estimated with the FIR's in
//! the same two-stage least squares and bootstrap; the instruments stay y0's lags.
//! [`EvidenceSettings::for_model`] takes a from the model's memory
//! (0.01^(1/memory)). [`ModelErrorEstimate::impulse`] is then ΔĜ over the window W =
//! L_g + the samples that hold all but 1e-4 of every tail function's energy.
//!
//! # The interval
//! The estimate is linear in the residual: ĝ = K·Zᵀe with K·U = I, so a perturbed residual
//! changes it by K·Zᵀv. The score z(t)·v̂(t) of v̂ = e − U·ĝ is coloured (v̂ is S-filtered
//! noise), so it is resampled in blocks: its sums over non-overlapping blocks of
//! max(L_g, ⌈1.5·n^(1/3)⌉) samples, centred (an over-identified estimator's residual is not
//! orthogonal to every instrument), are drawn with replacement (the block bootstrap of the
//! estimating equation), and each replicate's estimate is ĝ* = ĝ + K·Σ Ψ*. A replicate
//! costs n/block additions of p_z-vectors, so 200 of them are cheap at any length. The
//! interval is the basic bootstrap interval [2θ̂ − q_(1−α/2), 2θ̂ − q_(α/2)] and the
//! reported index is bias-corrected, 2θ̂ − mean(θ*). The draws come from a ChaCha
//! generator seeded by [`EvidenceSettings::seed`], so the same data give the same interval.
//!
//! # Assumptions
//! The set-point is external (not computed from y), it moves enough to identify ΔG (the
//! interval says how well it did), ΔG settles within `L_g` samples (or, with a tail,
//! beyond them as the Laguerre functions can follow), and the loop is linear
//! over the record (no saturation). Without set-point moves nothing identifies ΔG and there
//! is no verdict.
//!
//! # Cost
//! One pass over the record builds the instruments and regressors in chunks of
//! [`CHUNK_ROWS`] rows and accumulates their cross products, about n·(p_z + p_g)² multiply-
//! adds for p_z = L_z + 1 and p_g = m·(L_g + K) + 1; a second pass forms v̂ and the block
//! scores (n·(p_g + p_z)). Above [`WORK_BUDGET`] multiply-adds in the first pass L_g is
//! shortened.
//!
//! Memory: besides the record, the scaled MVs and their K Laguerre forms are kept for the
//! whole record (m·(1 + K) signals). The index's regressors, S0's p² channels applied to
//! each MV, its Laguerre forms and 1 (p²·(m·(1 + K) + 1) signals), are not: the p·(m + 1)
//! filters (S0's input channel k on MV j or 1, the Laguerre recursions after it) run once
//! forward through the record, a block of 16 chunks at a time, into a
//! buffer of that block plus its look-back, while the cross products of the block before
//! are formed beside them (two blocks in memory). The sums are added in a fixed order, so
//! the result does not depend on the number of threads.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::{Error, Result, check_len};
use crate::indices::{population_variance_of, require_changing_set_point};
use crate::record::RecordedLoop;
use crate::systems::{ColumnFilter, NominalModel, NominalSensitivity};
use std::ops::Range;

/// The default seed of the bootstrap's generator.
pub const DEFAULT_SEED: u64 = 0x006e_6f6d_7365_6e73;

/// The rows of regressors built at a time.
pub const CHUNK_ROWS: usize = 1024;

/// The multiply-adds the cross products may cost before L_g is shortened.
pub const WORK_BUDGET: f64 = 2e10;

/// The fewest replicates a setting may ask for.
pub const MIN_REPLICATES: usize = 40;

/// The instruments beyond the regressors' number (over-identification keeps the
/// estimate's moments finite; few keep its small-sample bias small).
pub const OVER_IDENTIFICATION: usize = 4;

/// The shortest L_g the work budget may impose.
const MIN_MODEL_ERROR_LENGTH: usize = 4;

/// The most Laguerre functions a setting may ask for the model error's tail.
pub const MAX_TAIL_FUNCTIONS: usize = 12;

/// The share of every tail function's energy that the score window holds (see
/// [`ModelErrorEstimate::length`]).
const TAIL_ENERGY: f64 = 1.0 - 1e-4;

/// The longest a tail may make the score window, in samples beyond L_g.
const MAX_TAIL_WINDOW: usize = 100_000;

/// The bounds of the default L_g, [`EvidenceSettings::model_error_length_for`], in
/// samples. The upper one was measured on the multivariable study of
/// `nomsens-scenarios`: with an FIR alone, 60 named the mismatched channel first in 177 of
/// its 178 cases, where 120 (on the Shell 3 × 3, shortened to 64 by [`WORK_BUDGET`]) did
/// in 175; a longer FIR of collinear lags adds more noise than the slow tail it holds is
/// worth. The tail ([`DEFAULT_TAIL_FUNCTIONS`]) holds what lies beyond.
pub const DEFAULT_MODEL_ERROR_LENGTH: (usize, usize) = (10, 60);

/// The Laguerre functions of the default tail ([`EvidenceSettings::for_model`]). Measured
/// on the multivariable study of `nomsens-scenarios`: one function named the mismatched
/// channel first in all 178 cases, none (an FIR alone) in 177 (it missed a doubled time
/// constant); three held the doubled time constants too, but lost four dead-time errors of
/// half a sample on the Shell 3 × 3 under DMC to the tail's own noise.
pub const DEFAULT_TAIL_FUNCTIONS: usize = 1;

/// The horizon, in samples, over which [`EvidenceSettings::for_model`] looks for the
/// model's memory and delays.
pub const MEMORY_HORIZON: usize = 100_000;

/// How [`mismatch_evidence`] estimates and bootstraps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvidenceSettings {
    /// L_g, the FIR length of the model error ΔG in samples: at least the settling time of
    /// the plant and the model, delay included (default 30).
    pub model_error_length: usize,
    /// How many samples the instruments y0(k + lead − j) lead the regressors u(k − 1 − j):
    /// the model's input delay nk in samples (1 for a sampled plant without dead time, the
    /// default), so that they line up with the input that produced y0.
    pub instrument_lead: usize,
    /// Bootstrap replicates (default 200; at least [`MIN_REPLICATES`]).
    pub replicates: usize,
    /// The interval's coverage (default 0.95; in (0.5, 1)).
    pub confidence: f64,
    /// The generator's seed (default [`DEFAULT_SEED`]).
    pub seed: u64,
    /// K, the discrete Laguerre functions that hold ΔG's tail beyond the FIR's L_g lags
    /// (module documentation; 0, the default, for an FIR alone; at most
    /// [`MAX_TAIL_FUNCTIONS`]).
    pub tail_functions: usize,
    /// The Laguerre functions' pole a, in [0, 1): the tail's decay per sample (default 0;
    /// [`EvidenceSettings::for_model`] takes it from the model's memory).
    pub tail_pole: f64,
}

impl Default for EvidenceSettings {
    fn default() -> Self {
        Self {
            model_error_length: 30,
            instrument_lead: 1,
            replicates: 200,
            confidence: 0.95,
            seed: DEFAULT_SEED,
            tail_functions: 0,
            tail_pole: 0.0,
        }
    }
}

impl EvidenceSettings {
    /// The default L_g for a model of `memory` samples (its [`NominalModel::memory`] at
    /// 1 %): memory + 5, within [`DEFAULT_MODEL_ERROR_LENGTH`]. The FIR holds the model's
    /// settling; what a slower plant adds beyond it is the tail's
    /// ([`EvidenceSettings::for_model`]), so the FIR need not grow with it, and a long FIR
    /// of collinear lags is noisy and costly.
    pub fn model_error_length_for(memory: usize) -> usize {
        (memory + 5).clamp(DEFAULT_MODEL_ERROR_LENGTH.0, DEFAULT_MODEL_ERROR_LENGTH.1)
    }

    /// The settings the product uses for `model` and a record of `n_samples` samples, the
    /// others at their defaults: L_g by [`EvidenceSettings::model_error_length_for`], the
    /// instruments' lead the model's largest input delay (at least 1), and a tail of
    /// [`DEFAULT_TAIL_FUNCTIONS`] Laguerre functions whose pole a = 0.01^(1/memory)
    /// decays to 1 % over the model's memory (its slowest settling, the rate of its
    /// slowest pole for first-order channels). The memory and the delays are looked for
    /// within `n_samples` (at most [`MEMORY_HORIZON`]).
    pub fn for_model(model: &NominalModel, n_samples: usize) -> Result<Self> {
        let horizon = n_samples.clamp(1, MEMORY_HORIZON);
        let memory = model.memory(0.01, horizon)?;
        Ok(Self {
            model_error_length: Self::model_error_length_for(memory),
            instrument_lead: model.largest_delay(horizon)?.max(1),
            tail_functions: DEFAULT_TAIL_FUNCTIONS,
            tail_pole: 0.01f64.powf(1.0 / memory.max(1) as f64),
            ..Self::default()
        })
    }

    /// Checks the ranges stated on each field.
    pub fn validate(&self) -> Result<()> {
        if self.replicates < MIN_REPLICATES {
            return Err(Error::InvalidSetting {
                setting: "replicates",
                value: self.replicates as f64,
                requirement: "must be at least 40",
            });
        }
        if !(self.confidence > 0.5 && self.confidence < 1.0) {
            return Err(Error::InvalidSetting {
                setting: "confidence",
                value: self.confidence,
                requirement: "must lie in (0.5, 1)",
            });
        }
        if self.model_error_length == 0 {
            return Err(Error::InvalidSetting {
                setting: "model_error_length",
                value: 0.0,
                requirement: "must be at least 1",
            });
        }
        if self.tail_functions > MAX_TAIL_FUNCTIONS {
            return Err(Error::InvalidSetting {
                setting: "tail_functions",
                value: self.tail_functions as f64,
                requirement: "must be at most 12",
            });
        }
        if !(self.tail_pole >= 0.0 && self.tail_pole < 1.0) {
            return Err(Error::InvalidSetting {
                setting: "tail_pole",
                value: self.tail_pole,
                requirement: "must lie in [0, 1)",
            });
        }
        Ok(())
    }
}

/// The matched Ivar with its interval (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    index: f64,
    lower: f64,
    upper: f64,
    raw_index: f64,
    model_error_length: usize,
    block_length: usize,
    replicates: usize,
    confidence: f64,
}

impl Evidence {
    /// The bias-corrected matched Ivar, 2θ̂ − mean(θ*).
    pub fn index(&self) -> f64 {
        self.index
    }
    /// The interval's lower end (not below zero).
    pub fn lower(&self) -> f64 {
        self.lower
    }
    /// The interval's upper end.
    pub fn upper(&self) -> f64 {
        self.upper
    }
    /// θ̂ = var(y − r)/var(y_nom − r) before the bias correction.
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
}

/// The instruments of sample range `rows` into `z` (rows × (p·l_z + 1)): for each CV's
/// nominal output y0_c (scaled by `scales[c]`), y0_c(k + lead − j) for j < l_z (zero outside the sample's
/// segment), and 1. y0 = T_r·r is a function of the set-points alone, so it is
/// uncorrelated with the disturbances, and it leads the input's set-point-driven part by
/// the model's delay, hence the lead.
fn instruments(
    (y0, scales): (&[&[f64]], &[f64]),
    rows: std::ops::Range<usize>,
    segment: std::ops::Range<usize>,
    l_z: usize,
    lead: usize,
    z: &mut DMatrix<f64>,
) {
    let height = z.nrows();
    let count = rows.len();
    let storage = z.as_mut_slice();
    for (c, y0) in y0.iter().enumerate() {
        for j in 0..l_z {
            // Column c·l_z + j holds y0_c(k + lead − j) for k in rows: one contiguous run
            // of y0_c, zero where it leaves the segment.
            let col = c * l_z + j;
            let column = &mut storage[col * height..col * height + count];
            // t = k + lead − j lies in the segment for k in [first, last).
            let first = (segment.start + j)
                .saturating_sub(lead)
                .clamp(rows.start, rows.end);
            let last = (segment.end + j)
                .saturating_sub(lead)
                .clamp(first, rows.end);
            let (before, rest) = column.split_at_mut(first - rows.start);
            let (inside, after) = rest.split_at_mut(last - first);
            before.fill(0.0);
            let values = &y0[first + lead - j..last + lead - j];
            for (target, value) in inside.iter_mut().zip(values) {
                *target = value * scales[c];
            }
            after.fill(0.0);
        }
    }
    let last = y0.len() * l_z;
    storage[last * height..last * height + count].fill(1.0);
}

/// The chunks summed by one task of the parallel pass (64 Ki rows).
const CHUNKS_PER_GROUP: usize = 64;

/// The cross products of the first pass (see [`mismatch_evidence_channels`]),
/// accumulated by faer's matrix products (the chunks are tall and thin: 1024 rows, a few
/// dozen columns). The instruments and regressors are shared by the CVs; each CV has its
/// own residual, control error and filtered regressors.
struct CrossProducts {
    zz: faer::Mat<f64>,
    zu: faer::Mat<f64>,
    /// Zᵀe, one column per CV.
    ze: faer::Mat<f64>,
    /// Per CV: ΦᵀΦ, Φᵀa and Φᵀ1 of its filtered regressors Φ.
    ss: Vec<faer::Mat<f64>>,
    sa: Vec<faer::Mat<f64>>,
    s_sum: Vec<faer::Mat<f64>>,
}

impl CrossProducts {
    fn zeros(pz: usize, pg: usize, p: usize) -> Self {
        let pf = p * pg;
        Self {
            zz: faer::Mat::zeros(pz, pz),
            zu: faer::Mat::zeros(pz, pg),
            ze: faer::Mat::zeros(pz, p),
            ss: (0..p).map(|_| faer::Mat::zeros(pf, pf)).collect(),
            sa: (0..p).map(|_| faer::Mat::zeros(pf, 1)).collect(),
            s_sum: (0..p).map(|_| faer::Mat::zeros(pf, 1)).collect(),
        }
    }

    /// Adds the products of the chunk's instruments `z`, regressors `x` and, per CV,
    /// filtered regressors `s[i]` (each the first `rows` rows of a CHUNK_ROWS-high
    /// column-major buffer) with the residuals `e` and the control errors `a` (one per CV,
    /// the chunk's rows).
    fn accumulate(
        &mut self,
        rows: usize,
        (z, pz): (&[f64], usize),
        (x, pg): (&[f64], usize),
        s: &[&[f64]],
        e: &[&[f64]],
        a: &[&[f64]],
    ) {
        use faer::linalg::matmul::matmul;
        use faer::{Accum, MatRef, Par};
        fn view(data: &[f64], rows: usize, cols: usize) -> MatRef<'_, f64> {
            MatRef::from_column_major_slice_with_stride(
                &data[..(cols - 1) * CHUNK_ROWS + rows],
                rows,
                cols,
                CHUNK_ROWS,
            )
        }
        fn column(data: &[f64], rows: usize) -> MatRef<'_, f64> {
            MatRef::from_column_major_slice(&data[..rows], rows, 1)
        }
        let (zc, xc) = (view(z, rows, pz), view(x, rows, pg));
        let add = |target: &mut faer::Mat<f64>, left: MatRef<'_, f64>, right: MatRef<'_, f64>| {
            matmul(target.as_mut(), Accum::Add, left, right, 1.0, Par::Seq);
        };
        add(&mut self.zz, zc.transpose(), zc);
        add(&mut self.zu, zc.transpose(), xc);
        let ones = faer::Mat::<f64>::full(rows, 1, 1.0);
        for (i, (e, a)) in e.iter().zip(a).enumerate() {
            let mut ze = faer::Mat::zeros(pz, 1);
            add(&mut ze, zc.transpose(), column(e, rows));
            for r in 0..pz {
                self.ze[(r, i)] += ze[(r, 0)];
            }
            let pf = self.ss[i].nrows();
            let sc = view(s[i], rows, pf);
            add(&mut self.ss[i], sc.transpose(), sc);
            add(&mut self.sa[i], sc.transpose(), column(a, rows));
            add(&mut self.s_sum[i], sc.transpose(), ones.as_ref());
        }
    }

    fn add(&mut self, other: &Self) {
        self.zz += &other.zz;
        self.zu += &other.zu;
        self.ze += &other.ze;
        for i in 0..self.ss.len() {
            self.ss[i] += &other.ss[i];
            self.sa[i] += &other.sa[i];
            self.s_sum[i] += &other.s_sum[i];
        }
    }
}

/// Σ a·b in four interleaved sums (which the compiler vectorises), in a fixed order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut sums = [0.0; 4];
    let (a_main, a_tail) = a.split_at(a.len() / 4 * 4);
    let (b_main, b_tail) = b.split_at(a_main.len());
    for (a, b) in a_main.chunks_exact(4).zip(b_main.chunks_exact(4)) {
        for k in 0..4 {
            sums[k] += a[k] * b[k];
        }
    }
    let mut total = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    for (a, b) in a_tail.iter().zip(b_tail) {
        total += a * b;
    }
    total
}

/// A faer matrix as a nalgebra one.
fn to_nalgebra(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// The chunks of at most [`CHUNK_ROWS`] rows of each segment, as (rows, segment) ranges of
/// sample indices into the concatenated record.
fn chunks(
    segment_lengths: &[usize],
) -> impl Iterator<Item = (std::ops::Range<usize>, std::ops::Range<usize>)> + '_ {
    segment_lengths
        .iter()
        .scan(0usize, |start, &length| {
            let segment = *start..*start + length;
            *start += length;
            Some(segment)
        })
        .flat_map(|segment| {
            (segment.start..segment.end)
                .step_by(CHUNK_ROWS)
                .map(move |start| {
                    (
                        start..(start + CHUNK_ROWS).min(segment.end),
                        segment.clone(),
                    )
                })
        })
}

/// `signal` delayed by `lag` samples over `rows` into `column` (zero before the
/// segment's start): a contiguous run of the signal, whose first value is sample `base`
/// (at most max(segment start, rows.start − lag)).
fn lag_column(
    (signal, base): (&[f64], usize),
    lag: usize,
    rows: &std::ops::Range<usize>,
    segment_start: usize,
    column: &mut [f64],
) {
    let count = rows.len();
    let zeros = (segment_start + lag).saturating_sub(rows.start).min(count);
    column[..zeros].fill(0.0);
    if zeros < count {
        let from = rows.start + zeros;
        column[zeros..count].copy_from_slice(&signal[from - lag - base..rows.end - lag - base]);
    }
}

/// The regressors of the model error over `rows` into `x` from column `first_column`:
/// per signal j of `signals`, a block of l + K columns, lags 1..=l of the signal and then
/// lag l + 1 of each of its K Laguerre-filtered forms `tails[j·K + k]` (the tail; K =
/// `tails.len() / signals.len()`), zero before the sample's segment; then the column
/// `last`. Every signal's first value is sample `base` (at most
/// max(segment start, rows.start − l − 1)).
#[allow(clippy::too_many_arguments)]
fn regressors(
    signals: &[&[f64]],
    tails: &[&[f64]],
    last: &[f64],
    base: usize,
    (rows, segment_start): (std::ops::Range<usize>, usize),
    l: usize,
    x: &mut DMatrix<f64>,
    first_column: usize,
) {
    let height = x.nrows();
    let count = rows.len();
    let k_tail = tails.len() / signals.len().max(1);
    let block = l + k_tail;
    let storage = x.as_mut_slice();
    for (s, signal) in signals.iter().enumerate() {
        for i in 0..l {
            // Lag i + 1: a sampled plant and its model both hold the input for a sample,
            // so ΔG has no direct term, and u(k), which reacts to the noise in y(k), would
            // only bias the estimate.
            let col = first_column + s * block + i;
            let column = &mut storage[col * height..col * height + count];
            lag_column((signal, base), i + 1, &rows, segment_start, column);
        }
        for k in 0..k_tail {
            let col = first_column + s * block + l + k;
            let column = &mut storage[col * height..col * height + count];
            let tail = (tails[s * k_tail + k], base);
            lag_column(tail, l + 1, &rows, segment_start, column);
        }
    }
    let col = first_column + signals.len() * block;
    storage[col * height..col * height + count]
        .copy_from_slice(&last[rows.start - base..rows.end - base]);
}

/// The K discrete Laguerre functions of pole a applied to `signal`, each segment from
/// zero state, in their undelayed form: w_0 = √(1 − a²)/(1 − a·q⁻¹)·x and
/// w_k = (q⁻¹ − a)/(1 − a·q⁻¹)·w_(k−1). Lag 1 of w_k is the orthonormal Laguerre function
/// L_k(q) = √(1 − a²)/(q − a)·((1 − a·q)/(q − a))^k applied to x. Appended to `out`,
/// function after function, each `signal.len()` long.
fn laguerre_signals(
    signal: &[f64],
    segment_lengths: &[usize],
    pole: f64,
    k_tail: usize,
    out: &mut Vec<f64>,
) {
    if k_tail == 0 {
        return;
    }
    let first = out.len();
    out.resize(first + k_tail * signal.len(), 0.0);
    let forms = &mut out[first..];
    let mut laguerre = Laguerre::new(pole, k_tail);
    let mut offset = 0;
    for &length in segment_lengths {
        laguerre.reset();
        let range = offset..offset + length;
        offset += length;
        laguerre.run(&signal[range.clone()], forms, signal.len(), range.start);
    }
}

/// The K Laguerre recursions of [`laguerre_signals`] with their state (each function's
/// last value), continued from call to call.
#[derive(Debug, Clone)]
struct Laguerre {
    pole: f64,
    gain: f64,
    previous: Vec<f64>,
}

impl Laguerre {
    fn new(pole: f64, k_tail: usize) -> Self {
        Self {
            pole,
            gain: (1.0 - pole * pole).sqrt(),
            previous: vec![0.0; k_tail],
        }
    }

    fn reset(&mut self) {
        self.previous.fill(0.0);
    }

    /// Runs `input` into the K functions: function k's value at sample t of the input at
    /// `out[k·stride + offset + t]`.
    fn run(&mut self, input: &[f64], out: &mut [f64], stride: usize, offset: usize) {
        let (pole, gain) = (self.pole, self.gain);
        for (t, &x) in input.iter().enumerate() {
            // w_0(t), then each w_k(t) from w_(k−1)(t) and w_(k−1)(t − 1).
            let mut value = pole * self.previous[0] + gain * x;
            let mut input_previous = self.previous[0];
            self.previous[0] = value;
            out[offset + t] = value;
            for k in 1..self.previous.len() {
                let next = pole * self.previous[k] + input_previous - pole * value;
                input_previous = self.previous[k];
                self.previous[k] = next;
                value = next;
                out[k * stride + offset + t] = value;
            }
        }
    }
}

/// S0's channels applied to the regressors' source signals, chunk by chunk (see
/// [`mismatch_evidence_channels`]): chain k·S + s is S0's input channel k applied to
/// source s of the S = m + 1 sources (each MV, then 1), its output i scaled by sy_i/sy_k
/// and, for an MV, followed by its K Laguerre forms (which commute with S0's channels).
struct FilterBank<'a> {
    /// Each MV, then 1.
    sources: &'a [&'a [f64]],
    /// One filter per input channel of S0, at zero state.
    filters: Vec<ColumnFilter>,
    /// The Laguerre functions of the tail, at zero state.
    laguerre: Laguerre,
    /// sy_i/sy_k at i·p + k.
    scales: Vec<f64>,
    /// How far back the regressors reach: L_g + 1 samples.
    lookback: usize,
}

/// One chain of a [`FilterBank`] with its state: the S0 channel, and per output the
/// Laguerre forms (none for the constant).
#[derive(Debug, Clone)]
struct Chain {
    filter: ColumnFilter,
    tails: Vec<Laguerre>,
}

impl Chain {
    fn reset(&mut self) {
        self.filter.reset();
        self.tails.iter_mut().for_each(Laguerre::reset);
    }

    /// Runs `input` (chain `index` of `bank`) through the S0 channel into `scratch`
    /// (sample-major), then writes output i scaled to `filtered(i)[offset..]` and its
    /// Laguerre forms to `tails(i)` (K rows of `stride`, from `offset`).
    fn run<'v>(
        &mut self,
        (bank, index): (&FilterBank<'_>, usize),
        input: &[f64],
        scratch: &mut [f64],
        offset: usize,
        mut outputs: impl FnMut(usize) -> (&'v mut [f64], &'v mut [f64], usize),
    ) -> Result<()> {
        let p = bank.filters.len();
        let k = index / bank.sources.len();
        let count = input.len();
        let out = &mut scratch[..count * p];
        self.filter.run(input, out)?;
        for i in 0..p {
            let scale = bank.scales[i * p + k];
            let (filtered, tails, stride) = outputs(i);
            let target = &mut filtered[offset..offset + count];
            for (t, sample) in target.iter_mut().zip(out.chunks_exact(p)) {
                *t = sample[i] * scale;
            }
            if let Some(laguerre) = self.tails.get_mut(i) {
                laguerre.run(target, tails, stride, offset);
            }
        }
        Ok(())
    }
}

impl FilterBank<'_> {
    /// The chains at zero state, chain k·S + s.
    fn chains(&self) -> Vec<Chain> {
        let (p, n_sources) = (self.filters.len(), self.sources.len());
        let has_tail = !self.laguerre.previous.is_empty();
        (0..p * n_sources)
            .map(|c| {
                let is_mv = c % n_sources + 1 < n_sources;
                Chain {
                    filter: self.filters[c / n_sources].clone(),
                    tails: if is_mv && has_tail {
                        vec![self.laguerre.clone(); p]
                    } else {
                        Vec::new()
                    },
                }
            })
            .collect()
    }

    /// The first sample that the regressors of the chunk `rows` of `segment` read.
    fn first_read(&self, rows: &Range<usize>, segment_start: usize) -> usize {
        rows.start.saturating_sub(self.lookback).max(segment_start)
    }

    /// An empty block for up to [`PIPELINE_CHUNKS`] chunks.
    fn block(&self) -> Block {
        let p = self.filters.len();
        let m = self.sources.len() - 1;
        let k_tail = self.laguerre.previous.len();
        let capacity = self.lookback + PIPELINE_CHUNKS * CHUNK_ROWS;
        Block {
            n_channels: p,
            n_sources: self.sources.len(),
            k_tail,
            values: vec![0.0; p * p * self.sources.len() * capacity],
            tail_values: vec![0.0; p * p * m * k_tail * capacity],
            capacity,
            start: 0,
            end: 0,
        }
    }
}

/// The chunks of one block of the first pass: the filtering of one block runs beside the
/// cross products of the one before.
const PIPELINE_CHUNKS: usize = 16;

/// The chains of a [`FilterBank`] run forward through the record, block by block, each
/// segment from zero state.
struct Filler {
    chains: Vec<Chain>,
    scratch: Vec<f64>,
}

impl Filler {
    fn new(bank: &FilterBank<'_>) -> Self {
        Self {
            chains: bank.chains(),
            scratch: vec![0.0; CHUNK_ROWS * bank.filters.len()],
        }
    }

    /// Fills `block` with what the regressors of `chunks` read (the chunks that follow
    /// those of `previous`, or the record's first): the samples before the first chunk
    /// from `previous`, the chunks' own from the chains.
    fn fill(
        &mut self,
        bank: &FilterBank<'_>,
        chunks: &[(Range<usize>, Range<usize>)],
        previous: Option<&Block>,
        block: &mut Block,
    ) -> Result<()> {
        let Some((first_rows, first_segment)) = chunks.first() else {
            (block.start, block.end) = (0, 0);
            return Ok(());
        };
        block.start = bank.first_read(first_rows, first_segment.start);
        block.end = block.start;
        if let Some(previous) = previous
            && block.start < first_rows.start
        {
            // The look-back lies in the previous block (chunks never straddle segments).
            let (from, count) = (block.start - previous.start, first_rows.start - block.start);
            let signals = block.values.chunks_exact_mut(block.capacity);
            let tails = block.tail_values.chunks_exact_mut(block.capacity);
            let old = previous.values.chunks_exact(previous.capacity);
            let old_tails = previous.tail_values.chunks_exact(previous.capacity);
            for (signal, old) in signals.chain(tails).zip(old.chain(old_tails)) {
                signal[..count].copy_from_slice(&old[from..from + count]);
            }
            block.end = first_rows.start;
        }
        let (p, n_sources, k_tail, capacity) = (
            block.n_channels,
            block.n_sources,
            block.k_tail,
            block.capacity,
        );
        let m = n_sources - 1;
        for (rows, segment) in chunks {
            if rows.start == segment.start {
                self.chains.iter_mut().for_each(Chain::reset);
            }
            debug_assert_eq!(block.end, rows.start);
            let offset = rows.start - block.start;
            for (index, chain) in self.chains.iter_mut().enumerate() {
                let (k, s) = (index / n_sources, index % n_sources);
                let mut values = block.values.chunks_exact_mut(capacity);
                let mut tail_values = block.tail_values.chunks_exact_mut(capacity * k_tail.max(1));
                // The outputs i in increasing order: skip to each one's signals.
                let (mut filtered_at, mut tails_at) = (0, 0);
                let outputs = |i: usize| {
                    let f_index = (i * p + k) * n_sources + s;
                    let filtered = values
                        .nth(f_index - filtered_at)
                        .expect("a signal per output");
                    filtered_at = f_index + 1;
                    let tails = if s < m && k_tail > 0 {
                        let t_index = (i * p + k) * m + s;
                        let tails = tail_values.nth(t_index - tails_at).expect("tails per MV");
                        tails_at = t_index + 1;
                        tails
                    } else {
                        Default::default()
                    };
                    (filtered, tails, capacity)
                };
                let input = &bank.sources[s][rows.clone()];
                chain.run((bank, index), input, &mut self.scratch, offset, outputs)?;
            }
            block.end = rows.end;
        }
        Ok(())
    }
}

/// The signals of [`FilterBank`] over the samples `start..end` that a block of chunks'
/// regressors read: output i of chain k·S + s at ((i·p + k)·S + s)·capacity of `values`,
/// and the Laguerre form t of MV j's at (((i·p + k)·m + j)·K + t)·capacity of
/// `tail_values`.
struct Block {
    /// p, S0's channels.
    n_channels: usize,
    /// S = m + 1.
    n_sources: usize,
    /// K.
    k_tail: usize,
    values: Vec<f64>,
    tail_values: Vec<f64>,
    capacity: usize,
    start: usize,
    end: usize,
}

impl Block {
    /// Output i of S0's channel k applied to each MV, to each of their K tail forms and
    /// to 1, as [`regressors`] takes them (their first value is sample `self.start`).
    fn signals(&self, i: usize, k: usize) -> Signals<'_> {
        let (p, n_sources, k_tail) = (self.n_channels, self.n_sources, self.k_tail);
        let m = n_sources - 1;
        let length = self.end - self.start;
        let signal = |s: usize| {
            let at = ((i * p + k) * n_sources + s) * self.capacity;
            &self.values[at..at + length]
        };
        let tail = |j: usize, t: usize| {
            let at = (((i * p + k) * m + j) * k_tail + t) * self.capacity;
            &self.tail_values[at..at + length]
        };
        (
            (0..m).map(signal).collect(),
            (0..m)
                .flat_map(|j| (0..k_tail).map(move |t| tail(j, t)))
                .collect(),
            signal(m),
        )
    }
}

/// The MVs', their tails' and the constant's signals, as [`regressors`] takes them.
type Signals<'a> = (Vec<&'a [f64]>, Vec<&'a [f64]>, &'a [f64]);

/// The impulse responses of the K undelayed Laguerre functions over `length` samples
/// (function k at k·length ..), and the score window's tail: the samples that hold
/// [`TAIL_ENERGY`] of every function's (unit) energy, at most [`MAX_TAIL_WINDOW`].
fn laguerre_impulses(pole: f64, k_tail: usize) -> (Vec<f64>, usize) {
    if k_tail == 0 {
        return (Vec::new(), 0);
    }
    let pulse_len = |length: usize| {
        let mut pulse = vec![0.0; length];
        pulse[0] = 1.0;
        let mut out = Vec::new();
        laguerre_signals(&pulse, &[length], pole, k_tail, &mut out);
        out
    };
    // Grow the horizon until every function has spent TAIL_ENERGY of its energy.
    let mut horizon = 64;
    loop {
        let responses = pulse_len(horizon);
        let responses: Vec<&[f64]> = responses.chunks_exact(horizon).collect();
        let mut settled = responses.iter().map(|r| {
            let mut energy = 0.0;
            r.iter()
                .position(|v| {
                    energy += v * v;
                    energy >= TAIL_ENERGY
                })
                .map(|t| t + 1)
        });
        let needed: Option<usize> = settled.try_fold(0, |a, t| Some(a.max(t?)));
        match needed {
            Some(window) => {
                let impulses = responses.iter().flat_map(|r| r[..window].iter().copied());
                return (impulses.collect(), window);
            }
            None if horizon >= MAX_TAIL_WINDOW => {
                let impulses = responses.iter().flat_map(|r| r.iter().copied());
                return (impulses.collect(), horizon);
            }
            None => horizon = (2 * horizon).min(MAX_TAIL_WINDOW),
        }
    }
}

/// The linear solve (G + λI)⁻¹ with λ = 1e-12 of G's mean diagonal (it keeps the factor
/// defined when the set-point's history makes two instruments collinear, and changes the
/// estimate far less than the noise does); `None` when G has no factor.
fn factor(gram: &DMatrix<f64>) -> Option<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    let p = gram.nrows();
    // A Gram matrix of many nearly collinear lags can lose definiteness to rounding at the
    // first ridge; the larger ones (1e-10, 1e-8 of the mean diagonal) are tried only then.
    for relative in [1e-12, 1e-10, 1e-8] {
        let ridge = (relative * gram.trace() / p as f64).max(f64::MIN_POSITIVE);
        let mut regularised = gram.clone();
        for i in 0..p {
            regularised[(i, i)] += ridge;
        }
        if let Some(factor) = regularised.cholesky() {
            return Some(factor);
        }
    }
    None
}

/// The model error ΔG = G − G0 estimated by [`mismatch_evidence_channels`]: an FIR of
/// `length` coefficients per channel (CV i, MV j), lags 1..=length, in the record's
/// units, plus a constant per CV (an operating-point error).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelErrorEstimate {
    n_outputs: usize,
    n_inputs: usize,
    /// The score window W: L_g, and the tail's window when there is a tail.
    length: usize,
    fir_length: usize,
    tail_functions: usize,
    /// Channel (i, j)'s impulse response over W at `(i·m + j)·length ..`.
    fir: Vec<f64>,
    constant: Vec<f64>,
    /// tr Cov(Δŝ_ij) of channel (i, j) at `i·m + j`.
    step_noise: Vec<f64>,
    input_condition: f64,
}

impl ModelErrorEstimate {
    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }
    /// The number of MVs m.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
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
    /// The constant of CV `output` (its residual's offset).
    pub fn constant(&self, output: usize) -> f64 {
        self.constant[output]
    }
    /// The estimation noise's expected share of ‖Δŝ_ij‖², tr Cov(Δŝ_ij), for Δŝ_ij the
    /// step response over lags 1..=W of the channel's [`ModelErrorEstimate::impulse`]
    /// (its running sum), in the record's units squared. The covariance is the block
    /// bootstrap's (module documentation): a replicate changes ĝ by K·Σ Ψ*, so
    /// Cov(ĝ_i) = K·(Σ_b Ψ_b,i·Ψ_b,iᵀ)·Kᵀ over the centred block scores Ψ_b,i of CV i, and
    /// tr Cov(Δŝ_ij) = Σ_b ‖T·(K·Ψ_b,i)_j‖², T the running sum. Since
    /// E‖Δŝ_ij‖² = ‖Δs_ij‖² + tr Cov(Δŝ_ij), it is what the noise adds to the squared
    /// norm on average.
    pub fn step_noise_variance(&self, output: usize, input: usize) -> f64 {
        self.step_noise[output * self.n_inputs + input]
    }
    /// The variance inflation 1/(1 − ρ²) of the worst-separated MV, ρ the largest
    /// canonical correlation between its set-point-driven part (its lags as the
    /// instruments predict them) and the other MVs' (the constant partialled out): 1 for
    /// one MV or uncorrelated MVs, large when the set-points moved the MVs together so
    /// that the data cannot tell their channels apart (infinite when they moved as one).
    pub fn input_condition(&self) -> f64 {
        self.input_condition
    }
}

/// The matched Ivar of every CV of a record, and the model-error estimate it rests on.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEvidence {
    evidence: Vec<Option<Evidence>>,
    model_error: ModelErrorEstimate,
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
}

/// The matched Ivar of a SISO record (r, u, y, ŷ, y0) under the nominal sensitivity S0,
/// and its bootstrap interval (see the module documentation for the method and its
/// assumptions): [`mismatch_evidence_channels`] of the 1 × 1 loop.
/// The record may be made of segments concatenated with the lengths `segment_lengths`
/// (`&[n]` for one), each filtered from its own start as y0 was: no lag or lead reaches
/// across a segment's edge.
/// The record's input must be in deviation variables (the operating point subtracted), as
/// the model saw it.
///
/// Fails when the lengths differ, a sample is not finite, the set-point does not change,
/// the record has fewer than 10 samples per instrument (10·(2·L_g + 2), L_g at least 4),
/// y − r has no variance, or a setting is out of range.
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

/// The matched Ivar of each CV of a record of any shape (p CVs, m MVs; SISO is the 1 × 1
/// case) under the p × p nominal sensitivity S0, with bootstrap intervals, and the
/// model-error estimate ΔĜ (p × m FIRs) they rest on (module documentation).
///
/// For CV i, ΔG's row i is estimated by two-stage least squares on e_i = y_i − ŷ_i with
/// the regressors u_j(k − 1 − l) of every MV j (l < L_g) and 1, and the instruments
/// y0_c(k + lead − l) of every CV c (l < L_z, with p·L_z ≥ m·L_g + 4) and 1; the nominal
/// loop under the same disturbances is y_nom = y − S0·(ΔĜ·u), and the matched Ivar of CV
/// i is var(y_i − r_i)/var(y_nom,i − r_i). One bootstrap draw of blocks serves every CV,
/// so that the replicates keep the CVs' joint errors. L_g is shortened by the record's
/// length (10 samples per instrument) and a work budget, as in the SISO case.
///
/// `nominal_outputs` holds y0 per CV, as [`RecordedLoop::nominal_outputs`] gives it.
/// Fails as [`mismatch_evidence`] does, and when no set-point changes at all.
pub fn mismatch_evidence_channels(
    record: &RecordedLoop<'_>,
    nominal_outputs: &[&[f64]],
    segment_lengths: &[usize],
    sensitivity: &NominalSensitivity,
    settings: &EvidenceSettings,
) -> Result<ChannelEvidence> {
    settings.validate()?;
    let (p, m) = (record.n_outputs(), record.n_inputs());
    let n = record.n_samples();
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
    // L_g within the record (10 samples per instrument) and the work budget; SISO keeps
    // the 1 × 1 forms of both rules.
    let by_length = (n / 10).saturating_sub(2) / (2 * m);
    let cost_factor = m as f64 * ((2.0 + (p * p * p) as f64) / 3.0).sqrt();
    let by_budget =
        (((WORK_BUDGET / n as f64).sqrt() / cost_factor) as usize / 3).saturating_sub(1);
    // The tail's K regressors per MV take their share of both bounds.
    let k_tail = settings.tail_functions;
    let l_g = settings
        .model_error_length
        .min(by_length.saturating_sub(k_tail))
        .min(by_budget.saturating_sub(k_tail).max(MIN_MODEL_ERROR_LENGTH));
    let shortest = MIN_MODEL_ERROR_LENGTH.min(settings.model_error_length);
    if l_g < shortest || l_g == 0 {
        return Err(Error::TooFewSamples {
            purpose: "the matched Ivar (10 samples per instrument)",
            required: 10 * (2 * m * shortest + 2),
            found: n,
        });
    }
    // Each MV's block of regressors: L_g lags, then K tail functions.
    let nb = l_g + k_tail;
    let l_z = (m * nb).div_ceil(p) + OVER_IDENTIFICATION;
    let (pz, pg) = (p * l_z + 1, m * nb + 1);
    let pf = p * pg;

    // Scale-free arithmetic: each CV's y-like signals divided by their largest |value|,
    // each MV by its own.
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let inverse = |m: f64| if m > 0.0 { 1.0 / m } else { 1.0 };
    let model_outputs = record.model_outputs();
    let sy: Vec<f64> = (0..p)
        .map(|i| {
            inverse(
                largest(set_points[i])
                    .max(largest(record.outputs()[i]))
                    .max(largest(model_outputs[i]))
                    .max(largest(nominal_outputs[i])),
            )
        })
        .collect();
    let su: Vec<f64> = record
        .inputs()
        .iter()
        .map(|u| inverse(largest(u)))
        .collect();
    let u: Vec<Vec<f64>> = record
        .inputs()
        .iter()
        .zip(&su)
        .map(|(u, s)| u.iter().map(|v| v * s).collect())
        .collect();
    let y0 = (nominal_outputs, sy.as_slice());
    // The scaled residuals e_i = (y_i − ŷ_i)·sy_i and control errors a_i = (y_i − r_i)·sy_i,
    // formed where they are used.
    let outputs = record.outputs();
    let residual = |i: usize, range: Range<usize>| {
        let (y, yh, scale) = (&outputs[i][range.clone()], &model_outputs[i][range], sy[i]);
        y.iter().zip(yh).map(move |(y, yh)| (y - yh) * scale)
    };
    let error = |i: usize, range: Range<usize>| {
        let (y, r, scale) = (&outputs[i][range.clone()], &set_points[i][range], sy[i]);
        y.iter().zip(r).map(move |(y, r)| (y - r) * scale)
    };
    let error_variance: Vec<f64> = (0..p)
        .map(|i| population_variance_of(|| error(i, 0..n)))
        .collect();
    if p == 1 && (error_variance[0].is_nan() || error_variance[0] <= 0.0) {
        return Err(Error::ZeroVariance {
            signal: "y - r",
            quantity: "the matched Ivar",
            variance: error_variance[0],
        });
    }
    let u_refs: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    // The tail's signals: each MV's K Laguerre forms.
    let pole = settings.tail_pole;
    let mut u_tails = Vec::with_capacity(m * k_tail * n);
    for u in &u {
        laguerre_signals(u, segment_lengths, pole, k_tail, &mut u_tails);
    }
    let u_tail_refs: Vec<&[f64]> = u_tails.chunks_exact(n.max(1)).collect();
    let ones = vec![1.0; n];
    // The index's regressors are S0's channels applied to the regressors' signals: each
    // MV, its Laguerre forms (which commute with S0's channels), and 1. They are filtered
    // chunk by chunk inside the pass, from filter states at each group's start that one
    // serial run per filter records (each segment from zero state, as y0 was).
    let mut sources: Vec<&[f64]> = u_refs.clone();
    sources.push(&ones);
    let bank = FilterBank {
        sources: &sources,
        filters: sensitivity.column_filters()?,
        laguerre: Laguerre::new(pole, k_tail),
        scales: (0..p)
            .flat_map(|i| {
                let sy_i = sy[i];
                sy.iter().map(move |sk| sy_i / sk)
            })
            .collect(),
        lookback: l_g + 1,
    };
    let all_chunks: Vec<_> = chunks(segment_lengths).collect();

    // One pass: ZᵀZ, ZᵀU, Zᵀe; and for the index ΦᵀΦ, Φᵀa, 1ᵀΦ per CV, whose filtered
    // regressors are filtered block by block beside the products of the block before.
    // The sums are kept per group of CHUNKS_PER_GROUP chunks and added in order, so the
    // result does not depend on the number of threads.
    let blocks: Vec<&[_]> = all_chunks.chunks(PIPELINE_CHUNKS).collect();
    let mut partials: Vec<CrossProducts> = Vec::new();
    let mut sums = CrossProducts::zeros(pz, pg, p);
    let mut z = DMatrix::zeros(CHUNK_ROWS, pz);
    let mut x = DMatrix::zeros(CHUNK_ROWS, pg);
    let mut phi: Vec<DMatrix<f64>> = (0..p).map(|_| DMatrix::zeros(CHUNK_ROWS, pf)).collect();
    let (mut e_rows, mut a_rows) = (vec![[0.0; CHUNK_ROWS]; p], vec![[0.0; CHUNK_ROWS]; p]);
    let mut filler = Filler::new(&bank);
    let (mut current, mut next) = (bank.block(), bank.block());
    if let Some(first) = blocks.first() {
        filler.fill(&bank, first, None, &mut current)?;
    }
    let mut chunks_done = 0;
    for (b, block_chunks) in blocks.iter().enumerate() {
        let fill_next = || match blocks.get(b + 1) {
            Some(following) => filler.fill(&bank, following, Some(&current), &mut next),
            None => Ok(()),
        };
        let accumulate = || {
            for (range, segment) in block_chunks.iter() {
                let rows = range.len();
                let lead = settings.instrument_lead;
                instruments(y0, range.clone(), segment.clone(), l_z, lead, &mut z);
                let at = (range.clone(), segment.start);
                regressors(&u_refs, &u_tail_refs, &ones, 0, at.clone(), l_g, &mut x, 0);
                for (i, phi) in phi.iter_mut().enumerate() {
                    for k in 0..p {
                        let (signals, tails, last) = current.signals(i, k);
                        let base = current.start;
                        regressors(&signals, &tails, last, base, at.clone(), l_g, phi, k * pg);
                    }
                }
                let (start, end) = (range.start, range.end);
                let phis: Vec<&[f64]> = phi.iter().map(|m| m.as_slice()).collect();
                for i in 0..p {
                    for (target, v) in e_rows[i].iter_mut().zip(residual(i, start..end)) {
                        *target = v;
                    }
                    for (target, v) in a_rows[i].iter_mut().zip(error(i, start..end)) {
                        *target = v;
                    }
                }
                let e: Vec<&[f64]> = e_rows.iter().map(|r| &r[..rows]).collect();
                let a: Vec<&[f64]> = a_rows.iter().map(|r| &r[..rows]).collect();
                sums.accumulate(rows, (z.as_slice(), pz), (x.as_slice(), pg), &phis, &e, &a);
                chunks_done += 1;
                if chunks_done % CHUNKS_PER_GROUP == 0 {
                    partials.push(std::mem::replace(
                        &mut sums,
                        CrossProducts::zeros(pz, pg, p),
                    ));
                }
            }
        };
        let (filled, ()) = rayon::join(fill_next, accumulate);
        filled?;
        std::mem::swap(&mut current, &mut next);
    }
    if chunks_done % CHUNKS_PER_GROUP != 0 {
        partials.push(sums);
    }
    drop((current, next, filler));
    let mut total = CrossProducts::zeros(pz, pg, p);
    for partial in &partials {
        total.add(partial);
    }
    let (zz, zu, ze) = (
        to_nalgebra(&total.zz),
        to_nalgebra(&total.zu),
        to_nalgebra(&total.ze),
    );
    let no_factor = || Error::NonFiniteIndex {
        quantity: "the model-error estimate (its normal equations)",
        value: f64::NAN,
    };
    // Two-stage least squares: ĝ = (Mᵀ(ZᵀZ)⁻¹M)⁻¹ Mᵀ(ZᵀZ)⁻¹ Zᵀe, M = ZᵀU, one column
    // per CV.
    let zz_factor = factor(&zz).ok_or_else(no_factor)?;
    let w = zz_factor.solve(&zu);
    let a = zu.transpose() * &w;
    let a_factor = factor(&a).ok_or_else(no_factor)?;
    // The map from Zᵀv* to the replicate's change of ĝ: A⁻¹ Wᵀ.
    let gain = a_factor.solve(&w.transpose());
    let g = &gain * &ze;
    let stack = |g: &DMatrix<f64>| DVector::from_column_slice(g.as_slice());
    let theta = stack(&g);

    let nf = n as f64;
    let sums: Vec<(f64, f64)> = (0..p)
        .map(|i| (error(i, 0..n).sum(), error(i, 0..n).map(|v| v * v).sum()))
        .collect();
    let ss: Vec<DMatrix<f64>> = total.ss.iter().map(to_nalgebra).collect();
    let sa: Vec<DVector<f64>> = total
        .sa
        .iter()
        .map(|m| DVector::from_column_slice(to_nalgebra(m).as_slice()))
        .collect();
    let s_sum: Vec<DVector<f64>> = total
        .s_sum
        .iter()
        .map(|m| DVector::from_column_slice(to_nalgebra(m).as_slice()))
        .collect();
    // var(a_i − Φ_i·θ)·n = Σ(a_i − Φ_iθ)² − (Σa_i − 1ᵀΦ_iθ)²/n.
    let index_of = |i: usize, theta: &DVector<f64>| -> f64 {
        let (a_sum, a_sq) = sums[i];
        let sum = a_sum - s_sum[i].dot(theta);
        let sq = a_sq - 2.0 * sa[i].dot(theta) + theta.dot(&(&ss[i] * theta));
        error_variance[i] / ((sq - sum * sum / nf) / nf)
    };

    // v̂_i = e_i − U·ĝ_i, and the block sums Ψ_b = Σ_{t in block b} z(t)·v̂_i(t) of the
    // estimator's score over non-overlapping blocks, CV i in rows i·pz ...
    let block = l_g.max((1.5 * nf.cbrt()).ceil() as usize).min(n / 4).max(1);
    let n_blocks = n.div_ceil(block);
    // Groups of chunks in parallel, each summing into the blocks it touches; a block
    // that two groups share gets their parts in group order, so the sums do not depend on
    // the number of threads.
    let parts: Vec<(usize, DMatrix<f64>)> = all_chunks
        .par_chunks(CHUNKS_PER_GROUP)
        .map(|group| {
            let first_block = group[0].0.start / block;
            let last_block = (group[group.len() - 1].0.end - 1) / block;
            let mut part = DMatrix::zeros(p * pz, last_block + 1 - first_block);
            let mut z = DMatrix::zeros(CHUNK_ROWS, pz);
            let mut x = DMatrix::zeros(CHUNK_ROWS, pg);
            let mut fitted = DMatrix::zeros(CHUNK_ROWS, p);
            for (range, segment) in group {
                let (start, rows) = (range.start, range.len());
                regressors(
                    &u_refs,
                    &u_tail_refs,
                    &ones,
                    0,
                    (range.clone(), segment.start),
                    l_g,
                    &mut x,
                    0,
                );
                let lead = settings.instrument_lead;
                instruments(y0, range.clone(), segment.clone(), l_z, lead, &mut z);
                let mut fitted_rows = fitted.rows_mut(0, rows);
                fitted_rows.gemm(1.0, &x.rows(0, rows), &g, 0.0);
                // v̂_i over the chunk, in place of the fit.
                for i in 0..p {
                    let residual = residual(i, start..start + rows);
                    for (v, e) in fitted_rows.column_mut(i).iter_mut().zip(residual) {
                        *v = e - *v;
                    }
                }
                let height = z.nrows();
                let instrument_rows = z.as_slice();
                // The chunk's rows block by block: Ψ_b += Z_bᵀ·v̂_b.
                let mut piece_start = start;
                while piece_start < range.end {
                    let b = piece_start / block;
                    let piece_end = ((b + 1) * block).min(range.end);
                    let local = piece_start - start..piece_end - start;
                    let mut score = part.column_mut(b - first_block);
                    for i in 0..p {
                        let v = &fitted_rows.column(i);
                        let v = &v.as_slice()[local.clone()];
                        for j in 0..pz {
                            let column = &instrument_rows[j * height..j * height + rows];
                            score[i * pz + j] += dot(&column[local.clone()], v);
                        }
                    }
                    piece_start = piece_end;
                }
            }
            (first_block, part)
        })
        .collect();
    let mut scores = DMatrix::zeros(p * pz, n_blocks);
    for (first_block, part) in &parts {
        let mut target = scores.columns_mut(*first_block, part.ncols());
        target += part;
    }
    drop(parts);
    // Centred, since an over-identified estimator's residual is not orthogonal to every
    // instrument: the bootstrap must resample scores of mean zero.
    let mean_score = scores.column_sum() / nf;
    for b in 0..n_blocks {
        let length = block.min(n - b * block) as f64;
        let mut score = scores.column_mut(b);
        score.axpy(-length, &mean_score, 1.0);
    }
    // The estimation noise of each channel's step response over the window: the
    // bootstrap's covariance of ĝ_i is K·(Σ_b Ψ_b,i·Ψ_b,iᵀ)·Kᵀ exactly (n_blocks draws of
    // centred block scores), so tr Cov(Δŝ_ij) = Σ_b ‖T·(K·Ψ_b,i)_j‖², T the running sum
    // over the FIR's lags, in the record's units.
    let (tail_impulses, tail_window) = laguerre_impulses(pole, k_tail);
    let window = l_g + tail_window;
    // One block's parameters (L_g lags, K tail weights) as the impulse response over the
    // score window, into `impulse`.
    let expand = |parameters: &[f64], scale: f64, impulse: &mut [f64]| {
        for (h, theta) in impulse[..l_g].iter_mut().zip(parameters) {
            *h = theta * scale;
        }
        impulse[l_g..].fill(0.0);
        for (k, theta) in parameters[l_g..].iter().enumerate() {
            let basis = &tail_impulses[k * tail_window..(k + 1) * tail_window][..window - l_g];
            for (h, f) in impulse[l_g..].iter_mut().zip(basis) {
                *h += theta * scale * f;
            }
        }
    };
    let mut step_noise = vec![0.0; p * m];
    let mut impulse = vec![0.0; window];
    for i in 0..p {
        let changes = &gain * scores.rows(i * pz, pz);
        for b in 0..n_blocks {
            let change = changes.column(b);
            for j in 0..m {
                expand(
                    &change.as_slice()[j * nb..(j + 1) * nb],
                    su[j] / sy[i],
                    &mut impulse,
                );
                let mut step = 0.0;
                let mut sum = 0.0;
                for h in &impulse {
                    step += h;
                    sum += step * step;
                }
                step_noise[i * m + j] += sum;
            }
        }
    }
    // The replicates: each draws n_blocks blocks with replacement and sums their scores,
    // Zᵀv* (the block bootstrap of the estimating equation), and its estimate is
    // ĝ + K·Zᵀv*, every CV from the same draw.
    let replicates = settings.replicates;
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let mut zv = DMatrix::zeros(p * pz, replicates);
    for j in 0..replicates {
        let mut sum = zv.column_mut(j);
        for _ in 0..n_blocks {
            sum += scores.column(rng.random_range(0..n_blocks));
        }
    }
    let mut thetas: Vec<Vec<f64>> = vec![Vec::with_capacity(replicates); p];
    for j in 0..replicates {
        let zv_j = DMatrix::from_column_slice(pz, p, zv.column(j).as_slice());
        let theta_j = &theta + stack(&(&gain * zv_j));
        for (i, list) in thetas.iter_mut().enumerate() {
            list.push(index_of(i, &theta_j));
        }
    }
    let alpha = 1.0 - settings.confidence;
    let mut evidence = Vec::with_capacity(p);
    for (i, mut thetas) in thetas.into_iter().enumerate() {
        if !moving[i] || error_variance[i].is_nan() || error_variance[i] <= 0.0 {
            evidence.push(None);
            continue;
        }
        let raw_index = index_of(i, &theta);
        if !raw_index.is_finite() || thetas.iter().any(|t| !t.is_finite()) {
            return Err(Error::NonFiniteIndex {
                quantity: "the matched Ivar",
                value: raw_index,
            });
        }
        thetas.sort_by(f64::total_cmp);
        let mean = thetas.iter().sum::<f64>() / replicates as f64;
        let quantile = |q: f64| {
            let position = q * (replicates - 1) as f64;
            let (lo, frac) = (position.floor() as usize, position.fract());
            let hi = (lo + 1).min(replicates - 1);
            thetas[lo] * (1.0 - frac) + thetas[hi] * frac
        };
        evidence.push(Some(Evidence {
            index: (2.0 * raw_index - mean).max(0.0),
            lower: (2.0 * raw_index - quantile(1.0 - alpha / 2.0)).max(0.0),
            upper: (2.0 * raw_index - quantile(alpha / 2.0)).max(0.0),
            raw_index,
            model_error_length: l_g,
            block_length: block,
            replicates,
            confidence: settings.confidence,
        }));
    }

    // ΔĜ in the record's units: g_ij = ĝ_ij·su_j/sy_i.
    let mut fir = vec![0.0; p * m * window];
    let mut constant = vec![0.0; p];
    for i in 0..p {
        let column = g.column(i);
        for j in 0..m {
            let target = &mut fir[(i * m + j) * window..(i * m + j + 1) * window];
            expand(
                &column.as_slice()[j * nb..(j + 1) * nb],
                su[j] / sy[i],
                target,
            );
        }
        constant[i] = g[(m * nb, i)] / sy[i];
    }
    // Scaled back to the record's units, an estimate of signals near the ends of f64's
    // range can overflow; it is then no estimate.
    if let Some(&value) = fir.iter().chain(&constant).find(|v| !v.is_finite()) {
        return Err(Error::NonFiniteIndex {
            quantity: "the model error estimate",
            value,
        });
    }
    let model_error = ModelErrorEstimate {
        n_outputs: p,
        n_inputs: m,
        length: window,
        fir_length: l_g,
        tail_functions: k_tail,
        fir,
        constant,
        step_noise,
        input_condition: input_condition(&a, m, l_g, k_tail),
    };
    Ok(ChannelEvidence {
        evidence,
        model_error,
    })
}

/// The variance inflation of the worst-separated MV: 1/(1 − ρ²) for ρ the largest
/// canonical correlation between one MV's block of instrumented regressors (its L_g
/// lags as the instruments predict them) and all the other MVs' blocks, in the
/// instrumented Gram `a` (pg × pg, the constant last, partialled out). See
/// [`ModelErrorEstimate::input_condition`].
fn input_condition(a: &DMatrix<f64>, m: usize, l_g: usize, k_tail: usize) -> f64 {
    if m == 1 {
        return 1.0;
    }
    // The FIR's lags only: the tail's Laguerre forms of slow MVs are alike across MVs
    // whatever the set-points did, and SEPARABILITY_LIMIT is a bound on the lags' blocks.
    let block = l_g + k_tail;
    let c = m * l_g;
    let index = |r: usize| (r / l_g) * block + r % l_g;
    let last = m * block;
    let acc = a[(last, last)];
    let mut g = DMatrix::from_fn(c, c, |r, k| a[(index(r), index(k))]);
    if acc > 0.0 {
        let col = DMatrix::from_fn(c, 1, |r, _| a[(index(r), last)]);
        g -= &col * col.transpose() / acc;
    }
    // A relative ridge keeps the blocks' factors defined: an FIR's lags of a slow signal
    // are nearly collinear within a block, which says nothing of separability.
    let ridge = 1e-9 * g.trace() / c as f64;
    for i in 0..c {
        g[(i, i)] += ridge.max(f64::MIN_POSITIVE);
    }
    let mut worst = 0.0f64;
    for j in 0..m {
        let own: Vec<usize> = (j * l_g..(j + 1) * l_g).collect();
        let other: Vec<usize> = (0..c).filter(|k| !own.contains(k)).collect();
        let pick = |rows: &[usize], cols: &[usize]| {
            DMatrix::from_fn(rows.len(), cols.len(), |r, k| g[(rows[r], cols[k])])
        };
        let (g_jj, g_jo, g_oo) = (pick(&own, &own), pick(&own, &other), pick(&other, &other));
        let (Some(l_jj), Some(c_oo)) = (g_jj.cholesky(), g_oo.cholesky()) else {
            return f64::INFINITY;
        };
        // S = L⁻¹ G_jo G_oo⁻¹ G_oj L⁻ᵀ, whose largest eigenvalue is ρ².
        let Some(left) = l_jj.l().solve_lower_triangular(&g_jo) else {
            return f64::INFINITY;
        };
        let s = &left * c_oo.solve(&left.transpose());
        let s = (&s + s.transpose()) * 0.5;
        let rho2 = s
            .symmetric_eigenvalues()
            .iter()
            .fold(0.0f64, |m, &v| m.max(v));
        worst = worst.max(rho2);
    }
    if worst >= 1.0 {
        f64::INFINITY
    } else {
        1.0 / (1.0 - worst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nomsens_lti::{Discrete, StateSpace};

    /// The index's regressors filtered block by block (each block's look-back from the
    /// block before) equal S0's channels and the Laguerre forms run over each whole
    /// segment, in every block, with segments that start inside blocks (so that a look-back
    /// is cut at a segment's start) and one shorter than a block.
    #[test]
    fn windows_equal_whole_segment_filtering() -> Result<()> {
        let a = DMatrix::from_row_slice(3, 3, &[0.9, 0.1, 0.0, -0.2, 0.7, 0.3, 0.0, 0.1, 0.5]);
        let b = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.5, -1.0, 0.0, 2.0]);
        let c = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, -0.5]);
        let d = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.0, 1.0]);
        let sensitivity = NominalSensitivity::from_ss(StateSpace::new(
            a,
            b,
            c,
            d,
            Discrete::new(1.0).expect("a positive sample time"),
        )?)?;
        let (p, m, k_tail, l_g, pole) = (2, 2, 2, 6, 0.8);
        // Segments: four blocks and a bit, a short one that ends inside the next block,
        // and a long one.
        let segment_lengths = [65_536 + 1_030, 1_027, 2 * 65_536];
        let n: usize = segment_lengths.iter().sum();
        let signal = |seed: f64| -> Vec<f64> {
            (0..n)
                .map(|t| ((t as f64 * seed).sin() + (t as f64 * 0.37 * seed).cos()).signum())
                .collect()
        };
        let u = [signal(0.013), signal(0.029)];
        let ones = vec![1.0; n];
        let sources: Vec<&[f64]> = vec![&u[0], &u[1], &ones];
        let sy = [0.5, 2.0];
        let bank = FilterBank {
            sources: &sources,
            filters: sensitivity.column_filters()?,
            laguerre: Laguerre::new(pole, k_tail),
            scales: (0..p)
                .flat_map(|i| sy.iter().map(move |sk| sy[i] / sk))
                .collect(),
            lookback: l_g + 1,
        };
        // The reference: each source on channel k over each whole segment.
        let mut filtered = vec![vec![vec![0.0; n]; m + 1]; p * p];
        let mut tails = vec![vec![vec![0.0; n]; m * k_tail]; p * p];
        let zeros = vec![0.0; n];
        let mut offset = 0;
        for &length in &segment_lengths {
            let range = offset..offset + length;
            offset += length;
            for k in 0..p {
                for (s, source) in sources.iter().enumerate() {
                    let inputs: Vec<&[f64]> = (0..p)
                        .map(|c| {
                            if c == k {
                                &source[range.clone()]
                            } else {
                                &zeros[range.clone()]
                            }
                        })
                        .collect();
                    for (i, out) in sensitivity.filter_channels(&inputs)?.iter().enumerate() {
                        let target = &mut filtered[i * p + k][s][range.clone()];
                        for (t, v) in target.iter_mut().zip(out) {
                            *t = v * sy[i] / sy[k];
                        }
                        if s < m {
                            let mut forms = Vec::new();
                            laguerre_signals(target, &[length], pole, k_tail, &mut forms);
                            for (t, form) in forms.chunks_exact(length).enumerate() {
                                tails[i * p + k][s * k_tail + t][range.clone()]
                                    .copy_from_slice(form);
                            }
                        }
                    }
                }
            }
        }
        let all_chunks: Vec<_> = chunks(&segment_lengths).collect();
        let blocks: Vec<&[_]> = all_chunks.chunks(PIPELINE_CHUNKS).collect();
        assert!(blocks.len() >= 10, "the record spans many blocks");
        let mut filler = Filler::new(&bank);
        let (mut current, mut next) = (bank.block(), bank.block());
        filler.fill(&bank, blocks[0], None, &mut current)?;
        let tolerance = 64.0 * f64::EPSILON * 10.0;
        let mut checked = 0;
        for (b, block_chunks) in blocks.iter().enumerate() {
            let (first_rows, first_segment) = &block_chunks[0];
            assert_eq!(
                current.start,
                bank.first_read(first_rows, first_segment.start)
            );
            assert_eq!(current.end, block_chunks[block_chunks.len() - 1].0.end);
            let span = current.start..current.end;
            for i in 0..p {
                for k in 0..p {
                    let (signals, tail_signals, last) = current.signals(i, k);
                    let expected = &filtered[i * p + k];
                    let mut pairs: Vec<(&[f64], &[f64])> = signals
                        .iter()
                        .zip(&expected[..m])
                        .map(|(a, b)| (*a, &b[span.clone()]))
                        .collect();
                    pairs.push((last, &expected[m][span.clone()]));
                    for (a, b) in tail_signals.iter().zip(&tails[i * p + k]) {
                        pairs.push((a, &b[span.clone()]));
                    }
                    assert_eq!(pairs.len(), m + 1 + m * k_tail);
                    for (found, wanted) in pairs {
                        assert_eq!(found.len(), wanted.len());
                        for (f, w) in found.iter().zip(wanted) {
                            assert!((f - w).abs() <= tolerance * w.abs().max(1.0), "{f} {w}");
                        }
                        checked += found.len();
                    }
                }
            }
            if let Some(following) = blocks.get(b + 1) {
                filler.fill(&bank, following, Some(&current), &mut next)?;
                std::mem::swap(&mut current, &mut next);
            }
        }
        assert!(checked > p * p * (m + 1 + m * k_tail) * n);
        Ok(())
    }
}
