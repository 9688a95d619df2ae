//! The disturbance model that whitens the residual: an autoregression
//! A(q)·v(t) = ε(t), A(q) = 1 + a_1·q⁻¹ + … + a_k·q⁻ᵏ, fitted by least squares to the
//! residual of the current model-error estimate, its order chosen by BIC. Filtering the
//! equation e = ΔG·u + v by A makes its error nearly white (the refined instrumental
//! variables of Young; Gilson and Van den Hof for closed loops), which is what keeps the
//! estimate efficient and its scores' blocks short under slow, drifting or stepping
//! disturbances. A is an FIR, so it can be applied to any signal whatever its roots: a
//! random walk gets A ≈ 1 − q⁻¹.

use nalgebra::{DMatrix, DVector};

use super::design::SegmentRows;
use super::lags::{lagged_cross, lagged_gram};

/// The polynomial [1, a_1, …, a_k] of the autoregression of `v` over the rows of every
/// segment (each segment's first `max_order` samples only as history), the order k ≤
/// `max_order` minimising N·ln(RSS_k/N) + k·ln N; [1] when the rows are too few (fewer
/// than 10 per coefficient) or the residual is zero.
pub(crate) fn noise_model(v: &[f64], segments: &[SegmentRows], max_order: usize) -> Vec<f64> {
    if max_order == 0 {
        return vec![1.0];
    }
    let rows: Vec<SegmentRows> = segments
        .iter()
        .filter_map(|(start, rows)| {
            let first = (start + max_order).max(rows.start);
            (first < rows.end).then_some((*start, first..rows.end))
        })
        .collect();
    let count: usize = rows.iter().map(|(_, r)| r.len()).sum();
    if count < 10 * max_order {
        return vec![1.0];
    }
    // Regressors −v(t − 1 − k), k < max_order: the Gram of lags 1..=max_order.
    let mut gram = DMatrix::zeros(max_order, max_order);
    let mut cross = DVector::zeros(max_order);
    let mut total = 0.0;
    for (start, rows) in &rows {
        lagged_gram(
            (v, 1..max_order + 1),
            (v, 1..max_order + 1),
            *start,
            rows,
            |i, j, x| gram[(i, j)] += x,
        );
        lagged_cross((v, 1..max_order + 1), v, *start, rows, |i, x| cross[i] -= x);
        total += super::lags::dot(&v[rows.clone()], &v[rows.clone()]);
    }
    let n = count as f64;
    if !(total > 0.0 && total.is_finite()) {
        return vec![1.0];
    }
    let mut best = (n * (total / n).ln(), vec![1.0]);
    for order in 1..=max_order {
        let g = gram.view((0, 0), (order, order)).clone_owned();
        let c = cross.rows(0, order).clone_owned();
        let Some(factor) = g.cholesky() else { continue };
        let theta = factor.solve(&c);
        let rss: f64 = total - theta.dot(&c);
        if rss.is_nan() || rss <= 0.0 {
            continue;
        }
        let bic = n * (rss / n).ln() + order as f64 * n.ln();
        if bic < best.0 {
            best = (
                bic,
                std::iter::once(1.0).chain(theta.iter().copied()).collect(),
            );
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, 1.0).expect("unit normal");
        (0..n).map(|_| normal.sample(&mut rng)).collect()
    }

    /// An AR(2) is recovered (coefficients within 4 standard errors, order 2), white noise
    /// gets order 0, and a random walk a root at one.
    #[test]
    fn recovers_autoregressions() {
        let n = 20_000;
        let e = white(n, 7);
        let mut v = vec![0.0; n];
        for t in 2..n {
            v[t] = 1.2 * v[t - 1] - 0.5 * v[t - 2] + e[t];
        }
        let poly = noise_model(&v, &[(0, 0..n)], 12);
        assert_eq!(poly.len(), 3, "{poly:?}");
        let se = 4.0 / (n as f64).sqrt();
        assert!(
            (poly[1] + 1.2).abs() < 2.0 * se && (poly[2] - 0.5).abs() < 2.0 * se,
            "{poly:?}"
        );
        assert_eq!(noise_model(&white(n, 8), &[(0, 0..n)], 12), vec![1.0]);
        let walk: Vec<f64> = e
            .iter()
            .scan(0.0, |s, x| {
                *s += x;
                Some(*s)
            })
            .collect();
        let poly = noise_model(&walk, &[(0, 0..n)], 12);
        let dc: f64 = poly.iter().sum();
        assert!(dc.abs() < 0.01, "{poly:?}");
    }
}
