//! The small-sample widening of the interval: the bootstrap's spread is an estimate made
//! from the scores' blocks, and when a few blocks carry most of the scores (the
//! transients after a few set-point moves) that estimate has few degrees of freedom, so
//! the estimate's error standardised by it has Student's t tails, not the normal's.
//!
//! The degrees of freedom are Satterthwaite's for a sum of independent block sums s_b,
//! ν = (Σ σ_b²)²/Σ σ_b⁴ (the effective number of blocks; Bell and McCaffrey 2002,
//! Imbens and Kolesár 2016 for the cluster-robust variance), with σ_b⁴ estimated
//! unbiasedly by s_b⁴/3 and (Σ σ_b²)² by (Σ s_b²)² − (2/3)·Σ s_b⁴ (normal block sums):
//! ν̂ = 3·(Σ s_b²)²/Σ s_b⁴ − 2, within [1, B]. The interval's half-widths are then
//! widened by t_ν(q)/z(q), q = 1 − α/2.

use crate::whiteness::{chi_square_survival, ln_gamma};

/// The effective number of independent blocks among the sums of `series` over
/// consecutive blocks of `block` samples (the last one shorter): ν̂ of the module
/// documentation, within [1, number of blocks]; `None` when every sum is zero or one is
/// not finite.
pub(super) fn effective_blocks(series: &[f64], block: usize) -> Option<f64> {
    let block = block.max(1);
    let (mut squares, mut fourths, mut count) = (0.0f64, 0.0f64, 0usize);
    for chunk in series.chunks(block) {
        let s: f64 = chunk.iter().sum();
        let s2 = s * s;
        squares += s2;
        fourths += s2 * s2;
        count += 1;
    }
    if !(squares.is_finite() && fourths.is_finite()) || fourths <= 0.0 {
        return None;
    }
    // The ratio of the squares before they are squared: (Σ s²)² may overflow.
    let ratio = squares / fourths.sqrt();
    Some((3.0 * ratio * ratio - 2.0).clamp(1.0, count.max(1) as f64))
}

/// The widening t_ν(q)/z(q) of a two-sided interval of coverage `confidence` whose
/// spread was estimated with `dof` degrees of freedom: Student's t quantile over the
/// normal's, at q = (1 + confidence)/2. At least 1; 1 for infinite `dof`.
pub(super) fn t_widening(dof: f64, confidence: f64) -> f64 {
    let alpha = 1.0 - confidence;
    if dof.is_nan() || dof.is_infinite() || !(alpha > 0.0 && alpha < 1.0) {
        return 1.0;
    }
    let dof = dof.max(1.0);
    let z = quantile(|x| chi_square_survival(x * x, 1.0), alpha);
    let t = quantile(|x| student_two_sided_tail(x, dof), alpha);
    (t / z).max(1.0)
}

/// Student's t quantile with two-sided tail `alpha` and `dof` degrees of freedom,
/// P(|T| > t) = α; the normal's for infinite (or NaN) `dof`, at least one degree of
/// freedom otherwise.
pub(crate) fn student_two_sided_quantile(alpha: f64, dof: f64) -> f64 {
    if dof.is_nan() || dof.is_infinite() {
        return quantile(|x| chi_square_survival(x * x, 1.0), alpha);
    }
    let dof = dof.max(1.0);
    quantile(|x| student_two_sided_tail(x, dof), alpha)
}

