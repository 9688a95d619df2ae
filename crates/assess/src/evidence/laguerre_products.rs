//! The first stage's Gram and cross products without a dot product per pair of Laguerre
//! forms. The forms are a cascade of one all-pass section,
//! w_k = F·w_(k−1), F(q) = (q⁻¹ − a)/(1 − a·q⁻¹), whose realisation
//! ξ(t + 1) = a·ξ(t) + g·x(t), y(t) = g·ξ(t) − a·x(t) (g = √(1 − a²)) is an orthogonal
//! matrix, so that for two inputs x, x′ with states ξ, ξ′,
//! Σ_(τ ∈ [A, B)) y·y′ = Σ x·x′ + ξ(A)·ξ′(A) − ξ(B)·ξ′(B): each product of two forms is
//! that of the forms before them plus two products of states. A form against a lag of the
//! set-point obeys the forms' recursion w_k(τ) = a·w_k(τ − 1) + w_(k−1)(τ − 1) − a·w_(k−1)(τ)
//! from one lag to the next, with the terms at the rows' two ends. Only the first form's
//! products, one lag's product per form, the forms' sums and their products with the
//! inputs are summed over the rows.

use nalgebra::{DMatrix, DVector};

use super::design::{Design, Layout, SegmentRows, cross, gram};
use super::lags::{Shifted, lagged_sum, shifted_dots};

