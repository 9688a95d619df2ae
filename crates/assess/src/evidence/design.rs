//! The estimator's designs without forming them: a design is a list of sources, each
//! with a run of FIR lags and the lag of its Laguerre tail forms, and a constant column.
//! Its cross products come from [`super::lags`], its products with coefficients from FIR
//! filtering, both per segment from rest.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use super::lags::{LaggedGram, cross_jobs, lagged_sum, shifted_dots};

/// A segment's start and the rows of it that enter the sums.
pub(crate) type SegmentRows = (usize, Range<usize>);

/// The columns of a design: for each of `sources` signals, its lags
/// `first_lag..first_lag + fir`, then lag `first_lag + fir` of each of its `tail` Laguerre
/// forms; after every source's block, one constant column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Layout {
    pub(crate) sources: usize,
    pub(crate) fir: usize,
    pub(crate) tail: usize,
    pub(crate) first_lag: usize,
}

impl Layout {
    /// The columns of one source's block.
    pub(crate) fn block(&self) -> usize {
        self.fir + self.tail
    }
    /// Every column, the constant included.
    pub(crate) fn columns(&self) -> usize {
        self.sources * self.block() + 1
    }
    /// The constant's column.
    pub(crate) fn constant(&self) -> usize {
        self.columns() - 1
    }
    fn fir_lags(&self) -> Range<usize> {
        self.first_lag..self.first_lag + self.fir
    }
    fn tail_lag(&self) -> Range<usize> {
        let lag = self.first_lag + self.fir;
        lag..lag + 1
    }
}

/// The signals behind a design: per source, the source and then its tail forms, each over
/// the whole record; and what its constant column holds (1, or one signal per design).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Design<'a> {
    pub(crate) layout: Layout,
    /// Source s's signal at `s·(1 + tail)`, its tail form k at `s·(1 + tail) + 1 + k`.
    pub(crate) signals: &'a [&'a [f64]],
    /// The constant column's signal at lag 0; `None` for ones.
    pub(crate) constant: Option<&'a [f64]>,
}

impl<'a> Design<'a> {
    /// The design of `signals` in `layout` with a constant column of ones.
    pub(crate) fn with_ones(layout: Layout, signals: &'a [&'a [f64]]) -> Self {
        Self {
            layout,
            signals,
            constant: None,
        }
    }
}

