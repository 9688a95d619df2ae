//! The first stage: the set-point-driven part of each MV that instruments the
//! regressors, and how well the instrumented regressors separate the MVs.

use nalgebra::DMatrix;

use super::design::{Design, Layout, SegmentRows, apply_within};
use super::laguerre_products::first_stage_products;
use super::stream::{RunFilter, Runs, Source};
use super::{FIRST_STAGE_FOLDS, FIRST_STAGE_LAGS, FIRST_STAGE_TAILS};
use crate::error::{Error, Result};

/// The pseudo-inverse of a square Gram, singular values below 1e-12 of the largest
/// dropped; `None` when it is not finite.
pub(super) fn inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let svd = nomsens_lti::svd(m, true, true)?;
    let largest = svd.singular_values.max();
    svd.pseudo_inverse(1e-12 * largest).ok()
}

/// The set-point-driven part of each MV (scaled): least squares of u_j(t) on the
/// set-points' lags 0..[`FIRST_STAGE_LAGS`] and K Laguerre forms of pole `pole` at lag
/// [`FIRST_STAGE_LAGS`], and 1, over every segment's samples, K the one of
/// [`FIRST_STAGE_TAILS`]
/// (within `parameters` regressors) of least BIC summed over the MVs,
/// n·ln(RSS_j/n) + k·ln n. The real loop's set-point response is what the first stage
/// follows: one that rings (a mismatch that makes the loop oscillate) needs more forms of
/// the nominal loop's pole than a damped one.
///
/// Each sample's fitted value comes from the fit without its fold (cross-fitting): the
/// record is cut into blocks of about the nominal loop's settling time, dealt to
/// [`FIRST_STAGE_FOLDS`] folds in turn, and a fold's fit is the full normal equations less
/// the fold's own sums. A fit that has seen a sample's disturbance would carry part of
/// the feedback's response to it into the instrument, which biases the second stage
/// towards least squares by about the first stage's number of parameters over the
/// set-point's information; a fit without the sample's neighbourhood carries none of it,
/// while every fit still sees all but a tenth of the set-point's moves.
pub(super) fn first_stage(
    inputs: &[Vec<f64>],
    set_points: Vec<Vec<f64>>,
    segments: &[SegmentRows],
    pole: f64,
    parameters: usize,
) -> Result<Vec<Vec<f64>>> {
    let n = inputs[0].len();
    let p = set_points.len();
    // The set-points' moves: each segment's set-points less their first value, so that
    // the forms start at rest with them (a level would give every form a start-up
    // transient that only the first block of a segment holds, and that no fit without
    // that block could follow); the constant takes the MVs' level.
    let moves: Vec<Vec<f64>> = set_points
        .into_iter()
        .map(|mut r| {
            for (start, rows) in segments {
                let first = r[*start];
                r[*start..rows.end].iter_mut().for_each(|v| *v -= first);
            }
            r
        })
        .collect();
    let rows: usize = segments.iter().map(|(_, r)| r.len()).sum();
    let squares: Vec<f64> = inputs
        .iter()
        .map(|u| {
            segments
                .iter()
                .flat_map(|(_, r)| u[r.clone()].iter())
                .map(|v| v * v)
                .sum()
        })
        .collect();
    // The candidates within `parameters` (the fewest forms always), and one Gram and one
    // cross product per MV of the largest: a smaller candidate's are their sub-blocks (per
    // set-point its lags and then its forms, the constant last).
    let candidates: Vec<usize> = FIRST_STAGE_TAILS
        .iter()
        .copied()
        .enumerate()
        .filter(|&(c, tail)| c == 0 || p * (FIRST_STAGE_LAGS + tail) <= parameters)
        .map(|(_, tail)| tail)
        .collect();
    let largest_tail = candidates[candidates.len() - 1];
    let layout_of = |tail: usize| Layout {
        sources: p,
        fir: FIRST_STAGE_LAGS,
        tail,
        first_lag: 0,
    };
    let blocks = deal_blocks(segments, settling_samples(pole));
    let columns = p * (FIRST_STAGE_LAGS + largest_tail) + 1;
    let mut fold_grams = vec![DMatrix::zeros(columns, columns); FIRST_STAGE_FOLDS];
    let mut fold_crosses =
        vec![vec![nalgebra::DVector::zeros(columns); inputs.len()]; FIRST_STAGE_FOLDS];
    let streamed = Streamed {
        moves: &moves,
        segments,
        blocks: &blocks,
        pole,
    };
    streamed.for_each_piece(largest_tail, |fold, sources, offset, piece| {
        let local: Vec<&[f64]> = inputs
            .iter()
            .map(|u| &u[offset..offset + sources[0][0].len()])
            .collect();
        let (g, c) = first_stage_products(sources, &local, &[(0, piece)], FIRST_STAGE_LAGS, pole);
        fold_grams[fold] += g;
        for (sum, c) in fold_crosses[fold].iter_mut().zip(c) {
            *sum += c;
        }
    })?;
    let full_gram = fold_grams
        .iter()
        .fold(DMatrix::zeros(columns, columns), |a, g| a + g);
    let full_crosses: Vec<nalgebra::DVector<f64>> = (0..inputs.len())
        .map(|j| {
            fold_crosses
                .iter()
                .fold(nalgebra::DVector::zeros(columns), |a, c| a + &c[j])
        })
        .collect();
    let width = FIRST_STAGE_LAGS + largest_tail;
    let no_factor = || Error::NonFiniteIndex {
        quantity: "the inputs' set-point-driven parts (their normal equations)",
        value: f64::NAN,
    };
    let columns_of = |tail: usize| -> Vec<usize> {
        (0..p)
            .flat_map(|source| (0..FIRST_STAGE_LAGS + tail).map(move |c| source * width + c))
            .chain(std::iter::once(p * width))
            .collect()
    };
    let mut best: Option<(f64, usize)> = None;
    for &tail in &candidates {
        // The constant's column comes after every set-point's block.
        let columns = columns_of(tail);
        let sub_gram = full_gram.select_rows(&columns).select_columns(&columns);
        let factor = ridge_cholesky(&sub_gram).ok_or_else(no_factor)?;
        let k = columns.len();
        let mut criterion = k as f64 * (rows as f64).ln() * inputs.len() as f64;
        for (full_cross, &squares) in full_crosses.iter().zip(&squares) {
            let c = full_cross.select_rows(&columns);
            let theta = factor.solve(&c);
            let rss = (squares - theta.dot(&c)).max(f64::MIN_POSITIVE * squares.max(1.0));
            criterion += rows as f64 * (rss / rows as f64).ln();
        }
        if best.as_ref().is_none_or(|(b, _)| criterion < *b) {
            best = Some((criterion, tail));
        }
    }
    let Some((_, tail)) = best else {
        return Ok(Vec::new());
    };
    let columns = columns_of(tail);
    // Each fold's fit, per MV: the full normal equations less the fold's own sums.
    let mut thetas: Vec<Vec<Vec<f64>>> = Vec::with_capacity(FIRST_STAGE_FOLDS);
    for (fold_gram, fold_cross) in fold_grams.iter().zip(&fold_crosses) {
        let without = (&full_gram - fold_gram)
            .select_rows(&columns)
            .select_columns(&columns);
        let factor = ridge_cholesky(&without).ok_or_else(no_factor)?;
        thetas.push(
            full_crosses
                .iter()
                .zip(fold_cross)
                .map(|(full_cross, own)| {
                    let theta = factor.solve(&(full_cross - own).select_rows(&columns));
                    theta.iter().copied().collect()
                })
                .collect(),
        );
    }
    let mut fitted: Vec<Vec<f64>> = inputs.iter().map(|_| vec![0.0; n]).collect();
    streamed.for_each_piece(tail, |fold, sources, offset, piece| {
        let signals: Vec<&[f64]> = sources.iter().flatten().copied().collect();
        let design = Design {
            layout: layout_of(tail),
            signals: &signals,
            constant: None,
        };
        let end = offset + sources[0][0].len();
        for (out, theta) in fitted.iter_mut().zip(&thetas[fold]) {
            apply_within(&design, theta, &[(0, piece.clone())], &mut out[offset..end]);
        }
    })?;
    Ok(fitted)
}

