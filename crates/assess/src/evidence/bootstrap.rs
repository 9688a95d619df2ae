//! The moving-block bootstrap of the estimator's scores, its block length from the data
//! (Politis and White 2004, with Patton, Politis and White's 2009 correction), and its
//! blocks drawn on a grid of sub-blocks whose prefix sums give every block's sum by one
//! subtraction; a replicate is the blocks' sums weighted by how often it drew each.

use nalgebra::{DMatrix, DVector};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The most sub-blocks of the grid: a replicate draws about this many divided by the
/// sub-blocks per block.
pub(crate) const MAX_SUB_BLOCKS: usize = 1 << 12;

/// The replicates whose draw counts are formed, and multiplied by the blocks' sums, at a
/// time.
const GROUP: usize = 50;

/// The most lags whose autocorrelation the block rule examines.
const MAX_RULE_LAGS: usize = 2000;

/// The autocovariances the block rule forms at a time, in one pass over the series.
const RULE_LAG_BATCH: usize = 32;

/// The lags whose autocovariances the block rule forms by direct sums; beyond them it
/// forms every lag up to [`FFT_RULE_LAGS`], then up to its last, by FFT.
const DIRECT_RULE_LAGS: usize = 2 * RULE_LAG_BATCH;

/// The lags of the block rule's first FFT stage.
const FFT_RULE_LAGS: usize = 512;

/// The sums Σ_t x(t)·x(t + k) for k = 0..=last (the series zero beyond its end), by FFT
/// over blocks of B ≥ last samples: block j's transform A_j of length 2B (the block, then
/// zeros) against that of the block with its successor, A_j + (−1)^f·A_(j+1), summed over
/// the blocks in the frequency domain, then one inverse transform. O(n·log B) with O(B)
/// memory; its sums differ from the direct ones by rounding (about 1e-15·log₂(2B) of
/// Σx²).
pub(crate) fn lagged_sums_fft(x: &[f64], last: usize) -> Vec<f64> {
    use rustfft::FftPlanner;
    use rustfft::num_complex::Complex;
    let b = (last + 1).next_power_of_two().max(16);
    let size = 2 * b;
    let mut planner = FftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(size);
    let inverse = planner.plan_fft_inverse(size);
    let mut scratch = vec![Complex::default(); forward.get_inplace_scratch_len()];
    let zero = Complex::default();
    let mut transform = |j: usize, out: &mut Vec<Complex<f64>>| {
        out.clear();
        let block = x.get(j * b..((j + 1) * b).min(x.len())).unwrap_or(&[]);
        out.extend(block.iter().map(|&v| Complex::new(v, 0.0)));
        out.resize(size, zero);
        forward.process_with_scratch(out, &mut scratch);
    };
    let blocks = x.len().div_ceil(b);
    let (mut current, mut next) = (Vec::with_capacity(size), Vec::with_capacity(size));
    let mut sum = vec![zero; size];
    transform(0, &mut current);
    for j in 0..blocks {
        transform(j + 1, &mut next);
        for (f, ((s, a), a_next)) in sum.iter_mut().zip(&current).zip(&next).enumerate() {
            let with_next = if f % 2 == 0 { a + a_next } else { a - a_next };
            *s += a.conj() * with_next;
        }
        std::mem::swap(&mut current, &mut next);
    }
    let mut scratch = vec![zero; inverse.get_inplace_scratch_len()];
    inverse.process_with_scratch(&mut sum, &mut scratch);
    sum[..=last.min(size - 1)]
        .iter()
        .map(|c| c.re / size as f64)
        .collect()
}

