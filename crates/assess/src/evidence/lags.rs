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

/// Σ a·b in sixteen interleaved sums (vectorised by the compiler), in a fixed order.
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut sums = [0.0; 16];
    let main = a.len() / 16 * 16;
    for (x, y) in a[..main].chunks_exact(16).zip(b[..main].chunks_exact(16)) {
        for k in 0..16 {
            sums[k] += x[k] * y[k];
        }
    }
    let mut half = [0.0; 8];
    for k in 0..8 {
        half[k] = sums[k] + sums[k + 8];
    }
    let mut total =
        ((half[0] + half[1]) + (half[2] + half[3])) + ((half[4] + half[5]) + (half[6] + half[7]));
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

/// The chunk loop of [`shifted_dots`], compiled through `pulp`'s runtime dispatch for the
/// widest instruction set the processor has, in its vectors ([`simd_dot`]): the same
/// additions in the same order whatever it is (sixteen lanes of [`dot`], multiplies and
/// adds never fused).
struct Dots<'a, 'b> {
    jobs: &'b [Shifted<'a>],
    /// Per job: where its reads of f and g begin, and its row count.
    spans: &'b [(usize, usize, usize)],
    totals: &'b mut [f64],
}

impl pulp::WithSimd for Dots<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let longest = self.spans.iter().map(|s| s.2).max().unwrap_or(0);
        let mut done = 0;
        while done < longest {
            for ((&(fs, gs, count), total), &(f, _, g, _)) in
                self.spans.iter().zip(self.totals.iter_mut()).zip(self.jobs)
            {
                if done < count {
                    let len = CHUNK.min(count - done);
                    *total += simd_dot(
                        simd,
                        &f[fs + done..fs + done + len],
                        &g[gs + done..gs + done + len],
                    );
                }
            }
            done += CHUNK;
        }
    }
}

/// [`dot`] in `S`'s vectors: its sixteen sums as 16 / lanes vector accumulators (lane i of
/// accumulator j is sum j·lanes + i), so that the additions and their order are
/// [`dot`]'s, bit for bit, whatever the instruction set.
#[inline(always)]
pub(crate) fn simd_dot<S: pulp::Simd>(simd: S, a: &[f64], b: &[f64]) -> f64 {
    const SUMS: usize = 16;
    let lanes = std::mem::size_of::<S::f64s>() / std::mem::size_of::<f64>();
    if lanes == 0 || lanes > SUMS || SUMS % lanes != 0 {
        return dot(a, b);
    }
    debug_assert_eq!(a.len(), b.len());
    let main = a.len() / SUMS * SUMS;
    let (xs, _) = S::as_simd_f64s(&a[..main]);
    let (ys, _) = S::as_simd_f64s(&b[..main]);
    let per = SUMS / lanes;
    let zero = simd.splat_f64s(0.0);
    let mut acc = [zero; SUMS];
    for (x, y) in xs.chunks_exact(per).zip(ys.chunks_exact(per)) {
        for j in 0..per {
            acc[j] = simd.add_f64s(acc[j], simd.mul_f64s(x[j], y[j]));
        }
    }
    let flat: &[f64] = pulp::bytemuck::cast_slice(&acc[..per]);
    let mut half = [0.0; 8];
    for k in 0..8 {
        half[k] = flat[k] + flat[k + 8];
    }
    let mut total =
        ((half[0] + half[1]) + (half[2] + half[3])) + ((half[4] + half[5]) + (half[6] + half[7]));
    for (x, y) in a[main..].iter().zip(&b[main..]) {
        total += x * y;
    }
    total
}

/// One sum of products of shifted signals, Σ_(t ∈ rows) f(t − shift_f)·g(t − shift_g):
/// (f, shift_f, g, shift_g).
pub(crate) type Shifted<'a> = (&'a [f64], isize, &'a [f64], isize);