impl<'a> Design<'a> {
    /// The columns of every source, source by source.
    fn all_parts(&self) -> Vec<(&'a [f64], Range<usize>, usize)> {
        (0..self.layout.sources)
            .flat_map(|s| self.parts(s))
            .collect()
    }
    /// The columns of source s: (signal, lags, first column).
    fn parts(&self, s: usize) -> impl Iterator<Item = (&'a [f64], Range<usize>, usize)> + '_ {
        let l = self.layout;
        let base = s * (1 + l.tail);
        let first = s * l.block();
        std::iter::once((self.signals[base], l.fir_lags(), first)).chain(
            (0..l.tail).map(move |k| (self.signals[base + 1 + k], l.tail_lag(), first + l.fir + k)),
        )
    }
}

/// True when A and B are one design (the same signals), so that AᵀB is symmetric.
fn same(a: &Design<'_>, b: &Design<'_>) -> bool {
    let constants = match (a.constant, b.constant) {
        (None, None) => true,
        (Some(x), Some(y)) => std::ptr::eq(x, y),
        _ => false,
    };
    constants
        && a.layout == b.layout
        && a.signals.len() == b.signals.len()
        && a.signals
            .iter()
            .zip(b.signals)
            .all(|(x, y)| std::ptr::eq(*x, *y))
}

/// Aᵀ·B over the rows of every segment (`A.columns() × B.columns()`): per segment, every
/// sum of lagged products formed in one pass over the rows ([`shifted_dots`]). For AᵀA
/// only the blocks on and above the diagonal are formed, the others are their mirror (the
/// same sums formed the same way, their factors swapped).
pub(crate) fn gram(a: &Design<'_>, b: &Design<'_>, segments: &[SegmentRows]) -> DMatrix<f64> {
    let (ca, cb) = (a.layout.constant(), b.layout.constant());
    let mut out = DMatrix::zeros(a.layout.columns(), b.layout.columns());
    let (parts_a, parts_b) = (a.all_parts(), b.all_parts());
    let symmetric = same(a, b);
    for (start, rows) in segments {
        let start = *start;
        let mut grams = Vec::new();
        for (p, &(fa, ref lags_a, col_a)) in parts_a.iter().enumerate() {
            let skip = if symmetric { p } else { 0 };
            for &(fb, ref lags_b, col_b) in parts_b.iter().skip(skip) {
                grams.push((
                    LaggedGram::new((fa, lags_a.clone()), (fb, lags_b.clone())),
                    col_a,
                    col_b,
                ));
            }
        }
        let mut jobs = Vec::new();
        let mut ends = Vec::with_capacity(grams.len());
        for (gram, _, _) in &grams {
            gram.jobs(&mut jobs);
            ends.push(jobs.len());
        }
        // The lagged columns against the other design's constant signal, and their entries.
        let crosses = jobs.len();
        let mut targets = Vec::new();
        if let Some(c) = b.constant {
            for &(fa, ref lags_a, col_a) in &parts_a {
                targets.extend((0..lags_a.len()).map(|i| (col_a + i, cb)));
                cross_jobs((fa, lags_a.clone()), c, &mut jobs);
            }
        }
        if let (Some(c), false) = (a.constant, symmetric) {
            for &(fb, ref lags_b, col_b) in &parts_b {
                targets.extend((0..lags_b.len()).map(|j| (ca, col_b + j)));
                cross_jobs((fb, lags_b.clone()), c, &mut jobs);
            }
        }
        let sums = shifted_dots(&jobs, start, rows);
        let mut begin = 0;
        for ((gram, col_a, col_b), &end) in grams.iter().zip(&ends) {
            gram.finish(&sums[begin..end], start, rows, |i, j, v| {
                out[(col_a + i, col_b + j)] += v
            });
            begin = end;
        }
        for (&target, &v) in targets.iter().zip(&sums[crosses..]) {
            out[target] += v;
        }
        // Against a constant column of ones.
        if b.constant.is_none() {
            for &(fa, ref lags_a, col_a) in &parts_a {
                lagged_sum((fa, lags_a.clone()), start, rows, |i, v| {
                    out[(col_a + i, cb)] += v
                });
            }
        }
        if a.constant.is_none() && !symmetric {
            for &(fb, ref lags_b, col_b) in &parts_b {
                lagged_sum((fb, lags_b.clone()), start, rows, |j, v| {
                    out[(ca, col_b + j)] += v
                });
            }
        }
        out[(ca, cb)] += match (a.constant, b.constant) {
            (None, None) => rows.len() as f64,
            (Some(c), None) | (None, Some(c)) => super::lags::sum(&c[rows.clone()]),
            (Some(x), Some(y)) => super::lags::dot(&x[rows.clone()], &y[rows.clone()]),
        };
    }
    if symmetric {
        for (p, (_, lags_p, col_p)) in parts_a.iter().enumerate() {
            for (_, lags_q, col_q) in parts_a.iter().skip(p + 1) {
                for i in 0..lags_p.len() {
                    for j in 0..lags_q.len() {
                        out[(col_q + j, col_p + i)] = out[(col_p + i, col_q + j)];
                    }
                }
            }
            for i in 0..lags_p.len() {
                out[(ca, col_p + i)] = out[(col_p + i, cb)];
            }
        }
    }
    out
}

/// Aᵀ·e over the rows of every segment, every lagged column's sum in one pass.
pub(crate) fn cross(a: &Design<'_>, e: &[f64], segments: &[SegmentRows]) -> DVector<f64> {
    let mut out = DVector::zeros(a.layout.columns());
    let c = a.layout.constant();
    for (start, rows) in segments {
        let mut jobs = Vec::new();
        let mut targets = Vec::new();
        for s in 0..a.layout.sources {
            for (f, lags, col) in a.parts(s) {
                targets.extend(col..col + lags.len());
                cross_jobs((f, lags), e, &mut jobs);
            }
        }
        for (&target, v) in targets.iter().zip(shifted_dots(&jobs, *start, rows)) {
            out[target] += v;
        }
        out[c] += match a.constant {
            None => super::lags::sum(&e[rows.clone()]),
            Some(k) => super::lags::dot(&k[rows.clone()], &e[rows.clone()]),
        };
    }
    out
}

/// The samples of a product with coefficients formed at a time, so that the output's
/// slice stays in cache while every column's term is added.
const CHUNK: usize = 4096;

/// A·θ at the rows of every segment into `out` (the other samples untouched): each
/// sample's terms added in the order of the columns, the samples chunk by chunk.
pub(crate) fn apply_within(
    a: &Design<'_>,
    theta: &[f64],
    segments: &[SegmentRows],
    out: &mut [f64],
) {
    pulp::Arch::new().dispatch(ApplyWithin {
        a,
        theta,
        segments,
        out,
    });
}

/// [`apply_within`] through `pulp`'s runtime dispatch: its loops vectorised for the
/// widest instruction set, the same additions in the same order.
struct ApplyWithin<'d, 'a> {
    a: &'d Design<'a>,
    theta: &'d [f64],
    segments: &'d [SegmentRows],
    out: &'d mut [f64],
}

impl pulp::WithSimd for ApplyWithin<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        apply_within_here(self.a, self.theta, self.segments, self.out);
    }
}