/// The samples before a run that the first stage's design reads: its lags and the
/// state of the forms' all-pass section one sample earlier.
const STREAM_HISTORY: usize = FIRST_STAGE_LAGS + 1;

/// The first stage's design streamed over the record ([`Runs`]): the set-points' moves
/// and their Laguerre forms, a run of samples at a time, dealt to the blocks' folds.
struct Streamed<'a> {
    moves: &'a [Vec<f64>],
    segments: &'a [SegmentRows],
    /// Every block's fold and rows, in the record's order.
    blocks: &'a [(usize, SegmentRows)],
    pole: f64,
}

impl Streamed<'_> {
    /// Calls `visit(fold, sources, offset, rows)` for each piece of a block within a run:
    /// `sources[i]` holds set-point i's moves and its `k` forms over the samples
    /// `offset..` of one segment, indexed from `offset`, and `rows` are the piece's rows
    /// in that indexing (a run holds [`STREAM_HISTORY`] samples before its rows, all
    /// that the design reads there, but a segment's first).
    fn for_each_piece(
        &self,
        k: usize,
        mut visit: impl FnMut(usize, &[Vec<&[f64]>], usize, std::ops::Range<usize>),
    ) -> Result<()> {
        let mut runs = Runs {
            sources: self
                .moves
                .iter()
                .map(|r| Source {
                    signal: Some(r),
                    filter: RunFilter::Identity,
                    forms: k,
                })
                .collect(),
            segments: self.segments,
            pole: self.pole,
            history: STREAM_HISTORY,
        };
        let mut next_block = 0;
        runs.for_each_run(|run, rows| {
            let offset = run.origin;
            let sources: Vec<Vec<&[f64]>> =
                run.signals.chunks(1 + k).map(<[&[f64]]>::to_vec).collect();
            let (first, last) = (offset + rows.start, offset + rows.end);
            // The blocks that meet this run, from the first not yet done.
            let mut b = next_block;
            while let Some((fold, (_, block))) = self.blocks.get(b) {
                if block.start >= last {
                    break;
                }
                let piece = block.start.max(first)..block.end.min(last);
                if !piece.is_empty() {
                    visit(
                        *fold,
                        &sources,
                        offset,
                        piece.start - offset..piece.end - offset,
                    );
                }
                if block.end <= last {
                    next_block = b + 1;
                }
                b += 1;
            }
        })
    }
}

