//! S0 from nominal closed-loop data: the paper's recommendation (Section 2) when the
//! controller's linear realisation is not at hand.
//!
//! Two experiments on the nominal loop (the controller with its own model as the plant,
//! simulated or run offline) give S0:
//! - set-point steps, r → y: an ARX model of T0, then S0 = 1 − T0 (exact for
//!   one-degree-of-freedom controllers only);
//! - an additive output disturbance d with r = 0, d → y: an ARX model of S0 itself,
//!   exact for two-degree-of-freedom controllers too (set-point preview, Kalman filter).
//!
//! Noise-free nominal data obey the ARX difference equation exactly, so ARX of the right
//! orders recovers the rational T0 or S0 to rounding.

use nomsens_ident::{ArxOrders, Fit, IdData, arx};

use crate::error::{Error, Result, check_len};
use crate::systems::NominalSensitivity;

/// An identified nominal sensitivity with the fit it came from.
#[derive(Debug, Clone)]
pub struct IdentifiedSensitivity {
    sensitivity: NominalSensitivity,
    fit: Fit,
}

impl IdentifiedSensitivity {
    /// The nominal sensitivity S0.
    pub fn sensitivity(&self) -> &NominalSensitivity {
        &self.sensitivity
    }
    /// The ARX fit (of T0 or of S0, as the experiment gave it) and its diagnostics.
    pub fn fit(&self) -> &Fit {
        &self.fit
    }
    /// Consumes the result, keeping S0.
    pub fn into_sensitivity(self) -> NominalSensitivity {
        self.sensitivity
    }
}

fn require_samples(n_samples: usize, orders: ArxOrders, purpose: &'static str) -> Result<()> {
    // Each regression row needs max(na, nk + nb − 1) past samples, and a well-posed
    // least-squares problem needs more rows than parameters.
    // Saturating: absurd orders must fail this check, not overflow it.
    let lag = orders
        .na
        .max(orders.nk.saturating_add(orders.nb.saturating_sub(1)));
    let required = lag
        .saturating_add(orders.na.saturating_add(orders.nb).saturating_mul(2))
        .saturating_add(1);
    if n_samples < required {
        return Err(Error::TooFewSamples {
            purpose,
            required,
            found: n_samples,
        });
    }
    Ok(())
}

/// The ARX fit shared by both experiments: `excitation` → `nominal_output`.
fn fit_experiment(
    (excitation_name, excitation): (&'static str, &[f64]),
    nominal_output: &[f64],
    sample_time: f64,
    orders: ArxOrders,
    purpose: &'static str,
) -> Result<Fit> {
    check_len(
        "nominal_output",
        nominal_output.len(),
        excitation_name,
        excitation.len(),
    )?;
    require_samples(excitation.len(), orders, purpose)?;
    let data = IdData::new(excitation, nominal_output, sample_time)?;
    Ok(arx(&data, orders)?)
}

/// S0 = 1 − T0 from a set-point experiment on the nominal loop: ARX r → y with `orders`
/// (na = order of T0, nb numerator coefficients, nk = the loop's delay, at least 1).
pub fn complementary_from_set_point_experiment(
    set_point: &[f64],
    nominal_output: &[f64],
    sample_time: f64,
    orders: ArxOrders,
) -> Result<IdentifiedSensitivity> {
    let fit = fit_experiment(
        ("set_point", set_point),
        nominal_output,
        sample_time,
        orders,
        "the ARX fit of T0",
    )?;
    let sensitivity = NominalSensitivity::from_complementary_tf(fit.model())?;
    Ok(IdentifiedSensitivity { sensitivity, fit })
}

/// S0 from an output-disturbance experiment on the nominal loop (r = 0, d added to the
/// output): ARX d → y with `orders` (nk = 0, since S0 passes d straight through).
pub fn sensitivity_from_disturbance_experiment(
    disturbance: &[f64],
    nominal_output: &[f64],
    sample_time: f64,
    orders: ArxOrders,
) -> Result<IdentifiedSensitivity> {
    let fit = fit_experiment(
        ("disturbance", disturbance),
        nominal_output,
        sample_time,
        orders,
        "the ARX fit of S0",
    )?;
    let sensitivity = NominalSensitivity::from_tf(fit.model())?;
    Ok(IdentifiedSensitivity { sensitivity, fit })
}