/// The Gram and the inputs' cross products of the first stage's design (per set-point its
/// lags `0..lags` and its K forms at lag `lags`, then the constant of ones): `sources[i]`
/// holds set-point i and then its K forms of pole `pole` (each segment from rest).
pub(crate) fn first_stage_products(
    sources: &[Vec<&[f64]>],
    inputs: &[&[f64]],
    segments: &[SegmentRows],
    lags: usize,
    pole: f64,
) -> (DMatrix<f64>, Vec<DVector<f64>>) {
    let p = sources.len();
    let k_tail = sources.first().map_or(0, |s| s.len() - 1);
    let block = lags + k_tail;
    let columns = p * block + 1;
    let constant = columns - 1;
    // The set-points' lags and the constant by the designs' own products.
    let plain: Vec<&[f64]> = sources.iter().map(|s| s[0]).collect();
    let layout = Layout {
        sources: p,
        fir: lags,
        tail: 0,
        first_lag: 0,
    };
    let design = Design::with_ones(layout, &plain);
    let lag_gram = gram(&design, &design, segments);
    let at = |c: usize| {
        if c == p * lags {
            constant
        } else {
            (c / lags) * block + c % lags
        }
    };
    let mut out = DMatrix::zeros(columns, columns);
    for r in 0..p * lags + 1 {
        for c in 0..p * lags + 1 {
            out[(at(r), at(c))] = lag_gram[(r, c)];
        }
    }
    let mut crosses: Vec<DVector<f64>> = inputs
        .iter()
        .map(|u| {
            let c = cross(&design, u, segments);
            let mut full = DVector::zeros(columns);
            for (r, v) in c.iter().enumerate() {
                full[at(r)] = *v;
            }
            full
        })
        .collect();
    if k_tail == 0 {
        return (out, crosses);
    }
    let (a, g) = (pole, (1.0 - pole * pole).sqrt());
    let form_col = |i: usize, k: usize| i * block + lags + k;
    let lag_col = |i: usize, l: usize| i * block + l;
    let l = lags as isize;
    for (start, rows) in segments {
        let start = *start;
        let first_row = (start + lags).max(rows.start);
        if first_row >= rows.end {
            continue;
        }
        // The forms' samples τ = t − lags over the rows: [lo, hi).
        let (lo, hi) = (first_row - lags, rows.end - lags);
        let mut jobs: Vec<Shifted<'_>> = Vec::new();
        for (i, si) in sources.iter().enumerate() {
            let w = &si[1..];
            // The first form against every form of every set-point.
            for sj in sources {
                jobs.extend(sj[1..].iter().map(|wj| (w[0], l, *wj, l)));
            }
            // Each set-point at lag 0 against every form, at every lag against the first.
            for sj in sources {
                jobs.extend(w.iter().map(|wk| (sj[0], 0, *wk, l)));
                jobs.extend((1..lags).map(|lag| (sj[0], lag as isize, w[0], l)));
            }
            for u in inputs {
                jobs.extend(w.iter().map(|wk| (*u, 0, *wk, l)));
            }
            for (k, wk) in w.iter().enumerate() {
                lagged_sum((wk, lags..lags + 1), start, rows, |_, v| {
                    out[(form_col(i, k), constant)] += v;
                    out[(constant, form_col(i, k))] += v;
                });
            }
        }
        let sums = shifted_dots(&jobs, start, rows);
        let mut sums = sums.iter().copied();
        let mut next = || sums.next().unwrap_or(0.0);
        // w(τ) read as zero before the segment's start; the state ξ_k(τ) of the section
        // that makes form k from form k − 1.
        let read = |f: &[f64], t: usize| if t >= start { f[t] } else { 0.0 };
        let state = |w: &[&[f64]], k: usize, t: usize| {
            if t == start {
                0.0
            } else {
                (a * read(w[k], t - 1) + read(w[k - 1], t - 1)) / g
            }
        };
        // base[i][j][k]: Σ w^i_0·w^j_k; lagged[j][i][s][k]: Σ r_j(τ + s)·w^i_k(τ).
        let mut base = vec![vec![vec![0.0; k_tail]; p]; p];
        let mut lagged = vec![vec![vec![vec![0.0; k_tail]; lags + 1]; p]; p];
        for i in 0..p {
            for row in &mut base[i] {
                row.iter_mut().for_each(|v| *v = next());
            }
            for j in 0..p {
                for k in 0..k_tail {
                    lagged[j][i][lags][k] = next();
                }
                for lag in 1..lags {
                    lagged[j][i][lags - lag][0] = next();
                }
            }
            for cross in crosses.iter_mut() {
                for k in 0..k_tail {
                    cross[form_col(i, k)] += next();
                }
            }
        }
        // Each form's section state at the rows' two ends, (ξ_k(lo), ξ_k(hi)).
        let states: Vec<Vec<(f64, f64)>> = sources
            .iter()
            .map(|s| {
                let w = &s[1..];
                (0..k_tail)
                    .map(|k| {
                        if k == 0 {
                            (0.0, 0.0)
                        } else {
                            (state(w, k, lo), state(w, k, hi))
                        }
                    })
                    .collect()
            })
            .collect();
        for (i, si) in sources.iter().enumerate() {
            let w = &si[1..];
            for j in 0..p {
                let r = sources[j][0];
                let c = &mut lagged[j][i];
                for k in 1..k_tail {
                    for s in (1..lags).rev() {
                        let (end, begin) = (r[hi + s], r[lo + s]);
                        let edge = |f: &[f64]| {
                            -end * f[hi - 1] + if lo > start { begin * f[lo - 1] } else { 0.0 }
                        };
                        c[s][k] = a * (c[s + 1][k] + edge(w[k])) + c[s + 1][k - 1] + edge(w[k - 1])
                            - a * c[s][k - 1];
                    }
                }
                for k in 0..k_tail {
                    for s in 1..=lags {
                        let v = c[s][k];
                        out[(lag_col(j, lags - s), form_col(i, k))] += v;
                        out[(form_col(i, k), lag_col(j, lags - s))] += v;
                    }
                }
            }
            for j in 0..p {
                let mut products = DMatrix::zeros(k_tail, k_tail);
                for k in 0..k_tail {
                    products[(0, k)] = base[i][j][k];
                    products[(k, 0)] = base[j][i][k];
                }
                let (own, other) = (&states[i], &states[j]);
                for k in 1..k_tail {
                    for m in 1..k_tail {
                        products[(k, m)] = products[(k - 1, m - 1)] + own[k].0 * other[m].0
                            - own[k].1 * other[m].1;
                    }
                }
                for k in 0..k_tail {
                    for m in 0..k_tail {
                        out[(form_col(i, k), form_col(j, m))] += products[(k, m)];
                    }
                }
            }
        }
    }
    (out, crosses)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evidence::basis::laguerre_forms;
    use crate::evidence::test_signal as signal;

    /// The products equal those of the design itself, on segments whose rows begin at
    /// and after their starts, and on blocks of rows inside segments (the first stage's
    /// folds, some shorter than the lags), for one set-point and for two.
    #[test]
    fn products_equal_the_designs() {
        let whole: Vec<SegmentRows> = vec![(0, 0..1200), (1200, 1230..2200), (2200, 2205..3000)];
        let blocks: Vec<SegmentRows> = vec![
            (0, 0..50),
            (0, 50..300),
            (0, 1190..1200),
            (1200, 1200..1260),
            (1200, 1500..1900),
            (2200, 2600..2604),
            (2200, 2990..3000),
        ];
        for segments in [whole, blocks] {
            products_match(&segments);
        }
    }

    fn products_match(segments: &[SegmentRows]) {
        let n = 3000;
        let lengths = [1200, 1000, 800];
        let pole = 0.93;
        let k = 7;
        let inputs: Vec<Vec<f64>> = (0..2).map(|j| signal(n, 0.21 + 0.1 * j as f64)).collect();
        let input_refs: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
        for p in [1, 2] {
            let signals: Vec<Vec<Vec<f64>>> = (0..p)
                .map(|i| {
                    let r = signal(n, 0.013 + 0.02 * i as f64);
                    let forms = laguerre_forms(&r, &lengths, pole, k);
                    std::iter::once(r).chain(forms).collect()
                })
                .collect();
            let sources: Vec<Vec<&[f64]>> = signals
                .iter()
                .map(|s| s.iter().map(Vec::as_slice).collect())
                .collect();
            let (g, c) = first_stage_products(&sources, &input_refs, segments, 10, pole);
            let flat: Vec<&[f64]> = sources.iter().flatten().copied().collect();
            let layout = Layout {
                sources: p,
                fir: 10,
                tail: k,
                first_lag: 0,
            };
            let design = Design::with_ones(layout, &flat);
            let want = gram(&design, &design, segments);
            let scale = want.amax();
            assert!((&g - &want).amax() <= 1e-12 * scale, "gram, {p} set-points");
            for (u, c) in input_refs.iter().zip(&c) {
                let want = cross(&design, u, segments);
                assert!((c - &want).amax() <= 1e-12 * want.amax(), "cross");
            }
        }
    }
}
