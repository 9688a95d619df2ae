//! The Badwe et al. (2010) estimate of the nominal output, for comparison (Section 5).
//!
//! With w = r − y + ŷ, two output-error models are identified: S_d from w to r − y
//! (eq. 15) and ΔG·C from w to y − ŷ (eq. 16); then r − y0 = S_d·(1 + ΔG·C)·w (eq. 17).
//! r − y jumps at the same sample as r, so S_d needs direct feedthrough (nk = 0, `docs/method.md`
//! §5); without it SQR carries an error of the order of Σ(Δr)².

use nomsens_ident::{Fit, IdData, OeOptions, OeOrders, oe};

use crate::error::{Error, Result};
use crate::record::RecordedLoop;

/// Orders and options of the two OE fits. The defaults are the paper's third order:
/// S_d with B of four coefficients from nk = 0 (proper, with feedthrough) over a
/// third-order F, and ΔG·C strictly proper with three coefficients from nk = 1.
#[derive(Debug, Clone, PartialEq)]
pub struct BadweSettings {
    /// Orders of S_d (eq. 15).
    pub sensitivity_orders: OeOrders,
    /// Orders of ΔG·C (eq. 16).
    pub mismatch_orders: OeOrders,
    /// The Levenberg–Marquardt settings of both fits.
    pub options: OeOptions,
}

impl Default for BadweSettings {
    fn default() -> Self {
        Self {
            sensitivity_orders: OeOrders {
                nb: 4,
                nf: 3,
                nk: 0,
            },
            mismatch_orders: OeOrders {
                nb: 3,
                nf: 3,
                nk: 1,
            },
            options: OeOptions::default(),
        }
    }
}

/// The Badwe et al. estimate: y0 and the two fitted models.
#[derive(Debug, Clone)]
pub struct BadweEstimate {
    nominal_output: Vec<f64>,
    design_sensitivity: Fit,
    mismatch: Fit,
}

impl BadweEstimate {
    /// y0 = r − S_d·(1 + ΔG·C)·w (eq. 17).
    pub fn nominal_output(&self) -> &[f64] {
        &self.nominal_output
    }
    /// The OE fit of S_d (eq. 15).
    pub fn design_sensitivity(&self) -> &Fit {
        &self.design_sensitivity
    }
    /// The OE fit of ΔG·C (eq. 16).
    pub fn mismatch(&self) -> &Fit {
        &self.mismatch
    }
}

/// Estimates y0 by Badwe et al. (2010), eqs. 15–17, from a record sampled every
/// `sample_time` seconds.
pub fn badwe_nominal_output(
    data: &RecordedLoop<'_>,
    sample_time: f64,
    settings: &BadweSettings,
) -> Result<BadweEstimate> {
    data.require_siso("Badwe et al.'s estimate")?;
    for (orders, purpose) in [
        (settings.sensitivity_orders, "the OE fit of S_d"),
        (settings.mismatch_orders, "the OE fit of ΔG·C"),
    ] {
        // Saturating: absurd orders must fail this check, not overflow it.
        let lag = orders
            .nf
            .max(orders.nk.saturating_add(orders.nb.saturating_sub(1)));
        let required = lag
            .saturating_add(orders.nb.saturating_add(orders.nf).saturating_mul(2))
            .saturating_add(1);
        data.require_samples(required, purpose)?;
    }
    let (r, y, y_hat) = (data.set_point(), data.output(), data.model_output());
    // w = r − y + ŷ, the signal both models are driven by.
    let w: Vec<f64> = (0..data.n_samples())
        .map(|k| r[k] - y[k] + y_hat[k])
        .collect();
    let control_error: Vec<f64> = r.iter().zip(y).map(|(r, y)| r - y).collect();
    let model_error = data.model_error();

    let design_sensitivity = oe(
        &IdData::new(&w, &control_error, sample_time)?,
        settings.sensitivity_orders,
        &settings.options,
    )?;
    let mismatch = oe(
        &IdData::new(&w, &model_error, sample_time)?,
        settings.mismatch_orders,
        &settings.options,
    )?;
    // (1 + ΔG·C)·w, then S_d applied to it.
    let mismatch_response = mismatch.model().filter(&w);
    let drive: Vec<f64> = w
        .iter()
        .zip(&mismatch_response)
        .map(|(a, b)| a + b)
        .collect();
    let filtered = design_sensitivity.model().filter(&drive);
    let nominal_output: Vec<f64> = r.iter().zip(&filtered).map(|(r, f)| r - f).collect();
    if let Some(sample) = nominal_output.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            signal: "Badwe nominal output",
            sample,
            value: nominal_output[sample],
        });
    }
    Ok(BadweEstimate {
        nominal_output,
        design_sensitivity,
        mismatch,
    })
}