/// The samples the nominal loop takes to settle to 1 % from its slowest mode of radius
/// `pole` (S0's spectral radius), at least the first stage's lags twice over.
fn settling_samples(pole: f64) -> usize {
    let least = 2 * (FIRST_STAGE_LAGS + 1);
    if !(pole > 0.0 && pole < 1.0) {
        return least;
    }
    let samples = (0.01f64.ln() / pole.ln()).ceil();
    if samples.is_finite() {
        (samples as usize).max(least)
    } else {
        least
    }
}

/// The most blocks per fold: beyond them the blocks grow with the record (a longer block
/// leaves out more of a sample's neighbourhood, which costs nothing), so that the folds'
/// products cost one pass over the rows plus a bounded number of blocks' edges.
const MAX_BLOCKS_PER_FOLD: usize = 64;

/// The rows of every segment cut into blocks of `block` samples (the last of a segment
/// shorter), block b of the record dealt to fold b mod [`FIRST_STAGE_FOLDS`]: each block's
/// fold and rows, in the record's order. With fewer blocks than twice the folds the
/// blocks shrink so that every fold holds at least two, and with more than
/// [`MAX_BLOCKS_PER_FOLD`] per fold they grow.
fn deal_blocks(segments: &[SegmentRows], block: usize) -> Vec<(usize, SegmentRows)> {
    let rows: usize = segments.iter().map(|(_, r)| r.len()).sum();
    let block = block
        .max(rows.div_ceil(MAX_BLOCKS_PER_FOLD * FIRST_STAGE_FOLDS))
        .min(rows / (2 * FIRST_STAGE_FOLDS))
        .max(1);
    let mut blocks = Vec::new();
    for (start, r) in segments {
        let mut first = r.start;
        while first < r.end {
            let end = (first + block).min(r.end);
            blocks.push((blocks.len() % FIRST_STAGE_FOLDS, (*start, first..end)));
            first = end;
        }
    }
    blocks
}

/// The Cholesky factor of G + λI, λ = 1e-12 of G's mean diagonal (collinear lags of a
/// slow signal), then 1e-10 and 1e-8 when rounding has cost G its definiteness.
pub(super) fn ridge_cholesky(
    gram: &DMatrix<f64>,
) -> Option<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    let p = gram.nrows();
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

