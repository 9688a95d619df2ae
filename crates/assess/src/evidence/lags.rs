//! Sums of products of lagged signals over a segment's rows: the cross products of the
//! estimator's designs in O(n·L) instead of the O(n·L²) of forming the design and
//! multiplying it by itself.
//!
//! Every signal is indexed by the record's sample and read as zero before its segment's
//! start (each segment is filtered from rest, so a lag never reaches into the segment
//! before). The Gram of two FIR designs is Toeplitz up to the rows' edges: for lags a of f
//! and b of g, Σ_(t ∈ rows) f(t − a)·g(t − b) depends on d = b − a except for the terms
//! that enter and leave at the rows' two ends, so one dot product per d and a correction
//! per lag pair give all of it.

use std::ops::Range;

/// The rows of a dot product processed at a time, so that every signal's slice stays in
/// cache while all the lags of a pair are formed.
const CHUNK: usize = 2048;

/// Σ a·b in eight interleaved sums (vectorised by the compiler), in a fixed order.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut sums = [0.0; 8];
    let main = a.len() / 8 * 8;
    for (x, y) in a[..main].chunks_exact(8).zip(b[..main].chunks_exact(8)) {
        for k in 0..8 {
            sums[k] += x[k] * y[k];
        }
    }
    let mut total =
        ((sums[0] + sums[1]) + (sums[2] + sums[3])) + ((sums[4] + sums[5]) + (sums[6] + sums[7]));
    for (x, y) in a[main..].iter().zip(&b[main..]) {
        total += x * y;
    }
    total
}

/// f(t) read as zero before `start`.
#[inline]
fn at(f: &[f64], start: usize, t: isize) -> f64 {
    if t < start as isize {
        0.0
    } else {
        f[t as usize]
    }
}

/// Σ_(t ∈ rows) f(t − shift_f)·g(t − shift_g), both read as zero before `start`; the
/// shifts may be negative only where the rows stay within the signals.
fn shifted_dot(
    (f, shift_f): (&[f64], isize),
    (g, shift_g): (&[f64], isize),
    start: usize,
    rows: &Range<usize>,
) -> f64 {
    // The rows at which both reads lie at or after `start`.
    let first = (start as isize + shift_f.max(shift_g)).max(rows.start as isize);
    if first >= rows.end as isize {
        return 0.0;
    }
    let first = first as usize;
    let count = rows.end - first;
    let fs = (first as isize - shift_f) as usize;
    let gs = (first as isize - shift_g) as usize;
    let mut total = 0.0;
    let mut done = 0;
    while done < count {
        let len = CHUNK.min(count - done);
        total += dot(
            &f[fs + done..fs + done + len],
            &g[gs + done..gs + done + len],
        );
        done += len;
    }
    total
}

/// Adds Σ_(t ∈ rows) f(t − a)·g(t − b) for a in `lags_f` and b in `lags_g` to
/// `out(a − lags_f.start, b − lags_g.start)`; f and g read as zero before `start`
/// (`rows.start ≥ start`, every lag at least zero).
pub(crate) fn lagged_gram(
    (f, lags_f): (&[f64], Range<usize>),
    (g, lags_g): (&[f64], Range<usize>),
    start: usize,
    rows: &Range<usize>,
    mut out: impl FnMut(usize, usize, f64),
) {
    if lags_f.is_empty() || lags_g.is_empty() || rows.is_empty() {
        return;
    }
    let (t0, t1) = (rows.start as isize, rows.end as isize);
    // Each diagonal d = b − a: its pair of smallest lags (a_min, a_min + d) as a dot product
    // over the rows, then each next pair (a + 1, b + 1) by the term that leaves at the rows'
    // end and the one that enters before their start.
    let d_min = lags_g.start as isize - (lags_f.end as isize - 1);
    let d_max = (lags_g.end as isize - 1) - lags_f.start as isize;
    for d in d_min..=d_max {
        let a_min = (lags_f.start as isize).max(lags_g.start as isize - d);
        let a_max = (lags_f.end as isize - 1).min(lags_g.end as isize - 1 - d);
        if a_min > a_max {
            continue;
        }
        let mut sum = shifted_dot((f, a_min), (g, a_min + d), start, rows);
        let product = |t: isize| at(f, start, t - a_min) * at(g, start, t - a_min - d);
        for a in a_min..=a_max {
            let k = a - a_min;
            if k > 0 {
                // Rows t ∈ [t0, t1) at lags (a, a + d) are rows t − k at (a_min, a_min + d).
                sum += product(t0 - k) - product(t1 - k);
            }
            out(
                (a - lags_f.start as isize) as usize,
                (a + d - lags_g.start as isize) as usize,
                sum,
            );
        }
    }
}