/// The body of [`apply_within`].
#[inline(always)]
fn apply_within_here<'a>(a: &Design<'a>, theta: &[f64], segments: &[SegmentRows], out: &mut [f64]) {
    let c = a.layout.constant();
    for (start, rows) in segments {
        let span = rows.clone();
        match a.constant {
            None => out[span.clone()].fill(theta[c]),
            Some(k) => {
                for t in span.clone() {
                    out[t] = theta[c] * k[t];
                }
            }
        }
        // Every lagged column's signal, lag and coefficient, in the order of the columns.
        let terms: Vec<(&[f64], usize, f64)> = (0..a.layout.sources)
            .flat_map(|s| a.parts(s))
            .flat_map(|(f, lags, col)| lags.enumerate().map(move |(i, lag)| (f, lag, col + i)))
            .filter_map(|(f, lag, col)| (theta[col] != 0.0).then_some((f, lag, theta[col])))
            .collect();
        // The rows from which every term reads its signal (a lag longer than the segment
        // so far reads nothing before it).
        let longest = terms.iter().map(|t| t.1).max().unwrap_or(0);
        let mut chunk_start = span.start;
        while chunk_start < span.end {
            let chunk_end = (chunk_start + CHUNK).min(span.end);
            let full = (*start + longest).clamp(chunk_start, chunk_end);
            for &(f, lag, w) in &terms {
                let first = (*start + lag).max(chunk_start);
                if first < full {
                    for (y, x) in out[first..full].iter_mut().zip(&f[first - lag..full - lag]) {
                        *y += w * x;
                    }
                }
            }
            if full == chunk_end {
                chunk_start = chunk_end;
                continue;
            }
            // Four terms at a time from there: each sample's additions in the same order.
            let out = &mut out[full..chunk_end];
            let read = |t: &(&'a [f64], usize, f64)| &t.0[full - t.1..chunk_end - t.1];
            let mut groups = terms.chunks_exact(4);
            for g in groups.by_ref() {
                add_terms(
                    out,
                    [read(&g[0]), read(&g[1]), read(&g[2]), read(&g[3])],
                    [g[0].2, g[1].2, g[2].2, g[3].2],
                );
            }
            for t in groups.remainder() {
                add_terms(out, [read(t)], [t.2]);
            }
            chunk_start = chunk_end;
        }
    }
}

/// out(t) += w_0·x_0(t), then w_1·x_1(t) and so on, each sample's additions in that
/// order, all N terms in one pass over `out`.
#[inline(always)]
fn add_terms<const N: usize>(out: &mut [f64], xs: [&[f64]; N], ws: [f64; N]) {
    let len = out.len();
    let xs = xs.map(|x| &x[..len]);
    for (t, y) in out.iter_mut().enumerate() {
        let mut acc = *y;
        for k in 0..N {
            acc += ws[k] * xs[k][t];
        }
        *y = acc;
    }
}

/// For each sub-block of `sub` samples (sub-block b holds samples b·sub ..), the sums over
/// its samples within the rows of A's columns times w, added into `out`'s column b from
/// its row `first_row` on (`A.columns()` rows). The signals may be a run of the record's:
/// their sample 0 is the record's sample `origin`. Sub-block by sub-block, each sum one
/// [`super::lags::dot`].
pub(crate) fn block_sums(
    a: &Design<'_>,
    w: &[f64],
    segments: &[SegmentRows],
    sub: usize,
    out: &mut DMatrix<f64>,
    at: (usize, usize),
) {
    pulp::Arch::new().dispatch(BlockSums {
        a,
        w,
        segments,
        sub,
        out,
        at,
    });
}

/// [`block_sums`] through `pulp`'s runtime dispatch: its dot products vectorised for the
/// widest instruction set, the same sums in the same order.
struct BlockSums<'d, 'a> {
    a: &'d Design<'a>,
    w: &'d [f64],
    segments: &'d [SegmentRows],
    sub: usize,
    out: &'d mut DMatrix<f64>,
    at: (usize, usize),
}

impl pulp::WithSimd for BlockSums<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self {
            a,
            w,
            segments,
            sub,
            out,
            at,
        } = self;
        block_sums_here(simd, a, w, segments, sub, out, at);
    }
}

