//! Difference equations on signals, from zero initial state.

use crate::{Error, Result};

/// Writes ŷ = B(q)/F(q)·u(t−nk) into `out`:
/// ŷ(t) = Σᵢ b[i]·u(t−nk−i) − Σⱼ f[j]·ŷ(t−1−j), samples before t = 0 being zero.
pub(crate) fn simulate_rational(b: &[f64], f: &[f64], nk: usize, u: &[f64], out: &mut [f64]) {
    assert_eq!(u.len(), out.len());
    for t in 0..u.len() {
        let mut acc = 0.0;
        for (i, &bi) in b.iter().enumerate() {
            let lag = nk + i;
            if t >= lag {
                acc += bi * u[t - lag];
            }
        }
        for (j, &fj) in f.iter().enumerate() {
            let lag = j + 1;
            if t >= lag {
                acc -= fj * out[t - lag];
            }
        }
        out[t] = acc;
    }
}

/// Writes x/F(q) into `out`: out(t) = x(t) − Σⱼ f[j]·out(t−1−j).
pub(crate) fn filter_inverse(f: &[f64], x: &[f64], out: &mut [f64]) {
    simulate_rational(&[1.0], f, 0, x, out);
}

/// The equation error A(q) y(t) − B(q) u(t−nk) with a = [a1, …], from zero initial state.
pub(crate) fn equation_error(a: &[f64], b: &[f64], nk: usize, u: &[f64], y: &[f64]) -> Vec<f64> {
    let mut e = y.to_vec();
    for t in 0..y.len() {
        for (j, &aj) in a.iter().enumerate() {
            if t > j {
                e[t] += aj * y[t - 1 - j];
            }
        }
        for (i, &bi) in b.iter().enumerate() {
            let lag = nk + i;
            if t >= lag {
                e[t] -= bi * u[t - lag];
            }
        }
    }
    e
}

/// NRMSE fit in percent, 100·(1 − ‖y − ŷ‖/‖y − mean(y)‖), as MATLAB's `compare` and
/// `goodnessOfFit(…, 'NRMSE')` report it.
///
/// A constant `y` gives −∞ (or NaN when ŷ = y), since the fit is then undefined; signals
/// of different lengths are [`Error::LengthMismatch`] (`u_len` standing for `y_model`).
pub fn nrmse_fit_percent(y: &[f64], y_model: &[f64]) -> Result<f64> {
    if y.len() != y_model.len() {
        return Err(Error::LengthMismatch {
            u_len: y_model.len(),
            y_len: y.len(),
        });
    }
    Ok(fit_percent(y, y_model))
}

/// [`nrmse_fit_percent`] for signals known to be equally long.
pub(crate) fn fit_percent(y: &[f64], y_model: &[f64]) -> f64 {
    debug_assert_eq!(y.len(), y_model.len());
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let error: f64 = y.iter().zip(y_model).map(|(a, b)| (a - b).powi(2)).sum();
    let spread: f64 = y.iter().map(|a| (a - mean).powi(2)).sum();
    100.0 * (1.0 - (error / spread).sqrt())
}

/// Schur–Cohn (Jury) test: true when every root of the monic polynomial
/// 1 + c[0] z⁻¹ + … + c[n−1] z⁻ⁿ lies strictly inside the unit circle.
///
/// The step-down recursion on reflection coefficients needs no root finding and is exact
/// in the sense that |k| < 1 at every step is necessary and sufficient.
pub(crate) fn is_stable_monic(c: &[f64]) -> bool {
    let mut p: Vec<f64> = std::iter::once(1.0).chain(c.iter().copied()).collect();
    while p.len() > 1 {
        let n = p.len() - 1;
        let k = p[n] / p[0];
        if k.is_nan() || k.abs() >= 1.0 {
            return false;
        }
        let next: Vec<f64> = (0..n).map(|i| p[i] - k * p[n - i]).collect();
        p = next;
    }
    true
}

/// Writes the FIR response ŷ(t) = Σᵢ b[i]·u(t−nk−i) (zero before t = 0) into `out`.
///
/// Blocked over output chunks so that the chunk and the input window stay in cache while
/// every coefficient is applied by a vectorisable multiply-add; the lag-by-lag form streams
/// the whole signal once per coefficient, and the direct-form filter is a serial chain.
pub(crate) fn simulate_fir(b: &[f64], nk: usize, u: &[f64], out: &mut [f64]) {
    const CHUNK: usize = 4096;
    assert_eq!(u.len(), out.len());
    let n = u.len();
    let mut start = 0;
    while start < n {
        let end = (start + CHUNK).min(n);
        let chunk = &mut out[start..end];
        chunk.fill(0.0);
        for (i, &bi) in b.iter().enumerate() {
            let lag = nk + i;
            // Output t uses u[t − lag]; only t ≥ lag contribute.
            let first = start.max(lag);
            if first >= end {
                continue;
            }
            let src = &u[first - lag..end - lag];
            for (o, &x) in chunk[first - start..].iter_mut().zip(src) {
                *o += bi * x;
            }
        }
        start = end;
    }
}