/// Adds Σ_(t ∈ rows) f(t − a)·e(t) for a in `lags` to `out(a − lags.start)`; f reads as
/// zero before `start`, e is read over the rows only.
pub(crate) fn lagged_cross(
    (f, lags): (&[f64], Range<usize>),
    e: &[f64],
    start: usize,
    rows: &Range<usize>,
    mut out: impl FnMut(usize, f64),
) {
    for a in lags.clone() {
        out(
            a - lags.start,
            shifted_dot((f, a as isize), (e, 0), start, rows),
        );
    }
}

/// Σ_(t ∈ rows) f(t − a) for a in `lags` (f zero before `start`), to `out(a − lags.start)`.
pub(crate) fn lagged_sum(
    (f, lags): (&[f64], Range<usize>),
    start: usize,
    rows: &Range<usize>,
    mut out: impl FnMut(usize, f64),
) {
    if rows.is_empty() {
        return;
    }
    for a in lags.clone() {
        let first = (start + a).max(rows.start);
        let sum = if first < rows.end {
            f[first - a..rows.end - a].iter().sum()
        } else {
            0.0
        };
        out(a - lags.start, sum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct sums, for comparison.
    fn direct(f: &[f64], a: usize, g: &[f64], b: usize, start: usize, rows: &Range<usize>) -> f64 {
        rows.clone()
            .map(|t| {
                let x = if t >= start + a { f[t - a] } else { 0.0 };
                let y = if t >= start + b { g[t - b] } else { 0.0 };
                x * y
            })
            .sum()
    }

    fn signal(n: usize, seed: f64) -> Vec<f64> {
        (0..n)
            .map(|t| (t as f64 * seed).sin() + 0.3 * (t as f64 * seed * 2.7).cos())
            .collect()
    }

    /// Every lag pair of the Toeplitz route equals the direct sum, for rows that start at
    /// the segment's start, inside it, and lag ranges of different lengths and offsets.
    #[test]
    fn lagged_gram_equals_direct_sums() {
        let n = 5000;
        let (f, g) = (signal(n, 0.013), signal(n, 0.071));
        for (start, rows) in [(0, 0..n), (100, 130..4000), (100, 100..n), (10, 4990..n)] {
            for (lags_f, lags_g) in [(1..21, 1..21), (0..10, 3..4), (21..22, 1..21), (2..5, 0..9)] {
                let mut out = vec![vec![0.0; lags_g.len()]; lags_f.len()];
                lagged_gram(
                    (&f, lags_f.clone()),
                    (&g, lags_g.clone()),
                    start,
                    &rows,
                    |i, j, v| out[i][j] += v,
                );
                for (i, a) in lags_f.clone().enumerate() {
                    for (j, b) in lags_g.clone().enumerate() {
                        let want = direct(&f, a, &g, b, start, &rows);
                        let scale = rows.len() as f64;
                        assert!(
                            (out[i][j] - want).abs() <= 1e-12 * scale,
                            "{start} {rows:?} lags {a}, {b}: {} against {want}",
                            out[i][j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn lagged_cross_and_sum_equal_direct_sums() {
        let n = 3000;
        let (f, e) = (signal(n, 0.02), signal(n, 0.3));
        let ones = vec![1.0; n];
        let (start, rows) = (50, 60..2900);
        let mut cross = vec![0.0; 12];
        lagged_cross((&f, 1..13), &e, start, &rows, |i, v| cross[i] += v);
        let mut sums = vec![0.0; 12];
        lagged_sum((&f, 1..13), start, &rows, |i, v| sums[i] += v);
        for (i, a) in (1..13).enumerate() {
            let want = direct(&f, a, &e, 0, start, &rows);
            assert!((cross[i] - want).abs() <= 1e-12 * rows.len() as f64);
            let want = direct(&f, a, &ones, 0, start, &rows);
            assert!((sums[i] - want).abs() <= 1e-12 * rows.len() as f64);
        }
    }
}
