//! G0's integrating elements (a level: one pole at z = 1, `nomsens_lti::DiscreteTf::rate`)
//! and the checks of a discrete element.

use nomsens_lti::{DiscreteTf, DiscreteTfm};

use super::MODEL;
use crate::error::{Place, Result, invalid, lti_error};

/// Per row of `tfm`, whether an element integrates; empty when none does.
pub(super) fn integrating_rows(tfm: &DiscreteTfm) -> Vec<bool> {
    let (p, m) = tfm.shape();
    let rows: Vec<bool> = (0..p)
        .map(|i| (0..m).any(|j| integrates(tfm.element(i, j))))
        .collect();
    match rows.iter().any(|&b| b) {
        true => rows,
        false => Vec::new(),
    }
}

/// Whether `element` integrates (one pole at z = 1).
pub(crate) fn integrates(element: &DiscreteTf) -> bool {
    element.poles_at_one() == 1
}

/// The checks of a discrete element: strictly proper, at most one integrator (an
/// integrating CV), stable apart from it.
pub(super) fn check_element(model: &DiscreteTf, key: &str) -> Result<()> {
    if !model.is_strictly_proper() {
        return Err(invalid(
            key,
            "has direct feedthrough (y(k) depends on u(k)); a controller's model must be strictly proper (give a discrete num starting with 0, or a continuous model of lower numerator degree)",
        ));
    }
    let integrators = model.poles_at_one();
    if integrators > 1 {
        return Err(invalid(
            key,
            format!(
                "integrates {integrators} times (poles at z = 1, s = 0): an integrating CV (a level) has one integrator; a double one ramps its rate too, which nomsens does not hold"
            ),
        ));
    }
    // An integrating channel is judged by its rate (module `nomsens_assess::integrating`).
    let rate = model.rate();
    let spectral_radius = rate
        .as_ref()
        .unwrap_or(model)
        .spectral_radius()
        .map_err(lti_error(Place::Config, MODEL))?;
    if spectral_radius >= 1.0 {
        return Err(invalid(
            key,
            format!(
                "is unstable after discretisation (largest pole modulus {spectral_radius:.6} ≥ 1); nomsens needs a stable G0 to simulate ŷ = G0·u over the record"
            ),
        ));
    }
    Ok(())
}