/// Each sum of `jobs`, both signals read as zero before `start`; the shifts may be negative
/// only where the rows stay within the signals. Each sum is the dot products of its rows'
/// chunks of [`CHUNK`] added in order, and the chunks of every sum are formed together, so
/// that each signal is read from memory once for all the sums rather than once per sum.
pub(crate) fn shifted_dots(jobs: &[Shifted<'_>], start: usize, rows: &Range<usize>) -> Vec<f64> {
    // Per sum: where its reads of f and g begin, and its row count.
    let spans: Vec<(usize, usize, usize)> = jobs
        .iter()
        .map(|&(_, shift_f, _, shift_g)| {
            // The rows at which both reads lie at or after `start`.
            let first = (start as isize + shift_f.max(shift_g)).max(rows.start as isize);
            if first >= rows.end as isize {
                return (0, 0, 0);
            }
            let count = rows.end - first as usize;
            (
                (first - shift_f) as usize,
                (first - shift_g) as usize,
                count,
            )
        })
        .collect();
    let mut totals = vec![0.0; jobs.len()];
    pulp::Arch::new().dispatch(Dots {
        jobs,
        spans: &spans,
        totals: &mut totals,
    });
    totals
}

/// The sums Σ_(t ∈ rows) f(t − a)·g(t − b) for a in `lags_f` and b in `lags_g`, f and g
/// read as zero before the segment's start (every lag at least zero), by diagonals:
/// [`LaggedGram::jobs`] gives the one sum per diagonal d = b − a that
/// [`shifted_dots`] forms, [`LaggedGram::finish`] the rest.
pub(crate) struct LaggedGram<'a> {
    f: &'a [f64],
    g: &'a [f64],
    lags_f: Range<usize>,
    lags_g: Range<usize>,
    /// (d, a_min, a_max) of each diagonal with a pair of lags.
    diagonals: Vec<(isize, isize, isize)>,
}

