//! The estimator's designs without forming them: a design is a list of sources, each
//! with a run of FIR lags and the lag of its Laguerre tail forms, and a constant column.
//! Its cross products come from [`super::lags`], its products with coefficients from FIR
//! filtering, both per segment from rest.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use super::lags::{lagged_cross, lagged_gram, lagged_sum};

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

/// Aᵀ·B over the rows of every segment (`A.columns() × B.columns()`).
pub(crate) fn gram(a: &Design<'_>, b: &Design<'_>, segments: &[SegmentRows]) -> DMatrix<f64> {
    let (ca, cb) = (a.layout.constant(), b.layout.constant());
    let mut out = DMatrix::zeros(a.layout.columns(), b.layout.columns());
    for (start, rows) in segments {
        let start = *start;
        for sa in 0..a.layout.sources {
            for (fa, lags_a, col_a) in a.parts(sa) {
                for sb in 0..b.layout.sources {
                    for (fb, lags_b, col_b) in b.parts(sb) {
                        lagged_gram(
                            (fa, lags_a.clone()),
                            (fb, lags_b),
                            start,
                            rows,
                            |i, j, v| out[(col_a + i, col_b + j)] += v,
                        );
                    }
                }
                // Against B's constant column.
                match b.constant {
                    None => lagged_sum((fa, lags_a.clone()), start, rows, |i, v| {
                        out[(col_a + i, cb)] += v
                    }),
                    Some(c) => lagged_cross((fa, lags_a.clone()), c, start, rows, |i, v| {
                        out[(col_a + i, cb)] += v
                    }),
                }
            }
        }
        for sb in 0..b.layout.sources {
            for (fb, lags_b, col_b) in b.parts(sb) {
                match a.constant {
                    None => lagged_sum((fb, lags_b), start, rows, |j, v| out[(ca, col_b + j)] += v),
                    Some(c) => lagged_cross((fb, lags_b), c, start, rows, |j, v| {
                        out[(ca, col_b + j)] += v
                    }),
                }
            }
        }
        out[(ca, cb)] += match (a.constant, b.constant) {
            (None, None) => rows.len() as f64,
            (Some(c), None) | (None, Some(c)) => c[rows.clone()].iter().sum(),
            (Some(x), Some(y)) => super::lags::dot(&x[rows.clone()], &y[rows.clone()]),
        };
    }
    out
}

/// Aᵀ·e over the rows of every segment.
pub(crate) fn cross(a: &Design<'_>, e: &[f64], segments: &[SegmentRows]) -> DVector<f64> {
    let mut out = DVector::zeros(a.layout.columns());
    let c = a.layout.constant();
    for (start, rows) in segments {
        for s in 0..a.layout.sources {
            for (f, lags, col) in a.parts(s) {
                lagged_cross((f, lags), e, *start, rows, |i, v| out[col + i] += v);
            }
        }
        out[c] += match a.constant {
            None => e[rows.clone()].iter().sum(),
            Some(k) => super::lags::dot(&k[rows.clone()], &e[rows.clone()]),
        };
    }
    out
}

/// A·θ at every sample of every segment (not only its rows) into `out`.
pub(crate) fn apply(a: &Design<'_>, theta: &[f64], segments: &[SegmentRows], out: &mut [f64]) {
    let c = a.layout.constant();
    for (start, rows) in segments {
        let span = *start..rows.end;
        match a.constant {
            None => out[span.clone()].fill(theta[c]),
            Some(k) => {
                for t in span.clone() {
                    out[t] = theta[c] * k[t];
                }
            }
        }
        for s in 0..a.layout.sources {
            for (f, lags, col) in a.parts(s) {
                for (i, lag) in lags.enumerate() {
                    let w = theta[col + i];
                    if w == 0.0 {
                        continue;
                    }
                    let first = (*start + lag).min(span.end);
                    for (y, x) in out[first..span.end]
                        .iter_mut()
                        .zip(&f[first - lag..span.end - lag])
                    {
                        *y += w * x;
                    }
                }
            }
        }
    }
}

/// For each sub-block of `sub` samples (sub-block b holds samples b·sub ..), the sums over
/// its samples within the rows of A's columns times w: column-major, `A.columns()` per
/// sub-block, added into `out`.
pub(crate) fn block_sums(
    a: &Design<'_>,
    w: &[f64],
    segments: &[SegmentRows],
    sub: usize,
    out: &mut DMatrix<f64>,
) {
    let c = a.layout.constant();
    for (start, rows) in segments {
        for s in 0..a.layout.sources {
            for (f, lags, col) in a.parts(s) {
                for (i, lag) in lags.enumerate() {
                    let first = (*start + lag).max(rows.start);
                    for t in first..rows.end {
                        out[(col + i, t / sub)] += f[t - lag] * w[t];
                    }
                }
            }
        }
        for t in rows.clone() {
            let k = a.constant.map_or(1.0, |k| k[t]);
            out[(c, t / sub)] += k * w[t];
        }
    }
}

/// `signal` filtered by the polynomial `poly` (poly[0] = 1, in powers of q⁻¹), each segment
/// from rest.
pub(crate) fn prefilter(signal: &[f64], poly: &[f64], segments: &[SegmentRows]) -> Vec<f64> {
    let mut out = vec![0.0; signal.len()];
    for (start, rows) in segments {
        let span = *start..rows.end;
        for t in span {
            let reach = (t - start).min(poly.len() - 1);
            let mut v = signal[t];
            for (k, a) in poly.iter().enumerate().take(reach + 1).skip(1) {
                v += a * signal[t - k];
            }
            out[t] = v;
        }
    }
    out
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
        apply(&a, &theta, &segments, &mut fitted);
        let want = &xa * DVector::from_column_slice(&theta);
        for (_, rows) in &segments {
            for t in rows.clone() {
                assert!((fitted[t] - want[t]).abs() <= 1e-12 * want.amax());
            }
        }
        let sub = 7;
        let mut sums = DMatrix::zeros(a.layout.columns(), n.div_ceil(sub));
        block_sums(&a, &e, &segments, sub, &mut sums);
        for block in 0..n.div_ceil(sub) {
            for col in 0..a.layout.columns() {
                let want: f64 = (block * sub..((block + 1) * sub).min(n))
                    .map(|t| xa[(t, col)] * e[t])
                    .sum();
                assert!((sums[(col, block)] - want).abs() <= 1e-12 * (1.0 + want.abs()));
            }
        }
    }

    #[test]
    fn prefilter_runs_each_segment_from_rest() {
        let x = vec![1.0, 2.0, 3.0, 4.0, 5.0];
        let y = prefilter(&x, &[1.0, -0.5], &[(0, 0..2), (2, 2..5)]);
        assert_eq!(y, vec![1.0, 1.5, 3.0, 2.5, 3.0]);
    }
}