/// The block length that minimises the mean squared error of the circular (or moving)
/// block bootstrap's variance of the mean of `s`: (2·G²/D)^(1/3)·n^(1/3) with
/// G = Σ λ(k/M)·|k|·R(k), D = (4/3)·(Σ λ(k/M)·R(k))², λ the flat-top window and M twice
/// the first lag after which K_n = max(5, √log10 n) autocorrelations lie within
/// 2·√(log10 n / n). At least 1.
pub(crate) fn politis_white(s: &[f64]) -> f64 {
    let n = s.len();
    if n < 16 {
        return 1.0;
    }
    let nf = n as f64;
    let mean = s.iter().sum::<f64>() / nf;
    let centred: Vec<f64> = s.iter().map(|x| x - mean).collect();
    // The autocovariances of lags `r.len()..=last` appended to `r`: up to
    // DIRECT_RULE_LAGS every lag's sum formed in one pass over the series, beyond them
    // every lag up to FFT_RULE_LAGS (or to the last lag the rule may ask, once past them)
    // by FFT, so that a series of long memory costs O(n·log) rather than O(n) per lag.
    let extend = |r: &mut Vec<f64>, last: usize| {
        if last <= DIRECT_RULE_LAGS {
            let jobs: Vec<super::lags::Shifted<'_>> = (r.len()..=last)
                .map(|k| (&centred[..], 0, &centred[..], k as isize))
                .collect();
            r.extend(
                super::lags::shifted_dots(&jobs, 0, &(0..n))
                    .into_iter()
                    .map(|v| v / nf),
            );
        } else {
            let reach = if last <= FFT_RULE_LAGS {
                FFT_RULE_LAGS
            } else {
                MAX_RULE_LAGS
            };
            let sums = lagged_sums_fft(&centred, reach.min(n / 4).max(last));
            r.extend(sums[r.len()..].iter().map(|v| v / nf));
        }
    };
    let mut r = Vec::new();
    extend(&mut r, 0);
    let r0 = r[0];
    if r0.is_nan() || r0 <= 0.0 {
        return 1.0;
    }
    let kn = 5usize.max(nf.log10().sqrt().ceil() as usize);
    let bound = 2.0 * (nf.log10() / nf).sqrt();
    let max_lag = MAX_RULE_LAGS.min(n / 4);
    // The first m with K_n insignificant autocorrelations after it.
    let mut run = 0;
    let mut m_hat = None;
    for k in 1..=max_lag {
        if r.len() <= k {
            extend(&mut r, (k + RULE_LAG_BATCH - 1).min(max_lag));
        }
        if (r[k] / r0).abs() < bound {
            run += 1;
            if run == kn {
                m_hat = Some(k - kn);
                break;
            }
        } else {
            run = 0;
        }
    }
    let m_hat = m_hat.unwrap_or(max_lag / 2);
    let big_m = (2 * m_hat).clamp(1, max_lag);
    if r.len() <= big_m {
        extend(&mut r, big_m);
    }
    let lambda = |t: f64| {
        let t = t.abs();
        if t <= 0.5 {
            1.0
        } else if t <= 1.0 {
            2.0 * (1.0 - t)
        } else {
            0.0
        }
    };
    let (mut g, mut spectrum) = (0.0, r0);
    for k in 1..=big_m {
        let w = lambda(k as f64 / big_m as f64);
        g += 2.0 * w * k as f64 * r[k];
        spectrum += 2.0 * w * r[k];
    }
    let d = 4.0 / 3.0 * spectrum * spectrum;
    if d.is_nan() || d <= 0.0 {
        return 1.0;
    }
    ((2.0 * g * g / d).cbrt() * nf.cbrt()).max(1.0)
}

/// The sub-block grid of a record of `n` samples for blocks of about `block` samples:
/// (sub-block length, sub-blocks per block).
pub(crate) fn grid(n: usize, block: usize) -> (usize, usize) {
    let sub = (block / 4).max(1).max(n.div_ceil(MAX_SUB_BLOCKS));
    (sub, block.div_ceil(sub).max(1))
}

/// Prefix sums over the sub-blocks (columns) of `sums`, with a zero column first.
fn prefix(sums: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(sums.nrows(), sums.ncols() + 1);
    for b in 0..sums.ncols() {
        let next = out.column(b) + sums.column(b);
        out.column_mut(b + 1).copy_from(&next);
    }
    out
}

/// A start drawn uniformly from 0..`count` (`count` at most [`MAX_SUB_BLOCKS`] + 1) by
/// Lemire's multiply-shift of one 32-bit word: each start's probability is within
/// `count`/2³² (below 1e-6) of 1/`count`, with one word per draw and no rejection.
fn uniform_below(rng: &mut ChaCha8Rng, count: usize) -> usize {
    debug_assert!(count <= MAX_SUB_BLOCKS + 1);
    ((u64::from(rng.next_u32()) * count as u64) >> 32) as usize
}

/// The moving-block bootstrap on the grid: each replicate draws blocks of `per_block`
/// consecutive sub-blocks until it has as many sub-blocks as the record, and sums the
/// columns of every series in `series` over them (each series a matrix with one column
/// per sub-block). The series are stacked; a replicate's sums are the blocks' sums
/// weighted by how often the replicate drew each, so that all the replicates are one
/// matrix product.
pub(crate) struct BlockBootstrap {
    /// The sums of every block (one column per start), the series' rows one after the other.
    blocks: DMatrix<f64>,
    /// Each series' rows.
    rows: Vec<usize>,
    draws: usize,
    rng: ChaCha8Rng,
}