impl<'a> LaggedGram<'a> {
    pub(crate) fn new(
        (f, lags_f): (&'a [f64], Range<usize>),
        (g, lags_g): (&'a [f64], Range<usize>),
    ) -> Self {
        let diagonals = if lags_f.is_empty() || lags_g.is_empty() {
            Vec::new()
        } else {
            let d_min = lags_g.start as isize - (lags_f.end as isize - 1);
            let d_max = (lags_g.end as isize - 1) - lags_f.start as isize;
            (d_min..=d_max)
                .filter_map(|d| {
                    let a_min = (lags_f.start as isize).max(lags_g.start as isize - d);
                    let a_max = (lags_f.end as isize - 1).min(lags_g.end as isize - 1 - d);
                    (a_min <= a_max).then_some((d, a_min, a_max))
                })
                .collect()
        };
        Self {
            f,
            g,
            lags_f,
            lags_g,
            diagonals,
        }
    }

    /// Each diagonal's pair of smallest lags (a_min, a_min + d), one sum per diagonal.
    pub(crate) fn jobs(&self, jobs: &mut Vec<Shifted<'a>>) {
        jobs.extend(
            self.diagonals
                .iter()
                .map(|&(d, a_min, _)| (self.f, a_min, self.g, a_min + d)),
        );
    }

    /// Adds each sum to `out(a − lags_f.start, b − lags_g.start)`, from the diagonals' sums
    /// `firsts` (as [`LaggedGram::jobs`] ordered them) over `rows` of the segment that
    /// begins at `start` (`rows.start ≥ start`): each next pair (a + 1, b + 1) of a
    /// diagonal by the term that leaves at the rows' end and the one that enters before
    /// their start.
    pub(crate) fn finish(
        &self,
        firsts: &[f64],
        start: usize,
        rows: &Range<usize>,
        mut out: impl FnMut(usize, usize, f64),
    ) {
        if rows.is_empty() {
            return;
        }
        let (f, g) = (self.f, self.g);
        let (t0, t1) = (rows.start as isize, rows.end as isize);
        for (&(d, a_min, a_max), &first) in self.diagonals.iter().zip(firsts) {
            let mut sum = first;
            let product = |t: isize| at(f, start, t - a_min) * at(g, start, t - a_min - d);
            for a in a_min..=a_max {
                let k = a - a_min;
                if k > 0 {
                    // Rows t ∈ [t0, t1) at lags (a, a + d) are rows t − k at (a_min, a_min + d).
                    sum += product(t0 - k) - product(t1 - k);
                }
                out(
                    (a - self.lags_f.start as isize) as usize,
                    (a + d - self.lags_g.start as isize) as usize,
                    sum,
                );
            }
        }
    }
}

/// Adds Σ_(t ∈ rows) f(t − a)·g(t − b) for a in `lags_f` and b in `lags_g` to
/// `out(a − lags_f.start, b − lags_g.start)`; f and g read as zero before `start`
/// (`rows.start ≥ start`, every lag at least zero).
pub(crate) fn lagged_gram(
    f: (&[f64], Range<usize>),
    g: (&[f64], Range<usize>),
    start: usize,
    rows: &Range<usize>,
    out: impl FnMut(usize, usize, f64),
) {
    let gram = LaggedGram::new(f, g);
    let mut jobs = Vec::new();
    gram.jobs(&mut jobs);
    gram.finish(&shifted_dots(&jobs, start, rows), start, rows, out);
}

/// The sums Σ_(t ∈ rows) f(t − a)·e(t) for a in `lags`, as jobs of [`shifted_dots`].
pub(crate) fn cross_jobs<'a>(
    (f, lags): (&'a [f64], Range<usize>),
    e: &'a [f64],
    jobs: &mut Vec<Shifted<'a>>,
) {
    jobs.extend(lags.map(|a| (f, a as isize, e, 0)));
}

/// Adds Σ_(t ∈ rows) f(t − a)·e(t) for a in `lags` to `out(a − lags.start)`; f reads as
/// zero before `start`, e is read over the rows only.
pub(crate) fn lagged_cross(
    f: (&[f64], Range<usize>),
    e: &[f64],
    start: usize,
    rows: &Range<usize>,
    mut out: impl FnMut(usize, f64),
) {
    let mut jobs = Vec::new();
    cross_jobs(f, e, &mut jobs);
    for (i, total) in shifted_dots(&jobs, start, rows).into_iter().enumerate() {
        out(i, total);
    }
}

/// Σ x in eight interleaved sums (vectorised by the compiler), in a fixed order.
#[inline(always)]
pub(crate) fn sum(x: &[f64]) -> f64 {
    let mut sums = [0.0; 8];
    let main = x.len() / 8 * 8;
    for c in x[..main].chunks_exact(8) {
        for k in 0..8 {
            sums[k] += c[k];
        }
    }
    let mut total =
        ((sums[0] + sums[1]) + (sums[2] + sums[3])) + ((sums[4] + sums[5]) + (sums[6] + sums[7]));
    for v in &x[main..] {
        total += v;
    }
    total
}

/// Σ_(t ∈ rows) f(t − a) for a in `lags` (f zero before `start`), to `out(a − lags.start)`:
/// lag a sums f over [max(rows.start − a, start), rows.end − a), so the samples every lag
/// shares are summed once ([`sum`]) and each lag adds its own ends to that.
pub(crate) fn lagged_sum(
    (f, lags): (&[f64], Range<usize>),
    start: usize,
    rows: &Range<usize>,
    mut out: impl FnMut(usize, f64),
) {
    if rows.is_empty() || lags.is_empty() {
        return;
    }
    let span = |a: usize| {
        let hi = rows.end.saturating_sub(a).max(start);
        (rows.start.saturating_sub(a).max(start).min(hi), hi)
    };
    let (lo, hi) = lags
        .clone()
        .map(span)
        .fold((0, usize::MAX), |(lo, hi), (l, h)| (lo.max(l), hi.min(h)));
    if lo >= hi {
        for (i, a) in lags.enumerate() {
            let (l, h) = span(a);
            out(i, sum(&f[l..h]));
        }
        return;
    }
    let common = sum(&f[lo..hi]);
    for (i, a) in lags.enumerate() {
        let (l, h) = span(a);
        out(i, sum(&f[l..lo]) + common + sum(&f[hi..h]));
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

    /// The vector kernel adds what [`dot`] adds in its order, bit for bit, on lengths
    /// below, at and between multiples of its sixteen sums.
    #[test]
    fn the_vector_dot_is_the_scalar_dot_bit_for_bit() {
        struct Both<'a>(&'a [f64], &'a [f64]);
        impl pulp::WithSimd for Both<'_> {
            type Output = f64;
            fn with_simd<S: pulp::Simd>(self, simd: S) -> f64 {
                simd_dot(simd, self.0, self.1)
            }
        }
        let (f, g) = (signal(300, 0.37), signal(300, 0.011));
        for len in [0, 1, 15, 16, 17, 31, 32, 100, 255, 300] {
            let got = pulp::Arch::new().dispatch(Both(&f[..len], &g[..len]));
            let want = dot(&f[..len], &g[..len]);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "length {len}: {got} against {want}"
            );
            let scalar = simd_dot(pulp::Scalar::new(), &f[..len], &g[..len]);
            assert_eq!(scalar.to_bits(), want.to_bits(), "scalar, length {len}");
        }
    }

    #[test]
    fn lagged_cross_and_sum_equal_direct_sums() {
        let n = 3000;
        let (f, e) = (signal(n, 0.02), signal(n, 0.3));
        let ones = vec![1.0; n];
        let (start, rows) = (50, 60..2900);
        let mut cross = [0.0; 12];
        lagged_cross((&f, 1..13), &e, start, &rows, |i, v| cross[i] += v);
        let mut sums = [0.0; 12];
        lagged_sum((&f, 1..13), start, &rows, |i, v| sums[i] += v);
        for (i, a) in (1..13).enumerate() {
            let want = direct(&f, a, &e, 0, start, &rows);
            assert!((cross[i] - want).abs() <= 1e-12 * rows.len() as f64);
            let want = direct(&f, a, &ones, 0, start, &rows);
            assert!((sums[i] - want).abs() <= 1e-12 * rows.len() as f64);
        }
    }
}