/// The body of [`block_sums`], its dot products [`super::lags::simd_dot`] in `S`'s vectors.
#[inline(always)]
fn block_sums_here<S: pulp::Simd>(
    simd: S,
    a: &Design<'_>,
    w: &[f64],
    segments: &[SegmentRows],
    sub: usize,
    out: &mut DMatrix<f64>,
    (origin, first_row): (usize, usize),
) {
    let c = first_row + a.layout.constant();
    for (start, rows) in segments {
        let mut block_start = rows.start;
        while block_start < rows.end {
            let b = (block_start + origin) / sub;
            let block_end = ((b + 1) * sub - origin).min(rows.end);
            let rows_out = out.nrows();
            for s in 0..a.layout.sources {
                for (f, lags, col) in a.parts(s) {
                    let sums =
                        &mut out.as_mut_slice()[b * rows_out + first_row + col..][..lags.len()];
                    // Lag by lag, the samples at which it reads within the segment.
                    for (sum, lag) in sums.iter_mut().zip(lags.clone()) {
                        let first = (*start + lag).max(block_start);
                        if first < block_end {
                            let (x, y) = (&f[first - lag..block_end - lag], &w[first..block_end]);
                            *sum += super::lags::simd_dot(simd, x, y);
                        }
                    }
                }
            }
            let mut sum = out[(c, b)];
            let span = block_start..block_end;
            sum += match a.constant {
                None => super::lags::sum(&w[span.clone()]),
                Some(k) => super::lags::simd_dot(simd, &k[span.clone()], &w[span]),
            };
            out[(c, b)] = sum;
            block_start = block_end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(n: usize, seed: f64) -> Vec<f64> {
        (0..n)
            .map(|t| (t as f64 * seed).sin() + (t as f64 * seed * 0.31).cos())
            .collect()
    }

    /// The design formed explicitly (zero before each segment's start).
    fn explicit(d: &Design<'_>, segments: &[SegmentRows], n: usize) -> DMatrix<f64> {
        let mut x = DMatrix::zeros(n, d.layout.columns());
        for (start, rows) in segments {
            for s in 0..d.layout.sources {
                for (f, lags, col) in d.parts(s) {
                    for (i, lag) in lags.enumerate() {
                        for t in rows.clone() {
                            x[(t, col + i)] = if t >= start + lag { f[t - lag] } else { 0.0 };
                        }
                    }
                }
            }
            for t in rows.clone() {
                x[(t, d.layout.constant())] = d.constant.map_or(1.0, |k| k[t]);
            }
        }
        x
    }

    /// The Gram, cross products, products with coefficients and sub-block sums of two
    /// designs equal those of the designs formed explicitly.
    #[test]
    fn designs_equal_their_explicit_forms() {
        let n = 2400;
        let raw: Vec<Vec<f64>> = (0..6).map(|k| signal(n, 0.011 * (k + 1) as f64)).collect();
        let refs: Vec<&[f64]> = raw.iter().map(Vec::as_slice).collect();
        let konst = signal(n, 0.5);
        let segments: Vec<SegmentRows> = vec![(0, 3..900), (900, 900..1700), (1700, 1710..n)];
        let a = Design {
            layout: Layout {
                sources: 2,
                fir: 7,
                tail: 2,
                first_lag: 1,
            },
            signals: &refs,
            constant: None,
        };
        let b = Design {
            layout: Layout {
                sources: 3,
                fir: 4,
                tail: 1,
                first_lag: 0,
            },
            signals: &refs,
            constant: Some(&konst),
        };
        let (xa, xb) = (explicit(&a, &segments, n), explicit(&b, &segments, n));
        let g = gram(&a, &b, &segments);
        let want = xa.transpose() * &xb;
        assert!((&g - &want).amax() <= 1e-10 * want.amax(), "gram");
        let e = signal(n, 0.77);
        let c = cross(&b, &e, &segments);
        let want = xb.transpose() * DVector::from_column_slice(&e);
        assert!((&c - &want).amax() <= 1e-10 * want.amax(), "cross");
        let theta: Vec<f64> = (0..a.layout.columns()).map(|k| (k as f64).sin()).collect();
        let mut fitted = vec![0.0; n];
        apply_within(&a, &theta, &segments, &mut fitted);
        let want = &xa * DVector::from_column_slice(&theta);
        for (_, rows) in &segments {
            for t in rows.clone() {
                assert!((fitted[t] - want[t]).abs() <= 1e-12 * want.amax());
            }
        }
        let sub = 7;
        let mut sums = DMatrix::zeros(a.layout.columns(), n.div_ceil(sub));
        block_sums(&a, &e, &segments, sub, &mut sums, (0, 0));
        for block in 0..n.div_ceil(sub) {
            for col in 0..a.layout.columns() {
                let want: f64 = (block * sub..((block + 1) * sub).min(n))
                    .map(|t| xa[(t, col)] * e[t])
                    .sum();
                assert!((sums[(col, block)] - want).abs() <= 1e-12 * (1.0 + want.abs()));
            }
        }
    }

    /// A segment shorter than the design's longest lag (whose rows some lags never
    /// reach) and one just longer: A·θ is still the explicit design's product.
    #[test]
    fn apply_within_segments_shorter_than_the_lags() {
        let n = 30;
        let sources: Vec<Vec<f64>> = (0..3).map(|k| signal(n, 0.3 + k as f64)).collect();
        let refs: Vec<&[f64]> = sources.iter().map(Vec::as_slice).collect();
        let a = Design {
            layout: Layout {
                sources: 1,
                fir: 9,
                tail: 2,
                first_lag: 1,
            },
            signals: &refs,
            constant: None,
        };
        let segments: Vec<SegmentRows> = vec![(0, 0..5), (5, 6..17), (17, 17..n)];
        let theta: Vec<f64> = (0..a.layout.columns()).map(|k| (k as f64).cos()).collect();
        let mut fitted = vec![0.0; n];
        apply_within(&a, &theta, &segments, &mut fitted);
        let want = explicit(&a, &segments, n) * DVector::from_column_slice(&theta);
        for (_, rows) in &segments {
            for t in rows.clone() {
                assert!(
                    (fitted[t] - want[t]).abs() <= 1e-12 * want.amax(),
                    "sample {t}"
                );
            }
        }
    }

    /// A run of the record's samples from `origin` (a segment of its own) adds its sums
    /// into the record's sub-blocks, from the row asked.
    #[test]
    fn block_sums_of_a_run_land_in_the_records_sub_blocks() {
        let n = 500;
        let raw: Vec<Vec<f64>> = (0..3).map(|k| signal(n, 0.02 * (k + 1) as f64)).collect();
        let origin = 123;
        let run: Vec<&[f64]> = raw.iter().map(|s| &s[origin..]).collect();
        let a = Design::with_ones(
            Layout {
                sources: 1,
                fir: 3,
                tail: 2,
                first_lag: 1,
            },
            &run,
        );
        let e = signal(n, 0.9);
        let segments: Vec<SegmentRows> = vec![(0, 5..n - origin)];
        let (sub, first_row) = (10, 2);
        let columns = a.layout.columns();
        let mut sums = DMatrix::zeros(first_row + columns, n.div_ceil(sub));
        block_sums(
            &a,
            &e[origin..],
            &segments,
            sub,
            &mut sums,
            (origin, first_row),
        );
        let x = explicit(&a, &segments, n - origin);
        for block in 0..n.div_ceil(sub) {
            for col in 0..columns {
                let want: f64 = (block * sub..((block + 1) * sub).min(n))
                    .filter(|&t| t >= origin)
                    .map(|t| x[(t - origin, col)] * e[t])
                    .sum();
                let got = sums[(first_row + col, block)];
                assert!(
                    (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "{block} {col}"
                );
            }
            assert!(
                sums.column(block)
                    .rows(0, first_row)
                    .iter()
                    .all(|&v| v == 0.0)
            );
        }
    }
}