impl BlockBootstrap {
    pub(crate) fn new(series: &[&DMatrix<f64>], per_block: usize, seed: u64) -> Self {
        let n_sub = series.first().map_or(0, |s| s.ncols());
        let per_block = per_block.clamp(1, n_sub.max(1));
        let rows: Vec<usize> = series.iter().map(|s| s.nrows()).collect();
        let total: usize = rows.iter().sum();
        let mut stacked = DMatrix::zeros(total, n_sub);
        let mut offset = 0;
        for s in series {
            stacked.rows_mut(offset, s.nrows()).copy_from(s);
            offset += s.nrows();
        }
        let prefix = prefix(&stacked);
        let starts = n_sub.saturating_sub(per_block) + 1;
        let blocks = DMatrix::from_fn(total, starts, |i, s| {
            prefix[(i, s + per_block)] - prefix[(i, s)]
        });
        Self {
            blocks,
            rows,
            draws: n_sub.div_ceil(per_block),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// `replicates` replicates' sums, one column each (the series stacked): the draws of
    /// each replicate's starts in turn, then the blocks' sums weighted by their counts,
    /// [`GROUP`] replicates at a time as one matrix product.
    pub(crate) fn replicates(&mut self, replicates: usize) -> DMatrix<f64> {
        use faer::{Accum, MatMut, MatRef, Par};
        let (rows, starts) = self.blocks.shape();
        let mut out = DMatrix::<f64>::zeros(rows, replicates);
        let mut counts = vec![0.0; starts * GROUP.min(replicates)];
        let blocks = MatRef::from_column_major_slice(self.blocks.as_slice(), rows, starts);
        let mut first = 0;
        while first < replicates {
            let group = GROUP.min(replicates - first);
            let counts = &mut counts[..starts * group];
            counts.fill(0.0);
            for column in counts.chunks_exact_mut(starts) {
                for _ in 0..self.draws {
                    column[uniform_below(&mut self.rng, starts)] += 1.0;
                }
            }
            let slice = &mut out.as_mut_slice()[first * rows..(first + group) * rows];
            faer::linalg::matmul::matmul(
                MatMut::from_column_major_slice_mut(slice, rows, group),
                Accum::Replace,
                blocks,
                MatRef::from_column_major_slice(counts, starts, group),
                1.0,
                Par::Seq,
            );
            first += group;
        }
        out
    }

    /// One replicate's stacked sums split into `out` (one vector per series).
    pub(crate) fn split(&self, sums: &[f64], out: &mut [DVector<f64>]) {
        let mut offset = 0;
        for (o, &rows) in out.iter_mut().zip(&self.rows) {
            o.as_mut_slice()
                .copy_from_slice(&sums[offset..offset + rows]);
            offset += rows;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    fn ar1(n: usize, a: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, 1.0).expect("unit normal");
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                x = a * x + normal.sample(&mut rng);
                x
            })
            .collect()
    }

    /// The FFT's lagged sums equal the direct sums to 1e-12 of Σx², for series shorter
    /// than a block, of a whole number of blocks and not, and lags up to the block.
    #[test]
    fn fft_lagged_sums_equal_the_direct_sums() {
        for (n, last) in [(10, 3), (100, 40), (4096, 511), (5000, 512), (30_017, 2000)] {
            let x = ar1(n, 0.95, n as u64);
            let fft = lagged_sums_fft(&x, last);
            assert_eq!(fft.len(), last + 1);
            let scale: f64 = x.iter().map(|v| v * v).sum();
            for (k, got) in fft.iter().enumerate() {
                let want: f64 = (0..n.saturating_sub(k)).map(|t| x[t] * x[t + k]).sum();
                assert!(
                    (got - want).abs() <= 1e-12 * scale,
                    "n {n}, lag {k}: {got} against {want}"
                );
            }
        }
    }

    /// White noise gets short blocks. For an AR(1) of pole a, G/Σ λ·R = 2a/(1 − a²), so the
    /// rule's length grows as (a/(1 − a²))^(2/3): the ratio of the lengths at a = 0.9 and
    /// 0.5 is checked against that closed form within 35 % (the estimated autocovariances'
    /// noise at 50 000 samples).
    #[test]
    fn block_lengths_follow_the_dependence() {
        let n = 50_000;
        assert!(politis_white(&ar1(n, 0.0, 1)) < 5.0);
        // For an AR(1), G/spectrum = 2a/(1 − a²) (the flat-top window keeps every lag that
        // matters), so b ∝ (a/(1 − a²))^(2/3).
        let closed = |a: f64| (a / (1.0 - a * a)).powf(2.0 / 3.0);
        let ratio = politis_white(&ar1(n, 0.9, 2)) / politis_white(&ar1(n, 0.5, 3));
        let want = closed(0.9) / closed(0.5);
        assert!(
            (ratio / want - 1.0).abs() < 0.35,
            "ratio {ratio}, closed form {want}"
        );
    }

    /// A replicate's sums are sums of whole blocks of the series: with one sub-block per
    /// block and every column equal, every replicate sums to the total.
    #[test]
    fn replicates_sum_blocks() {
        let series = DMatrix::from_element(2, 40, 1.0);
        let mut boot = BlockBootstrap::new(&[&series], 4, 9);
        let sums = boot.replicates(10);
        let mut out = vec![DVector::zeros(2)];
        for r in 0..10 {
            boot.split(sums.column(r).as_slice(), &mut out);
            assert_eq!(out[0][0], 40.0);
        }
    }
}