/// The replicates θ* = `numerator`/(`variance` − D*) of the changes D* of the nominal
/// variance, their spread about their median widened by `widening` (θ is monotone in D,
/// so its quantiles follow D's); ∞ where the denominator is not positive.
pub(super) fn widened_replicates(
    changes: &[f64],
    widening: f64,
    numerator: f64,
    variance: f64,
) -> Vec<f64> {
    let mut sorted = changes.to_vec();
    sorted.sort_by(f64::total_cmp);
    let centre = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    changes
        .iter()
        .map(|&d| {
            let denominator = variance - (centre + widening * (d - centre));
            if denominator > 0.0 {
                numerator / denominator
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// P(|T| > t) for Student's t with `dof` degrees of freedom: I_x(ν/2, 1/2) at
/// x = ν/(ν + t²).
pub(super) fn student_two_sided_tail(t: f64, dof: f64) -> f64 {
    if t <= 0.0 {
        return 1.0;
    }
    let x = dof / (dof + t * t);
    regularised_beta(x, 0.5 * dof, 0.5)
}

/// The x ≥ 0 at which the decreasing two-sided tail `tail` equals `alpha`: bracketed by
/// doubling, then bisected to a relative 1e-14.
fn quantile(tail: impl Fn(f64) -> f64, alpha: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while tail(hi) > alpha && hi < 1e300 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The regularised incomplete beta function I_x(a, b): its continued fraction (modified
/// Lentz), on the side of x where it converges fast (x below (a + 1)/(a + b + 2), else
/// by I_x(a, b) = 1 − I_(1−x)(b, a)), to a relative 1e-15.
pub(super) fn regularised_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - regularised_beta(1.0 - x, b, a);
    }
    let log_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (-x).ln_1p();
    let tiny = 1e-300;
    let guard = |v: f64| if v.abs() < tiny { tiny } else { v };
    let (mut c, mut d) = (1.0, 1.0 / guard(1.0 - (a + b) * x / (a + 1.0)));
    let mut h = d;
    for m in 1..10_000 {
        let m = m as f64;
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        d = 1.0 / guard(1.0 + even * d);
        c = guard(1.0 + even / c);
        h *= d * c;
        let odd = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        d = 1.0 / guard(1.0 + odd * d);
        c = guard(1.0 + odd / c);
        let step = d * c;
        h *= step;
        if (step - 1.0).abs() < 1e-15 {
            break;
        }
    }
    (log_front.exp() * h / a).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms: ν = 1 is Cauchy, t = tan(π·(1 − α)/2); ν = 2 has
    /// t = √(2/(α·(2 − α)))·(1 − α); ν → ∞ the normal.
    #[test]
    fn quantiles_match_closed_forms() {
        for alpha in [0.5, 0.1, 0.05, 0.01, 0.001] {
            let cauchy = (std::f64::consts::PI * (1.0 - alpha) / 2.0).tan();
            let t1 = quantile(|x| student_two_sided_tail(x, 1.0), alpha);
            assert!(
                (t1 - cauchy).abs() < 1e-9 * cauchy,
                "ν = 1, α = {alpha}: {t1} vs {cauchy}"
            );
            let closed = (1.0 - alpha) * (2.0 / (alpha * (2.0 - alpha))).sqrt();
            let t2 = quantile(|x| student_two_sided_tail(x, 2.0), alpha);
            assert!(
                (t2 - closed).abs() < 1e-9 * closed,
                "ν = 2, α = {alpha}: {t2} vs {closed}"
            );
        }
        let z = quantile(|x| chi_square_survival(x * x, 1.0), 0.05);
        assert!((z - 1.959_963_984_540_054).abs() < 1e-9, "z = {z}");
        let t = quantile(|x| student_two_sided_tail(x, 1e8), 0.05);
        assert!((t - z).abs() < 1e-6, "ν = 1e8: {t}");
        // Tabled values (t_0.975): ν = 5 → 2.570582, ν = 30 → 2.042272.
        assert!((t_widening(5.0, 0.95) * z - 2.570_582).abs() < 1e-5);
        assert!((t_widening(30.0, 0.95) * z - 2.042_272).abs() < 1e-5);
        assert_eq!(t_widening(f64::INFINITY, 0.95), 1.0);
    }

    #[test]
    fn effective_blocks_counts_equal_blocks_and_one_dominant_block() {
        // Equal block sums: every block counts (3B − 2 clipped to B).
        let equal: Vec<f64> = (0..100)
            .map(|t| if t % 10 == 0 { 1.0 } else { 0.0 })
            .collect();
        assert_eq!(effective_blocks(&equal, 10), Some(10.0));
        // One block holds everything: one degree of freedom.
        let mut single = vec![0.0; 100];
        single[42] = 3.0;
        assert_eq!(effective_blocks(&single, 10), Some(1.0));
        // Two equal blocks out of ten: 3·(2s²)²/(2s⁴) − 2 = 4 (the plug-in's value; the
        // true σ_b would give 2).
        let mut two = vec![0.0; 100];
        two[5] = 1.0;
        two[55] = -1.0;
        let nu = effective_blocks(&two, 10).unwrap();
        assert!((nu - 4.0).abs() < 1e-12, "{nu}");
        assert_eq!(effective_blocks(&[0.0; 10], 2), None);
    }
}
