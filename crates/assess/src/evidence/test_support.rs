//! Signals and references the estimator's unit tests share.

/// A smooth test signal of two tones, sin(ω·t) + 0.4·cos(3.1·ω·t).
pub(crate) fn test_signal(n: usize, omega: f64) -> Vec<f64> {
    (0..n)
        .map(|t| (t as f64 * omega).sin() + 0.4 * (t as f64 * omega * 3.1).cos())
        .collect()
}

/// `signal` filtered by the polynomial `poly` in q⁻¹ sample by sample, each segment of
/// `lengths` from rest: the reference of the streamed prefilter.
pub(crate) fn direct_prefilter(signal: &[f64], poly: &[f64], lengths: &[usize]) -> Vec<f64> {
    let mut out = vec![0.0; signal.len()];
    let mut start = 0;
    for &length in lengths {
        for t in start..start + length {
            let mut v = signal[t];
            for (k, a) in poly.iter().enumerate().skip(1).take(t - start) {
                v += a * signal[t - k];
            }
            out[t] = v;
        }
        start += length;
    }
    out
}