/// The variance inflation of the worst-separated MV: 1/(1 − ρ²) for ρ the largest
/// canonical correlation between one MV's block of instrumented regressors (its L_g
/// lags as the instruments predict them) and all the other MVs' blocks, in the
/// instrumented Gram `a` (pg × pg, the constant last, partialled out). See
/// [`ModelErrorEstimate::input_condition`].
pub(super) fn input_condition(a: &DMatrix<f64>, m: usize, l_g: usize, k_tail: usize) -> f64 {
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
        // nalgebra's symmetric eigenvalue iteration does not end on NaN.
        if s.iter().any(|v| !v.is_finite()) {
            return f64::INFINITY;
        }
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
    use crate::evidence::basis::laguerre_forms;
    use crate::evidence::design::apply_within;
    use crate::evidence::test_signal as signal;

    /// The first stage's design of `p` set-points with `k` forms each.
    fn design_of<'a>(signals: &'a [&'a [f64]], p: usize, k: usize) -> Design<'a> {
        Design {
            layout: Layout {
                sources: p,
                fir: FIRST_STAGE_LAGS,
                tail: k,
                first_lag: 0,
            },
            signals,
            constant: None,
        }
    }

    /// The streamed design's products per fold, and its products with coefficients, equal
    /// those of the whole record's forms: on segments whose rows begin after their starts,
    /// with blocks that cross the runs, for one set-point and for two.
    #[test]
    fn streamed_pieces_equal_the_whole_records_design() {
        let lengths = [9000, 3 * crate::evidence::stream::STREAM_CHUNK + 17, 700];
        let n: usize = lengths.iter().sum();
        let segments: Vec<SegmentRows> = vec![
            (0, 0..9000),
            (9000, 9040..9000 + lengths[1]),
            (n - 700, n - 700..n),
        ];
        let (pole, k, lags) = (0.9, 5, FIRST_STAGE_LAGS);
        let u = signal(n, 0.17);
        for p in [1, 2] {
            let moves: Vec<Vec<f64>> = (0..p).map(|i| signal(n, 0.01 + 0.013 * i as f64)).collect();
            let whole: Vec<Vec<Vec<f64>>> = moves
                .iter()
                .map(|r| {
                    std::iter::once(r.clone())
                        .chain(laguerre_forms(r, &lengths, pole, k))
                        .collect()
                })
                .collect();
            let sources: Vec<Vec<&[f64]>> = whole
                .iter()
                .map(|s| s.iter().map(Vec::as_slice).collect())
                .collect();
            let blocks = deal_blocks(&segments, 1500);
            let streamed = Streamed {
                moves: &moves,
                segments: &segments,
                blocks: &blocks,
                pole,
            };
            let columns = p * (lags + k) + 1;
            let mut grams = vec![DMatrix::zeros(columns, columns); FIRST_STAGE_FOLDS];
            let theta: Vec<f64> = (0..columns).map(|c| (c as f64 * 0.7).cos()).collect();
            let mut fitted = vec![0.0; n];
            streamed
                .for_each_piece(k, |fold, local, offset, piece| {
                    let len = local[0][0].len();
                    let inputs = [&u[offset..offset + len]];
                    grams[fold] +=
                        first_stage_products(local, &inputs, &[(0, piece.clone())], lags, pole).0;
                    let signals: Vec<&[f64]> = local.iter().flatten().copied().collect();
                    apply_within(
                        &design_of(&signals, p, k),
                        &theta,
                        &[(0, piece)],
                        &mut fitted[offset..offset + len],
                    );
                })
                .unwrap();
            let signals: Vec<&[f64]> = sources.iter().flatten().copied().collect();
            let design = design_of(&signals, p, k);
            let mut want_fitted = vec![0.0; n];
            for fold in 0..FIRST_STAGE_FOLDS {
                let rows: Vec<SegmentRows> = blocks
                    .iter()
                    .filter(|(f, _)| *f == fold)
                    .map(|(_, r)| r.clone())
                    .collect();
                let want = first_stage_products(&sources, &[&u], &rows, lags, pole).0;
                let scale = want.amax();
                assert!(
                    (&grams[fold] - &want).amax() <= 1e-12 * scale,
                    "fold {fold}, {p} set-points"
                );
                apply_within(&design, &theta, &rows, &mut want_fitted);
            }
            for (t, (a, b)) in fitted.iter().zip(&want_fitted).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "sample {t}: {a} against {b}"
                );
            }
        }
    }
}
