//! The regulation check against scipy: the χ² survival function and Ljung–Box statistics
//! on stored series (`tests/data/gen_ljung_box.py` made them), and the saturation count.

use nomsens_assess::{Error, bias_innovations, chi_square_survival, ljung_box, saturation};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    chi_square: Vec<ChiSquare>,
    ljung_box: Vec<Series>,
}

#[derive(Deserialize)]
struct ChiSquare {
    x: f64,
    dof: f64,
    survival: f64,
}

#[derive(Deserialize)]
struct Series {
    lags: usize,
    values: Vec<f64>,
    statistic: f64,
    p_value: f64,
}

fn reference() -> Reference {
    let text = include_str!("data/ljung_box.json");
    serde_json::from_str(text).unwrap()
}

#[test]
fn chi_square_survival_matches_scipy() {
    for case in reference().chi_square {
        let ours = chi_square_survival(case.x, case.dof);
        // Relative 1e-12 where the value is representable well; absolute 1e-300 below.
        let tolerance = 1e-12 * case.survival.abs() + 1e-300;
        assert!(
            (ours - case.survival).abs() <= tolerance,
            "x {} dof {}: {ours} vs {}",
            case.x,
            case.dof,
            case.survival
        );
    }
    assert_eq!(chi_square_survival(0.0, 3.0), 1.0);
    assert!(chi_square_survival(1.0, 0.0).is_nan());
}

#[test]
fn ljung_box_matches_the_textbook_formula() {
    for series in reference().ljung_box {
        let test = ljung_box(&series.values, series.lags).unwrap();
        // Sums of a few hundred products: 1e-12 relative.
        assert!((test.statistic - series.statistic).abs() <= 1e-12 * series.statistic);
        assert!((test.p_value - series.p_value).abs() <= 1e-10 * series.p_value.max(1e-300));
        assert_eq!(test.lags, series.lags);
    }
    let constant = ljung_box(&[1.0; 50], 5).unwrap();
    assert_eq!((constant.statistic, constant.p_value), (0.0, 1.0));
    assert!(ljung_box(&[1.0; 5], 5).is_err());
    assert!(matches!(
        ljung_box(&[1.0, 2.0, 3.0], 0),
        Err(Error::InvalidSetting { .. })
    ));
}

#[test]
fn bias_innovations_are_the_residual_differences() {
    assert_eq!(bias_innovations(&[1.0, 3.0, 2.0]), vec![2.0, -1.0]);
    assert!(bias_innovations(&[1.0]).is_empty());
}

#[test]
fn saturation_counts_samples_at_any_limit() {
    let u1 = [0.0, 50.0, 100.0, 100.0 - 1e-8, 100.0 - 1e-6, 30.0];
    let u2 = [10.0, 20.0, 30.0, 40.0, -5.0, 30.0];
    let s = saturation(&[&u1, &u2], &[0.0, 0.0], &[100.0, 100.0]).unwrap();
    // u1 at 0, at 100, within 1e-9 of the span (1e-7) of 100; u2 beyond 0 once.
    assert_eq!(s.per_input, vec![3.0 / 6.0, 1.0 / 6.0]);
    assert_eq!(s.any, 4.0 / 6.0);
    assert!(s.warrants_warning());
    // No limits: never saturated.
    let free = saturation(&[&u1], &[f64::NEG_INFINITY], &[f64::INFINITY]).unwrap();
    assert_eq!(free.any, 0.0);
    assert!(matches!(
        saturation(&[&u1], &[10.0], &[0.0]),
        Err(Error::InvalidSetting { .. })
    ));
    assert!(matches!(
        saturation(&[&u1, &u2], &[0.0], &[1.0]),
        Err(Error::ChannelCount { what: "u_min", .. })
    ));
}

/// A filtered bias of gain L on a ramp residual e(k) = k: ν(k + 1) = 1 + (1 − L)·ν(k)
/// from ν(1) = 1, so ν(k) = (1 − (1 − L)^k)/L; the gain 1 is the output bias.
#[test]
fn filtered_bias_innovations_follow_their_closed_form() {
    let ramp: Vec<f64> = (0..50).map(f64::from).collect();
    for gain in [0.1, 0.5, 0.9] {
        let innovations = nomsens_assess::filtered_bias_innovations(&ramp, gain);
        assert_eq!(innovations.len(), 49);
        for (k, nu) in (1..).zip(&innovations) {
            let expected = (1.0 - (1.0 - gain).powi(k)) / gain;
            assert!(
                (nu - expected).abs() < 1e-12 * expected,
                "L = {gain}, k = {k}: {nu}"
            );
        }
    }
    // The gain 1 is the output bias: d̂(k − 1) + (e(k) − d̂(k − 1)) is e(k) to rounding
    // (4 ε of the residual's size).
    let residual: Vec<f64> = (0..40).map(|k| (f64::from(k) * 0.7).sin()).collect();
    let filtered = nomsens_assess::filtered_bias_innovations(&residual, 1.0);
    for (a, b) in filtered
        .iter()
        .zip(nomsens_assess::bias_innovations(&residual))
    {
        assert!((a - b).abs() <= 4.0 * f64::EPSILON, "{a} vs {b}");
    }
}

/// The Ljung–Box statistic over segments is n(n + 2) Σ ρ_k²/(n − k) with the pooled ACF
/// (lagged products within segments), computed here by hand; one segment is ljung_box.
#[test]
fn ljung_box_over_segments_pools_within_segments() {
    let series: Vec<f64> = (0..300)
        .map(|k| (f64::from(k) * 0.37).sin() + 0.1 * f64::from(k % 7))
        .collect();
    let lengths = [120, 180];
    let lags = 10;
    let test = nomsens_assess::ljung_box_segmented(&series, &lengths, lags).unwrap();
    let n = series.len() as f64;
    let mean = series.iter().sum::<f64>() / n;
    let centred: Vec<f64> = series.iter().map(|v| v - mean).collect();
    let denominator: f64 = centred.iter().map(|v| v * v).sum();
    let mut q = 0.0;
    for k in 1..=lags {
        let mut sum = 0.0;
        let mut start = 0;
        for &length in &lengths {
            for t in start..start + length - k {
                sum += centred[t] * centred[t + k];
            }
            start += length;
        }
        let rho = sum / denominator;
        q += rho * rho / (n - k as f64);
    }
    q *= n * (n + 2.0);
    assert!(
        (test.statistic - q).abs() < 1e-10 * q,
        "{} vs {q}",
        test.statistic
    );
    let whole = nomsens_assess::ljung_box_segmented(&series, &[300], lags).unwrap();
    assert_eq!(whole, nomsens_assess::ljung_box(&series, lags).unwrap());
}
